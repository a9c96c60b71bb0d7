add_executable(core_tests quaternion_test.cpp random_test.cpp)
target_link_libraries(core_tests PRIVATE attsim_math GTest::gtest_main attsim_warnings)
gtest_discover_tests(core_tests)

# Scenario loading (owner: config).
add_executable(scenario_tests scenario_test.cpp)
target_link_libraries(scenario_tests PRIVATE attsim_scenario GTest::gtest_main Threads::Threads attsim_warnings)
target_compile_definitions(scenario_tests PRIVATE ATTSIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
gtest_discover_tests(scenario_tests)

# LcmNode over memq:// (in-process transport, no network): owner plumbing.
add_executable(lcm_node_tests lcm_node_test.cpp)
target_link_libraries(lcm_node_tests PRIVATE attsim_node GTest::gtest_main attsim_warnings)
gtest_discover_tests(lcm_node_tests)

# core/receive_memory: LCM's receive allocations resident after the reservation (issue 10 soak).
add_executable(receive_memory_tests receive_memory_test.cpp)
target_link_libraries(receive_memory_tests PRIVATE attsim_node GTest::gtest_main attsim_warnings)
gtest_discover_tests(receive_memory_tests)

# --realtime-priority / --timer-slack-ns plumbing (owner: rt).
add_executable(realtime_sched_tests realtime_sched_test.cpp)
target_link_libraries(realtime_sched_tests PRIVATE attsim_node GTest::gtest_main attsim_warnings)
gtest_discover_tests(realtime_sched_tests)

# The kernel channel filter's BPF program, run by the kernel on AF_UNIX sockets (owner: perf).
add_executable(kernel_channel_filter_tests kernel_channel_filter_test.cpp)
target_link_libraries(kernel_channel_filter_tests PRIVATE attsim_node GTest::gtest_main attsim_warnings)
gtest_discover_tests(kernel_channel_filter_tests)
