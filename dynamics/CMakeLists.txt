# dynamics: rigid body + reaction wheels + disturbance torques (model library, no LCM).
# The LCM process attsim-dynamics comes later as a thin adapter around attsim_dynamics_model.
add_library(attsim_dynamics_model STATIC rigid_body_model.cpp circular_orbit.cpp)
target_link_libraries(attsim_dynamics_model PUBLIC attsim_math PRIVATE attsim_warnings)
