#include "sphcut/surface/density_field.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphcut/core/compiled_operator.hpp"

namespace sphcut {
namespace {

using Mask = std::vector<std::uint8_t>;

// An n^3 lattice of spacing dx with its first particle at `corner`.
std::vector<Vec3> lattice(int n, double dx, const Vec3& corner = Vec3::Zero()) {
  std::vector<Vec3> x;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) x.push_back(corner + dx * Vec3(i, j, k));
  return x;
}

// Thesis Eq. 2.8 by brute force, O(points x particles), particles in index order, masses
// weight * particle_mass.
std::vector<double> brute_force(const DensityField& field, const std::vector<Vec3>& x,
                                const Mask& mask, const std::vector<double>* weights = nullptr) {
  const GridGeometry& g = field.grid().geometry;
  std::vector<double> rho(g.point_count(), 0.0);
  for (Index k = 0; k < g.points[2]; ++k)
    for (Index j = 0; j < g.points[1]; ++j)
      for (Index i = 0; i < g.points[0]; ++i) {
        const Vec3 p = g.point(i, j, k);
        double sum = 0;
        for (std::size_t b = 0; b < x.size(); ++b)
          if (mask[b])
            sum += (weights ? (*weights)[b] : 1.0) * field.particle_mass() *
                   field.kernel().value((p - x[b]).norm());
        rho[g.index(i, j, k)] = sum;
      }
  return rho;
}

// Largest |field - brute force| over the grid. The two sum the same terms in different
// orders (and square distances with different groupings): rounding of ~30 terms of size
// <= 1, so anything above 1e-12 is a missing or wrong term.
double max_error_vs_brute_force(const DensityField& field, const std::vector<Vec3>& x,
                                const Mask& mask, const std::vector<double>* weights = nullptr) {
  const std::vector<double> expected = brute_force(field, x, mask, weights);
  double worst = 0;
  for (std::size_t p = 0; p < expected.size(); ++p)
    worst = std::max(worst, std::abs(field.grid().values[p] - expected[p]));
  return worst;
}

void expect_outer_points_zero(const ScalarGrid& grid) {
  const GridGeometry& g = grid.geometry;
  ASSERT_GT(g.point_count(), 0);
  for (Index k = 0; k < g.points[2]; ++k)
    for (Index j = 0; j < g.points[1]; ++j)
      for (Index i = 0; i < g.points[0]; ++i) {
        const bool outer = i == 0 || j == 0 || k == 0 || i == g.points[0] - 1 ||
                           j == g.points[1] - 1 || k == g.points[2] - 1;
        if (outer) {
          ASSERT_EQ(grid.values[g.index(i, j, k)], 0.0) << i << " " << j << " " << k;
        }
      }
}

DensityFieldSettings settings_for(DisplayKernelKind kernel, Index resolution,
                                  DensityUpdateMode mode = DensityUpdateMode::Full) {
  DensityFieldSettings s;
  s.kernel = kernel;
  s.resolution = resolution;
  s.mode = mode;
  return s;
}

TEST(DensityField, ValidateNamesTheFieldAndValue) {
  const auto message = [](auto edit) {
    DensityFieldSettings s;
    edit(s);
    try {
      validate(s);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  EXPECT_NE(message([](auto& s) { s.resolution = 0; }).find("resolution = 0"), std::string::npos);
  EXPECT_NE(message([](auto& s) { s.support_ratio = -1; }).find("support_ratio = -1"),
            std::string::npos);
  EXPECT_NE(message([](auto& s) { s.support_ratio = std::nan(""); }).find("support_ratio"),
            std::string::npos);
  EXPECT_NE(message([](auto& s) { s.support_ratio = 4.5; }).find("support_ratio = 4.5"),
            std::string::npos);
  EXPECT_EQ(message([](auto& s) { s.support_ratio = DensityFieldSettings::max_support_ratio; }),
            "no throw");
  EXPECT_NE(message([](auto& s) { s.iso_band = -0.1; }).find("iso_band = -0.1"), std::string::npos);
  EXPECT_NE(message([](auto& s) { s.full_every = 0; }).find("full_every = 0"), std::string::npos);
  EXPECT_NE(message([](auto& s) { s.move_tolerance = -1; }).find("move_tolerance"),
            std::string::npos);
  EXPECT_NE(message([](auto& s) { s.iso = 0; }).find("iso = 0"), std::string::npos);
  EXPECT_NE(message([](auto& s) { s.slack_cells = 1; }).find("slack_cells = 1"), std::string::npos);
  EXPECT_EQ(message([](auto&) {}), "no throw");
  EXPECT_THROW(DensityField(DensityFieldSettings{}, 0.0), std::invalid_argument);
  const DensityField field(DensityFieldSettings{}, 0.5);
  EXPECT_EQ(field.rest_density(), 1.0);
  EXPECT_EQ(field.iso_value(), 0.8);
  EXPECT_EQ(field.particle_mass(), 0.125);
}

TEST(DensityField, MatchesBruteForceOnALattice) {
  for (const DisplayKernelKind kind : {DisplayKernelKind::Cone, DisplayKernelKind::M5}) {
    const double dx = 0.5;
    const std::vector<Vec3> x = lattice(6, dx, Vec3(0.1, -0.2, 0.3));
    const Mask mask(x.size(), 1);
    DensityField field(settings_for(kind, 16), dx);
    field.update(x, mask);
    EXPECT_TRUE(field.last_update().full);
    EXPECT_TRUE(field.last_update().refitted);
    // 16 cells across the body (2.5 + dx), then ceil((2.5 + 2 R) / spacing) + 2 * 2 slack.
    EXPECT_EQ(field.grid().geometry.points[0], 27);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12) << to_string(kind);
    expect_outer_points_zero(field.grid());
    if (kind == DisplayKernelKind::Cone) {  // M5 at support_ratio 1.5 has holes
      const double centre = field.grid().values[field.grid().geometry.index(13, 13, 13)];
      EXPECT_GT(centre, 0.9) << "the interior of the lattice is near the rest density";
    }
  }
}

TEST(DensityField, MatchesBruteForceOnRandomPositionsAndMask) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> coordinate(-1.0, 2.0);
  std::vector<Vec3> x(300);
  Mask mask(x.size());
  for (std::size_t p = 0; p < x.size(); ++p) {
    x[p] = Vec3(coordinate(rng), 0.5 * coordinate(rng), coordinate(rng));
    mask[p] = rng() % 4 != 0;
  }
  for (const DisplayKernelKind kind : {DisplayKernelKind::Cone, DisplayKernelKind::M5}) {
    DensityField field(settings_for(kind, 20), 0.3);
    field.update(x, mask);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12) << to_string(kind);
    expect_outer_points_zero(field.grid());
  }
}

