// attsim-controller: MEKF (or truth pass-through) + guidance + quaternion feedback + wheel
// allocation on LCM (DESIGN.md §1, notes/protocol.md). The logic is ControllerCore
// (controller_config.hpp); this file is the CLI, the bus and the clock-mode loop.
//
//   subscribes GYRO, STAR_TRACKER (ATT_TRUTH with controller.estimator: truth), SIM_COMMAND
//   publishes  ACTUATOR_CMD, ATT_ESTIMATE, ATT_REFERENCE at every control instant t_c = k T_ctrl
//
// lockstep: inputs InOrder; acts at t_c only when every GYRO / STAR_TRACKER (/ ATT_TRUTH) message
// due by t_c has arrived, asking for the missing ones (node.requestMissing) every few ms of wall
// time while it waits, warning once per second (heartbeat STALLED) and failing after
// run.lockstep_timeout. realtime: inputs Latest, applied on arrival; control instants run as the
// inputs' simulation time passes them.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <string>

#include "attsim/heartbeat_t.hpp"
#include "controller/controller_config.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"

namespace {

constexpr const char* kProcessName = "attsim-controller";
constexpr double kRequestMissingPeriodS = 0.005;  // [s] wall time between re-requests (protocol)
constexpr double kStallWarningPeriodS = 1.0;      // [s] wall time between stall warnings
constexpr double kSpinWaitS = 0.002;              // [s] longest wait in one spinOnce

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("attsim-controller: attitude estimator, guidance and control over LCM");
  attsim::NodeOptions options;
  attsim::addNodeOptions(app, options);
  CLI11_PARSE(app, argc, argv);
  attsim::setupLogging(kProcessName, options.log_level);

  std::optional<attsim::Scenario> scenario;
  attsim::ControllerConfig config;
  std::string clock;
  double lockstep_timeout_s = 30.0;
  try {
    scenario = attsim::Scenario::load(options.scenario_file, options.sets);
    config = attsim::controllerConfigFromScenario(*scenario);
    clock = options.clock.empty() ? scenario->getString("run.clock") : options.clock;
    lockstep_timeout_s = scenario->getDouble("run.lockstep_timeout");
  } catch (const attsim::ScenarioError& e) {
    spdlog::error("{}", e.what());
    return attsim::kConfigErrorExitCode;
  }
  const bool lockstep = clock == "lockstep";

