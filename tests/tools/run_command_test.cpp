// `attsim run` end to end, with the stand-in process (tests/tools/standin_process_main.cpp) in
// place of the real components: start-up handshake, run directory, summary, restart policy,
// no orphans after SIGTERM or SIGKILL of the launcher, bad scenarios. Every test runs inside its
// own private network namespace (CTest: scripts/netns-run).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/network_namespace.hpp"
#include "tests/tools/attsim_run_test_support.hpp"

namespace fs = std::filesystem;

namespace {

using attsim_test::deterministicPayloads;
using attsim_test::differingPayloads;
using attsim_test::readFile;
using attsim_test::waitExit;

// Wall-time limits. The stand-in dynamics runs at 50x real time, so a 5 s scenario takes ~0.1 s
// plus start-up (each process's first heartbeat comes on entering its loop: well under 1 s).
constexpr double kRunTimeoutS = 60.0;
// A process the kernel signalled (PDEATHSIG) or the launcher stopped is gone within this.
constexpr double kOrphanGraceS = 5.0;

class RunCommandTest : public attsim_test::AttsimRunTest {
 protected:
  RunCommandTest() : AttsimRunTest("attsim_run_test_", kRunTimeoutS) {}

  fs::path writeScenario(const std::string& body) {
    return AttsimRunTest::writeScenario("scenario.yaml", body);
  }

  static std::string standinProcesses(const std::string& controller_extra = "",
                                      const std::string& controller_policy = "on-failure") {
    const std::string standin = ATTSIM_TEST_STANDIN;
    return "processes:\n"
           "  dynamics: {command: [" +
           standin +
           ", --role, dynamics, --speed, '50'], restart: never}\n"
           "  gyro: {command: [" +
           standin +
           "]}\n"
           "  star_tracker: {enabled: false}\n"
           "  controller: {command: [" +
           standin + controller_extra + "], restart: " + controller_policy +
           ", max_restarts: 2}\n"
           "  logger: {enabled: false}\n";
  }

  // Live children of the run: every one has "--run-dir RUN_DIR" on its command line.
  static std::vector<pid_t> processesMentioning(const std::string& run_dir) {
    const std::string marker = std::string("--run-dir") + '\0' + run_dir;
    return attsim_test::findProcesses([&](const std::string&, const std::string& cmdline) {
      return cmdline.find(marker) != std::string::npos;
    });
  }

  static bool waitNoProcessesMentioning(const std::string& run_dir, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    do {
      if (processesMentioning(run_dir).empty()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    } while (std::chrono::steady_clock::now() < deadline);
    return false;
  }

  static bool waitForFile(const fs::path& path, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (fs::exists(path)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  static nlohmann::json summary(const fs::path& run_dir) {
    return attsim_test::readSummary(run_dir);
  }
};

TEST_F(RunCommandTest, StandInRunCompletesAndWritesTheRunDirectory) {
  const fs::path scenario = writeScenario("run: {duration: 5.0}\n" + standinProcesses());
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "plain"}),
            0)
      << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
  for (const char* file :
       {"scenario.yaml", "summary.json", "dynamics.log", "gyro.log", "controller.log"}) {
    EXPECT_TRUE(fs::exists(run_dir / file)) << file;
  }
  EXPECT_FALSE(fs::exists(run_dir / "logger.log")) << "disabled processes are not started";
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["clock"], "lockstep");
  EXPECT_DOUBLE_EQ(s["duration_s"].get<double>(), 5.0);
  EXPECT_GE(s["sim_time_reached_s"].get<double>(), 5.0);
  EXPECT_EQ(s["restarts"], 0);
  for (const char* name : {"dynamics", "gyro", "controller"}) {
    EXPECT_GE(s["processes"][name]["heartbeats"].get<int>(), 1) << name;
    EXPECT_EQ(s["processes"][name]["restarts"], 0) << name;
  }
  // The resolved scenario is written whole and names the duration the run used.
  EXPECT_NE(readFile(run_dir / "scenario.yaml").find("duration: 5.0"), std::string::npos);
  // Every child got the common options, --instance 1 included.
  const std::string dynamics_log = readFile(run_dir / "dynamics.log");
  EXPECT_NE(dynamics_log.find("instance 1 pid"), std::string::npos) << dynamics_log;
  EXPECT_TRUE(processesMentioning(run_dir.string()).empty());
}

