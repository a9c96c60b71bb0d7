// A far-future ATT_TRUTH (issue 10 item 2): one well-formed truth datagram from the followed
// publisher whose header.sim_utime is ~31 years ahead. The sensors owe one sample per scheduled
// instant they skip, so before the fix attsim-gyro / attsim-star-tracker looped over every
// instant up to it (10^10 of them here: a hang, and a flood of stale samples). Now the sensor
// rejects it (counted in its heartbeat), publishes nothing for it and goes on with the real truth.
//
// The real processes over udpm inside the test's private network namespace (scripts/netns-run);
// the test is the truth source (its LcmNode answers the sensors' resend requests in lockstep).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"
#include "core/network_namespace.hpp"
#include "core/sim_time.hpp"

namespace attsim {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";  // TTL 0, private namespace
constexpr double kStartTimeoutS = 10.0;  // [s] up once its RUNNING heartbeat is seen (loaded box)
constexpr double kAnswerTimeoutS = 10.0;  // [s] for the samples of 1 s of truth (loaded box)
constexpr SimMicros kTruthPeriodUs = 100'000;  // 10 Hz truth and gyro (fewer messages)
constexpr std::int64_t kInstantsPerPart = 10;  // 1 s of truth before and after the forged one
// ~31.7 years, a multiple of the truth period (so only its distance from now is wrong).
constexpr SimMicros kFarFutureUs = 1'000'000'000'000'000;
constexpr double kRealtimePeriodS = 0.1;  // [s] realtime: truth paced at its sim rate

struct Case {
  const char* program;   // path of the sensor binary
  const char* name;      // process name in its heartbeat
  const char* clock;     // lockstep | realtime
  SimMicros last_us[2];  // [us] sim_utime of the sensor's last sample due after each part
};

class Child {
 public:
  explicit Child(std::vector<std::string> argv) {
    pid_ = fork();
    if (pid_ == 0) {
      std::vector<char*> args;
      for (auto& arg : argv) args.push_back(arg.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  bool alive() const { return pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }

 private:
  pid_t pid_ = -1;
};

attitude_truth_t truthAt(SimMicros t) {
  attitude_truth_t truth{};
  truth.header.sim_utime = t;
  truth.q_ib[3] = 1.0;  // at rest in the inertial attitude
  truth.num_wheels = 0;
  return truth;
}

class FarFutureTruth : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    NodeConfig config;
    config.process_name = "far-future-test-driver";
    config.lcm_url = kUrl;
    config.heartbeat_period_s = 0.0;
    config.install_signal_handlers = false;
    // Lockstep: as attsim-dynamics with --instance 1, the publisher the sensor is owed from seq 0.
    if (std::string(GetParam().clock) == "lockstep") config.publisher_id = 1;
    node_ = std::make_unique<LcmNode>(config);
    node_->lcm().subscribeFunction(
        "GYRO", +[](const lcm::ReceiveBuffer* rbuf, const std::string&, FarFutureTruth* self) {
          gyro_t msg;
          if (decodeChecked(rbuf->data, static_cast<int>(rbuf->data_size), msg).ok()) {
            self->onSample(msg.header.publisher_id, msg.header.seq, msg.header.sim_utime);
          }
        }, this);
    node_->lcm().subscribeFunction(
        "STAR_TRACKER",
        +[](const lcm::ReceiveBuffer* rbuf, const std::string&, FarFutureTruth* self) {
          star_tracker_t msg;
          if (decodeChecked(rbuf->data, static_cast<int>(rbuf->data_size), msg).ok()) {
            self->onSample(msg.header.publisher_id, msg.header.seq, msg.header.sim_utime);
          }
        }, this);
    node_->lcm().subscribeFunction(
        "HEARTBEAT",
        +[](const lcm::ReceiveBuffer* rbuf, const std::string&, FarFutureTruth* self) {
          heartbeat_t msg;
          if (decodeChecked(rbuf->data, static_cast<int>(rbuf->data_size), msg).ok()) {
            self->heartbeats_[msg.process] = msg;
          }
        }, this);
  }

  // Samples are read raw (a copy resent on request is the same seq: counted once).
  void onSample(std::int64_t publisher_id, std::int64_t seq, std::int64_t sim_utime) {
    if (!seen_.insert({publisher_id, seq}).second) return;
    ++samples_;
    if (!sample_times_.insert(sim_utime).second) ++repeated_;
    newest_ = std::max(newest_, sim_utime);
  }

  bool running(const std::string& name) const {
    auto found = heartbeats_.find(name);
    return found != heartbeats_.end() && found->second.state == heartbeat_t::STATE_RUNNING;
  }

  // Publishes truth instants [first, first + n) (lockstep: at once; realtime: paced) and waits
  // for the sensor's sample at last_us, asking for its lost last messages as the dynamics does.
  bool publishAndAwait(std::int64_t first, std::int64_t n, SimMicros last_us, bool realtime) {
    for (std::int64_t k = first; k < first + n; ++k) {
      node_->publish("ATT_TRUTH", truthAt(k * kTruthPeriodUs));
      if (realtime) node_->spinUntil([] { return false; }, kRealtimePeriodS);
    }
    const double deadline_s = monotonicNow() + kAnswerTimeoutS;
    while (newest_ < last_us) {
      if (monotonicNow() > deadline_s) return false;
      node_->spinOnce(0.02);
    }
    return true;
  }

  std::unique_ptr<LcmNode> node_;
  std::map<std::string, heartbeat_t> heartbeats_;
  std::set<std::pair<std::int64_t, std::int64_t>> seen_;
  std::set<std::int64_t> sample_times_;
  std::int64_t samples_ = 0;
  std::int64_t repeated_ = 0;
  std::int64_t newest_ = -1;
};

TEST_P(FarFutureTruth, IsRejectedAndCountedAndTheSensorGoesOnWithTheRealTruth) {
  requirePrivateNetworkNamespaceOrExit("faults_hostile_far_future_tests");
  const Case c = GetParam();
  const bool realtime = std::string(c.clock) == "realtime";
  Child sensor({c.program, "--lcm-url", kUrl, "--clock", c.clock, "--log-level", "warn", "--set",
                "run.truth_rate_hz=10", "--set", "sensors.gyro.rate_hz=10", "--set",
                "controller.rate_hz=10"});
  ASSERT_TRUE(node_->spinUntil([&] { return running(c.name); }, kStartTimeoutS));

  ASSERT_TRUE(publishAndAwait(0, kInstantsPerPart, c.last_us[0], realtime))
      << c.name << ": no sample at " << c.last_us[0] << " us; newest " << newest_;
  const std::int64_t samples_before = samples_;
  const std::int64_t rejected_before = heartbeats_[c.name].rejected;

  // The forged instant, from the followed publisher (next seq), then 1 s more of real truth.
  node_->publish("ATT_TRUTH", truthAt(kFarFutureUs));
  ASSERT_TRUE(publishAndAwait(kInstantsPerPart, kInstantsPerPart, c.last_us[1], realtime))
      << c.name << " stopped answering after the far-future truth (newest sample " << newest_
      << " us, " << samples_ << " samples)";
  // Its next heartbeat (1 Hz) carries the rejection.
  const double deadline_s = monotonicNow() + 3.0;
  node_->spinUntil(
      [&] { return heartbeats_[c.name].rejected > rejected_before || monotonicNow() > deadline_s; },
      3.0);
  EXPECT_TRUE(sensor.alive());
  EXPECT_EQ(heartbeats_[c.name].rejected - rejected_before, 1) << c.name;
  EXPECT_LE(newest_, c.last_us[1]) << "a sample beyond the real truth";
  EXPECT_EQ(repeated_, 0) << "an instant published twice";
  // Every instant of the second second once (realtime: stale samples for instants the truth came
  // late for are still those instants): no flood of stale samples for the skipped ones.
  const std::int64_t due = static_cast<std::int64_t>(sample_times_.size());
  EXPECT_EQ(samples_, due);
  EXPECT_LE(samples_ - samples_before, kInstantsPerPart) << c.name;
  std::printf("%s %s: %lld samples (%lld after the forged truth), newest %lld us, rejected %lld\n",
              c.name, c.clock, static_cast<long long>(samples_),
              static_cast<long long>(samples_ - samples_before), static_cast<long long>(newest_),
              static_cast<long long>(heartbeats_[c.name].rejected - rejected_before));
}

// Gyro at 10 Hz: a sample at every truth instant. Star tracker at its default 5 Hz, no latency:
// exposures at 0, 0.2, ... s published at the same instant.
INSTANTIATE_TEST_SUITE_P(
    Sensors, FarFutureTruth,
    ::testing::Values(Case{ATTSIM_GYRO_PROGRAM, "attsim-gyro", "lockstep", {900'000, 1'900'000}},
                      Case{ATTSIM_GYRO_PROGRAM, "attsim-gyro", "realtime", {900'000, 1'900'000}},
                      Case{ATTSIM_STAR_TRACKER_PROGRAM, "attsim-star-tracker", "lockstep",
                           {800'000, 1'800'000}},
                      Case{ATTSIM_STAR_TRACKER_PROGRAM, "attsim-star-tracker", "realtime",
                           {800'000, 1'800'000}}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return std::string(info.param.name).substr(7) == "gyro"
                 ? std::string("Gyro_") + info.param.clock
                 : std::string("StarTracker_") + info.param.clock;
    });

}  // namespace
}  // namespace attsim
