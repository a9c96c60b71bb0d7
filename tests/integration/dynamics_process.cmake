# attsim-dynamics as a real process (owner: dynproc). One CTest test per case, each in a fresh
# private network namespace (the loss case installs nft rules in it).
add_executable(dynamics_process_tests dynamics_process_test.cpp)
target_link_libraries(dynamics_process_tests PRIVATE attsim_node GTest::gtest attsim_warnings)
target_compile_definitions(dynamics_process_tests PRIVATE
  ATTSIM_DYNAMICS="$<TARGET_FILE:attsim-dynamics>"
  ATTSIM_COMMAND_RESPONDER="$<TARGET_FILE:attsim-test-command-responder>")
add_dependencies(dynamics_process_tests attsim-dynamics attsim-test-command-responder)
foreach(case
    ConventionCaseMatchesExactQuaternionThroughTheProcess
    CommandIsAppliedFromItsValidFromInstant
    LockstepTruthIsByteIdenticalAcrossTwoRuns
    LockstepUnderFivePercentLossIsByteIdenticalAndCompletes
    RealtimePacesTruthAndWatchdogZeroesTorqueWhenCommandsStop
    BadCommandsAreRejectedCountedAndTheLastValidCommandStays
    LockstepRejectedCommandsDoNotStallAndTheLastValidOneStays
    LockstepStallIsReportedAndSigtermStopsCleanly
    ResumeContinuesFromTheCheckpointNotFromZero
    SimControlPausesStepsResumesAndStops
    LockstepStaysWithinTheLoggerWindowOnceLogProgressIsSeen)
  attsim_add_netns_test(NAME DynamicsProcess.${case}
    COMMAND dynamics_process_tests --gtest_filter=DynamicsProcess.${case}
    TIMEOUT 90 LABELS integration)
endforeach()
