#include "tools/log_replay.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "attsim/heartbeat_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "attsim/scenario_t.hpp"
#include "core/channels.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "logger/log_event_format.hpp"
#include "logger/log_file.hpp"
#include "logger/message_flattening.hpp"

namespace attsim::tools {

ReplayResult replayLog(const ReplayOptions& options) {
  const std::regex channel_regex(options.channel_regex, std::regex::extended);
  logger::LogFileReader reader(options.log_path);
  lcm::LCM lcm(options.lcm_url);
  if (!lcm.good()) throw std::runtime_error("LCM could not start on '" + options.lcm_url + "'");
  const bool paced = !options.fast && options.speed > 0.0;
  using Clock = std::chrono::steady_clock;
  const Clock::time_point wall_start = Clock::now();
  bool have_first = false;
  std::int64_t first_timestamp = 0;
  ReplayResult result;
  logger::LoggedEvent event;
  while (reader.next(&event)) {
    bool keep = std::regex_match(event.channel, channel_regex);
    if (keep && (options.from_sim_s || options.to_sim_s)) {
      logger::PayloadHeader header;
      keep = logger::peekAttsimHeader(event.data.data(), event.data.size(), &header);
      const double sim_s = static_cast<double>(header.sim_utime) * 1e-6;
      if (keep && options.from_sim_s && sim_s < *options.from_sim_s) keep = false;
      if (keep && options.to_sim_s && sim_s > *options.to_sim_s) keep = false;
    }
    if (!keep) {
      ++result.skipped;
      continue;
    }
    if (paced) {
      if (!have_first) {
        first_timestamp = event.timestamp;
        have_first = true;
      }
      // Absolute deadlines from the first published event: no drift over a long log.
      const double offset_s =
          static_cast<double>(event.timestamp - first_timestamp) * 1e-6 / options.speed;
      std::this_thread::sleep_until(wall_start + std::chrono::duration_cast<Clock::duration>(
                                                     std::chrono::duration<double>(offset_s)));
    }
    if (lcm.publish(event.channel, event.data.data(),
                    static_cast<unsigned int>(event.data.size())) != 0) {
      throw std::runtime_error("publish failed on " + event.channel);
    }
    ++result.published;
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return result;
}

}  // namespace attsim::tools

// ------------------------------------------------------------------------------ replay --verify
namespace attsim::tools {
namespace {

namespace fs = std::filesystem;

constexpr const char* kVerifierName = "attsim-verify";
// Byte range of header.utime in every attsim payload (logger/log_event_format.hpp): the only
// part of a lockstep payload that depends on wall time.
constexpr std::size_t kUtimeBegin = 8;
constexpr std::size_t kUtimeEnd = 16;
// [-] a lockstep publisher_id is the --instance number (1 + restarts); a realtime one is a start
// time in us since the epoch. Anything above this cannot be an instance number.
constexpr std::int64_t kMaxInstanceId = 1000000;
constexpr double kNudgeAfterS = 0.020;          // [s wall] no progress this long: re-request
constexpr double kComponentStartTimeoutS = 15;  // [s wall] for the component's first heartbeat
constexpr double kStopGraceS = 3.0;             // [s wall] SIGTERM -> SIGKILL
constexpr int kPublishesPerSpin = 16;           // [-] inputs published between two receive polls

struct ComponentSpec {
  std::string scenario_key;           // processes.<key> in the scenario
  std::vector<std::string> inputs;    // scheduled inputs, played in simulation-time order
  std::vector<std::string> commands;  // played once the outputs logged before them are out
  std::vector<std::string> outputs;   // compared with the log
};

ComponentSpec componentSpec(const std::string& name) {
  // Inputs per protocol.md: the controller consumes GYRO and STAR_TRACKER (ATT_TRUTH with the
  // truth estimator; a controller that does not subscribe it ignores it) and SIM_COMMAND; the
  // sensors consume ATT_TRUTH.
  if (name == "controller") {
    return {"controller",
            {channels::kGyro, channels::kStarTracker, channels::kAttTruth},
            {channels::kSimCommand},
            {channels::kActuatorCmd, channels::kAttEstimate, channels::kAttReference}};
  }
  if (name == "gyro") return {"gyro", {channels::kAttTruth}, {}, {channels::kGyro}};
  if (name == "star-tracker")
    return {"star_tracker", {channels::kAttTruth}, {}, {channels::kStarTracker}};
  throw std::runtime_error("--verify: unknown component '" + name +
                           "' (controller, gyro or star-tracker)");
}

struct LoggedMessage {
  std::string channel;  // full channel name (prefix included)
  std::int64_t seq = 0;
  std::int64_t sim_utime = 0;
  std::int64_t publisher_id = 0;
  std::size_t log_index = 0;  // [-] position in the log
  std::vector<std::uint8_t> data;
};

struct ParsedLog {
  std::string prefix;
  std::string scenario_yaml;
  std::map<std::string, std::vector<LoggedMessage>> streams;       // channel -> messages by seq
  std::vector<LoggedMessage> commands;                             // in log order
  std::vector<std::pair<std::size_t, std::int64_t>> output_marks;  // (log index, sim_utime)
};

// One (channel -> messages sorted by seq from 0, one publisher) per scheduled stream.
void sortAndCheckStream(const std::string& channel, std::vector<LoggedMessage>& messages,
                        bool is_output) {
  std::int64_t publisher = messages.front().publisher_id;
  for (const LoggedMessage& m : messages) {
    if (m.publisher_id != publisher) {
      throw std::runtime_error(
          channel + " has messages of publishers " + std::to_string(publisher) + " and " +
          std::to_string(m.publisher_id) +
          " (a restart): --verify needs a recording of one instance of every stream");
    }
  }
  std::stable_sort(messages.begin(), messages.end(),
                   [](const LoggedMessage& a, const LoggedMessage& b) { return a.seq < b.seq; });
  // A resent copy logged twice (lcm-logger keeps duplicates) is the same bytes: keep one.
  messages.erase(
      std::unique(messages.begin(), messages.end(),
                  [](const LoggedMessage& a, const LoggedMessage& b) { return a.seq == b.seq; }),
      messages.end());
  for (std::size_t i = 0; i < messages.size(); ++i) {
    if (messages[i].seq != static_cast<std::int64_t>(i)) {
      throw std::runtime_error(fmt::format(
          "the log misses {} seq {}{} ({}): --verify needs every {} from seq 0", channel, i,
          messages[i].seq > static_cast<std::int64_t>(i + 1)
              ? fmt::format("..{}", messages[i].seq - 1)
              : std::string(),
          "a gap in the recording", is_output ? "output" : "input"));
    }
  }
}

ParsedLog parseLog(const std::string& path, const ComponentSpec& spec) {
  ParsedLog parsed;
  logger::LogFileReader reader(path);
  logger::LoggedEvent event;
  bool have_scenario = false;
  std::vector<logger::LoggedEvent> events;
  std::size_t index = 0;
  std::map<std::string, int> roles;  // full channel -> 0 input, 1 command, 2 output
  while (reader.next(&event)) {
    const std::size_t this_index = index++;
    const std::size_t suffix = std::strlen(channels::kScenario);
    if (!have_scenario && event.channel.size() >= suffix &&
        event.channel.compare(event.channel.size() - suffix, suffix, channels::kScenario) == 0) {
      scenario_t scenario;
      if (scenario.decode(event.data.data(), 0, static_cast<int>(event.data.size())) < 0) {
        throw std::runtime_error(event.channel + " event does not decode as scenario_t");
      }
      parsed.prefix = event.channel.substr(0, event.channel.size() - suffix);
      parsed.scenario_yaml = scenario.scenario_yaml;
      have_scenario = true;
      for (const auto& c : spec.inputs) roles[parsed.prefix + c] = 0;
      for (const auto& c : spec.commands) roles[parsed.prefix + c] = 1;
      for (const auto& c : spec.outputs) roles[parsed.prefix + c] = 2;
      continue;
    }
    if (!have_scenario) continue;
    const auto role = roles.find(event.channel);
    if (role == roles.end()) continue;
    logger::PayloadHeader header;
    if (!logger::peekAttsimHeader(event.data.data(), event.data.size(), &header)) continue;
    LoggedMessage message{event.channel,       header.seq, header.sim_utime,
                          header.publisher_id, this_index, std::move(event.data)};
    if (role->second == 1) {
      parsed.commands.push_back(std::move(message));
    } else {
      if (role->second == 2) parsed.output_marks.emplace_back(this_index, header.sim_utime);
      parsed.streams[event.channel].push_back(std::move(message));
    }
  }
  if (!have_scenario) {
    throw std::runtime_error(path + " has no " + channels::kScenario +
                             " event (not written by attsim-logger?): the scenario is unknown");
  }
  for (auto& [channel, messages] : parsed.streams) {
    sortAndCheckStream(channel, messages, roles[channel] == 2);
  }
  return parsed;
}

bool isExecutable(const std::string& path) {
  return ::access(path.c_str(), X_OK) == 0;
}

// The program as the launcher finds it: a path as given; a name next to this binary, in the
// build tree's component folders beside it, then on PATH.
std::string findProgram(const std::string& name) {
  if (name.find('/') != std::string::npos) return isExecutable(name) ? name : "";
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec).parent_path();
  std::vector<fs::path> candidates{self / name};
  for (const char* folder : {"dynamics", "sensors", "controller", "logger", "tools"}) {
    candidates.push_back(self / ".." / folder / name);
  }
  for (const fs::path& candidate : candidates) {
    if (isExecutable(candidate.string())) return fs::weakly_canonical(candidate, ec).string();
  }
  const char* path_env = std::getenv("PATH");
  std::stringstream dirs(path_env != nullptr ? path_env : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (isExecutable(candidate)) return candidate;
  }
  return "";
}

std::string tailOfFile(const std::string& path, std::size_t max_bytes = 2000) {
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() > max_bytes) text = "..." + text.substr(text.size() - max_bytes);
  return text;
}

// The component under test: a child process, stopped (SIGTERM, then SIGKILL) when this goes.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::string& output_path)
      : output_path_(output_path) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
    if (pid_ == 0) {
      // Never outlive the verifier, whatever ends it.
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      const int fd = ::open(output_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
        ::close(fd);
      }
      ::execv(args[0], args.data());
      std::fprintf(stderr, "exec %s failed: %s\n", args[0], std::strerror(errno));
      ::_exit(127);
    }
  }
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // False once the child has exited (*status says how).
  bool running(std::string* status) {
    if (exited_) {
      if (status != nullptr) *status = status_text_;
      return false;
    }
    int wstatus = 0;
    if (::waitpid(pid_, &wstatus, WNOHANG) != pid_) return true;
    exited_ = true;
    status_text_ = WIFEXITED(wstatus) ? "exited with status " + std::to_string(WEXITSTATUS(wstatus))
                                      : "killed by signal " + std::to_string(WTERMSIG(wstatus));
    if (status != nullptr) *status = status_text_;
    return false;
  }
  void stop() {
    if (exited_ || pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    const double deadline = monotonicNow() + kStopGraceS;
    while (running(nullptr) && monotonicNow() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!exited_) {
      ::kill(pid_, SIGKILL);
      int wstatus = 0;
      ::waitpid(pid_, &wstatus, 0);
      exited_ = true;
    }
  }
  std::string outputTail() const { return tailOfFile(output_path_); }

 private:
  std::string output_path_;
  pid_t pid_ = -1;
  bool exited_ = false;
  std::string status_text_;
};

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "attsim-verify.XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error(std::string("mkdtemp failed: ") + std::strerror(errno));
    }
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::optional<double> parseNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == nullptr || *end != '\0') return std::nullopt;
  return value;
}

