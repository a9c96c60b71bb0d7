// `attsim run` with the real processes (found next to attsim in the build tree), issue 7 items 3,
// 4 and 9: the swap (attsim-simple-controller in place of attsim-controller, in both clock
// modes), a 30 s realtime run's real-time factor, an --isolated run (nested namespace) whose log
// `attsim log info` reads, and bad scenario files that each give one clear error. Every case runs
// inside its own private network namespace (CTest: scripts/netns-run).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "core/network_namespace.hpp"
#include "core/quaternion.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

constexpr double kRunTimeoutS = 90.0;  // [s] wall time any one attsim run of this file may take
constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
// Default star tracker (scenarios/default.yaml), per body axis with its mounting (180° about
// body x): cross, cross, roll.
constexpr double kSigmaCrossArcsec = 5.0;
constexpr double kSigmaRollArcsec = 40.0;

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Exit code, 128 + signal, or -1 after the timeout (the child is then killed).
int runProgram(const std::vector<std::string>& args, const fs::path& out, const fs::path& err,
               double timeout_s = kRunTimeoutS) {
  std::vector<std::string> all = args;
  std::vector<char*> argv;
  for (auto& arg : all) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr))
      ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return -1;
}

// Pointing error per body axis, truth vs reference at equal sim_utime (both on the truth grid):
// q_true = q_ref ⊗ δq(δθ) (core/quaternion.hpp attitudeErrorVector), over sim time [t0, t1).
struct AxisRms {
  attsim::Vec3 rms_rad = attsim::Vec3::Zero();
  int samples = 0;
};
AxisRms pointingRmsFromLog(const fs::path& log_path, double t0_s, double t1_s) {
  std::map<std::int64_t, attsim::Quaternion> truth;
  std::map<std::int64_t, attsim::Quaternion> reference;
  lcm::LogFile log(log_path.string(), "r");
  EXPECT_TRUE(log.good()) << log_path;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    const std::string channel = e->channel;
    if (channel == "ATT_TRUTH") {
      attsim::attitude_truth_t m;
      if (m.decode(e->data, 0, e->datalen) > 0)
        truth[m.header.sim_utime] = attsim::Quaternion::fromArray(m.q_ib);
    } else if (channel == "ATT_REFERENCE") {
      attsim::attitude_reference_t m;
      if (m.decode(e->data, 0, e->datalen) > 0 && m.mode >= 2)
        reference[m.header.sim_utime] = attsim::Quaternion::fromArray(m.q_ib);
    }
  }
  AxisRms out;
  attsim::Vec3 sum = attsim::Vec3::Zero();
  for (const auto& [t, q_ref] : reference) {
    const double t_s = static_cast<double>(t) * 1e-6;
    const auto q = truth.find(t);
    if (t_s < t0_s || t_s >= t1_s || q == truth.end()) continue;
    sum += attsim::attitudeErrorVector(q_ref, q->second).cwiseAbs2();
    ++out.samples;
  }
  if (out.samples > 0) out.rms_rad = (sum / out.samples).cwiseSqrt();
  return out;
}

class RunModesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    work_ = attsim_test::freshTempDir("attsim_run_modes_" + std::string(info->name()) + "_");
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }
  fs::path writeFile(const std::string& name, const std::string& text) {
    const fs::path path = work_ / name;
    std::ofstream(path) << text;
    return path;
  }
  int attsim(std::vector<std::string> args) {
    args.insert(args.begin(), ATTSIM_BINARY);
    return runProgram(args, work_ / "attsim.stdout", work_ / "attsim.stderr");
  }
  std::string output() const {
    return readFile(work_ / "attsim.stdout") + readFile(work_ / "attsim.stderr");
  }
  nlohmann::json summary(const fs::path& run_dir) {
    return nlohmann::json::parse(readFile(run_dir / "summary.json"));
  }
  fs::path work_;
};

// A hold from rest at the target: only the sensors' noise moves the body. 60 s, judged over the
// last 40 s (the MEKF has converged after a few seconds).
const char* kHoldScenario =
    "run: {duration: 60.0}\n"
    "spacecraft: {initial: {omega_b: [0, 0, 0]}}\n"
    "controller:\n"
    "  schedule:\n"
    "    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}\n";
