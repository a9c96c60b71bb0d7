// attsim-dynamics: the truth and the clock of a run (DESIGN.md §4, notes/protocol.md).
//
// Wires RigidBodyModel to LCM: publishes ATT_TRUTH at every truth instant k·T_truth (t = 0
// included), applies ACTUATOR_CMD as a zero-order hold from valid_from_sim_utime, obeys SIM_CONTROL
// (pause / resume / stop / step), writes checkpoints into --run-dir and continues from one with
// --resume.
//   lockstep: never integrates past a control instant t_c before the command with
//     valid_from_sim_utime == t_c has arrived (a rejected one counts as arrived: the last valid
//     command stays); re-requests it every kRequestIntervalS, warns every second while stalled,
//     fails after run.lockstep_timeout. publisher_id = --instance, so payloads are deterministic.
//   realtime: one RK4 step per absolute CLOCK_MONOTONIC deadline (t_wall = t0 + t_sim, never
//     "sleep T after the work"), newest command applied, watchdog to zero torque after
//     controller.command_timeout (said once, and once again when commands come back);
//     checkpoints are written by a helper thread (write + fsync + rename took 0.7-28 ms on this
//     machine's disk: inline, every checkpoint delayed the next truth message by that much).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <thread>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/log_progress_t.hpp"
#include "attsim/sim_control_t.hpp"
#include "core/channels.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"
#include "core/realtime_sched.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "dynamics/dynamics_config.hpp"

namespace attsim::dynamics {
namespace {

constexpr const char* kProcessName = "attsim-dynamics";

constexpr double kFirstRequestAfterS = 0.005;  // [s] wall wait for a due command before asking
constexpr double kRequestIntervalS = 0.020;    // [s] wall time between re-requests while waiting
constexpr double kStallWarnIntervalS = 1.0;    // [s] one stall warning per second of wall time
constexpr double kPauseSpinS = 0.05;           // [s] loop period while paused
constexpr double kEndGraceS = 0.5;  // [s] lockstep: keep answering resend requests after the end
constexpr double kMaxLagS = 1.0;    // [s] realtime: further behind than this re-anchors the clock
// Logger flow control: the dynamics stays at most this far (sim time) ahead of the logger's
// LOG_PROGRESS.complete_sim_utime (protocol.md), well inside the 4096-deep resend history.
constexpr SimMicros kLoggerWindowUs = 2 * kMicrosPerSecond;
// [s] wall: the window holds from the start of the run (no LOG_PROGRESS yet: nothing is known to
// be on disk). At its end the dynamics waits this long for the logger's first LOG_PROGRESS; with
// none it decides no logger runs (processes started by hand with the default scenario) and goes
// on without flow control until one reports. A running logger reports within milliseconds.
constexpr double kFirstLogProgressWaitS = 1.0;
// [s] wall: end of a lockstep run with a logger heard: the dynamics stays (answering resend
// requests) until LOG_PROGRESS says everything up to the final truth instant is on disk, at most
// this long; so a run started by hand ends by the same rule as `attsim run` (issue 6).
constexpr double kLoggerDrainTimeoutS = 5.0;
constexpr std::size_t kTruthHistoryDepth = 4096;  // [-] payloads kept per channel for resends

enum class ExitCode { kOk = 0, kFailure = 1 };

class DynamicsProcess {
 public:
  DynamicsProcess(const DynamicsProcessParams& params, ClockMode mode, LcmNode& node,
                  std::string run_dir)
      : params_(params),
        mode_(mode),
        node_(node),
        model_(params.model),
        run_dir_(std::move(run_dir)) {
    model_.setInitialConditions(params_.initial_q_ib, params_.initial_omega_b);
    zero_command_.wheel_torque.assign(model_.numWheels(), 0.0);

    SubscribeOptions command_options;
    command_options.newest_publisher_only = true;  // a restarted controller replaces the old one
    if (mode_ == ClockMode::Lockstep) {
      command_options.delivery = Delivery::InOrder;
      // Ids are --instance numbers, not start times. A restart (> 1) resumes a running
      // simulation whose early commands are gone from the controller's history: it starts at
      // the first command it hears (the oldest resent) instead of waiting on that gap.
      command_options.owed_from_seq0 = node_.publisherId() <= 1;
      // A lost command is re-requested until run.lockstep_timeout ends the run, never given up
      // after the node's default 10 requests.
      command_options.resend_max_attempts = static_cast<int>(std::ceil(
                                                params_.lockstep_timeout_s /
                                                command_options.resend_retry_s)) +
                                            1;
    }
    node_.subscribe<actuator_command_t>(
        channels::kActuatorCmd,
        [this](const actuator_command_t& msg, const RxInfo& info) { onCommand(msg, info); },
        command_options);
    node_.subscribe<sim_control_t>(
        channels::kSimControl,
        [this](const sim_control_t& msg, const RxInfo& info) { onControl(msg, info); });
    // LOG_PROGRESS keeps LcmNode's default queue: bounded to 16 (soak, 1460ee9) LCM dropped
    // whatever exceeded it unseen, so a hostile flood on LOG_PROGRESS went partly uncounted
    // (Faults.HostileInputInLockstep: 472 of 500 decode errors counted, in 1 of 5 runs).
    node_.subscribe<log_progress_t>(
        channels::kLogProgress, [this](const log_progress_t& msg, const RxInfo& info) {
          if (!firstInvalidField(msg).empty() || msg.complete_sim_utime < 0) {
            node_.countRejected(info.channel, "invalid LOG_PROGRESS");
            return;
          }
          // Nothing can be on disk that was not published yet: a complete_sim_utime beyond our
          // own time is forged or corrupt (issue 10), and taking it would let the run leave
          // the real logger behind (the window below opens up to it). One window of slack (a
          // test or tool may report progress ahead); a far-future value is refused.
          if (msg.complete_sim_utime > model_.timeUs() + kLoggerWindowUs) {
            node_.countRejected(info.channel,
                                "LOG_PROGRESS complete_sim_utime " +
                                    std::to_string(msg.complete_sim_utime) +
                                    " is beyond the simulation time " + formatSim(model_.timeUs()));
            return;
          }
          log_complete_us_ = std::max(log_complete_us_, msg.complete_sim_utime);
        });
    node_.setMainOutput(channels::kAttTruth, mode_ == ClockMode::Realtime
                                                 ? static_cast<double>(kMicrosPerSecond) /
                                                       static_cast<double>(params_.truth_period_us)
                                                 : 0.0);
  }

