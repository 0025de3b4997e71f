# Benchmarks (Google Benchmark): speed targets live here, never in timed unit tests.
#   build/bin/flowscene_bench            all of them
#   build/bin/flowscene_bench --benchmark_filter=Rk4
add_executable(flowscene_bench bench_trace.cpp bench_render.cpp bench_volume.cpp bench_sparse.cpp)
target_link_libraries(flowscene_bench PRIVATE flowscene::exporters flowscene::core benchmark::benchmark_main
                      flowscene_warnings)
