// Static problems reach the same equilibrium with the implicit integrators as with the
// explicit one (issue 9: within 1 %): a bar in uniaxial stretch and a block sagging under
// gravity, both damped to rest. Backward Euler at 100x the explicit limit gets there in a
// few dozen steps (its numerical damping only helps); Newmark, undamped numerically, needs
// the Kelvin-Voigt damping and more steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

Real largest_velocity(const Model& m, const State& s) {
  Real v = 0;
  for (Index p : m.op.rows) v = std::max(v, s.velocity[p].norm());
  return v;
}

// Runs until every particle moves slower than `rest` (checked every 10 steps).
void run_to_rest(const Model& m, State& s, Real dt, const IntegratorSettings& settings, Real rest,
                 int max_steps) {
  for (int i = 0; i < max_steps; i += 10) {
    for (int k = 0; k < 10; ++k) step(m, s, dt, settings);
    if (largest_velocity(m, s) < rest) return;
  }
  ADD_FAILURE() << "not at rest after " << max_steps << " steps: |u| = " << largest_velocity(m, s);
}

// Largest |d_implicit - d_explicit| over the largest |d_explicit|.
Real relative_difference(const Model& m, const State& implicit, const State& explicit_state) {
  Real diff = 0, scale = 0;
  for (Index p : m.op.rows) {
    diff = std::max(diff, (implicit.displacement[p] - explicit_state.displacement[p]).norm());
    scale = std::max(scale, explicit_state.displacement[p].norm());
  }
  return diff / scale;
}

void compare_equilibria(const ModelSpec& spec,
                        const std::function<void(const Model&, State&)>& init, const char* what) {
  const Model m = build_model(spec);
  const StabilityEstimate e = estimate_stability(m);
  State reference = make_state(m);
  init(m, reference);
  // Explicit reference: Beeman at half its limit until at rest to 1e-9 (displacements of
  // order 0.1-1: the remaining motion moves them by far less than 1e-4 of that).
  run_to_rest(m, reference, 0.5 * e.dt_beeman, IntegratorSettings{}, 1e-9, 200000);
  for (IntegratorKind kind : {IntegratorKind::BackwardEuler, IntegratorKind::Newmark}) {
    IntegratorSettings settings;
    settings.kind = kind;
    settings.solver.tolerance = 1e-10;
    State s = make_state(m);
    init(m, s);
    const Real dt = (kind == IntegratorKind::BackwardEuler ? 100 : 10) * e.dt_beeman;
    run_to_rest(m, s, dt, settings, 1e-9, 20000);
    const Real difference = relative_difference(m, s, reference);
    std::printf("%s, kind %d, dt %.3g (%.0fx explicit): %lld steps, difference %.3g\n", what,
                int(kind), dt, dt / e.dt_beeman, static_cast<long long>(s.step), difference);
    EXPECT_LT(difference, 0.01) << what << ", kind " << int(kind);  // issue 9: within 1 %
  }
}

TEST(ImplicitEquilibrium, UniaxialStretchMatchesTheExplicitEquilibrium) {
  ModelSpec spec;
  spec.body.counts = {12, 4, 4};
  spec.body.spacing = 1.0;
  spec.material = {1.0, 0.45, 2.0, 1.0};
  const Real length = spec.body.extent().x();
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  spec.boundaries.faces[static_cast<int>(Face::PlusX)] = {FaceType::Fixed, {}};
  spec.boundaries.faces[static_cast<int>(Face::PlusX)].displacement.offset =
      Vec3(0.1 * length, 0, 0);
  compare_equilibria(
      spec,
      [](const Model& m, State& s) {
        for (Index p : m.op.rows) s.displacement[p] = Vec3(0.1 * m.reference_position[p].x(), 0, 0);
      },
      "uniaxial stretch");
}

TEST(ImplicitEquilibrium, GravitySagMatchesTheExplicitEquilibrium) {
  ModelSpec spec;
  spec.body.counts = {6, 5, 4};
  spec.body.spacing = 1.0;
  spec.material = {1.0, 0.45, 1.0, 1.0};
  spec.gravity = Vec3(0, 0, -0.01);
  spec.boundaries.faces[static_cast<int>(Face::MinusZ)].type = FaceType::Fixed;
  compare_equilibria(
      spec, [](const Model&, State&) {}, "gravity sag");
}

}  // namespace
}  // namespace sphcut
