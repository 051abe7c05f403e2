#include "sphcut/cutting/cutting_session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "lattice_box.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/parallel.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/blade_contact.hpp"

namespace sphcut {
namespace {

class Stopwatch {
 public:
  explicit Stopwatch(Real& total) : total_(total), start_(std::chrono::steady_clock::now()) {}
  ~Stopwatch() {
    total_ += std::chrono::duration<Real>(std::chrono::steady_clock::now() - start_).count();
  }
  Stopwatch(const Stopwatch&) = delete;
  Stopwatch& operator=(const Stopwatch&) = delete;

 private:
  Real& total_;
  std::chrono::steady_clock::time_point start_;
};

// A converted particle keeps its last d and u (probes on it show them), but its entries
// of the acceleration arrays and the scratch arrays are cleared, as every ghost's are:
// the integrator swaps those arrays whole, so stale values would cycle through the
// accelerations a checkpoint stores, which a resumed run (zero scratch) would not have.
void clear_ghost_accelerations(const Model& model, State& state) {
  for (Index p = 0; p < model.particle_count(); ++p) {
    if (has_state(model.kind[p])) continue;
    for (std::vector<Vec3>* field : {&state.acceleration, &state.previous_acceleration, &state.work,
                                     &state.scratch_displacement, &state.scratch_velocity})
      (*field)[p].setZero();
  }
}

// Whether some particle with state lies within `radius` of the blade's edge segment on the
// current geometry: BodyProximity(current, counted, radius).touches(pose, blade) with
// counted = the particles with state, without building the proximity grid (that build
// sorts and hashes every particle, once per blade pose, which at 100k particles cost more
// than the test it serves). The answer is the same by definition (touches is exact: whether
// some counted particle lies within `radius` of the segment, inclusive), and so are the
// errors. The current positions are formed here, of the particles with state only: their
// shown value is their own d (the ghosts' is a rule of tens of terms each).
// This runs every frame, so it reads the body once, d and the kinds only: the largest |d|
// bounds how far a particle near the blade can have come from, and only the lattice box
// around the segment grown by that and the radius is tested. A non-finite d (or one so
// large that its square overflows) sends it to the exact scan of every particle, which
// names the least such index.
bool blade_touches_body(const Model& model, const std::vector<Vec3>& displacement,
                        const BladePose& pose, const Blade& blade, Real radius) {
  const Index n = model.particle_count();
  const Real r2 = radius * radius;
  const Vec3 tip = pose.tip, edge = pose.edge;
  const Real length = blade.length;
  const auto hit = [&](Index p) {
    const Vec3 x = model.reference_position[p] + displacement[p];
    // squared_distance_to_segment of blade_contact.cpp.
    const Real s = std::clamp((x - tip).dot(edge), Real{0}, length);
    return (x - tip - s * edge).squaredNorm() <= r2;
  };
  // The largest |d|^2, and whether any is not finite: deterministic max reductions.
  Real largest = 0;
  int suspect = 0;
  // clang-format off
#pragma omp parallel for if (n >= parallel_threshold) schedule(static) \
    reduction(max : largest, suspect)
  // clang-format on
  for (Index p = 0; p < n; ++p) {
    if (!has_state(model.kind[p])) continue;
    const Real d2 = displacement[p].squaredNorm();
    if (d2 <= std::numeric_limits<Real>::max()) {
      largest = std::max(largest, d2);
    } else {
      suspect = 1;
    }
  }
  if (suspect != 0) {
    // Both reductions are a min: the least bad index, and 0 once a particle is hit.
    Index first_bad = n;
    int missed = 1;
    // clang-format off
#pragma omp parallel for if (n >= parallel_threshold) schedule(static) \
    reduction(min : first_bad, missed)
    // clang-format on
    for (Index p = 0; p < n; ++p) {
      if (!has_state(model.kind[p])) continue;
      if (!(model.reference_position[p] + displacement[p]).allFinite()) {
        first_bad = std::min(first_bad, p);
      } else if (hit(p)) {
        missed = 0;
      }
    }
    if (first_bad < n) {
      std::ostringstream m;
      m << "positions[" << first_bad << "]: counted particle at a non-finite position";
      throw std::invalid_argument(m.str());
    }
    if (!tip.allFinite() || !edge.allFinite())
      throw std::invalid_argument("touches: blade pose is not finite");
    return missed == 0;
  }
  if (!tip.allFinite() || !edge.allFinite())
    throw std::invalid_argument("touches: blade pose is not finite");
  // The lattice places within radius + max |d| of the segment.
  const Lattice& lat = model.lattice;
  const Vec3 end = tip + length * edge;
  const auto [first, last] =
      lattice_box_of(lat, tip.cwiseMin(end), tip.cwiseMax(end), radius + std::sqrt(largest));
  for (Index z = first[2]; z <= last[2]; ++z)
    for (Index y = first[1]; y <= last[1]; ++y)
      for (Index x = first[0]; x <= last[0]; ++x) {
        const Index p = lat.index_of({x, y, z});
        if (has_state(model.kind[p]) && hit(p)) return true;
      }
  return false;
}

}  // namespace

void validate(const CuttingSettings& settings) {
  if (!std::isfinite(settings.blade.length) || settings.blade.length <= 0) {
    std::ostringstream m;
    m << "blade.length = " << settings.blade.length << ": must be finite and > 0";
    throw std::invalid_argument(m.str());
  }
}

std::vector<Vec3> current_positions(const Model& model, const State& state) {
  const Index n = model.particle_count();
  std::vector<Vec3> x(n);
#pragma omp parallel for if (n >= parallel_threshold) schedule(static)
  for (Index p = 0; p < n; ++p)
    x[p] = model.reference_position[p] + displayed_value(model, p, state.displacement);
  return x;
}

CuttingSession::CuttingSession(const Model& model, const CuttingSettings& settings)
    : settings_((validate(settings), settings)),
      generator_(model.lattice.body.spacing, settings.blade) {}

bool CuttingSession::apply(Model& model, State& state, const CutSurface& surface) {
  // The reference positions are passed as they are (no copy of a whole array per surface).
  const SplitResult r = settings_.positions == CutPositions::Current
                            ? split_along(model, surface, current_positions(model, state))
                            : split_along(model, surface, model.reference_position);
  surfaces_.push_back(surface);
  ++statistics_.surfaces;
  statistics_.pairs_severed += r.edit.pairs_severed;
  statistics_.edge_links += r.edge_links;
  statistics_.rows_recompiled += r.edit.rows_recompiled;
  if (r.edit.pairs_severed == 0) return false;
  mark_rows_changed(model, state, r.edit.recompiled);
  return true;
}

void CuttingSession::prepare(Model& model) {
  // Before the first cut: its rows and the next ones' then go to memory already written.
  if (room_reserved_) return;
  reserve_cut_room(model.op);
  prepare_edits(model, settings_.blade.length);
  room_reserved_ = true;
}

bool CuttingSession::move_to(Model& model, State& state, const BladePose& pose, bool corner) {
  Stopwatch watch(statistics_.seconds);
  prepare(model);
  // The collision test runs on the current geometry (thesis 3.3.1), whatever decides
  // the sides.
  const bool inside = blade_touches_body(model, state.displacement, pose, settings_.blade,
                                         default_contact_radius(model.lattice.body.spacing));

  if (settings_.method == CutMethod::Convert) {
    if (!inside) return false;
    const ConvertResult r =
        settings_.positions == CutPositions::Current
            ? convert_under_blade(model, pose, settings_.blade, current_positions(model, state))
            : convert_under_blade(model, pose, settings_.blade, model.reference_position);
    statistics_.converted += r.converted;
    statistics_.volume_lost += r.volume_lost;
    statistics_.rows_recompiled += r.edit.rows_recompiled;
    if (r.converted == 0) return false;
    clear_ghost_accelerations(model, state);
    mark_topology_change(state);
    return true;
  }
  const std::optional<CutSurface> surface =
      corner ? generator_.corner(pose, inside) : generator_.update(pose, inside);
  return surface && apply(model, state, *surface);
}

void CuttingSession::restore(const CuttingProgress& progress) {
  generator_.restore(progress.generator);
  surfaces_ = progress.surfaces;
  statistics_ = progress.statistics;
}

bool CuttingSession::finish(Model& model, State& state) {
  Stopwatch watch(statistics_.seconds);
  if (settings_.method == CutMethod::Convert) return false;
  const std::optional<CutSurface> surface = generator_.finish();
  return surface && apply(model, state, *surface);
}

}  // namespace sphcut
