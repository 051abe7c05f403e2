#pragma once
// A cell list on CURRENT particle positions with a Verlet skin, for point queries among
// moving particles (thesis 4.2 used cells of the reference positions, which misses
// particles that moved far; these are rebuilt instead). The density field used it for its
// gather; it now scatters each particle onto the grid and needs no particle structure. Particles
// are binned by where they were at the last build; as long as none has moved more than skin/2
// since, a query box widened by skin/2 still finds every particle now inside the unwidened box, so
// the list stays valid without rebuilding.
#include <cstdint>
#include <utility>
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

class PointCells {
 public:
  // Bins the particles p with include[p] != 0 by positions[p] into cubic cells of edge
  // min_cell_size, or larger if the bounding box would need more than max(8 members,
  // 4096) cells (far-apart particles must not allocate an unbounded grid). Members are
  // sorted by cell (x fastest) and, within a cell, by particle index: a fixed order.
  void build(const std::vector<Vec3>& positions, const std::vector<std::uint8_t>& include,
             Real min_cell_size);
  // Copies the members' current positions into member order (x(), y(), z()).
  void refresh(const std::vector<Vec3>& positions);
  // The largest distance, squared, of a member from where it was binned.
  Real max_drift_squared(const std::vector<Vec3>& positions) const;

  // The cells along `axis` that hold binned coordinates in [lo, hi]: [first, last], empty
  // when last < first.
  std::pair<Index, Index> cell_range(int axis, Real lo, Real hi) const;
  Index cell_index(Index cx, Index cy, Index cz) const {
    return cx + cells_[0] * (cy + cells_[1] * cz);
  }
  // Members of cells [first, last) in linear order are members [cell_start(first),
  // cell_start(last)).
  Index cell_start(Index cell) const { return cell_start_[cell]; }

  Index member_count() const { return static_cast<Index>(member_.size()); }
  Real cell_size() const { return cell_size_; }
  const Int3& cells() const { return cells_; }
  const std::vector<Index>& members() const { return member_; }
  const Real* x() const { return x_.data(); }
  const Real* y() const { return y_.data(); }
  const Real* z() const { return z_.data(); }

 private:
  Vec3 origin_ = Vec3::Zero();
  Real cell_size_ = 1;
  Int3 cells_{0, 0, 0};
  std::vector<Index> cell_start_;      // (cells + 1) CSR offsets into the members
  std::vector<Index> member_;          // (members) particle index, by cell then index
  std::vector<Vec3> binned_position_;  // (members) position at the last build
  std::vector<Real> x_, y_, z_;        // (members) current position, by refresh()
};

}  // namespace sphcut
