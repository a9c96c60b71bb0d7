# controller: estimator, guidance, control law and wheel allocation as models with no LCM in them
# (STYLE.md); the attsim-controller process that wires them to LCM comes separately.
add_library(attsim_controller_models STATIC
  mekf.cpp
  guidance.cpp
  control_law.cpp
  wheel_allocation.cpp)
target_include_directories(attsim_controller_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_controller_models PUBLIC attsim_math PRIVATE attsim_warnings)

# Scenario -> controller params and schedule, the per-control-instant logic (ControllerCore) and
# message <-> struct mapping, shared by attsim-controller and the in-process runner (no transport).
add_library(attsim_controller_config STATIC controller_config.cpp)
target_include_directories(attsim_controller_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_controller_config
  PUBLIC attsim_controller_models attsim_scenario attsim_message_checks PRIVATE attsim_warnings)

# The LCM side both controller processes share (protocol.md): CLI, node, subscriptions and the
# lockstep / realtime loop around a ControllerLogic.
add_library(attsim_controller_process STATIC controller_process.cpp)
target_include_directories(attsim_controller_process PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_controller_process
  PUBLIC attsim_controller_config attsim_node
  PRIVATE CLI11::CLI11 spdlog::spdlog attsim_warnings)

# The process (protocol.md).
add_executable(attsim-controller controller_main.cpp)
target_link_libraries(attsim-controller
  PRIVATE attsim_controller_process spdlog::spdlog attsim_warnings)

# The swap example (issue 7 item 3): rate damping + PD on the raw sensors, no filter; same
# channels, protocol and CLI as attsim-controller.
add_executable(attsim-simple-controller simple_controller_main.cpp)
target_link_libraries(attsim-simple-controller
  PRIVATE attsim_controller_process spdlog::spdlog attsim_warnings)
