#pragma once
// What the scene-parser fuzz target checks for one input, shared with the regression replay
// (tests/io/fuzz_regression_test.cpp) so that both judge an input the same way:
//
// - parse_scene either returns a Scene or throws SceneError; anything else escapes;
// - a parsed scene passes validate() and its own ranges (dt > 0, steps >= 0, ...);
// - its scripted cut, if any, passes the cutting validate()s, and the blade's pose along
//   the path is finite with a unit edge;
// - when the lattice is small, build_model returns a consistent model (sizes, indices in
//   range, finite positions and operator): a spec that validate() accepts must build.
//
// No finding is open: the check has no exemptions (docs/reliability.md, "Found so far").
// A broken invariant throws
// InvariantViolation. The fuzz target lets every exception escape
// (libFuzzer reports the abort as a crash); the replay test catches and reports them.
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sphcut/core/body.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/cutting/scalpel.hpp"
#include "sphcut/io/scene.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "sphcut/surface/organ_surface.hpp"

namespace sphcut::fuzz {

class InvariantViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

enum class SceneOutcome {
  Parsed,                 // parsed, built and consistent
  ParsedTooLargeToBuild,  // parsed; the model is too large to build here
  Refused,                // parse_scene threw SceneError
};

// Models up to this many lattice particles (ghosts included) and this many neighbour
// pairs are built; larger ones only parse. Under ASan, UBSan and coverage instrumentation
// the default 9x9x9 cube (2197 particles) takes about a second to build, so a higher limit
// would spend the fuzzing time on a few model builds instead of the parser.
inline constexpr double max_built_particles = 1000;
inline constexpr double max_built_pairs = 50000;

namespace detail {

inline void require(bool condition, const std::string& what) {
  if (!condition) throw InvariantViolation("scene parser invariant: " + what);
}

inline void check_model(const ModelSpec& spec, const Model& model) {
  const Index n = model.particle_count();
  const Index layers = ghost_layers_for(spec.smoothing_ratio);
  double expected_particles = 1, expected_material = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    expected_particles *= spec.body.counts[a] + 2.0 * layers;
    expected_material *= spec.body.counts[a];
  }
  require(n == expected_particles, "particle count != product of (counts + 2 layers)");
  require(model.count(ParticleKind::Material) == expected_material,
          "material count != product of counts");
  const auto size = static_cast<std::size_t>(n);
  require(model.reference_position.size() == size && model.nearest_material.size() == size &&
              model.display_rule.size() == size,
          "per-particle arrays differ in size");
  for (std::size_t p = 0; p < size; ++p) {
    require(model.reference_position[p].allFinite(), "non-finite reference position");
    const Index m = model.nearest_material[p];
    require(m >= 0 && m < n && model.kind[static_cast<std::size_t>(m)] == ParticleKind::Material,
            "nearest_material is not a material particle");
  }

  const PairTable& pairs = model.pairs;
  require(pairs.offsets.size() == size + 1 && pairs.offsets.front() == 0,
          "pair offsets have the wrong size");
  for (std::size_t p = 0; p < size; ++p)
    require(pairs.offsets[p] <= pairs.offsets[p + 1], "pair offsets decrease");
  const auto pair_count = static_cast<std::size_t>(pairs.offsets.back());
  const bool strong_form = model.spec.operator_kind != OperatorKind::Variational;
  require(pairs.neighbor.size() == pair_count &&
              pairs.block.size() == (strong_form ? pair_count : 0) &&
              pairs.gradient_weight.size() == pair_count && pairs.rule.size() == pair_count,
          "pair arrays differ in size");
  for (std::size_t e = 0; e < pair_count; ++e) {
    require(pairs.neighbor[e] >= 0 && pairs.neighbor[e] < n, "pair neighbour out of range");
    require(pairs.rule[e] >= -1 && pairs.rule[e] < model.rules.size(), "pair rule out of range");
  }

