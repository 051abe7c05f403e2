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
// Grid points gather from a cell list on current positions (point_cells.hpp; rebuilt when
// a particle has moved skin/2 since the last build, when the mask changes and on a refit)
// and sum the particles in cell order, one grid line (fixed j, k) at a time: the result
// of a point does not depend on which other points are computed with it or on the thread
// count. A refit may change the spacing (the body's longest side always spans
// `resolution` cells).
#include <cstdint>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/surface/display_kernel.hpp"
#include "sphcut/surface/point_cells.hpp"
#include "sphcut/surface/scalar_grid.hpp"

namespace sphcut {

enum class DensityUpdateMode : std::uint8_t {
  // Every update recomputes every grid point.
  Full,
  // Thesis 4.2 (mode b): only particles that moved more than move_tolerance since they
  // last caused a recompute, or whose mask changed, cause one: of the grid points within
  // R + move_tolerance of where they were then and within R of where they are now. Every
  // value is then the exact density of the particles displaced by at most move_tolerance.
  MovedParticles,
  // Thesis 5.2 (mode c): only the points whose previous value lay within iso +- iso_band
  // are recomputed (plus those a mask change touches), with a full pass every full_every
  // updates and after any refit. Points outside the band may lag until the next full pass.
  NearIso,
};

const char* to_string(DensityUpdateMode mode);

struct DensityFieldSettings {
  DisplayKernelKind kernel = DisplayKernelKind::Cone;  // see display_kernel.hpp for why
  Real support_ratio = 1.5;                            // R / dx
  Index resolution = 20;   // cells across the body's longest side (thesis 5.1: 20); the
                           // padding (R and the slack) comes on top
  Index slack_cells = 2;   // cells beyond R on each side; >= 2 so that a body can move
                           // by at least one cell before the grid is refitted
  Index shrink_cells = 3;  // refit when a side has this many cells more slack than needed
  Real skin_ratio = 0.5;   // cell-list skin / dx: rebuilt when a particle moved skin/2
  Real iso = 0.8;          // fraction of the rest density (thesis 5.1); mode NearIso only
  DensityUpdateMode mode = DensityUpdateMode::Full;
  Real move_tolerance = 0.001;  // mode MovedParticles: in units of dx (thesis 5.2: 0.001)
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
  bool cells_rebuilt = false;
  bool refitted = false;
  bool full = false;  // every point recomputed
};

class DensityField {
 public:
  // dx: lattice spacing; masses are dx^3 (rho_init = 1), R = support_ratio * dx.
  // Throws std::invalid_argument for bad settings or dx.
  DensityField(const DensityFieldSettings& settings, Real dx);

  // Brings the field up to date with the particles' current positions (particles) and
  // contributes (particles; non-zero: material and hybrid, has_state(kind); ghosts never).
  // The first update, and any with a different particle count, is full. No contributing
  // particle gives an empty grid (0 points). Throws std::invalid_argument for a size
  // mismatch, a non-finite position (naming the particle) or a grid that would exceed
  // 2^28 points; the field is then left as it was.
  const ScalarGrid& update(const std::vector<Vec3>& positions,
                           const std::vector<std::uint8_t>& contributes);

  const ScalarGrid& grid() const { return grid_; }
  const DensityUpdateStatistics& last_update() const { return last_; }
  Index update_count() const { return updates_; }
  Index refit_count() const { return refits_; }
  const DensityFieldSettings& settings() const { return settings_; }
  const DisplayKernel& kernel() const { return kernel_; }
  Real particle_mass() const { return mass_; }
  Real rest_density() const { return 1.0; }
  Real iso_value() const { return settings_.iso * rest_density(); }

 private:
  bool needs_refit(const Vec3& lo, const Vec3& hi) const;
  void fit_grid(const Vec3& lo, const Vec3& hi);
  void recompute_all();
  void recompute_marked_and_band(bool use_band);
  void mark_balls();
  bool line_has_band_point(Index line) const;
  // Recomputes points i_begin <= i < i_end of grid line `line` (= j + ny k).
  void compute_run(Index line, Index i_begin, Index i_end);

  DensityFieldSettings settings_;
  Real dx_;
  Real mass_;  // dx^3
  DisplayKernel kernel_;
  Real skin_;

  ScalarGrid grid_;
  PointCells cells_;
  std::vector<std::uint8_t> previous_mask_;  // (particles) contributes of the last update
  std::vector<std::uint8_t> current_mask_;   // (particles) scratch: this update's, 0 or 1
  std::vector<Vec3> recorded_position_;      // (particles) MovedParticles: last contribution
  std::vector<Vec3> full_pass_position_;     // (particles) NearIso: at the last full pass
  std::vector<Real> drift_since_full_;       // (particles) NearIso: max distance from it
  struct Ball {
    Vec3 centre;
    Real radius;
  };
  std::vector<Ball> balls_;                 // (touched regions) points to recompute
  std::vector<std::uint8_t> marked_;        // (grid points) 1: recompute this update
  std::vector<std::uint8_t> line_marked_;   // (grid lines j + ny k) some point marked
  std::vector<std::uint8_t> line_in_band_;  // (grid lines) NearIso: some value in the band
  std::vector<Index> lines_;                // scratch: lines to visit
  std::vector<Index> plane_start_;          // scratch: (z-planes + 1) CSR into plane_balls_
  std::vector<Index> plane_balls_;          // scratch: balls touching each z-plane
  std::vector<Index> plane_fill_;           // scratch
  Index updates_ = 0;
  Index refits_ = 0;
  Index updates_since_full_ = 0;
  DensityUpdateStatistics last_;
};

}  // namespace sphcut
