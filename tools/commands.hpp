// Subcommands of the `attsim` command. Each group lives in its own file and registers its
// subcommands on the shared CLI::App; the callback stores the subcommand's exit status.
#pragma once

#include <CLI/CLI.hpp>

namespace attsim::tools {

// run, cmd (tools/run_command.cpp)
void addRunCommands(CLI::App& app, int* exit_code);
// log info, export, replay (tools/log_commands.cpp)
void addLogCommands(CLI::App& app, int* exit_code);
// spy, status (tools/view_commands.cpp)
void addViewCommands(CLI::App& app, int* exit_code);
// report (tools/report_command.cpp)
void addReportCommands(CLI::App& app, int* exit_code);
// montecarlo, montecarlo merge (tools/montecarlo_command.cpp)
void addMonteCarloCommands(CLI::App& app, int* exit_code);

}  // namespace attsim::tools
