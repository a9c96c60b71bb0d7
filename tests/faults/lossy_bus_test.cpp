// Issue 10 item 2: a lossy bus. The kernel here has no netem, so datagram loss is an nftables
// rule on this private namespace's input path (`numgen random mod 100 < P drop`), and
// duplication and reordering come from a re-sender in this test process: it hears every
// simulation-time datagram and publishes a share of them again, at once (a duplicate) or
// tens of ms later, after newer ones (reordered; an older seq arriving late).
//   - lockstep, 5 % loss: truth byte-identical to the loss-free run (20 %: see the disabled case);
//   - realtime, 5 % loss + duplicates + reordering: hold pointing error RMS within twice the
//     loss-free run's, and no input delivered twice or out of order (heartbeat msgs_in of the
//     gyro never exceeds the truth messages that existed).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <set>

#include "attsim/heartbeat_t.hpp"
#include "core/network_namespace.hpp"
#include "core/random.hpp"
#include "fault_harness.hpp"

namespace attsim::faults {
namespace {

constexpr double kRunTimeoutS = 55.0;  // [s] wall time one `attsim run` may take here
constexpr double kPi = 3.14159265358979323846;

// Hold at rest; short, so a lockstep run at 20 % loss stays well inside the time limit.
const char* kLockstepScenario = R"(run: {duration: 30.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
    - {at: 5, verb: slew, q_ib: [0, 0, 0.25881904510252074, 0.96592582628906831]}
)";
// Realtime hold of 15 s; the pointing figure is taken over the last 10 s.
const char* kRealtimeScenario = R"(run: {duration: 15.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
)";
constexpr std::int64_t kFigureFromUs = 5'000'000;
// [-] issue 10: the lossy run's hold error may be at most this many times the loss-free one's.
constexpr double kAllowedPointingRatio = 2.0;

// nft input-path loss in this namespace (removed by the destructor); 100: the bus is down.
class NftLoss {
 public:
  explicit NftLoss(int percent) {
    const std::string rule =
        "nft add table inet attsim_faults && "
        "nft add chain inet attsim_faults in '{ type filter hook input priority 0; }' && "
        "nft add rule inet attsim_faults in udp dport 7667 " +
        (percent >= 100 ? std::string()  // all: numgen's range ends at 99
                        : "numgen random mod 100 '<' " + std::to_string(percent)) +
        " drop";
    ok_ = std::system(rule.c_str()) == 0;
  }
  ~NftLoss() { [[maybe_unused]] const int r = std::system("nft delete table inet attsim_faults"); }
  bool ok() const { return ok_; }

 private:
  bool ok_ = false;
};

// Re-publishes a share of the simulation-time datagrams: duplicate_share at once, reorder_share
// after delay_s (so newer messages of the stream have gone before). Each (channel, sim time,
// seq, publisher) is considered once, so its own copies are not copied again.
class Resender {
 public:
  Resender(double duplicate_share, double reorder_share, double delay_s)
      : duplicate_share_(duplicate_share),
        reorder_share_(reorder_share),
        delay_s_(delay_s),
        random_(7, "faults/resender"),
        thread_([this] { loop(); }) {}
  ~Resender() {
    stop_ = true;
    thread_.join();
  }
  std::int64_t duplicated() const { return duplicated_; }
  std::int64_t reordered() const { return reordered_; }

 private:
  struct Delayed {
    double due_s;
    std::string channel;
    std::vector<std::uint8_t> bytes;
  };
  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void loop() {
    lcm::LCM lcm;
    if (!lcm.good()) return;
    lcm_ = &lcm;
    lcm.subscribeFunction("(ATT_TRUTH|GYRO|STAR_TRACKER|ACTUATOR_CMD)", &Resender::onMessage,
                          this);
    while (!stop_) {
      lcm.handleTimeout(2);
      const double t = now();
      while (!delayed_.empty() && delayed_.front().due_s <= t) {
        lcm.publish(delayed_.front().channel, delayed_.front().bytes.data(),
                    static_cast<unsigned>(delayed_.front().bytes.size()));
        delayed_.pop_front();
      }
    }
    lcm_ = nullptr;
  }
  static void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                        Resender* self) {
    if (rbuf->data_size < 40) return;
    const auto* data = static_cast<const std::uint8_t*>(rbuf->data);
    // sim_utime, seq and publisher_id (bytes 16..40) name the message.
    const std::string key = channel + std::string(reinterpret_cast<const char*>(data) + 16, 24);
    if (!self->seen_.insert(key).second) return;
    const double u = self->random_.uniform();
    std::vector<std::uint8_t> bytes(data, data + rbuf->data_size);
    if (u < self->duplicate_share_) {
      self->lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
      ++self->duplicated_;
    } else if (u < self->duplicate_share_ + self->reorder_share_) {
      self->delayed_.push_back({now() + self->delay_s_, channel, std::move(bytes)});
      ++self->reordered_;
    }
  }

  double duplicate_share_, reorder_share_, delay_s_;
  Random random_;
  lcm::LCM* lcm_ = nullptr;
  std::set<std::string> seen_;
  std::deque<Delayed> delayed_;
  std::atomic<std::int64_t> duplicated_{0}, reordered_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Collects the gyro's heartbeats (msgs_in, sim_utime) from the bus.
