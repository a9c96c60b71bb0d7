// attsim-dynamics as a real process over udpm, inside a private network namespace (each case is
// its own CTest test through scripts/netns-run; this driver refuses to run anywhere else).
// Commands come from attsim-test-command-responder (tests/dynamics/command_responder_main.cpp) or
// from this driver. The driver watches ATT_TRUTH (InOrder, asking for what it misses) and
// HEARTBEAT through its own LcmNode.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/log_progress_t.hpp"
#include "attsim/sim_control_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/quaternion.hpp"
#include "core/sim_time.hpp"

namespace attsim {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";  // TTL 0: never leaves the host
constexpr double kRunTimeoutS = 40.0;        // [s] bound on one process run on a loaded 2-core box
constexpr double kStopTimeoutS = 5.0;        // [s] a signalled process must be gone by then
constexpr SimMicros kTruthPeriodUs = 10000;  // [us] default run.truth_rate_hz = 100 Hz

// A child process with stderr in a file (for log checks) and stdout discarded.
class ChildProcess {
 public:
  ChildProcess(std::vector<std::string> argv, const std::string& stderr_path)
      : stderr_path_(stderr_path) {
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const int err = open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int null = open("/dev/null", O_WRONLY);
      if (err >= 0) dup2(err, STDERR_FILENO);
      if (null >= 0) dup2(null, STDOUT_FILENO);
      std::vector<char*> args;
      for (auto& arg : argv) args.push_back(arg.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~ChildProcess() {
    if (pid_ > 0 && !status_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void signal(int signo) const { kill(pid_, signo); }
  std::optional<int> poll() {
    if (status_) return status_;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return status_;
  }
  std::optional<int> wait(LcmNode& node, double timeout_s) {
    node.spinUntil([&] { return poll().has_value(); }, timeout_s);
    return poll();
  }
  std::string log() const {
    std::ifstream in(stderr_path_);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }

 private:
  pid_t pid_ = -1;
  std::string stderr_path_;
  std::optional<int> status_;
};

int countOccurrences(const std::string& text, const std::string& needle) {
  int count = 0;
  for (auto pos = text.find(needle); pos != std::string::npos; pos = text.find(needle, pos + 1)) {
    ++count;
  }
  return count;
}

// The driver's view of the bus: every ATT_TRUTH in order (payload re-encoded with header.utime
// zeroed, for byte comparison), its receive time, and the latest heartbeat per process.
class Observer {
 public:
  Observer() : node_(makeConfig()) {
    SubscribeOptions truth_options;
    truth_options.delivery = Delivery::InOrder;
    truth_options.owed_from_seq0 = true;
    truth_options.newest_publisher_only = true;
    node_.subscribe<attitude_truth_t>(
        "ATT_TRUTH",
        [this](const attitude_truth_t& msg, const RxInfo& info) {
          attitude_truth_t copy = msg;
          copy.header.utime = 0;
          std::vector<std::uint8_t> bytes(static_cast<std::size_t>(copy.getEncodedSize()));
          copy.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
          payloads_.push_back(std::move(bytes));
          truths_.push_back(msg);
          recv_s_.push_back(static_cast<double>(info.recv_utime) * 1e-6);
          last_truth_s_ = monotonicNow();
        },
        truth_options);
    node_.subscribe<heartbeat_t>("HEARTBEAT", [this](const heartbeat_t& msg, const RxInfo&) {
      latest_[msg.process] = msg;
      if (msg.state == heartbeat_t::STATE_RUNNING) running_heartbeats_[msg.process].push_back(msg);
      if (msg.state == heartbeat_t::STATE_STALLED) saw_stalled_ = true;
      if (msg.state == heartbeat_t::STATE_PAUSED) saw_paused_ = true;
    });
  }
  LcmNode& node() { return node_; }

  // Serves the bus until the child exits, asking for truth it has not seen when the stream is
  // quiet (the last datagram lost shows no gap).
  std::optional<int> waitFor(ChildProcess& child, double timeout_s) {
    spinUntilAsking([&] { return child.poll().has_value(); }, timeout_s);
    return child.poll();
  }
  void spinFor(double seconds) {
    const double until = monotonicNow() + seconds;
    while (monotonicNow() < until) node_.spinOnce(until - monotonicNow());
  }
  bool spinUntil(const std::function<bool()>& done, double timeout_s) {
    return node_.spinUntil(done, timeout_s);
  }
  // spinUntil that asks for truth not seen when the stream goes quiet: the last
  // datagram of a full-speed burst lost shows no gap, and a dynamics that then holds (logger
  // window, pause) publishes nothing that would.
  bool spinUntilAsking(const std::function<bool()>& done, double timeout_s) {
    const double deadline = monotonicNow() + timeout_s;
    while (!done() && monotonicNow() < deadline) {
      node_.spinOnce(std::min(0.02, std::max(0.0, deadline - monotonicNow())));
      if (monotonicNow() - last_truth_s_ > 0.05) {
        node_.requestMissing("ATT_TRUTH");
        last_truth_s_ = monotonicNow();
      }
    }
    return done();
  }

  const std::vector<attitude_truth_t>& truths() const { return truths_; }
  const std::vector<std::vector<std::uint8_t>>& payloads() const { return payloads_; }
  const std::vector<double>& recvTimes() const { return recv_s_; }
  const heartbeat_t* heartbeat(const std::string& process) const {
    auto found = latest_.find(process);
    return found == latest_.end() ? nullptr : &found->second;
  }
  const std::vector<heartbeat_t>& runningHeartbeats(const std::string& process) {
    return running_heartbeats_[process];
  }
  bool sawStalled() const { return saw_stalled_; }
  bool sawPaused() const { return saw_paused_; }
  const attitude_truth_t* truthAt(SimMicros t) const {
    for (const auto& truth : truths_) {
      if (truth.header.sim_utime == t) return &truth;
    }
    return nullptr;
  }

 private:
  static NodeConfig makeConfig() {
    NodeConfig config;
    config.process_name = "dynamics-process-test";
    config.lcm_url = kUrl;
    config.heartbeat_period_s = 0.0;
    return config;
  }
  LcmNode node_;
  std::vector<attitude_truth_t> truths_;
  std::vector<std::vector<std::uint8_t>> payloads_;
  std::vector<double> recv_s_;
  double last_truth_s_ = 0.0;
  std::map<std::string, heartbeat_t> latest_;
  std::map<std::string, std::vector<heartbeat_t>> running_heartbeats_;
  bool saw_stalled_ = false;
  bool saw_paused_ = false;
};

class DynamicsProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/attsim-dynproc-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string writeScenario(const std::string& name, const std::string& yaml) {
    const std::string path = dir_ + "/" + name + ".yaml";
    std::ofstream(path) << yaml;
    return path;
  }
  std::vector<std::string> dynamicsArgs(const std::string& scenario,
                                        std::vector<std::string> extra) {
    std::vector<std::string> args{ATTSIM_DYNAMICS, "--lcm-url", kUrl, "--scenario", scenario};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  std::vector<std::string> responderArgs(const std::string& scenario,
                                         std::vector<std::string> extra) {
    std::vector<std::string> args{ATTSIM_COMMAND_RESPONDER, "--lcm-url", kUrl, "--scenario",
                                  scenario};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  std::string log(const std::string& name) const { return dir_ + "/" + name + ".log"; }

  // One lockstep run of dynamics + responder; returns the observer's truth payloads.
  std::vector<std::vector<std::uint8_t>> lockstepRun(const std::string& scenario,
                                                     const std::string& tag,
                                                     std::vector<std::string> responder_extra) {
    Observer observer;
    ChildProcess responder(responderArgs(scenario, responder_extra), log(tag + "-responder"));
    ChildProcess dynamics(dynamicsArgs(scenario, {}), log(tag + "-dynamics"));
    const auto status = observer.waitFor(dynamics, kRunTimeoutS);
    // Keep serving briefly: resend answers for the last truth may still be in flight.
    observer.spinUntil([&] { return false; }, 0.2);
    responder.signal(SIGTERM);
    EXPECT_EQ(responder.wait(observer.node(), kStopTimeoutS), std::optional<int>(0));
    EXPECT_EQ(status, std::optional<int>(0)) << dynamics.log();
    return observer.payloads();
  }

  std::string dir_;
};

// Isotropic, no wheels, no disturbances: the DESIGN.md §2 convention case.
const char* kConventionScenario = R"(
run: {duration: 10.0, clock: lockstep}
spacecraft:
  inertia: [[10, 0, 0], [0, 10, 0], [0, 0, 10]]
  initial: {q_ib: [0, 0, 0.70710678118654752, 0.70710678118654752], omega_b: [0.1, 0, 0]}
  wheels: []
disturbances: {gravity_gradient: false}
processes:
  controller: {enabled: false}
  logger: {enabled: false}
)";

TEST_F(DynamicsProcess, ConventionCaseMatchesExactQuaternionThroughTheProcess) {
  // RK4 at 1 ms on a constant body rate: the global error over 10 s is ~1e-14; 1e-9 is the
  // issue's bound, which the literal (inertial-rate) reading misses by ~0.68.
  constexpr double kQuaternionTolerance = 1e-9;
  const std::string scenario = writeScenario("convention", kConventionScenario);
  Observer observer;
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0)) << dynamics.log();
  ASSERT_EQ(observer.truths().size(), 1001u) << "truth at every 10 ms instant, t = 0 included";
  const attitude_truth_t* last = observer.truthAt(10 * kMicrosPerSecond);
  ASSERT_NE(last, nullptr);
  const Quaternion q0 = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  const Quaternion expected =
      (q0 * Quaternion(Vec3::UnitX() * std::sin(0.5), std::cos(0.5))).canonical();
  std::cout << "q_ib(10 s) = [" << last->q_ib[0] << ", " << last->q_ib[1] << ", " << last->q_ib[2]
            << ", " << last->q_ib[3] << "]\n";
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(last->q_ib[i], expected.coeffs()[i], kQuaternionTolerance);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(last->omega_b[i], i == 0 ? 0.1 : 0.0);
}

// Ideal actuator, isotropic body at rest: a z torque gives ω_z(t) = τ (t − t_on) / J exactly.
const char* kIdealActuatorScenario = R"(
run: {duration: 2.0, clock: lockstep}
spacecraft:
  inertia: [[10, 0, 0], [0, 10, 0], [0, 0, 10]]
  initial: {q_ib: [0, 0, 0, 1], omega_b: [0, 0, 0]}
  wheels: []
disturbances: {gravity_gradient: false}
processes:
  controller: {enabled: true}
  logger: {enabled: false}
)";

TEST_F(DynamicsProcess, CommandIsAppliedFromItsValidFromInstant) {
  // ω stays along z, so ω × Jω = 0 and RK4 integrates the constant ω̇ exactly up to rounding.
  constexpr double kRateTolerance = 1e-12;  // [rad/s] a few hundred ulp of 1e-3
  constexpr double kTorque = 0.01;          // [N m]
  constexpr double kInertia = 10.0;         // [kg m^2]
  const std::string scenario = writeScenario("ideal", kIdealActuatorScenario);
  Observer observer;
  ChildProcess responder(responderArgs(scenario, {"--torque-b", "0", "0", "0.01", "--from", "1.0"}),
                         log("responder"));
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0)) << dynamics.log();
  responder.signal(SIGTERM);
  ASSERT_EQ(observer.truths().size(), 201u);
  for (const attitude_truth_t& truth : observer.truths()) {
    const double t = microsToSeconds(truth.header.sim_utime);
    // Truth at a control instant is published before that instant's command exists (the
    // controller acts on it), so it still shows the previous hold; from the next step on the
    // new command is applied.
    const bool torque_on = truth.header.sim_utime > kMicrosPerSecond;
    EXPECT_EQ(truth.torque_control_b[2], torque_on ? kTorque : 0.0) << "t = " << t;
    const double expected_rate = t > 1.0 ? kTorque * (t - 1.0) / kInertia : 0.0;
    EXPECT_NEAR(truth.omega_b[2], expected_rate, kRateTolerance) << "t = " << t;
    EXPECT_EQ(truth.omega_b[0], 0.0);
  }
}

