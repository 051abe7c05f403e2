// Throughput of sphcut::step: the thesis cube (9^3 material particles, 2197 with the two
// ghost layers), 13^3 = 2197 material, a ~100k-particle cube (46^3 material) and, in
// BM_StepLarge, 100^3 (corrected only), on 1 and 2 OpenMP threads; the fused step, the same
// with float blocks, and the unfused passes back to back.
// Default ModelSpec (E = 0.7, nu = 0.3, T = 0.2, h = 0.75 dx, corrected operator, every
// face stress-free), spacing 1, dt = 0.01, Beeman; and the same with the variational
// operator (two-hop stencil). BM_StepReordered: the same step on the system renumbered
// in lattice or Morton order, every row streaming its own blocks. Results and method:
// docs/performance.md.
//
// Counters:
//   steps            steps per second (wall clock)
//   particle_steps   material particles x steps per second
//   bytes_per_particle  (model.memory_bytes() + state) / material particles
//   blocks_per_row   average 3x3 blocks per row of the compiled operator
//   shared_rows      fraction of the rows that are bitwise the common stencil
//   stencil_entries  blocks in that stencil
//   classed_rows     fraction of the rows that are bitwise one of the stencil's classes
//                    (face, edge and corner patterns: they stream no blocks either)
//   classes          how many classes
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cstddef>
#include <map>
#include <memory>
#include <tuple>
#include <utility>
#include <vector>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/particle_order.hpp"
#include "sphcut/core/shared_stencil.hpp"
#include "sphcut/core/state.hpp"