TEST(DensityField, MatchesBruteForceAfterSmallAndLargeMoves) {
  for (const DisplayKernelKind kind : {DisplayKernelKind::Cone, DisplayKernelKind::M5}) {
    const double dx = 0.4;
    std::vector<Vec3> x = lattice(7, dx);
    const Mask mask(x.size(), 1);
    DensityField field(settings_for(kind, 13), dx);
    field.update(x, mask);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> jitter(-1.0, 1.0);
    // Steps of 0.05 dx per axis, then one of 0.4 dx (the field keeps no particle structure
    // that could go stale: each update scatters from the current positions).
    for (int update = 0; update < 4; ++update) {
      const double amplitude = update == 3 ? 0.4 * dx : 0.05 * dx;
      for (Vec3& p : x) p += amplitude * Vec3(jitter(rng), jitter(rng), jitter(rng));
      field.update(x, mask);
      EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12) << to_string(kind) << update;
      expect_outer_points_zero(field.grid());
    }
  }
}

TEST(DensityField, GridFitsTheContributingParticles) {
  const double dx = 1.0;
  DensityFieldSettings s;  // resolution 20, slack 2, cone 1.5
  DensityField field(s, dx);
  std::vector<Vec3> x = lattice(9, dx);
  Mask mask(x.size(), 1);
  x.push_back(Vec3(100, 100, 100));  // a ghost far away does not widen the grid
  mask.push_back(0);
  field.update(x, mask);
  const GridGeometry& g = field.grid().geometry;
  // 20 cells across the body (8 dx between the outer particles + dx), then the particles'
  // box padded by R each side (11 dx: 25 cells, rounded up) and 2 slack cells each side.
  EXPECT_DOUBLE_EQ(g.spacing, 9.0 / 20);
  EXPECT_EQ(g.points[0], 30);
  EXPECT_EQ(g.points[1], 30);
  EXPECT_EQ(g.points[2], 30);
  EXPECT_NEAR(g.origin[0], 4.0 - 0.5 * 29 * g.spacing, 1e-12) << "centred on the body";
}

