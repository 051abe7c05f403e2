#include "sphcut/surface/density_field.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

template <class T>
[[noreturn]] void bad_setting(const char* field, T value, const char* requirement) {
  std::ostringstream message;
  message << "DensityFieldSettings." << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(message.str());
}

// A grid point costs about 50 ns, so below 16 * parallel_threshold points (~3 ms) a parallel
// region is not worth its fork and join: on a loaded machine (2 cores, load 3.5) the
// thesis-scale update (9261 points) took 7.6 ms on 2 threads against 0.45 ms on 1.
constexpr Index parallel_points = 16 * parallel_threshold;

bool positive_finite(Real value) { return value > 0 && std::isfinite(value); }
bool non_negative_finite(Real value) { return value >= 0 && std::isfinite(value); }

}  // namespace

const char* to_string(DensityUpdateMode mode) {
  switch (mode) {
    case DensityUpdateMode::Full:
      return "full";
    case DensityUpdateMode::MovedParticles:
      return "moved_particles";
    case DensityUpdateMode::NearIso:
      return "near_iso";
  }
  return "unknown";
}

void validate(const DensityFieldSettings& settings) {
  if (settings.kernel != DisplayKernelKind::Cone && settings.kernel != DisplayKernelKind::M5) {
    bad_setting("kernel", int(settings.kernel), "must be Cone or M5");
  }
  if (!positive_finite(settings.support_ratio)) {
    bad_setting("support_ratio", settings.support_ratio, "must be positive and finite");
  }
  if (settings.slack_cells < 2) {
    bad_setting("slack_cells", settings.slack_cells,
                "must be at least 2 (one cell of motion before a refit)");
  }
  if (settings.shrink_cells < 1) {
    bad_setting("shrink_cells", settings.shrink_cells, "must be at least 1");
  }
  if (settings.resolution < 1) {
    bad_setting("resolution", settings.resolution, "must be at least 1");
  }
  if (!non_negative_finite(settings.skin_ratio)) {
    bad_setting("skin_ratio", settings.skin_ratio, "must be non-negative and finite");
  }
  if (!positive_finite(settings.iso)) {
    bad_setting("iso", settings.iso, "must be positive and finite");
  }
  if (settings.mode != DensityUpdateMode::Full &&
      settings.mode != DensityUpdateMode::MovedParticles &&
      settings.mode != DensityUpdateMode::NearIso) {
    bad_setting("mode", int(settings.mode), "must be Full, MovedParticles or NearIso");
  }
  if (!non_negative_finite(settings.move_tolerance)) {
    bad_setting("move_tolerance", settings.move_tolerance, "must be non-negative and finite");
  }
  if (!non_negative_finite(settings.iso_band)) {
    bad_setting("iso_band", settings.iso_band, "must be non-negative and finite");
  }
  if (settings.full_every < 1) {
    bad_setting("full_every", settings.full_every, "must be at least 1");
  }
}

DensityField::DensityField(const DensityFieldSettings& settings, Real dx)
    : settings_((validate(settings), settings)),
      dx_(positive_finite(dx)
              ? dx
              : throw std::invalid_argument("DensityField: dx = " + std::to_string(dx) +
                                            " must be positive and finite")),
      mass_(dx * dx * dx),
      kernel_(settings.kernel, settings.support_ratio * dx),
      skin_(settings.skin_ratio * dx) {}

