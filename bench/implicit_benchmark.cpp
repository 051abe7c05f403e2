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
// Euler, 3 Newmark); range(2) dt in microseconds (0: Beeman's stable limit x 0.9);
// range(3) preconditioner (0 block Jacobi, 1 incomplete Cholesky, 2 sparse Cholesky, 3
// multigrid; the factorisation or hierarchy is computed in the warm-up steps, and kept: no
// cut here).
//
// BM_TissueCutRealTime: the same block while a scalpel cuts it (the run loop, run_scene,
// of scenes/tissue_block_implicit_cut.json's cut scaled to the block): range(0) spacing in
// tenths of a millimetre, range(1) integrator, range(2) dt in microseconds, range(3)
// preconditioner; real time is the run loop's wall time (model building excluded).
// Counters:
//   real_time_factor      simulated seconds per wall second (>= 1: real time)
//   iterations_per_step   Krylov iterations per implicit step
//   dt_us                 the step
#include <benchmark/benchmark.h>
#include <omp.h>

#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/scene.hpp"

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
  settings.solver.preconditioner = static_cast<sphcut::PreconditionerKind>(bench.range(3));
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
// The factorisations on the 10k block only (the exact one's factorisation did not finish
// there in 400 s, on a loaded machine; docs/performance.md).
BENCHMARK(BM_TissueRealTime)
    ->ArgsProduct({{0, 1}, {0}, {0}, {0}})
    ->ArgsProduct({{0, 1}, {2, 3}, {1000, 4000, 16667}, {0}})
    ->ArgsProduct({{0}, {3}, {4000, 16667}, {1}})
    ->ArgsProduct({{0, 1}, {3}, {1000, 4000, 16667}, {3}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

// The block of about 6.4 x 4 x 3.2 cm (as the 10k case) at `spacing`, base clamped, a vertical
// split cut through its upper half along y in 0.3 s: the simulated 0.3 s are all cut.
std::string cut_scene(double spacing, int integrator, double dt, int preconditioner) {
  nlohmann::json j;
  j["name"] = "tissue_block_cut_benchmark";
  j["material"] = {{"youngs_modulus", 3000.0},
                   {"poisson_ratio", 0.45},
                   {"relaxation_time", 0.001},
                   {"density", 1000.0}};
  j["operator"] = "variational";
  // About 6.4 x 4 x 3.2 cm: the counts rounded to whole spacings.
  auto count = [spacing](double length) { return static_cast<int>(length / spacing + 0.5); };
  j["body"] = {{"particles", {count(0.064), count(0.04), count(0.032)}},
               {"spacing", spacing},
               {"origin", {0, 0, 0}}};
  j["boundaries"] = {{"-z", {{"type", "fixed"}}}};
  j["gravity"] = {0, 0, -9.81};
  const char* kinds[] = {"beeman", "euler_cromer", "backward_euler", "newmark"};
  const char* preconditioners[] = {"block_jacobi", "incomplete_cholesky", "cholesky", "multigrid"};
  j["time"] = {
      {"dt", dt}, {"steps", static_cast<int>(0.3 / dt + 0.5)}, {"integrator", kinds[integrator]}};
  if (integrator >= 2)
    j["time"]["solver"] = {{"tolerance", 1e-3},
                           {"preconditioner", preconditioners[preconditioner]}};
  j["output"] = {{"interval", 0}};
  j["cutting"] = nlohmann::json::parse(R"({"method": "split", "positions": "reference",
      "blade": {"length": 0.032},
      "path": [{"time": 0.0, "tip": [0.0325, -0.01, 0.016], "edge": [0, 0, 1]},
               {"time": 0.3, "tip": [0.0325, 0.05, 0.016], "edge": [0, 0, 1]}]})");
  return j.dump();
}

void BM_TissueCutRealTime(benchmark::State& bench) {
  const double spacing = 1e-4 * static_cast<double>(bench.range(0));
  const int integrator = static_cast<int>(bench.range(1));
  const std::string text =
      cut_scene(spacing, integrator, 1e-6 * static_cast<double>(bench.range(2)),
                static_cast<int>(bench.range(3)));
  const sphcut::Scene scene = sphcut::parse_scene(text);
  sphcut::RunOptions options;
  options.output_directory = std::filesystem::temp_directory_path() / "sphcut_bench_cut";
  options.threads = 2;
  options.force = true;  // Beeman's dt is chosen near its limit by the caller
  double simulated = 0, wall = 0, iterations = 0, solves = 0;
  sphcut::Index particles = 0;
  for (auto _ : bench) {
    std::filesystem::remove_all(options.output_directory);
    const sphcut::RunSummary r = sphcut::run_scene(scene, text, options);
    bench.SetIterationTime(r.wall_time);
    simulated += r.simulated_time;
    wall += r.wall_time;
    particles = r.material_particles;
    if (r.solver) {
      iterations += static_cast<double>(r.solver->iterations_total);
      solves += static_cast<double>(r.solver->solves);
    }
  }
  std::filesystem::remove_all(options.output_directory);
  bench.counters["real_time_factor"] = simulated / wall;
  bench.counters["iterations_per_step"] = solves > 0 ? iterations / solves : 0.0;
  bench.counters["material"] = static_cast<double>(particles);
}

// 5, 4, 3 and 2 mm (2 mm: the 10k block) with block Jacobi, the incomplete factorisation
// up to 3 mm and the exact one at 5 mm: Newmark at a 60 Hz frame, tolerance 1e-3.
BENCHMARK(BM_TissueCutRealTime)
    ->ArgsProduct({{50, 40, 30, 20}, {3}, {16667}, {0}})
    ->ArgsProduct({{50, 40, 30}, {3}, {16667}, {1}})
    ->Args({50, 3, 16667, 2})
    // Multigrid (rebuilt at every step of the cut), down to 1 mm (82k particles).
    ->ArgsProduct({{50, 40, 30, 20, 15, 10}, {3}, {16667}, {3}})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(1);

}  // namespace