constexpr double kJudgeFromS = 20.0;
constexpr double kJudgeToS = 60.0;

// Swap: the same scenario with the simple controller named by --set. It completes, the summary
// names the swapped program, and its hold error is bounded by the star tracker: fed its white
// noise (σ per sample; 5 Hz samples into a 0.5 rad/s loop pass a fraction of it) it stays below
// σ per axis. The MEKF controller on the same scenario and seed does better.
TEST_F(RunModesTest, SimpleControllerSwappedInBySetHoldsWithinTrackerSigmaAndMekfDoesBetter) {
  const fs::path scenario = writeFile("hold.yaml", kHoldScenario);
  const fs::path simple_dir = work_ / "simple";
  ASSERT_EQ(attsim({"run", scenario.string(), "--out", simple_dir.string(), "--progress", "none",
                    "--set", "processes.controller.command=[attsim-simple-controller]"}),
            0)
      << output();
  const nlohmann::json s = summary(simple_dir);
  EXPECT_EQ(s["status"], "complete");
  const std::string command = s["processes"]["controller"]["command"].dump();
  EXPECT_NE(command.find("attsim-simple-controller"), std::string::npos) << command;
  EXPECT_NE(readFile(simple_dir / "controller.log").find("attsim-simple-controller"),
            std::string::npos);
  EXPECT_EQ(s["restarts"], 0);

  const fs::path mekf_dir = work_ / "mekf";
  ASSERT_EQ(attsim({"run", scenario.string(), "--out", mekf_dir.string(), "--progress", "none"}),
            0)
      << output();

  const AxisRms simple = pointingRmsFromLog(simple_dir / "log.lcm", kJudgeFromS, kJudgeToS);
  const AxisRms mekf = pointingRmsFromLog(mekf_dir / "log.lcm", kJudgeFromS, kJudgeToS);
  ASSERT_GT(simple.samples, 700);  // 20 Hz over 40 s
  ASSERT_EQ(mekf.samples, simple.samples);
  const attsim::Vec3 sigma_rad =
      attsim::Vec3(kSigmaCrossArcsec, kSigmaCrossArcsec, kSigmaRollArcsec) / kArcsecPerRad;
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(simple.rms_rad[i], sigma_rad[i]) << "simple, axis " << i;
    EXPECT_GT(simple.rms_rad[i], 0.0) << "noise-free pointing is suspicious";
  }
  // The MEKF does better overall and clearly about the roll axis (body z, σ 40"), where the raw
  // tracker is noisiest; about the cross axes both are well below σ (the MEKF still converging
  // its bias in the first tens of seconds), so only the total is compared there.
  EXPECT_LT(mekf.rms_rad.norm(), simple.rms_rad.norm());
  EXPECT_LT(mekf.rms_rad[2], simple.rms_rad[2]);
  std::printf("hold pointing RMS [arcsec] simple %.2f %.2f %.2f, MEKF %.2f %.2f %.2f\n",
              simple.rms_rad[0] * kArcsecPerRad, simple.rms_rad[1] * kArcsecPerRad,
              simple.rms_rad[2] * kArcsecPerRad, mekf.rms_rad[0] * kArcsecPerRad,
              mekf.rms_rad[1] * kArcsecPerRad, mekf.rms_rad[2] * kArcsecPerRad);
}

