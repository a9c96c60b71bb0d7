// Closed loop through the REAL processes: attsim-dynamics, attsim-gyro, attsim-star-tracker,
// attsim-controller and attsim-logger started by this test in lockstep, inside the private network
// namespace that scripts/netns-run made (the program refuses to run anywhere else). Checks the
// pointing error against the star tracker's σ, that every control instant produced exactly one
// command, that the run is the in-process runner's run (same scenario, same physics), and clean
// shutdown. What is checked is read from the logger's event log: with the logger on, the dynamics
// never runs more than its window ahead of what the log holds (flow control), so the log is
// complete however loaded the machine is. (A passive listener in this test lost 4 % of the
// commands on a loaded CI machine: the dynamics ran ahead of it and the histories moved on.)
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"
#include "core/network_namespace.hpp"
#include "core/quaternion.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "logger/log_file.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim {
namespace {

constexpr double kArcsec = M_PI / 180.0 / 3600.0;
constexpr double kRunTimeoutS = 240.0;  // [s] wall time the whole lockstep run may take
constexpr double kStartTimeoutS = 60.0;  // [s] wall time for every process to be up (heartbeat)
// [rad] processes vs in-process runner: the same doubles through the same code, so any
// difference is a protocol or ordering bug; 1e-9 rad (0.2 mas) leaves room for nothing else.
constexpr double kSamePhysicsRad = 1e-9;

class Process {
 public:
  explicit Process(const std::vector<std::string>& argv) {
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0 && !done_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  // Exit status, or -1 while running.
  int poll() {
    if (done_) return status_;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      done_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return done_ ? status_ : -1;
  }
  int terminate() {
    if (poll() >= 0) return status_;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 500 && poll() < 0; ++i) usleep(10000);
    return poll();
  }

 private:
  pid_t pid_ = -1;
  bool done_ = false;
  int status_ = -1;
};

// A 90 s hold under gravity gradient and a constant disturbance; orbit phase 270° keeps the
// Earth out of the tracker's view (closed_loop_in_process_test.cpp). The logger is on (default).
const char* kScenarioYaml = R"(
run: {duration: 90.0, clock: lockstep, seed: 7}
spacecraft: {initial: {q_ib: [0, 0, 0, 1], omega_b: [0.001, -0.002, 0.001]}}
orbit: {phase_deg: 270}
disturbances: {gravity_gradient: true, constant_torque_b: [2e-5, -1e-5, 1.5e-5]}
controller:
  gains: {integral: 0.1}
  schedule: [{at: 0, verb: hold, q_ib: [0, 0, 0, 1]}]
)";

