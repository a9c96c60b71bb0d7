# Tests of logger/ and the log tools (owner: logger).
add_executable(logger_unit_tests log_event_format_test.cpp sequence_tracker_test.cpp
  log_file_test.cpp log_tools_test.cpp)
target_link_libraries(logger_unit_tests PRIVATE attsim_log attsim_math GTest::gtest_main
  attsim_warnings)
gtest_discover_tests(logger_unit_tests)

# Process tests: attsim-logger, lcm-logger, lcm-logplayer and the log commands as real
# processes over udpm, each case in its own private network namespace.
add_executable(attsim_log_cli log_cli_main.cpp)
target_link_libraries(attsim_log_cli PRIVATE attsim_log_commands attsim_warnings)
add_executable(attsim_log_test_publisher log_test_publisher_main.cpp)
target_link_libraries(attsim_log_test_publisher PRIVATE attsim_node attsim_warnings)
foreach(case
    ScenarioEventAndZeroGapsInLockstepUnderFivePercentLoss
    RealtimeCountsGapsUnderLossAndAgreesWithLogInfo
    HeartbeatSeqGapsCountTheGapsOfALossyStream
    KillNineLeavesEverythingUpToTheLastFlushReadable
    SplitPartsStayUnderTheLimitAndReadBackWhole
    LcmLoggerAndLcmLogplayerInteroperate
    ReplayFastRepublishesEveryLoggedPayloadUnchanged)
  attsim_add_netns_test(NAME LoggerProcess.${case}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/logger_process_test.sh ${case}
      $<TARGET_FILE:attsim-logger> $<TARGET_FILE:attsim_log_cli>
      $<TARGET_FILE:attsim_log_test_publisher>
    TIMEOUT 60 LABELS integration logger)
endforeach()
# The same guarantee with the real simulation processes (full-speed lockstep, datagram loss).
if(TARGET attsim-dynamics AND TARGET attsim-gyro AND TARGET attsim-star-tracker)
  foreach(case
      FullSpeedLockstepRunOfDynamicsAndSensorsHasZeroGaps
      FullSpeedLockstepZeroGapsWhenTheLoggerIsLateToReport)
    attsim_add_netns_test(NAME LoggerProcess.${case}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/logger_process_test.sh ${case}
        $<TARGET_FILE:attsim-logger> $<TARGET_FILE:attsim_log_cli>
        $<TARGET_FILE:attsim_log_test_publisher> $<TARGET_FILE:attsim-dynamics>
        $<TARGET_FILE:attsim-gyro> $<TARGET_FILE:attsim-star-tracker>
      TIMEOUT 90 LABELS integration logger)
  endforeach()
endif()
# attsim replay --verify against a real lockstep recording of the five processes.
if(TARGET attsim-dynamics AND TARGET attsim-gyro AND TARGET attsim-star-tracker
   AND TARGET attsim-controller)
  foreach(case
      LockstepRecordingReproducesIdenticallyForEveryComponent
      ChangedControllerGainReportsTheFirstDivergence)
    attsim_add_netns_test(NAME ReplayVerify.${case}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay_verify_test.sh ${case}
        $<TARGET_FILE:attsim_log_cli> $<TARGET_FILE:attsim-logger>
        $<TARGET_FILE:attsim-dynamics> $<TARGET_FILE:attsim-gyro>
        $<TARGET_FILE:attsim-star-tracker> $<TARGET_FILE:attsim-controller>
      TIMEOUT 120 LABELS integration logger)
  endforeach()
endif()
