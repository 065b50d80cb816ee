# formats/image/: tracegen's per-pixel frame and its image files (img.h).
#   octrace_img  static library: the frame buffer, the EXR writer and
#                reader (OpenEXR's C API, OpenEXRCore), the PNG preview
#                writer (libpng); spec in images.md
#   tests        registered with ctest below; sources live in tests/
#
# Dependencies are Debian packages already listed in install-deps.sh:
# libopenexr-dev (only its C library, OpenEXRCore, is linked; none of the
# C++ libraries) and libpng-dev.  OpenEXR's pkg-config file names every
# OpenEXR library, so the core library is picked out of its list and found
# on its own.

pkg_check_modules(IMG_OPENEXR REQUIRED OpenEXR)
pkg_check_modules(IMG_PNG REQUIRED IMPORTED_TARGET libpng)

set(IMG_OPENEXR_CORE_NAMES ${IMG_OPENEXR_LIBRARIES})
list(FILTER IMG_OPENEXR_CORE_NAMES INCLUDE REGEX "^OpenEXRCore")
find_library(OCTRACE_OPENEXRCORE_LIBRARY
  NAMES ${IMG_OPENEXR_CORE_NAMES} OpenEXRCore
  HINTS ${IMG_OPENEXR_LIBRARY_DIRS} REQUIRED)

add_library(octrace_img_openexr INTERFACE)
target_include_directories(octrace_img_openexr SYSTEM INTERFACE ${IMG_OPENEXR_INCLUDE_DIRS})
target_link_libraries(octrace_img_openexr INTERFACE ${OCTRACE_OPENEXRCORE_LIBRARY})

add_library(octrace_img STATIC
  frame.c
  exr.c
  png.c)
target_include_directories(octrace_img PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_img
  PUBLIC octrace_fmt octrace_options
  PRIVATE octrace_warnings octrace_img_openexr PkgConfig::IMG_PNG m)

# ---- tests (sources in tests/, registered here next to the module) ----
# test_img_exr     EXR round trips, header attributes, camera matrices,
#                  damaged and foreign files
# test_img_png     previews read back with libpng: size, background,
#                  shading, heat-map colours, scale and legend
# test_img_atomic  failed writes leave no file: missing directory, bad
#                  arguments, writes cut short by RLIMIT_FSIZE
# Each test works in a fresh directory under OCTRACE_IMG_SCRATCH (in the
# build tree) and removes it when every check passed.
set(OCTRACE_IMG_TESTDIR ${PROJECT_SOURCE_DIR}/tests)
set(OCTRACE_IMG_SCRATCH ${CMAKE_CURRENT_BINARY_DIR}/scratch)
file(MAKE_DIRECTORY ${OCTRACE_IMG_SCRATCH})

foreach(t exr png atomic)
  add_executable(test_img_${t} ${OCTRACE_IMG_TESTDIR}/test_img_${t}.c)
  target_include_directories(test_img_${t} PRIVATE ${OCTRACE_IMG_TESTDIR})
  target_compile_definitions(test_img_${t} PRIVATE
    OCTRACE_TESTDATA="${OCTRACE_IMG_TESTDIR}" OCTRACE_IMG_SCRATCH="${OCTRACE_IMG_SCRATCH}")
  target_link_libraries(test_img_${t} PRIVATE octrace_img octrace_warnings
    octrace_img_openexr PkgConfig::IMG_PNG m)
  set_target_properties(test_img_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME test_img_${t} COMMAND test_img_${t})
endforeach()
