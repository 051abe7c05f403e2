// The frame budget with a cut in progress (issue 8): what one frame of the viewer costs
// while a scalpel sweeps through the body. Each frame is
//   1. one physics step (sphcut::step, Beeman, dt = 0.01),
//   2. the cut update: CuttingSession::move_to with the blade's pose of this frame (the
//      contact test on the current geometry, and the split along a cut surface when one
//      is issued, with its row recompile),
//   3. the surface update: OrganSurface::update(model, state) in the moved-particles mode,
// in that order, as the run loop and the viewer's simulation thread do them.
//
// Scene: the default ModelSpec (variational operator, E = 0.7, nu = 0.3, T = 0.2, h = 0.75
// dx), spacing 1, n^3 material particles (9^3: the thesis cube, 13^3 with ghosts; 46^3:
// ~100k, 50^3 with ghosts), the x faces clamped to the thesis's 10 % stretch and the body
// starting in the matching uniaxial equilibrium d = 0.1 (x - c) - 0.03 ((y, z) - c), so
// that nothing moves before the cut and the cut opens as it goes (thesis figure 5-4). The
// blade (length n + 6, vertical, through the whole height) enters at y = -1.5 on the
// mid-plane x = floor(n / 2) (between two lattice columns) and moves along +y by 0.5 dx
// per frame until it has left the far face: a cut surface is issued every 3-4 frames
// (every dx sqrt 3 of motion), 30 fps at 1 cm/s for a 5 cm organ at 46^3. One benchmark
// iteration is one such pass; the counters are per frame (means over every frame of
// every pass, the 99th percentile and the slowest frame, and the share of frames over the
// 16 ms budget; the minor page faults inside the frames, per pass and of the worst frame;
// the untimed CuttingSession::prepare of the first and of the last pass; over several passes
// (--benchmark_min_time), the largest per-frame median and per-frame fastest time: the
// dearest frame's own cost, which a stall of the machine in one pass does not move). Surface:
// resolution 20 (9^3) and 128 (46^3) cells across, the sizes of organ_surface_benchmark.cpp.
//
// BM_SpinStall measures the machine, not sphcut: on every thread, chunks of arithmetic
// that touch no memory, timed one by one. The slowest chunk less the fastest is the
// longest the machine took a thread away (the VMs we run on do, for several ms at a time,
// with no page fault and nothing else running), the floor under any single frame's time.
//
//   OMP_WAIT_POLICY=passive build/bench/sphcut_bench --benchmark_filter=BM_FrameWithCut
#include <benchmark/benchmark.h>
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/surface/organ_surface.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// Minor page faults of the process so far: fresh pages, each about 7-10 us on our VMs.
long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

constexpr double kStretch = 0.1;

sphcut::Vec3 centre_of(int n) { return sphcut::Vec3::Constant(0.5 * n); }

sphcut::AffineField prestretch(int n, double nu) {
  sphcut::AffineField f;
  f.gradient = sphcut::Mat3::Zero();
  f.gradient(0, 0) = kStretch;
  f.gradient(1, 1) = f.gradient(2, 2) = -nu * kStretch;
  // The mid-plane x = c stays where it is, so the blade's plane is the same in the
  // current and the reference configuration.
  f.offset = -f.gradient * centre_of(n);
  return f;
}

const sphcut::Model& pristine_model(int n) {
  static std::map<int, std::unique_ptr<sphcut::Model>> cache;
  std::unique_ptr<sphcut::Model>& slot = cache[n];
  if (!slot) {
    sphcut::ModelSpec spec;
    spec.body.counts = {n, n, n};
    spec.body.spacing = 1.0;
    for (const sphcut::Face f : {sphcut::Face::MinusX, sphcut::Face::PlusX}) {
      sphcut::FaceCondition& c = spec.boundaries.faces[static_cast<int>(f)];
      c.type = sphcut::FaceType::Fixed;
      c.displacement = prestretch(n, spec.material.poisson_ratio);
    }
    slot = std::make_unique<sphcut::Model>(sphcut::build_model(spec));
  }
  return *slot;
}

