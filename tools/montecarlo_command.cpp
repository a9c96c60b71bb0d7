#include "tools/commands.hpp"

namespace attsim::tools {

void addMonteCarloCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace attsim::tools
