# Fault suite (issue 10): every case an automated test in the namespace harness, label `faults`.
# Two engineers add cases here: faults-a (process death, lossy bus, across hosts) and faults-b
# (hostile input, fuzzing, disk full, soak). Append your own block below; keep each test < 60 s.

# ---- faults-a: process death, lossy bus, across hosts

# ---- faults-b: hostile input, fuzzing, disk full, soak
# LcmNode against hostile datagrams (memq, no network).
add_executable(faults_node_gate_tests node_gate_test.cpp)
target_link_libraries(faults_node_gate_tests PRIVATE attsim_node GTest::gtest_main attsim_warnings)
gtest_discover_tests(faults_node_gate_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60 LABELS faults)
# Hostile input: a flooder on every channel during a realtime `attsim run` of every process.
add_executable(attsim-test-hostile-flooder hostile_flooder_main.cpp)
target_link_libraries(attsim-test-hostile-flooder
  PRIVATE attsim_node attsim_message_checks attsim_math CLI11::CLI11 PkgConfig::LCM attsim_warnings)
attsim_add_netns_test(NAME Faults.HostileInputIsCountedAndNeverApplied
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hostile_input_test.sh $<TARGET_FILE:attsim>
          $<TARGET_FILE:attsim-test-hostile-flooder>
  TIMEOUT 120 LABELS faults)
# The same flooder during a LOCKSTEP run: counted, and the truth byte-identical to an unflooded run.
attsim_add_netns_test(NAME Faults.HostileInputInLockstepLeavesTheTruthByteIdentical
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hostile_lockstep_test.sh $<TARGET_FILE:attsim>
          $<TARGET_FILE:attsim-test-hostile-flooder>
  TIMEOUT 120 LABELS faults)
# A far-future ATT_TRUTH from the followed publisher: the real sensors reject it and go on.
add_executable(faults_hostile_far_future_tests hostile_far_future_test.cpp)
target_link_libraries(faults_hostile_far_future_tests
  PRIVATE attsim_node GTest::gtest_main PkgConfig::LCM attsim_warnings)
target_compile_definitions(faults_hostile_far_future_tests PRIVATE
  ATTSIM_GYRO_PROGRAM="$<TARGET_FILE:attsim-gyro>"
  ATTSIM_STAR_TRACKER_PROGRAM="$<TARGET_FILE:attsim-star-tracker>")
add_dependencies(faults_hostile_far_future_tests attsim-gyro attsim-star-tracker)
foreach(case Gyro_lockstep Gyro_realtime StarTracker_lockstep StarTracker_realtime)
  attsim_add_netns_test(NAME Faults.FarFutureTruth.${case}
    COMMAND faults_hostile_far_future_tests
            --gtest_filter=Sensors/FarFutureTruth.IsRejectedAndCountedAndTheSensorGoesOnWithTheRealTruth/${case}
    TIMEOUT 60 LABELS faults)
endforeach()
# Disk full while logging: the logger on a small tmpfs in the test's own mount namespace. The
# tests drive `attsim run`, which finds the processes next to itself in the build tree.
foreach(clock lockstep realtime)
  attsim_add_netns_test(NAME Faults.DiskFullLoggerSaysSoAndRunGoesOn_${clock}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/disk_full_test.sh $<TARGET_FILE:attsim> ${clock}
    TIMEOUT 120 LABELS faults)
endforeach()
# Soak, labelled `soak` (excluded by scripts/test: -LE soak; each takes minutes to an hour):
# 1 h of simulated time at the default rates, and 24 h with truth and gyro at 20 Hz and the
# controller at 5 Hz (~47 min wall on the loaded 2-core development machine).
attsim_add_netns_test(NAME Faults.SoakOneHourLockstep
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh $<TARGET_FILE:attsim> 3600
  TIMEOUT 1200 LABELS faults soak)
attsim_add_netns_test(NAME Faults.Soak24HoursLockstep
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh $<TARGET_FILE:attsim> 86400 -
          --set run.truth_rate_hz=20 --set sensors.gyro.rate_hz=20 --set controller.rate_hz=5
  TIMEOUT 14400 LABELS faults soak)