TEST(ClosedLoopProcesses, LockstepHoldThroughRealProcessesPointsWithinStarTrackerSigma) {
  const std::filesystem::path dir = attsim_test::freshTempDir("attsim_closed_loop_processes_");
  const std::string path = (dir / "scenario.yaml").string();
  {
    std::ofstream f(path);
    f << kScenarioYaml;
  }
  const Scenario scenario = Scenario::load(path);
  const SimMicros duration = secondsToMicros(scenario.getDouble("run.duration"));
  const SimMicros control_period =
      RateSchedule::fromHz(scenario.getDouble("controller.rate_hz"), "c").period();

  const std::string log_path = (dir / "log.lcm").string();
  for (const std::string& part : logger::logPartPaths(log_path)) std::remove(part.c_str());

  // Watches HEARTBEAT only: every process is up (subscribed and spinning) before the dynamics
  // publishes its first truth, whatever the load.
  NodeOptions options;
  NodeConfig config = nodeConfigFrom(options, "closed-loop-test");
  config.heartbeat_period_s = 0.0;
  config.serve_resend_requests = false;
  LcmNode node(config);
  std::set<std::string> alive;
  node.subscribe<heartbeat_t>(
      "HEARTBEAT", [&](const heartbeat_t& m, const RxInfo&) { alive.insert(m.process); });

  const std::vector<std::string> common = {"--scenario", path,          "--clock",
                                           "lockstep",   "--log-level", "warn"};
  auto argv = [&](const char* program) {
    std::vector<std::string> a = {program};
    a.insert(a.end(), common.begin(), common.end());
    return a;
  };
  const auto wall_start = std::chrono::steady_clock::now();
  auto wall = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  };
  std::vector<std::string> logger_argv = argv(ATTSIM_LOGGER_EXE);
  logger_argv.insert(logger_argv.end(), {"--output", log_path});
  Process logger(logger_argv);
  Process gyro(argv(ATTSIM_GYRO_EXE));
  Process star(argv(ATTSIM_STAR_TRACKER_EXE));
  Process controller(argv(ATTSIM_CONTROLLER_EXE));
  const std::set<std::string> consumers = {"attsim-logger", "attsim-gyro", "attsim-star-tracker",
                                           "attsim-controller"};
  while (!std::includes(alive.begin(), alive.end(), consumers.begin(), consumers.end())) {
    node.spinOnce(0.01);
    ASSERT_LT(wall(), kStartTimeoutS) << "not every process sent a heartbeat";
    ASSERT_LT(logger.poll(), 0) << "attsim-logger died";
  }
  Process dynamics(argv(ATTSIM_DYNAMICS_EXE));

  // The lockstep dynamics exits once LOG_PROGRESS says the log holds its last truth instant.
  int dynamics_status = -1;
  while (dynamics_status < 0) {
    node.spinOnce(0.01);
    dynamics_status = dynamics.poll();
    ASSERT_LT(wall(), kRunTimeoutS) << "lockstep run did not finish";
    ASSERT_LT(gyro.poll(), 0) << "attsim-gyro died";
    ASSERT_LT(star.poll(), 0) << "attsim-star-tracker died";
    ASSERT_LT(controller.poll(), 0) << "attsim-controller died";
    ASSERT_LT(logger.poll(), 0) << "attsim-logger died";
  }
  const double wall_s = wall();
  EXPECT_EQ(dynamics_status, 0);
  EXPECT_EQ(controller.terminate(), 0);
  EXPECT_EQ(gyro.terminate(), 0);
  EXPECT_EQ(star.terminate(), 0);
  EXPECT_EQ(logger.terminate(), 0);  // SIGTERM: the log is closed cleanly
  std::remove(path.c_str());

  std::map<SimMicros, Quaternion> truth_q;
  std::map<SimMicros, Quaternion> reference_q;
  std::map<SimMicros, int> commands;
  {
    logger::LogFileReader reader(log_path);
    logger::LoggedEvent event;
    while (reader.next(&event)) {
      const int size = static_cast<int>(event.data.size());
      if (event.channel == "ATT_TRUTH") {
        attitude_truth_t m;
        ASSERT_TRUE(decodeChecked(event.data.data(), size, m).ok());
        truth_q[m.header.sim_utime] = Quaternion::fromArray(m.q_ib);
      } else if (event.channel == "ATT_REFERENCE") {
        attitude_reference_t m;
        ASSERT_TRUE(decodeChecked(event.data.data(), size, m).ok());
        reference_q[m.header.sim_utime] = Quaternion::fromArray(m.q_ib);
      } else if (event.channel == "ACTUATOR_CMD") {
        actuator_command_t m;
        ASSERT_TRUE(decodeChecked(event.data.data(), size, m).ok());
        ++commands[m.valid_from_sim_utime];
      }
    }
  }
  std::filesystem::remove_all(dir);

  // Lockstep: the controller acts at every control instant k·T, 0 <= k·T <= duration (the last
  // one at the final truth instant too), exactly once, and the log holds every command.
  const std::int64_t instants = duration / control_period + 1;
  EXPECT_EQ(static_cast<std::int64_t>(commands.size()), instants);
  for (const auto& [t, count] : commands) {
    EXPECT_EQ(t % control_period, 0) << "command valid from " << t << " us: not a control instant";
    EXPECT_EQ(count, 1) << "command for " << t << " us logged " << count << " times";
  }

  // Pointing error over the second half, from truth and reference at the same control instant.
  const double sigma_cross =
      scenario.getDouble("sensors.star_tracker.sigma_cross_arcsec") * kArcsec;
  const double sigma_roll = scenario.getDouble("sensors.star_tracker.sigma_roll_arcsec") * kArcsec;
  const Vec3 sigma(sigma_cross, sigma_cross, sigma_roll);
  Vec3 sum_sq = Vec3::Zero();
  int n = 0;
  for (const auto& [t, q_ref] : reference_q) {
    if (t < duration / 2) continue;
    const auto truth = truth_q.find(t);
    if (truth == truth_q.end()) continue;
    sum_sq += attitudeErrorVector(q_ref, truth->second).cwiseAbs2();
    ++n;
  }
  ASSERT_GT(n, 100);
  const Vec3 rms = (sum_sq / n).cwiseSqrt();

  // The same scenario in process: the same physics, instant by instant.
  const InProcessResult in_process = runInProcess(scenario);
  double max_difference = 0.0;
  int compared = 0;
  for (const StepRecord& r : in_process.records) {
    const auto truth = truth_q.find(secondsToMicros(r.t_s));
    if (truth == truth_q.end()) continue;
    max_difference =
        std::max(max_difference, attitudeErrorVector(r.q_true_ib, truth->second).norm());
    ++compared;
  }
  std::printf(
      "processes (lockstep, %.1f s wall for %.0f s): pointing RMS over the 2nd half [%.2f, "
      "%.2f, %.2f] arcsec (sigma [%.0f, %.0f, %.0f]), %zu commands for %lld instants; vs "
      "in-process: max attitude difference %.3g rad over %d instants\n",
      wall_s, microsToSeconds(duration), rms[0] / kArcsec, rms[1] / kArcsec, rms[2] / kArcsec,
      sigma[0] / kArcsec, sigma[1] / kArcsec, sigma[2] / kArcsec, commands.size(),
      static_cast<long long>(instants), max_difference, compared);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rms[i], sigma[i]) << "axis " << i;
  EXPECT_GT(compared, 100);
  EXPECT_LT(max_difference, kSamePhysicsRad);
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("closed_loop_processes_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
