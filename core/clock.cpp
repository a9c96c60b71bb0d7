#include "core/clock.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <ctime>
#include <stdexcept>

namespace attsim {

std::int64_t wallUtimeNow() {
  using namespace std::chrono;
  return duration_cast<microseconds>(system_clock::now().time_since_epoch()).count();
}

double monotonicNow() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

bool sleepUntilMonotonic(double deadline_s) {
  if (!(deadline_s > 0.0)) return true;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(std::floor(deadline_s));
  ts.tv_nsec = static_cast<long>((deadline_s - std::floor(deadline_s)) * 1e9);
  if (ts.tv_nsec >= 1000000000L) {
    ts.tv_sec += 1;
    ts.tv_nsec -= 1000000000L;
  }
  // TIMER_ABSTIME: an absolute deadline, so the time spent computing a step does not add up.
  return clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == 0;
}

ClockMode parseClockMode(const std::string& text) {
  if (text == "lockstep") return ClockMode::Lockstep;
  if (text == "realtime") return ClockMode::Realtime;
  throw std::invalid_argument("clock mode must be 'lockstep' or 'realtime', got '" + text + "'");
}

const char* toString(ClockMode mode) {
  return mode == ClockMode::Lockstep ? "lockstep" : "realtime";
}

namespace {
// [-] periods kept per heartbeat window for the jitter percentiles; further outputs in the window
// are counted (rate) but not kept. Reserved up front: the vector used to grow (by doubling) with
// the largest window seen, e.g. a lockstep process publishing 5,000-10,000 outputs per second
// whose heartbeat came late under load, so resident memory rose in steps of 64-128 kB long after
// start (the soak test, issue 10 item 6). 16,384 periods is 16 s of a 1 kHz output.
constexpr std::size_t kMaxPeriodsPerWindow = 16384;
}  // namespace

PeriodStats::PeriodStats(double configured_rate_hz) {
  setConfiguredRate(configured_rate_hz);
  // Written once, not only reserved: a reservation this size is its own mmap whose pages become
  // resident only as they are first written, so RSS still rose with each larger window.
  periods_s_.assign(kMaxPeriodsPerWindow, 0.0);
  periods_s_.clear();
}

void PeriodStats::setConfiguredRate(double configured_rate_hz) {
  configured_rate_hz_ = std::isfinite(configured_rate_hz) ? configured_rate_hz : 0.0;
}

void PeriodStats::record(double t_s) {
  if (window_start_s_ < 0.0) window_start_s_ = t_s;
  if (last_output_s_ >= 0.0 && periods_s_.size() < kMaxPeriodsPerWindow) {
    periods_s_.push_back(t_s - last_output_s_);
  }
  last_output_s_ = t_s;
  ++count_;
}

PeriodStats::Summary PeriodStats::takeSummary(double now_s) {
  Summary summary;
  summary.count = count_;
  const double window_s = window_start_s_ >= 0.0 ? now_s - window_start_s_ : 0.0;
  if (window_s > 0.0) summary.rate_hz = static_cast<double>(count_) / window_s;
  if (!periods_s_.empty()) {
    double nominal_s = 0.0;
    if (configured_rate_hz_ > 0.0) {
      nominal_s = 1.0 / configured_rate_hz_;
    } else {
      for (double p : periods_s_) nominal_s += p;
      nominal_s /= static_cast<double>(periods_s_.size());
    }
    // In place (the periods are cleared below): no second vector of the window's size.
    std::vector<double>& jitter_us = periods_s_;
    for (double& p : jitter_us) p = 1e6 * std::fabs(p - nominal_s);
    // Nearest-rank p99: the smallest value with at least 99 % of samples at or below it.
    const auto rank =
        static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(jitter_us.size())));
    const std::size_t index = rank == 0 ? 0 : rank - 1;
    std::nth_element(jitter_us.begin(), jitter_us.begin() + static_cast<std::ptrdiff_t>(index),
                     jitter_us.end());
    summary.jitter_p99_us = jitter_us[index];
    summary.jitter_max_us = *std::max_element(jitter_us.begin(), jitter_us.end());
  }
  // The new window starts now; the last output stays as the reference for the next period.
  window_start_s_ = now_s;
  count_ = 0;
  periods_s_.clear();
  return summary;
}

}  // namespace attsim
