# Build time of the test programs (CI must stay well under 20 minutes on a 2-core machine).
#
# Every GoogleTest program under tests/ is compiled with one shared precompiled header (the
# standard library, GoogleTest, Eigen, nlohmann-json and spdlog, which every test file parsed
# again: 2.5-10 s of CPU each) and at -O1 instead of -O3: test bodies are mostly assertion code,
# while the models they exercise are compiled, at the project's Release flags, into the
# libraries they link. No result depends on it: without -ffast-math and with
# -ffp-contract=off (C++17, no GNU extensions) GCC neither reassociates nor fuses floating-point
# operations at any -O level, so every double a test computes is the same.
#
# attsim_use_test_pch() is called at the end of tests/CMakeLists.txt: it finds every executable
# target defined below tests/ that links GoogleTest and gives it the shared header
# (REUSE_FROM: compiled once, by attsim_test_pch) and -O1. The consumers get the same include
# directories and definitions as the header was compiled with (GCC's requirement for using a
# precompiled header), by linking the same interface targets.
set(ATTSIM_TEST_PCH_HEADERS
  <algorithm> <array> <atomic> <chrono> <cmath> <cstdint> <cstdio> <cstdlib> <cstring>
  <filesystem> <fstream> <functional> <iostream> <map> <memory> <optional> <random> <set>
  <sstream> <string> <thread> <unordered_map> <utility> <vector>
  <gtest/gtest.h> <Eigen/Dense> <nlohmann/json.hpp> <spdlog/spdlog.h>)
set(ATTSIM_TEST_PCH_LIBS GTest::gtest Eigen3::Eigen nlohmann_json::nlohmann_json spdlog::spdlog
  Threads::Threads attsim_warnings)
# -pthread (it defines _REENTRANT) on all of them: the test programs that link LCM get it from
# glib's pkg-config flags, and a header is only used where the definitions match.
set(ATTSIM_TEST_OPTIMIZATION -O1 -pthread)
# A header GCC refuses (flags differ) would silently cost the full parse again: make it an error.
set(ATTSIM_TEST_PCH_CHECK -Winvalid-pch)

function(_attsim_collect_targets dir out_var)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    _attsim_collect_targets(${sub} sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out_var} ${targets} PARENT_SCOPE)
endfunction()

function(attsim_use_test_pch)
  if(NOT TARGET attsim_test_pch)
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/attsim_test_pch.cpp "// precompiled-header host\n")
    add_library(attsim_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/attsim_test_pch.cpp)
    target_link_libraries(attsim_test_pch PRIVATE ${ATTSIM_TEST_PCH_LIBS})
    target_compile_options(attsim_test_pch PRIVATE ${ATTSIM_TEST_OPTIMIZATION})
    target_precompile_headers(attsim_test_pch PRIVATE ${ATTSIM_TEST_PCH_HEADERS})
  endif()
  _attsim_collect_targets(${CMAKE_CURRENT_SOURCE_DIR} targets)
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(NOT type STREQUAL "EXECUTABLE")
      continue()
    endif()
    get_target_property(libs ${target} LINK_LIBRARIES)
    if(NOT libs MATCHES "GTest::")
      continue()
    endif()
    target_link_libraries(${target} PRIVATE ${ATTSIM_TEST_PCH_LIBS})
    target_compile_options(${target} PRIVATE ${ATTSIM_TEST_OPTIMIZATION} ${ATTSIM_TEST_PCH_CHECK})
    target_precompile_headers(${target} REUSE_FROM attsim_test_pch)
  endforeach()
endfunction()