// Full default spacecraft: 4 wheels, gravity gradient, products of inertia, tumbling start.
const char* kWheelScenario = R"(
run: {duration: 3.0, clock: lockstep, seed: 7}
disturbances: {gravity_gradient: true, torque_noise_sigma: 1e-6}
processes:
  controller: {enabled: true}
  logger: {enabled: false}
)";

TEST_F(DynamicsProcess, LockstepTruthIsByteIdenticalAcrossTwoRuns) {
  const std::string scenario = writeScenario("wheels", kWheelScenario);
  const std::vector<std::string> responder{"--wheel-torque", "0.02", "--from", "0.5"};
  const auto first = lockstepRun(scenario, "first", responder);
  const auto second = lockstepRun(scenario, "second", responder);
  ASSERT_EQ(first.size(), 301u);
  ASSERT_EQ(second.size(), first.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    ASSERT_EQ(first[i], second[i]) << "truth message " << i << " differs";
  }
}

TEST_F(DynamicsProcess, LockstepUnderFivePercentLossIsByteIdenticalAndCompletes) {
  const std::string scenario = writeScenario("wheels", kWheelScenario);
  const std::vector<std::string> responder{"--wheel-torque", "0.02", "--from", "0.5"};
  const auto reference = lockstepRun(scenario, "clean", responder);
  // REFERENCES.md "Fault injection": the kernel has no netem; nftables drops 5 % of LCM's
  // datagrams on input, for every process of this private namespace (the driver included).
  ASSERT_EQ(std::system("nft add table inet lossy && nft add chain inet lossy in "
                        "'{ type filter hook input priority 0; }' && nft add rule inet lossy in "
                        "udp dport 7667 numgen random mod 100 '<' 5 counter drop"),
            0);
  const double start = monotonicNow();
  const auto lossy = lockstepRun(scenario, "lossy", responder);
  const double wall = monotonicNow() - start;
  std::system("nft list table inet lossy | grep -o 'packets [0-9]*' | sed 's/^/dropped /'");
  std::cout << "lossy lockstep run of 3 s sim: " << wall << " s wall\n";
  ASSERT_EQ(reference.size(), 301u);
  ASSERT_EQ(lossy.size(), reference.size());
  for (std::size_t i = 0; i < reference.size(); ++i) {
    ASSERT_EQ(lossy[i], reference[i]) << "truth message " << i << " differs";
  }
}

