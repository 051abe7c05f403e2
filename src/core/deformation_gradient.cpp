#include "sphcut/core/deformation_gradient.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <optional>

#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/variational_operator.hpp"

namespace sphcut {
namespace {

// The odd image of a fixed-face ghost and the severed-pair test: the same rules as
// variational_operator.cpp's (kept in step with them; the linear-limit test of
// nonlinear_force_test.cpp compares the two to round-off, cuts and clamps included).
struct OddImage {
  Index particle;
  Real sign;
  Vec3 constant;
};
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

// The corrected gradient weights (as variational_operator.cpp): the pseudo-inverse on a
// stencil spanning fewer than 3 dimensions.
Mat3 gradient_correction(const Mat3& moment) {
  const Eigen::FullPivLU<Mat3> lu(moment);
  if (lu.rank() == 3) return lu.inverse().transpose();
  return Eigen::CompleteOrthogonalDecomposition<Mat3>(moment).pseudoInverse().transpose();
}

}  // namespace

std::size_t DeformationStencil::memory_bytes() const {
  return cells.capacity() * sizeof(Index) + cell_of.capacity() * sizeof(Index) +
         offsets.capacity() * sizeof(Index) + entries.capacity() * sizeof(StencilEntry) +
         entry_cell.capacity() * sizeof(Index) + incidence_offsets.capacity() * sizeof(Index) +
         incidences.capacity() * sizeof(StencilIncidence);
}

DeformationStencil compile_deformation_stencil(const Model& model) {
  DeformationStencil s;
  const Index n = model.particle_count();
  const M5Kernel kernel(model.smoothing_length);
  const Real volume = model.particle_volume;
  const Real hourglass = variational_hourglass_stiffness * model.lame.mu;
  s.cell_of.assign(n, -1);
  s.offsets.push_back(0);
  for (Index c = 0; c < n; ++c) {
    if (!has_state(model.kind[c])) continue;
    s.cell_of[c] = s.cell_count();
    s.cells.push_back(c);
    const Vec3& xc = model.reference_position[c];
    const std::size_t first = s.entries.size();
    Real kernel_sum = volume * kernel.value(0);
    Mat3 moment = Mat3::Zero();
    for (Index e = model.pairs.offsets[c]; e < model.pairs.offsets[c + 1]; ++e) {
      if (model.pairs.severed[e]) continue;
      const Index b = model.pairs.neighbor[e];
      StencilEntry entry;
      entry.particle = b;
      entry.constant = Vec3::Zero();
      if (!has_state(model.kind[b])) {
        const std::optional<OddImage> image = odd_image(model, b);
        if (!image || severed_from(model, c, image->particle)) continue;
        entry.particle = image->particle;
        entry.sign = image->sign;
        entry.constant = image->constant;
      }
      const Vec3 r = model.reference_position[b] - xc;
      entry.offset = r;
      entry.gradient = volume * kernel.gradient(-r);
      entry.hourglass = volume * kernel.value(r.norm());
      moment += r * entry.gradient.transpose();
      kernel_sum += entry.hourglass;
      s.entries.push_back(entry);
    }
    const Mat3 correction = gradient_correction(moment);
    for (std::size_t k = first; k < s.entries.size(); ++k) {
      StencilEntry& entry = s.entries[k];
      entry.gradient = correction * entry.gradient;
      entry.hourglass =
          hourglass * volume * (entry.hourglass / kernel_sum) / entry.offset.squaredNorm();
      s.entry_cell.push_back(s.cell_count() - 1);
    }
    s.offsets.push_back(static_cast<Index>(s.entries.size()));
  }
  // Incidences, counted then filled in increasing entry order (a fixed summation order:
  // the forces are the same to the bit for any thread count).
  s.incidence_offsets.assign(n + 1, 0);
  for (std::size_t e = 0; e < s.entries.size(); ++e) {
    ++s.incidence_offsets[s.cells[s.entry_cell[e]] + 1];
    ++s.incidence_offsets[s.entries[e].particle + 1];
  }
  for (Index p = 0; p < n; ++p) s.incidence_offsets[p + 1] += s.incidence_offsets[p];
  s.incidences.resize(s.incidence_offsets[n]);
  std::vector<Index> fill(s.incidence_offsets.begin(), s.incidence_offsets.end() - 1);
  for (std::size_t e = 0; e < s.entries.size(); ++e) {
    const Index entry = static_cast<Index>(e);
    s.incidences[fill[s.cells[s.entry_cell[e]]]++] = {entry, -1.0};
    s.incidences[fill[s.entries[e].particle]++] = {entry, s.entries[e].sign};
  }
  return s;
}

Mat3 displacement_gradient(const DeformationStencil& s, Index c, const std::vector<Vec3>& d,
                           bool with_constant) {
  Mat3 g = Mat3::Zero();
  for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e)
    g += entry_difference(s, c, e, d, with_constant) * s.entries[e].gradient.transpose();
  return g;
}

}  // namespace sphcut