namespace {

constexpr double kDt = 0.01;
constexpr int kWarmupSteps = 20;

// Building the 46^3 model takes a while; build each (size, operator, paired) once per
// process. `paired`: the point-symmetric rows applied by pairs (the default); without,
// sphcut::clear_pairs, every row is applied bit for bit by its own blocks.
const sphcut::Model& model_for(int n, sphcut::OperatorKind op, bool paired) {
  static std::map<std::tuple<int, int, bool>, std::unique_ptr<sphcut::Model>> cache;
  std::unique_ptr<sphcut::Model>& slot = cache[{n, static_cast<int>(op), paired}];
  if (!slot) {
    sphcut::ModelSpec spec;
    spec.body.counts = {n, n, n};
    spec.body.spacing = 1.0;
    spec.operator_kind = op;
    slot = std::make_unique<sphcut::Model>(sphcut::build_model(spec));
    if (!paired) sphcut::clear_pairs(slot->op.stencil);
  }
  return *slot;
}

std::size_t state_bytes(const sphcut::State& s) {
  std::size_t bytes = 0;
  for (const std::vector<sphcut::Vec3>* field :
       {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration, &s.work,
        &s.scratch_displacement, &s.scratch_velocity})
    bytes += field->capacity() * sizeof(sphcut::Vec3);
  return bytes + s.work_planes.capacity() * sizeof(sphcut::Real) + s.float_rows.memory_bytes();
}

// A small uniform dilation about the centre: the free body oscillates, so every step
// works on non-trivial values.
sphcut::State dilated_state(const sphcut::Model& model) {
  sphcut::State state = sphcut::make_state(model);
  const sphcut::Vec3 centre = 0.5 * model.lattice.body.extent();
  for (const sphcut::Index i : model.op.rows)
    state.displacement[i] = 0.01 * (model.reference_position[i] - centre);
  return state;
}

bool all_finite(const sphcut::State& s) {
  for (std::size_t i = 0; i < s.displacement.size(); ++i)
    if (!s.displacement[i].allFinite() || !s.velocity[i].allFinite()) return false;
  return true;
}

// range(0): material particles per edge; range(1): OpenMP threads; range(2): operator
// (0 corrected, 2 variational); range(3): 1 sphcut::step (fused Beeman), 2 the same with
// IntegratorSettings::float_blocks, 3 the same with the pairs cleared (sphcut::clear_pairs:
// every row bit for bit its own blocks), 0 the unfused passes of integrate_step.
void BM_Step(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  const int threads = static_cast<int>(bench.range(1));
  omp_set_num_threads(threads);

  const sphcut::Model& model =
      model_for(n, static_cast<sphcut::OperatorKind>(bench.range(2)), bench.range(3) != 3);
  sphcut::State state = dilated_state(model);

  // Warm-up: the start-up Euler-Cromer step, caches and (float_blocks) the float copy; the
  // timed steps are all Beeman.
  sphcut::IntegratorSettings settings;
  settings.float_blocks = bench.range(3) >= 2;
  for (int k = 0; k < kWarmupSteps; ++k) sphcut::step(model, state, kDt, settings);

  if (bench.range(3) == 0) {
    // The unfused passes (Beeman's two loops, w = d + T u, apply): the reference for the
    // fused step's speed-up, measured back to back in the same process.
    std::vector<sphcut::Vec3>& work = state.work;
    const sphcut::AccelerationFunction acceleration =
        [&model, &work](const std::vector<sphcut::Vec3>& d, const std::vector<sphcut::Vec3>& u,
                        std::vector<sphcut::Vec3>& a) {
          sphcut::evaluate_acceleration(model, d, u, work, a);
        };
    for (auto _ : bench) {
      sphcut::integrate_step(acceleration, model.op.rows, state, kDt, {});
      benchmark::ClobberMemory();
    }
  } else {
    for (auto _ : bench) {
      sphcut::step(model, state, kDt, settings);
      benchmark::ClobberMemory();
    }
  }

  if (!all_finite(state)) {
    bench.SkipWithError("non-finite state");
    return;
  }
  const double material = static_cast<double>(model.count(sphcut::ParticleKind::Material));
  const double steps = static_cast<double>(bench.iterations());
  const double bytes = static_cast<double>(model.memory_bytes() + state_bytes(state));
  const double rows = static_cast<double>(model.op.row_count());
  bench.counters["steps"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  bench.counters["particle_steps"] =
      benchmark::Counter(steps * material, benchmark::Counter::kIsRate);
  bench.counters["material"] = benchmark::Counter(material);
  bench.counters["particles"] = benchmark::Counter(static_cast<double>(model.particle_count()));
  bench.counters["bytes_per_particle"] = benchmark::Counter(bytes / material);
  bench.counters["blocks_per_row"] =
      benchmark::Counter(static_cast<double>(model.op.columns.size()) / rows);
  bench.counters["stencil_entries"] =
      benchmark::Counter(static_cast<double>(model.op.stencil.offset.size()));
  bench.counters["shared_rows"] =
      benchmark::Counter(static_cast<double>(model.op.stencil.shared_rows) / rows);
  bench.counters["classed_rows"] =
      benchmark::Counter(static_cast<double>(model.op.stencil.classed_rows) / rows);
  bench.counters["classes"] =
      benchmark::Counter(static_cast<double>(model.op.stencil.class_count()));
}

BENCHMARK(BM_Step)
    ->ArgNames({"n", "threads", "operator", "fused"})
    ->ArgsProduct({{9, 13, 46}, {1, 2}, {0, 2}, {0, 1, 2, 3}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// 100^3 material particles: the corrected operator only (the variational model needs
// about 12 kB per particle with the per-row storage, 12 GB at this size) and run only
// when asked for (--benchmark_filter=BM_StepLarge): its build takes about a minute.
BENCHMARK(BM_Step)
    ->Name("BM_StepLarge")
    ->ArgNames({"n", "threads", "operator", "fused"})
    ->ArgsProduct({{100}, {1, 2}, {0}, {0, 1, 2, 3}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The linear system renumbered (particle_order.hpp), per (size, operator, order): 0 the
// lattice order, 1 Morton order. Neither carries the shared stencil: every row streams its
// own blocks, so the two differ in the order of memory accesses alone.
const sphcut::ReorderedSystem& system_for(int n, sphcut::OperatorKind op, int order) {
  static std::map<std::tuple<int, int, int>, std::unique_ptr<sphcut::ReorderedSystem>> cache;
  std::unique_ptr<sphcut::ReorderedSystem>& slot = cache[{n, static_cast<int>(op), order}];
  if (!slot) {
    const sphcut::Model& model = model_for(n, op, false);
    slot = std::make_unique<sphcut::ReorderedSystem>(
        sphcut::reorder_system(model, order == 1 ? sphcut::morton_order(model.lattice)
                                                 : sphcut::lattice_order(model.particle_count())));
  }
  return *slot;
}

// range(0): material particles per edge; range(1): OpenMP threads; range(2): operator
// (0 corrected, 2 variational); range(3): order (0 lattice, 1 Morton); range(4): 1 float
// blocks. The same start as BM_Step, moved into the order.
void BM_StepReordered(benchmark::State& bench) {
  const int n = static_cast<int>(bench.range(0));
  omp_set_num_threads(static_cast<int>(bench.range(1)));
  const auto kind = static_cast<sphcut::OperatorKind>(bench.range(2));
  const sphcut::Model& model = model_for(n, kind, false);
  const sphcut::ReorderedSystem& system = system_for(n, kind, static_cast<int>(bench.range(3)));
  sphcut::State state = sphcut::to_new_order(dilated_state(model), system.order);
  sphcut::IntegratorSettings settings;
  settings.float_blocks = bench.range(4) == 1;
  for (int k = 0; k < kWarmupSteps; ++k) sphcut::step(system, state, kDt, settings);
  for (auto _ : bench) {
    sphcut::step(system, state, kDt, settings);
    benchmark::ClobberMemory();
  }
  if (!all_finite(state)) {
    bench.SkipWithError("non-finite state");
    return;
  }
  const double material = static_cast<double>(model.count(sphcut::ParticleKind::Material));
  const double steps = static_cast<double>(bench.iterations());
  bench.counters["steps"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  bench.counters["particle_steps"] =
      benchmark::Counter(steps * material, benchmark::Counter::kIsRate);
  bench.counters["blocks_per_row"] = benchmark::Counter(
      static_cast<double>(system.op.columns.size()) / static_cast<double>(system.op.row_count()));
}

BENCHMARK(BM_StepReordered)
    ->ArgNames({"n", "threads", "operator", "order", "float"})
    ->ArgsProduct({{46}, {1, 2}, {0, 2}, {0, 1}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// 100^3, corrected only (as BM_StepLarge).
BENCHMARK(BM_StepReordered)
    ->Name("BM_StepReorderedLarge")
    ->ArgNames({"n", "threads", "operator", "order", "float"})
    ->ArgsProduct({{100}, {1, 2}, {0}, {0, 1}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
