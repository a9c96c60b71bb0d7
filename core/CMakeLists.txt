# core: math, random numbers, time, config and LCM node plumbing shared by every process.
# attsim_math has no LCM in it (models link it); attsim_node is the LCM side.
add_library(attsim_math STATIC quaternion.cpp random.cpp)
target_include_directories(attsim_math PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_math PUBLIC Eigen3::Eigen PRIVATE attsim_warnings)

# Overlapping Allan deviation (sensor characterisation; used by the sensor tests and tools).
add_library(attsim_allan STATIC allan.cpp)
target_include_directories(attsim_allan PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_allan PRIVATE attsim_warnings)

# Checks on attsim LCM messages before publishing and after decoding (no LCM transport; generated
# types only). Owner: lcmtypes.
add_library(attsim_message_checks STATIC message_checks.cpp)
target_include_directories(attsim_message_checks PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_message_checks PUBLIC attsim_lcmtypes PRIVATE attsim_warnings)

# LCM node plumbing every process uses: LcmNode (typed subscribe, sequencing, resend, loop,
# heartbeat), the common CLI options and logging set-up, clocks, network-namespace guard.
# Owner: plumbing.
add_library(attsim_node STATIC lcm_node.cpp cli.cpp clock.cpp network_namespace.cpp realtime_sched.cpp
  receive_memory.cpp kernel_channel_filter.cpp)
target_include_directories(attsim_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_node
  PUBLIC attsim_lcmtypes attsim_message_checks attsim_math spdlog::spdlog CLI11::CLI11
         Threads::Threads
  PRIVATE attsim_warnings)

# Scenario loading and validation (no LCM). scenarios/default.yaml is embedded at build time as a
# byte array, so every binary has the default scenario whatever its working directory.
# Owner: config.
set(ATTSIM_DEFAULT_SCENARIO ${PROJECT_SOURCE_DIR}/scenarios/default.yaml)
set(attsim_embed_script ${CMAKE_CURRENT_BINARY_DIR}/embed_default_scenario.cmake)
# file(CONFIGURE) rewrites the script only when its text changes, so reconfiguring does not re-embed.
file(CONFIGURE OUTPUT ${attsim_embed_script} @ONLY CONTENT [=[
file(READ "${IN}" hex HEX)
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
file(WRITE "${OUT}.tmp" "// Generated from scenarios/default.yaml by core/CMakeLists.txt. Do not edit.\n#include \"core/scenario.hpp\"\nnamespace attsim {\nnamespace {\nconst unsigned char kDefaultScenarioBytes[] = {${bytes}0x00};  // UTF-8\n}  // namespace\nstd::string_view defaultScenarioYaml() {\n  return std::string_view(reinterpret_cast<const char*>(kDefaultScenarioBytes),\n                          sizeof(kDefaultScenarioBytes) - 1);\n}\n}  // namespace attsim\n")
file(RENAME "${OUT}.tmp" "${OUT}")
]=])
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/default_scenario_text.cpp
  COMMAND ${CMAKE_COMMAND} -DIN=${ATTSIM_DEFAULT_SCENARIO}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/default_scenario_text.cpp -P ${attsim_embed_script}
  DEPENDS ${ATTSIM_DEFAULT_SCENARIO} ${attsim_embed_script}
  COMMENT "Embedding scenarios/default.yaml"
  VERBATIM)
add_library(attsim_scenario STATIC scenario.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_scenario_text.cpp)
target_include_directories(attsim_scenario PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_scenario PUBLIC attsim_math yaml-cpp PRIVATE attsim_warnings)
