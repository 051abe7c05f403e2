#include "energy_cell_rules.hpp"

#include <Eigen/Dense>

#include "sphcut/core/model.hpp"

namespace sphcut {

std::optional<OddImage> odd_image(const Model& model, Index ghost) {
  const Lattice& lat = model.lattice;
  Int3 g = lat.coord_of(ghost);
  Real sign = 1;
  Vec3 constant = Vec3::Zero();
  for (int axis = 0; axis < 3; ++axis) {
    const Index n = lat.body.counts[axis];
    if (g[axis] >= 0 && g[axis] < n) continue;
    const int face = g[axis] < 0 ? 2 * axis : 2 * axis + 1;
    const FaceCondition& condition = model.spec.boundaries.faces[face];
    if (condition.type != FaceType::Fixed) return std::nullopt;
    Int3 image = g;
    image[axis] = g[axis] < 0 ? -1 - g[axis] : 2 * n - 1 - g[axis];
    const Vec3 foot = 0.5 * (lat.position_of(g) + lat.position_of(image));
    constant += sign * 2.0 * condition.displacement.at(foot);
    sign = -sign;
    g = image;
  }
  if (!lat.is_material(g) || !has_state(model.kind[lat.index_of(g)])) return std::nullopt;
  return OddImage{lat.index_of(g), sign, constant};
}

bool severed_from(const Model& model, Index c, Index m) {
  for (Index e = model.pairs.offsets[c]; e < model.pairs.offsets[c + 1]; ++e)
    if (model.pairs.neighbor[e] == m) return model.pairs.severed[e] != 0;
  return false;
}

Mat3 gradient_correction(const Mat3& moment) {
  const Eigen::FullPivLU<Mat3> lu(moment);
  if (lu.rank() == 3) return lu.inverse().transpose();
  return Eigen::CompleteOrthogonalDecomposition<Mat3>(moment).pseudoInverse().transpose();
}

}  // namespace sphcut
