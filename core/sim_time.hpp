// Simulation time is an integer count of microseconds since scenario start (header.sim_utime),
// so rates and schedules never accumulate floating-point drift.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace attsim {

using SimMicros = std::int64_t;  // [us since scenario start]

constexpr SimMicros kMicrosPerSecond = 1'000'000;

inline SimMicros secondsToMicros(double seconds) {
  return static_cast<SimMicros>(std::llround(seconds * static_cast<double>(kMicrosPerSecond)));
}
inline double microsToSeconds(SimMicros micros) {
  return static_cast<double>(micros) / static_cast<double>(kMicrosPerSecond);
}

// A fixed rate in simulation time: instants k * period_us, k = 0, 1, 2, ...
class RateSchedule {
 public:
  RateSchedule() = default;
  // The period must be a whole number of microseconds (e.g. 100 Hz -> 10000 us, 3 Hz is refused).
  static RateSchedule fromHz(double rate_hz, const std::string& what) {
    if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
      throw std::invalid_argument(what + ": rate must be > 0 Hz");
    }
    const double period = static_cast<double>(kMicrosPerSecond) / rate_hz;
    const SimMicros period_us = static_cast<SimMicros>(std::llround(period));
    if (period_us <= 0 || std::fabs(period - static_cast<double>(period_us)) > 1e-6 * period) {
      throw std::invalid_argument(what + ": 1/rate must be a whole number of microseconds");
    }
    return RateSchedule(period_us);
  }
  explicit RateSchedule(SimMicros period_us) : period_us_(period_us) {}

  SimMicros period() const { return period_us_; }
  double periodSeconds() const { return microsToSeconds(period_us_); }
  bool isInstant(SimMicros t) const { return t % period_us_ == 0; }
  // The first instant >= t.
  SimMicros nextAtOrAfter(SimMicros t) const {
    const SimMicros k = (t + period_us_ - 1) / period_us_;
    return (t <= 0 ? 0 : k * period_us_);
  }
  // The last instant <= t (t >= 0).
  SimMicros lastAtOrBefore(SimMicros t) const { return (t / period_us_) * period_us_; }

 private:
  SimMicros period_us_ = 1;
};

}  // namespace attsim
