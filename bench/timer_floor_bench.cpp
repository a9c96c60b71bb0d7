// timer_floor_bench: the realtime floor of this machine, the counterpart of lcm_floor_bench for
// the realtime rows of bench/run. One thread sleeps to absolute CLOCK_MONOTONIC deadlines
// t0 + k*T (what attsim-dynamics does, with nothing else to do) and records how late it woke
// and its period jitter |t_k - t_(k-1) - T|; with --priority at SCHED_FIFO. Also reports the
// CPU time the hypervisor took from this VM meanwhile (/proc/stat "steal"): a woken thread on a
// stolen virtual CPU waits whatever its priority.
//
// usage: timer_floor_bench [--seconds S] [--period-us T] [--priority P]   (prints one JSON line)
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

long long nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<long long>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

// [s] total and steal CPU time of all CPUs so far, from the first line of /proc/stat.
bool cpuTimes(double* total_s, double* steal_s) {
  std::ifstream stat("/proc/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  std::istringstream fields(line);
  std::string cpu;
  fields >> cpu;
  std::vector<double> ticks;
  double value = 0.0;
  while (fields >> value) ticks.push_back(value);
  if (ticks.size() < 8) return false;
  const double hz = static_cast<double>(sysconf(_SC_CLK_TCK));
  double total = 0.0;
  for (std::size_t i = 0; i < 8; ++i) total += ticks[i];  // user .. steal (guest is in user)
  *total_s = total / hz;
  *steal_s = ticks[7] / hz;
  return true;
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5.0;
  long long period_us = 1000;
  int priority = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--seconds")
      seconds = std::atof(argv[i + 1]);
    else if (key == "--period-us")
      period_us = std::atoll(argv[i + 1]);
    else if (key == "--priority")
      priority = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "timer_floor_bench: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (!(seconds > 0.0) || period_us <= 0) {
    std::fprintf(stderr, "timer_floor_bench: --seconds and --period-us must be positive\n");
    return 2;
  }
  std::string policy = "SCHED_OTHER";
  if (priority > 0) {
    sched_param param{};
    param.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &param) == 0) {
      policy = "SCHED_FIFO " + std::to_string(priority);
    } else {
      std::fprintf(stderr, "timer_floor_bench: SCHED_FIFO %d refused: %s\n", priority,
                   std::strerror(errno));
    }
  }
  const long long period_ns = period_us * 1000;
  const auto count = static_cast<std::size_t>(seconds * 1e6 / static_cast<double>(period_us));
  std::vector<double> late_us, jitter_us;
  late_us.reserve(count);
  jitter_us.reserve(count);
  double total0 = 0.0, steal0 = 0.0, total1 = 0.0, steal1 = 0.0;
  const bool have_stat = cpuTimes(&total0, &steal0);
  const long long t0 = nowNs();
  long long previous = t0;
  for (std::size_t k = 1; k <= count; ++k) {
    const long long deadline = t0 + static_cast<long long>(k) * period_ns;
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline / 1'000'000'000LL);
    ts.tv_nsec = static_cast<long>(deadline % 1'000'000'000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const long long woke = nowNs();
    late_us.push_back(1e-3 * static_cast<double>(woke - deadline));
    jitter_us.push_back(1e-3 * static_cast<double>(std::llabs(woke - previous - period_ns)));
    previous = woke;
  }
  const bool have_stat1 = have_stat && cpuTimes(&total1, &steal1);
  const double steal_fraction =
      have_stat1 && total1 > total0 ? (steal1 - steal0) / (total1 - total0) : -1.0;
  std::printf(
      "{\"policy\": \"%s\", \"period_us\": %lld, \"samples\": %zu, \"late_us_p50\": %.1f, "
      "\"late_us_p99\": %.1f, \"late_us_max\": %.1f, \"jitter_us_p50\": %.1f, "
      "\"jitter_us_p99\": %.1f, \"jitter_us_max\": %.1f, \"late_over_1ms\": %zu, "
      "\"steal_fraction\": %.4f}\n",
      policy.c_str(), period_us, late_us.size(), pct(late_us, 0.5), pct(late_us, 0.99),
      *std::max_element(late_us.begin(), late_us.end()), pct(jitter_us, 0.5), pct(jitter_us, 0.99),
      *std::max_element(jitter_us.begin(), jitter_us.end()),
      static_cast<std::size_t>(
          std::count_if(late_us.begin(), late_us.end(), [](double v) { return v > 1000.0; })),
      steal_fraction);
  return 0;
}
