#include "sphcut/surface/density_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/parallel.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif
#include <omp.h>

namespace sphcut {
namespace {

template <class T>
[[noreturn]] void bad_setting(const char* field, T value, const char* requirement) {
  std::ostringstream message;
  message << "DensityFieldSettings." << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(message.str());
}

// Below 16 * parallel_threshold grid points (or recomputed points) a parallel region is not
// worth its fork and join: on a loaded machine (2 cores, load 3.5) the thesis-scale update
// (9261 points) took 7.6 ms on 2 threads against 0.45 ms on 1.
constexpr Index parallel_points = 16 * parallel_threshold;
// Marked points are summarised in blocks of block_size^3 points, so that a particle whose
// footprint (about 9^3 points at 128 cells across) meets no mark is skipped after a few
// look-ups.
constexpr Index block_size = 8;
// Each line's marks are also summarised in segments of segment_size points, which bound
// the part of a footprint's line window that a masked scatter computes.
constexpr Index segment_size = 4;
constexpr Index segments_per_block = block_size / segment_size;

// floor and ceil for |x| well inside the Index range, by truncation: without SSE4.1
// std::floor and std::ceil are calls, and they ran on every grid line of every footprint.
Index floor_index(Real x) {
  const Index t = static_cast<Index>(x);
  return t - (Real(t) > x);
}
Index ceil_index(Real x) {
  const Index t = static_cast<Index>(x);
  return t + (Real(t) < x);
}

// The points of one axis within `half` of coordinate c: [first, last] clamped to
// [lo, hi], empty when last < first. Rounding may drop a point within an ulp of the
// support, where W is below 1e-15 of its peak.
std::pair<Index, Index> axis_range(Real c, Real half, Real origin, Real inverse_spacing, Index lo,
                                   Index hi) {
  const Real low = Real(lo) - 1, high = Real(hi) + 1;
  const Real first = std::clamp((c - half - origin) * inverse_spacing, low, high);
  const Real last = std::clamp((c + half - origin) * inverse_spacing, low, high);
  return {std::max(ceil_index(first), lo), std::min(floor_index(last), hi)};
}

// Adds the cone's terms factor * max(0, 1 - |g - p| / R) to out[i], i0 <= i <= i1, the
// points gx[i] of a grid line at squared distance across2 from the particle; if mark is
// given, only where mark[i] != 0 (adding +0 elsewhere leaves a value's bits as they are).
// Eq. 2.9 without its constant (in factor); max() is its support test. Two at a time with
// SSE2: sqrtpd is correctly rounded like std::sqrt, so both paths give the same bits, and
// std::sqrt would not vectorise without -fno-math-errno.
void add_cone_line(const Real* gx, Real* out, const std::uint8_t* mark, Index i0, Index i1, Real px,
                   Real across2, Real factor, Real inverse_radius) {
  Index i = i0;
#if defined(__SSE2__)
  const __m128d p = _mm_set1_pd(px), a = _mm_set1_pd(across2), f = _mm_set1_pd(factor);
  const __m128d inverse = _mm_set1_pd(inverse_radius), one = _mm_set1_pd(1.0);
  const __m128d zero = _mm_setzero_pd();
  for (; i + 1 <= i1; i += 2) {
    const __m128d d = _mm_sub_pd(_mm_loadu_pd(gx + i), p);
    const __m128d r = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(d, d), a));
    __m128d term = _mm_mul_pd(f, _mm_max_pd(_mm_sub_pd(one, _mm_mul_pd(r, inverse)), zero));
    if (mark != nullptr) {
      const __m128i keep =
          _mm_set_epi64x(-std::int64_t{mark[i + 1] != 0}, -std::int64_t{mark[i] != 0});
      term = _mm_and_pd(term, _mm_castsi128_pd(keep));
    }
    _mm_storeu_pd(out + i, _mm_add_pd(_mm_loadu_pd(out + i), term));
  }
#endif
  for (; i <= i1; ++i) {
    const Real d = gx[i] - px;
    const Real term = factor * std::max(0.0, 1.0 - std::sqrt(d * d + across2) * inverse_radius);
    out[i] += (mark == nullptr || mark[i] != 0) ? term : 0.0;
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// add_cone_line eight points at a time, the line's last ones under a lane mask: a
// footprint's line is about 8 points at 128 cells across, one instruction each instead of
// four. Each lane does add_cone_line's operations in its order (no FMA: this file is built
// with -ffp-contract=off), and sqrt is correctly rounded in both, so the values are the same bits.
__attribute__((target("avx512f"))) void add_cone_line_avx512(const Real* gx, Real* out,
                                                             const std::uint8_t* mark, Index i0,
                                                             Index i1, Real px, Real across2,
                                                             Real factor, Real inverse_radius) {
  const __m512d p = _mm512_set1_pd(px), a = _mm512_set1_pd(across2), f = _mm512_set1_pd(factor);
  const __m512d inverse = _mm512_set1_pd(inverse_radius), one = _mm512_set1_pd(1.0);
  const __m512d zero = _mm512_setzero_pd();
  for (Index i = i0; i <= i1; i += 8) {
    const Index left = i1 - i + 1;
    const auto lanes = static_cast<__mmask8>(left >= 8 ? 0xFF : (1u << left) - 1);
    const __m512d d = _mm512_sub_pd(_mm512_maskz_loadu_pd(lanes, gx + i), p);
    // The masked forms with every lane set: GCC 12 warns that the plain ones' undefined
    // pass-through may be used uninitialised.
    const __m512d r = _mm512_mask_sqrt_pd(zero, 0xFF, _mm512_add_pd(_mm512_mul_pd(d, d), a));
    __m512d term = _mm512_mul_pd(
        f, _mm512_mask_max_pd(zero, 0xFF, _mm512_sub_pd(one, _mm512_mul_pd(r, inverse)), zero));
    if (mark != nullptr) {
      unsigned keep = 0;  // +0 where not marked, as add_cone_line adds
      for (Index b = 0; b < std::min<Index>(left, 8); ++b) keep |= unsigned(mark[i + b] != 0) << b;
      term = _mm512_maskz_mov_pd(static_cast<__mmask8>(keep), term);
    }
    _mm512_mask_storeu_pd(out + i, lanes,
                          _mm512_add_pd(_mm512_maskz_loadu_pd(lanes, out + i), term));
  }
}
#endif

using ConeLine = void (*)(const Real*, Real*, const std::uint8_t*, Index, Index, Real, Real, Real,
                          Real);
// The cone's line for the vector instruction set the operator's kernel uses (kernel_isa):
// one process-wide choice, switched by tests for both.
ConeLine cone_line() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (kernel_isa() == KernelIsa::Avx512) return add_cone_line_avx512;
#endif
  return add_cone_line;
}

bool positive_finite(Real value) { return value > 0 && std::isfinite(value); }
bool non_negative_finite(Real value) { return value >= 0 && std::isfinite(value); }

// Weight changed by more than tolerance relative to the recorded one.
bool reweighted(Real now, Real recorded, Real tolerance) {
  return std::abs(now - recorded) > tolerance * recorded;
}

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
  // Beyond max_support_ratio a support only blurs: M5 at 2.5 already ripples by 0.05 %
  // (display_kernel.hpp), while every grid point sums (R / dx)^3 times more particles.
  if (settings.support_ratio > DensityFieldSettings::max_support_ratio) {
    bad_setting("support_ratio", settings.support_ratio,
                "must be at most 4 (a wider support only blurs the surface, at a cost that "
                "grows as its cube)");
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
      kernel_(settings.kernel, settings.support_ratio * dx) {}

const ScalarGrid& DensityField::update(const std::vector<Vec3>& positions,
                                       const std::vector<std::uint8_t>& contributes,
                                       const std::vector<Real>* weights) {
  const Index n = static_cast<Index>(positions.size());
  if (contributes.size() != positions.size()) {
    throw std::invalid_argument("DensityField::update: " + std::to_string(positions.size()) +
                                " positions but " + std::to_string(contributes.size()) +
                                " contribution flags");
  }
  if (weights != nullptr && weights->size() != positions.size()) {
    throw std::invalid_argument("DensityField::update: " + std::to_string(positions.size()) +
                                " positions but " + std::to_string(weights->size()) + " weights");
  }
  // The passes over every particle below run on the threads (10^5 particles each frame
  // of a 46^3 body); each particle's result depends on it alone, and the sums and bounds
  // are integer counts and exact minima and maxima: the serial results, whatever the
  // thread count. The first pass checks the input, marks the contributing particles and
  // bounds them at once (one read of the positions); nothing kept changes before the
  // check has passed.
  const bool parallel = n >= parallel_threshold;
  const bool restart = updates_ == 0 || static_cast<Index>(previous_mask_.size()) != n;
  std::vector<std::uint8_t>& mask = current_mask_;  // scratch until the swap at the end
  mask.resize(n);
  constexpr Real kInf = std::numeric_limits<Real>::infinity();
  Real lo_x = kInf, lo_y = kInf, lo_z = kInf, hi_x = -kInf, hi_y = -kInf, hi_z = -kInf;
  Index contributing = 0, mask_changes = 0;
  Index first_bad = n;  // the lowest particle with a position or weight that is refused
  // clang-format off
#pragma omp parallel for if (parallel) schedule(static) reduction(+ : contributing, mask_changes) reduction(min : first_bad, lo_x, lo_y, lo_z) reduction(max : hi_x, hi_y, hi_z)
  // clang-format on
  for (Index p = 0; p < n; ++p) {
    const Vec3& x = positions[p];
    if (!x.allFinite() || (weights != nullptr && !non_negative_finite((*weights)[p])))
      first_bad = std::min(first_bad, p);
    mask[p] = contributes[p] != 0;
    if (!restart && mask[p] != previous_mask_[p]) ++mask_changes;
    if (!mask[p]) continue;
    ++contributing;
    lo_x = std::min(lo_x, x.x());
    lo_y = std::min(lo_y, x.y());
    lo_z = std::min(lo_z, x.z());
    hi_x = std::max(hi_x, x.x());
    hi_y = std::max(hi_y, x.y());
    hi_z = std::max(hi_z, x.z());
  }
  if (first_bad < n) {
    const Index p = first_bad;
    std::ostringstream message;
    if (!positions[p].allFinite())
      message << "DensityField::update: position of particle " << p << " is not finite ("
              << positions[p].transpose() << ")";
    else
      message << "DensityField::update: weight of particle " << p << " = " << (*weights)[p]
              << " must be non-negative and finite";
    throw std::invalid_argument(message.str());
  }
  last_ = {};
  if (restart) previous_mask_.assign(n, 0);
  if (weights != nullptr) {
    weight_ = *weights;
  } else if (!unit_weights_ || static_cast<Index>(weight_.size()) != n) {
    weight_.assign(n, 1.0);  // kept from update to update while no weights are given
  }
  unit_weights_ = weights == nullptr;
  last_.mask_changes = mask_changes;
  const bool any = contributing > 0;
  const Vec3 lo(lo_x, lo_y, lo_z), hi(hi_x, hi_y, hi_z);

  if (!any) {
    // Nothing to show: an empty grid, which the next contributing update refits.
    last_.refitted = grid_.geometry.point_count() > 0;
    last_.full = true;
    grid_ = ScalarGrid{};
    changes_.reset(grid_.geometry, true);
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
  const DensityUpdateMode mode = settings_.mode;
  const bool full =
      refit || mode == DensityUpdateMode::Full ||
      (mode == DensityUpdateMode::NearIso && updates_since_full_ + 1 >= settings_.full_every);
  const Real tolerance = settings_.move_tolerance;
  balls_.clear();
  if (full) {
    gather_members(positions);
    recompute_all();
    recorded_position_ = positions;
    recorded_weight_ = weight_;
    full_pass_position_ = positions;
    drift_since_full_.assign(n, 0);
    updates_since_full_ = 0;
    last_.full = true;
  } else if (mode == DensityUpdateMode::MovedParticles) {
    // Each particle that moved by more than the tolerance since it was recorded, changed
    // weight by more than it, or started or stopped contributing, takes its recorded term
    // out and puts its current one in: every value is then the density of the particles
    // as recorded, each within move_tolerance of where it is (and of its weight), up to
    // the rounding of the added and subtracted terms.
    // Which particles changed: each thread lists those of its contiguous share, in order,
    // so the lists joined in thread order are in particle order (one pass, as on one
    // thread); their terms are then added serially.
    deltas_.clear();
    const Real reach = tolerance * dx_;
    const auto changed = [&](Index p) {
      const bool was = previous_mask_[p] != 0, now = mask[p] != 0;
      if (was != now) return true;
      return was && ((positions[p] - recorded_position_[p]).squaredNorm() > reach * reach ||
                     reweighted(weight_[p], recorded_weight_[p], tolerance));
    };
    const int threads = parallel ? omp_get_max_threads() : 1;
    changed_.resize(static_cast<std::size_t>(std::max(threads, 1)));
    for (std::vector<Index>& list : changed_) list.clear();
#pragma omp parallel num_threads(threads) if (parallel)
    {
      const auto t = static_cast<Index>(omp_get_thread_num());
      const auto count = static_cast<Index>(omp_get_num_threads());
      std::vector<Index>& mine = changed_[static_cast<std::size_t>(t)];
      const auto share = [&](Index k) { return static_cast<Index>(std::int64_t{n} * k / count); };
      for (Index p = share(t); p < share(t + 1); ++p)
        if (changed(p)) mine.push_back(p);
    }
    for (const std::vector<Index>& list : changed_)
      for (const Index p : list) {
        const bool was = previous_mask_[p] != 0, now = mask[p] != 0;
        ++last_.particles_moved;
        last_.weight_changes +=
            was && now && reweighted(weight_[p], recorded_weight_[p], tolerance);
        if (was) deltas_.push(recorded_position_[p], -factor_of(recorded_weight_[p]));
        if (now) deltas_.push(positions[p], factor_of(weight_[p]));
        recorded_position_[p] = positions[p];
        recorded_weight_[p] = weight_[p];
      }
    if (deltas_.size() > contributing) {
      // More terms to take out and put in than a full pass adds, which is exact as well.
      gather_members(positions);
      recompute_all();
      last_.full = true;
    } else {
      apply_deltas();
    }
  } else {
    // NearIso: a point outside the band may hold a particle's contribution from any update
    // since the last full pass, so a particle that stops contributing, or whose weight
    // changed, clears the points within R of everywhere it has been since: R + its
    // largest drift from then. Those then hold it as it is now, as after a full pass.
    const Real radius = kernel_.support_radius();
    for (Index p = 0; p < n; ++p) {
      const bool was = previous_mask_[p] != 0, now = mask[p] != 0;
      if (was) {
        drift_since_full_[p] =
            std::max(drift_since_full_[p], (positions[p] - full_pass_position_[p]).norm());
      }
      const bool heavier = was && now && reweighted(weight_[p], recorded_weight_[p], tolerance);
      if (was == now && !heavier) continue;
      last_.weight_changes += heavier;
      if (was) balls_.push_back({full_pass_position_[p], radius + drift_since_full_[p]});
      if (now) {
        if (!was) balls_.push_back({positions[p], radius});
        full_pass_position_[p] = positions[p];
        drift_since_full_[p] = 0;
        recorded_weight_[p] = weight_[p];
      }
    }
    gather_members(positions);
    mark_balls();
    recompute_marked_and_band();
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
  line_first_.assign(lines, g.points[0]);
  line_last_.assign(lines, -1);
  line_in_band_.assign(lines, 0);
  for (int a = 0; a < 3; ++a) blocks_[a] = (g.points[a] + block_size - 1) / block_size;
  block_marked_.assign(std::size_t(blocks_[0]) * blocks_[1] * blocks_[2], 0);
  segments_ = (g.points[0] + segment_size - 1) / segment_size;
  segment_marked_.assign(std::size_t(lines) * segments_, 0);
  // The same expressions as GridGeometry::point, so brute force sees the same points.
  std::vector<Real>* axes[3] = {&grid_x_, &grid_y_, &grid_z_};
  for (int a = 0; a < 3; ++a) {
    axes[a]->resize(g.points[a]);
    for (Index i = 0; i < g.points[a]; ++i) (*axes[a])[i] = g.origin[a] + spacing * Real(i);
  }
}

void DensityField::Sources::clear() {
  x.clear();
  y.clear();
  z.clear();
  factor.clear();
}

void DensityField::Sources::push(const Vec3& position, Real source_factor) {
  x.push_back(position[0]);
  y.push_back(position[1]);
  z.push_back(position[2]);
  factor.push_back(source_factor);
}

Real DensityField::factor_of(Real weight) const {
  const Real constant = kernel_.kind() == DisplayKernelKind::Cone ? kernel_.value(0.0) : 1.0;
  return weight * mass_ * constant;
}

void DensityField::gather_members(const std::vector<Vec3>& positions) {
  members_.clear();
  for (Index p = 0; p < static_cast<Index>(positions.size()); ++p)
    if (current_mask_[p]) members_.push(positions[p], factor_of(weight_[p]));
}

void DensityField::balance_planes(const Sources& sources) {
  const GridGeometry& g = grid_.geometry;
  const Index nz = g.points[2];
  plane_work_.assign(nz + 1, 0);
  const Real inverse_spacing = 1.0 / g.spacing;
  for (const Real z : sources.z) {
    const Real k = std::round((z - g.origin[2]) * inverse_spacing);
    ++plane_work_[1 + static_cast<Index>(std::clamp<Real>(k, 0, Real(nz - 1)))];
  }
  for (Index k = 0; k < nz; ++k) plane_work_[k + 1] += plane_work_[k];
}

std::pair<Index, Index> DensityField::slab(int thread, int threads) const {
  const Index nz = grid_.geometry.points[2];
  const auto boundary = [&](int t) -> Index {
    if (t == 0) return 0;
    if (t == threads) return nz;
    const Index target = static_cast<Index>(double(plane_work_[nz]) * double(t) / double(threads));
    return static_cast<Index>(std::lower_bound(plane_work_.begin(), plane_work_.end(), target) -
                              plane_work_.begin());
  };
  return {std::min(boundary(thread), nz), std::min(boundary(thread + 1), nz)};
}

void DensityField::recompute_all() {
  const GridGeometry& g = grid_.geometry;
  const Index nx = g.points[0], ny = g.points[1];
  const bool track_band = settings_.mode == DensityUpdateMode::NearIso;
  balance_planes(members_);
#pragma omp parallel if (g.point_count() >= parallel_points)
  {
    const auto [k_begin, k_end] = slab(omp_get_thread_num(), omp_get_num_threads());
    const std::size_t plane = std::size_t(nx) * ny;
    std::fill(grid_.values.begin() + std::ptrdiff_t(plane * k_begin),
              grid_.values.begin() + std::ptrdiff_t(plane * k_end), 0.0);
    scatter(members_, k_begin, k_end, false);
    if (track_band) {
      for (Index line = k_begin * ny; line < k_end * ny; ++line)
        line_in_band_[line] = line_has_band_point(line);
    }
  }
  last_.points_recomputed = g.point_count();
  changes_.reset(g, true);
}

void DensityField::apply_deltas() {
  const GridGeometry& g = grid_.geometry;
  changes_.reset(g, false);
  if (deltas_.size() > 0) {
    balance_planes(deltas_);
    // A footprint is some 300 points at 128 cells across, so a few dozen sources are
    // already worth the fork.
#pragma omp parallel if (deltas_.size() * 256 >= parallel_points)
    {
      const auto [k_begin, k_end] = slab(omp_get_thread_num(), omp_get_num_threads());
      scatter(deltas_, k_begin, k_end, false, &changes_);
    }
  }
  last_.points_recomputed = changes_.count(g);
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
  // Each z-plane is marked by one thread, so the marks need no synchronisation. A ball's
  // plane costs a few filled lines, far less than computing as many points: the thesis
  // cube's 240 moved particles (1e5 plane entries x points per line) took 0.76 ms on 2
  // threads against 0.56 ms on 1 when this forked at parallel_points.
#pragma omp parallel for schedule(static) if (plane_start_[nz] * nx >= 16 * parallel_points)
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
        line_first_[line] = std::min(line_first_[line], i0);
        line_last_[line] = std::max(line_last_[line], i1);
      }
    }
  }
}

void DensityField::mark_band() {
  // Band membership is judged by the previous values, before any point is zeroed.
  const Index nx = grid_.geometry.points[0];
  const Index lines = grid_.geometry.points[1] * grid_.geometry.points[2];
  const Real iso = iso_value(), band = settings_.iso_band;
#pragma omp parallel for schedule(static) if (lines * nx >= 4 * parallel_points)
  for (Index line = 0; line < lines; ++line) {
    if (!line_in_band_[line]) continue;
    const Real* row = grid_.values.data() + std::size_t(line) * nx;
    std::uint8_t* mark = marked_.data() + std::size_t(line) * nx;
    Index first = line_first_[line], last = line_last_[line];
    for (Index i = 0; i < nx; ++i) {
      if (std::abs(row[i] - iso) > band) continue;
      mark[i] = 1;
      first = std::min(first, i);
      last = std::max(last, i);
    }
    line_first_[line] = first;
    line_last_[line] = last;
  }
}

void DensityField::summarise_marks() {
  // Per-plane counts of marked points (the work of the scatter), the marked segments of
  // block_size points along each line and, from those, the marked blocks.
  const Index nx = grid_.geometry.points[0], ny = grid_.geometry.points[1];
  const Index nz = grid_.geometry.points[2];
  const Index segments = segments_;
  plane_work_.assign(nz + 1, 0);
#pragma omp parallel for schedule(static) if (ny * nz * segments >= parallel_points)
  for (Index k = 0; k < nz; ++k) {
    Index count = 0;
    for (Index j = 0; j < ny; ++j) {
      const Index line = j + ny * k;
      std::uint8_t* segment = segment_marked_.data() + std::size_t(line) * segments;
      std::fill(segment, segment + segments, std::uint8_t{0});
      const std::uint8_t* mark = marked_.data() + std::size_t(line) * nx;
      for (Index i = line_first_[line]; i <= line_last_[line]; ++i) {
        count += mark[i];
        segment[i / segment_size] |= mark[i];
      }
    }
    plane_work_[k + 1] = count;
  }
  for (Index k = 0; k < nz; ++k) plane_work_[k + 1] += plane_work_[k];
  std::fill(block_marked_.begin(), block_marked_.end(), std::uint8_t{0});
  for (Index line = 0; line < ny * nz; ++line) {
    if (line_last_[line] < line_first_[line]) continue;
    const Index j = line % ny, k = line / ny;
    const std::uint8_t* segment = segment_marked_.data() + std::size_t(line) * segments;
    std::uint8_t* block =
        block_marked_.data() +
        std::size_t(blocks_[0]) * (j / block_size + blocks_[1] * (k / block_size));
    for (Index b = 0; b < segments; ++b) block[b / segments_per_block] |= segment[b];
  }
  marked_count_ = plane_work_[nz];
}

void DensityField::recompute_marked_and_band() {
  const GridGeometry& g = grid_.geometry;
  const Index nx = g.points[0], ny = g.points[1];
  mark_band();
  summarise_marks();
  last_.points_recomputed = marked_count_;
  changes_.reset(g, false);
  if (marked_count_ == 0) return;
#pragma omp parallel if (marked_count_ >= parallel_points)
  {
    const auto [k_begin, k_end] = slab(omp_get_thread_num(), omp_get_num_threads());
    for (Index line = k_begin * ny; line < k_end * ny; ++line) {
      if (line_last_[line] < line_first_[line]) continue;
      Real* row = grid_.values.data() + std::size_t(line) * nx;
      const std::uint8_t* mark = marked_.data() + std::size_t(line) * nx;
      GridChanges::Word* changed =
          changes_.bits.data() + std::size_t(line) * std::size_t(changes_.words_per_line);
      for (Index i = line_first_[line]; i <= line_last_[line]; ++i) {
        if (!mark[i]) continue;
        row[i] = 0;
        changed[i / GridChanges::word_bits] |= GridChanges::Word{1} << (i % GridChanges::word_bits);
      }
    }
    scatter(members_, k_begin, k_end, true);
    for (Index line = k_begin * ny; line < k_end * ny; ++line) {
      if (line_last_[line] < line_first_[line]) continue;
      std::fill(marked_.begin() + std::ptrdiff_t(line) * nx + line_first_[line],
                marked_.begin() + std::ptrdiff_t(line) * nx + line_last_[line] + 1,
                std::uint8_t{0});
      line_first_[line] = nx;
      line_last_[line] = -1;
      line_in_band_[line] = line_has_band_point(line);
    }
  }
}

void DensityField::scatter(const Sources& sources, Index k_begin, Index k_end, bool masked,
                           GridChanges* touched) {
  if (k_end <= k_begin) return;
  const GridGeometry& g = grid_.geometry;
  const Index nx = g.points[0], ny = g.points[1];
  const Real* gx = grid_x_.data();
  const Real* gy = grid_y_.data();
  const Real* gz = grid_z_.data();
  const Real inverse_spacing = 1.0 / g.spacing;
  const Real radius = kernel_.support_radius(), radius2 = kernel_.support_radius_squared();
  const Real inverse_radius = 1.0 / radius;
  const bool cone = kernel_.kind() == DisplayKernelKind::Cone;
  const ConeLine add_cone = cone_line();
  // Sources in index order, so that every point sums them in that order.
  for (Index m = 0; m < sources.size(); ++m) {
    const Real px = sources.x[m], py = sources.y[m], pz = sources.z[m];
    const auto [k0, k1] = axis_range(pz, radius, g.origin[2], inverse_spacing, k_begin, k_end - 1);
    if (k1 < k0) continue;
    if (masked) {
      // Skip the member unless its footprint's box meets a marked block.
      const auto [i0, i1] = axis_range(px, radius, g.origin[0], inverse_spacing, 0, nx - 1);
      const auto [j0, j1] = axis_range(py, radius, g.origin[1], inverse_spacing, 0, ny - 1);
      bool touches = false;
      for (Index bk = k0 / block_size; bk <= k1 / block_size && !touches; ++bk)
        for (Index bj = j0 / block_size; bj <= j1 / block_size && !touches; ++bj)
          for (Index bi = i0 / block_size; bi <= i1 / block_size && !touches; ++bi)
            touches =
                block_marked_[std::size_t(bi) + std::size_t(blocks_[0]) * (bj + blocks_[1] * bk)] !=
                0;
      if (!touches) continue;
    }
    const Real factor = sources.factor[m];
    for (Index k = k0; k <= k1; ++k) {
      const Real dz = gz[k] - pz;
      const Real in_plane = radius2 - dz * dz;
      if (in_plane <= 0) continue;
      const Real half = std::sqrt(in_plane);  // the support's radius in this plane
      const auto [j0, j1] = axis_range(py, half, g.origin[1], inverse_spacing, 0, ny - 1);
      // The footprint's x-window in this plane, the same on each of its lines, so that the
      // loops below have a fixed trip count (a chord per line cost a square root and a
      // mispredicted loop exit each); its points beyond the support add +0. A line holds at
      // most ceil(2 half / spacing) points within half of a coordinate, one more for
      // rounding; the grid is wider than that by the padding.
      const Index width = std::min(nx, ceil_index(2 * half * inverse_spacing) + 1);
      const Index i0 =
          std::clamp(ceil_index((px - half - g.origin[0]) * inverse_spacing), Index{0}, nx - width);
      const Index i1 = i0 + width - 1;
      for (Index j = j0; j <= j1; ++j) {
        const Index line = j + ny * k;
        Index first = i0, last = i1;
        if (masked) {
          // Only the window's marked segments: each point's term is the same whichever
          // lanes are computed with it, and the others are not added.
          if (line_last_[line] < i0 || line_first_[line] > i1) continue;
          const std::uint8_t* segment = segment_marked_.data() + std::size_t(line) * segments_;
          Index b0 = i0 / segment_size, b1 = i1 / segment_size;
          while (b0 <= b1 && segment[b0] == 0) ++b0;
          while (b1 >= b0 && segment[b1] == 0) --b1;
          if (b1 < b0) continue;
          first = std::max(i0, b0 * segment_size);
          last = std::min(i1, b1 * segment_size + segment_size - 1);
        }
        const Real dy = gy[j] - py;
        const Real across2 = dy * dy + dz * dz;
        if (across2 >= radius2) continue;
        if (touched != nullptr) touched->mark(line, first, last);
        Real* out = grid_.values.data() + std::size_t(line) * nx;
        const std::uint8_t* mark = masked ? marked_.data() + std::size_t(line) * nx : nullptr;
        if (cone) {
          add_cone(gx, out, mark, first, last, px, across2, factor, inverse_radius);
        } else {
          for (Index i = first; i <= last; ++i) {
            const Real d = gx[i] - px;
            const Real term = factor * kernel_.value_squared(d * d + across2);
            out[i] += (mark == nullptr || mark[i] != 0) ? term : 0.0;
          }
        }
      }
    }
  }
}

}  // namespace sphcut
