# Google Benchmark (Debian libbenchmark-dev) of the time step. See docs/performance.md.
find_package(benchmark REQUIRED)

file(GLOB SPHCUT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp)
add_executable(sphcut_bench ${SPHCUT_BENCH_SOURCES})
target_link_libraries(sphcut_bench PRIVATE sphcut benchmark::benchmark nlohmann_json::nlohmann_json sphcut_warnings)
# The organ benchmark reads scenes/liver_clamped_si.json and its mesh from the source tree.
target_compile_definitions(sphcut_bench PRIVATE SPHCUT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
