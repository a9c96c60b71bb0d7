// attsim-test-standin: a stand-in for any attsim process in the launcher's tests. It takes the
// options every process takes (core/cli.hpp) (--instance included), publishes HEARTBEAT, and
//  --role idle      only heartbeats, until SIGTERM;
//  --role dynamics  publishes ATT_TRUTH at every truth instant of the scenario (t = 0 included)
//                   at --speed times real time, and exits 0 after t = run.duration.
// Fault injection, first instance only (so a restart recovers): --fail-after S exits 3 after S s
// of wall time; --kill-self-after S raises SIGKILL. --burn-cpu S first spends S s of its own CPU
// time in a loop (what the launcher's CPU accounting is checked against). Prints "instance N
// pid P" to stdout.
// Test-only program: refuses to run outside a private network namespace.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <ctime>
#include <iostream>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/scenario.hpp"

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim-test-standin");
  CLI::App app("launcher-test stand-in process");
  attsim::NodeOptions options;
  attsim::addNodeOptions(app, options);
  std::string role = "idle";
  double speed = 20.0;
  double fail_after_s = -1.0;
  double kill_self_after_s = -1.0;
  app.add_option("--role", role)->check(CLI::IsMember({"idle", "dynamics"}));
  app.add_option("--speed", speed, "sim seconds per wall second (role dynamics)");
  app.add_option("--fail-after", fail_after_s, "first instance: exit 3 after this wall time");
  app.add_option("--kill-self-after", kill_self_after_s, "first instance: SIGKILL itself");
  double burn_cpu_s = 0.0;
  app.add_option("--burn-cpu", burn_cpu_s, "spend this much CPU time [s] in a loop at start");
  CLI11_PARSE(app, argc, argv);
  if (burn_cpu_s > 0.0) {
    auto cpuNow = [] {
      timespec t{};
      ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
      return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
    };
    const double until_s = cpuNow() + burn_cpu_s;
    while (cpuNow() < until_s) {
    }
  }
  const std::int64_t instance = options.instance;  // --instance (core/cli.hpp)
  attsim::setupLogging("attsim-test-standin", options.log_level);
  std::cout << "instance " << instance << " pid " << ::getpid() << std::endl;

  double duration_s = 0.0;
  double truth_rate_hz = 100.0;
  try {
    const attsim::Scenario scenario = attsim::Scenario::load(options.scenario_file, options.sets);
    duration_s = scenario.getDouble("run.duration");
    truth_rate_hz = scenario.getDouble("run.truth_rate_hz");
  } catch (const attsim::ScenarioError& e) {
    std::cerr << e.what() << std::endl;
    return attsim::kConfigErrorExitCode;
  }

  attsim::LcmNode node(options, "attsim-test-standin-" + role);
  node.setState(attsim::heartbeat_t::STATE_RUNNING, role);
  const double start_s = attsim::monotonicNow();
  int exit_code = 0;
  if (instance == 1 && (fail_after_s >= 0 || kill_self_after_s >= 0)) {
    node.addTimer(0.01, [&] {
      const double age_s = attsim::monotonicNow() - start_s;
      if (fail_after_s >= 0 && age_s > fail_after_s) {
        exit_code = 3;
        node.stop();
      }
      if (kill_self_after_s >= 0 && age_s > kill_self_after_s) ::raise(SIGKILL);
    });
  }
  if (role == "dynamics") {
    const auto period_us = static_cast<std::int64_t>(std::llround(1e6 / truth_rate_hz));
    const auto end_us = static_cast<std::int64_t>(std::llround(duration_s * 1e6));
    std::int64_t next_us = 0;
    node.setMainOutput("ATT_TRUTH", truth_rate_hz * speed);
    node.addTimer(1.0 / (truth_rate_hz * speed), [&] {
      if (next_us > end_us) {
        node.stop();
        return;
      }
      attsim::attitude_truth_t truth{};
      truth.header.sim_utime = next_us;
      truth.q_ib[3] = 1.0;
      truth.num_wheels = 0;
      node.publish("ATT_TRUTH", truth);
      node.setSimUtime(next_us);
      next_us += period_us;
    });
  }
  node.spin();
  return exit_code;
}