// Decodes both payloads and names the first field that differs (header.utime excepted).
VerifyDivergence describeDivergence(const LoggedMessage& logged,
                                    const std::vector<std::uint8_t>& replayed) {
  VerifyDivergence d;
  d.channel = logged.channel;
  d.seq = logged.seq;
  d.sim_utime = logged.sim_utime;
  logger::FlatMessage a;
  logger::FlatMessage b;
  std::string error;
  if (!logger::flattenAttsimPayload(logged.data.data(), logged.data.size(), &a, &error)) {
    d.field = "(payload)";
    d.what = "the logged message does not decode: " + error;
  } else if (!logger::flattenAttsimPayload(replayed.data(), replayed.size(), &b, &error)) {
    d.field = "(payload)";
    d.what = "the replayed message does not decode: " + error;
  } else if (a.type_name != b.type_name) {
    d.field = "(type)";
    d.logged_value = a.type_name;
    d.replayed_value = b.type_name;
  } else {
    const std::size_t n = std::min(a.paths.size(), b.paths.size());
    for (std::size_t i = 0; i < n && d.field.empty(); ++i) {
      if (a.paths[i] == "header.utime") continue;
      if (a.paths[i] != b.paths[i]) {
        // Different shape (e.g. another array length): name where the shapes part.
        d.field = a.paths[i] + " / " + b.paths[i];
        d.logged_value = a.values[i];
        d.replayed_value = b.values[i];
      } else if (a.values[i] != b.values[i]) {
        d.field = a.paths[i];
        d.logged_value = a.values[i];
        d.replayed_value = b.values[i];
      }
    }
    if (d.field.empty() && a.paths.size() != b.paths.size()) {
      d.field = "(field count)";
      d.logged_value = std::to_string(a.paths.size());
      d.replayed_value = std::to_string(b.paths.size());
    }
    if (d.field.empty()) {
      // Same decoded text but other bytes: only a NaN payload can do that.
      d.field = "(bytes)";
    }
  }
  const std::optional<double> x = parseNumber(d.logged_value);
  const std::optional<double> y = parseNumber(d.replayed_value);
  if (x && y) d.difference = *y - *x;
  const std::string where =
      fmt::format("{} seq {} at sim t = {:.6f} s", d.channel, d.seq, microsToSeconds(d.sim_utime));
  if (d.what.empty()) {
    d.what = fmt::format("{}: field {}: logged {}, replayed {}", where, d.field, d.logged_value,
                         d.replayed_value);
    if (d.difference) {
      const double scale = std::abs(*x);
      d.what += fmt::format(" (difference {:.6g}", *d.difference);
      if (scale > 0.0)
        d.what +=
            fmt::format(", {:.3g} % of the logged value", 100.0 * std::abs(*d.difference) / scale);
      d.what += ")";
    }
  } else {
    d.what = where + ": " + d.what;
  }
  return d;
}

