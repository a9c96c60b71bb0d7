// Multi-process tests of attsim-gyro and attsim-star-tracker: the real processes, over udpm,
// inside a private network namespace made by scripts/netns-run (this driver refuses to run
// anywhere else). The driver is the truth source: it publishes ATT_TRUTH through its own LcmNode
// (so it answers resend requests like the dynamics), as fast as the sensors keep up (it stays at
// most kFlowWindow ahead of their outputs, as the dynamics does with the logger), and reads GYRO,
// STAR_TRACKER and HEARTBEAT back.
//
// The truth is analytic: constant body rate omega_b, q_ib(t) = q0 ⊗ exp(omega_b t) (seed eq 33
// for constant rate), theta_b(t) = omega_b t, a fixed position_i.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "core/allan.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"
#include "core/network_namespace.hpp"
#include "core/quaternion.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "sensors/sensor_scenario.hpp"
#include "sensors/star_tracker_model.hpp"

namespace attsim {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";  // TTL 0, private namespace
constexpr double kStartTimeoutS = 10.0;  // [s] a process is up once its RUNNING heartbeat is seen
constexpr double kRunTimeoutS = 60.0;    // [s] bound on one lockstep run on a loaded 2-core box
constexpr double kExitTimeoutS = 5.0;    // [s] SIGTERM to exit
// [us] the truth source stays at most this far (sim time) ahead of every sensor's output.
constexpr SimMicros kFlowWindow = 2 * kMicrosPerSecond;
constexpr double kResendAfterS = 0.005;  // [s] driver: silence before asking for a lost last msg

// A child process (stdout/stderr inherited, so its log lands in the CTest output).
class ChildProcess {
 public:
  explicit ChildProcess(std::vector<std::string> argv) {
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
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

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
};

struct TruthProfile {
  Vec3 omega_b = Vec3::Zero();                // [rad/s] constant body rate
  Quaternion q0_ib = Quaternion::identity();  // [-] attitude at t = 0
  Vec3 position_i = Vec3::Zero();             // [m] fixed; zero: no Earth check
  std::set<std::int64_t> nan_indices;         // truth instants published with a NaN omega_b
  std::set<std::int64_t> garbage_before;      // truth instants preceded by a random datagram

  Quaternion attitude(SimMicros t) const {
    return (q0_ib * Quaternion::fromRotationVector(omega_b * microsToSeconds(t)))
        .normalized()
        .canonical();
  }
  attitude_truth_t message(SimMicros t, std::int64_t index) const {
    attitude_truth_t truth{};
    truth.header.sim_utime = t;
    attitude(t).toArray(truth.q_ib);
    const Vec3 theta_b = omega_b * microsToSeconds(t);
    for (int axis = 0; axis < 3; ++axis) {
      truth.omega_b[axis] = omega_b[axis];
      truth.theta_b[axis] = theta_b[axis];
      truth.position_i[axis] = position_i[axis];
    }
    truth.num_wheels = 0;
    if (nan_indices.count(index) != 0) {
      truth.omega_b[1] = std::numeric_limits<double>::quiet_NaN();
    }
    return truth;
  }
};

// The driver node: truth out, sensor outputs and heartbeats in.
class Bench {
 public:
  // publisher_id 1: as attsim-dynamics in lockstep (--instance 1), like every sensor.
  explicit Bench(std::int64_t publisher_id = 1) : node_(makeConfig(publisher_id)) {
    SubscribeOptions in_order;
    in_order.delivery = Delivery::InOrder;
    in_order.owed_from_seq0 = true;
    in_order.newest_publisher_only = true;
    node_.subscribe<gyro_t>(
        "GYRO", [this](const gyro_t& msg, const RxInfo&) { gyro.push_back(msg); }, in_order);
    node_.subscribe<star_tracker_t>(
        "STAR_TRACKER",
        [this](const star_tracker_t& msg, const RxInfo&) { tracker.push_back(msg); }, in_order);
    // HEARTBEAT raw, not through the node's sequencing: in lockstep every process publishes with
    // publisher_id = --instance (1 here), so the node would take the gyro's and the tracker's
    // heartbeats for one stream and drop one of them as duplicates.
    node_.lcm().subscribeFunction(node_.channelName("HEARTBEAT"), &Bench::onHeartbeat, this);
  }
  LcmNode& node() { return node_; }
  static void onHeartbeat(const lcm::ReceiveBuffer* rbuf, const std::string&, Bench* bench) {
    heartbeat_t msg;
    if (decodeChecked(rbuf->data, static_cast<int>(rbuf->data_size), msg).ok()) {
      bench->heartbeats[msg.process] = msg;
    }
  }

