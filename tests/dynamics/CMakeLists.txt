add_executable(dynamics_tests rigid_body_model_test.cpp circular_orbit_test.cpp)
target_link_libraries(dynamics_tests PRIVATE attsim_dynamics_model GTest::gtest_main attsim_warnings)
gtest_discover_tests(dynamics_tests)
include(${CMAKE_CURRENT_SOURCE_DIR}/dynamics_process.cmake)  # attsim-dynamics adapter tests, command responder (dynproc)
