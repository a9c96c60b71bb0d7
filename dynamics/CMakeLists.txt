# dynamics: rigid body + reaction wheels + disturbance torques (model library, no LCM).
# The LCM process attsim-dynamics comes later as a thin adapter around attsim_dynamics_model.
add_library(attsim_dynamics_model STATIC rigid_body_model.cpp circular_orbit.cpp)
target_link_libraries(attsim_dynamics_model PUBLIC attsim_math PRIVATE attsim_warnings)

# Scenario -> params, truth -> attitude_truth_t, actuator_command_t -> model input, checkpoints
# (no LCM transport; shared by attsim-dynamics and the in-process runner). Owner: dynproc.
add_library(attsim_dynamics_config STATIC dynamics_config.cpp)
target_link_libraries(attsim_dynamics_config
  PUBLIC attsim_dynamics_model attsim_scenario attsim_lcmtypes PRIVATE attsim_warnings)

# The process (notes/protocol.md). Owner: dynproc.
add_executable(attsim-dynamics dynamics_main.cpp)
target_link_libraries(attsim-dynamics
  PRIVATE attsim_dynamics_config attsim_node attsim_message_checks attsim_warnings)