const ScalarGrid& DensityField::update(const std::vector<Vec3>& positions,
                                       const std::vector<std::uint8_t>& contributes) {
  const Index n = static_cast<Index>(positions.size());
  if (contributes.size() != positions.size()) {
    throw std::invalid_argument("DensityField::update: " + std::to_string(positions.size()) +
                                " positions but " + std::to_string(contributes.size()) +
                                " contribution flags");
  }
  for (Index p = 0; p < n; ++p) {
    if (!positions[p].allFinite()) {
      std::ostringstream message;
      message << "DensityField::update: position of particle " << p << " is not finite ("
              << positions[p].transpose() << ")";
      throw std::invalid_argument(message.str());
    }
  }
  last_ = {};
  const bool restart = updates_ == 0 || static_cast<Index>(previous_mask_.size()) != n;
  if (restart) previous_mask_.assign(n, 0);

  std::vector<std::uint8_t>& mask = current_mask_;
  mask.resize(n);
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  bool any = false;
  for (Index p = 0; p < n; ++p) {
    mask[p] = contributes[p] != 0;
    if (!restart && mask[p] != previous_mask_[p]) ++last_.mask_changes;
    if (!mask[p]) continue;
    lo = any ? lo.cwiseMin(positions[p]) : positions[p];
    hi = any ? hi.cwiseMax(positions[p]) : positions[p];
    any = true;
  }

  if (!any) {
    // Nothing to show: an empty grid, which the next contributing update refits.
    last_.refitted = grid_.geometry.point_count() > 0;
    last_.full = true;
    grid_ = ScalarGrid{};
    std::swap(previous_mask_, current_mask_);
    ++updates_;
    return grid_;
  }

  const bool refit = restart || needs_refit(lo, hi);
  if (refit) {
    fit_grid(lo, hi);
    ++refits_;
    last_.refitted = true;
  }
  // Verlet-skin rule: the cells stay valid while no member has moved skin/2 since binning.
  const Real half_skin = 0.5 * skin_;
  if (refit || last_.mask_changes > 0 || cells_.member_count() == 0 ||
      cells_.max_drift_squared(positions) > half_skin * half_skin) {
    cells_.build(positions, mask, kernel_.support_radius() + skin_);
    last_.cells_rebuilt = true;
  }
  cells_.refresh(positions);

  const DensityUpdateMode mode = settings_.mode;
  const bool full =
      refit || mode == DensityUpdateMode::Full ||
      (mode == DensityUpdateMode::NearIso && updates_since_full_ + 1 >= settings_.full_every);
  balls_.clear();
  if (full) {
    recompute_all();
    recorded_position_ = positions;
    full_pass_position_ = positions;
    drift_since_full_.assign(n, 0);
    updates_since_full_ = 0;
    last_.full = true;
  } else if (mode == DensityUpdateMode::MovedParticles) {
    // Between recomputes a particle stays within move_tolerance of its recorded position,
    // so every point that holds its contribution lies within R + tolerance of that.
    const Real tolerance = settings_.move_tolerance * dx_;
    const Real radius = kernel_.support_radius();
    for (Index p = 0; p < n; ++p) {
      const bool was = previous_mask_[p] != 0, now = mask[p] != 0;
      if (!was && !now) continue;
      const bool moved =
          was && now &&
          (positions[p] - recorded_position_[p]).squaredNorm() > tolerance * tolerance;
      if (!moved && was == now) continue;
      ++last_.particles_moved;
      const Real step = (positions[p] - recorded_position_[p]).norm();
      if (moved && step <= radius) {
        // One ball around the midpoint holds both (and only a little more).
        balls_.push_back(
            {0.5 * (positions[p] + recorded_position_[p]), radius + tolerance + 0.5 * step});
      } else {
        if (was) balls_.push_back({recorded_position_[p], radius + tolerance});
        if (now) balls_.push_back({positions[p], radius});
      }
      recorded_position_[p] = positions[p];
    }
    mark_balls();
    recompute_marked_and_band(false);
  } else {
    // NearIso: a point outside the band may hold a particle's contribution from any update
    // since the last full pass, so a particle that stops contributing clears the points
    // within R of everywhere it has been since: R + its largest drift from then.
    const Real radius = kernel_.support_radius();
    for (Index p = 0; p < n; ++p) {
      const bool was = previous_mask_[p] != 0, now = mask[p] != 0;
      if (was) {
        drift_since_full_[p] =
            std::max(drift_since_full_[p], (positions[p] - full_pass_position_[p]).norm());
      }
      if (was == now) continue;
      if (was) balls_.push_back({full_pass_position_[p], radius + drift_since_full_[p]});
      if (now) {
        balls_.push_back({positions[p], radius});
        full_pass_position_[p] = positions[p];
        drift_since_full_[p] = 0;
      }
    }
    mark_balls();
    recompute_marked_and_band(true);
    ++updates_since_full_;
  }
  std::swap(previous_mask_, current_mask_);
  ++updates_;
  return grid_;
}

