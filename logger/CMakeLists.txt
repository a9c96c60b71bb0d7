# logger: attsim-logger and the event-log library behind `attsim log info|export|replay`
# (see README.md). attsim_log has no LCM transport: only lcm::LogFile and the generated types.
add_library(attsim_log STATIC log_event_format.cpp sequence_tracker.cpp log_file.cpp
  message_flattening.cpp log_tools.cpp)
target_include_directories(attsim_log PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_log
  PUBLIC attsim_lcmtypes attsim_message_checks
  PRIVATE nlohmann_json::nlohmann_json attsim_warnings)

add_executable(attsim-logger logger_main.cpp)
target_compile_definitions(attsim-logger PRIVATE ATTSIM_VERSION="${PROJECT_VERSION}")
target_link_libraries(attsim-logger PRIVATE attsim_log attsim_node attsim_scenario attsim_warnings)
