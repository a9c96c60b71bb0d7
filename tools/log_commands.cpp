#include "tools/commands.hpp"

namespace attsim::tools {

void addLogCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace attsim::tools