const char* kRealtimeScenario = R"(
run: {duration: 3.0, clock: realtime}
spacecraft:
  inertia: [[10, 0, 0], [0, 10, 0], [0, 0, 10]]
  initial: {q_ib: [0, 0, 0, 1], omega_b: [0, 0, 0]}
  wheels: []
disturbances: {gravity_gradient: false}
controller: {command_timeout: 0.5}
processes:
  controller: {enabled: true}
  logger: {enabled: false}
)";

TEST_F(DynamicsProcess, RealtimePacesTruthAndWatchdogZeroesTorqueWhenCommandsStop) {
  // Sanity bounds only (speed and jitter are for the benchmark): on a 2-core machine shared by
  // parallel compilers (load average 7-12) single wake-ups were measured late by up to 340 ms,
  // p99 6-134 ms, on the publisher side too (unloaded: p99 ~130 us); so the p99 is printed, not
  // asserted. The mean period is what absolute deadlines guarantee (drift shows there); the
  // median jitter bound only catches a pacing loop that is broken outright.
  constexpr double kMeanPeriodTolerance = 0.02;  // [-] relative, of the 10 ms period
  constexpr double kJitterMedianBoundS = 0.005;  // [s] half a period
  constexpr double kTorque = 0.01;               // [N m]
  const std::string scenario = writeScenario("realtime", kRealtimeScenario);
  Observer observer;
  ChildProcess responder(
      responderArgs(scenario, {"--torque-b", "0", "0", "0.01", "--until", "1.0"}),
      log("responder"));
  observer.spinFor(0.3);  // let the responder subscribe before truth starts flowing
  const double start = monotonicNow();
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0)) << dynamics.log();
  const double wall = monotonicNow() - start;
  responder.signal(SIGTERM);

  const auto& times = observer.recvTimes();
  ASSERT_GE(times.size(), 290u) << "realtime delivery may lose a few datagrams, not more";
  std::vector<double> jitter;
  for (std::size_t i = 1; i < times.size(); ++i) {
    const SimMicros dt_sim =
        observer.truths()[i].header.sim_utime - observer.truths()[i - 1].header.sim_utime;
    jitter.push_back(std::fabs((times[i] - times[i - 1]) - microsToSeconds(dt_sim)));
  }
  std::sort(jitter.begin(), jitter.end());
  const double mean_period = (times.back() - times.front()) /
                             microsToSeconds(observer.truths().back().header.sim_utime -
                                             observer.truths().front().header.sim_utime) *
                             microsToSeconds(kTruthPeriodUs);
  const double p99 = jitter[jitter.size() * 99 / 100];
  const double median = jitter[jitter.size() / 2];
  std::printf(
      "realtime: %zu truth messages, mean period %.6f s (nominal 0.010000), jitter median "
      "%.1f us, p99 %.1f us, max %.1f us, 3 s sim in %.3f s wall\n",
      times.size(), mean_period, median * 1e6, p99 * 1e6, jitter.back() * 1e6, wall);
  for (const heartbeat_t& hb : observer.runningHeartbeats("attsim-dynamics")) {
    std::printf(
        "dynamics heartbeat (publisher side, 1 s window): rate %.2f Hz, p99 jitter "
        "%.1f us, max %.1f us\n",
        hb.rate_hz, hb.jitter_p99_us, hb.jitter_max_us);
  }
  EXPECT_NEAR(mean_period, 0.01, 0.01 * kMeanPeriodTolerance);
  EXPECT_LT(median, kJitterMedianBoundS);

  // The responder answers up to t = 1.0 s; the watchdog (0.5 s) must zero the torque after
  // 1.5 s plus slack. Each trip is said once and each release once (a scheduler stall of the
  // responder beyond 0.5 s under load may add a trip-release pair, which is correct behaviour).
  bool saw_torque = false;
  for (const attitude_truth_t& truth : observer.truths()) {
    const double t = microsToSeconds(truth.header.sim_utime);
    if (truth.torque_control_b[2] == kTorque) saw_torque = true;
    if (t > 1.7) {
      EXPECT_EQ(truth.torque_control_b[2], 0.0) << "t = " << t;
    }
  }
  EXPECT_TRUE(saw_torque);
  const int trips = countOccurrences(dynamics.log(), "WATCHDOG");
  EXPECT_GE(trips, 1) << dynamics.log();
  EXPECT_EQ(trips, countOccurrences(dynamics.log(), "commands are back") + 1) << dynamics.log();
}