  ~DynamicsProcess() { finishCheckpointWrite(); }
  DynamicsProcess(const DynamicsProcess&) = delete;
  DynamicsProcess& operator=(const DynamicsProcess&) = delete;

  // Continues from the checkpoint in --run-dir. False (logged) if there is none usable.
  bool resume() {
    const std::string path = checkpointPath();
    try {
      const Checkpoint checkpoint = readCheckpoint(path);
      model_.setState(checkpoint.state);
      active_valid_from_us_ = checkpoint.active_command_valid_from;
      last_instant_seen_us_ = checkpoint.last_command_instant_seen;
    } catch (const std::exception& error) {
      spdlog::error("--resume: {}", error.what());
      return false;
    }
    resumed_at_us_ = model_.timeUs();
    spdlog::info("resumed from {} at sim time {:.6f} s", path, microsToSeconds(resumed_at_us_));
    return true;
  }

  ExitCode run(SimMicros end_us) {
    node_.setState(heartbeat_t::STATE_RUNNING);
    node_.publishHeartbeat();
    const SimMicros step_us = model_.params().stepUs();
    run_start_us_ = model_.timeUs();
    anchorClock();
    if (model_.timeUs() % params_.truth_period_us == 0) publishTruth();
    ExitCode code = ExitCode::kOk;
    while (true) {
      const SimMicros t = model_.timeUs();
      if (t >= end_us || stopping()) break;
      if (!gatesOpen(t)) {
        if (!stopping()) code = ExitCode::kFailure;
        break;
      }
      if (stopping()) break;
      if (mode_ == ClockMode::Realtime) {
        if (!paceTo(t + step_us)) break;
      }
      applyDueCommands(t);
      model_.step();
      const SimMicros now_us = model_.timeUs();
      if (now_us % params_.truth_period_us == 0) {
        publishTruth();
        maybeCheckpoint(now_us);
        if (mode_ == ClockMode::Lockstep) node_.spinOnce(0.0);  // resend requests, SIM_CONTROL
      }
      if (step_target_us_ >= 0 && now_us >= step_target_us_) {
        step_target_us_ = -1;
        paused_ = true;
        spdlog::info("step done at sim time {:.6f} s: paused", microsToSeconds(now_us));
      }
    }
    // attsim run takes simulation time from heartbeats only (issue 9): say the end at once, not
    // after the lockstep grace and logger wait below.
    node_.setState(heartbeat_t::STATE_STOPPING, code == ExitCode::kOk ? "done" : "failed");
    node_.publishHeartbeat();
    if (code == ExitCode::kOk && mode_ == ClockMode::Lockstep && !node_.stopRequested()) {
      // A consumer that lost the last datagrams can only ask for them while we are still here.
      node_.spinUntil([this] { return control_stop_; }, kEndGraceS);
      if (params_.logger_enabled && log_complete_us_ >= 0) waitForLoggerAtEnd();
    }
    finishCheckpointWrite();
    node_.setState(heartbeat_t::STATE_STOPPING, code == ExitCode::kOk ? "done" : "failed");
    node_.publishHeartbeat();
    spdlog::info("stopped at sim time {:.6f} s ({} truth messages, {} commands rejected)",
                 microsToSeconds(model_.timeUs()), truth_published_, node_.counters().rejected);
    return code;
  }

