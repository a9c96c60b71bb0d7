#include "tools/run_launcher.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/log_progress_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/scenario.hpp"
#include "tools/run_isolation.hpp"
#include "tools/run_summary.hpp"
#include "tools/supervisor.hpp"

namespace attsim::tools {

namespace {

namespace fs = std::filesystem;

constexpr const char* kClockOwner = "dynamics";  // processes key of the sim-time owner
constexpr const char* kLoggerName = "logger";
constexpr double kMicrosPerSecond = 1e6;
// A run that makes no sim-time progress for the lockstep timeout plus this margin has stalled
// for good: the participants' own timeout (run.lockstep_timeout) should have ended it first.
constexpr double kStallMarginS = 10.0;
// How long the logger may take after the end to report the last truth instant on disk.
constexpr double kLoggerDrainTimeoutS = 10.0;
// Wall time with no new truth, one truth period before the end, after which the run is over.
constexpr double kFinalInstantWaitS = 2.0;
constexpr double kTtyProgressPeriodS = 0.2;
constexpr double kPlainProgressPeriodS = 5.0;

std::atomic<int> g_stop_signal{0};
void onStopSignal(int signal_number) { g_stop_signal.store(signal_number); }

std::string utcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y%m%dT%H%M%SZ", &tm);
  return buffer;
}

std::string formatDouble(double value) {
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

struct HeartbeatTally {
  std::optional<heartbeat_t> last;
  std::int64_t count = 0;
  double rate_sum_hz = 0.0;  // over RUNNING heartbeats with a rate
  std::int64_t rate_samples = 0;
  double jitter_p99_max_us = 0.0;
  double jitter_max_us = 0.0;
  std::map<std::string, std::int64_t> states;  // heartbeats per state name
};

const char* stateName(std::int8_t state) {
  switch (state) {
    case heartbeat_t::STATE_STARTING:
      return "starting";
    case heartbeat_t::STATE_RUNNING:
      return "running";
    case heartbeat_t::STATE_STALLED:
      return "stalled";
    case heartbeat_t::STATE_PAUSED:
      return "paused";
    case heartbeat_t::STATE_STOPPING:
      return "stopping";
    case heartbeat_t::STATE_ERROR:
      return "error";
    default:
      return "unknown";
  }
}

struct HeartbeatSink {
  std::function<void(const heartbeat_t&)> handler;
  static void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/,
                        HeartbeatSink* sink) {
    heartbeat_t hb;
    try {
      if (hb.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    } catch (const std::exception&) {
      return;  // corrupt length field
    }
    sink->handler(hb);
  }
};

struct ResolvedProcess {
  std::string name;
  std::vector<std::string> command;  // as in the scenario
  std::string program;               // resolved path of command[0]
  RestartPolicy restart = RestartPolicy::OnFailure;
  int max_restarts = 3;
};

// Reads the enabled processes; throws ScenarioError naming the key.
std::vector<ResolvedProcess> resolveProcesses(const Scenario& scenario) {
  std::vector<ResolvedProcess> out;
  for (const auto& name : scenario.keys("processes")) {
    const std::string key = "processes." + name;
    if (scenario.has(key + ".enabled") && !scenario.getBool(key + ".enabled")) continue;
    ResolvedProcess process;
    process.name = name;
    process.command = scenario.getStringList(key + ".command");
    if (process.command.empty()) {
      throw ScenarioError(scenario.sourceName() + ": " + key + ".command: must name a program");
    }
    process.program = resolveProgram(process.command[0]);
    if (process.program.empty()) {
      throw ScenarioError(scenario.sourceName() + ": " + key + ".command: program '" +
                          process.command[0] +
                          "' not found (looked next to attsim, then on PATH)");
    }
    if (scenario.has(key + ".restart")) {
      try {
        process.restart = parseRestartPolicy(scenario.getString(key + ".restart"));
      } catch (const std::invalid_argument& e) {
        throw ScenarioError(scenario.sourceName() + ": " + key + ".restart: " + e.what());
      }
    }
    if (scenario.has(key + ".max_restarts")) {
      process.max_restarts = static_cast<int>(scenario.getInt(key + ".max_restarts"));
    }
    out.push_back(std::move(process));
  }
  return out;
}

std::vector<ScheduleSegment> scheduleSegments(const Scenario& scenario, double duration_s) {
  std::vector<ScheduleSegment> segments;
  if (!scenario.has("controller.schedule")) return segments;
  const YAML::Node schedule = scenario.node("controller.schedule");
  for (std::size_t i = 0; i < schedule.size(); ++i) {
    ScheduleSegment segment;
    segment.start_s = schedule[i]["at"].as<double>();
    segment.verb = schedule[i]["verb"].as<std::string>();
    segments.push_back(segment);
  }
  for (std::size_t i = 0; i < segments.size(); ++i) {
    segments[i].end_s = i + 1 < segments.size() ? segments[i + 1].start_s : duration_s;
  }
  segments.erase(std::remove_if(segments.begin(), segments.end(),
                                [&](const ScheduleSegment& s) { return s.start_s >= duration_s; }),
                 segments.end());
  for (auto& segment : segments) segment.end_s = std::min(segment.end_s, duration_s);
  return segments;
}

class Progress {
 public:
  Progress(const std::string& mode, double duration_s)
      : duration_s_(duration_s),
        tty_(mode == "tty" || (mode == "auto" && ::isatty(STDOUT_FILENO) == 1)),
        enabled_(mode != "none") {}

  void update(double sim_s, double rtf, const std::string& states, bool force = false) {
    if (!enabled_) return;
    const double now = monotonicNow();
    if (!force && now - last_s_ < (tty_ ? kTtyProgressPeriodS : kPlainProgressPeriodS)) return;
    last_s_ = now;
    const double fraction = duration_s_ > 0 ? std::clamp(sim_s / duration_s_, 0.0, 1.0) : 0.0;
    char head[160];
    std::snprintf(head, sizeof head, "%5.1f%%  sim %.1f/%.1f s  RTF %.2f", 100.0 * fraction, sim_s,
                  duration_s_, rtf);
    if (tty_) {
      constexpr int kBarWidth = 24;
      const int filled = static_cast<int>(fraction * kBarWidth);
      std::string bar = "[" + std::string(static_cast<std::size_t>(filled), '#') +
                        std::string(static_cast<std::size_t>(kBarWidth - filled), '.') + "]";
      std::cout << "\r\033[K" << bar << " " << head << "  " << states << std::flush;
      dirty_ = true;
    } else {
      std::cout << "attsim run: " << head << "  " << states << std::endl;
    }
  }
  // Ends the live line so that a normal line can follow.
  void breakLine() {
    if (tty_ && dirty_) std::cout << "\n";
    dirty_ = false;
  }

 private:
  double duration_s_;
  bool tty_;
  bool enabled_;
  double last_s_ = -1e300;
  bool dirty_ = false;
};

void say(Progress& progress, const std::string& line) {
  progress.breakLine();
  std::cout << "attsim run: " << line << std::endl;
}

}  // namespace

int runSimulation(const RunOptions& options) {
  // 1. Scenario and processes: every error before anything starts.
  std::vector<std::string> sets = options.sets;
  if (options.duration_s >= 0.0) sets.push_back("run.duration=" + formatDouble(options.duration_s));
  if (!options.clock.empty()) sets.push_back("run.clock=" + options.clock);
  std::optional<Scenario> scenario_holder;
  std::vector<ResolvedProcess> resolved;
  try {
    scenario_holder.emplace(Scenario::load(options.scenario_file, sets));
    resolved = resolveProcesses(*scenario_holder);
  } catch (const ScenarioError& e) {
    std::cerr << "attsim run: " << e.what() << std::endl;
    return kConfigErrorExitCode;
  }
  const Scenario& scenario = *scenario_holder;
  const double duration_s = scenario.getDouble("run.duration");
  const std::string clock = scenario.getString("run.clock");
  const std::string prefix = scenario.getString("run.prefix");
  const double lockstep_timeout_s = scenario.getDouble("run.lockstep_timeout");
  const auto duration_us = static_cast<std::int64_t>(std::llround(duration_s * kMicrosPerSecond));
  const auto truth_period_us = static_cast<std::int64_t>(
      std::llround(kMicrosPerSecond / scenario.getDouble("run.truth_rate_hz")));
  const bool has_dynamics = std::any_of(resolved.begin(), resolved.end(),
                                        [](const auto& p) { return p.name == kClockOwner; });
  const bool has_logger = std::any_of(resolved.begin(), resolved.end(),
                                      [](const auto& p) { return p.name == kLoggerName; });

  // 2. Isolation, while still single-threaded.
  if (options.isolated) {
    std::string error;
    if (!enterPrivateNetworkNamespace(&error)) {
      std::cerr << "attsim run: --isolated: " << error << std::endl;
      return kRunFailedExitCode;
    }
  }

  // 3. Run directory.
  const fs::path run_dir = fs::absolute(
      options.out_dir.empty() ? fs::path("runs") / utcTimestamp() : fs::path(options.out_dir));
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) {
    std::cerr << "attsim run: cannot create " << run_dir << ": " << ec.message() << std::endl;
    return kRunFailedExitCode;
  }
  const fs::path scenario_path = run_dir / "scenario.yaml";
  {
    std::ofstream out(scenario_path);
    out << scenario.toYaml();
    if (!out) {
      std::cerr << "attsim run: cannot write " << scenario_path << std::endl;
      return kRunFailedExitCode;
    }
  }
  {
    // attsim cmd --run-dir finds the run (and its namespace, when isolated) through this.
    std::ofstream out(run_dir / "launcher.json");
    out << nlohmann::json{{"pid", ::getpid()}, {"isolated", options.isolated}}.dump() << "\n";
  }

