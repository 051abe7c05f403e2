// Density field updates (issue 4, thesis 2.1.3, 4.2, 5.2): the time of one
// DensityField::update at the thesis scale (a 13^3 lattice = 2197 particles of which the
// 9^3 material interior contributes) and at ~100k particles (46^3, all contributing),
// spacing 1, for the three modes and 1 and 2 threads, at two resolutions each (below).
//
// Motion per update (range "motion"): 0 = a slab of the lattice layers within 1 dx of the
// mid-plane x = const (11 % of the particles at 9^3, 4 % at 46^3) oscillates along z with
// amplitude 0.2 dx, 0.03 dx per update at most (a cut's neighbourhood moving); 1 = the whole
// half x > mid-plane does (the other half of a body cut through swinging). Particles beyond
// the tolerance of MovedParticles every update.
// Kernel (range "m5"): 0 = cone, support_ratio 1.5 (the default); 1 = M5, support_ratio 2.
// Counters: per update on average, grid points recomputed, particles that caused a
// recompute (MovedParticles), refits and full passes.
//
//   build/bench/sphcut_bench --benchmark_filter=BM_DensityUpdate --benchmark_min_time=0.5
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "sphcut/surface/density_field.hpp"

namespace {

struct Body {
  std::vector<sphcut::Vec3> rest;
  std::vector<std::uint8_t> contributes;
  std::vector<std::uint8_t> moving;
};

// n^3 lattice at spacing 1; the inner n - 2 * ghost_layers contribute.
Body make_body(int n, int ghost_layers, int motion) {
  Body body;
  const double mid = 0.5 * (n - 1);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        body.rest.emplace_back(i, j, k);
        const bool inner = i >= ghost_layers && j >= ghost_layers && k >= ghost_layers &&
                           i < n - ghost_layers && j < n - ghost_layers && k < n - ghost_layers;
        body.contributes.push_back(inner);
        body.moving.push_back(motion == 0 ? std::abs(i - mid) <= 1.0 : i > mid);
      }
  return body;
}

void BM_DensityUpdate(benchmark::State& bench) {
  const bool large = bench.range(0) != 0;
  const auto mode = static_cast<sphcut::DensityUpdateMode>(bench.range(1));
  const int threads = static_cast<int>(bench.range(2));
  const int motion = static_cast<int>(bench.range(3));
  const bool m5 = bench.range(4) != 0;
  const auto resolution = static_cast<sphcut::Index>(bench.range(5));
  omp_set_num_threads(threads);
  const Body body = large ? make_body(46, 0, motion) : make_body(13, 2, motion);
  sphcut::DensityFieldSettings settings;
  settings.resolution = resolution;
  settings.mode = mode;
  if (m5) {
    settings.kernel = sphcut::DisplayKernelKind::M5;
    settings.support_ratio = 2.0;
  }
  sphcut::DensityField field(settings, 1.0);
  std::vector<sphcut::Vec3> x = body.rest;
  field.update(x, body.contributes);
  double recomputed = 0, moved = 0, refits = 0, fulls = 0;
  long step = 0;
  for (auto _ : bench) {
    ++step;
    const double lift = 0.2 * std::sin(0.15 * double(step));
    for (std::size_t p = 0; p < x.size(); ++p)
      if (body.moving[p]) x[p].z() = body.rest[p].z() + lift;
    const sphcut::ScalarGrid& grid = field.update(x, body.contributes);
    benchmark::DoNotOptimize(grid.values.data());
    const sphcut::DensityUpdateStatistics& s = field.last_update();
    recomputed += s.points_recomputed;
    moved += s.particles_moved;
    refits += s.refitted;
    fulls += s.full;
  }
  const double n = static_cast<double>(bench.iterations());
  bench.counters["particles"] = static_cast<double>(x.size());
  bench.counters["grid_points"] = static_cast<double>(field.grid().geometry.point_count());
  bench.counters["recomputed"] = recomputed / n;
  bench.counters["moved"] = moved / n;
  bench.counters["refits"] = refits / n;
  bench.counters["fulls"] = fulls / n;
}

// Resolution (cells across the body; R and the slack come on top): 20 (thesis 5.1: a 30^3
// grid with the padding) and 13 (a 20^3 grid in all) for the thesis cube; 128 (139^3) and
// 118 (128^3 in all) for the large one.
BENCHMARK(BM_DensityUpdate)
    ->ArgNames({"large", "mode", "threads", "motion", "m5", "res"})
    ->ArgsProduct({{0}, {0, 1, 2}, {1, 2}, {0}, {0, 1}, {13, 20}})
    ->ArgsProduct({{1}, {0, 1, 2}, {1, 2}, {0}, {0, 1}, {118, 128}})
    ->ArgsProduct({{0}, {1}, {1, 2}, {1}, {0}, {20}})
    ->ArgsProduct({{1}, {1}, {1, 2}, {1}, {0}, {128}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
