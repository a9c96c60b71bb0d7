#include "tools/commands.hpp"

namespace attsim::tools {

void addViewCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace attsim::tools