// summary.json gives each process's CPU time (wait4's rusage of every instance): a stand-in that
// spends a known 0.6 s of CPU before it starts shows at least that and not much more, an idle one
// far less, and the run's total is their sum.
TEST_F(RunCommandTest, SummaryGivesTheCpuTimeOfEveryProcess) {
  const fs::path scenario =
      writeScenario("run: {duration: 5.0}\n" + standinProcesses(", --burn-cpu, '0.6'"));
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "none"}),
            0)
      << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
  const nlohmann::json s = summary(run_dir);
  const double controller_s = s["processes"]["controller"]["cpu_s"].get<double>();
  EXPECT_GE(controller_s, 0.6);
  EXPECT_LT(controller_s, 0.6 + 0.4);  // its heartbeats and LCM over a few seconds: tens of ms
  const nlohmann::json& exit = s["processes"]["controller"]["exits"][0];
  EXPECT_DOUBLE_EQ(exit["cpu_user_s"].get<double>() + exit["cpu_system_s"].get<double>(),
                   controller_s);
  EXPECT_LT(s["processes"]["gyro"]["cpu_s"].get<double>(), 0.4);
  double total_s = 0.0;
  for (const char* name : {"dynamics", "gyro", "controller"}) {
    total_s += s["processes"][name]["cpu_s"].get<double>();
  }
  EXPECT_NEAR(s["processes_cpu_s"].get<double>(), total_s, 1e-9);
}

TEST_F(RunCommandTest, ControllerKilledWithSigkillIsRestartedWithTheNextInstance) {
  const fs::path scenario =
      writeScenario("run: {duration: 150.0}\n" + standinProcesses(", --kill-self-after, '0.5'"));
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "none"}),
            0)
      << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["restarts"], 1);
  const nlohmann::json& controller = s["processes"]["controller"];
  EXPECT_EQ(controller["restarts"], 1);
  EXPECT_EQ(controller["instances"], 2);
  ASSERT_GE(controller["exits"].size(), 1U);
  EXPECT_EQ(controller["exits"][0]["result"], "killed by SIGKILL");
  EXPECT_NE(readFile(run_dir / "controller.log").find("instance 2 pid"), std::string::npos);
  EXPECT_NE(readFile(work_ / "attsim.stdout").find("restarted as instance 2"), std::string::npos);
}

TEST_F(RunCommandTest, ProcessFailingUnderPolicyNeverFailsTheRun) {
  const fs::path scenario = writeScenario("run: {duration: 600.0}\n" +
                                          standinProcesses(", --fail-after, '0.3'", "never"));
  const fs::path run_dir = work_ / "run";
  EXPECT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "none"}),
            1);
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "failed");
  EXPECT_NE(s["reason"].get<std::string>().find("controller"), std::string::npos);
  EXPECT_EQ(s["processes"]["controller"]["exits"][0]["result"], "exit 3");
  EXPECT_TRUE(waitNoProcessesMentioning(run_dir.string(), kOrphanGraceS));
}

TEST_F(RunCommandTest, SigtermToTheLauncherStopsEveryProcessAndWritesTheSummary) {
  const fs::path scenario = writeScenario("run: {duration: 100000.0}\n" + standinProcesses());
  const fs::path run_dir = work_ / "run";
  const pid_t launcher =
      startAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "none"});
  ASSERT_TRUE(waitForFile(run_dir / "dynamics.log", kRunTimeoutS));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(processesMentioning(run_dir.string()).size(), 3U);
  ::kill(launcher, SIGTERM);
  EXPECT_EQ(waitExit(launcher, kRunTimeoutS), 130);
  EXPECT_TRUE(waitNoProcessesMentioning(run_dir.string(), kOrphanGraceS));
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "interrupted");
  EXPECT_EQ(s["reason"], "SIGTERM");
}

TEST_F(RunCommandTest, SigkillOfTheLauncherLeavesNoOrphan) {
  const fs::path scenario = writeScenario("run: {duration: 100000.0}\n" + standinProcesses());
  const fs::path run_dir = work_ / "run";
  const pid_t launcher =
      startAttsim({"run", scenario.string(), "--out", run_dir.string(), "--progress", "none"});
  ASSERT_TRUE(waitForFile(run_dir / "dynamics.log", kRunTimeoutS));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(processesMentioning(run_dir.string()).size(), 3U);
  ::kill(launcher, SIGKILL);
  EXPECT_EQ(waitExit(launcher, kRunTimeoutS), 128 + SIGKILL);
  // PR_SET_PDEATHSIG: the kernel sends SIGTERM to every child when the launcher dies.
  EXPECT_TRUE(waitNoProcessesMentioning(run_dir.string(), kOrphanGraceS));
}