TEST(DensityField, RefitsWhenTheBodyMovesOutOrShrinks) {
  const double dx = 1.0;
  DensityField field(DensityFieldSettings{}, dx);
  std::vector<Vec3> x = lattice(5, dx);
  Mask mask(x.size(), 1);
  field.update(x, mask);
  EXPECT_EQ(field.refit_count(), 1);
  const double spacing = field.grid().geometry.spacing;  // 5/20 dx; margins R + 2 spacings
  // Half a spacing keeps every particle farther than R + spacing from the edge.
  for (Vec3& p : x) p.x() += 0.5 * spacing;
  field.update(x, mask);
  EXPECT_FALSE(field.last_update().refitted);
  EXPECT_EQ(field.refit_count(), 1);
  // Another 0.6 spacing brings the leading face within R + spacing of the edge.
  for (Vec3& p : x) p.x() += 0.6 * spacing;
  field.update(x, mask);
  EXPECT_TRUE(field.last_update().refitted);
  EXPECT_TRUE(field.last_update().full);
  EXPECT_EQ(field.refit_count(), 2);
  EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12);
  expect_outer_points_zero(field.grid());
  // Cutting away all but one column shrinks the padded box by far more than 3 cells.
  for (std::size_t p = 0; p < x.size(); ++p) mask[p] = p % 25 == 0;
  field.update(x, mask);
  EXPECT_TRUE(field.last_update().refitted);
  EXPECT_EQ(field.last_update().mask_changes, 120);
  EXPECT_EQ(field.grid().geometry.points, (Int3{17, 17, 33})) << "fitted to the column";
  EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12);
  expect_outer_points_zero(field.grid());
}

// Per point, |value - exact| may not exceed sum over particles within R + drift of
// m * max_slope * drift_b (each particle seen at most drift_b from where it is).
void expect_within_drift_bound(const DensityField& field, const std::vector<Vec3>& x,
                               const Mask& mask, const std::vector<double>& exact,
                               const std::vector<double>& drift, const char* what) {
  const GridGeometry& g = field.grid().geometry;
  const double radius = field.kernel().support_radius();
  const double slope = field.particle_mass() * field.kernel().max_slope();
  const double max_drift = *std::max_element(drift.begin(), drift.end());
  for (Index k = 0; k < g.points[2]; ++k)
    for (Index j = 0; j < g.points[1]; ++j)
      for (Index i = 0; i < g.points[0]; ++i) {
        const Vec3 p = g.point(i, j, k);
        double bound = 1e-12;  // rounding, as in max_error_vs_brute_force
        for (std::size_t b = 0; b < x.size(); ++b)
          if (mask[b] && (p - x[b]).norm() < radius + max_drift) bound += slope * drift[b];
        const Index at = g.index(i, j, k);
        ASSERT_LE(std::abs(field.grid().values[at] - exact[at]), bound)
            << what << " at " << i << " " << j << " " << k;
      }
}

