// Wall-clock and monotonic time helpers shared by every process, the clock-mode names, and
// PeriodStats (achieved rate and period jitter of a process's main output, for HEARTBEAT).
// Simulation time is never read from here: processes act on sim time carried in messages
// (DESIGN.md §4); these clocks serve heartbeats, timers, timeouts and realtime pacing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace attsim {

// [us since Unix epoch] CLOCK_REALTIME, LCM's utime convention (header.utime).
std::int64_t wallUtimeNow();
// [s] CLOCK_MONOTONIC: for deadlines and intervals, immune to wall-clock steps.
double monotonicNow();
// Sleeps until CLOCK_MONOTONIC reaches deadline_s (absolute, so periodic loops do not drift).
// Returns early (false) only if interrupted by a signal.
bool sleepUntilMonotonic(double deadline_s);

// --clock lockstep|realtime (DESIGN.md §4).
enum class ClockMode { Lockstep, Realtime };
// Throws std::invalid_argument naming the bad value.
ClockMode parseClockMode(const std::string& text);
const char* toString(ClockMode mode);

// Achieved rate and period jitter of a periodic output, measured on the wall clock.
// Feed it the wall time of every output (record()); take a summary once per heartbeat.
// Jitter is |period - nominal| per consecutive pair; the nominal period is 1/configured rate,
// or the window's mean period when no rate is configured (lockstep runs have none).
class PeriodStats {
 public:
  struct Summary {
    double rate_hz = 0.0;        // [Hz] outputs per second of wall time over the window
    double jitter_p99_us = 0.0;  // [us] 99th percentile of |period - nominal|
    double jitter_max_us = 0.0;  // [us] maximum of |period - nominal|
    std::int64_t count = 0;      // [-] outputs recorded in the window
  };

  explicit PeriodStats(double configured_rate_hz = 0.0);
  void setConfiguredRate(double configured_rate_hz);
  double configuredRate() const { return configured_rate_hz_; }

  // t_s: [s] monotonic wall time of one output.
  void record(double t_s);
  // Summary of the window since the last call (or construction), ending at now_s; starts a new
  // window. The last output time is kept so the next window's first period is measured too.
  Summary takeSummary(double now_s);

 private:
  double configured_rate_hz_ = 0.0;  // [Hz] nominal rate; <= 0: unknown
  double window_start_s_ = -1.0;     // [s] monotonic start of the current window; < 0: not started
  double last_output_s_ = -1.0;      // [s] monotonic time of the previous output; < 0: none yet
  std::int64_t count_ = 0;           // [-] outputs in the window
  std::vector<double> periods_s_;    // [s] periods ending in the window
};

}  // namespace attsim
