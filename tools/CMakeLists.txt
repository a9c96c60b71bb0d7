# The `attsim` command. Each subcommand group is its own source file (tools/commands.hpp).
add_executable(attsim attsim_main.cpp run_command.cpp log_commands.cpp)
target_include_directories(attsim PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(attsim PRIVATE ATTSIM_VERSION="${PROJECT_VERSION}")
target_link_libraries(attsim PRIVATE CLI11::CLI11 attsim_warnings)
