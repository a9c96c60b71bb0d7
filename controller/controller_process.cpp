#include "controller/controller_process.hpp"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <map>
#include <optional>
#include <vector>

#include "attsim/heartbeat_t.hpp"
#include "core/channels.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"

namespace attsim {
namespace {

constexpr double kRequestMissingPeriodS = 0.005;  // [s] wall time between re-requests (protocol)
constexpr double kStallWarningPeriodS = 1.0;      // [s] wall time between stall warnings
constexpr double kSpinWaitS = 0.002;              // [s] longest wait in one spinOnce

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The lockstep wait of protocol.md around one controller: acts at each control instant once every
// input due by it has arrived, asks for the missing ones, warns while stalled, fails after the
// timeout.
class LockstepWait {
 public:
  LockstepWait(LcmNode& node, double timeout_s) : node_(node), timeout_s_(timeout_s) {}

  // Missing inputs by next_control (-1: not started). Returns false when the run must end
  // (lockstep timeout, logged); else asks for what is missing and says so when stalled.
  bool waitFor(const std::vector<std::string>& missing, SimMicros next_control) {
    const double now = monotonicNow();
    if (waiting_since_s_ < 0) waiting_since_s_ = now;
    // Ask only once the wait has lasted a request period: the due input is normally just a hop
    // away, and asking at once sent a RESEND on most control frames of a loss-free lockstep run,
    // multicast to every process (bench/run).
    if (now - waiting_since_s_ > kRequestMissingPeriodS &&
        now - last_request_s_ > kRequestMissingPeriodS) {
      for (const std::string& channel : missing) {
        // No stream known yet (nothing received): ask for everything from seq 0.
        if (!node_.requestMissing(channel)) node_.requestResend(channel, 0, -1);
      }
      last_request_s_ = now;
    }
    if (now - waiting_since_s_ > kStallWarningPeriodS &&
        now - last_warning_s_ > kStallWarningPeriodS) {
      const std::string note =
          "waiting for " + joined(missing) + " due by t = " +
          std::to_string(microsToSeconds(std::max<SimMicros>(next_control, 0))) + " s";
      spdlog::warn("{}", note);
      node_.setState(heartbeat_t::STATE_STALLED, note);
      last_warning_s_ = now;
    }
    if (now - waiting_since_s_ > timeout_s_) {
      spdlog::error("lockstep timeout: no {} for {:.1f} s of wall time", joined(missing),
                    timeout_s_);
      return false;
    }
    return true;
  }
  void arrived() { waiting_since_s_ = -1.0; }