class Verifier {
 public:
  Verifier(const VerifyOptions& options, const ComponentSpec& spec, ParsedLog& log,
           std::int64_t instance, LcmNode& node)
      : options_(options), spec_(spec), log_(log), instance_(instance), node_(node) {
    for (const std::string& name : spec.outputs) {
      const std::string channel = log.prefix + name;
      OutputState& out = outputs_[channel];
      out.name = name;
      const auto found = log.streams.find(channel);
      if (found != log.streams.end()) out.logged = &found->second;
      lcm::Subscription* sub = node.lcm().subscribe(channel, &Verifier::onOutput, this);
      if (sub != nullptr) sub->setQueueCapacity(100000);
    }
    for (const std::string& name : spec.inputs) {
      const std::string channel = log.prefix + name;
      const auto found = log.streams.find(channel);
      if (found == log.streams.end()) continue;
      inputs_[channel].logged = &found->second;
      for (const LoggedMessage& m : found->second) play_.push_back(&m);
    }
    // Simulation-time order; ties in log order (the order the rest of the system published in).
    std::stable_sort(play_.begin(), play_.end(),
                     [](const LoggedMessage* a, const LoggedMessage* b) {
                       return a->sim_utime != b->sim_utime ? a->sim_utime < b->sim_utime
                                                           : a->log_index < b->log_index;
                     });
    // A command goes out once the component has published every output logged before it (the
    // controller applies it at its next control instant, as it did in the recording).
    for (const LoggedMessage& command : log.commands) {
      std::int64_t after = -1;
      for (const auto& [index, sim_utime] : log.output_marks) {
        if (index < command.log_index) after = std::max(after, sim_utime);
      }
      commands_.push_back({&command, after});
    }
    lcm::Subscription* resend =
        node.lcm().subscribe(log.prefix + channels::kResend, &Verifier::onResend, this);
    if (resend != nullptr) resend->setQueueCapacity(10000);
    lcm::Subscription* heartbeat =
        node.lcm().subscribe(log.prefix + channels::kHeartbeat, &Verifier::onHeartbeat, this);
    if (heartbeat != nullptr) heartbeat->setQueueCapacity(1000);
  }

