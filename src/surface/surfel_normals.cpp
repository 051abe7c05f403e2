#include "sphcut/surface/surfel_normals.hpp"

#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"

namespace sphcut {

std::vector<Vec3> surfel_normals(const Model& model, const std::vector<Vec3>& positions) {
  const Index n = model.particle_count();
  const M5Kernel kernel(model.smoothing_length);
  std::vector<Vec3> normals(n, Vec3::Zero());
#pragma omp parallel for schedule(static)
  for (Index a = 0; a < n; ++a) {
    if (!has_state(model.kind[a])) continue;
    Vec3 sum = Vec3::Zero();
    Real scale = 0;
    for (Index e = model.pairs.offsets[a]; e < model.pairs.offsets[a + 1]; ++e) {
      const Index b = model.pairs.neighbor[e];
      if (model.pairs.severed[e] || !has_state(model.kind[b])) continue;
      const Vec3 r = positions[a] - positions[b];
      const Real distance = r.norm();
      const Real w = kernel.value(distance);
      sum += w * r;
      scale += w * distance;
    }
    const Real length = sum.norm();
    if (scale > 0 && length > surfel_surface_fraction * scale) normals[a] = sum / length;
  }
  return normals;
}

}  // namespace sphcut
