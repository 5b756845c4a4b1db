# Google Benchmark of the element kernel, assembly and one Newton iteration (docs/performance.md).
# Run with bench/run_benchmarks.sh, which writes bench/results/beam.json.
find_package(benchmark REQUIRED)

add_executable(entangle_bench bench_beam.cpp bench_contact.cpp)
target_link_libraries(entangle_bench PRIVATE entangle::entangle benchmark::benchmark entangle_warnings)
target_compile_definitions(entangle_bench PRIVATE ENTANGLE_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# `cmake --build build/release --target run_benchmarks`: runs the benchmarks and writes the
# JSON results to bench/results/beam.json in the source tree.
add_custom_target(run_benchmarks
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_SOURCE_DIR}/bench/results
  COMMAND $<TARGET_FILE:entangle_bench> --benchmark_out=${PROJECT_SOURCE_DIR}/bench/results/beam.json
          --benchmark_out_format=json
  DEPENDS entangle_bench
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  USES_TERMINAL
  COMMENT "Running entangle_bench (results in bench/results/beam.json)")
