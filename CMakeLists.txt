# octrace: trace-driven cache design-space explorer for SVO ray casting hardware.
#
# Layout of the build:
#   formats/   file formats: Morton codes, the trace codec (library octrace_fmt), traceinfo
#   tracegen/  voxelized scenes -> ray casting -> traces
#   cachesim/  trace replay against per-depth caches
#   sweeps/    design-space runner, statistics, plots
#   tests/     unit tests, golden files, fuzz targets, benchmarks
#
# Every executable lands in ${CMAKE_BINARY_DIR}/bin.  Options:
#   OCTRACE_SANITIZE  (OFF) build everything with AddressSanitizer + UndefinedBehaviorSanitizer
#   OCTRACE_TSAN      (OFF) build everything with ThreadSanitizer; run the tests with
#                     TSAN_OPTIONS=suppressions=tests/tsan.supp (.ci/run does)
#   OCTRACE_FUZZ      (OFF) build the libFuzzer targets (needs clang)
#   OCTRACE_NATIVE    (OFF) add -march=native (benchmarks only; never in CI)
cmake_minimum_required(VERSION 3.18)
project(octrace VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "build type" FORCE)
endif()

option(OCTRACE_SANITIZE "Build with ASan+UBSan" OFF)
option(OCTRACE_TSAN "Build with ThreadSanitizer (run with tests/tsan.supp)" OFF)
option(OCTRACE_FUZZ "Build libFuzzer targets (clang only)" OFF)
option(OCTRACE_NATIVE "Build with -march=native" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings and shared compile settings travel through INTERFACE targets, so
# every target opts in explicitly with target_link_libraries.
add_library(octrace_warnings INTERFACE)
target_compile_options(octrace_warnings INTERFACE
  -Wall -Wextra -Wshadow -Wpointer-arith -Wcast-qual -Wformat=2 -Wundef -Wvla
  $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes -Wmissing-prototypes -Wold-style-definition>
  $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>)

add_library(octrace_options INTERFACE)
target_compile_features(octrace_options INTERFACE c_std_11 cxx_std_17)
target_compile_definitions(octrace_options INTERFACE
  _GNU_SOURCE OCTRACE_VERSION="${PROJECT_VERSION}")
if(OCTRACE_NATIVE)
  target_compile_options(octrace_options INTERFACE -march=native)
endif()
if(OCTRACE_SANITIZE)
  target_compile_options(octrace_options INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(octrace_options INTERFACE -fsanitize=address,undefined)
endif()
if(OCTRACE_TSAN)
  # ThreadSanitizer cannot share a process with ASan.  OpenVDB's parallel
  # loops run on Debian's libtbb, which is not instrumented, so TSan cannot
  # see their synchronization: tests/tsan.supp silences what it then reports
  # inside TBB and OpenVDB, and nothing of octrace's own.
  if(OCTRACE_SANITIZE OR OCTRACE_FUZZ)
    message(FATAL_ERROR "OCTRACE_TSAN excludes OCTRACE_SANITIZE and OCTRACE_FUZZ")
  endif()
  target_compile_options(octrace_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(octrace_options INTERFACE -fsanitize=thread)
endif()
if(OCTRACE_FUZZ)
  # Coverage instrumentation for every library, so that the fuzz targets
  # see the decoders' branches; the targets add -fsanitize=fuzzer.
  target_compile_options(octrace_options INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  target_link_options(octrace_options INTERFACE -fsanitize=address,undefined)
endif()
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

enable_testing()
add_subdirectory(formats)
add_subdirectory(tracegen)
add_subdirectory(cachesim)
add_subdirectory(sweeps)
add_subdirectory(tests)
