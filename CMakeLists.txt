cmake_minimum_required(VERSION 3.18)
project(attsim VERSION 0.1.0 DESCRIPTION "Multi-process spacecraft attitude simulation over LCM" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Dependencies, all from Debian 12 packages installed by scripts/setup.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)  # LCM 1.3.1 ships no CMake package
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(Java 11 REQUIRED COMPONENTS Development Runtime)
find_program(LCM_GEN lcm-gen REQUIRED)
set(LCM_JAR /usr/share/java/lcm.jar CACHE FILEPATH "lcm.jar from liblcm-java")
set(JCHART2D_JAR /usr/share/java/jchart2d.jar CACHE FILEPATH "jchart2d.jar from libjchart2d-java")

# Warnings are errors on project code; generated and third-party headers are included as SYSTEM.
add_library(attsim_warnings INTERFACE)
target_compile_options(attsim_warnings INTERFACE -Wall -Wextra -Wpedantic -Werror)

enable_testing()
include(GoogleTest)
include(${PROJECT_SOURCE_DIR}/cmake/AttsimTesting.cmake)  # attsim_add_netns_test()

add_subdirectory(lcmtypes)
add_subdirectory(core)
add_subdirectory(dynamics)
add_subdirectory(sensors)
add_subdirectory(controller)
add_subdirectory(logger)
add_subdirectory(tools)
add_subdirectory(tests)
add_subdirectory(bench)

# Every GoogleTest program under tests/: one shared precompiled header and -O1 instead of -O3
# (cmake/AttsimPch.cmake), for build time. Test bodies are mostly assertion code; the models they
# exercise are compiled at the Release flags into the libraries they link. No result depends on
# it: without -ffast-math and with -ffp-contract=off (C++17 without GNU extensions) GCC neither
# reassociates nor fuses floating-point operations at any -O level, so every double a test
# computes is the same. (The same header for the programs and libraries at -O3 saved nothing:
# attsim-dynamics' main 26.3 vs 26.9 CPU s side by side; their time is code generation.)
include(${PROJECT_SOURCE_DIR}/cmake/AttsimPch.cmake)
attsim_shared_pch(NAME attsim_test_pch
  DIRS tests LINKING "GTest::"
  HEADERS ${ATTSIM_PCH_STD_HEADERS} <random> <gtest/gtest.h> <Eigen/Dense> <nlohmann/json.hpp>
          <spdlog/spdlog.h>
  LIBS GTest::gtest Eigen3::Eigen nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  OPTIONS -O1)
