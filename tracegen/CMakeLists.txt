# tracegen/: the capture side (tg.h).
#   octrace_tg  static library: the SVO, the camera, the traversals, the
#               parallel renderer feeding the trace writer
#   tracegen    the command-line tool (build/bin/tracegen)
add_library(octrace_tg STATIC
  svo.c
  camera.c
  trav_ordered.c
  trav_exact.c
  trav_restart.c
  render.c)
target_include_directories(octrace_tg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The traversal and ray setup are the renderer's hot loops.  -O3 and
# -fno-math-errno (sqrt without the errno branch) measured faster on the
# bunny benchmark; -ffp-contract=off keeps every a*b+c two roundings, so
# results do not depend on whether the target has FMA.  Not in Debug.
if(NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  target_compile_options(octrace_tg PRIVATE -O3 -fno-math-errno)
endif()
target_compile_options(octrace_tg PRIVATE -ffp-contract=off)
target_link_libraries(octrace_tg
  PUBLIC octrace_fmt octrace_options Threads::Threads
  PRIVATE octrace_warnings m gmp)

# The tool needs the scene reader (formats/voxel) and the image writers
# (formats/image).
if(TARGET octrace_vox AND TARGET octrace_img)
  add_executable(tracegen tracegen.c)
  target_link_libraries(tracegen PRIVATE octrace_tg octrace_vox octrace_img octrace_warnings m)
endif()
