# tests/: unit tests, golden files, fuzz targets and benchmarks.
#
# Tests find their data through configured paths passed as compile
# definitions (OCTRACE_TESTDATA, OCTRACE_BINDIR), never by probing relative
# paths.  octrace_test(NAME SOURCES...) builds one C test program, links the
# formats library and registers it with ctest.
set(OCTRACE_TESTDATA ${CMAKE_CURRENT_SOURCE_DIR})
set(OCTRACE_BINDIR ${CMAKE_BINARY_DIR}/bin)

function(octrace_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    OCTRACE_TESTDATA="${OCTRACE_TESTDATA}" OCTRACE_BINDIR="${OCTRACE_BINDIR}")
  target_link_libraries(${name} PRIVATE octrace_fmt octrace_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${name} COMMAND ${name})
endfunction()

octrace_test(test_morton test_morton.c)
octrace_test(test_afile test_afile.c)
octrace_test(test_trace test_trace.c)
octrace_test(test_records test_records.c)
target_include_directories(test_records PRIVATE ${CMAKE_SOURCE_DIR}/formats)
octrace_test(test_tg test_tg.c)
target_link_libraries(test_tg PRIVATE octrace_tg m)
octrace_test(test_traversals test_traversals.c)
target_link_libraries(test_traversals PRIVATE octrace_tg m gmp)
octrace_test(test_curves test_curves.c)
target_link_libraries(test_curves PRIVATE octrace_cs)
target_include_directories(test_curves PRIVATE ${CMAKE_SOURCE_DIR}/cachesim)
octrace_test(test_cachesim test_cachesim.c refsim.c)
target_link_libraries(test_cachesim PRIVATE octrace_cs)
target_include_directories(test_cachesim PRIVATE ${CMAKE_SOURCE_DIR}/cachesim)
octrace_test(test_cachesim_l2 test_cachesim_l2.c refsim.c)
target_link_libraries(test_cachesim_l2 PRIVATE octrace_cs)
target_include_directories(test_cachesim_l2 PRIVATE ${CMAKE_SOURCE_DIR}/cachesim)
octrace_test(test_config test_config.c)
target_link_libraries(test_config PRIVATE octrace_cs)
target_include_directories(test_config PRIVATE ${CMAKE_SOURCE_DIR}/cachesim)
octrace_test(test_spec test_spec.c)
target_link_libraries(test_spec PRIVATE octrace_sw)
target_include_directories(test_spec PRIVATE ${CMAKE_SOURCE_DIR}/sweeps)

add_subdirectory(bench)

# Golden files: make_golden remakes tests/golden/trace (run by hand, see its
# header); golden_trace checks every good file decodes to its .dump and
# every bad file is rejected with its .err phrase.
add_executable(make_golden golden/make_golden.c)
target_include_directories(make_golden PRIVATE ${CMAKE_SOURCE_DIR}/formats)
target_link_libraries(make_golden PRIVATE octrace_fmt octrace_warnings)
set_target_properties(make_golden PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME golden_trace
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/golden/run_golden.sh
          $<TARGET_FILE:traceinfo> ${CMAKE_CURRENT_SOURCE_DIR}/golden/trace)
add_subdirectory(fuzz)

# Numerical hard cases and the watertight test (needs the voxelizer).
if(TARGET octrace_vox)
  octrace_test(test_hardcases test_hardcases.c)
  target_link_libraries(test_hardcases PRIVATE octrace_tg octrace_vox m)
endif()

# tracegen end to end (needs the voxelizer and the image writers).
if(TARGET tracegen)
  add_test(NAME tracegen_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_tracegen_cli.sh ${OCTRACE_BINDIR})
  set_tests_properties(tracegen_cli PROPERTIES ENVIRONMENT OCTRACE_CACHE=${CMAKE_BINARY_DIR}/test-cache)
  add_test(NAME cachesim_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_cachesim_cli.sh ${OCTRACE_BINDIR})
  set_tests_properties(cachesim_cli PROPERTIES ENVIRONMENT OCTRACE_CACHE=${CMAKE_BINARY_DIR}/test-cache)
  # The sweep runner end to end: resume after kill -9, repair, GNU parallel
  # for real, merge (uses its own artifact cache in a temporary directory).
  add_test(NAME sweep_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_cli.sh ${OCTRACE_BINDIR})
endif()
add_test(NAME sweep_analyze COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_analyze.sh ${CMAKE_SOURCE_DIR})