TEST_F(DynamicsProcess, BadCommandsAreRejectedCountedAndTheLastValidCommandStays) {
  constexpr double kTorque = 0.01;  // [N m]
  const std::string scenario = writeScenario("bad", std::string(kRealtimeScenario) + "\n");
  Observer observer;
  ChildProcess dynamics(
      dynamicsArgs(scenario, {"--duration", "100", "--set", "controller.command_timeout=100"}),
      log("dynamics"));
  ASSERT_TRUE(observer.spinUntil([&] { return observer.truths().size() >= 5; }, kRunTimeoutS));
  auto publish = [&](actuator_command_t command) {
    command.valid_from_sim_utime = observer.truths().back().header.sim_utime;
    command.num_wheels = static_cast<std::int8_t>(command.wheel_torque.size());
    observer.node().publish("ACTUATOR_CMD", command);
    observer.spinFor(0.05);
  };
  actuator_command_t good{};
  good.torque_b[2] = kTorque;
  publish(good);
  observer.spinFor(0.1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  actuator_command_t bad = good;
  bad.torque_b[0] = nan;
  publish(bad);
  bad.torque_b[0] = inf;
  publish(bad);
  bad.torque_b[0] = -1e12;  // far beyond any actuator: corrupt, not to be saturated
  publish(bad);
  bad.torque_b[0] = 0.0;
  bad.wheel_torque = {0.1, 0.1};  // wheels on a spacecraft that has none
  publish(bad);
  // A wrong array length on the wire: num_wheels 2 with the bytes of 1 wheel (truncated).
  {
    actuator_command_t one = good;
    one.num_wheels = 1;
    one.wheel_torque = {0.1};
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(one.getEncodedSize()));
    one.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    bytes[8 + 32 + 24] = 2;  // num_wheels follows the fingerprint, header (4 x i64), torque_b
    observer.node().lcm().publish("ACTUATOR_CMD", bytes.data(),
                                  static_cast<unsigned>(bytes.size()));
  }
  ASSERT_TRUE(observer.spinUntil(
      [&] {
        const heartbeat_t* hb = observer.heartbeat("attsim-dynamics");
        return hb != nullptr && hb->rejected >= 4 && hb->decode_errors >= 1;
      },
      5.0));
  const heartbeat_t* hb = observer.heartbeat("attsim-dynamics");
  EXPECT_EQ(hb->rejected, 4);
  EXPECT_EQ(hb->decode_errors, 1);
  observer.spinFor(0.2);
  const attitude_truth_t& last = observer.truths().back();
  EXPECT_EQ(last.torque_control_b[2], kTorque) << "the last valid command stays";
  EXPECT_EQ(last.torque_control_b[0], 0.0);
  for (const auto& truth : observer.truths()) {
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(std::isfinite(truth.omega_b[i]));
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(std::isfinite(truth.q_ib[i]));
  }
  dynamics.signal(SIGTERM);
  EXPECT_EQ(dynamics.wait(observer.node(), kStopTimeoutS), std::optional<int>(0));
}

