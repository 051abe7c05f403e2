#include "sphcut/instruments/contact_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "sphcut/core/model.hpp"

namespace sphcut {

Index ContactGrid::coordinate(Real x, int k) const {
  const Real c = std::floor((x - origin_[k]) / cell_);
  if (!(c > 0)) return 0;  // also NaN
  const Real last = static_cast<Real>(dims_[static_cast<std::size_t>(k)] - 1);
  return static_cast<Index>(std::min(c, last));
}

void ContactGrid::build(const Model& model, const State& state, Real cell, Real skin) {
  if (!(cell >= 0) || !std::isfinite(cell))
    throw std::invalid_argument("ContactGrid: cell = " + std::to_string(cell) + ": must be >= 0");
  if (!(skin >= 0) || !std::isfinite(skin))
    throw std::invalid_argument("ContactGrid: skin = " + std::to_string(skin) + ": must be >= 0");
  ++builds_;
  cell_asked_ = cell;
  skin_ = skin;
  cell_ = cell > 0 ? cell : model.lattice.body.spacing;
  const std::vector<Index>& rows = model.op.rows;
  Vec3 lo = Vec3::Constant(std::numeric_limits<Real>::infinity());
  Vec3 hi = -lo;
  Index finite = 0;
  for (Index p : rows) {
    const Vec3 x = model.reference_position[p] + state.displacement[p];
    if (!x.allFinite()) continue;
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
    ++finite;
  }
  particles_.clear();
  start_.assign(1, 0);
  dims_ = {0, 0, 0};
  if (finite == 0) return;
  origin_ = lo;
  top_ = hi;
  // At most 8 cells per particle (and at least 1 per axis).
  const Real budget = 8.0 * static_cast<Real>(finite) + 1;
  for (;;) {
    Real cells = 1;
    for (int k = 0; k < 3; ++k) cells *= std::floor((hi[k] - lo[k]) / cell_) + 1;
    if (cells <= budget) break;
    cell_ *= 2;
  }
  for (int k = 0; k < 3; ++k)
    dims_[static_cast<std::size_t>(k)] =
        static_cast<Index>(std::floor((hi[k] - lo[k]) / cell_)) + 1;
  const Index cells = dims_[0] * dims_[1] * dims_[2];
  start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  cell_of_.resize(rows.size());
  binned_.resize(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Vec3 x = model.reference_position[rows[r]] + state.displacement[rows[r]];
    binned_[r] = x;
    if (!x.allFinite()) {
      cell_of_[r] = -1;
      continue;
    }
    const Index c =
        (coordinate(x.z(), 2) * dims_[1] + coordinate(x.y(), 1)) * dims_[0] + coordinate(x.x(), 0);
    cell_of_[r] = c;
    ++start_[static_cast<std::size_t>(c) + 1];
  }
  for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  particles_.resize(static_cast<std::size_t>(finite));
  std::vector<Index> fill(start_.begin(), start_.end() - 1);
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (cell_of_[r] >= 0) particles_[static_cast<std::size_t>(fill[cell_of_[r]]++)] = rows[r];
}

bool ContactGrid::refresh(const Model& model, const State& state, Real cell, Real skin) {
  const std::vector<Index>& rows = model.op.rows;
  bool keep = builds_ > 0 && state.acceleration_valid && binned_.size() == rows.size();
  for (std::size_t r = 0; keep && r < rows.size(); ++r) {
    const Vec3 x = model.reference_position[rows[r]] + state.displacement[rows[r]];
    // Also false for a position that is not finite (or was not): rebuilt, left out.
    keep = (x - binned_[r]).cwiseAbs().maxCoeff() <= skin_;
  }
  if (keep) return false;
  if (builds_ > 0) {
    cell = cell_asked_;
    skin = skin_;
  }
  build(model, state, cell, skin);
  return true;
}

void ContactGrid::candidates(const Vec3& lo_in, const Vec3& hi_in, std::vector<Index>& out) const {
  out.clear();
  // A particle within the skin of its binned position: its binned one lies in the grown box
  // (the relative part of the margin absorbs the round-off of the comparisons).
  const Vec3 grow = Vec3::Constant(skin_ > 0 ? skin_ * (1 + 1e-9) + 1e-12 * cell_ : 0);
  const Vec3 lo = lo_in - grow, hi = hi_in + grow;
  if (particles_.empty()) return;
  // A box wholly outside the grid's bounding box holds none of its positions.
  for (int k = 0; k < 3; ++k)
    if (hi[k] < origin_[k] || lo[k] > top_[k]) return;
  const Index x0 = coordinate(lo.x(), 0), x1 = coordinate(hi.x(), 0);
  const Index y0 = coordinate(lo.y(), 1), y1 = coordinate(hi.y(), 1);
  const Index z0 = coordinate(lo.z(), 2), z1 = coordinate(hi.z(), 2);
  for (Index z = z0; z <= z1; ++z)
    for (Index y = y0; y <= y1; ++y) {
      const Index row = (z * dims_[1] + y) * dims_[0];
      out.insert(out.end(), particles_.begin() + start_[static_cast<std::size_t>(row + x0)],
                 particles_.begin() + start_[static_cast<std::size_t>(row + x1 + 1)]);
    }
  std::sort(out.begin(), out.end());
}

}  // namespace sphcut