TEST(DensityField, IncrementalModesAgreeWithFull) {
  const double dx = 0.5;
  std::vector<Vec3> x = lattice(6, dx);
  const Mask mask(x.size(), 1);
  DensityFieldSettings moved_settings =
      settings_for(DisplayKernelKind::Cone, 12, DensityUpdateMode::MovedParticles);
  moved_settings.move_tolerance = 0.01;
  moved_settings.slack_cells = 3;  // room for the motions below without a refit
  DensityFieldSettings near_settings =
      settings_for(DisplayKernelKind::Cone, 12, DensityUpdateMode::NearIso);
  near_settings.full_every = 4;
  near_settings.slack_cells = 3;
  DensityFieldSettings full_settings = settings_for(DisplayKernelKind::Cone, 12);
  full_settings.slack_cells = 3;
  DensityField full(full_settings, dx);
  DensityField moved(moved_settings, dx), near(near_settings, dx);
  const auto update_all = [&] {
    full.update(x, mask);
    moved.update(x, mask);
    near.update(x, mask);
  };
  update_all();
  EXPECT_EQ(moved.grid().values, full.grid().values);
  EXPECT_EQ(near.grid().values, full.grid().values);

  // Nothing moved: nothing recomputed by mode b, and both stay bit-identical to Full.
  update_all();
  EXPECT_EQ(moved.last_update().points_recomputed, 0);
  EXPECT_GT(near.last_update().points_recomputed, 0);
  EXPECT_LT(near.last_update().points_recomputed, full.last_update().points_recomputed / 2);
  EXPECT_EQ(moved.grid().values, full.grid().values);
  EXPECT_EQ(near.grid().values, full.grid().values);

  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  std::vector<Vec3> at_near_full_pass = x;
  std::vector<double> drift_since_full(x.size(), 0.0);
  for (int update = 2; update < 10; ++update) {
    const std::vector<double> near_before = near.grid().values;
    // Small random motions of a third of the particles (up to 0.02 dx per axis, so some
    // stay below the 0.01 dx tolerance and some do not); update 6 also displaces half the
    // body by 0.3 dx, which moves more particles than mode b updates by differences.
    for (std::size_t b = 0; b < x.size(); b += 3)
      x[b] += 0.02 * dx * Vec3(jitter(rng), jitter(rng), jitter(rng));
    if (update == 6)
      for (Vec3& p : x)
        if (p.x() > 2.4 * dx) p.z() += 0.3 * dx;
    update_all();
    ASSERT_FALSE(full.last_update().refitted) << "the test wants a fixed grid";
    EXPECT_GT(moved.last_update().particles_moved, 0);
    const std::vector<double>& exact = full.grid().values;
    EXPECT_EQ(moved.last_update().full, update == 6) << update;
    if (moved.last_update().full) {
      EXPECT_EQ(moved.grid().values, exact) << update;
    } else {
      EXPECT_LT(moved.last_update().points_recomputed, full.last_update().points_recomputed);
      // Mode b: every particle within move_tolerance of where it was last recorded.
      expect_within_drift_bound(moved, x, mask, exact,
                                std::vector<double>(x.size(), moved_settings.move_tolerance * dx),
                                "MovedParticles");
    }
    // Mode c: full passes at updates 4 and 8 are exact; points whose previous value lay in
    // the band are recomputed from the same cells as Full's, so bit-identical; the others
    // hold a particle from some update since the last full pass, within 2 D_b of where it
    // is now (D_b: its largest distance from its position at that pass).
    EXPECT_EQ(near.last_update().full, update % 4 == 0) << update;
    if (near.last_update().full) {
      EXPECT_EQ(near.grid().values, exact) << update;
      at_near_full_pass = x;
      std::fill(drift_since_full.begin(), drift_since_full.end(), 0.0);
      continue;
    }
    for (std::size_t b = 0; b < x.size(); ++b)
      drift_since_full[b] = std::max(drift_since_full[b], (x[b] - at_near_full_pass[b]).norm());
    std::vector<double> twice_drift(x.size());
    for (std::size_t b = 0; b < x.size(); ++b) twice_drift[b] = 2 * drift_since_full[b];
    expect_within_drift_bound(near, x, mask, exact, twice_drift, "NearIso");
    for (std::size_t at = 0; at < exact.size(); ++at) {
      if (std::abs(near_before[at] - near.iso_value()) <= near.settings().iso_band) {
        ASSERT_EQ(near.grid().values[at], exact[at]) << "band point " << at;
      }
    }
  }
}

