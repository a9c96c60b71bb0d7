// Issue 10 item 1 (+ issue 5 item 4, issue 7 "controller killed with SIGKILL mid-slew"): each
// process of a real `attsim run` (restart: on-failure) is SIGKILLed mid-run, in lockstep and in
// realtime; the run must complete, with the launcher restarting the process:
//   - dynamics: resumes from its checkpoint (lockstep: truth byte-identical to an unkilled run;
//     realtime: the restarted instance starts at a checkpoint instant with exactly the state the
//     first instance had there);
//   - gyro / star tracker (realtime): rejoin, the hold is kept;
//   - controller (realtime, in hold): no transient of |omega_b| above
//     controller.detumble.threshold, the hold ends settled;
//   - logger (realtime): a new log segment (log.lcm.1), the first one kept; `attsim log info`
//     over both counts the truth lost while no logger ran.
// Lockstep cases run the default way, with the logger (its LOG_PROGRESS holds the dynamics at most
// 2 s ahead of the log); the truth compared is heard on the bus. A lockstep gyro / star tracker /
// controller killed mid-slew rejoins and the slew completes (the controller rebuilds its estimate
// from the inputs still in the sensors' histories). A lockstep logger killed mid-run: the run
// stalls on flow control while no logger runs, the restart writes log.lcm.1 and re-requests what
// the publishers still hold, so in lockstep the log over both parts has no gap at all.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "core/network_namespace.hpp"
#include "fault_harness.hpp"

namespace attsim::faults {
namespace {

// [s] wall time a whole `attsim run` may take here (2 loaded cores; lockstep runs ~30x real time).
constexpr double kRunTimeoutS = 50.0;
// [s] wall time to wait for sim time to reach the kill instant.
constexpr double kReachTimeoutS = 30.0;
// [rad/s] controller.detumble.threshold of the default scenario: the allowed transient (issue 5).
constexpr double kDetumbleThreshold = 0.002;
// [deg] settled pointing at the end of a completed slew (issue 5: settled below 0.01°).
constexpr double kSettledDeg = 0.01;
constexpr double kPi = 3.14159265358979323846;

// 90° slew about body z starting at 10 s (profile ~38 s long), then hold.
const char* kSlewScenario = R"(run: {duration: 80.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
    - {at: 10, verb: slew, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}
    - {at: 70, verb: hold, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}
)";
constexpr double kSlewTarget[4] = {0.0, 0.0, 0.70710678118654757, 0.70710678118654757};

// Hold at rest (realtime cases): 20 s of wall time.
const char* kHoldScenario = R"(run: {duration: 20.0, checkpoint_interval: 1.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
)";
constexpr double kHoldTarget[4] = {0.0, 0.0, 0.0, 1.0};

// [deg] angle between the truth attitude and a target.
double pointingErrorDeg(const attitude_truth_t& truth, const double target[4]) {
  double dot = 0.0;
  for (int i = 0; i < 4; ++i) dot += truth.q_ib[i] * target[i];
  return 2.0 * std::acos(std::min(1.0, std::fabs(dot))) * 180.0 / kPi;
}

double rateNorm(const attitude_truth_t& truth) {
  return std::sqrt(truth.omega_b[0] * truth.omega_b[0] + truth.omega_b[1] * truth.omega_b[1] +
                   truth.omega_b[2] * truth.omega_b[2]);
}

class ProcessDeath : public WorkDirTest {
 protected:
  ProcessDeath() : WorkDirTest("attsim_faults_") {}

  fs::path scenario(const char* text) {
    const fs::path path = work_ / "scenario.yaml";
    std::ofstream(path) << text;
    return path;
  }

