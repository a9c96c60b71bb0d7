#include "tools/commands.hpp"

namespace attsim::tools {

void addReportCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace attsim::tools
