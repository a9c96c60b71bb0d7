# attsim report (owner: report).
add_executable(report_tests report_test.cpp)
target_link_libraries(report_tests PRIVATE attsim_report attsim_log attsim_scenario attsim_node
  GTest::gtest_main attsim_warnings)
target_compile_definitions(report_tests PRIVATE ATTSIM_BINARY="$<TARGET_FILE:attsim>")
add_dependencies(report_tests attsim attsim-dynamics attsim-gyro attsim-star-tracker
  attsim-controller attsim-logger)
# No LCM traffic: a log written by the test itself.
add_test(NAME Report.MissingChannels COMMAND report_tests --gtest_filter=ReportMissingChannels.*)
set_tests_properties(Report.MissingChannels PROPERTIES TIMEOUT 60 LABELS tools)
# A real 20 s run of every process, in a private network namespace.
attsim_add_netns_test(NAME Report.FromRealRun
  COMMAND report_tests --gtest_filter=ReportFromRun.*
  TIMEOUT 300 LABELS tools)