  // Runs the scenario to completion; with victim set, SIGKILLs attsim-<victim> once sim time
  // reaches kill_at_s. Returns the run directory; the run must complete with the expected restarts.
  fs::path run(const std::string& name, const fs::path& scenario_path, const std::string& clock,
               const std::string& victim = "", double kill_at_s = 0.0, bool logger = true) {
    const fs::path run_dir = work_ / name;
    SimTimeWatch watch;
    std::vector<std::string> args{"run", scenario_path.string(), "--clock", clock, "--out",
                                  run_dir.string(), "--progress", "plain"};
    if (!logger) {
      args.push_back("--set");
      args.push_back("processes.logger.enabled=false");
    }
    const pid_t launcher = startAttsim(args, work_);
    if (!victim.empty()) {
      const bool reached =
          watch.waitFor(static_cast<std::int64_t>(kill_at_s * 1e6), kReachTimeoutS);
      EXPECT_TRUE(reached) << "sim time never reached " << kill_at_s << " s";
      std::string program = "attsim-" + victim;  // scenario key star_tracker: attsim-star-tracker
      std::replace(program.begin(), program.end(), '_', '-');
      if (victim == "controller" && !controller_program_.empty()) program = controller_program_;
      const pid_t pid = findProcess(program, run_dir.string());
      EXPECT_GT(pid, 0) << "no attsim-" << victim << " running";
      if (reached && pid > 0) {
        killed_at_us_ = watch.simUtime();
        ::kill(pid, SIGKILL);
      }
    }
    const int code = waitExit(launcher, kRunTimeoutS);
    heard_ = watch.heard();
    EXPECT_EQ(code, 0) << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
    nlohmann::json s = readSummary(run_dir, work_ / "attsim.stderr");
    EXPECT_EQ(s.value("status", ""), "complete");
    EXPECT_EQ(s.value("restarts", -1), victim.empty() ? 0 : 1) << s.dump(1);
    if (!victim.empty()) {
      const nlohmann::json& p = s["processes"][victim];
      EXPECT_EQ(p.value("restarts", -1), 1);
      if (p.contains("exits") && !p["exits"].empty()) {
        EXPECT_EQ(p["exits"][0].value("result", ""), "killed by SIGKILL");
      } else {
        ADD_FAILURE() << "no exit recorded for " << victim;
      }
    }
    return run_dir;
  }

  // A sensor killed mid-slew in lockstep (logger off, truth taken from the bus): the launcher
  // restarts it (--instance 2); it asks the dynamics for truth (the run is stalled: the dynamics
  // waits for the controller, which waits for this sensor) and starts from the oldest truth
  // still in the dynamics' history; the controller drops samples at instants it already acted
  // on. Up to the kill the truth is the unkilled run's, byte for byte; after it the restarted
  // sensor's noise stream starts again from its seed, so the truth differs: the slew must still
  // complete and settle, with no transient above the detumble threshold in the final hold.
  void expectLockstepSensorKillCompletesSlew(const std::string& victim) {
    const fs::path s = scenario(kSlewScenario);
    run("reference", s, "lockstep");
    std::map<std::int64_t, std::vector<std::uint8_t>> reference;
    for (const auto& r : heard_) reference[r.sim_utime] = r.payload;
    const fs::path killed = run("killed", s, "lockstep", victim, kKillAtS);
    ASSERT_FALSE(heard_.empty());
    // The end of the run from the log (complete in lockstep): the passive listener may miss the
    // last datagrams under load.
    const auto logged = readTruth(killed / "log.lcm");
    ASSERT_FALSE(logged.empty());
    double max_hold_rate = 0.0;
    const TruthRecord* last = &logged.front();
    for (const auto& r : logged) {
      if (r.sim_utime > last->sim_utime) last = &r;
      if (r.sim_utime >= kFinalHoldFromUs) max_hold_rate = std::max(max_hold_rate, rateNorm(r.msg));
    }
    std::size_t before_kill = 0, differing_before_kill = 0;
    for (const auto& r : heard_) {
      // Truth up to the kill instant cannot depend on it (sensor samples reach the dynamics only
      // through the controller's commands at later instants).
      if (r.sim_utime > killed_at_us_ - kKillSlackUs) continue;
      const auto it = reference.find(r.sim_utime);
      if (it == reference.end()) continue;
      ++before_kill;
      if (it->second != r.payload) ++differing_before_kill;
    }
    const double final_error = pointingErrorDeg(last->msg, kSlewTarget);
    std::printf("[ measured ] %s killed at %.2f s: %zu truth before the kill compared, %zu "
                "differ; final pointing error %.3g deg at %.2f s; max |omega_b| in the final "
                "hold %.3g rad/s\n",
                victim.c_str(), killed_at_us_ * 1e-6, before_kill, differing_before_kill,
                final_error, last->sim_utime * 1e-6, max_hold_rate);
    EXPECT_GT(before_kill, 1000U);
    EXPECT_EQ(differing_before_kill, 0U);
    // The run completed (run() checks the summary); a passive listener may miss the last few.
    EXPECT_GE(last->sim_utime, 79'000'000);
    EXPECT_LT(final_error, kSettledDeg);
    EXPECT_LT(max_hold_rate, kDetumbleThreshold);
  }