  void run(ChildProcess& child, VerifyResult* result) {
    child_pid_ = child.pid();
    std::string status;
    const double start_deadline = monotonicNow() + kComponentStartTimeoutS;
    while (!child_ready_) {
      if (!child.running(&status)) {
        throw std::runtime_error("the component " + status + " before it started:\n" +
                                 child.outputTail());
      }
      if (monotonicNow() > start_deadline || node_.stopRequested()) {
        throw std::runtime_error(
            "no HEARTBEAT from the component (pid " + std::to_string(child.pid()) + ") within " +
            fmt::format("{:.0f}", kComponentStartTimeoutS) + " s:\n" + child.outputTail());
      }
      node_.spinOnce(0.01);
    }
    std::size_t next_input = 0;
    std::size_t next_command = 0;
    double last_progress_s = monotonicNow();
    double last_nudge_s = last_progress_s;
    std::int64_t last_compared = 0;
    const std::int64_t window = secondsToMicros(options_.window_s);
    while (!divergence_ && !node_.stopRequested()) {
      const std::int64_t owed = oldestOwed();
      if (owed == kNone && next_input == play_.size() && next_command == commands_.size()) break;
      bool published = false;
      while (next_command < commands_.size() && commands_[next_command].after < owed) {
        publishLogged(*commands_[next_command].message);
        ++next_command;
        published = true;
      }
      int burst = 0;
      while (next_input < play_.size() && burst < kPublishesPerSpin) {
        const LoggedMessage& m = *play_[next_input];
        if (next_command < commands_.size() && m.sim_utime > commands_[next_command].after) break;
        if (owed != kNone && m.sim_utime > owed + window) break;
        publishLogged(m);
        inputs_[m.channel].published = m.seq + 1;
        ++result->inputs_published;
        ++next_input;
        ++burst;
        published = true;
      }
      node_.spinOnce(published ? 0.0 : 0.002);
      const double now = monotonicNow();
      if (compared_ != last_compared) {
        last_compared = compared_;
        last_progress_s = now;
        last_nudge_s = now;
      }
      if (published || owed == kNone) continue;
      if (!child.running(&status)) {
        throw std::runtime_error(
            fmt::format("the component {} while {} outputs were still owed (next: {}):\n{}", status,
                        owedCount(), owedDescription(), child.outputTail()));
      }
      if (now - last_nudge_s > kNudgeAfterS) {
        // Our copy of an output may be lost (ask the component), or the component's copy of
        // our last input (a lost LAST message shows no gap): send that one again.
        for (const auto& [channel, out] : outputs_) {
          if (out.logged != nullptr && out.next_seq < static_cast<std::int64_t>(out.logged->size()))
            node_.requestResend(out.name, out.next_seq, -1);
        }
        for (const auto& [channel, in] : inputs_) {
          if (in.published > 0) republish(channel, in.published - 1, in.published - 1);
        }
        last_nudge_s = now;
      }
      if (now - last_progress_s > options_.output_timeout_s) {
        VerifyDivergence d;
        const OutputState* out = firstOwed();
        const LoggedMessage& expected = (*out->logged)[static_cast<std::size_t>(out->next_seq)];
        d.channel = expected.channel;
        d.seq = expected.seq;
        d.sim_utime = expected.sim_utime;
        d.what = fmt::format(
            "{} seq {} at sim t = {:.6f} s: not published by the component within {:.1f} s "
            "(all inputs up to sim t = {:.6f} s given)",
            d.channel, d.seq, microsToSeconds(d.sim_utime), options_.output_timeout_s,
            next_input > 0 ? microsToSeconds(play_[next_input - 1]->sim_utime) : 0.0);
        divergence_ = d;
      }
    }
    result->outputs_compared = compared_;
    for (const auto& [channel, out] : outputs_) {
      result->outputs_logged +=
          out.logged != nullptr ? static_cast<std::int64_t>(out.logged->size()) : 0;
      result->extra_outputs += out.extra;
    }
    result->resent = resent_;
    result->divergence = divergence_;
    result->identical = !divergence_ && !node_.stopRequested();
  }