  ::signal(SIGINT, onStopSignal);
  ::signal(SIGTERM, onStopSignal);
  ::signal(SIGHUP, onStopSignal);
  ::signal(SIGPIPE, SIG_IGN);

  // 4. Bus and processes. The launcher's own node logs only warnings: its info lines (new
  // publishers) would break the progress display.
  setupLogging("attsim-run", options.log_level);
  NodeConfig node_config;
  node_config.process_name = "attsim-run";
  node_config.lcm_url = scenario.getString("run.lcm_url");
  node_config.prefix = prefix;
  node_config.install_signal_handlers = false;
  node_config.serve_resend_requests = false;
  std::optional<LcmNode> node_holder;
  try {
    node_holder.emplace(node_config);
  } catch (const NodeError& e) {
    std::cerr << "attsim run: " << e.what() << std::endl;
    return kRunFailedExitCode;
  }
  LcmNode& node = *node_holder;
  const std::string url = node.url();

  Supervisor supervisor;
  for (const auto& process : resolved) {
    ProcessSpec spec;
    spec.name = process.name;
    spec.argv = process.command;
    spec.argv[0] = process.program;
    for (const std::string& arg : {std::string("--scenario"), scenario_path.string(),
                                   std::string("--clock"), clock, std::string("--run-dir"),
                                   run_dir.string(), std::string("--lcm-url"), url}) {
      spec.argv.push_back(arg);
    }
    if (!prefix.empty()) {
      spec.argv.push_back("--prefix");
      spec.argv.push_back(prefix);
    }
    spec.restart = process.restart;
    spec.max_restarts = process.max_restarts;
    spec.log_path = (run_dir / (process.name + ".log")).string();
    supervisor.add(std::move(spec));
  }