sphcut::State prestretched_state(const sphcut::Model& model, int n) {
  sphcut::State state = sphcut::make_state(model);
  const sphcut::AffineField f = prestretch(n, model.spec.material.poisson_ratio);
  for (const sphcut::Index i : model.op.rows)
    state.displacement[i] = f.at(model.reference_position[i]);
  return state;
}

void BM_FrameWithCut(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  omp_set_num_threads(static_cast<int>(bench.range(1)));
  const sphcut::Model& pristine = pristine_model(n);
  const double speed = 0.5;  // dx per frame
  const double y_start = -1.5, y_end = n + 1.5;
  const int frames = static_cast<int>(std::ceil((y_end - y_start) / speed));
  sphcut::CuttingSettings cutting;
  cutting.blade.length = n + 6.0;
  sphcut::SurfaceSettings surface_settings;
  surface_settings.density.resolution = n > 20 ? 128 : 20;
  surface_settings.density.mode = sphcut::DensityUpdateMode::MovedParticles;

  double step_ms = 0, cut_ms = 0, surface_ms = 0, frame_ms = 0, worst_ms = 0;
  std::vector<double> frame_times;
  // Every frame index's times over the passes: a pass does the same work at the same
  // frame every time, so a frame index's median is its cost and what lies above it the
  // machine's (a stall in BM_SpinStall's sense, or other load).
  std::vector<std::vector<double>> times_of_frame(static_cast<std::size_t>(frames));
  long faults = 0, worst_frame_faults = 0;
  double first_prepare_ms = -1, prepare_ms = 0;  // untimed set-up: the first and last pass
  double cut_frame_ms = 0, cut_frame_cut_ms = 0, worst_cut_ms = 0;
  long frame_count = 0, cut_frames = 0;
  double surfaces = 0, rows = 0;
  for (auto _ : bench) {
    bench.PauseTiming();
    auto model = std::make_unique<sphcut::Model>(pristine);
    sphcut::State state = prestretched_state(*model, n);
    sphcut::CuttingSession session(*model, cutting);
    const auto prepare_start = Clock::now();
    session.prepare(*model);  // set-up, as the run loop does before its first frame
    const double t_prepare = ms_since(prepare_start);
    first_prepare_ms = first_prepare_ms < 0 ? t_prepare : first_prepare_ms;
    prepare_ms = t_prepare;
    sphcut::OrganSurface surface(surface_settings, model->lattice.body.spacing);
    surface.update(*model, state);  // the first, full pass: before the blade arrives
    bench.ResumeTiming();
    for (int f = 1; f <= frames; ++f) {
      const long faults_before = minor_faults();
      const auto start = Clock::now();
      sphcut::step(*model, state, 0.01, {});
      const double t_step = ms_since(start);
      const auto cut_start = Clock::now();
      const sphcut::BladePose pose{
          sphcut::Vec3(std::floor(0.5 * n), std::min(y_start + speed * f, y_end), -3.0),
          sphcut::Vec3::UnitZ()};
      const bool changed = session.move_to(*model, state, pose);
      const double t_cut = ms_since(cut_start);
      const auto surface_start = Clock::now();
      benchmark::DoNotOptimize(surface.update(*model, state).vertices.data());
      const double t_surface = ms_since(surface_start);
      const double t_frame = ms_since(start);
      const long frame_faults = minor_faults() - faults_before;
      faults += frame_faults;
      worst_frame_faults = std::max(worst_frame_faults, frame_faults);
      step_ms += t_step;
      cut_ms += t_cut;
      surface_ms += t_surface;
      frame_ms += t_frame;
      worst_ms = std::max(worst_ms, t_frame);
      frame_times.push_back(t_frame);
      times_of_frame[static_cast<std::size_t>(f - 1)].push_back(t_frame);
      ++frame_count;
      if (changed) {
        ++cut_frames;
        cut_frame_ms += t_frame;
        cut_frame_cut_ms += t_cut;
        worst_cut_ms = std::max(worst_cut_ms, t_cut);
      }
    }
    surfaces += static_cast<double>(session.statistics().surfaces);
    rows += static_cast<double>(session.statistics().rows_recompiled);
    bench.PauseTiming();
    model.reset();  // freed untimed
    bench.ResumeTiming();
  }
  const double per_frame = 1.0 / static_cast<double>(std::max(frame_count, 1L));
  const double per_cut = 1.0 / static_cast<double>(std::max(cut_frames, 1L));
  const double passes = static_cast<double>(bench.iterations());
  bench.counters["particles"] = static_cast<double>(pristine.particle_count());
  bench.counters["frames"] = static_cast<double>(frames);
  bench.counters["frame_ms"] = frame_ms * per_frame;
  bench.counters["step_ms"] = step_ms * per_frame;
  bench.counters["cut_ms"] = cut_ms * per_frame;
  bench.counters["surface_ms"] = surface_ms * per_frame;
  bench.counters["worst_frame_ms"] = worst_ms;
  std::sort(frame_times.begin(), frame_times.end());
  if (!frame_times.empty()) {
    const auto at = static_cast<std::size_t>(0.99 * static_cast<double>(frame_times.size() - 1));
    bench.counters["p99_frame_ms"] = frame_times[at];
  }
  bench.counters["over_16ms"] =  // the share of frames over the budget
      static_cast<double>(frame_times.end() -
                          std::upper_bound(frame_times.begin(), frame_times.end(), 16.0)) *
      per_frame;
  // The frame whose median over the passes is the largest, and the largest of every frame's
  // fastest pass: the cost of the dearest frame with the machine's stalls left out (with 3
  // or more passes a single stalled pass cannot move a median).
  double worst_median = 0, worst_fastest = 0;
  for (std::vector<double>& times : times_of_frame) {
    if (times.empty()) continue;
    std::sort(times.begin(), times.end());
    const std::size_t m = times.size();
    const double median = m % 2 == 1 ? times[m / 2] : 0.5 * (times[m / 2 - 1] + times[m / 2]);
    worst_median = std::max(worst_median, median);
    worst_fastest = std::max(worst_fastest, times.front());
  }
  bench.counters["worst_frame_median_ms"] = worst_median;
  bench.counters["worst_frame_fastest_ms"] = worst_fastest;
  bench.counters["cut_frame_ms"] = cut_frame_ms * per_cut;  // frames that applied a surface
  bench.counters["cut_frame_cut_ms"] = cut_frame_cut_ms * per_cut;
  bench.counters["worst_cut_ms"] = worst_cut_ms;
  bench.counters["cut_frames"] = static_cast<double>(cut_frames) / passes;
  bench.counters["first_prepare_ms"] = first_prepare_ms;
  bench.counters["prepare_ms"] = prepare_ms;
  bench.counters["faults_per_pass"] = static_cast<double>(faults) / passes;  // minor faults
  bench.counters["worst_frame_faults"] = static_cast<double>(worst_frame_faults);
  bench.counters["surfaces"] = surfaces / passes;
  bench.counters["rows_recompiled"] = rows / passes;
}

