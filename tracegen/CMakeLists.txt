# tracegen/: the capture side (tg.h).
#   octrace_tg  static library: the SVO, the camera, the traversals, the
#               parallel renderer feeding the trace writer
#   tracegen    the command-line tool (build/bin/tracegen)
add_library(octrace_tg STATIC
  svo.c
  camera.c
  trav_ordered.c
  render.c)
target_include_directories(octrace_tg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(octrace_tg
  PUBLIC octrace_fmt octrace_options Threads::Threads
  PRIVATE octrace_warnings m)

# The tool needs the scene reader (formats/voxel) and the image writers
# (formats/image).
if(TARGET octrace_vox AND TARGET octrace_img)
  add_executable(tracegen tracegen.c)
  target_link_libraries(tracegen PRIVATE octrace_tg octrace_vox octrace_img octrace_warnings m)
endif()