TEST_F(DynamicsProcess, LockstepRejectedCommandsDoNotStallAndTheLastValidOneStays) {
  // Every 4th control instant the responder sends a NaN torque: rejected, counted, and the
  // instant counts as answered; the held torque (the same 0.01 N m) stays, so ω_z grows exactly
  // as if every command had been good.
  constexpr double kRateTolerance = 1e-12;  // [rad/s] rounding of 40 steps of RK4, see above
  const std::string scenario = writeScenario("ideal", kIdealActuatorScenario);
  Observer observer;
  ChildProcess responder(
      responderArgs(scenario, {"--torque-b", "0", "0", "0.01", "--bad-every", "4"}),
      log("responder"));
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0)) << dynamics.log();
  responder.signal(SIGTERM);
  // 41 control instants (0, 0.05, ..., 2.0 s); the 4th, 8th, ... 40th are bad: 10 rejected.
  EXPECT_NE(dynamics.log().find("10 commands rejected"), std::string::npos) << dynamics.log();
  const attitude_truth_t* last = observer.truthAt(2 * kMicrosPerSecond);
  ASSERT_NE(last, nullptr);
  EXPECT_NEAR(last->omega_b[2], 0.01 * 2.0 / 10.0, kRateTolerance);
}

TEST_F(DynamicsProcess, LockstepStallIsReportedAndSigtermStopsCleanly) {
  const std::string scenario = writeScenario("ideal", kIdealActuatorScenario);
  Observer observer;
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));  // no responder at all
  ASSERT_TRUE(observer.spinUntil([&] { return observer.sawStalled(); }, 5.0))
      << "heartbeat STATE_STALLED while waiting for the t = 0 command";
  const heartbeat_t* hb = observer.heartbeat("attsim-dynamics");
  ASSERT_NE(hb, nullptr);
  EXPECT_NE(hb->note.find("ACTUATOR_CMD"), std::string::npos) << hb->note;
  EXPECT_EQ(observer.truths().size(), 1u) << "only the t = 0 truth: it must not run ahead";
  dynamics.signal(SIGTERM);
  EXPECT_EQ(dynamics.wait(observer.node(), kStopTimeoutS), std::optional<int>(0));
  EXPECT_GE(countOccurrences(dynamics.log(), "STALLED"), 1);
  observer.spinFor(0.1);
  EXPECT_EQ(observer.heartbeat("attsim-dynamics")->state, heartbeat_t::STATE_STOPPING);
}

