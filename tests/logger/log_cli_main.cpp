// attsim_log_cli: the `attsim` log subcommands alone (tools/log_commands.cpp, the same code the
// attsim command links), so the logger's process tests do not depend on the rest of `attsim`.
#include "tools/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"attsim log commands (test driver)"};
  app.require_subcommand(1);
  int exit_code = 0;
  attsim::tools::addLogCommands(app, &exit_code);
  CLI11_PARSE(app, argc, argv);
  return exit_code;
}
