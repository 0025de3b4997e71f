# Benchmarks (Google Benchmark): speed targets live here, never in timed unit tests.
#   build/bin/flowscene_bench            all of them
#   build/bin/flowscene_bench --benchmark_filter=Rk4
add_executable(flowscene_bench bench_trace.cpp bench_render.cpp bench_volume.cpp bench_sparse.cpp bench_curvilinear.cpp
  bench_trace_volume.cpp)
target_link_libraries(flowscene_bench PRIVATE flowscene::exporters flowscene::core benchmark::benchmark_main
                      flowscene_allocator flowscene_warnings)
# bench_curvilinear: the combustor from ../shared/data (skipped when absent).
target_compile_definitions(flowscene_bench PRIVATE FLOWSCENE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
