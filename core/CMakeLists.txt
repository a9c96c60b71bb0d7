# core: math, random numbers, time, config and LCM node plumbing shared by every process.
# attsim_math has no LCM in it (models link it); attsim_node is the LCM side.
add_library(attsim_math STATIC quaternion.cpp random.cpp)
target_include_directories(attsim_math PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_math PUBLIC Eigen3::Eigen PRIVATE attsim_warnings)