// The same swap named in a scenario file, in realtime (inputs Latest, acted on arrival): 10 s
// complete, every control instant commanded, and the hold still bounded (a few σ: realtime
// scheduling under load may delay single inputs).
TEST_F(RunModesTest, SimpleControllerNamedInTheScenarioRunsInRealtime) {
  const fs::path scenario = writeFile(
      "hold_simple.yaml",
      std::string(kHoldScenario) +
          "processes:\n  controller: {command: [attsim-simple-controller]}\n");
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(attsim({"run", scenario.string(), "--clock", "realtime", "--duration", "10", "--out",
                    run_dir.string(), "--progress", "none"}),
            0)
      << output();
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_NE(s["processes"]["controller"]["command"].dump().find("attsim-simple-controller"),
            std::string::npos);
  const nlohmann::json& cmd = s["log_summary"]["channels"]["ACTUATOR_CMD"];
  // 20 Hz over 10 s; realtime may lose the first instants before the controller's first input.
  EXPECT_GE(cmd["messages"].get<int>(), 190) << cmd.dump();
  const AxisRms rms = pointingRmsFromLog(run_dir / "log.lcm", 3.0, 10.0);
  ASSERT_GT(rms.samples, 100);
  constexpr double kRealtimeSigmas = 3.0;
  EXPECT_LT(rms.rms_rad[0], kRealtimeSigmas * kSigmaCrossArcsec / kArcsecPerRad);
  EXPECT_LT(rms.rms_rad[1], kRealtimeSigmas * kSigmaCrossArcsec / kArcsecPerRad);
  EXPECT_LT(rms.rms_rad[2], kRealtimeSigmas * kSigmaRollArcsec / kArcsecPerRad);
}

// Realtime, 30 s: simulation time follows the wall clock within 1 %. Measured from the log,
// not counting start-up: each ATT_TRUTH carries its sim time and its wall publish time
// (header.utime); publish lateness L = utime - sim_utime (up to a constant) has a floor set by
// the dynamics' absolute deadlines and spikes when the scheduler stalls the process, so the rate
// is taken between the lateness floors (minimum over a 5 s window) at the start and at the end:
// RTF = Δsim / (Δsim + ΔL_floor). The summary's real_time_factor (includes start-up) is printed.
TEST_F(RunModesTest, RealtimeRunOfThirtySecondsKeepsTheRealTimeFactorWithinOnePercent) {
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(attsim({"run", "--clock", "realtime", "--duration", "30", "--out", run_dir.string(),
                    "--progress", "none"}),
            0)
      << output();
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "complete");
  std::vector<std::pair<double, double>> samples;  // (sim s, lateness s)
  lcm::LogFile log((run_dir / "log.lcm").string(), "r");
  ASSERT_TRUE(log.good());
  std::int64_t first_utime = -1;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (std::string(e->channel) != "ATT_TRUTH") continue;
    attsim::attitude_truth_t m;
    if (m.decode(e->data, 0, e->datalen) <= 0) continue;
    if (first_utime < 0) first_utime = m.header.utime;
    const double sim_s = static_cast<double>(m.header.sim_utime) * 1e-6;
    const double wall_s = static_cast<double>(m.header.utime - first_utime) * 1e-6;
    samples.emplace_back(sim_s, wall_s - sim_s);
  }
  ASSERT_GT(samples.size(), 2900U);  // 100 Hz over 30 s
  constexpr double kWindowS = 5.0;
  constexpr double kSkipStartupS = 1.0;  // the first second: processes still settling
  auto floorIn = [&](double t0, double t1) {
    double best = 1e300;
    double at = t0;
    for (const auto& [sim, late] : samples)
      if (sim >= t0 && sim < t1 && late < best) best = late, at = sim;
    return std::make_pair(at, best);
  };
  const double end_s = samples.back().first;
  ASSERT_GT(end_s, 29.0) << "the run's truth ends early";
  const auto [t_a, late_a] = floorIn(kSkipStartupS, kSkipStartupS + kWindowS);
  const auto [t_b, late_b] = floorIn(end_s - kWindowS, end_s + 1.0);
  // The floors are at least end_s - kSkipStartupS - 2 kWindowS (> 18 s) apart by construction;
  // this used to assert > 20 s, which a first-window floor near 6 s and a last-window one near
  // end - 5 s missed (19.5 s in a fresh-clone .ci/run of e457a5b).
  const double sim_span = t_b - t_a;
  const double rtf = sim_span / (sim_span + (late_b - late_a));
  constexpr double kRtfTolerance = 0.01;  // issue 7 item 9
  EXPECT_NEAR(rtf, 1.0, kRtfTolerance);
  // For the record: the plain ratio after start-up (a stall spike at either end shows in it).
  const auto& first = *std::find_if(samples.begin(), samples.end(),
                                    [&](const auto& p) { return p.first >= kSkipStartupS; });
  const auto& last = samples.back();
  const double plain = (last.first - first.first) /
                       ((last.first + last.second) - (first.first + first.second));
  std::printf("realtime 30 s: RTF (lateness floors) %.5f, plain %.5f, summary %.4f\n", rtf, plain,
              s["real_time_factor"].get<double>());
}

