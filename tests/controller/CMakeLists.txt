add_executable(controller_tests mekf_test.cpp guidance_test.cpp control_law_test.cpp
  wheel_allocation_test.cpp)
target_link_libraries(controller_tests PRIVATE attsim_controller_models GTest::gtest_main attsim_warnings)
gtest_discover_tests(controller_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)

# attsim-controller adapter layer (owner: ctrlproc).
add_executable(controller_process_tests controller_process_test.cpp)
target_link_libraries(controller_process_tests PRIVATE attsim_controller_config GTest::gtest_main attsim_warnings)
gtest_discover_tests(controller_process_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
