// `attsim run` with several spacecraft (scenario key `fleet`), the report drawn at the end of a
// run, and `attsim run --spy`, with the real processes (found next to attsim in the build tree).
// Every test runs inside its own private network namespace (CTest: scripts/netns-run).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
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

// [s] wall time one `attsim run` may take: a 60 s lockstep run of two spacecraft (9 processes)
// takes a few seconds; the margin is for a loaded 2-core machine.
constexpr double kRunTimeoutS = 90.0;
constexpr double kShortRunS = 60.0;  // [s] sim time of the fleet runs

class RunMulticraftTest : public attsim_test::AttsimRunTest {
 protected:
  RunMulticraftTest() : AttsimRunTest("attsim_multicraft_", kRunTimeoutS) {}
};

nlohmann::json summaryOf(const fs::path& run_dir) { return attsim_test::readSummary(run_dir); }

TEST_F(RunMulticraftTest, TwoSpacecraftLockstepRunLogsBothAndEachMatchesItsSingleRun) {
  const fs::path run_dir = work_ / "fleet";
  ASSERT_EQ(
      runAttsim({"run", ATTSIM_TWO_SPACECRAFT_SCENARIO, "--duration", std::to_string(kShortRunS),
                 "--out", run_dir.string(), "--progress", "plain", "--no-report"},
                "fleet"),
      0)
      << output("fleet");
  const nlohmann::json s = summaryOf(run_dir);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_DOUBLE_EQ(s["sim_time_reached_s"].get<double>(), kShortRunS);
  // One logger for the run; every other process once per spacecraft, each in the progress line.
  const std::string progress = readFile(work_ / "fleet.stdout");
  EXPECT_TRUE(s["processes"].contains("logger"));
  for (const char* craft : {"sc1", "sc2"}) {
    for (const char* process : {"dynamics", "gyro", "star_tracker", "controller"}) {
      const std::string key = std::string(craft) + "." + process;
      ASSERT_TRUE(s["processes"].contains(key)) << key;
      EXPECT_GE(s["processes"][key]["heartbeats"].get<int>(), 1) << key;
      EXPECT_NE(progress.find(key + ":"), std::string::npos) << key << " not in the progress";
      EXPECT_TRUE(fs::exists(run_dir / craft / (std::string(process) + ".log"))) << key;
    }
    EXPECT_TRUE(fs::exists(run_dir / craft / "scenario.yaml")) << craft;
  }
  EXPECT_FALSE(fs::exists(run_dir / "sc1" / "logger.log")) << "one logger only";
  EXPECT_EQ(s["spacecraft"]["sc1"]["seed"], 1);
  EXPECT_EQ(s["spacecraft"]["sc2"]["seed"], 2) << "run.seed + index";
  EXPECT_EQ(s["spacecraft"]["sc2"]["prefix"], "SC2_");

  // Every scheduled instant of both spacecraft in the one log, once, no gaps (protocol.md).
  const nlohmann::json& channels = s["log_summary"]["channels"];
  const std::map<std::string, double> rates_hz{{"ATT_TRUTH", 100.0},   {"GYRO", 100.0},
                                               {"STAR_TRACKER", 5.0},  {"ACTUATOR_CMD", 20.0},
                                               {"ATT_ESTIMATE", 20.0}, {"ATT_REFERENCE", 20.0}};
  for (const char* prefix : {"SC1_", "SC2_"}) {
    for (const auto& [name, rate_hz] : rates_hz) {
      const std::string channel = prefix + name;
      ASSERT_TRUE(channels.contains(channel)) << channel;
      EXPECT_EQ(channels[channel]["messages"].get<int>(),
                static_cast<int>(std::lround(kShortRunS * rate_hz)) + 1)
          << channel;
      EXPECT_EQ(channels[channel]["seq_gaps"], 0) << channel;
    }
  }
  EXPECT_FALSE(channels.contains("ATT_TRUTH")) << "no unprefixed simulation";

  // Per-spacecraft figures: each estimator stays within a few star-tracker sigmas (5" cross,
  // 40" roll); 0.05° = 180" is a generous bound that a prefix mix-up (comparing one spacecraft's
  // estimate with the other's truth, tens of degrees apart after the tumble) cannot meet.
  constexpr double kMaxEstimationErrorDeg = 0.05;
  for (const char* craft : {"sc1", "sc2"}) {
    const nlohmann::json& stats = s["spacecraft"][craft]["log_summary"];
    EXPECT_EQ(stats["estimation_error_deg"]["count"].get<int>(),
              static_cast<int>(std::lround(kShortRunS * 20.0)) + 1)
        << craft;
    EXPECT_LT(stats["estimation_error_deg"]["max"].get<double>(), kMaxEstimationErrorDeg) << craft;
    EXPECT_GT(stats["pointing_error_deg"]["count"].get<int>(), 0) << craft;
  }

  // Each spacecraft's truth is byte-identical to a one-spacecraft run of its resolved scenario.
  std::map<std::string, attsim_test::PayloadsByStream> fleet_truth;
  for (const auto& [craft, prefix] :
       std::vector<std::pair<std::string, std::string>>{{"sc1", "SC1_"}, {"sc2", "SC2_"}}) {
    const fs::path single_dir = work_ / ("single_" + craft);
    ASSERT_EQ(runAttsim({"run", (run_dir / craft / "scenario.yaml").string(), "--out",
                         single_dir.string(), "--progress", "none", "--no-report"},
                        "single_" + craft),
              0)
        << output("single_" + craft);
    const std::string channel = prefix + "ATT_TRUTH";
    fleet_truth[craft] = deterministicPayloads(run_dir / "log.lcm", {channel})[channel];
    const auto single = deterministicPayloads(single_dir / "log.lcm", {channel})[channel];
    ASSERT_EQ(fleet_truth[craft].size(), single.size()) << craft;
    EXPECT_EQ(differingPayloads(fleet_truth[craft], single), 0U) << craft;
  }
  // ... and the two spacecraft did fly differently (own initial rate, seed and schedule).
  EXPECT_NE(fleet_truth["sc1"].rbegin()->second, fleet_truth["sc2"].rbegin()->second);
}