  attsim::NodeConfig node_config = attsim::nodeConfigFrom(options, kProcessName);
  if (lockstep) node_config.publisher_id = options.instance;  // deterministic (protocol.md)
  std::unique_ptr<attsim::LcmNode> node_ptr;
  try {
    node_ptr = std::make_unique<attsim::LcmNode>(node_config);
  } catch (const attsim::NodeError& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  attsim::LcmNode& node = *node_ptr;
  node.setMainOutput("ACTUATOR_CMD", 1.0 / config.control.periodSeconds());

  attsim::ControllerCore core(config);
  attsim::LockstepInputQueue queue(config);
  const bool use_truth = config.estimator == attsim::EstimatorKind::kTruth;

  attsim::SubscribeOptions input_options;
  input_options.delivery = lockstep ? attsim::Delivery::InOrder : attsim::Delivery::Latest;
  // A restart (--instance > 1, lockstep ids are instance numbers) joins a running simulation
  // whose early inputs are gone from the publishers' histories: it starts at the first of each
  // it hears (the oldest resent); a first start is owed everything from seq 0.
  input_options.owed_from_seq0 = lockstep && node.publisherId() <= 1;
  input_options.newest_publisher_only = true;
  // Lockstep: a lost input is re-requested until run.lockstep_timeout ends the run, never given
  // up after the node's default 10 requests (that made a 20 % loss run differ).
  if (lockstep) {
    input_options.resend_max_attempts = static_cast<int>(
        std::ceil(lockstep_timeout_s / input_options.resend_retry_s)) + 1;
  }

  // realtime: the newest simulation time any input has reached.
  attsim::SimMicros latest_input_utime = -1;
  auto noteInputTime = [&](attsim::SimMicros t) {
    latest_input_utime = std::max(latest_input_utime, t);
  };

  node.subscribe<attsim::gyro_t>(
      "GYRO",
      [&](const attsim::gyro_t& msg, const attsim::RxInfo& info) {
        attsim::GyroIncrement sample;
        const std::string why = attsim::gyroIncrementFromMessage(msg, sample);
        if (!why.empty()) node.countRejected(info.channel, why);
        if (lockstep) {
          queue.addGyro(msg.header.sim_utime, sample, why.empty());
        } else if (why.empty()) {
          core.onGyro(sample);
          noteInputTime(msg.header.sim_utime);
        }
      },
      input_options);
  if (!use_truth) {
    node.subscribe<attsim::star_tracker_t>(
        "STAR_TRACKER",
        [&](const attsim::star_tracker_t& msg, const attsim::RxInfo& info) {
          attsim::StarTrackerMeasurement m;
          const std::string why = attsim::starTrackerFromMessage(msg, m);
          if (!why.empty()) node.countRejected(info.channel, why);
          if (lockstep) {
            queue.addStarTracker(msg.header.sim_utime, m, why.empty());
          } else if (why.empty()) {
            core.onStarTracker(m);
            noteInputTime(msg.header.sim_utime);
          }
        },
        input_options);
  } else {
    node.subscribe<attsim::attitude_truth_t>(
        "ATT_TRUTH",
        [&](const attsim::attitude_truth_t& msg, const attsim::RxInfo& info) {
          attsim::Quaternion q;
          attsim::Vec3 w;
          const std::string why = attsim::truthFromMessage(msg, q, w);
          if (!why.empty()) node.countRejected(info.channel, why);
          if (lockstep) {
            queue.addTruth(msg.header.sim_utime, q, w, why.empty());
          } else if (why.empty()) {
            core.onTruth(msg.header.sim_utime, q, w);
            noteInputTime(msg.header.sim_utime);
          }
        },
        input_options);
  }
  attsim::SimMicros next_control = -1;       // -1: not started
  attsim::SubscribeOptions command_options;  // live commands: any publisher, newest first
  node.subscribe<attsim::sim_command_t>(
      "SIM_COMMAND",
      [&](const attsim::sim_command_t& msg, const attsim::RxInfo& info) {
        if (!msg.target.empty() && msg.target != kProcessName && msg.target != "controller" &&
            msg.target != options.prefix) {
          return;  // addressed to someone else
        }
        attsim::GuidanceCommand command;
        const std::string why = attsim::guidanceCommandFromMessage(
            msg, std::max<attsim::SimMicros>(next_control, 0), command);
        if (!why.empty()) {
          node.countRejected(info.channel, why);
          spdlog::warn("SIM_COMMAND rejected: {}", why);
          return;
        }
        spdlog::info("SIM_COMMAND {} (applied at the next control instant)", command.verb);
        core.command(command);
      },
      command_options);

  std::string last_note;
  auto act = [&](attsim::SimMicros t_c) {
    const attsim::ControlStepOutput out = core.step(t_c);
    node.publish("ACTUATOR_CMD", attsim::actuatorCommandToMessage(out));
    node.publish("ATT_ESTIMATE", attsim::estimateToMessage(out));
    node.publish("ATT_REFERENCE", attsim::referenceToMessage(out));
    node.setSimUtime(t_c);
    if (out.note != last_note) {
      if (!out.note.empty())
        spdlog::warn("t = {:.3f} s: {}", attsim::microsToSeconds(t_c), out.note);
      else
        spdlog::info("t = {:.3f} s: estimator nominal again", attsim::microsToSeconds(t_c));
      last_note = out.note;
    }
    node.setState(attsim::heartbeat_t::STATE_RUNNING, out.note);
  };

  node.setState(attsim::heartbeat_t::STATE_STARTING, "waiting for the first input");
  double waiting_since_s = -1.0;
  double last_request_s = -1e300;
  double last_warning_s = -1e300;
  try {
    while (!node.stopRequested()) {
      node.spinOnce(kSpinWaitS);
      if (lockstep) {
        while (!node.stopRequested()) {
          if (next_control < 0 && queue.firstSeen() >= 0)
            next_control = queue.firstControlInstant();
          const std::vector<std::string> missing =
              next_control < 0 ? queue.missingBy(0) : queue.missingBy(next_control);
          if (!missing.empty()) {
            const double now = attsim::monotonicNow();
            if (waiting_since_s < 0) waiting_since_s = now;
            // Ask only once the wait has lasted a request period: the due input is normally
            // just a hop away, and asking at once (as this did) sent a RESEND on most control
            // frames of a loss-free lockstep run, multicast to every process (bench/run).
            if (now - waiting_since_s > kRequestMissingPeriodS &&
                now - last_request_s > kRequestMissingPeriodS) {
              for (const std::string& channel : missing) {
                // No stream known yet (nothing received): ask for everything from seq 0.
                if (!node.requestMissing(channel)) node.requestResend(channel, 0, -1);
              }
              last_request_s = now;
            }
            if (now - waiting_since_s > kStallWarningPeriodS &&
                now - last_warning_s > kStallWarningPeriodS) {
              const std::string note = "waiting for " + joined(missing) + " due by t = " +
                                       std::to_string(attsim::microsToSeconds(
                                           std::max<attsim::SimMicros>(next_control, 0))) +
                                       " s";
              spdlog::warn("{}", note);
              node.setState(attsim::heartbeat_t::STATE_STALLED, note);
              last_warning_s = now;
            }
            if (now - waiting_since_s > lockstep_timeout_s) {
              spdlog::error("lockstep timeout: no {} for {:.1f} s of wall time", joined(missing),
                            lockstep_timeout_s);
              return 1;
            }
            break;
          }
          waiting_since_s = -1.0;
          queue.deliverUpTo(next_control, core);
          act(next_control);
          next_control += config.control.period();
        }
      } else {
        if (latest_input_utime >= 0 && next_control < 0)
          next_control = config.control.nextAtOrAfter(latest_input_utime);
        while (next_control >= 0 && next_control <= latest_input_utime) {
          act(next_control);
          next_control += config.control.period();
        }
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  const attsim::NodeCounters& c = node.counters();
  spdlog::info(
      "stopped: {} messages in, {} out, {} rejected, {} decode errors, {} star-tracker "
      "measurements gated out",
      c.msgs_in, c.msgs_out, c.rejected, c.decode_errors, core.mekf().counters().rejected_outliers);
  return 0;
}