  std::map<std::string, HeartbeatTally> heartbeats;  // by process key
  std::map<pid_t, std::string> pid_names;
  std::int64_t sim_utime = -1;  // latest truth instant seen
  std::int64_t log_complete_utime = -1;
  // HEARTBEAT is read raw, not through LcmNode's sequencing: in lockstep every process's
  // publisher_id is its --instance (1 for all), so the heartbeats of different processes would
  // share one (channel, publisher_id) stream and be dropped as duplicates. They are told apart
  // by pid instead.
  HeartbeatSink heartbeat_sink;
  heartbeat_sink.handler = [&](const heartbeat_t& hb) {
    const ProcessState* process = supervisor.findByPid(hb.pid);
    if (process == nullptr) return;
    HeartbeatTally& tally = heartbeats[process->spec.name];
    tally.last = hb;
    ++tally.count;
    ++tally.states[stateName(hb.state)];
    if (hb.state == heartbeat_t::STATE_RUNNING && hb.rate_hz > 0.0) {
      tally.rate_sum_hz += hb.rate_hz;
      ++tally.rate_samples;
    }
    tally.jitter_p99_max_us = std::max(tally.jitter_p99_max_us, hb.jitter_p99_us);
    tally.jitter_max_us = std::max(tally.jitter_max_us, hb.jitter_max_us);
    if (process->spec.name == kClockOwner) sim_utime = std::max(sim_utime, hb.sim_utime);
  };
  node.lcm().subscribeFunction(node.channelName("HEARTBEAT"), &HeartbeatSink::onMessage,
                               &heartbeat_sink);
  node.subscribe<attitude_truth_t>("ATT_TRUTH", [&](const attitude_truth_t& truth, const RxInfo&) {
    sim_utime = std::max(sim_utime, truth.header.sim_utime);
  });
  node.subscribe<log_progress_t>("LOG_PROGRESS", [&](const log_progress_t& msg, const RxInfo&) {
    log_complete_utime = std::max(log_complete_utime, msg.complete_sim_utime);
  });

