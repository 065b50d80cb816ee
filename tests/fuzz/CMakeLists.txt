# tests/fuzz: one fuzz target per decoder and parser, and replay drivers
# that run each target over its committed corpus under ctest.
#
#   fuzz_trace    trace reader, whole files (fuzz_trace.c, FUZZ_TRACE)
#   fuzz_records  record layer past the checksums (fuzz_trace.c, FUZZ_RECORDS)
#   fuzz_exr      EXR frame reader, formats/image (fuzz_exr.c)
#   fuzz_vdb      scene reader, formats/voxel (fuzz_vdb.c)
#   fuzz_config   cachesim's config files, --level specs, presets (fuzz_config.c)
#   fuzz_spec     sweep files (fuzz_spec.c)
#   fuzz_results  sweep results files: load, repair, merge (fuzz_results.c)
#
# octrace_fuzz(NAME SOURCES LIBRARY CORPUS...) builds NAME_replay (SOURCES,
# a ;-list, + replay.c, a plain main) in build/tests and registers it with
# ctest over the CORPUS paths; with -DOCTRACE_FUZZ=ON and clang (CC=clang
# CXX=clang++) it also builds the libFuzzer executable NAME in build/bin:
#   build/bin/fuzz_trace -max_total_time=300 tests/fuzz/corpus/trace
#   build/bin/fuzz_vdb -rss_limit_mb=2048 -malloc_limit_mb=1024 DIR
# SOURCES are compiled with NAME upper-cased defined (FUZZ_TRACE, ...), which
# selects the entry point of a file holding several.
function(octrace_fuzz name src lib)
  string(TOUPPER ${name} sel)
  set(exes ${name}_replay)
  if(OCTRACE_FUZZ)
    list(APPEND exes ${name})
  endif()
  foreach(exe ${exes})
    add_executable(${exe} ${src})
    target_compile_definitions(${exe} PRIVATE ${sel})
    target_include_directories(${exe} PRIVATE ${CMAKE_SOURCE_DIR}/formats ${CMAKE_SOURCE_DIR}/tests)
    target_link_libraries(${exe} PRIVATE ${lib} octrace_warnings)
  endforeach()
  target_sources(${name}_replay PRIVATE replay.c)
  set_target_properties(${name}_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${name}_replay COMMAND ${name}_replay ${ARGN})
  if(OCTRACE_FUZZ)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endfunction()

set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
octrace_fuzz(fuzz_trace fuzz_trace.c octrace_fmt ${corpus}/trace ${CMAKE_SOURCE_DIR}/tests/golden/trace)
octrace_fuzz(fuzz_records fuzz_trace.c octrace_fmt ${corpus}/records)
octrace_fuzz(fuzz_config fuzz_config.c octrace_cs ${corpus}/config)
octrace_fuzz(fuzz_spec fuzz_spec.c octrace_sw ${corpus}/spec ${CMAKE_SOURCE_DIR}/tests/golden/sweep)
octrace_fuzz(fuzz_results fuzz_results.c octrace_sw ${corpus}/results)
if(TARGET octrace_img)
  octrace_fuzz(fuzz_exr fuzz_exr.c octrace_img ${corpus}/exr)
endif()
if(TARGET octrace_vox)
  octrace_fuzz(fuzz_vdb "fuzz_vdb.c;${CMAKE_SOURCE_DIR}/tests/lsan_openvdb.c" octrace_vox
    ${corpus}/vdb)
endif()
