// Marching cubes (issue 4): the time to extract the organ surface from a density grid.
// BM_MarchingCubes/n/threads: an n^3 grid of a smooth density bump, 1 - |x - c|^2 / R^2
// with R = 0.45 of the grid's width (the body fills most of the grid, as the organ does),
// iso 0.5, on 1 or 2 OpenMP threads. Counters: vertices and triangles of the surface.
#include <benchmark/benchmark.h>
#include <omp.h>

#include "sphcut/surface/marching_cubes.hpp"

namespace {

sphcut::ScalarGrid bump_field(sphcut::Index n) {
  sphcut::ScalarGrid grid;
  grid.geometry.points = {n, n, n};
  grid.geometry.spacing = 1.0 / (n - 1);
  grid.values.resize(static_cast<std::size_t>(grid.geometry.point_count()));
  const sphcut::Vec3 centre(0.5, 0.49, 0.51);  // off the grid's symmetry
  const double radius = 0.45;
  for (sphcut::Index k = 0; k < n; ++k)
    for (sphcut::Index j = 0; j < n; ++j)
      for (sphcut::Index i = 0; i < n; ++i)
        grid.values[static_cast<std::size_t>(grid.geometry.index(i, j, k))] =
            1 - (grid.geometry.point(i, j, k) - centre).squaredNorm() / (radius * radius);
  return grid;
}

void BM_MarchingCubes(benchmark::State& bench) {
  const auto n = static_cast<sphcut::Index>(bench.range(0));
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(static_cast<int>(bench.range(1)));
  const sphcut::ScalarGrid grid = bump_field(n);
  sphcut::TriangleMesh mesh;
  for (auto _ : bench) {
    mesh = sphcut::marching_cubes(grid, 0.5);
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  omp_set_num_threads(threads_before);
  bench.counters["vertices"] = static_cast<double>(mesh.vertices.size());
  bench.counters["triangles"] = static_cast<double>(mesh.triangles.size());
}
BENCHMARK(BM_MarchingCubes)
    ->Args({20, 1})
    ->Args({20, 2})
    ->Args({128, 1})
    ->Args({128, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace
