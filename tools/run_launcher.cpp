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
#include <set>
#include <sstream>

#include "attsim/heartbeat_t.hpp"
#include "attsim/log_progress_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "core/channels.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/scenario.hpp"
#include "tools/cpu_layout.hpp"
#include "tools/report_builder.hpp"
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
// [-] LOG_PROGRESS reports LCM may queue for the launcher (only the newest one is used).
constexpr int kProgressQueueCapacity = 16;
constexpr double kTtyProgressPeriodS = 0.2;
constexpr double kPlainProgressPeriodS = 5.0;

std::atomic<int> g_stop_signal{0};
void onStopSignal(int signal_number) {
  g_stop_signal.store(signal_number);
}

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
                          process.command[0] + "' not found (looked next to attsim, then on PATH)");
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

// Fleet relay (see runSimulation): raw bytes, so nothing is re-encoded or re-sequenced.
struct FleetRelay {
  lcm::LCM* lcm = nullptr;
  std::vector<std::string> prefixes;  // full channel prefix of every spacecraft
  static void onLogProgress(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/,
                            FleetRelay* self) {
    for (const std::string& prefix : self->prefixes) {
      self->lcm->publish(prefix + channels::kLogProgress, rbuf->data, rbuf->data_size);
    }
  }
  static void onResend(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/,
                       FleetRelay* self) {
    resend_request_t request;
    try {
      if (request.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    } catch (const std::exception&) {
      return;
    }
    // The longest matching prefix owns the channel (SC1_ and SC10_ may both exist).
    const std::string* owner = nullptr;
    for (const std::string& prefix : self->prefixes) {
      if (request.channel.rfind(prefix, 0) == 0 &&
          (owner == nullptr || prefix.size() > owner->size())) {
        owner = &prefix;
      }
    }
    if (owner != nullptr)
      self->lcm->publish(*owner + channels::kResend, rbuf->data, rbuf->data_size);
  }
};

// One spacecraft of the run: its processes, their scenario file and run directory, its channel
// prefix. A run without a fleet has one, unnamed, on run.prefix.
struct Craft {
  std::string name;        // fleet[].name; "" in a one-spacecraft run
  std::string rel_prefix;  // fleet[].prefix ("" in a one-spacecraft run)
  std::string prefix;      // full channel prefix: run.prefix + rel_prefix
  std::optional<Scenario> scenario;
  fs::path dir;            // --run-dir of its processes
  fs::path scenario_path;  // --scenario of its processes
  std::vector<ResolvedProcess> processes;
  std::int64_t seed = 0;
  std::int64_t truth_period_us = 0;
  std::int64_t sim_utime = -1;  // newest simulation time of its dynamics' heartbeats
  bool has_dynamics = false;
  std::string key(const std::string& process) const {
    return name.empty() ? process : name + "." + process;
  }
};

// Maps merge key by key, anything else replaces (the rule of a scenario file over the default).
void mergeOver(YAML::Node base, const YAML::Node& over) {
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    YAML::Node existing = base[key];
    if (existing.IsDefined() && existing.IsMap() && kv.second.IsMap()) {
      mergeOver(existing, kv.second);
    } else {
      base[key] = YAML::Clone(kv.second);
    }
  }
}