TEST_F(DynamicsProcess, ResumeContinuesFromTheCheckpointNotFromZero) {
  // Tumbling default spacecraft with gravity gradient and noise, no controller: the trajectory
  // is a pure function of the scenario, so the resumed run must reproduce the uninterrupted one.
  const std::string scenario = writeScenario("resume", R"(
run: {duration: 4.0, clock: lockstep, checkpoint_interval: 1.0}
disturbances: {gravity_gradient: true, torque_noise_sigma: 1e-6}
processes:
  controller: {enabled: false}
  logger: {enabled: false}
)");
  auto zeroed = [](attitude_truth_t truth) {
    truth.header.utime = truth.header.seq = truth.header.publisher_id = 0;
    return truth;
  };
  attitude_truth_t reference_at_3s{};
  {
    Observer observer;
    ChildProcess dynamics(dynamicsArgs(scenario, {}), log("reference"));
    ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0));
    ASSERT_NE(observer.truthAt(3 * kMicrosPerSecond), nullptr);
    reference_at_3s = zeroed(*observer.truthAt(3 * kMicrosPerSecond));
  }
  const std::string run_dir = dir_ + "/run";
  {
    // Killed without warning in realtime somewhere after 2.2 s of sim time.
    Observer observer;
    ChildProcess dynamics(dynamicsArgs(scenario, {"--clock", "realtime", "--run-dir", run_dir}),
                          log("killed"));
    ASSERT_TRUE(observer.spinUntil(
        [&] {
          return !observer.truths().empty() && observer.truths().back().header.sim_utime >= 2200000;
        },
        kRunTimeoutS));
    dynamics.signal(SIGKILL);
    EXPECT_EQ(dynamics.wait(observer.node(), kStopTimeoutS), std::optional<int>(128 + SIGKILL));
  }
  Observer observer;
  ChildProcess dynamics(
      dynamicsArgs(scenario, {"--run-dir", run_dir, "--resume", "--instance", "2"}),
      log("resumed"));
  ASSERT_EQ(observer.waitFor(dynamics, kRunTimeoutS), std::optional<int>(0)) << dynamics.log();
  ASSERT_FALSE(observer.truths().empty());
  EXPECT_EQ(observer.truths().front().header.sim_utime, 2 * kMicrosPerSecond)
      << "resumed at the last checkpoint (2 s), not at 0";
  EXPECT_EQ(observer.truths().front().header.publisher_id, 2);
  EXPECT_EQ(observer.truths().back().header.sim_utime, 4 * kMicrosPerSecond);
  const attitude_truth_t* resumed = observer.truthAt(3 * kMicrosPerSecond);
  ASSERT_NE(resumed, nullptr);
  attitude_truth_t a = zeroed(*resumed);
  std::vector<std::uint8_t> bytes_a(static_cast<std::size_t>(a.getEncodedSize()));
  std::vector<std::uint8_t> bytes_b(static_cast<std::size_t>(reference_at_3s.getEncodedSize()));
  a.encode(bytes_a.data(), 0, static_cast<int>(bytes_a.size()));
  reference_at_3s.encode(bytes_b.data(), 0, static_cast<int>(bytes_b.size()));
  EXPECT_EQ(bytes_a, bytes_b) << "resumed truth at 3 s equals the uninterrupted run's, bit for bit";
}