TEST_F(RunMulticraftTest, BadFleetEntriesFailNamingTheKeyBeforeStartingAnything) {
  struct Case {
    std::string yaml;
    std::vector<std::string> words;  // all must appear in the one error line
  };
  const std::vector<Case> cases{
      {"fleet:\n  - {name: sc1}\n  - {name: sc2, overrides: {spacecraft: {inertai: 3}}}\n",
       {"fleet[1]", "sc2", "spacecraft.inertai"}},
      {"fleet:\n  - {name: sc1, overrides: {run: {duration: 5.0}}}\n",
       {"fleet[0]", "run.duration"}},
      {"fleet:\n  - {name: sc1}\n  - {name: sc1}\n", {"fleet[1].name"}},
      {"fleet:\n  - {name: SC1}\n", {"fleet[0].name"}},
      {"fleet:\n  - {name: sc1, prefx: A_}\n", {"fleet[0].prefx"}},
  };
  for (const auto& c : cases) {
    const fs::path scenario = writeScenario("bad.yaml", c.yaml);
    const fs::path run_dir = work_ / "never_created";
    EXPECT_EQ(runAttsim({"run", scenario.string(), "--out", run_dir.string()}, "bad"), 2) << c.yaml;
    const std::string err = readFile(work_ / "bad.stderr");
    for (const std::string& word : c.words) {
      EXPECT_NE(err.find(word), std::string::npos) << word << " not in: " << err;
    }
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << "one line: " << err;
    EXPECT_FALSE(fs::exists(run_dir)) << "nothing is created or started: " << c.yaml;
  }
}

