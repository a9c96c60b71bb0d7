// The command-line options every attsim process takes (DESIGN.md §5), and spdlog set-up.
// Scenario loading is not done here: --scenario and --set are collected as strings and handed
// to the scenario loader (core/scenario.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace CLI {
class App;
}
namespace spdlog {
class logger;
}

namespace attsim {

struct NodeOptions {
  std::string lcm_url;             // --lcm-url; empty: $LCM_DEFAULT_URL, else LCM's default
  std::string prefix;              // --prefix, e.g. "SC1_", prepended to every channel name
  std::string log_level = "info";  // --log-level trace|debug|info|warn|error|critical|off
  std::string scenario_file;       // --scenario FILE; empty: the embedded default scenario
  std::vector<std::string> sets;   // --set key=value, repeatable, in command-line order
  std::string clock;               // --clock lockstep|realtime; empty: the scenario's run.clock
  std::string run_dir;             // --run-dir DIR; empty: none (write nothing)
  // --instance N: in --clock lockstep header.publisher_id must be deterministic (protocol.md), so
  // it is N (the launcher passes 1 + restarts, so a restart still has a larger id); a main puts it
  // in NodeConfig::publisher_id in lockstep. In realtime the start time stays the id.
  std::int64_t instance = 1;
};

// Adds --lcm-url, --prefix, --log-level, --scenario, --set, --clock, --run-dir to app, bound to
// options. Values are checked by CLI11 (bad --clock or --log-level: CLI11's usage error).
void addNodeOptions(CLI::App& app, NodeOptions& options);

// Routes spdlog's default logger to stderr, each line tagged with the process name, at level
// (one of the --log-level names; throws std::invalid_argument otherwise). Returns the logger.
std::shared_ptr<spdlog::logger> setupLogging(const std::string& process_name,
                                             const std::string& level = "info");

// The --log-level names, for help texts and validation.
const std::vector<std::string>& logLevelNames();

}  // namespace attsim