  bool awaitRunning(const std::string& process) {
    const bool up = node_.spinUntil(
        [&] {
          auto found = heartbeats.find(process);
          return found != heartbeats.end() && found->second.state == heartbeat_t::STATE_RUNNING;
        },
        kStartTimeoutS);
    if (!up) {
      std::cerr << "no RUNNING heartbeat from " << process << "; heartbeats from:";
      for (const auto& [name, hb] : heartbeats)
        std::cerr << " " << name << "(" << int(hb.state) << ")";
      std::cerr << "; msgs_in " << node_.counters().msgs_in << " duplicates "
                << node_.counters().duplicates << std::endl;
    }
    return up;
  }

  // Publishes truth at k * period for k = 0 .. last_index, never more than kFlowWindow ahead of the
  // latest output of each sensor that is expected to answer, then waits until each has published
  // its last expected sample (sim_utime >= the given ones). False on timeout.
  bool runTruth(const TruthProfile& profile, SimMicros period_us, std::int64_t last_index,
                std::optional<SimMicros> gyro_last, std::optional<SimMicros> tracker_last) {
    const double deadline_s = monotonicNow() + kRunTimeoutS;
    std::int64_t next = 0;
    double last_progress_s = monotonicNow();
    double last_request_s = 0.0;
    std::size_t seen = 0;
    auto behind = [&](SimMicros t) {
      if (gyro_last && (gyro.empty() ? -1 : gyro.back().header.sim_utime) < t - kFlowWindow) {
        return true;
      }
      return tracker_last &&
             (tracker.empty() ? -1 : tracker.back().header.sim_utime) < t - kFlowWindow;
    };
    auto done = [&] {
      return next > last_index &&
             (!gyro_last || (!gyro.empty() && gyro.back().header.sim_utime >= *gyro_last)) &&
             (!tracker_last ||
              (!tracker.empty() && tracker.back().header.sim_utime >= *tracker_last));
    };
    std::uint64_t garbage_state = 0x9E3779B97F4A7C15ull;
    while (!done()) {
      if (monotonicNow() > deadline_s) return false;
      while (next <= last_index && !behind(next * period_us)) {
        if (profile.garbage_before.count(next) != 0) {
          std::vector<std::uint8_t> bytes(40);
          for (auto& byte : bytes) {
            garbage_state ^= garbage_state << 13;
            garbage_state ^= garbage_state >> 7;
            garbage_state ^= garbage_state << 17;
            byte = static_cast<std::uint8_t>(garbage_state);
          }
          node_.lcm().publish(node_.channelName("ATT_TRUTH"), bytes.data(),
                              static_cast<unsigned>(bytes.size()));
        }
        node_.publish("ATT_TRUTH", profile.message(next * period_us, next));
        ++next;
      }
      node_.spinOnce(0.001);
      const double now_s = monotonicNow();
      if (gyro.size() + tracker.size() != seen) {
        seen = gyro.size() + tracker.size();
        last_progress_s = now_s;
      } else if (now_s - last_progress_s > kResendAfterS && now_s - last_request_s > 0.02) {
        // A lost LAST message shows no gap: ask for anything after what we have.
        node_.requestMissing("GYRO");
        node_.requestMissing("STAR_TRACKER");
        last_request_s = now_s;
      }
    }
    return true;
  }

  std::vector<gyro_t> gyro;
  std::vector<star_tracker_t> tracker;
  std::map<std::string, heartbeat_t> heartbeats;

