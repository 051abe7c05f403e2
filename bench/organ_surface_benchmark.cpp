// The whole organ-surface update (issue 4): density field, marching cubes and face offset,
// OrganSurface::update, at the thesis scale (a 13^3 lattice = 2197 particles of which the
// 9^3 material interior contributes, 20 cells across the body) and at ~100k particles
// (46^3, all contributing, 128 cells across), for the three density modes and 1 and 2
// threads. The motion is that of density_field_benchmark.cpp's "motion 0": the layers
// within 1 dx of the mid-plane oscillate along z with amplitude 0.2 dx (a cut's
// neighbourhood moving).
//
//   build/bench/sphcut_bench --benchmark_filter=BM_OrganSurface --benchmark_min_time=0.5
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "sphcut/surface/organ_surface.hpp"

namespace {

void BM_OrganSurface(benchmark::State& bench) {
  const bool large = bench.range(0) != 0;
  const auto mode = static_cast<sphcut::DensityUpdateMode>(bench.range(1));
  omp_set_num_threads(static_cast<int>(bench.range(2)));
  const int n = large ? 46 : 13, ghost_layers = large ? 0 : 2;
  std::vector<sphcut::Vec3> rest, x;
  std::vector<std::uint8_t> contributes, moving;
  const double mid = 0.5 * (n - 1);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        rest.emplace_back(i, j, k);
        const auto inner = [&](int c) { return c >= ghost_layers && c < n - ghost_layers; };
        contributes.push_back(inner(i) && inner(j) && inner(k));
        moving.push_back(std::abs(i - mid) <= 1.0);
      }
  sphcut::SurfaceSettings settings;
  settings.density.resolution = large ? 128 : 20;
  settings.density.mode = mode;
  sphcut::OrganSurface surface(settings, 1.0);
  x = rest;
  surface.update(x, contributes);
  long step = 0;
  double triangles = 0, density = 0, marching = 0;
  for (auto _ : bench) {
    ++step;
    const double lift = 0.2 * std::sin(0.15 * double(step));
    for (std::size_t p = 0; p < x.size(); ++p)
      if (moving[p]) x[p].z() = rest[p].z() + lift;
    const sphcut::TriangleMesh& mesh = surface.update(x, contributes);
    benchmark::DoNotOptimize(mesh.vertices.data());
    triangles += static_cast<double>(mesh.triangles.size());
    density += surface.last_update().density_seconds;
    marching += surface.last_update().marching_cubes_seconds;
  }
  const double iterations = static_cast<double>(bench.iterations());
  bench.counters["particles"] = static_cast<double>(x.size());
  bench.counters["grid_points"] =
      static_cast<double>(surface.field().grid().geometry.point_count());
  bench.counters["triangles"] = triangles / iterations;
  bench.counters["density_ms"] = 1e3 * density / iterations;
  bench.counters["marching_cubes_ms"] = 1e3 * marching / iterations;
}

BENCHMARK(BM_OrganSurface)
    ->ArgNames({"large", "mode", "threads"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
