// Real-time factor of the explicit and implicit integrators on the SI tissue block
// (scenes/tissue_block_si.json: E = 3 kPa, nu = 0.45, rho = 1000 kg/m^3, T = 1 ms,
// clamped at its base, sagging under gravity) scaled up to ~10k and ~100k material
// particles: 6.4 x 4 x 3.2 cm at 2 mm spacing (32x20x16 = 10,240) and 6.4 x 4 x 4 cm at
// 1 mm (64x40x40 = 102,400). The organ scene of issue 7 replaces it once it lands.
// Variational operator, 2 OpenMP threads, solver tolerance 1e-3 (on the 10k block the
// probe error of Newmark at 4 ms was the same, 2.8 %, with 1e-3 and 1e-6: the solve error
// is far below the time error). docs/performance.md.
//
// Arguments: range(0) case (0: 10k, 1: 100k); range(1) integrator (0 Beeman, 2 backward
// Euler, 3 Newmark); range(2) dt in microseconds (0: Beeman's stable limit x 0.9).
// Counters:
//   real_time_factor      simulated seconds per wall second (>= 1: real time)
//   iterations_per_step   Krylov iterations per implicit step
//   dt_us                 the step
#include <benchmark/benchmark.h>
#include <omp.h>

#include <map>
#include <memory>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace {

struct Case {
  std::unique_ptr<sphcut::Model> model;
  double dt_beeman = 0;
};

const Case& tissue(int which) {
  static std::map<int, Case> cache;
  Case& c = cache[which];
  if (!c.model) {
    sphcut::ModelSpec spec;
    spec.material = {3000.0, 0.45, 0.001, 1000.0};
    spec.body.spacing = which == 0 ? 0.002 : 0.001;
    spec.body.counts = which == 0 ? sphcut::Int3{32, 20, 16} : sphcut::Int3{64, 40, 40};
    spec.gravity = sphcut::Vec3(0, 0, -9.81);
    spec.boundaries.faces[static_cast<int>(sphcut::Face::MinusZ)].type = sphcut::FaceType::Fixed;
    c.model = std::make_unique<sphcut::Model>(sphcut::build_model(spec));
    c.dt_beeman = sphcut::estimate_stability(*c.model).dt_beeman;
  }
  return c;
}

void BM_TissueRealTime(benchmark::State& bench) {
  omp_set_num_threads(2);
  const Case& c = tissue(static_cast<int>(bench.range(0)));
  const sphcut::Model& m = *c.model;
  sphcut::IntegratorSettings settings;
  settings.kind = static_cast<sphcut::IntegratorKind>(bench.range(1));
  settings.solver.tolerance = 1e-3;
  const double dt =
      bench.range(2) > 0 ? 1e-6 * static_cast<double>(bench.range(2)) : 0.9 * c.dt_beeman;
  sphcut::State s = sphcut::make_state(m);
  for (int i = 0; i < 3; ++i) sphcut::step(m, s, dt, settings);  // start-up, warm start
  std::int64_t iterations = 0, steps = 0;
  for (auto _ : bench) {
    sphcut::step(m, s, dt, settings);
    iterations += s.solve.iterations;
    ++steps;
  }
  bench.counters["real_time_factor"] =
      benchmark::Counter(dt * static_cast<double>(steps), benchmark::Counter::kIsRate);
  bench.counters["iterations_per_step"] =
      sphcut::is_implicit(settings.kind)
          ? static_cast<double>(iterations) / static_cast<double>(steps)
          : 0.0;
  bench.counters["dt_us"] = dt * 1e6;
  bench.counters["material"] = static_cast<double>(m.op.row_count());
}

// Beeman at its limit; Newmark and backward Euler at 1 ms (haptics), 4 ms and 16.7 ms
// (a 60 Hz frame).
BENCHMARK(BM_TissueRealTime)
    ->ArgsProduct({{0, 1}, {0}, {0}})
    ->ArgsProduct({{0, 1}, {2, 3}, {1000, 4000, 16667}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

}  // namespace
