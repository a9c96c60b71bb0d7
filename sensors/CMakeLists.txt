# sensors: gyro and star tracker models (no LCM; see README.md). The LCM adapters and mains
# (attsim-gyro, attsim-star-tracker) wrap these.
add_library(attsim_sensor_models STATIC gyro_model.cpp star_tracker_model.cpp)
target_include_directories(attsim_sensor_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_sensor_models PUBLIC attsim_math PRIVATE attsim_warnings)

# Scenario keys -> model parameters (no LCM), shared by the sensor processes and the in-process runner.
add_library(attsim_sensor_config STATIC sensor_scenario.cpp)
target_include_directories(attsim_sensor_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_sensor_config PUBLIC attsim_sensor_models attsim_scenario
                                           PRIVATE attsim_warnings)

# Model samples <-> gyro_t / star_tracker_t, truth checks, and the sampling schedule of the
# sensor processes (generated types only, no LCM transport; reusable by the in-process runner).
add_library(attsim_sensor_messages STATIC sensor_messages.cpp)
target_include_directories(attsim_sensor_messages PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_sensor_messages PUBLIC attsim_sensor_models attsim_lcmtypes
                                             attsim_message_checks PRIVATE attsim_warnings)

# The truth subscription and clock-mode loop both sensor processes run (LCM).
add_library(attsim_sensor_process STATIC sensor_process.cpp)
target_include_directories(attsim_sensor_process PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_sensor_process PUBLIC attsim_node attsim_lcmtypes
                                            PRIVATE attsim_sensor_messages attsim_warnings)

# The processes: thin LCM adapters (protocol.md) around the samplers above.
add_executable(attsim-gyro gyro_main.cpp)
target_link_libraries(attsim-gyro PRIVATE attsim_sensor_messages attsim_sensor_config
                                          attsim_sensor_process attsim_node attsim_warnings)
add_executable(attsim-star-tracker star_tracker_main.cpp)
target_link_libraries(attsim-star-tracker PRIVATE attsim_sensor_messages attsim_sensor_config
                                                  attsim_sensor_process attsim_node attsim_warnings)