 private:
  LcmNode& node_;
  double timeout_s_;
  double waiting_since_s_ = -1.0;
  double last_request_s_ = -1e300;
  double last_warning_s_ = -1e300;
};

}  // namespace

int runControllerProcess(int argc, char** argv, const ControllerProgram& program) {
  CLI::App app(program.description);
  NodeOptions options;
  addNodeOptions(app, options);
  CLI11_PARSE(app, argc, argv);
  setupLogging(program.name, options.log_level);

  ControllerConfig config;
  std::string clock;
  double lockstep_timeout_s = 30.0;
  try {
    const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
    config = controllerConfigFromScenario(scenario);
    clock = options.clock.empty() ? scenario.getString("run.clock") : options.clock;
    lockstep_timeout_s = scenario.getDouble("run.lockstep_timeout");
  } catch (const ScenarioError& e) {
    spdlog::error("{}", e.what());
    return kConfigErrorExitCode;
  }
  const bool lockstep = clock == "lockstep";
  if (!program.reads_truth && config.estimator == EstimatorKind::kTruth) {
    spdlog::warn("controller.estimator: truth is ignored: this controller uses the sensors only");
    config.estimator = EstimatorKind::kMekf;  // inputs: GYRO and STAR_TRACKER
  }
  const bool use_truth = config.estimator == EstimatorKind::kTruth;

  NodeConfig node_config = nodeConfigFrom(options, program.name);
  node_config.kernel_channel_filter = true;  // every subscription through LcmNode (issue 9)
  if (lockstep) node_config.publisher_id = options.instance;  // deterministic (protocol.md)
  std::unique_ptr<LcmNode> node_ptr;
  try {
    node_ptr = std::make_unique<LcmNode>(node_config);
  } catch (const NodeError& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  LcmNode& node = *node_ptr;
  node.setMainOutput(channels::kActuatorCmd, 1.0 / config.control.periodSeconds());

  const std::unique_ptr<ControllerLogic> controller = program.make(config);
  LockstepInputQueue queue(config);

  SubscribeOptions input_options;
  input_options.delivery = lockstep ? Delivery::InOrder : Delivery::Latest;
  // A restart (--instance > 1, lockstep ids are instance numbers) joins a running simulation
  // whose early inputs are gone from the publishers' histories: it starts at the first of each
  // it hears (the oldest resent); a first start is owed everything from seq 0.
  input_options.owed_from_seq0 = lockstep && node.publisherId() <= 1;
  input_options.newest_publisher_only = true;
  // Lockstep: a lost input is re-requested until run.lockstep_timeout ends the run, never given
  // up after the node's default 10 requests (that made a 20 % loss run differ).
  if (lockstep) {
    input_options.resend_max_attempts =
        static_cast<int>(std::ceil(lockstep_timeout_s / input_options.resend_retry_s)) + 1;
  }

  // realtime: acts at each control instant once its gyro (truth) sample is in, or after a grace.
  RealtimePacing pacing(config);
  auto noteInputTime = [&](SimMicros t, bool paces) { pacing.onInput(t, paces, monotonicNow()); };
  // Lockstep restart: the first simulation time heard on each input channel. The restart acts
  // from the latest of them, the start of the shortest history (GYRO: 512 messages = 5.12 s at
  // 100 Hz), not from the first input heard: when STAR_TRACKER's reply came first (its 512 cover
  // 102 s at 5 Hz, i.e. back to t = 0) it replayed every control instant since t = 0 in one
  // burst, 1201 ACTUATOR_CMD after a kill at 60 s, past its own 512-message resend history: the
  // dynamics lost some of the burst, asked for them too late (seq 62..67, history then held
  // 618..1129) and stalled until run.lockstep_timeout (a second restart).
  const bool lockstep_restart = lockstep && !input_options.owed_from_seq0;
  std::map<std::string, SimMicros> first_heard;
  auto noteHeard = [&](const std::string& channel, SimMicros t) {
    if (!lockstep_restart) return;
    const auto [it, inserted] = first_heard.emplace(channel, t);
    if (!inserted) it->second = std::min(it->second, t);
  };

  node.subscribe<gyro_t>(
      channels::kGyro,
      [&](const gyro_t& msg, const RxInfo& info) {
        GyroIncrement sample;
        const std::string why = gyroIncrementFromMessage(msg, config, sample);
        if (!why.empty()) node.countRejected(info.channel, why);
        if (lockstep) {
          noteHeard(channels::kGyro, msg.header.sim_utime);
          queue.addGyro(msg.header.sim_utime, sample, why.empty());
        } else if (why.empty()) {
          controller->onGyro(sample);
          noteInputTime(msg.header.sim_utime, !use_truth);
        }
      },
      input_options);
  if (!use_truth) {
    node.subscribe<star_tracker_t>(
        channels::kStarTracker,
        [&](const star_tracker_t& msg, const RxInfo& info) {
          StarTrackerMeasurement m;
          const std::string why = starTrackerFromMessage(msg, m);
          if (!why.empty()) node.countRejected(info.channel, why);
          if (lockstep) {
            noteHeard(channels::kStarTracker, msg.header.sim_utime);
            queue.addStarTracker(msg.header.sim_utime, m, why.empty());
          } else if (why.empty()) {
            controller->onStarTracker(m);
            noteInputTime(msg.header.sim_utime, false);
          }
        },
        input_options);
  } else {
    node.subscribe<attitude_truth_t>(
        channels::kAttTruth,
        [&](const attitude_truth_t& msg, const RxInfo& info) {
          Quaternion q;
          Vec3 w;
          const std::string why = truthFromMessage(msg, q, w);
          if (!why.empty()) node.countRejected(info.channel, why);
          if (lockstep) {
            noteHeard(channels::kAttTruth, msg.header.sim_utime);
            queue.addTruth(msg.header.sim_utime, q, w, why.empty());
          } else if (why.empty()) {
            controller->onTruth(msg.header.sim_utime, q, w);
            noteInputTime(msg.header.sim_utime, true);
          }
        },
        input_options);
  }
  SimMicros next_control = -1;       // -1: not started
  SubscribeOptions command_options;  // live commands: any publisher, newest first
  node.subscribe<sim_command_t>(
      channels::kSimCommand,
      [&](const sim_command_t& msg, const RxInfo& info) {
        if (!msg.target.empty() && msg.target != program.name && msg.target != "controller" &&
            msg.target != options.prefix) {
          return;  // addressed to someone else
        }
        GuidanceCommand command;
        const std::string why =
            guidanceCommandFromMessage(msg, config, std::max<SimMicros>(next_control, 0), command);
        if (!why.empty()) {
          node.countRejected(info.channel, why);
          spdlog::warn("SIM_COMMAND rejected: {}", why);
          return;
        }
        spdlog::info("SIM_COMMAND {} (applied at the next control instant)", command.verb);
        controller->command(command);
      },
      command_options);

  std::string last_note;
  auto act = [&](SimMicros t_c) {
    const ControlStepOutput out = controller->step(t_c);
    node.publish(channels::kActuatorCmd, actuatorCommandToMessage(out));
    node.publish(channels::kAttEstimate, estimateToMessage(out));
    node.publish(channels::kAttReference, referenceToMessage(out));
    node.setSimUtime(t_c);
    if (out.note != last_note) {
      if (!out.note.empty())
        spdlog::warn("t = {:.3f} s: {}", microsToSeconds(t_c), out.note);
      else
        spdlog::info("t = {:.3f} s: nominal again", microsToSeconds(t_c));
      last_note = out.note;
    }
    node.setState(heartbeat_t::STATE_RUNNING, out.note);
  };

  node.setState(heartbeat_t::STATE_STARTING, "waiting for the first input");
  LockstepWait wait(node, lockstep_timeout_s);
  try {
    while (!node.stopRequested()) {
      node.spinOnce(lockstep ? kSpinWaitS : pacing.waitBudget(monotonicNow(), kSpinWaitS));
      if (lockstep) {
        while (!node.stopRequested()) {
          if (next_control < 0 && queue.firstSeen() >= 0) {
            if (!lockstep_restart) {
              next_control = queue.firstControlInstant();
            } else if (first_heard.size() == 2) {  // GYRO and STAR_TRACKER (or ATT_TRUTH)
              SimMicros latest_first = 0;
              for (const auto& [channel, t] : first_heard) latest_first = std::max(latest_first, t);
              next_control = config.control.nextAtOrAfter(latest_first);
            } else {  // a restart waits until it has heard every input
              const std::string heard = first_heard.empty() ? "" : first_heard.begin()->first;
              std::vector<std::string> unheard;
              for (const char* channel :
                   {channels::kGyro, use_truth ? channels::kAttTruth : channels::kStarTracker})
                if (heard != channel) unheard.push_back(channel);
              if (!wait.waitFor(unheard, next_control)) return 1;
              break;
            }
          }
          const std::vector<std::string> missing =
              queue.missingBy(std::max<SimMicros>(next_control, 0));
          if (!missing.empty()) {
            if (!wait.waitFor(missing, next_control)) return 1;
            break;
          }
          wait.arrived();
          queue.deliverUpTo(next_control, *controller);
          act(next_control);
          next_control += config.control.period();
        }
      } else {
        while (const std::optional<SimMicros> t_c = pacing.take(monotonicNow())) act(*t_c);
        next_control = pacing.nextControl();
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  const NodeCounters& c = node.counters();
  spdlog::info("stopped: {} messages in, {} out, {} rejected, {} decode errors{}", c.msgs_in,
               c.msgs_out, c.rejected, c.decode_errors, controller->stopSummary());
  return 0;
}

}  // namespace attsim