  // [s] sim time of the kill: mid-slew (the slew runs from 10 s for ~38 s).
  static constexpr double kKillAtS = 25.0;
  // [us] the kill lands a little after the sim time last seen on the bus; truth this close to
  // it is not compared with the unkilled run.
  static constexpr std::int64_t kKillSlackUs = 1'000'000;
  // [us] the final hold: the slew has ended and settled (schedule hold at 70 s).
  static constexpr std::int64_t kFinalHoldFromUs = 70'000'000;

  // The controller SIGKILLed mid-slew in lockstep (scenario_text names the controller program):
  // the run completes with one restart (run()), the slew completes and settles, with no
  // transient above the detumble threshold in the final hold.
  void expectLockstepControllerKillCompletesSlew(const char* scenario_text) {
    // The truth from the log (complete in lockstep), not the passive listener (it may miss the
    // last datagrams under load: once 78.6 s was the last it heard).
    const auto truth = readTruth(run("killed", scenario(scenario_text), "lockstep", "controller",
                                     kKillAtS) /
                                 "log.lcm");
    ASSERT_FALSE(truth.empty());
    const TruthRecord* last = &truth.front();
    double max_hold_rate = 0.0;
    for (const auto& r : truth) {
      if (r.sim_utime > last->sim_utime) last = &r;
      if (r.sim_utime >= kFinalHoldFromUs) max_hold_rate = std::max(max_hold_rate, rateNorm(r.msg));
    }
    const double final_error = pointingErrorDeg(last->msg, kSlewTarget);
    std::printf("[ measured ] %s killed at %.2f s: final pointing error %.3g deg at %.2f s; "
                "max |omega_b| in the final hold %.3g rad/s\n",
                controller_program_.empty() ? "attsim-controller" : controller_program_.c_str(),
                killed_at_us_ * 1e-6, final_error, last->sim_utime * 1e-6, max_hold_rate);
    EXPECT_GE(last->sim_utime, 79'000'000);
    EXPECT_LT(final_error, kSettledDeg);
    EXPECT_LT(max_hold_rate, kDetumbleThreshold);
  }

  // The program run() kills for victim "controller" (empty: attsim-controller).
  std::string controller_program_;
  std::vector<TruthRecord> heard_;  // truth heard on the bus during the last run
  std::int64_t killed_at_us_ = -1;  // sim time seen on the bus just before the SIGKILL
};

// ------------------------------------------------------------------------------------ lockstep

// With the logger on (the default run). It used to crawl after the restart (~0.7x real time): the
// logger kept asking for the tail of the dead dynamics' stream, and the restarted dynamics
// answered each request with its own history (fixed in logger_main.cpp: retired streams are not
// re-requested). The truth is taken from the bus.
TEST_F(ProcessDeath, LockstepDynamicsKilledResumesFromCheckpointWithIdenticalTruth) {
  const fs::path s = scenario(kSlewScenario);
  run("reference", s, "lockstep");
  std::map<std::int64_t, std::vector<std::uint8_t>> reference;
  for (const auto& r : heard_) reference[r.sim_utime] = r.payload;
  const auto start = std::chrono::steady_clock::now();
  const fs::path killed = run("killed", s, "lockstep", "dynamics", 25.0);
  const double killed_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("[ measured ] killed run: 80 s of sim in %.1f s of wall time\n", killed_wall_s);
  // A passive listener may miss a datagram under load (nobody re-requests for it): most instants
  // must have been heard in both runs, and every one heard in both must be byte-identical.
  constexpr double kMinCoverage = 0.9;
  std::size_t compared = 0, differing = 0;
  std::int64_t first_of_second = -1;
  for (const auto& r : heard_) {
    if (r.publisher_id == 2 && first_of_second < 0) first_of_second = r.sim_utime;
    const auto it = reference.find(r.sim_utime);
    if (it == reference.end()) continue;
    ++compared;
    if (it->second != r.payload) ++differing;
  }
  std::printf("[ measured ] %zu truth messages compared, %zu differ; restart resumed at %.2f s "
              "(killed at %.2f s)\n",
              compared, differing, first_of_second * 1e-6, killed_at_us_ * 1e-6);
  EXPECT_GT(static_cast<double>(reference.size()), kMinCoverage * 8001);
  EXPECT_GT(static_cast<double>(compared), kMinCoverage * 8001);
  EXPECT_EQ(differing, 0U);
  // The second instance started at the last checkpoint before the kill (run.checkpoint_interval
  // 10 s), not at t = 0.
  const std::int64_t checkpoint_us = 10'000'000;
  EXPECT_EQ(first_of_second % checkpoint_us, 0) << first_of_second;
  EXPECT_GT(first_of_second, 0);
  EXPECT_LE(first_of_second, killed_at_us_);
  EXPECT_GT(first_of_second, killed_at_us_ - 2 * checkpoint_us);
  EXPECT_NE(readFile(killed / "dynamics.log").find("resumed from"), std::string::npos);
}