 private:
  bool stopping() const { return control_stop_ || node_.stopRequested(); }

  std::string checkpointPath() const {
    return (std::filesystem::path(run_dir_) / kCheckpointFileName).string();
  }

  // ------------------------------------------------------------------------------- inputs

  void onCommand(const actuator_command_t& msg, const RxInfo& info) {
    // A decoded command tells the lockstep wait its instant has been answered even when its
    // content is rejected: the last valid command then simply stays (issue 3).
    if (msg.valid_from_sim_utime >= 0) {
      last_instant_seen_us_ = std::max(last_instant_seen_us_, msg.valid_from_sim_utime);
    }
    std::string why = firstInvalidField(msg);
    ActuatorCommand command;
    if (why.empty()) why = commandFromMessage(msg, model_.params(), &command);
    if (!why.empty()) {
      node_.countRejected(info.channel, why);
      return;
    }
    pending_commands_[msg.valid_from_sim_utime] = std::move(command);
  }

  void onControl(const sim_control_t& msg, const RxInfo& info) {
    switch (msg.action) {
      case sim_control_t::ACTION_PAUSE:
        paused_ = true;
        spdlog::info("SIM_CONTROL pause at sim time {:.6f} s", microsToSeconds(model_.timeUs()));
        break;
      case sim_control_t::ACTION_RESUME:
        paused_ = false;
        step_target_us_ = -1;
        spdlog::info("SIM_CONTROL resume at sim time {:.6f} s", microsToSeconds(model_.timeUs()));
        break;
      case sim_control_t::ACTION_STOP:
        control_stop_ = true;
        spdlog::info("SIM_CONTROL stop at sim time {:.6f} s", microsToSeconds(model_.timeUs()));
        break;
      case sim_control_t::ACTION_STEP:
        if (msg.step_sim_utime <= 0 ||
            msg.step_sim_utime > std::numeric_limits<SimMicros>::max() - model_.timeUs()) {
          // (The sum below must not overflow: a hostile step near INT64_MAX, issue 10.)
          node_.countRejected(info.channel, "STEP with step_sim_utime <= 0 or beyond int64");
          return;
        }
        step_target_us_ = model_.timeUs() + msg.step_sim_utime;
        paused_ = false;
        spdlog::info("SIM_CONTROL step {:.6f} s", microsToSeconds(msg.step_sim_utime));
        break;
      default:
        node_.countRejected(info.channel, "unknown SIM_CONTROL action " +
                                              std::to_string(static_cast<int>(msg.action)));
    }
  }

