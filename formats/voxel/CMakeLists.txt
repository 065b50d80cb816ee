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
# directly; libopenvdb.so carries its own dependencies, the headers only
# need TBB (Imath's half is header-only for what they use).

find_package(CGAL REQUIRED)
find_package(TBB REQUIRED)
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
find_library(OCTRACE_OPENVDB_LIBRARY openvdb REQUIRED)
find_path(OCTRACE_OPENVDB_INCLUDE openvdb/openvdb.h REQUIRED)

add_library(octrace_openvdb INTERFACE)
target_include_directories(octrace_openvdb SYSTEM INTERFACE ${OCTRACE_OPENVDB_INCLUDE})
target_link_libraries(octrace_openvdb INTERFACE ${OCTRACE_OPENVDB_LIBRARY} TBB::tbb)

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
target_link_libraries(voxelize PRIVATE octrace_vox octrace_warnings)
