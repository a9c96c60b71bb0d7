// attsim-test-command-responder: a trivial stand-in for attsim-controller, for the dynamics
// process tests and benchmark. It answers every control instant t_c = k·T_ctrl of ATT_TRUTH with
// an ACTUATOR_CMD valid from t_c (protocol.md):
//   torque_b = --torque-b (and every wheel --wheel-torque) from sim time --from on, zero before;
//   no answer at all after sim time --until (realtime watchdog tests);
//   every --bad-every-th instant a NaN command (rejection tests).
// Lockstep: ATT_TRUTH InOrder; when nothing new arrived for kRequestAfterS it asks for anything
// after what it has (the last datagram of a stream being lost shows no gap).
// A test program: refuses to run outside a private network namespace.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"

namespace {
constexpr double kRequestAfterS = 0.020;  // [s] wall time without new truth before re-requesting
}

int main(int argc, char** argv) {
  using namespace attsim;
  requirePrivateNetworkNamespaceOrExit("attsim-test-command-responder");
  CLI::App app{"test helper: answers every control instant with a fixed ACTUATOR_CMD"};
  NodeOptions options;
  addNodeOptions(app, options);
  std::vector<double> torque_b{0.0, 0.0, 0.0};
  double wheel_torque = 0.0;
  double from_s = 0.0;
  double until_s = std::numeric_limits<double>::infinity();
  int bad_every = 0;
  app.add_option("--torque-b", torque_b, "[N m] body torque x y z")->expected(3);
  app.add_option("--wheel-torque", wheel_torque, "[N m] motor torque on every wheel");
  app.add_option("--from", from_s, "[s] sim time from which the torques are commanded");
  app.add_option("--until", until_s, "[s] sim time after which nothing is answered");
  app.add_option("--bad-every", bad_every, "every N-th control instant: a NaN command (0: never)");
  CLI11_PARSE(app, argc, argv);
  setupLogging("attsim-test-command-responder", options.log_level);

  SimMicros control_period_us = 0;
  std::size_t num_wheels = 0;
  std::string clock;
  try {
    const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
    control_period_us =
        RateSchedule::fromHz(scenario.getDouble("controller.rate_hz"), "controller.rate_hz")
            .period();
    num_wheels = scenario.listSize("spacecraft.wheels");
    clock = options.clock.empty() ? scenario.getString("run.clock") : options.clock;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return kConfigErrorExitCode;
  }
  const bool lockstep = parseClockMode(clock) == ClockMode::Lockstep;
  NodeConfig config = nodeConfigFrom(options, "attsim-test-command-responder");
  if (lockstep) config.publisher_id = options.instance;
  LcmNode node(config);

  const SimMicros from_us = secondsToMicros(from_s);
  const SimMicros until_us =
      std::isfinite(until_s) ? secondsToMicros(until_s) : std::numeric_limits<SimMicros>::max();
  std::int64_t instants = 0;
  double last_truth_s = monotonicNow();
  SubscribeOptions truth_options;
  truth_options.newest_publisher_only = true;
  if (lockstep) {
    truth_options.delivery = Delivery::InOrder;
    truth_options.owed_from_seq0 = true;
  }
  node.subscribe<attitude_truth_t>(
      "ATT_TRUTH",
      [&](const attitude_truth_t& truth, const RxInfo&) {
        last_truth_s = monotonicNow();
        const SimMicros t = truth.header.sim_utime;
        if (t % control_period_us != 0 || t > until_us) return;
        ++instants;
        actuator_command_t command{};
        command.header.sim_utime = t;
        command.valid_from_sim_utime = t;
        const bool on = t >= from_us;
        for (int i = 0; i < 3; ++i)
          command.torque_b[i] = on ? torque_b[static_cast<size_t>(i)] : 0.0;
        command.num_wheels = static_cast<std::int8_t>(num_wheels);
        command.wheel_torque.assign(num_wheels, on ? wheel_torque : 0.0);
        if (bad_every > 0 && instants % bad_every == 0) {
          command.torque_b[0] = std::numeric_limits<double>::quiet_NaN();
        }
        node.publish("ACTUATOR_CMD", command);
      },
      truth_options);

  node.setState(heartbeat_t::STATE_RUNNING);
  while (!node.stopRequested()) {
    node.spinOnce(kRequestAfterS);
    if (lockstep && monotonicNow() - last_truth_s > kRequestAfterS) {
      if (!node.requestMissing("ATT_TRUTH")) node.requestResend("ATT_TRUTH", 0, -1);
      last_truth_s = monotonicNow();
    }
  }
  std::printf("{\"instants\": %lld}\n", static_cast<long long>(instants));
  return 0;
}