  // Zero-order hold: the newest command with valid_from <= t is the one held over [t, t + dt).
  void applyDueCommands(SimMicros t) {
    auto due_end = pending_commands_.upper_bound(t);
    if (due_end != pending_commands_.begin()) {
      auto newest = std::prev(due_end);
      if (model_.setCommand(newest->second)) {
        active_valid_from_us_ = newest->first;
        if (watchdog_tripped_) {
          watchdog_tripped_ = false;
          spdlog::info("commands are back (valid from sim time {:.6f} s): watchdog released",
                       microsToSeconds(newest->first));
        }
      }
      pending_commands_.erase(pending_commands_.begin(), due_end);
    }
    if (mode_ == ClockMode::Realtime && params_.controller_enabled && !watchdog_tripped_ &&
        active_valid_from_us_ >= 0 && t - active_valid_from_us_ > params_.command_timeout_us) {
      watchdog_tripped_ = true;
      model_.setCommand(zero_command_);
      spdlog::warn(
          "WATCHDOG: newest ACTUATOR_CMD (valid from sim time {:.6f} s) is older than "
          "controller.command_timeout = {:.3f} s at sim time {:.6f} s: zero torque until a new "
          "command arrives",
          microsToSeconds(active_valid_from_us_), microsToSeconds(params_.command_timeout_us),
          microsToSeconds(t));
    }
  }

  // -------------------------------------------------------------------------------- gates

  // Lockstep: may we integrate past t? Waits (serving the bus) for the command of a control
  // instant and for the logger's window; everyone: waits while paused. False on stop or timeout.
  bool gatesOpen(SimMicros t) {
    if (paused_ && !waitWhilePaused()) return false;
    if (mode_ != ClockMode::Lockstep) return true;
    // The ready conditions are checked before the descriptions are formatted: the logger window
    // is checked at every step (a float format per step showed in the lockstep profile).
    if (params_.controller_enabled && t % params_.control_period_us == 0 &&
        last_instant_seen_us_ < t) {
      const bool ok = waitFor([this, t] { return last_instant_seen_us_ >= t; },
                              "ACTUATOR_CMD valid from " + formatSim(t), t, /*request=*/true);
      if (!ok) return false;
    }
    if (params_.logger_enabled && log_complete_us_ < 0 && !logger_silent_ &&
        t - run_start_us_ > kLoggerWindowUs && !waitForFirstLogProgress(t)) {
      return false;
    }
    if (params_.logger_enabled && log_complete_us_ >= 0 &&
        t - log_complete_us_ > kLoggerWindowUs) {
      const bool ok = waitFor([this, t] { return t - log_complete_us_ <= kLoggerWindowUs; },
                              "LOG_PROGRESS beyond " + formatSim(t - kLoggerWindowUs), t,
                              /*request=*/false);
      if (!ok) return false;
    }
    return !paused_ || waitWhilePaused();
  }

  // The logger window before any LOG_PROGRESS. Without it the dynamics ran free until the first
  // one arrived: at full lockstep speed (no controller) 8.7 s of sim time in 18 ms of wall time,
  // past the sensors' 512-message resend history, so a GYRO datagram the logger lost early could
  // not be resent and the log kept a gap (issue 6: LoggerProcess.FullSpeedLockstep... failed).
  // False only on stop.
  bool waitForFirstLogProgress(SimMicros t) {
    node_.spinUntil([this] { return log_complete_us_ >= 0 || control_stop_; },
                    kFirstLogProgressWaitS);
    if (stopping()) return false;
    if (log_complete_us_ < 0) {
      logger_silent_ = true;
      spdlog::warn(
          "processes.logger.enabled, but no LOG_PROGRESS within {:.1f} s of wall time at sim time "
          "{}: running without logger flow control until a logger reports (no logger running? "
          "then set processes.logger.enabled=false)",
          kFirstLogProgressWaitS, formatSim(t));
    }
    return true;
  }

