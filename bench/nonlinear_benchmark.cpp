// The nonlinear material models (docs/nonlinear.md "Cost"): the explicit step (Beeman) of
// the linear, corotational and Neo-Hookean models on the variational operator, thesis cube
// 9^3 and the 46^3 cube (default material, spacing 1, dt = 0.01, every face stress-free),
// one OpenMP thread; and the implicit corotational step (backward Euler, Cholesky
// preconditioner) at multiples of the explicit limit on the 9^3 cube.
//
// Counters:
//   steps             steps per second (wall clock)
//   krylov_per_step   Krylov iterations per implicit step
//   energy_ratio      kinetic + elastic energy after the 20 timed steps over its start (<= 1:
//                     no growth; the first steps at a large dt store the stretch of their
//                     tangent-line step, omega dt ~ 1.5 rad at 100 dt_max)
#include <benchmark/benchmark.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <memory>
#include <utility>
#include <vector>

#include "sphcut/core/implicit_nonlinear.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/nonlinear_force.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace {

constexpr double kDt = 0.01;

const sphcut::MaterialModel kModels[] = {sphcut::MaterialModel::Linear,
                                         sphcut::MaterialModel::Corotational,
                                         sphcut::MaterialModel::NeoHookean};

// The latest model only (three 46^3 variational models at once would need ~3 GB).
const sphcut::Model& model_for(int n, int model) {
  static std::pair<int, int> key{-1, -1};
  static std::unique_ptr<sphcut::Model> slot;
  if (key != std::pair<int, int>{n, model}) {
    key = {n, model};
    slot.reset();
    sphcut::ModelSpec spec;
    spec.body.counts = {n, n, n};
    spec.body.spacing = 1.0;
    spec.operator_kind = sphcut::OperatorKind::Variational;
    spec.material.model = kModels[model];
    slot = std::make_unique<sphcut::Model>(sphcut::build_model(spec));
  }
  return *slot;
}

// A dilation by 1 % and a turn about z at 0.05 rad per unit time: every step works on
// non-trivial values, and the turn is what the nonlinear models are for.
sphcut::State moving_state(const sphcut::Model& model) {
  sphcut::State state = sphcut::make_state(model);
  const sphcut::Vec3 centre = 0.5 * model.lattice.body.extent();
  for (const sphcut::Index i : model.op.rows) {
    const sphcut::Vec3 r = model.reference_position[i] - centre;
    state.displacement[i] = 0.01 * r;
    state.velocity[i] = sphcut::Vec3(0, 0, 0.05).cross(r);
  }
  return state;
}

double energy(const sphcut::Model& model, const sphcut::State& s) {
  double e = sphcut::nonlinear_elastic_energy(model, s.displacement);
  for (const sphcut::Index i : model.op.rows)
    e += 0.5 * model.particle_mass * s.velocity[i].squaredNorm();
  return e;
}

// range(0): particles per edge; range(1): 0 linear, 1 corotational, 2 Neo-Hookean.
void BM_NonlinearExplicitStep(benchmark::State& bench) {
  omp_set_num_threads(1);
  const sphcut::Model& model =
      model_for(static_cast<int>(bench.range(0)), static_cast<int>(bench.range(1)));
  sphcut::State state = moving_state(model);
  for (int k = 0; k < 5; ++k) sphcut::step(model, state, kDt, {});
  for (auto _ : bench) {
    sphcut::step(model, state, kDt, {});
    benchmark::DoNotOptimize(state.displacement.data());
  }
  bench.counters["steps"] =
      benchmark::Counter(static_cast<double>(bench.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NonlinearExplicitStep)
    ->ArgsProduct({{9, 46}, {0, 1, 2}})
    ->ArgNames({"n", "model"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// range(0): dt over the explicit (Beeman) limit; range(1): 0 the fixed-rotation step (what
// step() does), 1 Newton on the true corotational force (NewtonSettings::corotational_newton);
// 9^3, corotational, backward Euler.
void BM_ImplicitCorotationalStep(benchmark::State& bench) {
  omp_set_num_threads(1);
  const sphcut::Model& model = model_for(9, 1);
  const double dt =
      static_cast<double>(bench.range(0)) * sphcut::estimate_stability(model).dt_beeman;
  sphcut::IntegratorSettings settings;
  settings.kind = sphcut::IntegratorKind::BackwardEuler;
  settings.solver.preconditioner = sphcut::PreconditionerKind::Cholesky;
  sphcut::State state = moving_state(model);
  const double start = energy(model, state);
  long krylov = 0, steps = 0;
  sphcut::NewtonSettings newton;
  newton.corotational_newton = bench.range(1) == 1;
  for (auto _ : bench) {
    sphcut::implicit_nonlinear_step(model, nullptr, nullptr, state, dt, settings, newton);
    krylov += state.solve.iterations;
    ++steps;
  }
  bench.counters["steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  bench.counters["krylov_per_step"] = static_cast<double>(krylov) / static_cast<double>(steps);
  bench.counters["energy_ratio"] = energy(model, state) / start;
}
BENCHMARK(BM_ImplicitCorotationalStep)
    ->ArgsProduct({{1, 10, 100}, {0, 1}})
    ->ArgNames({"dt_over_explicit", "newton"})
    ->Iterations(20)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