 private:
  static constexpr std::int64_t kNone = std::numeric_limits<std::int64_t>::max();

  struct OutputState {
    std::string name;                                         // without prefix
    const std::vector<LoggedMessage>* logged = nullptr;       // by seq
    std::int64_t next_seq = 0;                                // next to compare
    std::map<std::int64_t, std::vector<std::uint8_t>> early;  // received ahead of next_seq
    std::int64_t extra = 0;
  };
  struct InputState {
    const std::vector<LoggedMessage>* logged = nullptr;
    std::int64_t published = 0;  // seq [0, published) have been played
  };
  struct PendingCommand {
    const LoggedMessage* message;
    std::int64_t after;  // [us] published once every output with sim time <= after is out
  };

  // Sim time of the oldest logged output not yet received (kNone: all received).
  std::int64_t oldestOwed() const {
    const OutputState* out = firstOwed();
    return out == nullptr ? kNone
                          : (*out->logged)[static_cast<std::size_t>(out->next_seq)].sim_utime;
  }
  const OutputState* firstOwed() const {
    const OutputState* first = nullptr;
    std::int64_t oldest = kNone;
    for (const auto& [channel, out] : outputs_) {
      if (out.logged == nullptr || out.next_seq >= static_cast<std::int64_t>(out.logged->size()))
        continue;
      const std::int64_t t = (*out.logged)[static_cast<std::size_t>(out.next_seq)].sim_utime;
      if (t < oldest) {
        oldest = t;
        first = &out;
      }
    }
    return first;
  }
  std::int64_t owedCount() const {
    std::int64_t n = 0;
    for (const auto& [channel, out] : outputs_) {
      if (out.logged != nullptr) n += static_cast<std::int64_t>(out.logged->size()) - out.next_seq;
    }
    return n;
  }
  std::string owedDescription() const {
    const OutputState* out = firstOwed();
    if (out == nullptr) return "none";
    const LoggedMessage& m = (*out->logged)[static_cast<std::size_t>(out->next_seq)];
    return fmt::format("{} seq {} at sim t = {:.6f} s", m.channel, m.seq,
                       microsToSeconds(m.sim_utime));
  }