 private:
  static NodeConfig makeConfig(std::int64_t publisher_id) {
    NodeConfig config;
    config.publisher_id = publisher_id;
    config.process_name = "sensors-test-driver";
    config.lcm_url = kUrl;
    config.heartbeat_period_s = 0.0;
    config.install_signal_handlers = false;
    return config;
  }
  LcmNode node_;
};

std::vector<std::string> sensorArgs(const char* program, const std::vector<std::string>& sets,
                                    const std::string& clock = "lockstep") {
  std::vector<std::string> args{program, "--lcm-url", kUrl, "--clock", clock, "--log-level", "warn",
                                // The 10 Hz truth of these tests: no rate may exceed it.
                                "--set", "controller.rate_hz=10", "--set",
                                "sensors.gyro.rate_hz=10"};
  for (const std::string& set : sets) {
    args.push_back("--set");
    args.push_back(set);
  }
  return args;
}

// Stops a sensor with SIGTERM and returns its exit status (nullopt: did not exit in time).
std::optional<int> terminate(ChildProcess& child, Bench& bench) {
  child.signal(SIGTERM);
  bench.node().spinUntil([&] { return child.poll().has_value(); }, kExitTimeoutS);
  return child.poll();
}

// Payload bytes apart from header.utime (wall clock at publish).
template <class Msg>
std::vector<std::uint8_t> comparableBytes(Msg msg) {
  msg.header.utime = 0;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// ------------------------------------------------------------------------------------------------

// 2 h of zero-rate truth through attsim-gyro in lockstep: the ARW read off the GYRO messages at
// tau = 1 s is sigma_v. Truth and gyro at 10 Hz: tau = 1 s is then 10 samples (the -1/2 ARW
// region, where the rate random walk adds sigma_u^2 tau / 3 ~ 3e-20, nothing next to
// sigma_v^2 / tau = 1e-13), and 72,000 messages each way keep the run well under a minute, where
// the default 100 Hz would be 720,000.
TEST(GyroProcess, AllanDeviationOfTwoHoursOfZeroRateGyroMessagesGivesArw) {
  constexpr double kRateHz = 10.0;
  constexpr double kDurationS = 7200.0;
  constexpr SimMicros kPeriod = 100'000;
  constexpr std::int64_t kLast = static_cast<std::int64_t>(kDurationS * kRateHz);
  // Overlapping ADEV at m = 10 of N = 72,000 samples has a relative standard error of about
  // 1 / sqrt(N / m) ~ 1.2 % (IEEE 952 annex C); the issue allows 10 %.
  constexpr double kArwTolerance = 0.10;
  Bench bench;
  ChildProcess gyro(sensorArgs(ATTSIM_GYRO_PROGRAM,
                               {"run.truth_rate_hz=10", "sensors.gyro.rate_hz=10", "run.seed=7"}));
  ASSERT_TRUE(bench.awaitRunning("attsim-gyro"));
  const double start_s = monotonicNow();
  ASSERT_TRUE(bench.runTruth(TruthProfile{}, kPeriod, kLast, kLast * kPeriod, std::nullopt))
      << "lockstep run did not finish; GYRO received " << bench.gyro.size();
  std::cout << "2 h of 10 Hz truth -> GYRO in " << monotonicNow() - start_s << " s wall\n";
  ASSERT_EQ(terminate(gyro, bench), std::optional<int>(0));

  const Scenario scenario = Scenario::load("", {"sensors.gyro.rate_hz=10"});
  const GyroParams params = gyroParamsFromScenario(scenario);
  ASSERT_EQ(bench.gyro.size(), static_cast<std::size_t>(kLast + 1));  // every instant, t = 0 too
  EXPECT_FALSE(bench.gyro.front().valid);
  std::vector<std::vector<double>> angle(3, std::vector<double>{0.0});
  for (std::size_t k = 0; k < bench.gyro.size(); ++k) {
    const gyro_t& msg = bench.gyro[k];
    ASSERT_EQ(msg.header.sim_utime, static_cast<SimMicros>(k) * kPeriod);
    ASSERT_EQ(msg.header.seq, static_cast<std::int64_t>(k));
    if (k == 0) continue;
    ASSERT_TRUE(msg.valid) << "sample " << k;
    ASSERT_DOUBLE_EQ(msg.interval_s, 0.1);
    for (int axis = 0; axis < 3; ++axis) {
      angle[static_cast<std::size_t>(axis)].push_back(angle[static_cast<std::size_t>(axis)].back() +
                                                      msg.delta_theta_b[axis]);
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    const auto& theta = angle[static_cast<std::size_t>(axis)];
    const double adev = overlappingAllanDeviationFromAngle(theta, 1.0 / kRateHz, 10);
    std::cout << "axis " << axis << ": ADEV(1 s) = " << adev << " rad/s, sigma_v = " << params.arw
              << " (ratio " << adev / params.arw << ")\n";
    EXPECT_NEAR(adev / params.arw, 1.0, kArwTolerance) << "axis " << axis;
    // The mean rate is the configured initial bias, within 5 sigma of what ARW (sigma_v / sqrt(T))
    // and the bias walk (sigma_u sqrt(T / 3)) move it over T.
    const double mean_rate = theta.back() / kDurationS;
    const double spread =
        std::hypot(params.arw / std::sqrt(kDurationS), params.rrw * std::sqrt(kDurationS / 3.0));
    EXPECT_NEAR(mean_rate, params.initial_bias_b[axis], 5.0 * spread) << "axis " << axis;
  }
}

// The star tracker through the process: exposure at every k * T_st, published exactly at the first
// truth instant >= exposure + latency; while the boresight sweeps past the Sun and the Earth every
// exposure inside a cone is published invalid with STATUS_EXCLUSION; outside them the dropout
// fraction is the configured one; valid solutions are within a few sigma of the truth.
TEST(StarTrackerProcess,
     LatencyIsExactAndEveryScheduledSampleIsPublishedThroughExclusionAndDropouts) {
  constexpr SimMicros kTruthPeriod = 100'000;    // 10 Hz truth
  constexpr SimMicros kTrackerPeriod = 200'000;  // 5 Hz star tracker
  constexpr double kLatencyS = 0.25;  // not a truth multiple: published at exposure + 0.3 s
  constexpr SimMicros kExpectedDelay = 300'000;
  constexpr double kDropout = 0.2;
  constexpr std::int64_t kLast = 4000;  // 400 s of truth: more than one sweep at 0.02 rad/s
  const std::vector<std::string> sets{"run.truth_rate_hz=10",
                                      "sensors.star_tracker.rate_hz=5",
                                      "sensors.star_tracker.latency=0.25",
                                      "sensors.star_tracker.dropout_probability=0.2",
                                      "sensors.star_tracker.sun_direction_i=[0, 1, 0]",
                                      "run.seed=3"};
  TruthProfile profile;
  profile.omega_b = Vec3(0.02, 0.0, 0.0);           // below the 0.035 rad/s tracking limit
  profile.position_i = Vec3(0.0, 0.0, -6878137.0);  // nadir is inertial +z
  Bench bench;
  ChildProcess tracker(sensorArgs(ATTSIM_STAR_TRACKER_PROGRAM, sets));
  ASSERT_TRUE(bench.awaitRunning("attsim-star-tracker"));
  const SimMicros last_truth = kLast * kTruthPeriod;
  // The last exposure whose publication instant is within the truth published.
  const SimMicros last_publish =
      ((last_truth - kExpectedDelay) / kTrackerPeriod) * kTrackerPeriod + kExpectedDelay;
  ASSERT_TRUE(bench.runTruth(profile, kTruthPeriod, kLast, std::nullopt, last_publish))
      << "STAR_TRACKER received " << bench.tracker.size();
  ASSERT_EQ(terminate(tracker, bench), std::optional<int>(0));

  std::vector<std::string> scenario_sets{"controller.rate_hz=10", "sensors.gyro.rate_hz=10"};
  scenario_sets.insert(scenario_sets.end(), sets.begin(), sets.end());
  const Scenario scenario = Scenario::load("", scenario_sets);
  const StarTrackerParams params = starTrackerParamsFromScenario(scenario);
  ASSERT_DOUBLE_EQ(params.latency_s, kLatencyS);
  const StarTrackerModel geometry(params, 0);
  const Vec3 sun_i = sunDirectionFromScenario(scenario);

  const std::size_t expected =
      static_cast<std::size_t>((last_publish - kExpectedDelay) / kTrackerPeriod) + 1;
  ASSERT_EQ(bench.tracker.size(), expected);
  std::size_t excluded = 0, clear = 0, dropped = 0, valid = 0;
  for (std::size_t k = 0; k < bench.tracker.size(); ++k) {
    const star_tracker_t& msg = bench.tracker[k];
    const SimMicros exposure = static_cast<SimMicros>(k) * kTrackerPeriod;
    ASSERT_EQ(msg.exposure_sim_utime, exposure) << "sample " << k;
    ASSERT_EQ(msg.header.sim_utime, exposure + kExpectedDelay) << "sample " << k;
    const Quaternion q_true = profile.attitude(exposure);
    const bool blind =
        geometry.sunExcluded(q_true, sun_i) || geometry.earthExcluded(q_true, profile.position_i);
    if (blind) {
      ++excluded;
      ASSERT_FALSE(msg.valid) << "sample " << k;
      ASSERT_EQ(msg.status, star_tracker_t::STATUS_EXCLUSION) << "sample " << k;
      continue;
    }
    ++clear;
    if (!msg.valid) {
      ASSERT_EQ(msg.status, star_tracker_t::STATUS_DROPOUT) << "sample " << k;
      ++dropped;
      continue;
    }
    ++valid;
    ASSERT_EQ(msg.status, star_tracker_t::STATUS_OK);
    // 6 sigma of the roll noise bounds the whole error of every sample (p ~ 1e-9 each).
    const Vec3 error_b = attitudeErrorVector(q_true, Quaternion::fromArray(msg.q_ib));
    ASSERT_LT(error_b.norm(), 6.0 * params.sigma_roll_rad) << "sample " << k;
  }
  std::cout << expected << " samples: " << excluded << " excluded, " << dropped << " of " << clear
            << " clear ones dropped\n";
  // The sweep passes through both cones and out of them.
  EXPECT_GT(excluded, expected / 10);
  EXPECT_GT(clear, expected / 10);
  // Dropout fraction within 4 binomial standard deviations.
  const double n = static_cast<double>(clear);
  EXPECT_NEAR(static_cast<double>(dropped) / n, kDropout,
              4.0 * std::sqrt(kDropout * (1 - kDropout) / n));
}

// Lockstep determinism: the same scenario and seed give the same GYRO and STAR_TRACKER payloads
// (apart from header.utime; header.publisher_id is --instance) on two runs, the second with 5 % of
// all datagrams dropped on input (nft, inside the test's namespace) so that truth, outputs and
// resend requests are lost and recovered; another seed gives other payloads.
TEST(SensorProcesses, SameSeedGivesIdenticalPayloadsAndAnotherSeedDiffers) {
  constexpr SimMicros kPeriod = 100'000;
  constexpr std::int64_t kLast = 600;  // 60 s at 10 Hz
  TruthProfile profile;
  profile.omega_b = Vec3(0.001, -0.002, 0.0005);
  auto runOnce = [&](int seed, std::vector<std::vector<std::uint8_t>>* gyro_bytes,
                     std::vector<std::vector<std::uint8_t>>* tracker_bytes) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const std::vector<std::string> sets{
        "run.truth_rate_hz=10", "sensors.gyro.rate_hz=10", "sensors.star_tracker.rate_hz=5",
        "sensors.star_tracker.dropout_probability=0.3", "run.seed=" + std::to_string(seed)};
    Bench bench;
    ChildProcess gyro(sensorArgs(ATTSIM_GYRO_PROGRAM, sets));
    ChildProcess tracker(sensorArgs(ATTSIM_STAR_TRACKER_PROGRAM, sets));
    ASSERT_TRUE(bench.awaitRunning("attsim-gyro"));
    ASSERT_TRUE(bench.awaitRunning("attsim-star-tracker"));
    ASSERT_TRUE(bench.runTruth(profile, kPeriod, kLast, kLast * kPeriod, kLast * kPeriod));
    ASSERT_EQ(terminate(gyro, bench), std::optional<int>(0));
    ASSERT_EQ(terminate(tracker, bench), std::optional<int>(0));
    const NodeCounters& counters = bench.node().counters();
    std::cout << "seed " << seed << ": driver saw " << counters.seq_gaps << " missing seqs, sent "
              << counters.resend_requests_sent << " resend requests, resent "
              << counters.resent_msgs << " truth messages, gave up " << counters.gaps_given_up
              << " gaps\n";
    EXPECT_EQ(counters.gaps_given_up, 0);
    ASSERT_FALSE(bench.gyro.empty());
    EXPECT_EQ(bench.gyro.front().header.publisher_id, 1);  // --instance default
    for (const gyro_t& msg : bench.gyro) gyro_bytes->push_back(comparableBytes(msg));
    for (const star_tracker_t& msg : bench.tracker) tracker_bytes->push_back(comparableBytes(msg));
  };
  std::vector<std::vector<std::uint8_t>> gyro_a, gyro_b, gyro_c, tracker_a, tracker_b, tracker_c;
  runOnce(11, &gyro_a, &tracker_a);
  ASSERT_EQ(std::system("nft add table inet attsim_sensors_lossy && "
                        "nft add chain inet attsim_sensors_lossy in "
                        "'{ type filter hook input priority 0; }' && "
                        "nft add rule inet attsim_sensors_lossy in udp dport 7667 "
                        "numgen random mod 100 '<' 5 drop"),
            0)
      << "could not install the packet-loss rule";
  runOnce(11, &gyro_b, &tracker_b);
  [[maybe_unused]] const int cleanup = std::system("nft delete table inet attsim_sensors_lossy");
  runOnce(12, &gyro_c, &tracker_c);
  ASSERT_EQ(gyro_a.size(), static_cast<std::size_t>(kLast + 1));
  ASSERT_EQ(tracker_a.size(), static_cast<std::size_t>(kLast / 2 + 1));
  EXPECT_TRUE(gyro_a == gyro_b) << "same seed, different GYRO payloads";
  EXPECT_TRUE(tracker_a == tracker_b) << "same seed, different STAR_TRACKER payloads";
  ASSERT_EQ(gyro_c.size(), gyro_a.size());
  ASSERT_EQ(tracker_c.size(), tracker_a.size());
  std::size_t gyro_same = 0, tracker_same = 0;
  for (std::size_t k = 1; k < gyro_a.size(); ++k) gyro_same += gyro_a[k] == gyro_c[k] ? 1 : 0;
  for (std::size_t k = 0; k < tracker_a.size(); ++k) {
    tracker_same += tracker_a[k] == tracker_c[k] ? 1 : 0;
  }
  EXPECT_EQ(gyro_same, 0u) << "another seed gave identical GYRO samples";
  // Invalid samples (dropouts in both runs) carry no noise and may coincide; valid ones must not.
  EXPECT_LT(tracker_same, tracker_a.size() / 2) << "another seed gave the same STAR_TRACKER output";
}

// NaN truth and undecodable datagrams: counted in the heartbeat (rejected, decode_errors), the
// samples due at the NaN instants published invalid with STATUS_TRUTH_INVALID, the next gyro
// sample spans the gap with the exact increment, both processes survive and exit 0 on SIGTERM.
TEST(SensorProcesses, NanAndMalformedTruthAreCountedAndSurvived) {
  constexpr SimMicros kPeriod = 100'000;  // 10 Hz truth, gyro and tracker at 10 and 5 Hz
  constexpr std::int64_t kLast = 100;
  // [rad] delta_theta over 0.2 s: noise sigma_v sqrt(0.2) ~ 1.4e-7 and bias 1e-7; 1e-6 is > 5
  // sigma.
  constexpr double kIncrementTolerance = 1e-6;
  TruthProfile profile;
  profile.omega_b = Vec3(0.003, 0.0, -0.001);
  profile.nan_indices = {20, 21, 50};  // 20, 50: tracker exposures (even); 21: not
  profile.garbage_before = {10, 30, 31, 70};
  const std::vector<std::string> sets{"run.truth_rate_hz=10", "sensors.gyro.rate_hz=10",
                                      "sensors.star_tracker.rate_hz=5"};
  Bench bench;
  ChildProcess gyro(sensorArgs(ATTSIM_GYRO_PROGRAM, sets));
  ChildProcess tracker(sensorArgs(ATTSIM_STAR_TRACKER_PROGRAM, sets));
  ASSERT_TRUE(bench.awaitRunning("attsim-gyro"));
  ASSERT_TRUE(bench.awaitRunning("attsim-star-tracker"));
  ASSERT_TRUE(bench.runTruth(profile, kPeriod, kLast, kLast * kPeriod, kLast * kPeriod));

  // Counters arrive with the next heartbeats (1 Hz).
  const auto counted = [&](const char* process) {
    auto found = bench.heartbeats.find(process);
    return found != bench.heartbeats.end() &&
           found->second.rejected == static_cast<std::int64_t>(profile.nan_indices.size()) &&
           found->second.decode_errors == static_cast<std::int64_t>(profile.garbage_before.size());
  };
  EXPECT_TRUE(bench.node().spinUntil(
      [&] { return counted("attsim-gyro") && counted("attsim-star-tracker"); }, 3.0))
      << "gyro rejected " << bench.heartbeats["attsim-gyro"].rejected << " decode_errors "
      << bench.heartbeats["attsim-gyro"].decode_errors << "; tracker rejected "
      << bench.heartbeats["attsim-star-tracker"].rejected << " decode_errors "
      << bench.heartbeats["attsim-star-tracker"].decode_errors;
  // The heartbeat's main output is the sensor's own at its configured rate.
  EXPECT_DOUBLE_EQ(bench.heartbeats["attsim-gyro"].configured_rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(bench.heartbeats["attsim-star-tracker"].configured_rate_hz, 5.0);
  EXPECT_TRUE(gyro.poll() == std::nullopt) << "attsim-gyro died";
  EXPECT_TRUE(tracker.poll() == std::nullopt) << "attsim-star-tracker died";
  EXPECT_EQ(terminate(gyro, bench), std::optional<int>(0));
  EXPECT_EQ(terminate(tracker, bench), std::optional<int>(0));

  ASSERT_EQ(bench.gyro.size(), static_cast<std::size_t>(kLast + 1));
  for (std::size_t k = 1; k < bench.gyro.size(); ++k) {
    const gyro_t& msg = bench.gyro[k];
    const auto index = static_cast<std::int64_t>(k);
    ASSERT_EQ(msg.header.sim_utime, index * kPeriod);
    if (profile.nan_indices.count(index) != 0) {
      EXPECT_FALSE(msg.valid) << "sample " << k;
      EXPECT_EQ(msg.status, gyro_t::STATUS_TRUTH_INVALID) << "sample " << k;
      continue;
    }
    ASSERT_TRUE(msg.valid) << "sample " << k;
    // The interval reaches back to the last good truth instant.
    std::int64_t reference = index - 1;
    while (profile.nan_indices.count(reference) != 0) --reference;
    const double interval_s = microsToSeconds((index - reference) * kPeriod);
    EXPECT_NEAR(msg.interval_s, interval_s, 1e-12) << "sample " << k;
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(msg.delta_theta_b[axis], profile.omega_b[axis] * interval_s, kIncrementTolerance)
          << "sample " << k << " axis " << axis;
    }
  }
  ASSERT_EQ(bench.tracker.size(), static_cast<std::size_t>(kLast / 2 + 1));
  for (const star_tracker_t& msg : bench.tracker) {
    const std::int64_t index = msg.exposure_sim_utime / kPeriod;
    if (profile.nan_indices.count(index) != 0) {
      EXPECT_FALSE(msg.valid) << "exposure " << index;
      EXPECT_EQ(msg.status, star_tracker_t::STATUS_TRUTH_INVALID) << "exposure " << index;
    } else {
      EXPECT_TRUE(msg.valid) << "exposure " << index << " status " << msg.status;
    }
  }
}

// Realtime: when truth stops, the samples due are still published, invalid with the stale status,
// at the sensor rate; when it comes back the gyro's next valid sample spans the silence exactly.
TEST(SensorProcesses, RealtimeStaleTruthGivesInvalidSamplesAtTheSensorRate) {
  constexpr SimMicros kPeriod = 100'000;  // 10 Hz truth, both sensors at 10 and 5 Hz
  constexpr double kTruthS = 1.0;         // [s] truth sent in real time, then silence
  constexpr double kSilenceS = 1.5;       // [s] > 3 truth periods: stale
  const std::vector<std::string> sets{"run.truth_rate_hz=10", "sensors.gyro.rate_hz=10",
                                      "sensors.star_tracker.rate_hz=5"};
  Bench bench;
  ChildProcess gyro(sensorArgs(ATTSIM_GYRO_PROGRAM, sets, "realtime"));
  ChildProcess tracker(sensorArgs(ATTSIM_STAR_TRACKER_PROGRAM, sets, "realtime"));
  ASSERT_TRUE(bench.awaitRunning("attsim-gyro"));
  ASSERT_TRUE(bench.awaitRunning("attsim-star-tracker"));
  const TruthProfile profile;
  const double t0 = monotonicNow();
  std::int64_t k = 0;
  // Truth in real time (sim time = wall time since t0) until end_s; silent = only serve the bus.
  auto runUntil = [&](double end_s, bool silent) {
    while (monotonicNow() - t0 < end_s) {
      if (!silent && monotonicNow() - t0 >= microsToSeconds(k * kPeriod)) {
        bench.node().publish("ATT_TRUTH", profile.message(k * kPeriod, k));
        ++k;
      }
      bench.node().spinOnce(0.002);
    }
  };
  runUntil(kTruthS, false);
  const std::int64_t last_before_silence = k - 1;
  const std::size_t gyro_before = bench.gyro.size();
  runUntil(kTruthS + kSilenceS, true);
  const std::size_t gyro_during = bench.gyro.size() - gyro_before;
  const heartbeat_t stalled_gyro = bench.heartbeats["attsim-gyro"];
  // Truth again, on time: the instants of the silence were never sent (lost, or a hung dynamics).
  k = static_cast<std::int64_t>(std::ceil((monotonicNow() - t0) / microsToSeconds(kPeriod)));
  runUntil(kTruthS + kSilenceS + 0.5, false);
  EXPECT_EQ(terminate(gyro, bench), std::optional<int>(0));
  EXPECT_EQ(terminate(tracker, bench), std::optional<int>(0));

  // During the silence: ~ (kSilenceS - 3 periods) x 10 Hz stale samples, all invalid.
  std::size_t stale_gyro = 0;
  for (const gyro_t& msg : bench.gyro) {
    if (msg.status & gyro_t::STATUS_TRUTH_STALE) {
      EXPECT_FALSE(msg.valid);
      ++stale_gyro;
    }
  }
  std::size_t stale_tracker = 0;
  for (const star_tracker_t& msg : bench.tracker) {
    if (msg.status == star_tracker_t::STATUS_TRUTH_INVALID) {
      EXPECT_FALSE(msg.valid);
      ++stale_tracker;
    }
  }
  std::cout << "silence: " << gyro_during << " GYRO published, " << stale_gyro << " stale; "
            << stale_tracker << " stale STAR_TRACKER\n";
  EXPECT_GE(stale_gyro, 8u);     // 1.5 s - 0.3 s at 10 Hz = 12, minus scheduling slack
  EXPECT_GE(stale_tracker, 4u);  // at 5 Hz
  EXPECT_EQ(stalled_gyro.state, heartbeat_t::STATE_STALLED) << stalled_gyro.note;
  // Sample times strictly increase through the silence and the return.
  for (std::size_t i = 1; i < bench.gyro.size(); ++i) {
    ASSERT_GT(bench.gyro[i].header.sim_utime, bench.gyro[i - 1].header.sim_utime);
  }
  // Samples after the return are valid again.
  ASSERT_FALSE(bench.gyro.empty());
  EXPECT_TRUE(bench.gyro.back().valid);
  EXPECT_GT(bench.gyro.back().header.sim_utime, last_before_silence * kPeriod);
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  // Before anything opens a socket: never on the host network.
  attsim::requirePrivateNetworkNamespaceOrExit("sensors_process_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
