# Multi-process tests of attsim-gyro and attsim-star-tracker (owner: sensor processes), included
# from tests/integration/CMakeLists.txt. Each gtest case runs in its own private network namespace.
add_executable(sensors_process_tests ${CMAKE_CURRENT_LIST_DIR}/sensors_process_test.cpp)
target_link_libraries(sensors_process_tests
  PRIVATE attsim_node attsim_message_checks attsim_allan attsim_sensor_config GTest::gtest attsim_warnings)
target_compile_definitions(sensors_process_tests PRIVATE
  ATTSIM_GYRO_PROGRAM="$<TARGET_FILE:attsim-gyro>"
  ATTSIM_STAR_TRACKER_PROGRAM="$<TARGET_FILE:attsim-star-tracker>")
add_dependencies(sensors_process_tests attsim-gyro attsim-star-tracker)
foreach(case
    GyroProcess.AllanDeviationOfTwoHoursOfZeroRateGyroMessagesGivesArw
    StarTrackerProcess.LatencyIsExactAndEveryScheduledSampleIsPublishedThroughExclusionAndDropouts
    SensorProcesses.SameSeedGivesIdenticalPayloadsAndAnotherSeedDiffers
    SensorProcesses.NanAndMalformedTruthAreCountedAndSurvived
    SensorProcesses.RealtimeStaleTruthGivesInvalidSamplesAtTheSensorRate)
  attsim_add_netns_test(NAME SensorsProcess.${case}
    COMMAND sensors_process_tests --gtest_filter=${case}
    TIMEOUT 120 LABELS integration)
endforeach()
