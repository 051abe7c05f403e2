#pragma once
// A uniform cell grid on the current positions of the particles with an operator row, for
// the instruments' contact search (docs/shapes.md#instruments): built once per step (one
// counting sort, O(particles)), then each instrument's query visits only the cells its
// capsule's bounding box overlaps, so its search costs the particles near it, not the body.
// The query returns a superset of the particles inside the box, in increasing index order,
// so a search that tests each candidate exactly as the brute-force scan does finds exactly
// its contacts, in its order.
#include <array>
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
  void build(const Model& model, const State& state, Real cell = 0);
  // Appends to `out` every particle of the grid whose position lies in the box [lo, hi]
  // (and others of the same cells), in increasing index order; `out` is cleared first.
  void candidates(const Vec3& lo, const Vec3& hi, std::vector<Index>& out) const;
  bool empty() const { return particles_.empty(); }
  Index cell_count() const { return static_cast<Index>(start_.empty() ? 0 : start_.size() - 1); }

 private:
  // The cell coordinate of x along axis k, clamped to the grid: floor((x - origin) / cell)
  // is monotone in x (subtraction and division round monotonically), so a position inside
  // a box has its cell inside the box's cell range.
  Index coordinate(Real x, int k) const;

  Real cell_ = 1;
  Vec3 origin_ = Vec3::Zero();  // the positions' least corner
  Vec3 top_ = Vec3::Zero();     // and their greatest
  std::array<Index, 3> dims_{0, 0, 0};
  std::vector<Index> start_;      // (cells + 1) into particles_
  std::vector<Index> particles_;  // (particles in the grid) by cell, increasing in each
  std::vector<Index> cell_of_;    // (rows) scratch: each row's cell, -1 if not finite
};

}  // namespace sphcut