void BM_SpinStall(benchmark::State& bench) {
  const int threads = static_cast<int>(bench.range(0));
  omp_set_num_threads(threads);
  double fastest = 1e300, slowest = 0;
  for (auto _ : bench) {
#pragma omp parallel num_threads(threads) reduction(min : fastest) reduction(max : slowest)
    {
      // About 4 ms of dependent multiply-adds on a register: no memory traffic at all.
      double x = 1.0;
      for (int chunk = 0; chunk < 100; ++chunk) {
        const auto start = Clock::now();
        for (int i = 0; i < 1000000; ++i) {
          x = x * 0.999999 + 1e-6;
          benchmark::DoNotOptimize(x);  // keeps every step: no folding, no vectorising
        }
        const double ms = ms_since(start);
        fastest = std::min(fastest, ms);
        slowest = std::max(slowest, ms);
      }
      benchmark::DoNotOptimize(x);
    }
  }
  bench.counters["fastest_chunk_ms"] = fastest;
  bench.counters["slowest_chunk_ms"] = slowest;
  bench.counters["stall_ms"] = slowest - fastest;
}

BENCHMARK(BM_SpinStall)
    ->ArgName("threads")
    ->Arg(2)
    ->Iterations(20)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_FrameWithCut)
    ->ArgNames({"n", "threads"})
    ->ArgsProduct({{9, 46}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