TEST_F(DynamicsProcess, SimControlPausesStepsResumesAndStops) {
  const std::string scenario = writeScenario("control", R"(
run: {duration: 100000.0, clock: realtime}
disturbances: {gravity_gradient: false}
processes:
  controller: {enabled: false}
  logger: {enabled: false}
)");
  Observer observer;
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_TRUE(observer.spinUntil([&] { return observer.truths().size() >= 10; }, kRunTimeoutS));
  auto control = [&](std::int8_t action, SimMicros step_us = 0) {
    sim_control_t msg{};
    msg.action = action;
    msg.step_sim_utime = step_us;
    observer.node().publish("SIM_CONTROL", msg);
  };
  control(sim_control_t::ACTION_PAUSE);
  observer.spinFor(0.3);
  const SimMicros paused_at = observer.truths().back().header.sim_utime;
  observer.spinFor(0.5);
  EXPECT_EQ(observer.truths().back().header.sim_utime, paused_at) << "no truth while paused";
  EXPECT_TRUE(observer.spinUntil([&] { return observer.sawPaused(); }, 2.0));
  control(sim_control_t::ACTION_STEP, 200000);  // 0.2 s of sim time, then pause again
  observer.spinFor(0.8);
  EXPECT_EQ(observer.truths().back().header.sim_utime, paused_at + 200000);
  control(sim_control_t::ACTION_RESUME);
  observer.spinFor(0.3);
  EXPECT_GT(observer.truths().back().header.sim_utime, paused_at + 300000);
  control(sim_control_t::ACTION_STOP);
  EXPECT_EQ(observer.waitFor(dynamics, kStopTimeoutS), std::optional<int>(0));
}

