# controller: estimator, guidance, control law and wheel allocation as models with no LCM in them
# (STYLE.md); the attsim-controller process that wires them to LCM comes separately.
add_library(attsim_controller_models STATIC
  mekf.cpp
  guidance.cpp
  control_law.cpp
  wheel_allocation.cpp)
target_include_directories(attsim_controller_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_controller_models PUBLIC attsim_math PRIVATE attsim_warnings)
