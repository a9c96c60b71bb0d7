# Multi-process tests: real processes over udpm, each test inside its own private network
# namespace (attsim_add_netns_test -> scripts/netns-run). Owner of the LcmNode ones: plumbing.
add_executable(attsim_test_talker test_talker_main.cpp)
target_link_libraries(attsim_test_talker PRIVATE attsim_node nlohmann_json::nlohmann_json attsim_warnings)
add_executable(attsim_test_listener test_listener_main.cpp)
target_link_libraries(attsim_test_listener PRIVATE attsim_node nlohmann_json::nlohmann_json attsim_warnings)

add_executable(lcm_node_integration_tests lcm_node_integration_test.cpp)
target_link_libraries(lcm_node_integration_tests
  PRIVATE attsim_node nlohmann_json::nlohmann_json GTest::gtest attsim_warnings)
target_compile_definitions(lcm_node_integration_tests PRIVATE
  ATTSIM_TEST_TALKER="$<TARGET_FILE:attsim_test_talker>"
  ATTSIM_TEST_LISTENER="$<TARGET_FILE:attsim_test_listener>")
add_dependencies(lcm_node_integration_tests attsim_test_talker attsim_test_listener)
# One CTest test per gtest case, each in a fresh namespace (the loss test installs nft rules).
foreach(case
    TwoProcessesExchangeTypedMessagesAndCountMalformedDatagrams
    InOrderRecoversEveryMessageUnderFivePercentPacketLoss
    PrefixesKeepSimulationsApart)
  attsim_add_netns_test(NAME LcmNodeIntegration.${case}
    COMMAND lcm_node_integration_tests --gtest_filter=LcmNodeIntegration.${case}
    TIMEOUT 120 LABELS integration)
endforeach()

# LcmNode's kernel channel filter over real udpm, one namespace per case (owner: perf).
add_executable(kernel_channel_filter_udpm_tests kernel_channel_filter_test.cpp)
target_link_libraries(kernel_channel_filter_udpm_tests PRIVATE attsim_node GTest::gtest attsim_warnings)
foreach(case
    SubscribedChannelsArriveAndTheKernelDropsTheRest
    APatternSubscriptionRemovesTheFilter
    OffByDefaultAndByTheEnvironment
    TwoNodesInOneProcessEachFilterTheirOwnSocket)
  attsim_add_netns_test(NAME KernelChannelFilterUdpm.${case}
    COMMAND kernel_channel_filter_udpm_tests --gtest_filter=KernelChannelFilterUdpm.${case}
    TIMEOUT 60 LABELS integration)
endforeach()

# The guard itself: outside a private namespace every test program refuses (exit 3) before it
# opens a socket. Runs the programs directly, on purpose without netns-run.
add_test(NAME LcmNodeIntegration.ProgramsRefuseToRunOnTheHostNetwork
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/expect_refusal.sh
    $<TARGET_FILE:lcm_node_integration_tests> $<TARGET_FILE:attsim_test_talker>
    $<TARGET_FILE:attsim_test_listener>)
set_tests_properties(LcmNodeIntegration.ProgramsRefuseToRunOnTheHostNetwork PROPERTIES
  LABELS integration SKIP_RETURN_CODE 77)
include(${CMAKE_CURRENT_SOURCE_DIR}/sensors_processes.cmake)  # attsim-gyro / attsim-star-tracker
include(${CMAKE_CURRENT_SOURCE_DIR}/dynamics_process.cmake)  # attsim-dynamics process tests (dynproc)
include(${CMAKE_CURRENT_SOURCE_DIR}/closed_loop_tests.cmake)  # closed loop: in-process runner and real processes (ctrlproc)