bool DensityField::needs_refit(const Vec3& lo, const Vec3& hi) const {
  const GridGeometry& g = grid_.geometry;
  if (g.point_count() == 0) return true;
  const Real radius = kernel_.support_radius();
  const Real too_near = radius + g.spacing;
  const Real too_far = radius + Real(settings_.slack_cells + settings_.shrink_cells) * g.spacing;
  for (int a = 0; a < 3; ++a) {
    const Real low_margin = lo[a] - g.origin[a];
    const Real high_margin = g.origin[a] + g.spacing * Real(g.points[a] - 1) - hi[a];
    if (low_margin < too_near || high_margin < too_near) return true;
    if (low_margin > too_far || high_margin > too_far) return true;
  }
  return false;
}

void DensityField::fit_grid(const Vec3& lo, const Vec3& hi) {
  const Real radius = kernel_.support_radius();
  const Vec3 extent = hi - lo;
  int longest = 0;
  for (int a = 1; a < 3; ++a) {
    if (extent[a] > extent[longest]) longest = a;
  }
  // `resolution` cells across the longest side of the body: its particles' box widened by
  // one spacing dx (each particle fills a cell of the lattice). The support R and the slack
  // come on top, so that padding never costs the surface resolution (a 9^3 thesis cube at
  // resolution 20 gets cells of 0.45 dx; cells across the whole padded box would be 0.7 dx
  // and lose a further 6 % of its volume to the coarser corners).
  const Real spacing = (extent[longest] + dx_) / Real(settings_.resolution);
  // Refused before anything is allocated or changed (the field stays as it was): 2^28
  // points are 2 GiB of values, and an Index must number them.
  double points = 1;
  for (int a = 0; a < 3; ++a)
    points *= std::ceil((extent[a] + 2 * radius) / spacing) + 2.0 * settings_.slack_cells + 1;
  if (points > double(1 << 28)) {
    std::ostringstream message;
    message << "DensityFieldSettings.resolution = " << settings_.resolution
            << ": the grid would have " << points << " points (over 2^28) for a body "
            << extent.maxCoeff() + dx_ << " across; lower the resolution";
    throw std::invalid_argument(message.str());
  }
  GridGeometry& g = grid_.geometry;
  g.spacing = spacing;
  for (int a = 0; a < 3; ++a) {
    const Index cells = static_cast<Index>(std::ceil((extent[a] + 2 * radius) / spacing));
    const Index total = cells + 2 * settings_.slack_cells;
    g.points[a] = total + 1;
    g.origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * spacing * Real(total);
  }
  const Index lines = g.points[1] * g.points[2];
  grid_.values.assign(g.point_count(), 0.0);
  marked_.assign(g.point_count(), 0);
  line_marked_.assign(lines, 0);
  line_in_band_.assign(lines, 0);
}

void DensityField::recompute_all() {
  const Index nx = grid_.geometry.points[0];
  const Index lines = grid_.geometry.points[1] * grid_.geometry.points[2];
  const bool track_band = settings_.mode == DensityUpdateMode::NearIso;
#pragma omp parallel for schedule(static) if (lines * nx >= parallel_points)
  for (Index line = 0; line < lines; ++line) {
    compute_run(line, 0, nx);
    if (track_band) line_in_band_[line] = line_has_band_point(line);
  }
  last_.points_recomputed = lines * nx;
}

bool DensityField::line_has_band_point(Index line) const {
  const Index nx = grid_.geometry.points[0];
  const Real* row = grid_.values.data() + std::size_t(line) * nx;
  const Real iso = iso_value(), band = settings_.iso_band;
  for (Index i = 0; i < nx; ++i) {
    if (std::abs(row[i] - iso) <= band) return true;
  }
  return false;
}