  // End of a lockstep run: stay until the logger has everything up to the last truth instant.
  void waitForLoggerAtEnd() {
    const SimMicros end_us = last_truth_us_;
    const bool drained = node_.spinUntil(
        [this, end_us] { return log_complete_us_ >= end_us || control_stop_; },
        kLoggerDrainTimeoutS);
    if (!drained && !stopping()) {
      spdlog::warn("the logger reported the log complete up to sim time {}, the run ended at {}: "
                   "the log may miss the end",
                   formatSim(log_complete_us_), formatSim(end_us));
    }
  }

  bool waitFor(const std::function<bool()>& ready, const std::string& what, SimMicros t,
               bool request) {
    if (ready()) return true;
    const double start_s = monotonicNow();
    double next_request_s = start_s + kFirstRequestAfterS;
    double next_warn_s = start_s + kStallWarnIntervalS;
    bool stalled = false;
    while (!ready()) {
      if (stopping()) return false;
      const double now_s = monotonicNow();
      if (now_s - start_s > params_.lockstep_timeout_s) {
        spdlog::error(
            "lockstep timeout: waited {:.1f} s (run.lockstep_timeout) at sim time {} for {}",
            now_s - start_s, formatSim(t), what);
        node_.setState(heartbeat_t::STATE_ERROR, "timed out waiting for " + what);
        return false;
      }
      if (request && now_s >= next_request_s) {
        // The last message of a stream being lost shows no gap: ask for anything after what we
        // have; before any command was seen there is no stream yet, so ask from the start.
        if (!node_.requestMissing(channels::kActuatorCmd))
          node_.requestResend(channels::kActuatorCmd, 0, -1);
        next_request_s = now_s + kRequestIntervalS;
      }
      if (now_s >= next_warn_s) {
        spdlog::warn("STALLED at sim time {}: waiting {:.0f} s for {}", formatSim(t),
                     now_s - start_s, what);
        node_.setState(heartbeat_t::STATE_STALLED, "waiting for " + what);
        stalled = true;
        next_warn_s += kStallWarnIntervalS;
      }
      node_.spinOnce(std::min(kFirstRequestAfterS, std::max(0.0, next_request_s - now_s)));
    }
    if (stalled) node_.setState(heartbeat_t::STATE_RUNNING);
    return true;
  }

  bool waitWhilePaused() {
    node_.setState(heartbeat_t::STATE_PAUSED, "paused at " + formatSim(model_.timeUs()));
    while (paused_ && !stopping()) node_.spinOnce(kPauseSpinS);
    node_.setState(heartbeat_t::STATE_RUNNING);
    anchorClock();  // realtime: continue from now, do not catch up the paused interval
    return !stopping();
  }

  // ------------------------------------------------------------------------------ realtime

  void anchorClock() {
    anchor_wall_s_ = monotonicNow();
    anchor_sim_us_ = model_.timeUs();
  }

  // Serves the bus until CLOCK_MONOTONIC reaches the absolute deadline of sim time t.
  bool paceTo(SimMicros t) {
    const double deadline_s = anchor_wall_s_ + microsToSeconds(t - anchor_sim_us_);
    double now_s = monotonicNow();
    if (now_s - deadline_s > kMaxLagS) {
      spdlog::warn("realtime: {:.3f} s behind the wall clock at sim time {}: re-anchoring",
                   now_s - deadline_s, formatSim(t));
      anchor_wall_s_ = now_s - microsToSeconds(t - anchor_sim_us_);
      return true;
    }
    while (now_s < deadline_s) {
      if (stopping()) return false;
      node_.spinOnce(deadline_s - now_s);
      now_s = monotonicNow();
    }
    return !stopping();
  }

  // ------------------------------------------------------------------------------ outputs

