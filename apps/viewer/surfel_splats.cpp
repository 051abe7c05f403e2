#include "surfel_splats.hpp"

#include <cmath>

namespace sphcut::viewer {

LitMesh surfel_splats(const std::vector<Vec3>& positions, const std::vector<Vec3>& normals,
                      float radius, int segments) {
  LitMesh mesh;
  std::vector<Vec3f> ring(static_cast<std::size_t>(segments));
  const float step = 2.0f * std::acos(-1.0f) / static_cast<float>(segments);
  for (std::size_t p = 0; p < positions.size() && p < normals.size(); ++p) {
    if (normals[p].isZero(0)) continue;
    const Vec3f n = normals[p].cast<float>().normalized();
    const Vec3f t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    const Vec3f centre = positions[p].cast<float>();
    const auto base = static_cast<unsigned>(mesh.positions.size());
    mesh.positions.push_back(centre);
    mesh.normals.push_back(n);
    for (int k = 0; k < segments; ++k) {
      const float a = step * static_cast<float>(k);
      mesh.positions.push_back(centre + radius * (std::cos(a) * t1 + std::sin(a) * t2));
      mesh.normals.push_back(n);
    }
    const auto s = static_cast<unsigned>(segments);
    for (unsigned k = 0; k < s; ++k)
      mesh.indices.insert(mesh.indices.end(), {base, base + 1 + k, base + 1 + (k + 1) % s});
  }
  return mesh;
}

}  // namespace sphcut::viewer
