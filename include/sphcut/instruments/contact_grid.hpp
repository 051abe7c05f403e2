#pragma once
// A uniform cell grid on the current positions of the particles with an operator row, for
// the instruments' contact search (docs/shapes.md#instruments): one counting sort over the
// particles, then each instrument's query visits only the cells its capsule's bounding box
// overlaps, so its search costs the particles near it, not the body. With a skin s > 0 the
// grid is kept from step to step (Verlet's skin) while no particle has moved more than s
// (per coordinate) from where it was binned, and queries grow their box by s; keeping it
// costs one comparison pass over the positions instead of the sort.
// The query returns a superset of the particles inside the box, in increasing index order,
// so a search that tests each candidate exactly as the brute-force scan does finds exactly
// its contacts, in its order.
#include <array>
#include <cstdint>
#include <vector>

#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

class ContactGrid {
 public:
  // Buckets model.op.rows by x = xi + d into cubes of edge `cell` (0: the lattice spacing).
  // Particles whose position is not finite are left out (a run stops on them anyway). The
  // grid covers the positions' bounding box; when that would need more than 8 cells per
  // particle (a particle flung far), the cells grow until it does not.
  void build(const Model& model, const State& state, Real cell = 0, Real skin = 0);
  // Keeps the grid when the model's rows are the same number, the state has not been
  // through a topology change since (acceleration_valid) and every particle lies within the
  // skin of its binned position; else builds it again (with the same cell and skin, or the
  // given ones the first time). Returns whether it rebuilt.
  bool refresh(const Model& model, const State& state, Real cell = 0, Real skin = 0);
  // Appends to `out` every particle of the grid whose position lies in the box [lo, hi]
  // (and others of the same cells), in increasing index order; `out` is cleared first.
  void candidates(const Vec3& lo, const Vec3& hi, std::vector<Index>& out) const;
  Real skin() const { return skin_; }
  // How often build ran (refresh's rebuilds included).
  std::int64_t builds() const { return builds_; }
  bool empty() const { return particles_.empty(); }
  Index cell_count() const { return static_cast<Index>(start_.empty() ? 0 : start_.size() - 1); }

 private:
  // The cell coordinate of x along axis k, clamped to the grid: floor((x - origin) / cell)
  // is monotone in x (subtraction and division round monotonically), so a position inside
  // a box has its cell inside the box's cell range.
  Index coordinate(Real x, int k) const;

  Real cell_ = 1, cell_asked_ = 0, skin_ = 0;
  std::int64_t builds_ = 0;
  std::vector<Vec3> binned_;    // (rows) the positions binned, for refresh
  Vec3 origin_ = Vec3::Zero();  // the positions' least corner
  Vec3 top_ = Vec3::Zero();     // and their greatest
  std::array<Index, 3> dims_{0, 0, 0};
  std::vector<Index> start_;      // (cells + 1) into particles_
  std::vector<Index> particles_;  // (particles in the grid) by cell, increasing in each
  std::vector<Index> cell_of_;    // (rows) scratch: each row's cell, -1 if not finite
};

}  // namespace sphcut
