#pragma once
// The organ's density field (thesis 2.1.3, Eq. 2.8), rho(x) = sum_b m_b W(x - x_b), on the
// CURRENT particle positions, sampled on a grid of points for marching cubes, and kept up
// to date incrementally (thesis 4.2 and 5.2).
//
// The grid covers the bounding box of the contributing particles padded by the support R
// and a slack of a few cells, so its outer points lie farther than R from every particle
// (the field is exactly 0 there and the iso-surface is closed). It stays fixed between
// updates (the incremental modes need it) and is refitted, with a full recompute, when a
// particle comes within R + one spacing of its edge or when it has become more than
// shrink_cells too large on a side.
//
// Each contributing particle scatters m_b W(x - x_b) onto the grid points within R of its
// CURRENT position (its footprint: a ball of about (4/3) pi (R / spacing)^3 points), so no
// particle neighbour structure is needed and none can go stale. The grid is split into
// z-slabs, each owned by one thread, and every thread visits the particles in index order:
// each point sums its particles in index order, whatever the thread count and whichever
// other points are computed with it, so a recomputed point equals what Full gives with the
// same positions (and weights) bit for bit. NearIso zeroes the points to recompute and
// re-scatters only the particles whose footprint meets one of them (found through marked
// blocks of 8^3 points and marked 4-point segments of each grid line); MovedParticles
// scatters the moved particles' old terms negated and their new ones, so its cost is that
// of the moved particles alone (and its values differ from Full's by rounding).
// Measured (density_field_benchmark, 97k particles, 139^3 points, cone): a full update
// ~71 ms on 1 thread and ~42 ms on 2, against ~330 ms for the earlier gather from a cell
// list. A refit may change the spacing (the body's longest side always spans
// `resolution` cells).
#include <cstdint>
#include <utility>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/display_kernel.hpp"
#include "sphcut/surface/grid_changes.hpp"
#include "sphcut/surface/scalar_grid.hpp"

namespace sphcut {

enum class DensityUpdateMode : std::uint8_t {
  // Every update recomputes every grid point.
  Full,
  // Thesis 4.2 (mode b): only particles that moved more than move_tolerance since they
  // were last recorded, whose weight changed by more than move_tolerance (relative) since
  // then, or whose mask changed, are updated: their recorded term is subtracted from the
  // points within R of where they were recorded and their current term added within R of
  // where they are. Every value is then the density of the particles displaced by at most
  // move_tolerance and weighted within move_tolerance (relative) of their current weights,
  // up to the rounding of those additions (a few ulps of the value per update). When
  // more terms would change than a full pass adds, the update is a full pass.
  MovedParticles,
  // Thesis 5.2 (mode c): only the points whose previous value lay within iso +- iso_band
  // are recomputed (plus those a mask change touches), with a full pass every full_every
  // updates and after any refit. Points outside the band may lag until the next full pass.
  // A particle whose weight changed by more than move_tolerance (relative) since the last
  // full pass is handled like a mask change: every point that may hold it is recomputed.
  NearIso,
};

const char* to_string(DensityUpdateMode mode);

struct DensityFieldSettings {
  DisplayKernelKind kernel = DisplayKernelKind::Cone;  // see display_kernel.hpp for why
  Real support_ratio = 1.5;                            // R / dx, at most max_support_ratio
  static constexpr Real max_support_ratio = 4;
  Index resolution = 20;   // cells across the body's longest side (thesis 5.1: 20); the
                           // padding (R and the slack) comes on top
  Index slack_cells = 2;   // cells beyond R on each side; >= 2 so that a body can move
                           // by at least one cell before the grid is refitted
  Index shrink_cells = 3;  // refit when a side has this many cells more slack than needed
  Real iso = 0.8;          // fraction of the rest density (thesis 5.1); mode NearIso only
  DensityUpdateMode mode = DensityUpdateMode::Full;
  Real move_tolerance = 0.001;  // modes MovedParticles and NearIso: in units of dx
                                // (thesis 5.2: 0.001) for moves, relative for weights
  // Mode NearIso, in units of the rest density. The thesis (5.2) used 0.19, but the default
  // kernel's interior dips to 0.938 (display_kernel.hpp), so 0.8 + 0.19 takes in much of
  // the interior: a resting 46^3 lattice on 2.1M points had 482k points in that band
  // (844k recomputed with the runs merged), 81k in 0.8 +- 0.12.
  Real iso_band = 0.12;
  Index full_every = 10;  // mode NearIso: a full pass every this many updates (5.2)
};

// Throws std::invalid_argument naming the field and its value when it is not usable.
void validate(const DensityFieldSettings& settings);

struct DensityUpdateStatistics {
  Index points_recomputed = 0;
  Index particles_moved = 0;  // MovedParticles: particles that caused a recompute
  Index mask_changes = 0;     // particles that started or stopped contributing
  Index weight_changes = 0;   // incremental modes: contributing particles whose weight
                              // changed by more than move_tolerance (relative)
  bool refitted = false;
  bool full = false;  // every point recomputed
};

class DensityField {
 public:
  // dx: lattice spacing; masses are weight * dx^3 (rho_init = 1), R = support_ratio * dx.
  // Throws std::invalid_argument for bad settings or dx.
  DensityField(const DensityFieldSettings& settings, Real dx);

