// Cutting costs (issue 3): the time to apply one cut surface, and the time step before
// versus after a full cut, for the thesis cube (9^3 material, 2197 particles with ghosts)
// and a ~100k-particle cube (46^3 material). Default ModelSpec (variational operator,
// E = 0.7, nu = 0.3, T = 0.2, h = 0.75 dx, every face stress-free), spacing 1. Results
// and method: docs/performance.md.
//
// BM_ApplyCutSurface: one surface of the size the scalpel issues (the blade through the
//   whole height, swept by 1.5 dx sqrt 3 across the middle of the body), split and the
//   touched rows recompiled, on 1 and 2 threads. The model is copied fresh for every
//   iteration and given its cut room (reserve_cut_room, as a CuttingSession does before its
//   first cut), untimed.
// BM_StepCut: steps of the body cut through along its mid-plane (range(2) = 1) or uncut
//   (0), so that the two rates compare on the same machine in the same run; counter
//   streaming_rows: the rows that stream their own blocks (in neither the stencil nor a
//   class).
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <map>
#include <memory>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/shared_stencil.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/split.hpp"

namespace {

const sphcut::Model& uncut_model(int n) {
  static std::map<int, std::unique_ptr<sphcut::Model>> cache;
  std::unique_ptr<sphcut::Model>& slot = cache[n];
  if (!slot) {
    sphcut::ModelSpec spec;
    spec.body.counts = {n, n, n};
    spec.body.spacing = 1.0;
    slot = std::make_unique<sphcut::Model>(sphcut::build_model(spec));
  }
  return *slot;
}

// A vertical surface x = mid-plane (between lattice columns), through the whole height,
// spanning `sweep` along y from y0.
sphcut::CutSurface vertical_surface(int n, double y0, double sweep) {
  sphcut::CutSurface s;
  s.origin = sphcut::Vec3(std::floor(0.5 * n), y0, -3.0);
  s.edge = sphcut::Vec3::UnitZ();
  s.sweep = sphcut::Vec3::UnitY();
  s.edge_length = n + 6.0;
  s.sweep_length = sweep;
  return s;
}

void BM_ApplyCutSurface(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  omp_set_num_threads(static_cast<int>(bench.range(1)));
  const sphcut::Model& uncut = uncut_model(n);
  const sphcut::CutSurface surface = vertical_surface(n, 0.5 * n, 1.5 * std::sqrt(3.0));
  sphcut::SplitResult last;
  for (auto _ : bench) {
    bench.PauseTiming();
    sphcut::Model model = uncut;
    // As a CuttingSession does before its first cut: the cut's rows go to written memory.
    sphcut::reserve_cut_room(model.op);
    bench.ResumeTiming();
    last = sphcut::split_along(model, surface, model.reference_position);
    benchmark::DoNotOptimize(model.op.blocks.data());
    bench.PauseTiming();
    {
      const sphcut::Model discard = std::move(model);  // freed untimed
    }
    bench.ResumeTiming();
  }
  bench.counters["particles"] = static_cast<double>(uncut.particle_count());
  bench.counters["pairs_severed"] = last.edit.pairs_severed;
  bench.counters["rows_recompiled"] = last.edit.rows_recompiled;
}

BENCHMARK(BM_ApplyCutSurface)
    ->ArgNames({"n", "threads"})
    ->ArgsProduct({{9, 46}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_StepCut(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  const int threads = static_cast<int>(bench.range(1));
  const bool cut = bench.range(2) != 0;
  omp_set_num_threads(threads);
  static std::map<int, std::unique_ptr<sphcut::Model>> cut_cache;
  const sphcut::Model* model = &uncut_model(n);
  if (cut) {
    std::unique_ptr<sphcut::Model>& slot = cut_cache[n];
    if (!slot) {
      slot = std::make_unique<sphcut::Model>(*model);
      sphcut::split_along(*slot, vertical_surface(n, -4.0, n + 8.0), slot->reference_position);
    }
    model = slot.get();
  }
  sphcut::State state = sphcut::make_state(*model);
  const sphcut::Vec3 centre = 0.5 * model->lattice.body.extent();
  for (const sphcut::Index i : model->op.rows)
    state.displacement[i] = 0.01 * (model->reference_position[i] - centre);
  for (int k = 0; k < 20; ++k) sphcut::step(*model, state, 0.01, {});
  for (auto _ : bench) {
    sphcut::step(*model, state, 0.01, {});
    benchmark::ClobberMemory();
  }
  const double rows = static_cast<double>(model->op.row_count());
  bench.counters["steps"] =
      benchmark::Counter(static_cast<double>(bench.iterations()), benchmark::Counter::kIsRate);
  bench.counters["hybrids"] = model->count(sphcut::ParticleKind::Hybrid);
  bench.counters["blocks_per_row"] = static_cast<double>(model->op.columns.size()) / rows;
  // Rows neither the stencil's nor a class's: those that stream their own blocks.
  const sphcut::SharedStencil& st = model->op.stencil;
  bench.counters["streaming_rows"] =
      static_cast<double>(model->op.row_count() - st.shared_rows - st.classed_rows);
}

BENCHMARK(BM_StepCut)
    ->ArgNames({"n", "threads", "cut"})
    ->ArgsProduct({{9, 46}, {1, 2}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
