# Google Benchmark (Debian libbenchmark-dev) of the time step. See docs/performance.md.
find_package(benchmark REQUIRED)

add_executable(sphcut_bench step_benchmark.cpp cut_benchmark.cpp)
target_link_libraries(sphcut_bench PRIVATE sphcut benchmark::benchmark sphcut_warnings)
