# core: math, random numbers, time, config and LCM node plumbing shared by every process.
# attsim_math has no LCM in it (models link it); attsim_node is the LCM side.
add_library(attsim_math STATIC quaternion.cpp random.cpp)
target_include_directories(attsim_math PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_math PUBLIC Eigen3::Eigen PRIVATE attsim_warnings)

# Checks on attsim LCM messages before publishing and after decoding (no LCM transport; generated
# types only). Owner: lcmtypes.
add_library(attsim_message_checks STATIC message_checks.cpp)
target_include_directories(attsim_message_checks PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_message_checks PUBLIC attsim_lcmtypes PRIVATE attsim_warnings)
