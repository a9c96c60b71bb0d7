#include "core/cli.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <stdexcept>

namespace attsim {

const std::vector<std::string>& logLevelNames() {
  static const std::vector<std::string> names{"trace", "debug",    "info", "warn",
                                              "error", "critical", "off"};
  return names;
}

void addNodeOptions(CLI::App& app, NodeOptions& options) {
  app.add_option("--lcm-url", options.lcm_url,
                 "LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)");
  app.add_option("--prefix", options.prefix,
                 "prefix for every channel name, e.g. SC1_ (several simulations on one bus)");
  app.add_option("--log-level", options.log_level, "log level")
      ->check(CLI::IsMember(logLevelNames()))
      ->capture_default_str();
  app.add_option("--scenario", options.scenario_file, "scenario YAML file")
      ->check(CLI::ExistingFile);
  app.add_option("--set", options.sets, "override a scenario key: key=value (repeatable)")
      ->allow_extra_args(false)
      ->check(
          [](const std::string& value) {
            const auto eq = value.find('=');
            return eq == std::string::npos || eq == 0
                       ? std::string("expected key=value, got '") + value + "'"
                       : std::string();
          },
          "key=value");
  app.add_option("--clock", options.clock, "clock mode (default: the scenario's run.clock)")
      ->check(CLI::IsMember({"lockstep", "realtime"}));
  app.add_option("--run-dir", options.run_dir, "run directory to write into");
  app.add_option("--instance", options.instance,
                 "instance number: header.publisher_id in lockstep (1 + restarts)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

std::shared_ptr<spdlog::logger> setupLogging(const std::string& process_name,
                                             const std::string& level) {
  const auto& names = logLevelNames();
  if (std::find(names.begin(), names.end(), level) == names.end()) {
    throw std::invalid_argument("unknown log level '" + level + "'");
  }
  // stderr keeps stdout free for a process's data output (e.g. a test's final counters).
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  auto logger = std::make_shared<spdlog::logger>(process_name, sink);
  logger->set_pattern("%Y-%m-%d %H:%M:%S.%e [%n:%P] [%^%l%$] %v");
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
  return logger;
}

}  // namespace attsim