TEST_F(ProcessDeath, LockstepGyroKilledMidSlewRejoinsAndTheSlewCompletes) {
  expectLockstepSensorKillCompletesSlew("gyro");
}

TEST_F(ProcessDeath, LockstepStarTrackerKilledMidSlewRejoinsAndTheSlewCompletes) {
  expectLockstepSensorKillCompletesSlew("star_tracker");
}

// The controller SIGKILLed mid-slew in lockstep (issue 7 item 9): the restart (--instance 2)
// starts its inputs at the first of each it hears (the oldest still in the sensors' histories),
// rebuilds its estimate from them and follows the schedule; the slew must complete and settle,
// with no transient above the detumble threshold in the final hold. (It does not yet skip the
// replayed history nor re-plan the slew from its estimate: see the faults-a2 report.)
TEST_F(ProcessDeath, LockstepControllerKilledMidSlewTheSlewCompletesAndSettles) {
  expectLockstepControllerKillCompletesSlew(kSlewScenario);
}

// The same with attsim-simple-controller in the controller's place (the swap example; the same
// process loop, controller_process.cpp): one restart, the restarted controller re-acquires.
TEST_F(ProcessDeath, LockstepSimpleControllerKilledMidSlewTheSlewCompletesAndSettles) {
  controller_program_ = "attsim-simple-controller";
  const std::string text =
      std::string(kSlewScenario) + "processes:\n  controller: {command: [attsim-simple-controller]}\n";
  expectLockstepControllerKillCompletesSlew(text.c_str());
}

