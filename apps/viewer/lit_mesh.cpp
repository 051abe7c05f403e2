#include "lit_mesh.hpp"

namespace sphcut::viewer {

void LitMesh::triangle(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& inside) {
  Vec3f n = (b - a).cross(c - a);
  const float area2 = n.norm();
  if (area2 <= 0) return;  // degenerate: nothing to draw
  n /= area2;
  if (n.dot(a - inside) < 0) n = -n;
  const auto base = static_cast<unsigned>(positions.size());
  for (const Vec3f* v : {&a, &b, &c}) {
    positions.push_back(*v);
    normals.push_back(n);
  }
  indices.insert(indices.end(), {base, base + 1, base + 2});
}

void LitMesh::quad(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& d,
                   const Vec3f& inside) {
  triangle(a, b, c, inside);
  triangle(a, c, d, inside);
}

}  // namespace sphcut::viewer