TEST_F(RunCommandTest, BadScenarioFailsNamingTheKeyBeforeStartingAnything) {
  struct Case {
    std::string yaml;
    std::string key;
  };
  // Stand-in processes, so that only the broken key can be wrong whatever is built.
  const std::string processes = standinProcesses();
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = processes;
    text.replace(text.find(from), from.size(), to);
    return text;
  };
  const std::vector<Case> cases{
      {"sensors:\n  gyro: {rate_hz: -5.0}\n" + processes, "sensors.gyro.rate_hz"},
      {"run: {durration: 5.0}\n" + processes, "run.durration"},
      {replaced("controller: {command: [" + std::string(ATTSIM_TEST_STANDIN),
                "controller: {command: [no-such-attsim-program"),
       "processes.controller.command"},
      {replaced(
           "controller: {command: [" + std::string(ATTSIM_TEST_STANDIN) + "], restart: on-failure",
           "controller: {command: [" + std::string(ATTSIM_TEST_STANDIN) + "], restart: sometimes"),
       "processes.controller.restart"},
  };
  for (const auto& c : cases) {
    const fs::path scenario = writeScenario(c.yaml);
    const fs::path run_dir = work_ / "never_created";
    EXPECT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string()}), 2) << c.yaml;
    const std::string err = readFile(work_ / "attsim.stderr");
    EXPECT_NE(err.find(c.key), std::string::npos) << err;
    EXPECT_NE(err.find(scenario.string()), std::string::npos) << "names the file: " << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << "one line: " << err;
    EXPECT_FALSE(fs::exists(run_dir)) << "nothing is created or started: " << c.yaml;
  }
  // A bad --set names the override.
  const fs::path run_dir = work_ / "never_created";
  const fs::path good = writeScenario(processes);
  EXPECT_EQ(runAttsim({"run", good.string(), "--set", "controller.rate_hz=-5", "--out",
                       run_dir.string()}),
            2);
  EXPECT_NE(readFile(work_ / "attsim.stderr").find("controller.rate_hz"), std::string::npos);
  EXPECT_FALSE(fs::exists(run_dir));
}

// Real processes from here on (found next to attsim in the build tree).

TEST_F(RunCommandTest, DefaultScenarioLockstepRunCompletesWithSaneSummary) {
  const fs::path run_dir = work_ / "run";
  ASSERT_EQ(
      runAttsim({"run", "--duration", "30", "--out", run_dir.string(), "--progress", "plain"}), 0)
      << readFile(work_ / "attsim.stdout") << readFile(work_ / "attsim.stderr");
  for (const char* file : {"scenario.yaml", "summary.json", "log.lcm", "dynamics.log", "gyro.log",
                           "star_tracker.log", "controller.log", "logger.log"}) {
    EXPECT_TRUE(fs::exists(run_dir / file)) << file;
  }
  const nlohmann::json s = summary(run_dir);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_DOUBLE_EQ(s["sim_time_reached_s"].get<double>(), 30.0);
  EXPECT_EQ(s["restarts"], 0);
  const nlohmann::json& channels = s["log_summary"]["channels"];
  // Every instant of the schedule is in the log once, t = 0 and t = 30 s included (protocol.md).
  constexpr double kDurationS = 30.0;
  const std::map<std::string, double> rates_hz{{"ATT_TRUTH", 100.0},   {"GYRO", 100.0},
                                               {"STAR_TRACKER", 5.0},  {"ACTUATOR_CMD", 20.0},
                                               {"ATT_ESTIMATE", 20.0}, {"ATT_REFERENCE", 20.0}};
  for (const auto& [channel, rate_hz] : rates_hz) {
    ASSERT_TRUE(channels.contains(channel)) << channel;
    EXPECT_EQ(channels[channel]["messages"].get<int>(),
              static_cast<int>(std::lround(kDurationS * rate_hz)) + 1)
        << channel;
    EXPECT_EQ(channels[channel]["seq_gaps"], 0) << channel;
  }
  // Detumble from 0.023 rad/s: the estimator, started from the first star-tracker sample, stays
  // within a few star-tracker sigmas (5" cross, 40" roll); 0.05° = 180" is a generous bound that
  // a sign or frame error (tens of degrees) cannot meet.
  constexpr double kMaxEstimationErrorDeg = 0.05;
  const nlohmann::json& estimation = s["log_summary"]["estimation_error_deg"];
  EXPECT_EQ(estimation["count"].get<int>(), 601);
  EXPECT_LT(estimation["max"].get<double>(), kMaxEstimationErrorDeg);
  EXPECT_GT(estimation["max"].get<double>(), 0.0) << "noise-free estimate is suspicious";
  EXPECT_GT(s["real_time_factor"].get<double>(), 1.0) << "lockstep runs faster than real time";
}

TEST_F(RunCommandTest, SameLockstepRunTwiceGivesIdenticalTruthAndCommandPayloads) {
  const std::vector<std::string> channels{"ATT_TRUTH", "ACTUATOR_CMD"};
  std::vector<decltype(deterministicPayloads({}, {}))> runs;
  for (const char* name : {"first", "second"}) {
    const fs::path run_dir = work_ / name;
    ASSERT_EQ(
        runAttsim({"run", "--duration", "20", "--out", run_dir.string(), "--progress", "none"}), 0)
        << readFile(work_ / "attsim.stderr");
    runs.push_back(deterministicPayloads(run_dir / "log.lcm", channels));
  }
  for (const auto& channel : channels) {
    EXPECT_EQ(runs[0][channel].size(), runs[1][channel].size()) << channel;
    EXPECT_GT(runs[0][channel].size(), 100U) << channel;
    EXPECT_EQ(differingPayloads(runs[0][channel], runs[1][channel]), 0U) << channel;
  }
}

}  // namespace

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_run_command_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
