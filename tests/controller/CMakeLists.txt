add_executable(controller_tests mekf_test.cpp guidance_test.cpp control_law_test.cpp
  wheel_allocation_test.cpp)
target_link_libraries(controller_tests PRIVATE attsim_controller_models GTest::gtest_main attsim_warnings)
gtest_discover_tests(controller_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)

# attsim-controller adapter layer (owner: ctrlproc).
add_executable(controller_process_tests controller_process_test.cpp)
target_link_libraries(controller_process_tests PRIVATE attsim_controller_config GTest::gtest_main attsim_warnings)
gtest_discover_tests(controller_process_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# attsim-controller in realtime, the real process in a private network namespace: when a command
# goes out (RealtimePacing).
add_executable(controller_realtime_process_tests controller_realtime_process_test.cpp)
target_link_libraries(controller_realtime_process_tests
  PRIVATE attsim_node GTest::gtest_main attsim_warnings)
target_compile_definitions(controller_realtime_process_tests PRIVATE
  ATTSIM_CONTROLLER_PROGRAM="$<TARGET_FILE:attsim-controller>")
add_dependencies(controller_realtime_process_tests attsim-controller)
attsim_add_netns_test(NAME ControllerRealtime.CommandWaitsForTheGyroSampleOfItsInstantAndNoLongerThanTheGrace
  COMMAND controller_realtime_process_tests TIMEOUT 120 LABELS integration)
