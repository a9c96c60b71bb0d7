# Fault suite (issue 10): every case an automated test in the namespace harness, label `faults`.
# Two engineers add cases here: faults-a (process death, lossy bus, across hosts) and faults-b
# (hostile input, fuzzing, disk full, soak). Append your own block below; keep each test < 60 s.

# ---- faults-a: process death, lossy bus, across hosts
# Process death: SIGKILL of each process of a real `attsim run`, lockstep and realtime.
add_executable(fault_process_death_tests process_death_test.cpp)
target_link_libraries(fault_process_death_tests PRIVATE attsim_log attsim_node attsim_lcmtypes
  nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM Threads::Threads attsim_warnings)
target_compile_definitions(fault_process_death_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(fault_process_death_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-logger)
foreach(case
    LockstepDynamicsKilledResumesFromCheckpointWithIdenticalTruth
    RealtimeDynamicsKilledResumesFromTheCheckpointState
    RealtimeControllerKilledInHoldRegainsControlWithoutTransient
    RealtimeGyroKilledRejoins
    RealtimeStarTrackerKilledRejoins
    RealtimeLoggerKilledStartsANewSegmentAndLogInfoReportsTheGap)
  attsim_add_netns_test(NAME Faults.ProcessDeath.${case}
    COMMAND fault_process_death_tests --gtest_filter=ProcessDeath.${case}
    TIMEOUT 90 LABELS faults)
endforeach()