TEST(DensityField, EveryModeSeesParticlesStopContributing) {
  // Cutting by converting turns material into ghosts; nothing else moves, so each mode
  // must match brute force with the new mask everywhere (mode b and c included: their
  // untouched points are exact because nothing moved).
  const double dx = 0.5;
  std::vector<Vec3> x = lattice(8, dx);
  for (const DensityUpdateMode mode :
       {DensityUpdateMode::Full, DensityUpdateMode::MovedParticles, DensityUpdateMode::NearIso}) {
    Mask mask(x.size(), 1);
    DensityField field(settings_for(DisplayKernelKind::Cone, 14, mode), dx);
    field.update(x, mask);
    field.update(x, mask);
    // A vertical slot through the middle (interior particles, density ~1: outside the
    // NearIso band) and one corner particle.
    Index removed = 0;
    for (std::size_t p = 0; p < x.size(); ++p)
      if (std::abs(x[p].x() - 1.5) < 0.1 && x[p].y() > 0.7 && x[p].y() < 2.8) {
        mask[p] = 0;
        ++removed;
      }
    mask[0] = 0;
    field.update(x, mask);
    EXPECT_EQ(field.last_update().mask_changes, removed + 1) << to_string(mode);
    EXPECT_FALSE(field.last_update().refitted);
    EXPECT_EQ(field.last_update().full, mode == DensityUpdateMode::Full);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12) << to_string(mode);
    // And back (particles may also start contributing).
    mask.assign(x.size(), 1);
    field.update(x, mask);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12) << to_string(mode);
  }
}

TEST(DensityField, NearIsoClearsWhereARemovedParticleHasBeenSinceTheFullPass) {
  // An interior particle wanders between full passes (interior points, outside the band,
  // keep its old contributions), then is removed: every point that may hold it, along
  // its whole path, must be recomputed. Nothing else moves, so then all points are exact.
  // The body is wide enough that the band-free interior of a grid line (about 14 points)
  // exceeds the gap below which runs are merged (7 points), so interior points do go stale.
  const double dx = 0.5;
  std::vector<Vec3> x = lattice(10, dx);
  Mask mask(x.size(), 1);
  DensityField field(settings_for(DisplayKernelKind::Cone, 18, DensityUpdateMode::NearIso), dx);
  field.update(x, mask);
  const std::size_t walker = 4 * 100 + 4 * 10 + 4;  // at (2, 2, 2)
  for (int update = 1; update < 5; ++update) {
    x[walker].x() += 0.3 * dx;
    field.update(x, mask);
    ASSERT_FALSE(field.last_update().full);
  }
  EXPECT_GT(max_error_vs_brute_force(field, x, mask), 1e-3) << "stale points exist";
  mask[walker] = 0;
  field.update(x, mask);
  ASSERT_FALSE(field.last_update().full);
  EXPECT_LT(max_error_vs_brute_force(field, x, mask), 1e-12);
}

TEST(DensityField, WeightsScaleTheMasses) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coordinate(-1.0, 2.0), weight(0.0, 2.0);
  std::vector<Vec3> x(250);
  std::vector<double> w(x.size());
  Mask mask(x.size());
  for (std::size_t p = 0; p < x.size(); ++p) {
    x[p] = Vec3(coordinate(rng), coordinate(rng), 0.5 * coordinate(rng));
    w[p] = p % 10 == 0 ? 0.0 : weight(rng);
    mask[p] = rng() % 5 != 0;
  }
  for (const DisplayKernelKind kind : {DisplayKernelKind::Cone, DisplayKernelKind::M5}) {
    DensityField field(settings_for(kind, 18), 0.3);
    field.update(x, mask, &w);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask, &w), 1e-12) << to_string(kind);
    expect_outer_points_zero(field.grid());
  }
  // A uniform weight 2 doubles the field exactly (a power of two scales every term).
  DensityField ones(DensityFieldSettings{}, 0.3), twos(DensityFieldSettings{}, 0.3);
  const std::vector<double> two(x.size(), 2.0);
  ones.update(x, mask);
  twos.update(x, mask, &two);
  ASSERT_EQ(ones.grid().values.size(), twos.grid().values.size());
  for (std::size_t at = 0; at < ones.grid().values.size(); ++at)
    ASSERT_EQ(twos.grid().values[at], 2 * ones.grid().values[at]) << at;
  EXPECT_GT(*std::max_element(twos.grid().values.begin(), twos.grid().values.end()), 0.0);
}