  void publishLogged(const LoggedMessage& m) {
    node_.lcm().publish(m.channel, m.data.data(), static_cast<unsigned>(m.data.size()));
  }
  void republish(const std::string& channel, std::int64_t first, std::int64_t last) {
    const InputState& in = inputs_[channel];
    for (std::int64_t seq = std::max<std::int64_t>(first, 0); seq <= last && seq < in.published;
         ++seq) {
      publishLogged((*in.logged)[static_cast<std::size_t>(seq)]);
      ++resent_;
    }
  }

  void onOutput(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    logger::PayloadHeader header;
    if (!logger::peekAttsimHeader(rbuf->data, rbuf->data_size, &header)) return;
    if (header.publisher_id != instance_) return;  // not the instance under test
    OutputState& out = outputs_[channel];
    if (header.seq < out.next_seq || divergence_) return;  // a copy we already compared
    const auto* bytes = static_cast<const std::uint8_t*>(rbuf->data);
    out.early.emplace(header.seq, std::vector<std::uint8_t>(bytes, bytes + rbuf->data_size));
    for (auto it = out.early.begin(); it != out.early.end() && it->first == out.next_seq;
         it = out.early.erase(it)) {
      const std::size_t logged_count = out.logged != nullptr ? out.logged->size() : 0;
      if (static_cast<std::size_t>(out.next_seq) >= logged_count) {
        ++out.extra;  // past the end of the recording: nothing to compare with
      } else {
        const LoggedMessage& logged = (*out.logged)[static_cast<std::size_t>(out.next_seq)];
        if (!sameApartFromUtime(logged.data, it->second)) {
          divergence_ = describeDivergence(logged, it->second);
          return;
        }
        ++compared_;
      }
      ++out.next_seq;
    }
  }

