# cachesim/: trace replay against per-depth caches.
#   octrace_cs  static library (cs.h): configs, policies, the cache engine,
#               the batch runner, curves and sampling
#   cachesim    the command-line tool
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)

# One file per replacement policy; policy/registry.c lists them.
set(octrace_cs_policies
  policy/lru.c policy/fifo.c policy/random.c policy/plru.c policy/bitplru.c
  policy/nru.c policy/lip.c policy/bip.c policy/srrip.c policy/brrip.c
  policy/drrip.c policy/opt.c)

add_library(octrace_cs STATIC
  status.c
  map.c
  curve.c
  config.c
  cache.c
  run.c
  output.c
  policy/registry.c
  ${octrace_cs_policies})
target_include_directories(octrace_cs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_cs
  PUBLIC octrace_fmt octrace_options Threads::Threads
  PRIVATE octrace_warnings octrace_txt PkgConfig::YAML m)

# The replay loops are the hot path of every sweep: -O3 for the policy
# files and the runner (not in Debug builds).
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  set_source_files_properties(${octrace_cs_policies} run.c curve.c map.c
    PROPERTIES COMPILE_OPTIONS -O3)
endif()

add_executable(cachesim cachesim.c)
target_link_libraries(cachesim PRIVATE octrace_cs octrace_warnings)
