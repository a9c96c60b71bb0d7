# `attsim run --in-process` (owner: perf). No LCM traffic: plain tests.
add_executable(in_process_command_tests in_process_command_test.cpp)
target_link_libraries(in_process_command_tests PRIVATE attsim_in_process_command attsim_in_process
  attsim_scenario nlohmann_json::nlohmann_json GTest::gtest_main attsim_warnings)
target_compile_definitions(in_process_command_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(in_process_command_tests attsim)
gtest_discover_tests(in_process_command_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS tools)