  Progress progress(options.progress, duration_s);
  std::vector<nlohmann::json> events;
  const double wall_start_s = monotonicNow();
  auto record = [&](const std::string& text) {
    events.push_back({{"wall_s", monotonicNow() - wall_start_s}, {"event", text}});
    say(progress, text);
  };
  auto handleEvents = [&] {
    for (const auto& event : supervisor.poll()) {
      std::string text = event.name + " (pid " + std::to_string(event.exit.pid) + ") " +
                         event.exit.describe();
      if (event.restarted) {
        const ProcessState* p = supervisor.find(event.name);
        text += "; restarted as instance " + std::to_string(p->instance) + " (pid " +
                std::to_string(p->pid) + ", restart " + std::to_string(p->restarts) + "/" +
                std::to_string(p->spec.max_restarts) + ")";
      } else if (!event.start_error.empty()) {
        text += "; restart failed: " + event.start_error;
      } else if (const ProcessState* p = supervisor.find(event.name); p->gave_up) {
        text += "; not restarted (restart: " + std::string(restartPolicyName(p->spec.restart)) +
                ", restarts " + std::to_string(p->restarts) + "/" +
                std::to_string(p->spec.max_restarts) + ")";
      }
      record(text);
    }
  };
  auto hasHeartbeat = [&](const std::string& name) {
    const ProcessState* p = supervisor.find(name);
    if (p == nullptr || !p->running()) return false;
    const auto it = heartbeats.find(name);
    return it != heartbeats.end() && it->second.last && it->second.last->pid == p->pid;
  };
  auto anyGaveUp = [&]() -> const ProcessState* {
    for (const auto& p : supervisor.processes()) {
      if (p.gave_up) return &p;
    }
    return nullptr;
  };
  std::string states_line;
  auto statesLine = [&] {
    std::string out;
    for (const auto& p : supervisor.processes()) {
      std::string state = "-";
      if (!p.running()) {
        state = p.gave_up ? "FAILED" : (p.finished ? "done" : "down");
      } else if (const auto it = heartbeats.find(p.spec.name);
                 it != heartbeats.end() && it->second.last && it->second.last->pid == p.pid) {
        state = stateName(it->second.last->state);
      } else {
        state = "starting";
      }
      out += p.spec.name + ":" + state;
      if (p.restarts > 0) out += "(r" + std::to_string(p.restarts) + ")";
      out += " ";
    }
    return out;
  };

  std::string status = "complete";
  std::string reason;
  auto waitForHeartbeats = [&](const std::vector<std::string>& names) {
    const double deadline = monotonicNow() + options.startup_timeout_s;
    while (true) {
      handleEvents();
      if (g_stop_signal.load() != 0) return false;
      if (const ProcessState* p = anyGaveUp()) {
        status = "failed";
        reason = p->spec.name + " failed during start-up (see " + p->spec.log_path + ")";
        return false;
      }
      const bool all = std::all_of(names.begin(), names.end(), hasHeartbeat);
      if (all) return true;
      if (monotonicNow() > deadline) {
        std::string missing;
        for (const auto& name : names) {
          if (!hasHeartbeat(name)) missing += (missing.empty() ? "" : ", ") + name;
        }
        status = "failed";
        reason = "no HEARTBEAT within " + formatDouble(options.startup_timeout_s) + " s from " +
                 missing;
        return false;
      }
      node.spinOnce(0.05);
    }
  };