TEST(DensityField, IncrementalModesPickUpWeightChanges) {
  // Nothing moves; one interior particle and one face particle change weight (beyond the
  // tolerance), another particle by less than it. Each mode must then match brute force with
  // the new weights everywhere but near the small change, and exactly so for Full.
  const double dx = 0.5;
  const std::vector<Vec3> x = lattice(8, dx);
  const Mask mask(x.size(), 1);
  const std::size_t interior = 3 * 64 + 4 * 8 + 3, face = 2 * 64 + 3 * 8 + 0,
                    slight = 5 * 64 + 5 * 8 + 5;
  for (const DensityUpdateMode mode :
       {DensityUpdateMode::Full, DensityUpdateMode::MovedParticles, DensityUpdateMode::NearIso}) {
    DensityFieldSettings s = settings_for(DisplayKernelKind::Cone, 14, mode);
    s.move_tolerance = 0.01;
    DensityField field(s, dx);
    std::vector<double> w(x.size(), 1.0);
    field.update(x, mask, &w);
    field.update(x, mask, &w);
    w[interior] = 1.5;
    w[face] = 0.2;
    w[slight] = 1.005;  // below the 1 % tolerance
    field.update(x, mask, &w);
    EXPECT_EQ(field.last_update().full, mode == DensityUpdateMode::Full) << to_string(mode);
    if (mode != DensityUpdateMode::Full) {
      EXPECT_EQ(field.last_update().weight_changes, 2) << to_string(mode);
    }
    // The slight change may be missed: by at most its mass change times the peak of W.
    const double allowed = mode == DensityUpdateMode::Full
                               ? 1e-12
                               : 0.005 * field.particle_mass() * field.kernel().value(0) + 1e-12;
    EXPECT_LT(max_error_vs_brute_force(field, x, mask, &w), allowed) << to_string(mode);
    // Only the changed particles' neighbourhoods are recomputed (plus NearIso's band).
    if (mode == DensityUpdateMode::MovedParticles) {
      EXPECT_LT(field.last_update().points_recomputed, field.grid().geometry.point_count() / 10);
    }
    // Weights back to 1 (all beyond the tolerance now, relative to what was recorded but
    // the slight one): the field is the unweighted one again, up to the slight change.
    std::vector<double> back(x.size(), 1.0);
    field.update(x, mask, &back);
    EXPECT_LT(max_error_vs_brute_force(field, x, mask), allowed) << to_string(mode);
  }
}

