# formats/text/: the helpers under octrace's YAML readers (txt.h).
#   octrace_txt  static library: quoting of user text, integers with k/M
#                suffixes, names, depth ranges, and libyaml plumbing (one
#                document loaded under nesting and anchor limits, libyaml's
#                errors as messages); used by cachesim's config reader and
#                the sweep file reader
# pkg_check_modules targets are local to their directory, so YAML is looked
# up here (cachesim/ and sweeps/ look it up again for themselves).
if(NOT TARGET PkgConfig::YAML)
  pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
endif()

add_library(octrace_txt STATIC txt.c)
target_include_directories(octrace_txt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# txt.h names libyaml's types, so libyaml is part of the interface.
target_link_libraries(octrace_txt
  PUBLIC octrace_options PkgConfig::YAML
  PRIVATE octrace_fmt octrace_warnings)
