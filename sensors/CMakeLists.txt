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