  const CompiledOperator& op = model.op;
  require(op.offsets.size() == op.rows.size() + 1 && op.constant.size() == op.rows.size(),
          "operator row arrays differ in size");
  require(op.offsets.empty() || static_cast<std::size_t>(op.offsets.back()) == op.columns.size(),
          "operator entry arrays differ in size");
  if (op.block_start.empty()) {
    require(op.columns.size() == op.blocks.size(), "operator blocks differ from its entries");
  } else {
    require(op.block_start.size() == op.rows.size(), "operator block starts differ from its rows");
    for (Index r = 0; r < op.row_count(); ++r) {
      const Index start = op.block_start[r], length = op.offsets[r + 1] - op.offsets[r];
      if (start < 0)
        require(op.stencil.describes(op.row_count()),
                "an operator row reads a stencil that does not describe the operator");
      else
        require(static_cast<std::size_t>(start + length) <= op.blocks.size(),
                "operator row blocks out of range");
    }
  }
  for (const Index row : op.rows) require(row >= 0 && row < n, "operator row out of range");
  for (const Index column : op.columns)
    require(column >= 0 && column < n, "operator column out of range");
  for (const Mat3& block : op.blocks) require(block.allFinite(), "non-finite operator block");
  for (const Vec3& c : op.constant) require(c.allFinite(), "non-finite operator constant");
}

inline void check_cutting(const SceneCutting& cutting) {
  try {
    validate(cutting.settings);
    validate(cutting.path, cutting.settings.blade);
  } catch (const std::invalid_argument& e) {
    throw InvariantViolation(
        std::string("parse_scene accepted a cutting section validate() refuses: ") + e.what());
  }
  const std::vector<ScalpelKeyframe>& keys = cutting.path.keyframes;
  require(keys.size() >= 2, "a scalpel path with fewer than 2 keyframes");
  // At every keyframe, halfway between successive ones, and outside the path's time range.
  std::vector<Real> times{keys.front().time - 1, keys.back().time + 1};
  for (std::size_t i = 0; i < keys.size(); ++i) {
    times.push_back(keys[i].time);
    if (i + 1 < keys.size()) times.push_back(keys[i].time / 2 + keys[i + 1].time / 2);
  }
  for (const Real t : times) {
    const BladePose pose = pose_at(cutting.path, t);
    require(pose.tip.allFinite() && pose.edge.allFinite(), "non-finite blade pose");
    require(std::abs(pose.edge.norm() - 1) < 1e-9, "blade edge not a unit vector");
  }
}

// One surface update costs a kernel term per particle and footprint point, then a marching
// cube per grid point. In the fuzz build 8e6 terms take about 2 s (4^3 particles at
// resolution 48, support 2.1 dx), a tenth of what a finer grid or a wider support can ask
// for (the same body at support 4 makes 6e7): such an update would spend the fuzzing time,
// and libFuzzer's 10 s limit, on one input.
inline constexpr double max_surface_terms = 8e6;
inline constexpr double max_surface_points = 2e6;

// Estimates the two costs of one update of the rest body from the grid DensityField fits
// (density_field.cpp, fit_grid): cells of (longest extent + dx) / resolution, padded by
// the support R and the slack on each side.
inline bool surface_update_affordable(const DensityFieldSettings& d, Real dx, const Model& model) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<Real>::infinity()), hi = -lo;
  double material = 0;
  for (Index p = 0; p < model.particle_count(); ++p) {
    if (!has_state(model.kind[p])) continue;
    lo = lo.cwiseMin(model.reference_position[p]);
    hi = hi.cwiseMax(model.reference_position[p]);
    ++material;
  }
  if (material == 0) return true;
  const Vec3 extent = hi - lo;
  const double spacing = (extent.maxCoeff() + dx) / double(d.resolution);
  const double radius = d.support_ratio * dx;
  double points = 1;
  for (int a = 0; a < 3; ++a)
    points *= std::ceil((extent[a] + 2 * radius) / spacing) + 2.0 * double(d.slack_cells) + 1;
  const double footprint = std::pow(2 * radius / spacing + 1, 3);
  return points <= max_surface_points && material * footprint <= max_surface_terms;
}

// An accepted surface section builds its OrganSurface; on a small built model the surface
// of the body at rest is a closed, oriented mesh.
inline void check_surface(const SurfaceSettings& settings, Real dx, const Model* model) {
  try {
    validate(settings);
    OrganSurface surface(settings, dx);
    if (!model || !surface_update_affordable(settings.density, dx, *model)) return;
    const MeshAnalysis a = analyse_mesh(surface.update(*model, make_state(*model)));
    require(a.closed_manifold && a.consistently_oriented, "rest surface not closed and oriented");
  } catch (const std::invalid_argument& e) {
    throw InvariantViolation(std::string("parse_scene accepted a surface section that fails: ") +
                             e.what());
  }
}

}  // namespace detail

inline SceneOutcome check_scene_input(std::string_view text) {
  Scene scene;
  try {
    scene = parse_scene(text);
  } catch (const SceneError&) {
    return SceneOutcome::Refused;
  }
  using detail::require;
  try {
    validate(scene.model);
  } catch (const std::invalid_argument& e) {
    throw InvariantViolation(std::string("parse_scene accepted a spec validate() refuses: ") +
                             e.what());
  }
  require(std::isfinite(scene.dt) && scene.dt > 0, "dt not finite and > 0");
  require(scene.steps >= 0, "steps < 0");
  require(scene.output_interval >= 0, "output interval < 0");
  if (scene.cutting) detail::check_cutting(*scene.cutting);
  if (scene.surface) detail::check_surface(*scene.surface, scene.model.body.spacing, nullptr);

  const ModelSpec& spec = scene.model;
  const Index layers = ghost_layers_for(spec.smoothing_ratio);
  double particles = 1, material = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    particles *= spec.body.counts[a] + 2.0 * layers;
    material *= spec.body.counts[a];
  }
  // A stencil holds at most (2 * 2.5 h / dx + 1)^3 particles.
  const double stencil = std::pow(5 * spec.smoothing_ratio + 1, 3);
  if (particles > max_built_particles || material * stencil > max_built_pairs)
    return SceneOutcome::ParsedTooLargeToBuild;
  const Model model = build_model(spec);
  detail::check_model(spec, model);
  if (scene.surface) detail::check_surface(*scene.surface, spec.body.spacing, &model);
  return SceneOutcome::Parsed;
}

}  // namespace sphcut::fuzz