  say(progress, "run directory " + run_dir.string() + " (" + clock + ", " +
                    formatDouble(duration_s) + " s, LCM " + url +
                    (options.isolated ? ", isolated" : "") + ")");
  std::vector<std::string> first_wave;
  for (const auto& p : resolved) {
    if (p.name != kClockOwner) first_wave.push_back(p.name);
  }
  bool started = true;
  for (const auto& name : first_wave) {
    std::string error;
    if (!supervisor.start(name, &error)) {
      status = "failed";
      reason = "cannot start " + name + ": " + error;
      started = false;
      break;
    }
  }
  started = started && waitForHeartbeats(first_wave);
  if (started && has_dynamics) {
    std::string error;
    if (!supervisor.start(kClockOwner, &error)) {
      status = "failed";
      reason = "cannot start dynamics: " + error;
      started = false;
    } else {
      started = waitForHeartbeats({kClockOwner});
    }
  }
  if (started) say(progress, "all processes up; simulation running");

  // 5. Supervise until the end.
  const double sim_start_wall_s = monotonicNow();
  double last_progress_wall_s = sim_start_wall_s;
  std::int64_t last_progress_sim = sim_utime;
  const double stall_limit_s = lockstep_timeout_s + kStallMarginS;
  auto realTimeFactor = [&] {
    const double wall = monotonicNow() - sim_start_wall_s;
    return wall > 0 && sim_utime > 0 ? static_cast<double>(sim_utime) / kMicrosPerSecond / wall
                                     : 0.0;
  };
  while (started) {
    node.spinOnce(0.05);
    handleEvents();
    if (const int sig = g_stop_signal.load(); sig != 0) {
      status = "interrupted";
      reason = std::string("SIG") + sigabbrev_np(sig);
      break;
    }
    if (sim_utime >= duration_us) break;
    // A dynamics whose last truth instant falls one period short of the duration (it stops
    // before t = duration) and then waits to be stopped: done once nothing more comes.
    if (sim_utime >= duration_us - truth_period_us && sim_utime == last_progress_sim &&
        monotonicNow() - last_progress_wall_s > kFinalInstantWaitS) {
      break;
    }
    const ProcessState* dynamics = supervisor.find(kClockOwner);
    if (dynamics != nullptr && dynamics->finished) break;  // exited 0: its run is over
    if (const ProcessState* p = anyGaveUp()) {
      status = "failed";
      reason = p->spec.name + " failed: " +
               (p->exits.empty() ? std::string("?") : p->exits.back().describe()) + " (see " +
               p->spec.log_path + ")";
      break;
    }
    if (!has_dynamics && !supervisor.anyRunning()) break;
    const double now = monotonicNow();
    if (sim_utime != last_progress_sim) {
      last_progress_sim = sim_utime;
      last_progress_wall_s = now;
    } else if (now - last_progress_wall_s > stall_limit_s) {
      status = "failed";
      reason = "no simulation progress for " + formatDouble(stall_limit_s) + " s of wall time";
      break;
    }
    progress.update(static_cast<double>(std::max<std::int64_t>(sim_utime, 0)) / kMicrosPerSecond,
                    realTimeFactor(), statesLine());
  }
  const double sim_end_wall_s = monotonicNow();
  const double rtf = realTimeFactor();
  progress.update(static_cast<double>(std::max<std::int64_t>(sim_utime, 0)) / kMicrosPerSecond,
                  rtf, statesLine(), true);
  progress.breakLine();

  // 6. Let the logger catch up, then stop: the dynamics first (nothing new is produced), the
  // logger last (it records everything the others said on their way out).
  supervisor.beginStopping();
  const ProcessState* logger = supervisor.find(kLoggerName);
  if (status != "interrupted" && has_logger && logger != nullptr && logger->running() &&
      sim_utime >= 0) {
    const std::int64_t target = sim_utime;
    node.spinUntil([&] { return log_complete_utime >= target || g_stop_signal.load() != 0; },
                   kLoggerDrainTimeoutS);
    if (log_complete_utime < target) {
      record("logger reported " + formatDouble(static_cast<double>(log_complete_utime) / 1e6) +
             " s complete, truth reached " + formatDouble(static_cast<double>(target) / 1e6) +
             " s: the log may miss the end");
    }
  }
  std::vector<std::string> first_to_stop;
  if (supervisor.find(kClockOwner) != nullptr) first_to_stop.push_back(kClockOwner);
  supervisor.stop(first_to_stop, options.stop_grace_s);
  std::vector<std::string> others;
  for (const auto& p : supervisor.processes()) {
    if (p.spec.name != kClockOwner && p.spec.name != kLoggerName) others.push_back(p.spec.name);
  }
  supervisor.stop(others, options.stop_grace_s);
  supervisor.stop({kLoggerName}, options.stop_grace_s);
  node.spinOnce(0.0);  // last heartbeats (STOPPING) for the tally

