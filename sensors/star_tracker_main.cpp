// attsim-star-tracker: the star tracker process. ATT_TRUTH in, STAR_TRACKER out, on simulation
// time (/work/notes/protocol.md): it exposes at every k * T_st from the truth at that instant
// (q_ib, omega_b, position_i; the Sun direction is sensors.star_tracker.sun_direction_i) and
// publishes the sample at the first truth instant >= exposure + latency, carrying
// exposure_sim_utime. Every scheduled sample is published; valid = false with a status when there
// is no measurement (sensors/sensor_messages.hpp).
//
// --clock lockstep: truth delivered strictly in order (Delivery::InOrder), lost datagrams
//   re-requested; the output depends only on the scenario and run.seed (deterministic).
// --clock realtime: the newest truth (Delivery::Latest); when no truth arrives for more than
//   3 truth periods of wall time, the due samples are published invalid (STATUS_TRUTH_INVALID,
//   "truth stale or not finite").
// Truth that fails its checks is counted (heartbeat `rejected`), logged rate-limited, never used;
// an exposure at its instant is published invalid (STATUS_TRUTH_INVALID).
// The truth subscription and the clock-mode loop are shared with the other sensor
// (sensors/sensor_process.hpp); this file is the CLI, the configuration and the sampler.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <exception>
#include <iostream>
#include <stdexcept>
#include <string>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/star_tracker_t.hpp"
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

constexpr const char* kProcess = "attsim-star-tracker";

struct Config {
  StarTrackerParams tracker;
  Vec3 sun_direction_i = Vec3::UnitX();
  RateSchedule truth;
  ClockMode clock = ClockMode::Lockstep;
  std::uint64_t seed = 1;
  std::string lcm_url;
  std::string prefix;
};

Config loadConfig(const NodeOptions& options) {
  const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
  Config config;
  config.tracker = starTrackerParamsFromScenario(scenario);
  config.sun_direction_i = sunDirectionFromScenario(scenario);
  const std::string source = scenario.sourceName();
  try {
    config.truth =
        RateSchedule::fromHz(scenario.getDouble("run.truth_rate_hz"), "run.truth_rate_hz");
    requireMultipleOfTruthPeriod(
        RateSchedule::fromHz(config.tracker.rate_hz, "sensors.star_tracker.rate_hz"), config.truth,
        "sensors.star_tracker.rate_hz");
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(source + ": " + error.what());
  }
  if (!config.sun_direction_i.allFinite()) {
    throw ScenarioError(source +
                        ": sensors.star_tracker.sun_direction_i: must be a non-zero vector");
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
  node.setMainOutput(channels::kStarTracker, config.tracker.rate_hz);

  StarTrackerSampler sampler(config.tracker, config.seed, config.truth, config.sun_direction_i);
  auto publishAll = [&](const std::vector<star_tracker_t>& samples) {
    for (const star_tracker_t& sample : samples) node.publish(channels::kStarTracker, sample);
  };
  SensorCallbacks callbacks;
  callbacks.on_truth = [&](SimMicros t, const attitude_truth_t* truth) {
    publishAll(sampler.onTruth(t, truth));
  };
  callbacks.on_stale = [&](SimMicros now_sim) { publishAll(sampler.onStale(now_sim)); };

  spdlog::info("{} Hz, latency {} us, truth {} Hz, {} clock, seed {}", config.tracker.rate_hz,
               config.tracker.latencyUtime(), 1.0 / config.truth.periodSeconds(),
               toString(config.clock), config.seed);
  runSensorProcess(node, SensorProcessConfig{channels::kStarTracker, config.truth, config.clock},
                   callbacks);
  return 0;
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  CLI::App app("attsim-star-tracker: star tracker (ATT_TRUTH -> STAR_TRACKER on simulation time)");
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