  void publishTruth() {
    const attitude_truth_t msg = truthToMessage(model_.truth());
    const std::string problem = firstContractViolation(msg);
    if (!problem.empty()) {
      // The model keeps its state finite; if that ever fails, say so loudly and publish nothing
      // rather than poison every consumer.
      node_.setState(heartbeat_t::STATE_ERROR, "truth invalid: " + problem);
      spdlog::error("not publishing invalid truth at {}: {}", formatSim(msg.header.sim_utime),
                    problem);
      return;
    }
    node_.publish(channels::kAttTruth, msg);
    node_.setSimUtime(msg.header.sim_utime);
    last_truth_us_ = msg.header.sim_utime;
    ++truth_published_;
  }

  void maybeCheckpoint(SimMicros t) {
    if (run_dir_.empty() || params_.checkpoint_interval_us <= 0) return;
    if (t % params_.checkpoint_interval_us != 0 || t == resumed_at_us_) return;
    Checkpoint checkpoint;
    checkpoint.state = model_.state();
    checkpoint.active_command_valid_from = active_valid_from_us_;
    checkpoint.last_command_instant_seen = last_instant_seen_us_;
    if (mode_ == ClockMode::Realtime) {
      // Off the pacing thread. One write at a time: if the previous one (a checkpoint interval
      // of wall time ago) still runs, the disk is stuck and this one is skipped, said once.
      if (checkpoint_busy_.load()) {
        if (!checkpoint_skip_said_) {
          spdlog::warn("checkpoint at {} skipped: the previous checkpoint is still being written",
                       formatSim(t));
          checkpoint_skip_said_ = true;
        }
        return;
      }
      finishCheckpointWrite();
      checkpoint_busy_.store(true);
      checkpoint_writer_ = std::thread([this, path = checkpointPath(), checkpoint, t] {
        try {
          writeCheckpoint(path, checkpoint);
        } catch (const std::exception& error) {
          spdlog::error("checkpoint at {} failed: {}", formatSim(t), error.what());
        }
        checkpoint_busy_.store(false);
      });
      return;
    }
    try {
      writeCheckpoint(checkpointPath(), checkpoint);
    } catch (const std::exception& error) {
      spdlog::error("checkpoint at {} failed: {}", formatSim(t), error.what());
    }
  }

  void finishCheckpointWrite() {
    if (checkpoint_writer_.joinable()) checkpoint_writer_.join();
  }

  static std::string formatSim(SimMicros t) { return fmt::format("{:.6f} s", microsToSeconds(t)); }

  DynamicsProcessParams params_;
  ClockMode mode_;
  LcmNode& node_;
  RigidBodyModel model_;
  std::string run_dir_;
  ActuatorCommand zero_command_;

  std::map<SimMicros, ActuatorCommand> pending_commands_;  // by valid_from, not yet applied
  SimMicros active_valid_from_us_ = -1;  // valid_from of the command held now; -1: none yet
  SimMicros last_instant_seen_us_ = -1;  // newest valid_from received (valid or rejected)
  bool watchdog_tripped_ = false;
  SimMicros log_complete_us_ = -1;  // newest LOG_PROGRESS.complete_sim_utime; -1: none seen
  bool logger_silent_ = false;      // no LOG_PROGRESS in the first window: flow control off
  SimMicros run_start_us_ = 0;      // sim time run() started at (0, or the resumed checkpoint)
  SimMicros last_truth_us_ = -1;    // sim time of the newest truth published
  bool paused_ = false;
  bool control_stop_ = false;
  SimMicros step_target_us_ = -1;  // SIM_CONTROL step: pause again at this sim time
  SimMicros resumed_at_us_ = -1;
  double anchor_wall_s_ = 0.0;  // [s] monotonic wall time of sim time anchor_sim_us_
  SimMicros anchor_sim_us_ = 0;
  std::int64_t truth_published_ = 0;
  std::thread checkpoint_writer_;             // realtime: writes the newest checkpoint
  std::atomic<bool> checkpoint_busy_{false};  // checkpoint_writer_ has not finished yet
  bool checkpoint_skip_said_ = false;
};

}  // namespace
}  // namespace attsim::dynamics

