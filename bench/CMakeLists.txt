# Benchmarks (Google Benchmark). Results and how to reproduce them: docs/BENCHMARKS.md.
function(ugvreg_add_benchmark name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE benchmark::benchmark ${ARGN})
  ugvreg_set_warnings(${name})
endfunction()
ugvreg_add_benchmark(bench_lidar sim embree TBB::tbb)
ugvreg_add_benchmark(bench_render sim)
ugvreg_add_benchmark(bench_scorer localizer TBB::tbb)
