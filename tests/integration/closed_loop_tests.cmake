# Closed-loop tests (owner: ctrlproc). In-process physics on the runner (fast), and the real
# processes in a private network namespace (lockstep).
add_executable(closed_loop_in_process_tests ${CMAKE_CURRENT_LIST_DIR}/closed_loop_in_process_test.cpp)
target_link_libraries(closed_loop_in_process_tests
  PRIVATE attsim_in_process attsim_controller_config GTest::gtest_main attsim_warnings)
gtest_discover_tests(closed_loop_in_process_tests DISCOVERY_TIMEOUT 30
  TEST_FILTER "ClosedLoopInProcess.*" PROPERTIES TIMEOUT 300 LABELS "closed_loop")
gtest_discover_tests(closed_loop_in_process_tests DISCOVERY_TIMEOUT 30
  TEST_FILTER "ClosedLoopInProcessLong.*" PROPERTIES TIMEOUT 900 LABELS "closed_loop;long")
