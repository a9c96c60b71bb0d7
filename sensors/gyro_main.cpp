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
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "sensors/sensor_messages.hpp"
#include "sensors/sensor_scenario.hpp"

namespace attsim {
namespace {

constexpr const char* kProcess = "attsim-gyro";
constexpr const char* kTruthChannel = "ATT_TRUTH";
constexpr const char* kGyroChannel = "GYRO";
// [-] realtime: truth is stale after this many truth periods of wall time without one (protocol).
constexpr double kStaleTruthPeriods = 3.0;
// [s] lockstep: silence on ATT_TRUTH after which the last message may have been lost, so we ask
// for anything after it (a lost LAST message shows no gap); then every kResendRetryS, slowing to
// kResendIdleS once the silence is long (a run that is over, or stalled elsewhere).
constexpr double kResendAfterS = 0.005;
constexpr double kResendRetryS = 0.020;
constexpr double kResendIdleS = 1.0;
constexpr double kStalledAfterS = 1.0;  // [s] lockstep silence reported as STALLED in the heartbeat
constexpr double kWatchPeriodS = 0.005;  // [s] wall-clock period of the stale/resend watch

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
  const bool lockstep = config.clock == ClockMode::Lockstep;
  // Lockstep payloads are deterministic, header.publisher_id included (protocol.md).
  if (lockstep) node_config.publisher_id = options.instance;
  LcmNode node(node_config);
  node.setMainOutput(kGyroChannel, config.gyro.rate_hz);

  GyroSampler sampler(config.gyro, config.seed, config.truth);
  const double stale_after_s = kStaleTruthPeriods * config.truth.periodSeconds();

  bool have_truth = false;
  double last_truth_wall_s = 0.0;  // [s] monotonic arrival of the last truth message
  SimMicros last_truth_sim = 0;    // [us] newest truth instant seen
  double last_request_s = 0.0;     // [s] monotonic time of the last lockstep resend request
  bool stalled = false;            // heartbeat says STALLED (lockstep wait or stale truth)

  auto publishAll = [&](const std::vector<gyro_t>& samples) {
    for (const gyro_t& sample : samples) node.publish(kGyroChannel, sample);
  };
  auto setRunning = [&] {
    if (stalled) {
      stalled = false;
      if (!lockstep)
        spdlog::info("ATT_TRUTH is back at sim t = {:.3f} s", microsToSeconds(last_truth_sim));
      node.setState(heartbeat_t::STATE_RUNNING, std::string(toString(config.clock)));
    }
  };

  SubscribeOptions subscribe;
  subscribe.delivery = lockstep ? Delivery::InOrder : Delivery::Latest;
  // Lockstep: every truth message is owed from seq 0 (publisher ids are --instance numbers, not
  // start times, so "started after us" cannot be told from them).
  subscribe.owed_from_seq0 = lockstep;
  subscribe.newest_publisher_only = true;  // a restarted dynamics replaces the old stream
  node.subscribe<attitude_truth_t>(
      kTruthChannel,
      [&](const attitude_truth_t& truth, const RxInfo& info) {
        const SimMicros t = truth.header.sim_utime;
        const std::string problem = truthProblem(truth, config.truth);
        std::optional<Vec3> theta_b;
        if (problem.empty()) {
          theta_b = thetaFromTruth(truth);
        } else {
          node.countRejected(info.channel, problem);
          // A time that is not a truth instant places nothing: no sample can be attributed to it.
          if (t < 0 || !config.truth.isInstant(t)) return;
        }
        have_truth = true;
        last_truth_wall_s = monotonicNow();
        if (t > last_truth_sim) last_truth_sim = t;
        node.setSimUtime(last_truth_sim);
        setRunning();
        publishAll(sampler.onTruth(t, theta_b));
      },
      subscribe);

  node.addTimer(kWatchPeriodS, [&] {
    if (!have_truth) return;
    const double now_s = monotonicNow();
    const double silence_s = now_s - last_truth_wall_s;
    if (lockstep) {
      const double retry_s = silence_s > kStalledAfterS ? kResendIdleS : kResendRetryS;
      if (silence_s > kResendAfterS && now_s - last_request_s >= retry_s) {
        node.requestMissing(kTruthChannel);
        last_request_s = now_s;
      }
      if (silence_s > kStalledAfterS && !stalled) {
        stalled = true;
        node.setState(heartbeat_t::STATE_STALLED,
                      fmt::format("waiting for ATT_TRUTH after sim t = {:.3f} s",
                                  microsToSeconds(last_truth_sim)));
      }
      return;
    }
    if (silence_s <= stale_after_s) return;
    // Realtime: simulation time goes on with the wall clock; the samples due are invalid.
    const SimMicros now_sim = last_truth_sim + secondsToMicros(silence_s);
    if (!stalled) {
      stalled = true;
      spdlog::warn(
          "ATT_TRUTH stale: none for {:.3f} s of wall time after sim t = {:.3f} s; "
          "publishing invalid GYRO samples",
          silence_s, microsToSeconds(last_truth_sim));
      node.setState(heartbeat_t::STATE_STALLED, "ATT_TRUTH stale");
    }
    publishAll(sampler.onStale(now_sim));
  });

  node.setState(heartbeat_t::STATE_RUNNING, std::string(toString(config.clock)));
  spdlog::info("{} Hz, truth {} Hz, {} clock, seed {}", config.gyro.rate_hz,
               1.0 / config.truth.periodSeconds(), toString(config.clock), config.seed);
  node.spin();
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
