// attsim-gyro: the rate-integrating gyro process. ATT_TRUTH in, GYRO out, on simulation time
// (/work/notes/protocol.md): one GYRO at every gyro instant k * T_gyro (t = 0 included, with
// valid = false), from the truth's theta_b increments (sensors/sensor_messages.hpp).
//
// --clock lockstep: truth delivered strictly in order (Delivery::InOrder), lost datagrams
//   re-requested; the output depends only on the scenario and run.seed (deterministic).
// --clock realtime: the newest truth (Delivery::Latest); when no truth arrives for more than
//   3 truth periods of wall time, the due samples are published invalid (STATUS_TRUTH_STALE).
// Truth that fails its checks is counted (heartbeat `rejected`), logged rate-limited, never used;
// the sample due at its instant is published invalid (STATUS_TRUTH_INVALID).
// The truth subscription and the clock-mode loop are shared with the other sensor
// (sensors/sensor_process.hpp); this file is the CLI, the configuration and the sampler.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <exception>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "core/channels.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "sensors/sensor_messages.hpp"
#include "sensors/sensor_process.hpp"
#include "sensors/sensor_scenario.hpp"

namespace attsim {
namespace {

constexpr const char* kProcess = "attsim-gyro";

struct Config {
  GyroParams gyro;
  RateSchedule truth;
  ClockMode clock = ClockMode::Lockstep;
  std::uint64_t seed = 1;
  std::string lcm_url;
  std::string prefix;
};

Config loadConfig(const NodeOptions& options) {
  const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
  Config config;
  config.gyro = gyroParamsFromScenario(scenario);
  const std::string source = scenario.sourceName();
  try {
    config.truth =
        RateSchedule::fromHz(scenario.getDouble("run.truth_rate_hz"), "run.truth_rate_hz");
    // Validated here so a bad pair of rates exits 2 instead of failing at the first truth.
    requireMultipleOfTruthPeriod(RateSchedule::fromHz(config.gyro.rate_hz, "sensors.gyro.rate_hz"),
                                 config.truth, "sensors.gyro.rate_hz");
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(source + ": " + error.what());
  }
  try {
    config.clock =
        parseClockMode(options.clock.empty() ? scenario.getString("run.clock") : options.clock);
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(source + ": run.clock: " + error.what());
  }
  const std::int64_t seed = scenario.getInt("run.seed");
  if (seed < 0) throw ScenarioError(source + ": run.seed: must be >= 0");
  config.seed = static_cast<std::uint64_t>(seed);
  config.lcm_url = options.lcm_url.empty() ? scenario.getString("run.lcm_url") : options.lcm_url;
  config.prefix = options.prefix.empty() ? scenario.getString("run.prefix") : options.prefix;
  return config;
}

int run(const NodeOptions& options) {
  Config config;
  try {
    config = loadConfig(options);
  } catch (const ScenarioError& error) {
    std::cerr << kProcess << ": " << error.what() << std::endl;
    return kConfigErrorExitCode;
  }
  NodeConfig node_config = nodeConfigFrom(options, kProcess);
  node_config.lcm_url = config.lcm_url;
  node_config.prefix = config.prefix;
  node_config.kernel_channel_filter = true;  // every subscription through LcmNode (issue 9)
  const bool lockstep = config.clock == ClockMode::Lockstep;
  // Lockstep payloads are deterministic, header.publisher_id included (protocol.md).
  if (lockstep) node_config.publisher_id = options.instance;
  LcmNode node(node_config);
  node.setMainOutput(channels::kGyro, config.gyro.rate_hz);

  GyroSampler sampler(config.gyro, config.seed, config.truth);
  auto publishAll = [&](const std::vector<gyro_t>& samples) {
    for (const gyro_t& sample : samples) node.publish(channels::kGyro, sample);
  };
  SensorCallbacks callbacks;
  callbacks.on_truth = [&](SimMicros t, const attitude_truth_t* truth) {
    std::optional<Vec3> theta_b;
    if (truth != nullptr) theta_b = thetaFromTruth(*truth);
    publishAll(sampler.onTruth(t, theta_b));
  };
  callbacks.on_stale = [&](SimMicros now_sim) { publishAll(sampler.onStale(now_sim)); };

  spdlog::info("{} Hz, truth {} Hz, {} clock, seed {}", config.gyro.rate_hz,
               1.0 / config.truth.periodSeconds(), toString(config.clock), config.seed);
  runSensorProcess(node, SensorProcessConfig{channels::kGyro, config.truth, config.clock},
                   callbacks);
  return 0;
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  CLI::App app("attsim-gyro: rate-integrating gyro (ATT_TRUTH -> GYRO on simulation time)");
  attsim::NodeOptions options;
  attsim::addNodeOptions(app, options);
  CLI11_PARSE(app, argc, argv);
  try {
    attsim::setupLogging(attsim::kProcess, options.log_level);
    return attsim::run(options);
  } catch (const attsim::NodeError& error) {
    std::cerr << attsim::kProcess << ": " << error.what() << std::endl;
    return 1;
  } catch (const std::exception& error) {
    std::cerr << attsim::kProcess << ": fatal: " << error.what() << std::endl;
    return 1;
  }
}
