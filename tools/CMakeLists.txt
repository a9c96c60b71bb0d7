# The `attsim` command. Each subcommand group is its own source file (tools/commands.hpp).
add_executable(attsim attsim_main.cpp run_command.cpp)
# spy/status (owner: view), report (owner: report), montecarlo (owner: montecarlo)
target_sources(attsim PRIVATE view_commands.cpp report_command.cpp montecarlo_command.cpp)
target_sources(attsim PRIVATE view_status.cpp)  # attsim status table (owner: view)
target_compile_definitions(attsim PRIVATE ATTSIM_TYPES_JAR_PATH="${ATTSIM_TYPES_JAR}"
  ATTSIM_LCM_JAR_PATH="${LCM_JAR}" ATTSIM_JCHART2D_JAR_PATH="${JCHART2D_JAR}")
target_include_directories(attsim PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(attsim PRIVATE ATTSIM_VERSION="${PROJECT_VERSION}")
target_link_libraries(attsim PRIVATE CLI11::CLI11 attsim_warnings)
# log info / export / replay (owner: logger): a library, so tests can drive the same commands.
add_library(attsim_log_commands STATIC log_commands.cpp log_replay.cpp)
target_include_directories(attsim_log_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_log_commands PUBLIC attsim_log CLI11::CLI11 PkgConfig::LCM
  PRIVATE attsim_node attsim_scenario attsim_warnings)
target_link_libraries(attsim PRIVATE attsim_log_commands)
# run / cmd: launcher, supervisor, isolation, summary (owner: launcher)
target_sources(attsim PRIVATE run_launcher.cpp run_summary.cpp run_isolation.cpp supervisor.cpp)
# run.cpu_affinity: where each process may run (owner: perf); a library for its unit tests.
add_library(attsim_cpu_layout STATIC cpu_layout.cpp)
target_include_directories(attsim_cpu_layout PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_cpu_layout PRIVATE attsim_warnings)
target_link_libraries(attsim PRIVATE attsim_cpu_layout)
target_link_libraries(attsim PRIVATE attsim_node attsim_scenario attsim_math
  nlohmann_json::nlohmann_json PkgConfig::LCM)
add_subdirectory(in_process)  # attsim_in_process: the in-process runner library
target_link_libraries(attsim PRIVATE attsim_in_process_command)  # run --in-process (owner: perf)
# attsim montecarlo (owner: montecarlo): campaign library over the in-process runner, so tests
# can drive campaigns without the CLI.
add_library(attsim_montecarlo STATIC montecarlo.cpp)
target_include_directories(attsim_montecarlo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_montecarlo PUBLIC attsim_in_process attsim_scenario attsim_math
  Threads::Threads PRIVATE attsim_warnings)
target_link_libraries(attsim PRIVATE attsim_montecarlo)
# attsim report (owner: report): a library, so tests build reports without the command line.
add_library(attsim_report STATIC report_builder.cpp)
target_include_directories(attsim_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(attsim_report PUBLIC attsim_math attsim_allan
  PRIVATE attsim_log attsim_scenario nlohmann_json::nlohmann_json attsim_warnings)
target_link_libraries(attsim PRIVATE attsim_report)
