// Instrument force queries for a haptic loop (issue 7: "at a rate a haptic loop can poll
// (1 kHz)", i.e. well under 1 ms per query). Results and method: docs/shapes.md.
//
// BM_ProbeReaction: BluntProbe::reaction, the force the tissue exerts on a probe pressed
//   into a cube of n^3 material particles (default ModelSpec, spacing 1), holding range(1)
//   particles. One pass over the held particles.
// BM_ProbeUpdate: BluntProbe::update, the brute-force contact search of a step (every
//   particle with state against the capsule), on the same cube.
// BM_ContactGridBuild: ContactGrid::build, the grid on current positions a run builds once
//   per step for all its instruments (one counting sort over the particles).
// BM_ProbeUpdateGrid: BluntProbe::update through that grid (the query: the cells the
//   capsule's bounding box overlaps), the same contacts.
// BM_ContactGridKeep: ContactGrid::refresh when it keeps the grid (no particle moved past
//   the skin of half a spacing): the pass over the positions a run makes in most steps.
// BM_ClampReaction: clamp_reaction of a clamp holding the bottom layer (n^2 particles).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/instruments/contact_grid.hpp"
#include "sphcut/instruments/instrument.hpp"

namespace {

const sphcut::Model& cube(int n) {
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

// A probe whose sphere is pushed into the top face deep enough to hold about `held`
// particles, with one force evaluation done so that the accelerations are real.
struct Pressed {
  sphcut::State state;
  sphcut::BluntProbe probe;
};
Pressed pressed(const sphcut::Model& model, int n, int held) {
  const double top = n - 0.5;  // the top layer's z (lattice at i + 0.5)
  // The ball's cap below the top layer holds about pi r^2 / 4 particles per layer reached.
  const double radius = std::max(1.5, std::sqrt(static_cast<double>(held)));
  sphcut::Capsule ball;
  ball.a = ball.b = sphcut::Vec3(n / 2.0, n / 2.0, top + radius - 1.2);
  ball.radius = radius;
  sphcut::InstrumentPath still;
  Pressed p{sphcut::make_state(model), sphcut::BluntProbe(ball, still)};
  p.probe.update(model, p.state, 0);
  sphcut::ClampWorkspace ws;
  sphcut::step_with_clamps(model, {p.probe.held()}, p.state, 0.01, {}, ws);
  return p;
}

void BM_ProbeReaction(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  Pressed p = pressed(model, n, static_cast<int>(bm.range(1)));
  for (auto _ : bm) benchmark::DoNotOptimize(p.probe.reaction(model, p.state));
  bm.counters["held"] = static_cast<double>(p.probe.held().particles.size());
  bm.counters["particles"] = static_cast<double>(model.op.rows.size());
}
BENCHMARK(BM_ProbeReaction)->Args({20, 30})->Args({46, 300})->Unit(benchmark::kMicrosecond);

void BM_ProbeUpdate(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  Pressed p = pressed(model, n, 30);
  for (auto _ : bm) {
    p.probe.update(model, p.state, 0);
    benchmark::DoNotOptimize(p.probe.changed());
  }
  bm.counters["particles"] = static_cast<double>(model.op.rows.size());
}
BENCHMARK(BM_ProbeUpdate)->Arg(20)->Arg(46)->Unit(benchmark::kMicrosecond);

void BM_ContactGridBuild(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  Pressed p = pressed(model, n, 30);
  sphcut::ContactGrid grid;
  for (auto _ : bm) {
    grid.build(model, p.state);
    benchmark::DoNotOptimize(grid.cell_count());
  }
  bm.counters["particles"] = static_cast<double>(model.op.rows.size());
}
BENCHMARK(BM_ContactGridBuild)->Arg(20)->Arg(46)->Unit(benchmark::kMicrosecond);

void BM_ProbeUpdateGrid(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  Pressed p = pressed(model, n, 30);
  sphcut::ContactGrid grid;
  grid.build(model, p.state);
  for (auto _ : bm) {
    p.probe.update(model, p.state, 0, grid);
    benchmark::DoNotOptimize(p.probe.changed());
  }
  bm.counters["particles"] = static_cast<double>(model.op.rows.size());
}
BENCHMARK(BM_ProbeUpdateGrid)->Arg(20)->Arg(46)->Unit(benchmark::kMicrosecond);

void BM_ContactGridKeep(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  Pressed p = pressed(model, n, 30);
  sphcut::ContactGrid grid;
  grid.build(model, p.state, 0, 0.5);
  for (auto _ : bm) benchmark::DoNotOptimize(grid.refresh(model, p.state));
  bm.counters["builds"] = static_cast<double>(grid.builds());
  bm.counters["particles"] = static_cast<double>(model.op.rows.size());
}
BENCHMARK(BM_ContactGridKeep)->Arg(20)->Arg(46)->Unit(benchmark::kMicrosecond);

void BM_ClampReaction(benchmark::State& bm) {
  const int n = static_cast<int>(bm.range(0));
  const sphcut::Model& model = cube(n);
  sphcut::Clamp bed;
  for (sphcut::Index p : model.op.rows)
    if (model.reference_position[p].z() < 1) bed.particles.push_back(p);
  sphcut::State state = sphcut::make_state(model);
  sphcut::ClampWorkspace ws;
  sphcut::step_with_clamps(model, {bed}, state, 0.01, {}, ws);
  for (auto _ : bm) benchmark::DoNotOptimize(sphcut::clamp_reaction(model, bed, state));
  bm.counters["held"] = static_cast<double>(bed.particles.size());
}
BENCHMARK(BM_ClampReaction)->Arg(20)->Arg(46)->Unit(benchmark::kMicrosecond);

}  // namespace
