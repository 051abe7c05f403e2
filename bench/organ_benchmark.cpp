// BM_OrganRealTime: the organ scene of issue 7 (scenes/liver_clamped_si.json: the liver
// mesh, E = 3 kPa, nu = 0.45, rho = 1000 kg/m^3, T = 0.5 ms, clamped in its bed, sagging
// under gravity while a scalpel splits the left lobe from t = 0.01 s and is drawn back by
// t = 0.21 s) resampled at a finer spacing, run through the run loop (run_scene) for the
// scene's first 0.25 s: the whole cut. Explicit Beeman against implicit Newmark and
// backward Euler at equal accuracy on the scene's two displacement probes (issue 9;
// docs/performance.md).
//
// Accuracy: each case's probe trajectories are compared with a reference run, Beeman at
// 0.35 x its stable limit (half the benchmark's Beeman step, so the Beeman case's own error
// is measured too; Beeman is second order, so its error is about 4/3 of that difference).
// probe_error = max over steps and probes of |d - d_ref| / max over time and probes of
// |d_ref|, the reference interpolated linearly to the case's step times.
//
// Arguments: range(0) spacing in tenths of a millimetre (36: about 10k material particles,
// 17: about 100k); range(1) integrator (0 Beeman, 2 backward Euler, 3 Newmark); range(2) dt
// in microseconds (0: 0.7 x Beeman's stable limit before the cut: the cut lowers the limit
// by about 20 %, docs/instruments.md); range(3) preconditioner (0 block Jacobi, 3
// multigrid). Solver tolerance 1e-3 (the probe error is the time step's, not the solve's:
// docs/performance.md). 2 OpenMP threads. One iteration per case: real time is the run
// loop's wall time (the model build is excluded).
// Counters:
//   real_time_factor      simulated seconds per wall second (>= 1: real time)
//   iterations_per_step   Krylov iterations per implicit step
//   probe_error           as above
//   dt_us, material       the step; material particles
#include <benchmark/benchmark.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/scene.hpp"

namespace {

const std::filesystem::path scenes_directory = std::filesystem::path(SPHCUT_SOURCE_DIR) / "scenes";
constexpr double window = 0.25;  // simulated seconds: the cut goes in and comes back out

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The shipped liver scene at `spacing`, with the given integrator and step.
std::string organ_scene(double spacing, int integrator, double dt, int preconditioner) {
  nlohmann::json j = nlohmann::json::parse(read_text(scenes_directory / "liver_clamped_si.json"));
  j["body"]["spacing"] = spacing;
  const char* kinds[] = {"beeman", "euler_cromer", "backward_euler", "newmark"};
  const char* preconditioners[] = {"block_jacobi", "incomplete_cholesky", "cholesky", "multigrid"};
  j["time"] = {{"dt", dt},
               {"steps", static_cast<int>(std::lround(window / dt))},
               {"integrator", kinds[integrator]}};
  if (integrator >= 2)
    j["time"]["solver"] = {{"tolerance", 1e-3},
                           {"preconditioner", preconditioners[preconditioner]}};
  j["output"] = {{"interval", 0}};
  return j.dump();
}

// Beeman's stable step of the uncut model at `spacing` (cached: the build samples the mesh).
double beeman_limit(double spacing) {
  static std::map<double, double> cache;
  auto [it, fresh] = cache.try_emplace(spacing, 0.0);
  if (fresh) {
    const sphcut::Scene scene =
        sphcut::parse_scene(organ_scene(spacing, 0, 1e-4, 0), scenes_directory);
    it->second = sphcut::estimate_stability(sphcut::build_model(scene.model)).dt_beeman;
  }
  return it->second;
}

// Probe displacements per step: time, then 3 values per probe.
struct Trajectory {
  std::vector<double> time;
  std::vector<std::vector<double>> values;
};

Trajectory read_probes(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  Trajectory t;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string field;
    std::getline(s, field, ',');  // step
    std::getline(s, field, ',');
    t.time.push_back(std::stod(field));
    std::vector<double> row;
    while (std::getline(s, field, ',')) row.push_back(std::stod(field));
    t.values.push_back(std::move(row));
  }
  return t;
}

struct Outcome {
  sphcut::RunSummary summary;
  Trajectory probes;
};

