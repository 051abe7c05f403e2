#include "sphcut/surface/point_cells.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sphcut {

void PointCells::build(const std::vector<Vec3>& positions, const std::vector<std::uint8_t>& include,
                       Real min_cell_size) {
  const Index n = static_cast<Index>(positions.size());
  member_.clear();
  binned_position_.clear();
  Vec3 lo = Vec3::Constant(0), hi = Vec3::Constant(0);
  bool any = false;
  for (Index p = 0; p < n; ++p) {
    if (!include[p]) continue;
    lo = any ? lo.cwiseMin(positions[p]) : positions[p];
    hi = any ? hi.cwiseMax(positions[p]) : positions[p];
    any = true;
    member_.push_back(p);
  }
  const Index members = static_cast<Index>(member_.size());
  origin_ = lo;
  cell_size_ = min_cell_size;
  const double max_cells = std::max(8.0 * members, 4096.0);
  for (;;) {
    double total = 1;
    for (int a = 0; a < 3; ++a) {
      total *= std::floor((hi[a] - lo[a]) / cell_size_) + 1;
    }
    if (!std::isfinite(total)) {
      throw std::invalid_argument("PointCells: the particles span too far to bin");
    }
    if (total <= max_cells) break;
    cell_size_ *= 1.25;
  }
  for (int a = 0; a < 3; ++a) {
    cells_[a] = any ? static_cast<Index>(std::floor((hi[a] - lo[a]) / cell_size_)) + 1 : 0;
  }
  const Index cell_count = cells_[0] * cells_[1] * cells_[2];

  // Counting sort by cell; stable, so members of a cell stay in particle order.
  std::vector<Index> member_cell(members);
  cell_start_.assign(cell_count + 1, 0);
  for (Index m = 0; m < members; ++m) {
    const Vec3& x = positions[member_[m]];
    Index c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = std::clamp(static_cast<Index>(std::floor((x[a] - lo[a]) / cell_size_)), Index{0},
                        cells_[a] - 1);
    }
    member_cell[m] = cell_index(c[0], c[1], c[2]);
    ++cell_start_[member_cell[m] + 1];
  }
  for (Index c = 0; c < cell_count; ++c) cell_start_[c + 1] += cell_start_[c];
  std::vector<Index> fill(cell_start_.begin(), cell_start_.end() - (cell_count > 0 ? 1 : 0));
  std::vector<Index> sorted(members);
  for (Index m = 0; m < members; ++m) sorted[fill[member_cell[m]]++] = member_[m];
  member_ = std::move(sorted);
  binned_position_.resize(members);
  for (Index m = 0; m < members; ++m) binned_position_[m] = positions[member_[m]];
}

void PointCells::refresh(const std::vector<Vec3>& positions) {
  const Index members = member_count();
  x_.resize(members);
  y_.resize(members);
  z_.resize(members);
  for (Index m = 0; m < members; ++m) {
    const Vec3& p = positions[member_[m]];
    x_[m] = p[0];
    y_[m] = p[1];
    z_[m] = p[2];
  }
}

Real PointCells::max_drift_squared(const std::vector<Vec3>& positions) const {
  Real worst = 0;
  for (Index m = 0; m < member_count(); ++m) {
    worst = std::max(worst, (positions[member_[m]] - binned_position_[m]).squaredNorm());
  }
  return worst;
}

std::pair<Index, Index> PointCells::cell_range(int axis, Real lo, Real hi) const {
  // floor is monotone, so a coordinate in [lo, hi] falls in a cell of [first, last] before
  // clamping, and clamping the range the same way as the binning keeps it there.
  const Real first = std::floor((lo - origin_[axis]) / cell_size_);
  const Real last = std::floor((hi - origin_[axis]) / cell_size_);
  const Real top = cells_[axis] - 1;
  if (last < 0 || first > top) return {0, -1};
  return {static_cast<Index>(std::max<Real>(first, 0)), static_cast<Index>(std::min(last, top))};
}

}  // namespace sphcut
