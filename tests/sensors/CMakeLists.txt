add_executable(sensors_tests allan_test.cpp gyro_model_test.cpp star_tracker_model_test.cpp
                             status_constants_test.cpp sensor_scenario_test.cpp)
target_link_libraries(sensors_tests PRIVATE attsim_sensor_models attsim_sensor_config attsim_allan
                                            attsim_lcmtypes GTest::gtest_main attsim_warnings)
target_compile_definitions(sensors_tests PRIVATE ATTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sensors_tests)

# The sensor processes' sampling schedule and message mapping (sensors/sensor_messages), no LCM.
add_executable(sensor_process_schedule_tests sensor_process_schedule_test.cpp)
target_link_libraries(sensor_process_schedule_tests PRIVATE attsim_sensor_messages attsim_sensor_config
                                                            GTest::gtest_main attsim_warnings)
gtest_discover_tests(sensor_process_schedule_tests)