  // 7. Summary.
  nlohmann::json summary;
  summary["status"] = status;
  if (!reason.empty()) summary["reason"] = reason;
  summary["run_dir"] = run_dir.string();
  summary["scenario"] = scenario.sourceName();
  summary["clock"] = clock;
  summary["isolated"] = options.isolated;
  summary["lcm_url"] = url;
  summary["prefix"] = prefix;
  summary["seed"] = scenario.getInt("run.seed");
  summary["duration_s"] = duration_s;
  summary["sim_time_reached_s"] =
      static_cast<double>(std::max<std::int64_t>(sim_utime, 0)) / kMicrosPerSecond;
  summary["wall_time_s"] = sim_end_wall_s - sim_start_wall_s;
  summary["real_time_factor"] = rtf;
  summary["events"] = events;
  int total_restarts = 0;
  nlohmann::json& processes_json = summary["processes"];
  processes_json = nlohmann::json::object();
  for (const auto& p : supervisor.processes()) {
    total_restarts += p.restarts;
    nlohmann::json entry;
    entry["command"] = p.spec.argv;
    entry["restart"] = restartPolicyName(p.spec.restart);
    entry["max_restarts"] = p.spec.max_restarts;
    entry["restarts"] = p.restarts;
    entry["instances"] = p.instance;
    entry["gave_up"] = p.gave_up;
    entry["log"] = p.spec.log_path;
    nlohmann::json exits = nlohmann::json::array();
    for (const auto& exit : p.exits) {
      exits.push_back({{"pid", exit.pid},
                       {"instance", exit.instance},
                       {"result", exit.describe()},
                       {"during_stop", exit.during_stop}});
    }
    entry["exits"] = exits;
    if (const auto it = heartbeats.find(p.spec.name); it != heartbeats.end() && it->second.last) {
      const HeartbeatTally& t = it->second;
      const heartbeat_t& hb = *t.last;
      entry["heartbeats"] = t.count;
      entry["heartbeat_states"] = t.states;
      entry["configured_rate_hz"] = hb.configured_rate_hz;
      entry["mean_rate_hz"] =
          t.rate_samples > 0 ? t.rate_sum_hz / static_cast<double>(t.rate_samples) : 0.0;
      entry["jitter_p99_us_max"] = t.jitter_p99_max_us;
      entry["jitter_max_us"] = t.jitter_max_us;
      entry["msgs_in"] = hb.msgs_in;
      entry["msgs_out"] = hb.msgs_out;
      entry["decode_errors"] = hb.decode_errors;
      entry["rejected"] = hb.rejected;
      entry["seq_gaps"] = hb.seq_gaps;
      entry["last_state"] = stateName(hb.state);
      entry["last_note"] = hb.note;
      entry["sim_time_s"] = static_cast<double>(hb.sim_utime) / kMicrosPerSecond;
    } else {
      entry["heartbeats"] = 0;
    }
    processes_json[p.spec.name] = entry;
  }
  summary["restarts"] = total_restarts;
  const fs::path log_path = run_dir / "log.lcm";
  if (fs::exists(log_path)) {
    summary["log"] = log_path.string();
    summary["log_summary"] =
        summarizeLog(log_path.string(), prefix, scheduleSegments(scenario, duration_s));
  } else {
    summary["log"] = nullptr;
  }
  const fs::path summary_path = run_dir / "summary.json";
  {
    std::ofstream out(summary_path);
    out << summary.dump(2) << "\n";
  }

  std::ostringstream line;
  line << status << (reason.empty() ? "" : " (" + reason + ")") << ": sim "
       << summary["sim_time_reached_s"].get<double>() << " s in "
       << summary["wall_time_s"].get<double>() << " s wall, RTF " << rtf << ", restarts "
       << total_restarts;
  say(progress, line.str());
  say(progress, "scenario " + scenario_path.string());
  say(progress, "log      " + (fs::exists(log_path) ? log_path.string() : "(none)"));
  say(progress, "summary  " + summary_path.string());
  if (status == "complete") return 0;
  if (status == "interrupted") return kRunInterruptedExitCode;
  return kRunFailedExitCode;
}

}  // namespace attsim::tools
