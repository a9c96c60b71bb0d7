# attsim spy / status (owner: view).
add_executable(view_status_tests view_status_test.cpp ${PROJECT_SOURCE_DIR}/tools/view_status.cpp)
target_include_directories(view_status_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(view_status_tests PRIVATE attsim_lcmtypes GTest::gtest_main attsim_warnings)
gtest_discover_tests(view_status_tests)

# attsim status against real attsim-gyro / attsim-star-tracker processes (netns).
attsim_add_netns_test(NAME ViewStatus.ListsRealProcessesAndMarksAKilledOneStale
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/status_processes_test.sh
          $<TARGET_FILE:attsim> $<TARGET_FILE:attsim-gyro> $<TARGET_FILE:attsim-star-tracker>
  TIMEOUT 60 LABELS tools view)

# attsim spy under Xvfb against a realtime run of the real processes, plus a Java decode check
# with lcm-spy's type database. Needs Xvfb, xwd and ImageMagick (scripts/setup installs them).
set(view_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
add_custom_command(
  OUTPUT ${view_java_dir}/ChannelDecodeCheck.class
  COMMAND ${CMAKE_COMMAND} -E make_directory ${view_java_dir}
  COMMAND ${Java_JAVAC_EXECUTABLE} -Xlint:all -Werror --release 11
          -cp ${LCM_JAR}:${JCHART2D_JAR} -d ${view_java_dir}
          ${CMAKE_CURRENT_SOURCE_DIR}/ChannelDecodeCheck.java
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ChannelDecodeCheck.java
  COMMENT "javac: ChannelDecodeCheck"
  VERBATIM)
add_custom_target(view_java_checks ALL DEPENDS ${view_java_dir}/ChannelDecodeCheck.class)
attsim_add_netns_test(NAME ViewSpy.LcmSpyStaysUpAndEveryChannelOfARunDecodes
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/spy_processes_test.sh $<TARGET_FILE:attsim>
          $<TARGET_FILE_DIR:attsim-dynamics> $<TARGET_FILE_DIR:attsim-gyro>
          $<TARGET_FILE_DIR:attsim-controller> $<TARGET_FILE_DIR:attsim-logger>
          -- ${Java_JAVA_EXECUTABLE}
          ${LCM_JAR}:${JCHART2D_JAR}:${ATTSIM_TYPES_JAR}:${view_java_dir}
  TIMEOUT 120 LABELS tools view)
