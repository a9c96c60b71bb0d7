# attsim-dynamics process pieces (owner: dynproc): the adapter library's unit tests and the
# command responder test helper (a trivial controller stand-in used by tests/integration and bench).
add_executable(dynamics_process_config_tests dynamics_process_config_test.cpp)
target_link_libraries(dynamics_process_config_tests
  PRIVATE attsim_dynamics_config attsim_message_checks GTest::gtest_main attsim_warnings)
gtest_discover_tests(dynamics_process_config_tests)

add_executable(attsim-test-command-responder command_responder_main.cpp)
target_link_libraries(attsim-test-command-responder PRIVATE attsim_node attsim_scenario attsim_warnings)
