// In-process real-time factor of a scenario (every model in one loop, no LCM): the same engine as
// `attsim run --in-process` and `attsim montecarlo`. Prints one JSON line:
//   {"sim_s":..., "wall_s":..., "rtf":..., "cpu_s":..., "cpu_rtf":..., "repeats":N}
// Usage: in_process_bench [SCENARIO.yaml] [--repeats N] [--set key=value]...
// The best of N repeats is reported (the machine is shared: the minimum is the least disturbed);
// cpu_s is this process's CPU time for that repeat (less sensitive to load than wall time).
// Profile with: perf record -g build/bench/in_process_bench --repeats 1
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "tools/in_process/in_process_runner.hpp"

double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

int main(int argc, char** argv) {
  std::string path;
  std::vector<std::string> sets;
  int repeats = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--set" && i + 1 < argc) {
      sets.emplace_back(argv[++i]);
    } else {
      path = a;
    }
  }
  try {
    const attsim::Scenario scenario = attsim::Scenario::load(path, sets);
    attsim::InProcessOptions options;
    options.keep_records = false;
    double best_wall = 1e300;
    double best_cpu = 1e300;
    double sim_s = 0.0;
    for (int r = 0; r < repeats; ++r) {
      const double cpu0 = cpuSeconds();
      const attsim::InProcessResult result = attsim::runInProcess(scenario, options);
      best_cpu = std::min(best_cpu, cpuSeconds() - cpu0);
      best_wall = std::min(best_wall, result.wall_seconds);
      sim_s = result.sim_seconds;
    }
    std::printf(
        "{\"sim_s\": %.3f, \"wall_s\": %.4f, \"rtf\": %.1f, \"cpu_s\": %.4f, \"cpu_rtf\": %.1f, "
        "\"repeats\": %d}\n",
        sim_s, best_wall, sim_s / best_wall, best_cpu, sim_s / best_cpu, repeats);
  } catch (const std::exception& e) {
    std::cerr << "in_process_bench: " << e.what() << std::endl;
    return 2;
  }
  return 0;
}
