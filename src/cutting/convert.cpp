#include "sphcut/cutting/convert.hpp"

#include <algorithm>
#include <cmath>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

// Whether the segment p + t (q - p), t in [0, 1], meets the closed box [lo, hi] (slab
// test: the parameter intervals inside each pair of planes must overlap).
bool segment_meets_box(const Vec3& p, const Vec3& q, const Vec3& lo, const Vec3& hi) {
  Real t0 = 0, t1 = 1;
  const Vec3 d = q - p;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    Real ta = (lo[a] - p[a]) / d[a], tb = (hi[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

std::vector<Index> particles_under_blade(const Model& model, const BladePose& pose,
                                         const Blade& blade, const std::vector<Vec3>& positions) {
  const Vec3 p = pose.tip, q = edge_end(pose, blade);
  const Vec3 half = Vec3::Constant(0.5 * model.lattice.body.spacing);
  // Boxes that can meet the segment lie within its bounding box grown by half a cell.
  const Vec3 lo = p.cwiseMin(q) - half, hi = p.cwiseMax(q) + half;
  std::vector<Index> under;
  for (Index i = 0; i < model.particle_count(); ++i) {
    if (!has_state(model.kind[i])) continue;
    const Vec3& x = positions[i];
    if ((x.array() < lo.array()).any() || (x.array() > hi.array()).any()) continue;
    if (segment_meets_box(p, q, x - half, x + half)) under.push_back(i);
  }
  return under;
}

ConvertResult convert_under_blade(Model& model, const BladePose& pose, const Blade& blade,
                                  const std::vector<Vec3>& positions) {
  ConvertResult result;
  result.edit = convert_to_ghosts(model, particles_under_blade(model, pose, blade, positions));
  result.converted = result.edit.particles_converted;
  result.volume_lost = result.converted * model.particle_volume;
  return result;
}

}  // namespace sphcut
