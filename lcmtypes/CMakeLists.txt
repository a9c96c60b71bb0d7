# Message contract (DESIGN.md §3). Generates C++ headers (target attsim_lcmtypes) and a Java jar
# of the same types for lcm-spy (target attsim_types_jar -> ${ATTSIM_TYPES_JAR}).
file(GLOB ATTSIM_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)

set(cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(java_src_dir ${CMAKE_CURRENT_BINARY_DIR}/java_src)
set(java_cls_dir ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
set(ATTSIM_TYPES_JAR ${CMAKE_BINARY_DIR}/attsim_types.jar CACHE INTERNAL "Java jar of attsim LCM types")

set(cpp_headers "")
set(java_sources "")
foreach(lcm_file ${ATTSIM_LCM_FILES})
  get_filename_component(type_name ${lcm_file} NAME_WE)
  list(APPEND cpp_headers ${cpp_dir}/attsim/${type_name}.hpp)
  list(APPEND java_sources ${java_src_dir}/attsim/${type_name}.java)
endforeach()

add_custom_command(
  OUTPUT ${cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${cpp_dir}
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${cpp_dir} ${ATTSIM_LCM_FILES}
  DEPENDS ${ATTSIM_LCM_FILES}
  COMMENT "lcm-gen --cpp: attsim message types"
  VERBATIM)
add_custom_target(attsim_lcmtypes_gen DEPENDS ${cpp_headers})

add_library(attsim_lcmtypes INTERFACE)
add_dependencies(attsim_lcmtypes attsim_lcmtypes_gen)
target_include_directories(attsim_lcmtypes SYSTEM INTERFACE ${cpp_dir})
target_link_libraries(attsim_lcmtypes INTERFACE PkgConfig::LCM)
# LCM 1.3.1's lcm_coretypes.h decodes doubles through an int64_t* (a strict-aliasing violation):
# GCC 12 at -O3 then returned zeros for decoded double arrays. Every user of the types gets the flag.
target_compile_options(attsim_lcmtypes INTERFACE -fno-strict-aliasing)

add_custom_command(
  OUTPUT ${ATTSIM_TYPES_JAR}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${java_src_dir} ${java_cls_dir}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${java_src_dir} ${java_cls_dir}
  COMMAND ${LCM_GEN} -j --jpath ${java_src_dir} ${ATTSIM_LCM_FILES}
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 11 -target 11 -cp ${LCM_JAR} -d ${java_cls_dir} ${java_sources}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${ATTSIM_TYPES_JAR} -C ${java_cls_dir} .
  DEPENDS ${ATTSIM_LCM_FILES}
  COMMENT "lcm-gen -j + javac + jar: ${ATTSIM_TYPES_JAR}"
  VERBATIM)
add_custom_target(attsim_types_jar ALL DEPENDS ${ATTSIM_TYPES_JAR})
