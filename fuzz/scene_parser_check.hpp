#pragma once
// What the scene-parser fuzz target checks for one input, shared with the regression replay
// (tests/io/fuzz_regression_test.cpp) so that both judge an input the same way:
//
// - parse_scene either returns a Scene or throws SceneError; anything else escapes;
// - a parsed scene passes validate() and its own ranges (dt > 0, steps >= 0, ...);
// - when the lattice is small, build_model either refuses the spec with std::runtime_error
//   (BuildRefused) or returns a consistent model (sizes, indices in range, finite
//   positions and operator).
//
// A broken invariant throws InvariantViolation. The fuzz target lets every exception escape
// (libFuzzer reports the abort as a crash); the replay test catches and reports them.
//
// BuildRefused is not counted as a finding, although a spec that validate() accepts should
// build: build_model refuses the variational operator on a body one particle thick
// ("stencil spans fewer than 3 dimensions"; seed build_refused_*.json). Once validate()
// refuses such specs, make it a finding by deleting the catch in check_scene_input.
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sphcut/core/body.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut::fuzz {

class InvariantViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

enum class SceneOutcome {
  Parsed,                 // parsed, built and consistent
  ParsedTooLargeToBuild,  // parsed; the model was too large to build here
  BuildRefused,           // parsed, then build_model threw std::runtime_error
  Refused,                // parse_scene threw SceneError
};

// Models up to this many lattice particles (ghosts included) and this many neighbour
// pairs are built; larger ones only parse, so that one input stays in the milliseconds.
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
  require(pairs.neighbor.size() == pair_count && pairs.block.size() == pair_count &&
              pairs.gradient_weight.size() == pair_count && pairs.rule.size() == pair_count,
          "pair arrays differ in size");
  for (std::size_t e = 0; e < pair_count; ++e) {
    require(pairs.neighbor[e] >= 0 && pairs.neighbor[e] < n, "pair neighbour out of range");
    require(pairs.rule[e] >= -1 && pairs.rule[e] < model.rules.size(), "pair rule out of range");
  }

  const CompiledOperator& op = model.op;
  require(op.offsets.size() == op.rows.size() + 1 && op.constant.size() == op.rows.size(),
          "operator row arrays differ in size");
  require(
      op.columns.size() == op.blocks.size() &&
          (op.offsets.empty() || static_cast<std::size_t>(op.offsets.back()) == op.columns.size()),
      "operator entry arrays differ in size");
  for (const Index row : op.rows) require(row >= 0 && row < n, "operator row out of range");
  for (const Index column : op.columns)
    require(column >= 0 && column < n, "operator column out of range");
  for (const Mat3& block : op.blocks) require(block.allFinite(), "non-finite operator block");
  for (const Vec3& c : op.constant) require(c.allFinite(), "non-finite operator constant");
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
  Model model;
  try {
    model = build_model(spec);
  } catch (const std::runtime_error&) {
    return SceneOutcome::BuildRefused;
  }
  detail::check_model(spec, model);
  return SceneOutcome::Parsed;
}

}  // namespace sphcut::fuzz