void DensityField::mark_balls() {
  if (balls_.empty()) return;
  const GridGeometry& g = grid_.geometry;
  const Index nx = g.points[0], ny = g.points[1], nz = g.points[2];
  const Real s = g.spacing;
  // Index range of the points within `reach` of `centre` along axis a, widened by a
  // hair: marking a point too many only costs its recompute.
  const auto range = [&](int a, Real centre, Real reach, Index count) {
    const Real first = std::ceil((centre - reach - g.origin[a]) / s - 1e-9);
    const Real last = std::floor((centre + reach - g.origin[a]) / s + 1e-9);
    return std::pair<Index, Index>{static_cast<Index>(std::clamp<Real>(first, 0, Real(count))),
                                   static_cast<Index>(std::clamp<Real>(last, -1, Real(count - 1)))};
  };
  // The balls of each z-plane (CSR), so that a plane visits only its own.
  plane_start_.assign(nz + 1, 0);
  for (const Ball& ball : balls_) {
    const auto [k0, k1] = range(2, ball.centre[2], ball.radius, nz);
    for (Index k = k0; k <= k1; ++k) ++plane_start_[k + 1];
  }
  for (Index k = 0; k < nz; ++k) plane_start_[k + 1] += plane_start_[k];
  plane_balls_.resize(plane_start_[nz]);
  {
    std::vector<Index>& fill = plane_fill_;
    fill.assign(plane_start_.begin(), plane_start_.end() - 1);
    for (Index b = 0; b < static_cast<Index>(balls_.size()); ++b) {
      const auto [k0, k1] = range(2, balls_[b].centre[2], balls_[b].radius, nz);
      for (Index k = k0; k <= k1; ++k) plane_balls_[fill[k]++] = b;
    }
  }
  // Each z-plane is marked by one thread, so the marks need no synchronisation.
#pragma omp parallel for schedule(static) if (plane_start_[nz] * nx >= parallel_points)
  for (Index k = 0; k < nz; ++k) {
    const Real z = g.origin[2] + s * Real(k);
    for (Index entry = plane_start_[k]; entry < plane_start_[k + 1]; ++entry) {
      const Ball& ball = balls_[plane_balls_[entry]];
      const Real dz = z - ball.centre[2];
      const Real in_plane = ball.radius * ball.radius - dz * dz;
      if (in_plane < 0) continue;
      const auto [j0, j1] = range(1, ball.centre[1], std::sqrt(in_plane), ny);
      for (Index j = j0; j <= j1; ++j) {
        const Real dy = g.origin[1] + s * Real(j) - ball.centre[1];
        const Real in_line = in_plane - dy * dy;
        if (in_line < 0) continue;
        const auto [i0, i1] = range(0, ball.centre[0], std::sqrt(in_line), nx);
        if (i1 < i0) continue;
        const Index line = j + ny * k;
        std::fill(marked_.begin() + std::ptrdiff_t(line) * nx + i0,
                  marked_.begin() + std::ptrdiff_t(line) * nx + i1 + 1, std::uint8_t{1});
        line_marked_[line] = 1;
      }
    }
  }
}

void DensityField::recompute_marked_and_band(bool use_band) {
  const Index nx = grid_.geometry.points[0];
  const Index lines = grid_.geometry.points[1] * grid_.geometry.points[2];
  lines_.clear();
  for (Index line = 0; line < lines; ++line) {
    if (line_marked_[line] || (use_band && line_in_band_[line])) lines_.push_back(line);
  }
  const Index visits = static_cast<Index>(lines_.size());
  const Real iso = iso_value(), band = settings_.iso_band;
  const Real reach = kernel_.support_radius() + 0.5 * skin_;
  const Index merge_gap =
      std::max<Index>(1, static_cast<Index>(std::ceil(2 * reach / grid_.geometry.spacing)));
  Index recomputed = 0;
#pragma omp parallel for schedule(static) reduction(+ : recomputed) \
    if (visits * nx >= parallel_points)
  for (Index v = 0; v < visits; ++v) {
    const Index line = lines_[v];
    Real* row = grid_.values.data() + std::size_t(line) * nx;
    std::uint8_t* mark = marked_.data() + std::size_t(line) * nx;
    // Band membership is read before the run containing the point is recomputed and
    // runs go left to right, so every point is judged by its previous value.
    const auto wanted = [&](Index i) {
      return mark[i] != 0 || (use_band && std::abs(row[i] - iso) <= band);
    };
    for (Index i = 0; i < nx;) {
      if (!wanted(i)) {
        ++i;
        continue;
      }
      // Runs closer than merge_gap are computed as one: a run's fixed cost (scanning the
      // cells around it) is that of about as many points.
      const Index begin = i;
      Index end = i + 1;
      for (Index next = end; next < nx && next - end < merge_gap; ++next) {
        if (wanted(next)) end = next + 1;
      }
      compute_run(line, begin, end);
      recomputed += end - begin;
      i = end;
    }
    std::fill(mark, mark + nx, std::uint8_t{0});
    line_marked_[line] = 0;
    if (use_band) line_in_band_[line] = line_has_band_point(line);
  }
  last_.points_recomputed = recomputed;
}

