#pragma once
// Collision of the blade with the body's current geometry: thesis 3.3.1 generates cut
// surfaces only while "the scalpel is inside the organ", which its framework's collision
// detection decided. Here the body is the union of balls of one radius around the
// counted (material) particles at their current positions x = xi + d, so a body that has
// sagged, stretched or been pulled apart is met where it is now, not where it started.
#include <array>
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/cutting/scalpel.hpp"

namespace sphcut {

// dx sqrt(3) / 2, half the diagonal of a lattice cell: the ball of this radius around a
// particle contains its whole cell of volume dx^3, so on the undeformed lattice the balls
// cover the body up to its surface (half a spacing outside the outer particles) and
// contact starts at most (sqrt 3 - 1) / 2 dx ~ 0.37 dx outside a face.
Real default_contact_radius(Real dx);

// Fixed-radius proximity queries against a snapshot of particle positions. Build a new one
// whenever the positions change (cheap: O(n log n) for n counted particles).
//
// The search structure is a uniform hash grid with cell edge = radius, written here by
// hand: every query is "anything within one fixed radius", and on a (deformed) lattice of
// a few thousand to 1e5 points a grid answers it by looking at a few cells. Debian 12 does
// package nanoflann (libnanoflann-dev 1.4.3), but its kd-tree is built for k-nearest and
// variable-radius queries on arbitrary point sets; the grid is about 50 lines and keeps a
// dependency out of the library and its installed CMake package.
class BodyProximity {
 public:
  // positions: (particles) current positions; counted: (particles) non-zero for the
  // particles that make up the body (material and hybrid, not ghosts); radius: finite and
  // > 0. Counted positions must be finite. Throws std::invalid_argument otherwise.
  BodyProximity(const std::vector<Vec3>& positions, const std::vector<std::uint8_t>& counted,
                Real radius);

  // Whether some point of the cutting edge { tip + s edge : s in [0, blade.length] } lies
  // within `radius` (inclusive) of a counted particle. Exact: every particle that can be
  // that close is tested by its distance to the segment. pose.edge must be unit.
  bool touches(const BladePose& pose, const Blade& blade) const;
  // Whether x lies within `radius` (inclusive) of a counted particle.
  bool near(const Vec3& x) const;

  Real radius() const { return radius_; }
  std::size_t counted_count() const { return points_.size(); }

 private:
  using Cell = std::array<std::int64_t, 3>;
  struct CellHash {
    std::size_t operator()(const Cell& c) const;
  };

  Cell cell_of(const Vec3& x) const;
  // Whether a counted particle in the cells overlapping the box [lo, hi] satisfies `hit`.
  template <typename Hit>
  bool any_in_box(const Vec3& lo, const Vec3& hi, const Hit& hit) const;

  Real radius_;
  Vec3 lower_ = Vec3::Zero();  // lower corner of the counted particles' bounding box
  Vec3 upper_ = Vec3::Zero();  // upper corner
  std::vector<Vec3> points_;   // (counted) positions, grouped by cell
  std::unordered_map<Cell, std::pair<std::size_t, std::size_t>, CellHash> cells_;  // [begin, end)
};

}  // namespace sphcut
