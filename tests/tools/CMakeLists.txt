# attsim run / cmd (owner: launcher). Each gtest case runs in its own private network namespace.
add_executable(attsim_test_standin standin_process_main.cpp)
target_link_libraries(attsim_test_standin PRIVATE attsim_node attsim_scenario attsim_warnings)

add_executable(run_command_tests run_command_test.cpp)
target_link_libraries(run_command_tests
  PRIVATE attsim_node nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM attsim_warnings)
target_compile_definitions(run_command_tests PRIVATE
  ATTSIM_BINARY="$<TARGET_FILE:attsim>"
  ATTSIM_TEST_STANDIN="$<TARGET_FILE:attsim_test_standin>")
# The real processes: `attsim run` finds them next to itself in the build tree.
add_dependencies(run_command_tests attsim attsim_test_standin attsim-dynamics attsim-gyro
  attsim-star-tracker attsim-controller attsim-logger)
foreach(case
    StandInRunCompletesAndWritesTheRunDirectory
    SummaryGivesTheCpuTimeOfEveryProcess
    ControllerKilledWithSigkillIsRestartedWithTheNextInstance
    ProcessFailingUnderPolicyNeverFailsTheRun
    SigtermToTheLauncherStopsEveryProcessAndWritesTheSummary
    SigkillOfTheLauncherLeavesNoOrphan
    BadScenarioFailsNamingTheKeyBeforeStartingAnything
    DefaultScenarioLockstepRunCompletesWithSaneSummary
    SameLockstepRunTwiceGivesIdenticalTruthAndCommandPayloads)
  attsim_add_netns_test(NAME RunCommand.${case}
    COMMAND run_command_tests --gtest_filter=RunCommandTest.${case}
    TIMEOUT 120 LABELS tools)
endforeach()
# run.cpu_affinity's plan (owner: perf): no processes, no LCM traffic.
add_executable(cpu_layout_tests cpu_layout_test.cpp)
target_link_libraries(cpu_layout_tests PRIVATE attsim_cpu_layout GTest::gtest_main attsim_warnings)
target_include_directories(cpu_layout_tests PRIVATE ${PROJECT_SOURCE_DIR})  # tests/support
gtest_discover_tests(cpu_layout_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS tools)
# attsim montecarlo (owner: montecarlo): in-process campaigns, no LCM traffic.
add_executable(montecarlo_tests montecarlo_test.cpp)
target_link_libraries(montecarlo_tests PRIVATE attsim_montecarlo GTest::gtest_main attsim_warnings)
target_compile_definitions(montecarlo_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(montecarlo_tests attsim)
gtest_discover_tests(montecarlo_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 LABELS tools)
# Example scenarios (owner: launcher): every scenarios/*.yaml resolves; each example's physics,
# in-process (no LCM traffic).
add_executable(scenario_examples_tests scenario_examples_test.cpp)
target_link_libraries(scenario_examples_tests PRIVATE attsim_in_process attsim_dynamics_config
  attsim_dynamics_model attsim_scenario GTest::gtest_main attsim_warnings)
target_compile_definitions(scenario_examples_tests PRIVATE
  ATTSIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
gtest_discover_tests(scenario_examples_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS tools)
# attsim run with the real processes (owner: launcher): swap to attsim-simple-controller, realtime
# real-time factor, --isolated, bad scenario files. Each case in its own network namespace.
add_executable(run_modes_tests run_modes_test.cpp)
target_link_libraries(run_modes_tests
  PRIVATE attsim_node attsim_math attsim_lcmtypes nlohmann_json::nlohmann_json GTest::gtest
          PkgConfig::LCM attsim_warnings)
target_compile_definitions(run_modes_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(run_modes_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-simple-controller attsim-logger)
foreach(case
    SimpleControllerSwappedInBySetHoldsWithinTrackerSigmaAndMekfDoesBetter
    SimpleControllerNamedInTheScenarioRunsInRealtime
    RealtimeRunOfThirtySecondsKeepsTheRealTimeFactorWithinOnePercent
    IsolatedRunCompletesAndLeavesALogThatLogInfoReads
    BadScenarioFilesGiveOneClearErrorEach)
  attsim_add_netns_test(NAME RunModes.${case}
    COMMAND run_modes_tests --gtest_filter=RunModesTest.${case}
    TIMEOUT 120 LABELS tools)
endforeach()
# attsim run with several spacecraft, the report at the end, --spy (owner: multicraft).
add_executable(run_multicraft_tests run_multicraft_test.cpp)
target_link_libraries(run_multicraft_tests
  PRIVATE attsim_node nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM attsim_warnings)
target_compile_definitions(run_multicraft_tests PRIVATE
  ATTSIM_BINARY="$<TARGET_FILE:attsim>"
  ATTSIM_TWO_SPACECRAFT_SCENARIO="${PROJECT_SOURCE_DIR}/scenarios/two_spacecraft.yaml")
add_dependencies(run_multicraft_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-logger attsim_types_jar)
foreach(case
    TwoSpacecraftLockstepRunLogsBothAndEachMatchesItsSingleRun
    BadFleetEntriesFailNamingTheKeyBeforeStartingAnything
    ReportIsDrawnAtTheEndAndItsFailureIsOnlyAWarning
    SpyIsUpWhileTheRunRunsAndGoneAfter)
  attsim_add_netns_test(NAME RunMulticraft.${case}
    COMMAND run_multicraft_tests --gtest_filter=RunMulticraftTest.${case}
    TIMEOUT 120 LABELS tools)
endforeach()
# attsim cmd against a run started --isolated (issue 7 item 6): realtime, ~25 s.
attsim_add_netns_test(NAME RunCommand.LiveSlewCommandReachesAnIsolatedRunByItsRunDirectory
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/live_commands_test.sh $<TARGET_FILE:attsim>
  TIMEOUT 120 LABELS tools)
# attsim run --realtime-priority / --timer-slack-ns (owner: rt), run.cpu_affinity (owner: perf).
add_executable(run_realtime_priority_tests run_realtime_priority_test.cpp)
target_link_libraries(run_realtime_priority_tests PRIVATE GTest::gtest_main attsim_cpu_layout
  nlohmann_json::nlohmann_json attsim_warnings)
target_include_directories(run_realtime_priority_tests PRIVATE ${PROJECT_SOURCE_DIR})  # tests/support
target_compile_definitions(run_realtime_priority_tests PRIVATE
  ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(run_realtime_priority_tests attsim attsim-dynamics attsim-gyro
  attsim-star-tracker attsim-controller attsim-logger)
foreach(case
    RunRealtimePriority.RefusedForLockstepAndOutOfRangeBeforeAnythingStarts
    RunRealtimePriority.EveryThreadOfEveryProcessRunsAtSchedFifo
    RunCpuAffinity.AutoKeepsEachThreadOfTheChainOnOneCpuAndTheRestOffIt
    RunCpuAffinity.AChainCpuAnotherRunHoldsIsLeftToIt
    RunCpuAffinity.NoneLeavesEveryThreadOnEveryCpuOfTheLauncher)
  attsim_add_netns_test(NAME ${case}
    COMMAND run_realtime_priority_tests --gtest_filter=${case}
    TIMEOUT 60 LABELS tools)
endforeach()
