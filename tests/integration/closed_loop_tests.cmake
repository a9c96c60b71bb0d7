# Closed-loop tests (owner: ctrlproc). In-process physics on the runner (fast), and the real
# processes in a private network namespace (lockstep).
add_executable(closed_loop_in_process_tests ${CMAKE_CURRENT_LIST_DIR}/closed_loop_in_process_test.cpp)
target_link_libraries(closed_loop_in_process_tests
  PRIVATE attsim_in_process attsim_controller_config GTest::gtest_main attsim_warnings)
gtest_discover_tests(closed_loop_in_process_tests DISCOVERY_TIMEOUT 30
  TEST_FILTER "ClosedLoopInProcess.*" PROPERTIES TIMEOUT 300 LABELS closed_loop)
gtest_discover_tests(closed_loop_in_process_tests DISCOVERY_TIMEOUT 30
  TEST_FILTER "ClosedLoopInProcessLong.*" PROPERTIES TIMEOUT 900 LABELS long)

# The real processes (logger on), lockstep, in a private network namespace.
add_executable(closed_loop_processes_tests ${CMAKE_CURRENT_LIST_DIR}/closed_loop_processes_test.cpp)
target_link_libraries(closed_loop_processes_tests
  PRIVATE attsim_in_process attsim_node attsim_log GTest::gtest attsim_warnings)
target_compile_definitions(closed_loop_processes_tests PRIVATE
  ATTSIM_DYNAMICS_EXE="$<TARGET_FILE:attsim-dynamics>"
  ATTSIM_GYRO_EXE="$<TARGET_FILE:attsim-gyro>"
  ATTSIM_STAR_TRACKER_EXE="$<TARGET_FILE:attsim-star-tracker>"
  ATTSIM_CONTROLLER_EXE="$<TARGET_FILE:attsim-controller>"
  ATTSIM_LOGGER_EXE="$<TARGET_FILE:attsim-logger>")
add_dependencies(closed_loop_processes_tests
  attsim-dynamics attsim-gyro attsim-star-tracker attsim-controller attsim-logger)
attsim_add_netns_test(NAME ClosedLoopProcesses.LockstepHold
  COMMAND closed_loop_processes_tests TIMEOUT 300 LABELS "integration;closed_loop")
