#include "tools/commands.hpp"

namespace attsim::tools {

void addRunCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace attsim::tools