TEST_F(RunMulticraftTest, ReportIsDrawnAtTheEndAndItsFailureIsOnlyAWarning) {
  // With gnuplot: RUN/report.html and its PNGs.
  const fs::path run_dir = work_ / "with_report";
  ASSERT_EQ(runAttsim({"run", "--duration", "20", "--out", run_dir.string(), "--progress", "none"},
                      "with_report"),
            0)
      << output("with_report");
  EXPECT_TRUE(fs::exists(run_dir / "report.html")) << output("with_report");
  for (const char* plot : {"pointing_error", "estimation_error", "gyro_allan", "message_rates"}) {
    EXPECT_GT(fs::exists(run_dir / "report" / (std::string(plot) + ".png"))
                  ? fs::file_size(run_dir / "report" / (std::string(plot) + ".png"))
                  : 0U,
              0U)
        << plot;
  }
  EXPECT_NE(readFile(work_ / "with_report.stdout").find("report.html"), std::string::npos);
  // No gnuplot on PATH (the processes are still found next to attsim): the run completes with a
  // warning and no report.
  const fs::path no_gnuplot = work_ / "no_gnuplot";
  ASSERT_EQ(
      runAttsim({"run", "--duration", "5", "--out", no_gnuplot.string(), "--progress", "none"},
                "no_gnuplot", {"PATH=" + (work_ / "empty_path").string()}),
      0)
      << output("no_gnuplot");
  EXPECT_EQ(summaryOf(no_gnuplot)["status"], "complete");
  EXPECT_NE(readFile(work_ / "no_gnuplot.stdout").find("warning: no report"), std::string::npos)
      << output("no_gnuplot");
  // --no-report: none drawn.
  const fs::path no_report = work_ / "no_report";
  ASSERT_EQ(runAttsim({"run", "--duration", "5", "--out", no_report.string(), "--progress", "none",
                       "--no-report"},
                      "no_report"),
            0);
  EXPECT_FALSE(fs::exists(no_report / "report.html"));
}

// Children of pid whose command line contains text (from /proc; a zombie does not count).
std::vector<pid_t> childrenRunning(pid_t parent, const std::string& text) {
  return attsim_test::findProcesses([&](const std::string& stat, std::string cmdline) {
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    return attsim_test::parentOf(stat) == parent && cmdline.find(text) != std::string::npos;
  });
}

TEST_F(RunMulticraftTest, SpyIsUpWhileTheRunRunsAndGoneAfter) {
  // Xvfb picks a free display itself and writes its number on fd 3 once it accepts clients.
  int display_pipe[2];
  ASSERT_EQ(::pipe(display_pipe), 0);
  const pid_t xvfb = ::fork();
  if (xvfb == 0) {
    ::dup2(display_pipe[1], 3);
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execlp("Xvfb", "Xvfb", "-displayfd", "3", "-screen", "0", "1280x800x24", "-nolisten", "tcp",
             static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(display_pipe[1]);
  std::string display;
  char c = 0;
  while (::read(display_pipe[0], &c, 1) == 1 && c != '\n') display += c;
  ::close(display_pipe[0]);
  ASSERT_FALSE(display.empty()) << "Xvfb did not start (scripts/setup installs xvfb)";

  // Realtime, so that the run lasts long enough for the JVM to come up and be seen.
  constexpr double kRunS = 12.0;
  constexpr double kSpyUpS = 5.0;  // [s] lcm-spy must be seen running at least this long
  const fs::path run_dir = work_ / "spy_run";
  const pid_t launcher =
      startAttsim({"run", "--clock", "realtime", "--duration", std::to_string(kRunS), "--out",
                   run_dir.string(), "--progress", "none", "--no-report", "--spy"},
                  "spy_run", {"DISPLAY=:" + display});
  pid_t spy = -1;
  double first_seen_s = -1.0;
  double last_seen_s = -1.0;
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  while (::waitpid(launcher, &status, WNOHANG) == 0) {
    const double now_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (now_s > kRunTimeoutS) break;
    const std::vector<pid_t> spies = childrenRunning(launcher, "lcm.spy.Spy");
    if (!spies.empty()) {
      spy = spies.front();
      if (first_seen_s < 0) first_seen_s = now_s;
      last_seen_s = now_s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const bool exited = WIFEXITED(status);
  ::kill(xvfb, SIGTERM);
  ::waitpid(xvfb, nullptr, 0);
  ASSERT_TRUE(exited) << output("spy_run");
  EXPECT_EQ(WEXITSTATUS(status), 0) << output("spy_run");
  ASSERT_GT(spy, 0) << "no lcm-spy child seen during the run: " << output("spy_run")
                    << readFile(run_dir / "spy.log");
  EXPECT_GE(last_seen_s - first_seen_s, kSpyUpS) << readFile(run_dir / "spy.log");
  // lcm-spy scanned its class path and found the attsim types (13 in lcmtypes/).
  EXPECT_NE(readFile(run_dir / "spy.log").find("LCM types"), std::string::npos)
      << readFile(run_dir / "spy.log");
  // Gone after the run: the launcher stopped and reaped it.
  EXPECT_NE(::kill(spy, 0), 0) << "lcm-spy (pid " << spy << ") outlived the run";
}

}  // namespace

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_run_multicraft_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
