#pragma once
// Shared set-ups of the nonlinear-model tests (deformation gradient, forces, validation).
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"

namespace sphcut::testing {

// A free box (every face stress-free), variational operator.
inline ModelSpec free_box(MaterialModel model, Int3 counts = {6, 5, 4}) {
  ModelSpec s;
  s.body.counts = counts;
  s.body.spacing = 0.5;
  s.body.origin = Vec3(-1.0, 0.3, 0.7);
  s.material = {2.0, 0.3, 0.0, 1.5};
  s.material.model = model;
  return s;
}

// Severs every pair that crosses the plane x = x0 (a full planar cut).
inline EditResult cut_at_x(Model& m, Real x0) {
  std::vector<PairCut> cuts;
  for (Index a = 0; a < m.particle_count(); ++a) {
    if (!has_state(m.kind[a])) continue;
    for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e) {
      const Index b = m.pairs.neighbor[e];
      const bool a_left = m.reference_position[a].x() < x0;
      const bool b_left = m.reference_position[b].x() < x0;
      if (a_left != b_left) cuts.push_back({e, {a}});
    }
  }
  return sever_pairs(m, cuts);
}

// d = (Q - I)(xi - centre) for a rotation Q about the body's centre.
inline std::vector<Vec3> rigid_rotation(const Model& m, const Mat3& q, const Vec3& centre) {
  std::vector<Vec3> d(m.particle_count(), Vec3::Zero());
  for (Index p : m.op.rows) d[p] = (q - Mat3::Identity()) * (m.reference_position[p] - centre);
  return d;
}

inline Vec3 body_centre(const Model& m) {
  Vec3 c = Vec3::Zero();
  for (Index p : m.op.rows) c += m.reference_position[p];
  return c / static_cast<Real>(m.op.row_count());
}

}  // namespace sphcut::testing