TEST(DensityField, RejectsBadWeights) {
  DensityField field(DensityFieldSettings{}, 1.0);
  const std::vector<Vec3> x = lattice(3, 1.0);
  const Mask mask(x.size(), 1);
  std::vector<double> w(x.size(), 1.0);
  const std::vector<double> short_weights(x.size() - 1, 1.0);
  EXPECT_THROW(field.update(x, mask, &short_weights), std::invalid_argument);
  for (const double bad :
       {-0.5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    w[7] = bad;
    try {
      field.update(x, mask, &w);
      ADD_FAILURE() << "no throw for " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("particle 7"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(field.update_count(), 0) << "a rejected update changes nothing";
  w[7] = 0.0;  // zero is allowed: the particle adds nothing
  field.update(x, mask, &w);
  EXPECT_LT(max_error_vs_brute_force(field, x, mask, &w), 1e-12);
}

TEST(DensityField, OneAndTwoThreadsAreBitIdentical) {
  const double dx = 0.5;
  std::vector<Vec3> start = lattice(10, dx);
  for (const DensityUpdateMode mode :
       {DensityUpdateMode::Full, DensityUpdateMode::MovedParticles, DensityUpdateMode::NearIso}) {
    std::vector<std::vector<double>> result;
    for (const int threads : {1, 2}) {
      omp_set_num_threads(threads);
      std::vector<Vec3> x = start;
      Mask mask(x.size(), 1);
      DensityField field(settings_for(DisplayKernelKind::Cone, 34, mode), dx);
      std::mt19937 rng(9);
      std::uniform_real_distribution<double> jitter(-1.0, 1.0);
      std::vector<double> w(x.size(), 1.0);
      for (int update = 0; update < 5; ++update) {
        for (std::size_t p = 0; p < x.size(); p += 3) {
          x[p] += 0.05 * dx * Vec3(jitter(rng), jitter(rng), jitter(rng));
          w[p] = 1.0 + 0.1 * jitter(rng);
        }
        if (update == 3) mask[x.size() / 2] = 0;
        field.update(x, mask, &w);
      }
      // Parallel regions need 65536 points to compute (density_field.cpp).
      ASSERT_GE(field.grid().geometry.point_count(), 90000) << "large enough to fork";
      result.push_back(field.grid().values);
    }
    omp_set_num_threads(2);
    EXPECT_EQ(result[0], result[1]) << to_string(mode);
  }
}

// With 4096 particles or more the passes over the particles (checks, bounds, which moved)
// run on the threads too: the same values, statistics and error as on one thread.
TEST(DensityField, ParticlePassesOnTwoThreadsGiveTheSerialResults) {
  const double dx = 0.5;
  const std::vector<Vec3> start = lattice(17, dx);  // 4913 particles
  std::vector<std::vector<double>> values;
  std::vector<std::vector<Index>> statistics;
  for (const int threads : {1, 2}) {
    omp_set_num_threads(threads);
    std::vector<Vec3> x = start;
    Mask mask(x.size(), 1);
    std::vector<double> w(x.size(), 1.0);
    DensityField field(settings_for(DisplayKernelKind::Cone, 20, DensityUpdateMode::MovedParticles),
                       dx);
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> jitter(-1.0, 1.0);
    std::vector<Index> seen;
    for (int update = 0; update < 6; ++update) {
      for (std::size_t p = update % 5; p < x.size(); p += 5)
        x[p] += 0.1 * dx * Vec3(jitter(rng), jitter(rng), jitter(rng));
      if (update == 2) w[4000] = 1.5;
      if (update == 4) mask[100] = mask[4500] = 0;
      field.update(x, mask, &w);
      const DensityUpdateStatistics& s = field.last_update();
      seen.insert(seen.end(), {s.particles_moved, s.mask_changes, s.weight_changes,
                               s.points_recomputed, s.full ? 1 : 0});
    }
    values.push_back(field.grid().values);
    statistics.push_back(seen);
    // Two bad particles: the lower one is named.
    x[4200].x() = std::numeric_limits<double>::quiet_NaN();
    w[300] = -1.0;
    try {
      field.update(x, mask, &w);
      ADD_FAILURE() << "no throw on " << threads << " threads";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("weight of particle 300"), std::string::npos)
          << e.what();
    }
  }
  omp_set_num_threads(2);
  EXPECT_EQ(values[0], values[1]);
  EXPECT_EQ(statistics[0], statistics[1]);
  EXPECT_GT(statistics[0][5 * 2], 0) << "particles moved in the third update";
}

// The cone's lines eight at a time (AVX-512) and two at a time (the baseline) give the same
// bits: in a full pass, by moved particles (terms in and out) and near the iso-value
// (only the marked points recomputed).
TEST(DensityField, ConeLinesGiveTheSameBitsWithEveryInstructionSet) {
  const KernelIsa before = kernel_isa();
  if (!set_kernel_isa(KernelIsa::Avx512)) GTEST_SKIP() << "this CPU has no AVX-512";
  const double dx = 0.5;
  const std::vector<Vec3> start = lattice(13, dx);
  for (const DensityUpdateMode mode :
       {DensityUpdateMode::Full, DensityUpdateMode::MovedParticles, DensityUpdateMode::NearIso}) {
    std::vector<std::vector<double>> values;
    for (const KernelIsa isa : {KernelIsa::Avx512, KernelIsa::Baseline}) {
      ASSERT_TRUE(set_kernel_isa(isa));
      std::vector<Vec3> x = start;
      const Mask mask(x.size(), 1);
      DensityField field(settings_for(DisplayKernelKind::Cone, 24, mode), dx);
      std::mt19937 rng(9);
      std::uniform_real_distribution<double> jitter(-1.0, 1.0);
      for (int update = 0; update < 4; ++update) {
        for (std::size_t p = update % 3; p < x.size(); p += 3)
          x[p] += 0.05 * dx * Vec3(jitter(rng), jitter(rng), jitter(rng));
        field.update(x, mask);
        values.push_back(field.grid().values);
      }
    }
    set_kernel_isa(before);
    for (std::size_t u = 0; u < 4; ++u)
      EXPECT_TRUE(values[u] == values[u + 4]) << "mode " << int(mode) << " update " << u;
  }
}

TEST(DensityField, RejectsBadInput) {
  DensityField field(DensityFieldSettings{}, 1.0);
  std::vector<Vec3> x = lattice(3, 1.0);
  EXPECT_THROW(field.update(x, Mask(x.size() - 1, 1)), std::invalid_argument);
  x[13].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    field.update(x, Mask(x.size(), 1));
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particle 13"), std::string::npos) << e.what();
  }
  x[13].y() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(field.update(x, Mask(x.size(), 1)), std::invalid_argument);
  EXPECT_EQ(field.update_count(), 0) << "a rejected update changes nothing";
  // A resolution that would need over 2^28 grid points is refused, not allocated.
  DensityFieldSettings huge;
  huge.resolution = 1000;
  DensityField too_fine(huge, 1.0);
  x[13].y() = 1.0;
  EXPECT_THROW(too_fine.update(x, Mask(x.size(), 1)), std::invalid_argument);
  EXPECT_EQ(too_fine.grid().geometry.point_count(), 0);
}

TEST(DensityField, DegenerateInputs) {
  DensityField field(DensityFieldSettings{}, 1.0);
  // No particles at all, then none contributing: an empty grid.
  EXPECT_EQ(field.update({}, {}).geometry.point_count(), 0);
  std::vector<Vec3> x = lattice(3, 1.0);
  Mask none(x.size(), 0), all(x.size(), 1);
  EXPECT_EQ(field.update(x, none).geometry.point_count(), 0);
  EXPECT_TRUE(field.grid().values.empty());
  // Then contributing again: a proper grid.
  field.update(x, all);
  EXPECT_GT(field.grid().geometry.point_count(), 0);
  EXPECT_LT(max_error_vs_brute_force(field, x, all), 1e-12);
  // And none again.
  EXPECT_EQ(field.update(x, none).geometry.point_count(), 0);
  EXPECT_TRUE(field.last_update().refitted);

  // All particles at one point: a grid of 2 R + slack at spacing dx / 20, peak n m W(0).
  const std::vector<Vec3> same(7, Vec3(1, 2, 3));
  DensityField coincident(DensityFieldSettings{}, 1.0);
  const ScalarGrid& g = coincident.update(same, Mask(same.size(), 1));
  EXPECT_EQ(g.geometry.points, (Int3{65, 65, 65}));
  EXPECT_DOUBLE_EQ(g.geometry.spacing, 1.0 / 20);
  EXPECT_LT(max_error_vs_brute_force(coincident, same, Mask(same.size(), 1)), 1e-12);
  const double peak = *std::max_element(g.values.begin(), g.values.end());
  EXPECT_NEAR(peak, 7 * coincident.kernel().value(0.0), 1e-12) << "the centre is a grid point";
  expect_outer_points_zero(g);
}

}  // namespace
}  // namespace sphcut