  // Brings the field up to date with the particles' current positions (particles) and
  // contributes (particles; non-zero: material and hybrid, has_state(kind); ghosts never).
  // weights (particles, optional): particle b's mass is weights[b] * dx^3, e.g. its current
  // volume over dx^3; without them every weight is 1 (Eq. 2.8 with m_b = V_b rho_init).
  // The first update, and any with a different particle count, is full. No contributing
  // particle gives an empty grid (0 points). Throws std::invalid_argument for a size
  // mismatch, a non-finite position or a non-finite or negative weight (naming the
  // particle) or a grid that would exceed 2^28 points; the field is then left as it was.
  const ScalarGrid& update(const std::vector<Vec3>& positions,
                           const std::vector<std::uint8_t>& contributes,
                           const std::vector<Real>* weights = nullptr);

  const ScalarGrid& grid() const { return grid_; }
  // The points the last update may have changed (all of them after a full pass or a refit).
  const GridChanges& changes() const { return changes_; }
  const DensityUpdateStatistics& last_update() const { return last_; }
  Index update_count() const { return updates_; }
  Index refit_count() const { return refits_; }
  const DensityFieldSettings& settings() const { return settings_; }
  const DisplayKernel& kernel() const { return kernel_; }
  Real particle_mass() const { return mass_; }  // of weight 1
  Real rest_density() const { return 1.0; }
  Real iso_value() const { return settings_.iso * rest_density(); }

 private:
  bool needs_refit(const Vec3& lo, const Vec3& hi) const;
  void fit_grid(const Vec3& lo, const Vec3& hi);
  void gather_members(const std::vector<Vec3>& positions);
  void recompute_all();
  void recompute_marked_and_band();
  void mark_balls();
  void mark_band();
  void summarise_marks();
  bool line_has_band_point(Index line) const;
  // Planes [first, last) of thread `thread` of `threads`, balanced by plane_work_.
  std::pair<Index, Index> slab(int thread, int threads) const;
  // Particles as the scatter reads them: positions by axis and factor = weight * mass
  // (times the cone's constant for the cone).
  struct Sources {
    std::vector<Real> x, y, z, factor;
    void clear();
    void push(const Vec3& position, Real source_factor);
    Index size() const { return static_cast<Index>(x.size()); }
  };
  Real factor_of(Real weight) const;
  // plane_work_ from the z of `sources`: the work of each plane is about the number of
  // sources centred on it.
  void balance_planes(const Sources& sources);
  // Adds the terms of every source to the points of planes [k_begin, k_end); only to
  // marked points (and only from sources whose footprint meets a marked block) if masked.
  // Unmasked, marks the points it adds to in `touched` when given.
  void scatter(const Sources& sources, Index k_begin, Index k_end, bool masked,
               GridChanges* touched = nullptr);
  // MovedParticles between full passes: takes the moved sources' old terms out and adds
  // their new ones (deltas_, old then new per particle, in particle order).
  void apply_deltas();

  DensityFieldSettings settings_;
  Real dx_;
  Real mass_;  // dx^3
  DisplayKernel kernel_;

  ScalarGrid grid_;
  std::vector<Real> grid_x_, grid_y_, grid_z_;  // (points per axis) point coordinates
  Sources members_;  // the contributing particles in index order, current positions
  Sources deltas_;   // MovedParticles: each moved particle's old term (negative) and new one
  GridChanges changes_;
  std::vector<Real> weight_;                 // (particles) this update's weights
  bool unit_weights_ = false;                // weight_ holds ones (no weights given)
  std::vector<std::uint8_t> previous_mask_;  // (particles) contributes of the last update
  std::vector<std::uint8_t> current_mask_;   // (particles) scratch: this update's, 0 or 1
  std::vector<std::vector<Index>> changed_;  // (threads) scratch: MovedParticles' changes
  std::vector<Vec3> recorded_position_;      // (particles) MovedParticles: last contribution
  std::vector<Real> recorded_weight_;        // (particles) weight then (NearIso: at the
                                             // last full pass or reset)
  std::vector<Vec3> full_pass_position_;     // (particles) NearIso: at the last full pass
  std::vector<Real> drift_since_full_;       // (particles) NearIso: max distance from it
  struct Ball {
    Vec3 centre;
    Real radius;
  };
  std::vector<Ball> balls_;                   // (touched regions) points to recompute
  std::vector<std::uint8_t> marked_;          // (grid points) 1: recompute this update
  std::vector<Index> line_first_;             // (grid lines j + ny k) first marked i, or nx
  std::vector<Index> line_last_;              // (grid lines) last marked i, or -1
  std::vector<std::uint8_t> line_in_band_;    // (grid lines) NearIso: some value in the band
  Int3 blocks_{0, 0, 0};                      // blocks of block_size^3 points per axis
  std::vector<std::uint8_t> block_marked_;    // (blocks, x fastest) some point marked
  Index segments_ = 0;                        // segments of segment_size points per line
  std::vector<std::uint8_t> segment_marked_;  // (lines x segments_) some point marked
  std::vector<Index> plane_work_;             // scratch: (z-planes + 1) prefix sums of work
  std::vector<Index> plane_start_;            // scratch: (z-planes + 1) CSR into plane_balls_
  std::vector<Index> plane_balls_;            // scratch: balls touching each z-plane
  std::vector<Index> plane_fill_;             // scratch
  Index marked_count_ = 0;
  Index updates_ = 0;
  Index refits_ = 0;
  Index updates_since_full_ = 0;
  DensityUpdateStatistics last_;
};

}  // namespace sphcut
