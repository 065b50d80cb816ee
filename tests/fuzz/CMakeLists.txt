# tests/fuzz: one fuzz target per decoder (fuzz_trace.c), and replay
# drivers that run each target over its committed corpus under ctest.
#
# With -DOCTRACE_FUZZ=ON and clang (CC=clang CXX=clang++), the libFuzzer
# executables fuzz_trace and fuzz_records are built too:
#   build/bin/fuzz_trace -max_total_time=300 tests/fuzz/corpus/trace
foreach(t trace records)
  string(TOUPPER ${t} T)
  add_executable(fuzz_${t}_replay fuzz_trace.c replay.c)
  target_compile_definitions(fuzz_${t}_replay PRIVATE FUZZ_${T})
  target_include_directories(fuzz_${t}_replay PRIVATE ${CMAKE_SOURCE_DIR}/formats)
  target_link_libraries(fuzz_${t}_replay PRIVATE octrace_fmt octrace_warnings)
  set_target_properties(fuzz_${t}_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(OCTRACE_FUZZ)
    add_executable(fuzz_${t} fuzz_trace.c)
    target_compile_definitions(fuzz_${t} PRIVATE FUZZ_${T})
    target_include_directories(fuzz_${t} PRIVATE ${CMAKE_SOURCE_DIR}/formats)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(fuzz_${t} PRIVATE octrace_fmt octrace_warnings)
  endif()
endforeach()
add_test(NAME fuzz_trace_replay COMMAND fuzz_trace_replay
  ${CMAKE_CURRENT_SOURCE_DIR}/corpus/trace ${CMAKE_SOURCE_DIR}/tests/golden/trace)
add_test(NAME fuzz_records_replay COMMAND fuzz_records_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/records)
