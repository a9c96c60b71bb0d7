# libFuzzer targets (issue 10 item 3), a project of its own: libFuzzer needs clang, the main
# build is GCC. tests/faults/CMakeLists.txt builds it as an ExternalProject with clang++ into
# <build>/fuzz and runs every target for a bounded time in the test suite (FuzzTargets.*).
# By hand:
#   cmake -S fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ -DATTSIM_SOURCE_DIR=$PWD \
#         -DATTSIM_MAIN_BINARY_DIR=$PWD/build && cmake --build build/fuzz -j2
#   build/fuzz/fuzz_decode -max_total_time=60
# It compiles the sources it needs itself (with -fsanitize=fuzzer-no-link,address,undefined) and
# takes the generated LCM headers and the embedded default scenario from the main build.
cmake_minimum_required(VERSION 3.18)
project(attsim_fuzz CXX)

set(ATTSIM_SOURCE_DIR "" CACHE PATH "attsim source tree")
set(ATTSIM_MAIN_BINARY_DIR "" CACHE PATH "attsim main (GCC) build tree: generated headers")
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: libFuzzer needs clang (-DCMAKE_CXX_COMPILER=clang++)")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)

set(S ${ATTSIM_SOURCE_DIR})
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)
add_library(attsim_fuzz_code STATIC
  ${S}/core/quaternion.cpp ${S}/core/random.cpp ${S}/core/message_checks.cpp
  ${S}/core/scenario.cpp ${ATTSIM_MAIN_BINARY_DIR}/core/default_scenario_text.cpp
  ${S}/logger/log_event_format.cpp ${S}/logger/message_flattening.cpp
  ${S}/dynamics/rigid_body_model.cpp ${S}/dynamics/circular_orbit.cpp
  ${S}/dynamics/dynamics_config.cpp
  ${S}/sensors/gyro_model.cpp ${S}/sensors/star_tracker_model.cpp
  ${S}/sensors/sensor_scenario.cpp ${S}/sensors/sensor_messages.cpp
  ${S}/controller/mekf.cpp ${S}/controller/guidance.cpp ${S}/controller/control_law.cpp
  ${S}/controller/wheel_allocation.cpp ${S}/controller/controller_config.cpp)
target_include_directories(attsim_fuzz_code PUBLIC ${S})
target_include_directories(attsim_fuzz_code SYSTEM PUBLIC ${ATTSIM_MAIN_BINARY_DIR}/lcmtypes/cpp)
target_link_libraries(attsim_fuzz_code PUBLIC Eigen3::Eigen yaml-cpp PkgConfig::LCM)
# -fno-strict-aliasing: LCM 1.3.1 decodes doubles through int64_t* (see lcmtypes/CMakeLists.txt).
# -O1 -gline-tables-only (after the build type's -O2 -g, so they win): OSS-Fuzz's flags; symbolised
# stacks, and the build takes a quarter less CPU (152 vs 206 s measured) inside the CI's budget.
target_compile_options(attsim_fuzz_code PUBLIC -fsanitize=fuzzer-no-link ${sanitizers}
                                               -fno-strict-aliasing -Wall -Wextra -Werror
                                               -O1 -gline-tables-only)
target_compile_definitions(attsim_fuzz_code PUBLIC ATTSIM_VERSION="fuzz")

foreach(target fuzz_decode fuzz_handlers fuzz_scenario)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE attsim_fuzz_code)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer ${sanitizers})
endforeach()
