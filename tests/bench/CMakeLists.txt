# tests/bench/: benchmarks and the synthetic-trace generator.
#
#   octrace_synth  static library: the synthetic sphere-shell scene and its
#                  ordered traversal (synth.h), for benchmarks and tests;
#                  link it to get tests/bench on the include path.
#   bench_trace    trace format vs raw uint64 + zstd: size and decode speed.
#                  A benchmark, not a timed test: ctest only runs its
#                  --smoke mode (bench_trace_smoke), which checks that every
#                  setting round-trips and ignores the speeds.
add_library(octrace_synth STATIC synth.c)
target_include_directories(octrace_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_synth PUBLIC octrace_fmt m PRIVATE octrace_warnings)

add_executable(bench_trace bench_trace.c synth.c)
target_include_directories(bench_trace PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bench_trace PRIVATE octrace_fmt octrace_warnings PkgConfig::ZSTD m)

add_test(NAME bench_trace_smoke COMMAND bench_trace --smoke)

# The quick start's demo job until tracegen lands.
add_executable(trace_demo trace_demo.c)
target_link_libraries(trace_demo PRIVATE octrace_synth octrace_fmt octrace_warnings)
add_test(NAME trace_demo_small COMMAND trace_demo -d 7 --res 96x64 -o ${CMAKE_CURRENT_BINARY_DIR}/demo_small.trace)

# What accuracy costs in time (needs the voxelizer for the bunny).
if(TARGET octrace_vox)
  add_executable(bench_accuracy bench_accuracy.c)
  target_link_libraries(bench_accuracy PRIVATE octrace_tg octrace_vox octrace_fmt octrace_warnings m)
endif()

# cachesim's speed against the naive reference simulator of the tests.
add_executable(bench_cachesim bench_cachesim.c ../refsim.c)
target_include_directories(bench_cachesim PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/cachesim)
target_link_libraries(bench_cachesim PRIVATE octrace_cs octrace_warnings)

# The stack-distance engine (cs_sd) against the naive LRU stack.
add_executable(bench_curve bench_curve.c)
target_include_directories(bench_curve PRIVATE ${CMAKE_SOURCE_DIR}/cachesim)
target_link_libraries(bench_curve PRIVATE octrace_cs octrace_synth octrace_warnings)