class GyroHeartbeats {
 public:
  GyroHeartbeats() : thread_([this] { loop(); }) {}
  ~GyroHeartbeats() {
    stop_ = true;
    thread_.join();
  }
  std::vector<heartbeat_t> all() {
    std::lock_guard<std::mutex> lock(mutex_);
    return beats_;
  }

 private:
  void loop() {
    lcm::LCM lcm;
    if (!lcm.good()) return;
    lcm.subscribeFunction("HEARTBEAT", &GyroHeartbeats::onBeat, this);
    while (!stop_) lcm.handleTimeout(50);
  }
  static void onBeat(const lcm::ReceiveBuffer* rbuf, const std::string&, GyroHeartbeats* self) {
    heartbeat_t hb;
    if (hb.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (hb.process != "attsim-gyro") return;
    std::lock_guard<std::mutex> lock(self->mutex_);
    self->beats_.push_back(hb);
  }
  std::mutex mutex_;
  std::vector<heartbeat_t> beats_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class LossyBus : public WorkDirTest {
 protected:
  LossyBus() : WorkDirTest("attsim_lossy_") {}
  void SetUp() override {
    WorkDirTest::SetUp();
    std::ofstream(work_ / "lockstep.yaml") << kLockstepScenario;
    std::ofstream(work_ / "realtime.yaml") << kRealtimeScenario;
  }

  fs::path run(const std::string& name, const std::string& clock) {
    const fs::path run_dir = work_ / name;
    const auto start = std::chrono::steady_clock::now();
    const pid_t launcher =
        startAttsim({"run", (work_ / (clock + ".yaml")).string(), "--clock", clock, "--out",
                     run_dir.string(), "--progress", "none"},
                    work_);
    const int code = waitExit(launcher, kRunTimeoutS);
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(code, 0) << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
    EXPECT_EQ(readSummary(run_dir, work_ / "attsim.stderr").value("status", ""), "complete");
    std::printf("[ measured ] %s: %.1f s wall\n", name.c_str(), wall_s);
    return run_dir;
  }

  void expectIdenticalTruth(const fs::path& reference_dir, const fs::path& run_dir) {
    std::map<std::int64_t, std::vector<std::uint8_t>> reference;
    for (const auto& r : readTruth(reference_dir / "log.lcm")) reference[r.sim_utime] = r.payload;
    ASSERT_EQ(reference.size(), 3001U);  // every instant 0..30 s at 100 Hz
    std::set<std::int64_t> seen;
    std::size_t differing = 0;
    for (const auto& r : readTruth(run_dir / "log.lcm")) {
      seen.insert(r.sim_utime);
      const auto it = reference.find(r.sim_utime);
      if (it == reference.end() || it->second != r.payload) ++differing;
    }
    EXPECT_EQ(differing, 0U);
    EXPECT_EQ(seen.size(), reference.size());
  }

  // [deg] RMS of the hold pointing error (truth vs identity) from kFigureFromUs on.
  static double holdRmsDeg(const fs::path& run_dir) {
    double sum = 0.0;
    int n = 0;
    for (const auto& r : readTruth(run_dir / "log.lcm")) {
      if (r.sim_utime < kFigureFromUs) continue;
      const double angle = 2.0 * std::acos(std::min(1.0, std::fabs(r.msg.q_ib[3])));
      sum += angle * angle;
      ++n;
    }
    EXPECT_GT(n, 500);
    return n > 0 ? std::sqrt(sum / n) * 180.0 / kPi : 0.0;
  }
};

TEST_F(LossyBus, LockstepTruthUnderFivePercentLossIsByteIdentical) {
  const fs::path reference = run("reference", "lockstep");
  NftLoss loss(5);
  ASSERT_TRUE(loss.ok());
  expectIdenticalTruth(reference, run("lossy", "lockstep"));
}

// At 20 % loss a resend request or its answer is lost 36 % of the time: a lockstep consumer must
// keep asking (resend_max_attempts from run.lockstep_timeout), never give a datagram up after a
// fixed number of requests (the node's default 10 made 1 run in 3 differ).
TEST_F(LossyBus, LockstepTruthUnderTwentyPercentLossIsByteIdentical) {
  const fs::path reference = run("reference", "lockstep");
  NftLoss loss(20);
  ASSERT_TRUE(loss.ok());
  expectIdenticalTruth(reference, run("lossy", "lockstep"));
}

TEST_F(LossyBus, RealtimeHoldUnderLossDuplicationAndReorderingStaysWithinTwiceLossFree) {
  const double clean_deg = holdRmsDeg(run("clean", "realtime"));
  double lossy_deg = 0.0;
  std::int64_t duplicated = 0, reordered = 0;
  std::vector<heartbeat_t> beats;
  {
    NftLoss loss(5);
    ASSERT_TRUE(loss.ok());
    GyroHeartbeats heartbeats;
    Resender resender(/*duplicate_share=*/0.10, /*reorder_share=*/0.10, /*delay_s=*/0.05);
    const fs::path lossy = run("lossy", "realtime");
    lossy_deg = holdRmsDeg(lossy);
    duplicated = resender.duplicated();
    reordered = resender.reordered();
    beats = heartbeats.all();
  }
  std::printf(
      "[ measured ] hold pointing RMS (5..15 s): loss-free %.3f arcsec, 5 %% loss + %lld "
      "duplicated + %lld reordered datagrams %.3f arcsec (ratio %.2f)\n",
      clean_deg * 3600.0, static_cast<long long>(duplicated), static_cast<long long>(reordered),
      lossy_deg * 3600.0, lossy_deg / clean_deg);
  EXPECT_GT(duplicated, 100);
  EXPECT_GT(reordered, 100);
  EXPECT_LE(lossy_deg, kAllowedPointingRatio * clean_deg);
  // The gyro's only input is ATT_TRUTH (one every 10 ms from seq 0 at t = 0, one dynamics
  // instance): had a duplicated or late copy been delivered, its msgs_in would exceed the number
  // of truth messages that existed by its sim time (the +10 % copies outweigh the 5 % loss).
  ASSERT_FALSE(beats.empty());
  int checked = 0;
  for (const heartbeat_t& hb : beats) {
    if (hb.sim_utime < 1'000'000) continue;
    EXPECT_LE(hb.msgs_in, hb.sim_utime / 10'000 + 1) << "at sim " << hb.sim_utime;
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

// Issue 10 item 5, in a normal `attsim run`: the whole bus down for 2 s of a realtime run (every
// datagram dropped on input): the run goes on, and its summary (summary.json log_summary.outages
// and the end-of-run lines) names the outage of each sensor channel with its sim time span.
TEST_F(LossyBus, RealtimeBusDownForTwoSecondsTheRunSummaryNamesTheOutage) {
  constexpr double kOutageS = 2.0;       // [s] bus down (issue 10)
  constexpr double kOutageAtSimS = 6.0;  // [s] sim time it goes down
  const fs::path run_dir = work_ / "outage";
  SimTimeWatch watch;
  const pid_t launcher =
      startAttsim({"run", (work_ / "realtime.yaml").string(), "--clock", "realtime", "--out",
                   run_dir.string(), "--progress", "none", "--no-report"},
                  work_);
  ASSERT_TRUE(watch.waitFor(static_cast<std::int64_t>(kOutageAtSimS * 1e6), kRunTimeoutS));
  {
    NftLoss down(100);
    ASSERT_TRUE(down.ok());
    std::this_thread::sleep_for(std::chrono::duration<double>(kOutageS));
  }
  const int code = waitExit(launcher, kRunTimeoutS);
  const std::string out = readFile(work_ / "attsim.stdout");
  EXPECT_EQ(code, 0) << out << readFile(work_ / "attsim.stderr");
  const nlohmann::json s = readSummary(run_dir, work_ / "attsim.stderr");
  EXPECT_EQ(s.value("status", ""), "complete");
  std::map<std::string, nlohmann::json> outages;
  for (const auto& o : s["log_summary"]["outages"]) {
    std::printf("[ measured ] summary: %s\n", o.value("text", "").c_str());
    outages[o.value("channel", "")] = o;
  }
  for (const char* channel : {"ATT_TRUTH", "GYRO", "STAR_TRACKER"}) {
    ASSERT_EQ(outages.count(channel), 1U) << channel << ": " << s["log_summary"].dump(1);
    const nlohmann::json& o = outages[channel];
    EXPECT_GT(o.value("duration_s", 0.0), 0.8 * kOutageS) << channel;
    EXPECT_LT(o.value("duration_s", 0.0), 2.0 * kOutageS) << channel;
    // It began around the instant the bus went down (the watch saw that sim time first).
    EXPECT_GE(o.value("to_sim_s", 0.0), kOutageAtSimS) << channel;
    EXPECT_NE(out.find("input outage: " + o.value("text", std::string("?"))), std::string::npos)
        << out;
  }
}

}  // namespace
}  // namespace attsim::faults

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_fault_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
