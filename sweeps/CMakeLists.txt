# sweeps/: the factorial design runner, statistics and plots.
#   octrace_sw  static library (sw.h): the sweep file reader (spec.c, format
#               in sweep.md), the plan and content keys (plan.c), results
#               files (results.c)
#   sweep       the command-line runner (sweep.c)
#   analyze.py  statistics and figures, run by `sweep analyze` with
#               Debian's /usr/bin/python3
# cachesim's pkg_check_modules target is local to its directory, so YAML
# is looked up again here.
if(NOT TARGET PkgConfig::YAML)
  pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
endif()

add_library(octrace_sw STATIC spec.c plan.c results.c)
target_include_directories(octrace_sw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_sw
  PUBLIC octrace_cs octrace_fmt octrace_options
  PRIVATE octrace_warnings octrace_txt PkgConfig::YAML PkgConfig::XXHASH m)

add_executable(sweep sweep.c)
target_link_libraries(sweep PRIVATE octrace_sw octrace_warnings Threads::Threads m)
# `sweep analyze` finds analyze.py in the source tree.
target_compile_definitions(sweep PRIVATE OCTRACE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
