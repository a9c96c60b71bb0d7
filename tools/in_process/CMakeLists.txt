# In-process runner: every model in one loop, no LCM (Monte Carlo engine, speed reference).
add_library(attsim_in_process STATIC in_process_runner.cpp)
target_include_directories(attsim_in_process PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_in_process
  PUBLIC attsim_scenario attsim_math
  PRIVATE attsim_controller_config attsim_dynamics_config attsim_sensor_messages attsim_sensor_config
          attsim_warnings)
# `attsim run --in-process` (owner: perf): scenario resolution, printout, summary.json/control.csv.
add_library(attsim_in_process_command STATIC in_process_command.cpp)
target_include_directories(attsim_in_process_command PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_in_process_command
  PUBLIC attsim_in_process PRIVATE nlohmann_json::nlohmann_json attsim_warnings)