Outcome run_organ(const std::string& text, const std::string& name) {
  const sphcut::Scene scene = sphcut::parse_scene(text, scenes_directory);
  sphcut::RunOptions options;
  options.output_directory = std::filesystem::temp_directory_path() / ("sphcut_bench_" + name);
  options.threads = 2;
  options.force = true;  // the implicit steps are far above the explicit limit
  std::filesystem::remove_all(options.output_directory);
  Outcome o{sphcut::run_scene(scene, text, options), {}};
  o.probes = read_probes(options.output_directory / "probes.csv");
  std::filesystem::remove_all(options.output_directory);
  return o;
}

const Trajectory& reference(double spacing) {
  static std::map<double, Trajectory> cache;
  auto it = cache.find(spacing);
  if (it == cache.end()) {
    const double dt = 0.35 * beeman_limit(spacing);
    it = cache.emplace(spacing, run_organ(organ_scene(spacing, 0, dt, 0), "organ_reference").probes)
             .first;
  }
  return it->second;
}

// The probes' largest displacement difference (vector norm per probe) relative to the
// reference's largest displacement.
double probe_error(const Trajectory& run, const Trajectory& ref) {
  double largest = 0, worst = 0;
  for (const auto& row : ref.values)
    for (std::size_t k = 0; k + 2 < row.size(); k += 3)
      largest = std::max(largest, std::hypot(row[k], row[k + 1], row[k + 2]));
  std::size_t j = 0;
  for (std::size_t i = 0; i < run.time.size(); ++i) {
    const double t = run.time[i];
    while (j + 2 < ref.time.size() && ref.time[j + 1] < t) ++j;
    const double span = ref.time[j + 1] - ref.time[j];
    const double w = span > 0 ? std::clamp((t - ref.time[j]) / span, 0.0, 1.0) : 0.0;
    const auto& a = ref.values[j];
    const auto& b = ref.values[j + 1];
    const auto& r = run.values[i];
    for (std::size_t k = 0; k + 2 < r.size(); k += 3) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double interpolated = (1 - w) * a[k + c] + w * b[k + c];
        d2 += (r[k + c] - interpolated) * (r[k + c] - interpolated);
      }
      worst = std::max(worst, std::sqrt(d2));
    }
  }
  return largest > 0 ? worst / largest : 0.0;
}

void BM_OrganRealTime(benchmark::State& bench) {
  omp_set_num_threads(2);
  const double spacing = 1e-4 * static_cast<double>(bench.range(0));
  const int integrator = static_cast<int>(bench.range(1));
  const double dt =
      bench.range(2) > 0 ? 1e-6 * static_cast<double>(bench.range(2)) : 0.7 * beeman_limit(spacing);
  const std::string text = organ_scene(spacing, integrator, dt, static_cast<int>(bench.range(3)));
  const Trajectory& ref = reference(spacing);
  Outcome o;
  for (auto _ : bench) {
    o = run_organ(text, "organ");
    bench.SetIterationTime(o.summary.wall_time);
  }
  const sphcut::RunSummary& r = o.summary;
  bench.counters["real_time_factor"] = r.simulated_time / r.wall_time;
  bench.counters["iterations_per_step"] =
      r.solver && r.solver->solves > 0
          ? static_cast<double>(r.solver->iterations_total) / static_cast<double>(r.solver->solves)
          : 0.0;
  bench.counters["probe_error"] = probe_error(o.probes, ref);
  bench.counters["dt_us"] = dt * 1e6;
  bench.counters["material"] = static_cast<double>(r.material_particles);
  if (r.status != sphcut::RunStatus::Completed) bench.SkipWithError(r.message.c_str());
}

// Beeman at 0.7 x its limit; Newmark at 1, 2, 4 ms and a 60 Hz frame (block Jacobi and
// multigrid); backward Euler at 1 ms and 16.7 ms (block Jacobi).
BENCHMARK(BM_OrganRealTime)
    ->ArgsProduct({{36, 17}, {0}, {0}, {0}})
    ->ArgsProduct({{36, 17}, {3}, {1000, 2000, 4000, 16667}, {0, 3}})
    ->ArgsProduct({{36, 17}, {2}, {1000, 16667}, {0}})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(1);

}  // namespace
