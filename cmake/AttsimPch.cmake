# Build time (CI must stay well under 20 minutes on a 2-core machine): shared precompiled headers.
#
# attsim_shared_pch() compiles one precompiled header once (in a small OBJECT library) and gives
# it, with REUSE_FROM, to every C++ target of the listed directories that matches. GCC uses a
# precompiled header only where the flags and definitions match those it was built with, so each
# consumer also links the same interface targets and gets the same options; -Winvalid-pch turns a
# refused header (which would silently cost the full parse again) into a build error.
# Used for the GoogleTest programs (top-level CMakeLists.txt): with -O1, side by side,
# lcm_encoding_test 29.3 -> 15.9 CPU s, quaternion_test 17.1 -> 13.6, wheel_allocation_test
# 20.2 -> 18.3.
#
#   attsim_shared_pch(NAME <target> DIRS <dir>... HEADERS <header>... LIBS <target>...
#                     [OPTIONS <flag>...] [LINKING <regex>])
#     DIRS     source directories whose targets (and their subdirectories') get the header
#     LIBS     interface/imported targets the header's includes and definitions come from
#     OPTIONS  extra compile options for the header and every consumer
#     LINKING  only targets whose LINK_LIBRARIES match this regex (default: all)
# Call it after the directories are added.

function(_attsim_collect_targets dir out_var)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    _attsim_collect_targets(${sub} sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out_var} ${targets} PARENT_SCOPE)
endfunction()

function(attsim_shared_pch)
  cmake_parse_arguments(PARSE_ARGV 0 ARG "" "NAME;LINKING" "DIRS;HEADERS;LIBS;OPTIONS")
  # -pthread (it defines _REENTRANT) everywhere: the targets that link LCM get it from glib's
  # pkg-config flags, the others do not, and the definitions must match.
  set(options -pthread ${ARG_OPTIONS})
  set(host ${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}.cpp)
  file(WRITE ${host} "// precompiled-header host (cmake/AttsimPch.cmake)\n")
  add_library(${ARG_NAME} OBJECT ${host})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} attsim_warnings)
  target_compile_options(${ARG_NAME} PRIVATE ${options})
  target_precompile_headers(${ARG_NAME} PRIVATE ${ARG_HEADERS})

  set(targets "")
  foreach(dir IN LISTS ARG_DIRS)
    _attsim_collect_targets(${dir} dir_targets)
    list(APPEND targets ${dir_targets})
  endforeach()
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(NOT type MATCHES "^(EXECUTABLE|STATIC_LIBRARY|OBJECT_LIBRARY)$" OR target STREQUAL ARG_NAME)
      continue()
    endif()
    get_target_property(sources ${target} SOURCES)
    if(NOT sources MATCHES "\\.cpp")
      continue()
    endif()
    if(ARG_LINKING)
      get_target_property(libs ${target} LINK_LIBRARIES)
      if(NOT libs MATCHES "${ARG_LINKING}")
        continue()
      endif()
    endif()
    target_link_libraries(${target} PRIVATE ${ARG_LIBS})
    target_compile_options(${target} PRIVATE ${options} -Winvalid-pch)
    target_precompile_headers(${target} REUSE_FROM ${ARG_NAME})
  endforeach()
endfunction()

set(ATTSIM_PCH_STD_HEADERS
  <algorithm> <array> <atomic> <chrono> <cmath> <cstdint> <cstdio> <cstdlib> <cstring>
  <filesystem> <fstream> <functional> <iostream> <map> <memory> <optional> <set> <sstream>
  <string> <thread> <unordered_map> <utility> <vector>)