TEST_F(DynamicsProcess, LockstepStaysWithinTheLoggerWindowOnceLogProgressIsSeen) {
  // protocol.md: with processes.logger.enabled the dynamics stays at most 2 s of sim time ahead
  // of LOG_PROGRESS.complete_sim_utime (dynamics_main.cpp kLoggerWindowUs). Before any
  // LOG_PROGRESS it runs free (a logger that never reports must not stall the run).
  constexpr SimMicros kWindowUs = 2 * kMicrosPerSecond;
  const std::string scenario = writeScenario("logger", R"(
run: {duration: 5000.0, clock: lockstep}
processes:
  controller: {enabled: false}
  logger: {enabled: true}
)");
  Observer observer;
  auto progress = [&](SimMicros complete_us) {
    log_progress_t msg{};
    msg.header.sim_utime = complete_us;
    msg.complete_sim_utime = complete_us;
    observer.node().publish("LOG_PROGRESS", msg);
  };
  ChildProcess dynamics(dynamicsArgs(scenario, {}), log("dynamics"));
  ASSERT_TRUE(observer.spinUntil([&] { return !observer.truths().empty(); }, kRunTimeoutS));
  // "Complete up to 0 s": it stops wherever it is (already beyond the window).
  SimMicros reached = -1;
  for (int i = 0; i < 50; ++i) {
    progress(0);
    observer.spinFor(0.1);
    const SimMicros now = observer.truths().back().header.sim_utime;
    if (now == reached) break;
    reached = now;
  }
  ASSERT_LT(reached, 5000 * kMicrosPerSecond) << "finished before LOG_PROGRESS was seen";
  observer.spinFor(0.3);
  ASSERT_EQ(observer.truths().back().header.sim_utime, reached) << "it must hold still";
  const SimMicros complete = reached + kMicrosPerSecond;
  // Repeated like the real logger's periodic LOG_PROGRESS: one datagram may be lost on a loaded
  // machine (the suite failed once here, 1 run in ~10, waiting on a single message).
  // Asking for unseen truth: the fresh-clone suite once failed here (advanced false at load ~5)
  // while nothing asked for the burst's last datagram.
  bool advanced = false;
  for (int i = 0; i < 50 && !advanced; ++i) {
    progress(complete);
    advanced = observer.spinUntilAsking(
        [&] { return observer.truths().back().header.sim_utime >= complete + kWindowUs; }, 0.1);
  }
  ASSERT_TRUE(advanced) << "newest truth heard " << observer.truths().back().header.sim_utime
                        << " us, held at " << reached << " us, LOG_PROGRESS " << complete
                        << " us\n"
                        << dynamics.log();
  observer.spinFor(0.3);
  EXPECT_EQ(observer.truths().back().header.sim_utime, complete + kWindowUs)
      << "advances exactly to the end of the window";
  dynamics.signal(SIGTERM);
  EXPECT_EQ(observer.waitFor(dynamics, kStopTimeoutS), std::optional<int>(0)) << dynamics.log();
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("dynamics_process_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
