// attsim: the command users type (DESIGN.md §5).
#include <iostream>

#include "tools/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "attsim - multi-process spacecraft attitude simulation over LCM.\n"
      "Run `attsim <command> --help` for the options of one command."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(ATTSIM_VERSION));
  int exit_code = 0;
  attsim::tools::addRunCommands(app, &exit_code);
  attsim::tools::addLogCommands(app, &exit_code);
  attsim::tools::addViewCommands(app, &exit_code);
  attsim::tools::addReportCommands(app, &exit_code);
  attsim::tools::addMonteCarloCommands(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
