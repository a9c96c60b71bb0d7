add_executable(core_tests quaternion_test.cpp random_test.cpp)
target_link_libraries(core_tests PRIVATE attsim_math GTest::gtest_main attsim_warnings)
gtest_discover_tests(core_tests)