// The fleet's spacecraft with their resolved scenarios; empty when the scenario has no fleet.
// Throws ScenarioError naming the fleet item and the key.
std::vector<Craft> resolveFleet(const Scenario& top) {
  std::vector<Craft> crafts;
  const YAML::Node fleet = top.node("fleet");
  const std::string run_prefix = top.getString("run.prefix");
  const std::int64_t seed = top.getInt("run.seed");
  const std::string base_text = top.toYaml();
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    Craft craft;
    craft.name = fleet[i]["name"].as<std::string>();
    craft.rel_prefix = fleet[i]["prefix"].as<std::string>();
    craft.prefix = run_prefix + craft.rel_prefix;
    const std::string where =
        top.sourceName() + ": fleet[" + std::to_string(i) + "] (" + craft.name + ") overrides";
    const YAML::Node overrides = fleet[i]["overrides"];
    if (overrides["run"].IsDefined() && overrides["run"].IsMap()) {
      for (const char* key : {"duration", "clock", "lcm_url", "prefix", "cpu_affinity"}) {
        if (overrides["run"][key].IsDefined()) {
          throw ScenarioError(where + ": key 'run." + key +
                              "' is the whole run's: set it outside the fleet");
        }
      }
    }
    YAML::Node root = YAML::Load(base_text);
    root["fleet"] = YAML::Node(YAML::NodeType::Sequence);
    // Own deterministic noise per spacecraft; the overrides may still set run.seed.
    root["run"]["seed"] = seed + static_cast<std::int64_t>(i);
    mergeOver(root, overrides);
    root["run"]["prefix"] = craft.prefix;
    YAML::Emitter out;
    out << root;
    craft.scenario.emplace(Scenario::loadText(out.c_str(), where));
    craft.seed = craft.scenario->getInt("run.seed");
    crafts.push_back(std::move(craft));
  }
  return crafts;
}

void writeText(const fs::path& path, const std::string& text, bool* ok) {
  std::ofstream out(path);
  out << text;
  if (!out) *ok = false;
}

}  // namespace