  static bool sameApartFromUtime(const std::vector<std::uint8_t>& a,
                                 const std::vector<std::uint8_t>& b) {
    return a.size() == b.size() && a.size() >= kUtimeEnd &&
           std::equal(a.begin(), a.begin() + kUtimeBegin, b.begin()) &&
           std::equal(a.begin() + kUtimeEnd, a.end(), b.begin() + kUtimeEnd);
  }

  void onResend(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    resend_request_t request;
    try {
      if (request.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    } catch (const std::exception&) {
      return;
    }
    if (request.requester == log_.prefix + kVerifierName) return;  // our own, looped back
    const auto found = inputs_.find(request.channel);
    if (found == inputs_.end()) return;  // not a stream we play
    const std::int64_t last = request.last_seq < 0 ? found->second.published - 1 : request.last_seq;
    republish(request.channel, request.first_seq, last);
  }

  void onHeartbeat(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    heartbeat_t heartbeat;
    try {
      if (heartbeat.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    } catch (const std::exception&) {
      return;
    }
    if (heartbeat.pid == child_pid_) child_ready_ = true;
  }

  const VerifyOptions& options_;
  const ComponentSpec& spec_;
  ParsedLog& log_;
  std::int64_t instance_;
  LcmNode& node_;
  std::map<std::string, OutputState> outputs_;  // full channel
  std::map<std::string, InputState> inputs_;    // full channel
  std::vector<const LoggedMessage*> play_;
  std::vector<PendingCommand> commands_;
  std::optional<VerifyDivergence> divergence_;
  std::int64_t compared_ = 0;
  std::int64_t resent_ = 0;
  pid_t child_pid_ = -1;
  bool child_ready_ = false;
};

}  // namespace

VerifyResult verifyComponent(const VerifyOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const ComponentSpec spec = componentSpec(options.component);
  ParsedLog log = parseLog(options.log_path, spec);

  // The instance under test: the publisher_id of its logged outputs (lockstep: --instance).
  std::int64_t instance = -1;
  for (const std::string& name : spec.outputs) {
    const auto found = log.streams.find(log.prefix + name);
    if (found == log.streams.end()) continue;
    const std::int64_t id = found->second.front().publisher_id;
    if (instance >= 0 && id != instance) {
      throw std::runtime_error("the outputs of " + options.component +
                               " come from different publishers (" + std::to_string(instance) +
                               ", " + std::to_string(id) + ")");
    }
    instance = id;
  }
  if (instance < 0) {
    throw std::runtime_error("the log holds no output of " + options.component + " (" + log.prefix +
                             spec.outputs.front() + ", ...)");
  }
  if (instance < 1 || instance > kMaxInstanceId) {
    throw std::runtime_error(
        fmt::format("the {} outputs have publisher_id {}, a start time: not a lockstep "
                    "recording (--verify replays lockstep runs only)",
                    options.component, instance));
  }

  // The command, as the launcher would start it.
  std::vector<std::string> argv;
  if (!options.program.empty()) {
    argv.push_back(options.program);
  } else {
    const Scenario scenario = Scenario::loadText(log.scenario_yaml, "the log's scenario");
    argv = scenario.getStringList("processes." + spec.scenario_key + ".command");
    if (argv.empty())
      throw std::runtime_error("processes." + spec.scenario_key + ".command is empty");
  }
  const std::string program = findProgram(argv.front());
  if (program.empty()) {
    throw std::runtime_error("program '" + argv.front() +
                             "' not found (looked next to attsim, then on PATH; see --program)");
  }
  argv.front() = program;
  TempDir work;
  const std::string scenario_path = (work.path() / "scenario.yaml").string();
  {
    std::ofstream out(scenario_path);
    out << log.scenario_yaml;
    if (!out) throw std::runtime_error("cannot write " + scenario_path);
  }
  const std::string url = resolveLcmUrl(options.lcm_url);
  for (const std::string& arg :
       {std::string("--scenario"), scenario_path, std::string("--clock"), std::string("lockstep"),
        std::string("--instance"), std::to_string(instance), std::string("--lcm-url"), url,
        std::string("--log-level"), options.log_level}) {
    argv.push_back(arg);
  }
  if (!log.prefix.empty()) {
    argv.push_back("--prefix");
    argv.push_back(log.prefix);
  }
  for (const std::string& set : options.sets) {
    argv.push_back("--set");
    argv.push_back(set);
  }
  VerifyResult result;
  for (const std::string& arg : argv) {
    result.component_command += (result.component_command.empty() ? "" : " ") + arg;
  }

  NodeConfig config;
  config.process_name = kVerifierName;
  config.lcm_url = url;
  config.prefix = log.prefix;
  config.serve_resend_requests = false;  // the inputs' resends are served from the log
  LcmNode node(config);
  node.setState(heartbeat_t::STATE_RUNNING, "verifying " + options.component);
  Verifier verifier(options, spec, log, instance, node);
  ChildProcess child(argv, (work.path() / "component.log").string());
  verifier.run(child, &result);
  child.stop();
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

std::string formatVerifyResult(const VerifyOptions& options, const VerifyResult& result) {
  std::string text;
  if (result.identical) {
    text = fmt::format(
        "identical: {} of {} logged outputs of {} reproduced byte for byte (apart from "
        "header.utime)\n",
        result.outputs_compared, result.outputs_logged, options.component);
  } else if (result.divergence) {
    text = "DIVERGED: first divergent message: " + result.divergence->what + "\n" +
           fmt::format("  {} outputs identical before it\n", result.outputs_compared);
  } else {
    text = "interrupted\n";
  }
  text += fmt::format("  {} logged inputs played, {} resent on request, {:.2f} s\n",
                      result.inputs_published, result.resent, result.wall_s);
  if (result.extra_outputs > 0) {
    text += fmt::format("  {} outputs past the end of the recording (not compared)\n",
                        result.extra_outputs);
  }
  text += "  component: " + result.component_command + "\n";
  return text;
}

}  // namespace attsim::tools
