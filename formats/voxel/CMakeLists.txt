# formats/voxel/: meshes -> voxel scenes (.vdb) and back (vox.h).
#   octrace_vox  static library: mesh import (assimp C API), catalogue,
#                placement, surface and solid voxelization, scene files
#   voxelize     the command-line voxelizer (build/bin/voxelize)
#   tests        registered with ctest below; sources live in tests/
#
# Logic is C11.  Two C++17 adapter files wrap the C++ libraries behind C
# headers: vox_cgal.cpp (CGAL exact predicates) and vox_vdb.cpp (OpenVDB).
# Dependencies are Debian packages: libassimp-dev, libcgal-dev (+ GMP,
# MPFR), libopenvdb-dev (+ libtbb-dev, libimath-dev), libxxhash-dev.
#
# OpenVDB's own FindOpenVDB.cmake wants boost_iostreams, which Debian does
# not pull in with libopenvdb-dev, so the library and header are found
# directly (Imath's CMake config references a Python module Debian does
# not install, so Imath is found directly too).  The headers need TBB, and
# Imath for half-float code that some grid types instantiate.

find_package(CGAL REQUIRED)
find_package(TBB REQUIRED)
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
find_library(OCTRACE_OPENVDB_LIBRARY openvdb REQUIRED)
find_path(OCTRACE_OPENVDB_INCLUDE openvdb/openvdb.h REQUIRED)
find_library(OCTRACE_IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)

add_library(octrace_openvdb INTERFACE)
target_include_directories(octrace_openvdb SYSTEM INTERFACE ${OCTRACE_OPENVDB_INCLUDE})
target_link_libraries(octrace_openvdb INTERFACE ${OCTRACE_OPENVDB_LIBRARY} TBB::tbb
  ${OCTRACE_IMATH_LIBRARY})

add_library(octrace_vox STATIC
  vox_util.c
  vox_set.c
  vox_mesh.c
  vox_catalog.c
  vox_surface.c
  vox_solid.c
  vox_scene.c
  vox_cgal.cpp
  vox_vdb.cpp)
target_include_directories(octrace_vox PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_vox
  PUBLIC octrace_fmt octrace_options Threads::Threads
  PRIVATE octrace_warnings PkgConfig::XXHASH PkgConfig::ASSIMP CGAL::CGAL
          octrace_openvdb m)
# CGAL's target adds -frounding-math (needed by its interval filters) to
# every C++ file of the target; the C files never see CGAL headers.

add_executable(voxelize voxelize.c)
target_link_libraries(voxelize PRIVATE octrace_vox octrace_fmt octrace_warnings)

# ---- tests (sources in tests/, registered here next to the module) ----
# test_vox      library tests; the naive reference (vox_ref.cpp) and the
#               bad-file writer (vox_badvdb.cpp) are C++ test helpers;
#               lsan_openvdb.c suppresses a leak inside OpenVDB's reader
# test_vox_cli  runs build/bin/voxelize
# Catalogue meshes are extracted into the build tree, not the user's cache.
set(OCTRACE_VOX_TESTDIR ${PROJECT_SOURCE_DIR}/tests)
set(OCTRACE_VOX_TESTENV OCTRACE_CACHE=${CMAKE_BINARY_DIR}/test-cache)

add_executable(test_vox
  ${OCTRACE_VOX_TESTDIR}/test_vox.c
  ${OCTRACE_VOX_TESTDIR}/vox_ref.cpp
  ${OCTRACE_VOX_TESTDIR}/vox_badvdb.cpp
  ${OCTRACE_VOX_TESTDIR}/lsan_openvdb.c)
target_include_directories(test_vox PRIVATE ${OCTRACE_VOX_TESTDIR})
target_compile_definitions(test_vox PRIVATE
  OCTRACE_TESTDATA="${OCTRACE_VOX_TESTDIR}" OCTRACE_BINDIR="${CMAKE_BINARY_DIR}/bin"
  OCTRACE_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus")
target_link_libraries(test_vox PRIVATE octrace_vox octrace_warnings CGAL::CGAL
  octrace_openvdb PkgConfig::XXHASH m)
set_target_properties(test_vox PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME test_vox COMMAND test_vox)
set_tests_properties(test_vox PROPERTIES ENVIRONMENT "${OCTRACE_VOX_TESTENV}")

add_executable(test_vox_cli ${OCTRACE_VOX_TESTDIR}/test_vox_cli.c)
target_include_directories(test_vox_cli PRIVATE ${OCTRACE_VOX_TESTDIR})
target_compile_definitions(test_vox_cli PRIVATE
  OCTRACE_TESTDATA="${OCTRACE_VOX_TESTDIR}" OCTRACE_BINDIR="${CMAKE_BINARY_DIR}/bin")
target_link_libraries(test_vox_cli PRIVATE octrace_vox octrace_warnings)
set_target_properties(test_vox_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(test_vox_cli voxelize)
add_test(NAME test_vox_cli COMMAND test_vox_cli)
set_tests_properties(test_vox_cli PROPERTIES ENVIRONMENT "${OCTRACE_VOX_TESTENV}")

# Benchmark (not a test): fast path against the plain exact loop, same run.
add_executable(bench_vox ${OCTRACE_VOX_TESTDIR}/bench/bench_vox.c)
target_link_libraries(bench_vox PRIVATE octrace_vox octrace_warnings m)
set_target_properties(bench_vox PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