namespace {
int runMain(int argc, char** argv) {
  using namespace attsim;
  CLI::App app{
      "attsim-dynamics: rigid body + reaction wheels + disturbances; publishes ATT_TRUTH, applies "
      "ACTUATOR_CMD, owns simulation time"};
  NodeOptions options;
  addNodeOptions(app, options);
  double duration_s = -1.0;
  bool resume = false;
  app.add_option("--duration", duration_s, "simulation seconds to run (default: run.duration)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--resume", resume, "continue from the last checkpoint in --run-dir");
  CLI11_PARSE(app, argc, argv);
  setupLogging(dynamics::kProcessName, options.log_level);

  dynamics::DynamicsProcessParams params;
  std::string scenario_url, scenario_prefix;
  try {
    const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
    params = dynamics::dynamicsProcessParamsFromScenario(scenario);
    scenario_url = scenario.getString("run.lcm_url");
    scenario_prefix = scenario.getString("run.prefix");
  } catch (const ScenarioError& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return kConfigErrorExitCode;
  }
  const ClockMode mode = parseClockMode(options.clock.empty() ? params.clock : options.clock);
  SimMicros end_us = params.duration_us;
  if (duration_s >= 0.0) end_us = secondsToMicros(duration_s);
  if (resume && options.run_dir.empty()) {
    std::fprintf(stderr, "--resume needs --run-dir (where the checkpoint is)\n");
    return kConfigErrorExitCode;
  }
  if (!options.run_dir.empty()) std::filesystem::create_directories(options.run_dir);
  // A restart (the launcher passes --instance 1 + restarts) continues from the checkpoint of the
  // run it replaces instead of starting the simulation over at t = 0 (issue 10 item 1).
  if (!resume && options.instance > 1 && !options.run_dir.empty() &&
      std::filesystem::exists(std::filesystem::path(options.run_dir) /
                              dynamics::kCheckpointFileName)) {
    resume = true;
  }
  if (options.lcm_url.empty()) options.lcm_url = scenario_url;
  if (options.prefix.empty()) options.prefix = scenario_prefix;

  NodeConfig config = nodeConfigFrom(options, dynamics::kProcessName);
  config.history_depth = std::max(config.history_depth, dynamics::kTruthHistoryDepth);
  config.kernel_channel_filter = true;  // every subscription through LcmNode (issue 9)
  // Lockstep payloads must not depend on the wall clock, the publisher id included (protocol.md).
  if (mode == ClockMode::Lockstep) config.publisher_id = options.instance;
  if (mode == ClockMode::Realtime) {
    // At SCHED_FIFO (attsim run --realtime-priority) every process of the run starts at the same
    // priority; the dynamics paces the run (everything else waits on its truth) and wakes every
    // step, so it goes one above the rest (rate-monotonic), before LCM's thread is created.
    if (const std::string problem = raiseFifoPriority(1); !problem.empty()) {
      spdlog::warn("{}", problem);
    }
  }
  try {
    LcmNode node(config);
    dynamics::DynamicsProcess process(params, mode, node, options.run_dir);
    if (resume && !process.resume()) return static_cast<int>(dynamics::ExitCode::kFailure);
    spdlog::info("{} clock, step {} us, truth every {} us, controller {}, until sim {:.3f} s{}",
                 toString(mode), params.model.stepUs(), params.truth_period_us,
                 params.controller_enabled ? "enabled" : "disabled", microsToSeconds(end_us),
                 mode == ClockMode::Realtime ? ", " + describeScheduling() : std::string());
    return static_cast<int>(process.run(end_us));
  } catch (const NodeError& error) {
    spdlog::error("{}", error.what());
    return static_cast<int>(dynamics::ExitCode::kFailure);
  } catch (const std::exception& error) {
    spdlog::error("fatal: {}", error.what());
    return static_cast<int>(dynamics::ExitCode::kFailure);
  }
}
}  // namespace

int main(int argc, char** argv) {
  try {
    return runMain(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "attsim-dynamics: fatal: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "attsim-dynamics: fatal: unknown exception\n");
  }
  return 1;
}
