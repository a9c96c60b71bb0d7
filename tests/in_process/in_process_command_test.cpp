// `attsim run --in-process`: the command prints and writes what the in-process runner computed,
// for the scenario `attsim run` would resolve (file, --set, --duration), and refuses options that
// need a bus or a wall clock.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/in_process/in_process_command.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace {

namespace fs = std::filesystem;

// Short enough for a loaded 2-core machine, long enough for the MEKF to initialise (star tracker
// at 5 Hz) and for 401 control instants at 20 Hz.
constexpr double kDurationS = 20.0;
constexpr int kControlInstants = 401;  // t = 0, 0.05, ..., 20 s

fs::path freshDir(const std::string& name) {
  return attsim_test::freshTempDir("attsim_in_process_" + name + "_") / "out";  // not there yet
}

std::vector<std::string> readLines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<double> csvNumbers(const std::string& line) {
  std::vector<double> v;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::strtod(cell.c_str(), nullptr));
  return v;
}

int runShell(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) *output += buffer;
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(InProcessCommand, SummaryAndControlCsvAreTheRunnersResultForTheSameScenario) {
  const fs::path dir = freshDir("summary");
  attsim::InProcessCommandOptions options;
  options.duration_s = kDurationS;
  options.sets = {"run.seed=7"};
  options.out_dir = dir.string();
  std::ostringstream out, err;
  ASSERT_EQ(attsim::runInProcessCommand(options, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("x real time"), std::string::npos) << out.str();

  // The same scenario through the library directly: the command must not change the physics.
  const attsim::Scenario scenario =
      attsim::Scenario::load("", {"run.seed=7", "run.duration=20"});
  const attsim::InProcessResult direct = attsim::runInProcess(scenario);
  ASSERT_EQ(direct.records.size(), static_cast<std::size_t>(kControlInstants));

  std::ifstream summary_file(dir / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary.at("mode"), "in-process");
  EXPECT_DOUBLE_EQ(summary.at("sim_seconds").get<double>(), kDurationS);
  EXPECT_EQ(summary.at("control_instants").get<int>(), kControlInstants);
  EXPECT_GT(summary.at("real_time_factor").get<double>(), 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(summary.at("pointing_rms_rad")[i].get<double>(), direct.summary.pointing_rms_b[i]);
    EXPECT_EQ(summary.at("estimation_rms_rad")[i].get<double>(),
              direct.summary.estimation_rms_b[i]);
  }
  EXPECT_EQ(summary.at("mean_nees").get<double>(), direct.summary.mean_nees);
  EXPECT_EQ(summary.at("messages_rejected").get<int>(), 0);

  // control.csv: header + one row per control instant, numbers exact (shortest round trip).
  const std::vector<std::string> lines = readLines(dir / "control.csv");
  ASSERT_EQ(lines.size(), static_cast<std::size_t>(kControlInstants + 1));
  for (std::size_t k = 0; k < direct.records.size(); ++k) {
    const std::vector<double> row = csvNumbers(lines[k + 1]);
    ASSERT_EQ(row.size(), 19u) << lines[k + 1];
    const attsim::StepRecord& r = direct.records[k];
    EXPECT_EQ(row[0], r.t_s);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(row[2 + i], r.q_true_ib.coeffs()[i]) << "row " << k;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(row[9 + i], r.pointing_error_b[i]) << "row " << k;
  }
  fs::remove_all(dir.parent_path());
}

TEST(InProcessCommand, BadSetFailsWithTheConfigExitCodeNamingTheKey) {
  attsim::InProcessCommandOptions options;
  options.sets = {"sensors.gyro.rate_hz=-5"};
  std::ostringstream out, err;
  EXPECT_EQ(attsim::runInProcessCommand(options, out, err), attsim::kConfigErrorExitCode);
  EXPECT_NE(err.str().find("sensors.gyro.rate_hz"), std::string::npos) << err.str();
}

TEST(InProcessCommand, AttsimRunInProcessRunsAndRefusesRealtime) {
  std::string output;
  EXPECT_EQ(runShell(std::string(ATTSIM_BINARY) + " run --in-process --duration 5", &output), 0)
      << output;
  EXPECT_NE(output.find("5.000 s simulated"), std::string::npos) << output;
  output.clear();
  EXPECT_EQ(runShell(std::string(ATTSIM_BINARY) + " run --in-process --clock realtime", &output),
            attsim::kConfigErrorExitCode)
      << output;
  EXPECT_NE(output.find("--in-process"), std::string::npos) << output;
}

}  // namespace