int runSimulation(const RunOptions& options) {
  // 1. Scenario, fleet and processes: every error before anything starts.
  std::vector<std::string> sets = options.sets;
  if (options.duration_s >= 0.0) sets.push_back("run.duration=" + formatDouble(options.duration_s));
  if (!options.clock.empty()) sets.push_back("run.clock=" + options.clock);
  std::optional<Scenario> scenario_holder;
  std::vector<Craft> crafts;
  std::optional<ResolvedProcess> logger_process;  // the one logger, shared by every spacecraft
  try {
    scenario_holder.emplace(Scenario::load(options.scenario_file, sets));
    const std::vector<ResolvedProcess> top_processes = resolveProcesses(*scenario_holder);
    for (const auto& p : top_processes) {
      if (p.name == kLoggerName) logger_process = p;
    }
    crafts = resolveFleet(*scenario_holder);
    if (crafts.empty()) {
      Craft single;
      single.prefix = scenario_holder->getString("run.prefix");
      single.scenario.emplace(*scenario_holder);
      single.seed = scenario_holder->getInt("run.seed");
      crafts.push_back(std::move(single));
    }
    for (Craft& craft : crafts) {
      // A spacecraft's own scenario may swap or disable its processes; its logger entry is not
      // used (the run has one logger, from the top-level processes).
      const bool fleet_member = !craft.name.empty();
      for (auto& p : fleet_member ? resolveProcesses(*craft.scenario) : top_processes) {
        if (p.name != kLoggerName) craft.processes.push_back(p);
      }
      craft.has_dynamics = std::any_of(craft.processes.begin(), craft.processes.end(),
                                       [](const auto& p) { return p.name == kClockOwner; });
      craft.truth_period_us = static_cast<std::int64_t>(
          std::llround(kMicrosPerSecond / craft.scenario->getDouble("run.truth_rate_hz")));
    }
  } catch (const ScenarioError& e) {
    std::cerr << "attsim run: " << e.what() << std::endl;
    return kConfigErrorExitCode;
  }
  const Scenario& scenario = *scenario_holder;
  const bool fleet_run = !crafts.front().name.empty();
  const double duration_s = scenario.getDouble("run.duration");
  const std::string clock = scenario.getString("run.clock");
  const std::string prefix = scenario.getString("run.prefix");
  double lockstep_timeout_s = 0.0;
  for (const Craft& craft : crafts) {
    lockstep_timeout_s =
        std::max(lockstep_timeout_s, craft.scenario->getDouble("run.lockstep_timeout"));
  }
  const auto duration_us = static_cast<std::int64_t>(std::llround(duration_s * kMicrosPerSecond));
  const bool has_dynamics =
      std::any_of(crafts.begin(), crafts.end(), [](const Craft& c) { return c.has_dynamics; });
  const bool has_logger = logger_process.has_value();

  // 2. Isolation, while still single-threaded.
  if (options.isolated) {
    std::string error;
    if (!enterPrivateNetworkNamespace(&error)) {
      std::cerr << "attsim run: --isolated: " << error << std::endl;
      return kRunFailedExitCode;
    }
  }

  // 3. Run directory (and one per spacecraft of a fleet), resolved scenarios.
  const fs::path run_dir = fs::absolute(options.out_dir.empty() ? fs::path("runs") / utcTimestamp()
                                                                : fs::path(options.out_dir));
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) {
    std::cerr << "attsim run: cannot create " << run_dir << ": " << ec.message() << std::endl;
    return kRunFailedExitCode;
  }
  const fs::path scenario_path = run_dir / "scenario.yaml";
  // attsim cmd --run-dir finds the run (and its namespace, when isolated) through launcher.json.
  const std::string launcher_json =
      nlohmann::json{{"pid", ::getpid()}, {"isolated", options.isolated}}.dump() + "\n";
  bool written = true;
  writeText(scenario_path, scenario.toYaml(), &written);
  writeText(run_dir / "launcher.json", launcher_json, &written);
  for (Craft& craft : crafts) {
    if (craft.name.empty()) {
      craft.dir = run_dir;
      craft.scenario_path = scenario_path;
      continue;
    }
    craft.dir = run_dir / craft.name;
    craft.scenario_path = craft.dir / "scenario.yaml";
    fs::create_directories(craft.dir, ec);
    writeText(craft.scenario_path, craft.scenario->toYaml(), &written);
    writeText(craft.dir / "launcher.json", launcher_json, &written);
  }
  if (!written || ec) {
    std::cerr << "attsim run: cannot write the run directory " << run_dir << std::endl;
    return kRunFailedExitCode;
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
  node_config.kernel_channel_filter = true;  // every subscription through LcmNode (issue 9)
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
  std::map<std::string, std::size_t> dynamics_craft;  // supervisor key of a dynamics -> craft
  std::vector<std::string> first_wave;                // everything but the dynamics
  std::vector<std::string> dynamics_keys;
  std::vector<std::string> craft_others;  // neither dynamics nor logger: stopped in between
  // run.cpu_affinity (tools/cpu_layout.hpp): each spacecraft's control chain on one CPU that no
  // other attsim run has claimed (held until this launcher exits), the rest off it.
  const std::string cpu_affinity = scenario.getString("run.cpu_affinity");
  std::error_code tmp_ec;
  const fs::path claims_dir = fs::temp_directory_path(tmp_ec);  // $TMPDIR, else /tmp
  CpuClaims cpu_claims(tmp_ec || claims_dir.empty() ? "/tmp" : claims_dir.string());
  CpuLayout cpu_layout;
  std::string cpu_note;  // why auto pinned less than it wanted
  if (parseCpuAffinity(cpu_affinity) == CpuAffinity::Auto) {
    std::vector<std::vector<std::string>> chains;
    std::vector<std::string> others;
    if (logger_process) others.push_back(kLoggerName);
    std::size_t spacecraft = 0;
    for (const Craft& craft : crafts) {
      chains.emplace_back();
      for (const auto& process : craft.processes) {
        const std::string key = craft.key(process.name);
        if (isChainProcess(process.name)) {
          chains.back().push_back(key);
        } else {
          others.push_back(key);
        }
      }
      if (!chains.back().empty()) ++spacecraft;
    }
    const std::vector<int> allowed = allowedCpus();
    const std::size_t wanted = chainCpusWanted(allowed.size(), spacecraft);
    cpu_claims.claimFromEnd(allowed, wanted);
    cpu_layout = planCpuLayout(allowed, cpu_claims.held(), chains, others);
    if (cpu_claims.held().size() < wanted) {
      cpu_note = "other attsim runs hold " + std::to_string(wanted - cpu_claims.held().size()) +
                 " of the " + std::to_string(wanted) + " chain CPUs wanted";
    }
  }
  auto addProcess = [&](const std::string& key, const ResolvedProcess& process,
                        const fs::path& scenario_file, const fs::path& dir,
                        const std::string& channel_prefix) {
    ProcessSpec spec;
    spec.name = key;
    spec.argv = process.command;
    spec.argv[0] = process.program;
    for (const std::string& arg :
         {std::string("--scenario"), scenario_file.string(), std::string("--clock"), clock,
          std::string("--run-dir"), dir.string(), std::string("--lcm-url"), url}) {
      spec.argv.push_back(arg);
    }
    if (!channel_prefix.empty()) {
      spec.argv.push_back("--prefix");
      spec.argv.push_back(channel_prefix);
    }
    spec.restart = process.restart;
    spec.max_restarts = process.max_restarts;
    spec.log_path = (dir / (process.name + ".log")).string();
    if (const auto it = cpu_layout.cpus.find(key); it != cpu_layout.cpus.end()) {
      spec.cpus = it->second;
    }
    supervisor.add(std::move(spec));
  };
  if (logger_process) {
    addProcess(kLoggerName, *logger_process, scenario_path, run_dir, prefix);
    first_wave.push_back(kLoggerName);
  }
  for (std::size_t c = 0; c < crafts.size(); ++c) {
    const Craft& craft = crafts[c];
    for (const auto& process : craft.processes) {
      const std::string key = craft.key(process.name);
      addProcess(key, process, craft.scenario_path, craft.dir, craft.prefix);
      if (process.name == kClockOwner) {
        dynamics_craft[key] = c;
        dynamics_keys.push_back(key);
      } else {
        first_wave.push_back(key);
        craft_others.push_back(key);
      }
    }
  }

  std::map<std::string, HeartbeatTally> heartbeats;  // by process key
  std::int64_t log_complete_utime = -1;
  // The slowest spacecraft's newest heartbeat simulation time: the run's simulation time.
  auto simUtime = [&] {
    std::int64_t t = INT64_MAX;
    for (const Craft& craft : crafts) {
      if (craft.has_dynamics) t = std::min(t, craft.sim_utime);
    }
    return t == INT64_MAX ? std::int64_t{-1} : t;
  };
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
    if (const auto it = dynamics_craft.find(process->spec.name); it != dynamics_craft.end()) {
      Craft& craft = crafts[it->second];
      craft.sim_utime = std::max(craft.sim_utime, hb.sim_utime);
    }
  };
  std::set<std::string> heartbeat_channels{node.channelName(channels::kHeartbeat)};
  for (const Craft& craft : crafts) heartbeat_channels.insert(craft.prefix + channels::kHeartbeat);
  for (const std::string& channel : heartbeat_channels) {
    node.subscribeFunction(channel, &HeartbeatSink::onMessage, &heartbeat_sink);
  }
  // Simulation time comes from the dynamics' heartbeats only (above; the dynamics also sends one
  // the moment its run loop ends, so the end is seen at once). The launcher used to decode every
  // ATT_TRUTH for it: ~15 % of the lockstep run's CPU for a 1 Hz progress display (issue 9). Not
  // listening to ATT_TRUTH also means no forged far-future truth can end the run early.
  // Only the newest LOG_PROGRESS matters (a maximum), so LCM queues a few: with LcmNode's 1000,
  // a stalled launcher queued up to 1000 reports (the logger sends ~5 per second of sim time:
  // 500-1300/s of wall time in a lockstep run at 100-250x), past LCM's 200 kB receive ring, which
  // then grows (a new, larger ring) and stays grown. What LCM drops while the queue is full comes
  // again (the logger repeats its report every flush).
  SubscribeOptions progress_options;
  progress_options.queue_capacity = kProgressQueueCapacity;
  node.subscribe<log_progress_t>(
      channels::kLogProgress,
      [&](const log_progress_t& msg, const RxInfo&) {
        // Nothing can be logged before it is published: progress beyond the dynamics' simulation
        // time is forged or corrupt (it would skip the wait for the logger at the end). The logger
        // repeats it, so what is dropped while the 1 Hz heartbeat time lags comes again.
        if (msg.complete_sim_utime > simUtime()) return;
        log_complete_utime = std::max(log_complete_utime, msg.complete_sim_utime);
      },
      progress_options);
  // A fleet shares one logger on run.prefix while each spacecraft's processes listen on their
  // own prefix: the launcher hands the logger's LOG_PROGRESS (flow control) to every spacecraft
  // and each of its RESEND requests to the spacecraft that owns the channel, same bytes.
  std::vector<std::string> craft_prefixes;
  for (const Craft& craft : crafts) craft_prefixes.push_back(craft.prefix);
  FleetRelay relay{&node.lcm(), craft_prefixes};
  if (fleet_run && has_logger) {
    node.subscribeFunction(node.channelName(channels::kLogProgress), &FleetRelay::onLogProgress,
                           &relay);
    node.subscribeFunction(node.channelName(channels::kResend), &FleetRelay::onResend, &relay);
  }

  Progress progress(options.progress, duration_s);
  std::vector<nlohmann::json> events;
  const double wall_start_s = monotonicNow();
  auto record = [&](const std::string& text) {
    events.push_back({{"wall_s", monotonicNow() - wall_start_s}, {"event", text}});
    say(progress, text);
  };
  auto handleEvents = [&] {
    for (const auto& event : supervisor.poll()) {
      std::string text =
          event.name + " (pid " + std::to_string(event.exit.pid) + ") " + event.exit.describe();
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
        reason =
            "no HEARTBEAT within " + formatDouble(options.startup_timeout_s) + " s from " + missing;
        return false;
      }
      node.spinOnce(0.05);
    }
  };

  std::string crafts_text;
  if (fleet_run) {
    crafts_text = ", " + std::to_string(crafts.size()) + " spacecraft:";
    for (const Craft& craft : crafts) crafts_text += " " + craft.name + " (" + craft.prefix + ")";
  }
  say(progress, "run directory " + run_dir.string() + " (" + clock + ", " +
                    formatDouble(duration_s) + " s, LCM " + url +
                    (options.isolated ? ", isolated" : "") + crafts_text + ")");
  if (!cpu_layout.description.empty() || !cpu_note.empty()) {
    say(progress,
        "CPUs: " + (cpu_layout.description.empty() ? "not pinned" : cpu_layout.description) +
            (cpu_note.empty() ? "" : " (" + cpu_note + ")"));
  }

  // --spy: `attsim spy` (tools/view_commands.cpp) as a child on the run's URL and, being our
  // child, in its network namespace; its own supervisor, so its end never ends the run.
  Supervisor spy_supervisor;
  if (options.spy) {
    ProcessSpec spec;
    spec.name = "spy";
    std::error_code self_ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", self_ec);
    spec.argv = {self_ec ? std::string("attsim") : self.string(), "spy", "--lcm-url", url};
    spec.restart = RestartPolicy::Never;
    spec.max_restarts = 0;
    spec.log_path = (run_dir / "spy.log").string();
    spec.pass_instance = false;
    spy_supervisor.add(std::move(spec));
    std::string error;
    if (spy_supervisor.start("spy", &error)) {
      record("lcm-spy started (pid " + std::to_string(spy_supervisor.find("spy")->pid) +
             ", output in " + (run_dir / "spy.log").string() + ")");
    } else {
      record("warning: cannot start attsim spy: " + error);
    }
  }
  auto pollSpy = [&] {
    for (const auto& event : spy_supervisor.poll()) {
      record("warning: lcm-spy (pid " + std::to_string(event.exit.pid) + ") " +
             event.exit.describe() + " (see " + (run_dir / "spy.log").string() + ")");
    }
  };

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
    for (const auto& name : dynamics_keys) {
      std::string error;
      if (!supervisor.start(name, &error)) {
        status = "failed";
        reason = "cannot start " + name + ": " + error;
        started = false;
        break;
      }
    }
    started = started && waitForHeartbeats(dynamics_keys);
  }
  if (started) say(progress, "all processes up; simulation running");

  // 5. Supervise until the end.
  const double sim_start_wall_s = monotonicNow();
  double last_progress_wall_s = sim_start_wall_s;
  std::int64_t last_progress_sim = simUtime();
  const double stall_limit_s = lockstep_timeout_s + kStallMarginS;
  std::int64_t truth_period_us = 0;
  for (const Craft& craft : crafts)
    truth_period_us = std::max(truth_period_us, craft.truth_period_us);
  auto realTimeFactor = [&] {
    const double wall = monotonicNow() - sim_start_wall_s;
    const std::int64_t sim = simUtime();
    return wall > 0 && sim > 0 ? static_cast<double>(sim) / kMicrosPerSecond / wall : 0.0;
  };
  while (started) {
    node.spinOnce(0.05);
    handleEvents();
    pollSpy();
    if (const int sig = g_stop_signal.load(); sig != 0) {
      status = "interrupted";
      reason = std::string("SIG") + sigabbrev_np(sig);
      break;
    }
    const std::int64_t sim_utime = simUtime();
    if (has_dynamics && sim_utime >= duration_us) break;
    // A dynamics whose last truth instant falls one period short of the duration (it stops
    // before t = duration) and then waits to be stopped: done once nothing more comes.
    if (has_dynamics && sim_utime >= duration_us - truth_period_us &&
        sim_utime == last_progress_sim &&
        monotonicNow() - last_progress_wall_s > kFinalInstantWaitS) {
      break;
    }
    // Every dynamics exited 0: their runs are over.
    if (has_dynamics && std::all_of(dynamics_keys.begin(), dynamics_keys.end(),
                                    [&](const auto& k) { return supervisor.find(k)->finished; })) {
      break;
    }
    if (const ProcessState* p = anyGaveUp()) {
      status = "failed";
      reason = p->spec.name +
               " failed: " + (p->exits.empty() ? std::string("?") : p->exits.back().describe()) +
               " (see " + p->spec.log_path + ")";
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
  const std::int64_t sim_utime = simUtime();
  progress.update(static_cast<double>(std::max<std::int64_t>(sim_utime, 0)) / kMicrosPerSecond, rtf,
                  statesLine(), true);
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
  supervisor.stop(dynamics_keys, options.stop_grace_s);
  supervisor.stop(craft_others, options.stop_grace_s);
  supervisor.stop({kLoggerName}, options.stop_grace_s);
  node.spinOnce(0.0);  // last heartbeats (STOPPING) for the tally
  if (options.spy) {
    pollSpy();
    spy_supervisor.beginStopping();
    spy_supervisor.stopAll(options.stop_grace_s);
  }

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
  nlohmann::json& affinity_json = summary["cpu_affinity"];
  affinity_json["mode"] = cpu_affinity;
  affinity_json["cpus"] = nlohmann::json::object();  // process key -> CPU list; {} = none pinned
  for (const auto& [key, cpus] : cpu_layout.cpus) affinity_json["cpus"][key] = cpuListText(cpus);
  if (!cpu_note.empty()) affinity_json["note"] = cpu_note;
  int total_restarts = 0;
  nlohmann::json& processes_json = summary["processes"];
  processes_json = nlohmann::json::object();
  double processes_cpu_s = 0.0;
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
    double cpu_s = 0.0;
    for (const auto& exit : p.exits) {
      exits.push_back({{"pid", exit.pid},
                       {"instance", exit.instance},
                       {"result", exit.describe()},
                       {"during_stop", exit.during_stop},
                       {"cpu_user_s", exit.cpu_user_s},
                       {"cpu_system_s", exit.cpu_system_s}});
      cpu_s += exit.cpu_user_s + exit.cpu_system_s;
    }
    entry["exits"] = exits;
    entry["cpu_s"] = cpu_s;  // every instance, user + kernel (wait4)
    processes_cpu_s += cpu_s;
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
  // CPU of every process the run started (not the launcher's own: getrusage(RUSAGE_SELF)).
  summary["processes_cpu_s"] = processes_cpu_s;
  const fs::path log_path = run_dir / "log.lcm";
  const bool have_log = fs::exists(log_path);
  if (have_log) {
    summary["log"] = log_path.string();
    summary["log_summary"] =
        fleet_run ? channelStats(log_path.string())
                  : summarizeLog(log_path.string(), prefix, scheduleSegments(scenario, duration_s));
  } else {
    summary["log"] = nullptr;
  }
  if (fleet_run) {
    // Per spacecraft: its processes, seed, and pointing/estimation figures from the shared log.
    nlohmann::json& fleet_json = summary["spacecraft"];
    fleet_json = nlohmann::json::object();
    for (const Craft& craft : crafts) {
      nlohmann::json entry{
          {"prefix", craft.prefix},
          {"seed", craft.seed},
          {"scenario", craft.scenario_path.string()},
          {"run_dir", craft.dir.string()},
          {"sim_time_reached_s",
           static_cast<double>(std::max<std::int64_t>(craft.sim_utime, 0)) / kMicrosPerSecond}};
      nlohmann::json names = nlohmann::json::array();
      for (const auto& p : craft.processes) names.push_back(craft.key(p.name));
      entry["processes"] = names;
      if (have_log) {
        entry["log_summary"] = attitudeStats(log_path.string(), craft.prefix,
                                             scheduleSegments(*craft.scenario, duration_s));
      }
      fleet_json[craft.name] = entry;
    }
  }
  const fs::path summary_path = run_dir / "summary.json";
  {
    // Whole or not at all: a checked temporary file in the run directory, renamed over
    // summary.json (a reader never sees a partial one). A summary not written fails the run.
    const fs::path tmp_path = run_dir / "summary.json.tmp";
    std::ofstream out(tmp_path);
    out << summary.dump(2) << "\n";
    out.close();
    std::error_code write_ec;
    if (out) fs::rename(tmp_path, summary_path, write_ec);
    if (!out || write_ec) {
      std::cerr << "attsim run: cannot write " << summary_path
                << (write_ec ? ": " + write_ec.message() : std::string()) << " (the run ended "
                << status << ")" << std::endl;
      fs::remove(tmp_path, write_ec);
      return kRunFailedExitCode;
    }
  }

  std::ostringstream line;
  line << status << (reason.empty() ? "" : " (" + reason + ")") << ": sim "
       << summary["sim_time_reached_s"].get<double>() << " s in "
       << summary["wall_time_s"].get<double>() << " s wall, RTF " << rtf << ", restarts "
       << total_restarts;
  say(progress, line.str());
  // Input outages found in the log (a realtime link or publisher down): said, not only filed.
  if (have_log && summary["log_summary"].contains("outages")) {
    for (const auto& outage : summary["log_summary"]["outages"]) {
      say(progress, "input outage: " + outage.value("text", std::string()));
    }
  }
  say(progress, "scenario " + scenario_path.string());
  say(progress, "log      " + (have_log ? log_path.string() : "(none)"));
  say(progress, "summary  " + summary_path.string());

  // 8. The report (attsim report), unless --no-report. A failed report is a warning only: the
  // run itself and its files are what the exit status is about.
  if (options.report && have_log && status != "interrupted") {
    std::vector<fs::path> report_dirs;
    if (!fleet_run) {
      report_dirs.push_back(run_dir);
    } else {
      for (const Craft& craft : crafts) {
        // The report of a spacecraft reads RUN/NAME/{log.lcm, scenario.yaml, summary.json}:
        // the shared log through a link, its own scenario (prefix), its slice of the summary.
        const fs::path link = craft.dir / "log.lcm";
        fs::remove(link, ec);
        fs::create_symlink(fs::path("..") / "log.lcm", link, ec);
        nlohmann::json slice = summary["spacecraft"][craft.name];
        slice["status"] = status;
        slice["name"] = craft.name;
        std::ofstream(craft.dir / "summary.json") << slice.dump(2) << "\n";
        report_dirs.push_back(craft.dir);
      }
    }
    for (const fs::path& dir : report_dirs) {
      try {
        const ReportResult report = buildReport(dir.string());
        const auto drawn = std::count_if(report.plots.begin(), report.plots.end(),
                                         [](const ReportPlot& p) { return p.drawn; });
        say(progress, "report   " + report.html_path + " (" + std::to_string(drawn) + " of " +
                          std::to_string(report.plots.size()) + " plots)");
      } catch (const std::exception& e) {
        say(progress, "warning: no report for " + dir.string() + ": " + e.what() +
                          " (the run itself is unaffected; retry with `attsim report " +
                          dir.string() + "`)");
      }
    }
  }
  if (status == "complete") return 0;
  if (status == "interrupted") return kRunInterruptedExitCode;
  return kRunFailedExitCode;
}

}  // namespace attsim::tools