// --isolated inside the test's namespace (root: a nested namespace): the run completes, and
// `attsim log info` reads its log (every default channel there).
TEST_F(RunModesTest, IsolatedRunCompletesAndLeavesALogThatLogInfoReads) {
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(attsim({"run", "--isolated", "--duration", "10", "--out", run_dir.string(),
                    "--progress", "none"}),
            0)
      << output();
  EXPECT_EQ(summary(run_dir)["status"], "complete");
  ASSERT_EQ(attsim({"log", "info", (run_dir / "log.lcm").string()}), 0) << output();
  const std::string info = readFile(work_ / "attsim.stdout");
  for (const char* channel : {"ATT_TRUTH", "GYRO", "STAR_TRACKER", "ACTUATOR_CMD", "ATT_ESTIMATE",
                              "ATT_REFERENCE", "ATTSIM_SCENARIO"}) {
    EXPECT_NE(info.find(channel), std::string::npos) << channel << "\n" << info;
  }
}

// Bad scenario files not covered by run_command_test.cpp (range, unknown key, missing program,
// bad restart policy, bad --set): each gives exit 2 and one stderr line naming the file and
// what is wrong, and nothing is started or created.
TEST_F(RunModesTest, BadScenarioFilesGiveOneClearErrorEach) {
  struct Case {
    std::string yaml;
    std::string names;  // the key (or problem) the line must name
  };
  const std::vector<Case> cases{
      {"run: {duration: [1, 2}\n", "yaml"},  // YAML syntax error
      {"run: {duration: fast}\n", "run.duration"},
      {"sensors:\n  gyro: {initial_bias_b: [1e-6, 1e-6]}\n", "sensors.gyro.initial_bias_b"},
      {"spacecraft:\n  initial: {q_ib: [0, 0, 0.5, 0.5]}\n", "spacecraft.initial.q_ib"},
      {"spacecraft:\n  inertia: [[1, 0, 0], [0, -1, 0], [0, 0, 1]]\n", "spacecraft.inertia"},
      {"controller:\n  schedule:\n    - {at: 0, verb: spin}\n", "controller.schedule[0]"},
      {"controller:\n  schedule:\n    - {at: 5, verb: slew}\n", "controller.schedule[0]"},
      {"processes:\n  controller: {enabled: maybe}\n", "processes.controller.enabled"},
  };
  const fs::path run_dir = work_ / "never_created";
  for (const auto& c : cases) {
    const fs::path scenario = writeFile("bad.yaml", c.yaml);
    EXPECT_EQ(attsim({"run", scenario.string(), "--out", run_dir.string()}), 2) << c.yaml;
    const std::string err = readFile(work_ / "attsim.stderr");
    std::string lower = err;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    EXPECT_NE(lower.find(c.names), std::string::npos) << c.yaml << " -> " << err;
    EXPECT_NE(err.find(scenario.string()), std::string::npos) << "names the file: " << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << "one line: " << err;
    EXPECT_FALSE(fs::exists(run_dir)) << c.yaml;
  }
  // A scenario file that does not exist is a scenario error like the others: exit 2, one line
  // naming the file, before anything starts.
  const std::string missing = (work_ / "no_such.yaml").string();
  EXPECT_EQ(attsim({"run", missing, "--out", run_dir.string()}), 2);
  const std::string err = readFile(work_ / "attsim.stderr");
  EXPECT_NE(err.find(missing), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << "one line: " << err;
  EXPECT_FALSE(fs::exists(run_dir));
}

}  // namespace

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_run_modes_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