void DensityField::compute_run(Index line, Index i_begin, Index i_end) {
  const GridGeometry& g = grid_.geometry;
  const Index nx = g.points[0], ny = g.points[1];
  Real* out = grid_.values.data() + std::size_t(line) * nx;
  std::fill(out + i_begin, out + i_end, 0.0);
  const Real s = g.spacing, ox = g.origin[0];
  // The same expressions as GridGeometry::point, so brute force sees the same points.
  const Real y = g.origin[1] + s * Real(line % ny);
  const Real z = g.origin[2] + s * Real(line / ny);
  const Real radius = kernel_.support_radius(), radius2 = kernel_.support_radius_squared();
  // Particles may have moved skin/2 since they were binned (PointCells).
  const Real reach = radius + 0.5 * skin_;
  const auto [cz0, cz1] = cells_.cell_range(2, z - reach, z + reach);
  const auto [cy0, cy1] = cells_.cell_range(1, y - reach, y + reach);
  const auto [cx0, cx1] =
      cells_.cell_range(0, ox + s * Real(i_begin) - reach, ox + s * Real(i_end - 1) + reach);
  if (cz1 < cz0 || cy1 < cy0 || cx1 < cx0) return;
  const Real* px = cells_.x();
  const Real* py = cells_.y();
  const Real* pz = cells_.z();
  const Real inverse_spacing = 1.0 / s;
  const Real inverse_radius = 1.0 / radius;
  const bool cone = kernel_.kind() == DisplayKernelKind::Cone;
  // Particles outside these x bounds miss every point of the run (short runs of the
  // incremental modes would otherwise set up many empty chords).
  const Real run_low = ox + s * Real(i_begin) - radius;
  const Real run_high = ox + s * Real(i_end - 1) + radius;
  // Cells in linear order (x fastest; a row of cells is one contiguous member range), so
  // each point sums its particles in the same order whatever run it is computed in.
  constexpr Index chunk = 256;
  Index reaching[chunk];
  for (Index cz = cz0; cz <= cz1; ++cz) {
    for (Index cy = cy0; cy <= cy1; ++cy) {
      const Index row_end = cells_.cell_start(cells_.cell_index(cx1, cy, cz) + 1);
      for (Index m_begin = cells_.cell_start(cells_.cell_index(cx0, cy, cz)); m_begin < row_end;
           m_begin += chunk) {
        // The candidates that reach the line, picked branch-free: about one in five does,
        // at random, so a branch would mispredict often.
        const Index m_end = std::min(row_end, m_begin + chunk);
        Index count = 0;
        for (Index m = m_begin; m < m_end; ++m) {
          const Real dy = y - py[m], dz = z - pz[m];
          reaching[count] = m;
          count += (dy * dy + dz * dz < radius2) & (px[m] > run_low) & (px[m] < run_high);
        }
        for (Index c = 0; c < count; ++c) {
          const Index m = reaching[c];
          const Real dy = y - py[m], dz = z - pz[m];
          const Real across2 = dy * dy + dz * dz;
          // The points on the chord of the support along this line. A point that rounding
          // moves across a chord end lies within an ulp of the support, where W is below
          // 1e-15 of its peak; the kernel's own support test guards the ends.
          const Real half_chord = std::sqrt(radius2 - across2);
          const Real first = std::ceil((px[m] - half_chord - ox) * inverse_spacing);
          const Real last = std::floor((px[m] + half_chord - ox) * inverse_spacing);
          const Index i0 = static_cast<Index>(std::clamp<Real>(first, Real(i_begin), Real(i_end)));
          const Index i1 =
              static_cast<Index>(std::clamp<Real>(last, Real(i_begin - 1), Real(i_end - 1)));
          if (cone) {
            // Eq. 2.9 without its constant (applied below); max() is its support test.
            for (Index i = i0; i <= i1; ++i) {
              const Real ddx = ox + s * Real(i) - px[m];
              out[i] += std::max(0.0, 1.0 - std::sqrt(ddx * ddx + across2) * inverse_radius);
            }
          } else {
            for (Index i = i0; i <= i1; ++i) {
              const Real ddx = ox + s * Real(i) - px[m];
              out[i] += kernel_.value_squared(ddx * ddx + across2);
            }
          }
        }
      }
    }
  }
  const Real scale = cone ? mass_ * kernel_.value(0.0) : mass_;
  for (Index i = i_begin; i < i_end; ++i) out[i] *= scale;
}

}  // namespace sphcut
