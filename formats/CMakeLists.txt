# formats/: every file format octrace reads or writes.
#   octrace_fmt  static library: status codes, Morton codes, atomic files,
#                the trace record layer and container layer (fmt.h)
#   traceinfo    prints and validates a trace
#   text/        octrace_txt, the helpers under the YAML readers (txt.h)
add_library(octrace_fmt STATIC
  status.c
  container.c
  morton.c
  afile.c
  records.c
  trace_write.c
  trace_read.c)
target_include_directories(octrace_fmt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_fmt
  PUBLIC octrace_options Threads::Threads
  PRIVATE octrace_warnings PkgConfig::ZSTD PkgConfig::XXHASH)

# The record-layer decoder is the hot loop of every trace consumer; -O3
# (unrolling, better scheduling) measured 2-4% faster decode than -O2 on the
# benchmark traces.  Not applied in Debug builds.
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  set_source_files_properties(records.c PROPERTIES COMPILE_OPTIONS -O3)
endif()

add_executable(traceinfo traceinfo.c)
target_link_libraries(traceinfo PRIVATE octrace_fmt octrace_warnings)
add_subdirectory(text)
add_subdirectory(voxel)
add_subdirectory(image)