# libFuzzer targets (fuzz/): a clang project of their own, built here as an ExternalProject into
# <build>/fuzz (the main build is GCC); each runs for a bounded time in the suite.
find_program(ATTSIM_CLANGXX NAMES clang++ clang++-14)
if(ATTSIM_CLANGXX)
  include(ExternalProject)
  ExternalProject_Add(attsim_fuzzers
    SOURCE_DIR ${PROJECT_SOURCE_DIR}/fuzz
    BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${ATTSIM_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
               -DATTSIM_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DATTSIM_MAIN_BINARY_DIR=${CMAKE_BINARY_DIR}
    BUILD_ALWAYS ON
    INSTALL_COMMAND ""
    DEPENDS attsim_lcmtypes_gen attsim_scenario)
  foreach(fuzzer fuzz_decode fuzz_handlers fuzz_scenario)
    add_test(NAME Fuzz.${fuzzer}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_run_test.sh ${CMAKE_BINARY_DIR}/fuzz/${fuzzer} 10
              ${CMAKE_BINARY_DIR}/fuzz/artifacts/${fuzzer})
    set_tests_properties(Fuzz.${fuzzer} PROPERTIES TIMEOUT 120 LABELS "faults;fuzz")
  endforeach()
else()
  message(STATUS "clang++ not found: the libFuzzer targets (fuzz/) are not built or tested")
endif()

# ---- faults-a (continued)
# Process death: SIGKILL of each process of a real `attsim run`, lockstep and realtime.
add_executable(fault_process_death_tests process_death_test.cpp)
target_link_libraries(fault_process_death_tests PRIVATE attsim_log attsim_node attsim_lcmtypes
  nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM Threads::Threads attsim_warnings)
target_compile_definitions(fault_process_death_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(fault_process_death_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-simple-controller attsim-logger)
foreach(case
    LockstepDynamicsKilledResumesFromCheckpointWithIdenticalTruth
    LockstepGyroKilledMidSlewRejoinsAndTheSlewCompletes
    LockstepStarTrackerKilledMidSlewRejoinsAndTheSlewCompletes
    LockstepControllerKilledMidSlewTheSlewCompletesAndSettles
    LockstepSimpleControllerKilledMidSlewTheSlewCompletesAndSettles
    LockstepLoggerKilledStartsANewSegmentAndLogInfoReportsTheGap
    RealtimeDynamicsKilledResumesFromTheCheckpointState
    RealtimeControllerKilledInHoldRegainsControlWithoutTransient
    RealtimeGyroKilledRejoins
    RealtimeStarTrackerKilledRejoins
    RealtimeLoggerKilledStartsANewSegmentAndLogInfoReportsTheGap)
  attsim_add_netns_test(NAME Faults.ProcessDeath.${case}
    COMMAND fault_process_death_tests --gtest_filter=ProcessDeath.${case}
    TIMEOUT 90 LABELS faults)
endforeach()
# Lossy bus: nft loss in the namespace, duplicates and reordering from a re-sender in the test.
add_executable(fault_lossy_bus_tests lossy_bus_test.cpp)
target_link_libraries(fault_lossy_bus_tests PRIVATE attsim_log attsim_node attsim_math
  attsim_lcmtypes nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM Threads::Threads
  attsim_warnings)
target_compile_definitions(fault_lossy_bus_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(fault_lossy_bus_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-logger)
foreach(case
    LockstepTruthUnderFivePercentLossIsByteIdentical
    LockstepTruthUnderTwentyPercentLossIsByteIdentical
    RealtimeHoldUnderLossDuplicationAndReorderingStaysWithinTwiceLossFree
    RealtimeBusDownForTwoSecondsTheRunSummaryNamesTheOutage)
  attsim_add_netns_test(NAME Faults.LossyBus.${case}
    COMMAND fault_lossy_bus_tests --gtest_filter=LossyBus.${case}
    TIMEOUT 120 LABELS faults)
endforeach()
# Across hosts: two namespaces joined by a veth pair, processes started directly.
add_executable(fault_across_hosts_tests across_hosts_test.cpp)
target_link_libraries(fault_across_hosts_tests PRIVATE attsim_log attsim_node attsim_lcmtypes
  nlohmann_json::nlohmann_json GTest::gtest PkgConfig::LCM Threads::Threads attsim_warnings)
target_compile_definitions(fault_across_hosts_tests PRIVATE ATTSIM_BIN_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(fault_across_hosts_tests attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-logger)
foreach(case
    LockstepRunOnTwoHostsGivesTheSingleHostTruth
    RealtimeLinkDownForTwoSecondsControllerCoastsAndRecovers)
  attsim_add_netns_test(NAME Faults.AcrossHosts.${case}
    COMMAND fault_across_hosts_tests --gtest_filter=AcrossHosts.${case}
    TIMEOUT 90 LABELS faults)
endforeach()