// The logger SIGKILLed mid-run in lockstep: the dynamics waits on LOG_PROGRESS while no logger
// runs (flow control), so the run does not run away from the log; the restarted logger
// (--instance 2) keeps log.lcm, writes log.lcm.1 and starts each stream at the first seq it
// hears (owed from seq 0 it waited on messages no resend history held any more until the
// dynamics hit its lockstep timeout). What was published while no logger ran is either in a part
// (the killed logger's unflushed tail is lost with it) or a hole: `attsim log info` over both
// parts must report exactly as many ATT_TRUTH seq gaps as truth instants are missing — the gap
// reported, not hidden.
TEST_F(ProcessDeath, LockstepLoggerKilledStartsANewSegmentAndLogInfoReportsTheGap) {
  const fs::path killed = run("killed", scenario(kSlewScenario), "lockstep", "logger", kKillAtS);
  EXPECT_TRUE(fs::exists(killed / "log.lcm.1"));
  const auto truth = readTruth(killed / "log.lcm");
  ASSERT_FALSE(truth.empty());
  EXPECT_EQ(truth.front().part, 0);
  EXPECT_EQ(truth.front().sim_utime, 0);
  std::set<std::int64_t> instants;
  std::size_t in_second_part = 0;
  for (const auto& r : truth) {
    instants.insert(r.sim_utime);
    if (r.part == 1) ++in_second_part;
  }
  const fs::path info = work_ / "info.json";
  const std::string command = std::string(ATTSIM_BINARY) + " log info --json " +
                              (killed / "log.lcm").string() + " > " + info.string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  const nlohmann::json j = nlohmann::json::parse(readFile(info), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << readFile(info);
  std::int64_t truth_gaps = -1;
  for (const auto& c : j["channels"]) {
    if (c.value("channel", std::string()) == "ATT_TRUTH") truth_gaps = c.value("seq_gaps", -1);
  }
  constexpr std::size_t kInstants = 8001;  // every truth instant of 0..80 s at 100 Hz
  std::printf("[ measured ] logger killed at %.2f s: %zu truth events (%zu in log.lcm.1), %zu "
              "distinct instants of %zu; log info ATT_TRUTH seq_gaps %lld, all seq_gaps %lld, "
              "outages %lld\n",
              killed_at_us_ * 1e-6, truth.size(), in_second_part, instants.size(), kInstants,
              static_cast<long long>(truth_gaps),
              static_cast<long long>(j.value("seq_gaps", std::int64_t{-1})),
              static_cast<long long>(j.value("outages", std::int64_t{-1})));
  EXPECT_GT(in_second_part, 0U);
  EXPECT_EQ(*instants.rbegin(), 80'000'000);  // the run completed and the restart logged its end
  EXPECT_EQ(static_cast<std::int64_t>(kInstants - instants.size()), truth_gaps) << j.dump(1);
}

// ------------------------------------------------------------------------------------ realtime

TEST_F(ProcessDeath, RealtimeDynamicsKilledResumesFromTheCheckpointState) {
  const fs::path killed = run("killed", scenario(kHoldScenario), "realtime", "dynamics", 8.0);
  const auto truth = readTruth(killed / "log.lcm");
  std::map<std::int64_t, const TruthRecord*> first_instance;
  const TruthRecord* resumed = nullptr;
  for (const auto& r : truth) {
    if (r.publisher_id == truth.front().publisher_id) first_instance.emplace(r.sim_utime, &r);
    if (r.publisher_id != truth.front().publisher_id && resumed == nullptr) resumed = &r;
  }
  ASSERT_NE(resumed, nullptr) << "no truth from a restarted dynamics";
  const std::int64_t checkpoint_us = 1'000'000;
  EXPECT_EQ(resumed->sim_utime % checkpoint_us, 0);
  EXPECT_LE(resumed->sim_utime, killed_at_us_);
  // Realtime: the last checkpoint is at most one interval (plus the kill's delivery) back.
  EXPECT_GT(resumed->sim_utime, killed_at_us_ - 2 * checkpoint_us);
  const auto same = first_instance.find(resumed->sim_utime);
  ASSERT_NE(same, first_instance.end());
  EXPECT_EQ(same->second->payload, resumed->payload) << "state at the checkpoint instant differs";
  EXPECT_EQ(truth.back().sim_utime, 20'000'000);
  for (const auto& r : truth) EXPECT_LT(rateNorm(r.msg), kDetumbleThreshold) << r.sim_utime;
}

// The restarted process regains control without a transient above the detumble threshold and
// the hold ends settled.
void expectHoldKept(const fs::path& run_dir) {
  const auto truth = readTruth(run_dir / "log.lcm");
  ASSERT_FALSE(truth.empty());
  double max_rate = 0.0;
  for (const auto& r : truth) max_rate = std::max(max_rate, rateNorm(r.msg));
  EXPECT_LT(max_rate, kDetumbleThreshold);
  EXPECT_EQ(truth.back().sim_utime, 20'000'000);
  EXPECT_LT(pointingErrorDeg(truth.back().msg, kHoldTarget), kSettledDeg);
  std::printf("[ measured ] max |omega_b| %.3g rad/s, final pointing error %.3g deg\n", max_rate,
              pointingErrorDeg(truth.back().msg, kHoldTarget));
}

TEST_F(ProcessDeath, RealtimeControllerKilledInHoldRegainsControlWithoutTransient) {
  expectHoldKept(run("killed", scenario(kHoldScenario), "realtime", "controller", 8.0));
}

TEST_F(ProcessDeath, RealtimeGyroKilledRejoins) {
  expectHoldKept(run("killed", scenario(kHoldScenario), "realtime", "gyro", 8.0));
}

TEST_F(ProcessDeath, RealtimeStarTrackerKilledRejoins) {
  expectHoldKept(run("killed", scenario(kHoldScenario), "realtime", "star_tracker", 8.0));
}

TEST_F(ProcessDeath, RealtimeLoggerKilledStartsANewSegmentAndLogInfoReportsTheGap) {
  const fs::path killed = run("killed", scenario(kHoldScenario), "realtime", "logger", 8.0);
  EXPECT_TRUE(fs::exists(killed / "log.lcm.1"));
  const auto truth = readTruth(killed / "log.lcm");
  ASSERT_FALSE(truth.empty());
  // The first segment is kept: it starts at t = 0; the second ends at the end.
  EXPECT_EQ(truth.front().part, 0);
  EXPECT_EQ(truth.front().sim_utime, 0);
  EXPECT_EQ(truth.back().part, 1);
  // `attsim log info --json` reads both segments and counts the truth lost while no logger ran.
  const fs::path info = work_ / "info.json";
  const std::string command = std::string(ATTSIM_BINARY) + " log info --json " +
                              (killed / "log.lcm").string() + " > " + info.string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  const nlohmann::json j = nlohmann::json::parse(readFile(info), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << readFile(info);
  std::printf("[ measured ] log info: %s\n", j.dump().substr(0, 2000).c_str());
  std::int64_t truth_gaps = -1;
  if (j.contains("channels")) {
    for (const auto& c : j["channels"]) {
      if (c.value("channel", "") == "ATT_TRUTH") truth_gaps = c.value("seq_gaps", -1);
    }
  }
  EXPECT_GT(truth_gaps, 0) << j.dump(1);
}

}  // namespace
}  // namespace attsim::faults

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_fault_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
