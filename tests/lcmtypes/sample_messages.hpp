// Seeded sample messages with every field set, for the lcmtypes tests.
//
// Variants 0..kContractVariants-1 obey the message contract (unit quaternions with q4 >= 0, enums
// in range, ...) and differ in their variable-array lengths (kWheelCounts) and strings (kStrings);
// kExtremeVariant holds the values an encoder is most likely to get wrong (NaN with a payload,
// -0.0, infinities, denormals, integer limits, 127 wheels) and is for round trips only.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "core/message_checks.hpp"
#include "core/random.hpp"

namespace attsim::test {

inline constexpr std::uint64_t kSampleSeed = 20240611;
inline constexpr int kWheelCounts[] = {0, 1, 3, 4, 127};  // 127: the largest int8 length
inline constexpr int kContractVariants = 5;
inline constexpr int kExtremeVariant = kContractVariants;
inline constexpr int kVariantCount = kContractVariants + 1;

inline std::string sampleString(int variant, int which) {
  // "" (empty), ASCII, multi-byte UTF-8 (2, 3 and 4-byte sequences) and a long text.
  switch ((variant + which) % 4) {
    case 0:
      return "";
    case 1:
      return "attsim-gyro";
    case 2:
      return "ω_b → q_ib ⊗ δq(δθ); 角速度 ✓ 🚀";
    default: {
      std::string yaml;
      for (int i = 0; i < 400; ++i) yaml += "key_" + std::to_string(i) + ": [1.0, 2.0, 3.0]  # é\n";
      return yaml;
    }
  }
}

class SampleFiller {
 public:
  SampleFiller(int variant, const char* type_name)
      : variant_(variant), rng_(kSampleSeed + static_cast<std::uint64_t>(variant), type_name) {}

  bool extreme() const { return variant_ == kExtremeVariant; }
  int variant() const { return variant_; }
  int wheels() const { return extreme() ? 127 : kWheelCounts[variant_ % 5]; }

  double real(double scale = 1.0) {
    if (!extreme()) return scale * rng_.normal();
    static const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                                      -0.0,
                                      std::numeric_limits<double>::infinity(),
                                      -std::numeric_limits<double>::infinity(),
                                      std::numeric_limits<double>::denorm_min(),
                                      std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::lowest(),
                                      0x1.fffffffffffffp-1,
                                      nanWithPayload()};
    return specials[next_special_++ % (sizeof specials / sizeof specials[0])];
  }
  double positive(double scale = 1.0) {
    return extreme() ? real() : scale * (0.1 + rng_.uniform());
  }
  std::int64_t count() {  // non-negative, up to 2^62
    if (extreme())
      return (next_special_++ % 2) ? std::numeric_limits<std::int64_t>::max()
                                   : std::numeric_limits<std::int64_t>::min();
    return static_cast<std::int64_t>(rng_.nextU64() >> 2);
  }
  std::int32_t count32() {
    if (extreme()) return std::numeric_limits<std::int32_t>::min();
    return static_cast<std::int32_t>(rng_.nextU64() >> 34);
  }
  void realArray(double* x, int n, double scale = 1.0) {
    for (int i = 0; i < n; ++i) x[i] = real(scale);
  }
  std::vector<double> realVector(int n, double scale = 1.0) {
    std::vector<double> x(static_cast<std::size_t>(n));
    for (double& value : x) value = real(scale);
    return x;
  }
  // Unit quaternion with q4 >= 0 (extreme variant: whatever real() gives).
  void unitQuaternion(double q[4]) {
    if (extreme()) return realArray(q, 4);
    double norm = 0.0;
    for (int i = 0; i < 4; ++i) {
      q[i] = rng_.normal();
      norm += q[i] * q[i];
    }
    norm = std::sqrt(norm) * (q[3] < 0.0 ? -1.0 : 1.0);
    for (int i = 0; i < 4; ++i) q[i] /= norm;
  }
  std::string text(int which) { return sampleString(variant_, which); }

  header_t header() {
    header_t h{};
    h.utime = extreme() ? std::numeric_limits<std::int64_t>::min() : 1700000000000000 + variant_;
    h.sim_utime = extreme() ? std::numeric_limits<std::int64_t>::max() : 1000000 * (variant_ + 1);
    h.seq = count();
    h.publisher_id = extreme() ? -1 : 1700000000000000 - 17;
    return h;
  }

 private:
  static double nanWithPayload() {
    const std::uint64_t bits = 0x7ff8000000c0ffeeULL;  // quiet NaN, payload 0xc0ffee
    double x;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  }

  int variant_;
  Random rng_;
  unsigned next_special_ = 0;
};

template <class T>
T makeSample(int variant);

template <>
inline header_t makeSample<header_t>(int variant) {
  SampleFiller f(variant, "header_t");
  return f.header();
}

template <>
inline attitude_truth_t makeSample<attitude_truth_t>(int variant) {
  SampleFiller f(variant, "attitude_truth_t");
  attitude_truth_t m{};
  m.header = f.header();
  f.unitQuaternion(m.q_ib);
  f.realArray(m.omega_b, 3, 0.05);
  f.realArray(m.alpha_b, 3, 1e-3);
  f.realArray(m.torque_control_b, 3, 0.1);
  f.realArray(m.torque_disturbance_b, 3, 1e-5);
  m.num_wheels = static_cast<std::int8_t>(f.wheels());
  m.wheel_speed = f.realVector(m.num_wheels, 300.0);
  m.wheel_torque = f.realVector(m.num_wheels, 0.05);
  f.realArray(m.h_total_i, 3, 2.0);
  m.kinetic_energy = f.positive(0.5);
  f.realArray(m.theta_b, 3, 10.0);
  f.realArray(m.position_i, 3, 7e6);
  return m;
}

template <>
inline gyro_t makeSample<gyro_t>(int variant) {
  SampleFiller f(variant, "gyro_t");
  gyro_t m{};
  m.header = f.header();
  f.realArray(m.omega_b, 3, 0.05);
  f.realArray(m.delta_theta_b, 3, 5e-4);
  m.interval_s = f.extreme() ? f.real() : 0.01;
  m.valid = static_cast<std::int8_t>(f.extreme() ? -128 : variant % 2);
  m.status = f.extreme() ? std::numeric_limits<std::int32_t>::max()
                         : (m.valid ? 0
                                    : std::int32_t{gyro_t::STATUS_TRUTH_STALE} |
                                          std::int32_t{gyro_t::STATUS_SATURATED});
  return m;
}

template <>
inline star_tracker_t makeSample<star_tracker_t>(int variant) {
  SampleFiller f(variant, "star_tracker_t");
  star_tracker_t m{};
  m.header = f.header();
  m.exposure_sim_utime = f.extreme() ? f.count() : m.header.sim_utime - 20000;
  f.unitQuaternion(m.q_ib);
  f.unitQuaternion(m.q_bs);
  m.sigma_cross_rad = f.positive(2.4e-5);
  m.sigma_roll_rad = f.positive(1.9e-4);
  m.valid = static_cast<std::int8_t>(f.extreme() ? 127 : (variant % 2 == 0));
  m.status = f.extreme() ? -1
                         : (m.valid ? std::int32_t{star_tracker_t::STATUS_OK}
                                    : std::int32_t{star_tracker_t::STATUS_EXCLUSION});
  return m;
}

template <>
inline actuator_command_t makeSample<actuator_command_t>(int variant) {
  SampleFiller f(variant, "actuator_command_t");
  actuator_command_t m{};
  m.header = f.header();
  f.realArray(m.torque_b, 3, 0.1);
  m.num_wheels = static_cast<std::int8_t>(f.wheels());
  m.wheel_torque = f.realVector(m.num_wheels, 0.05);
  m.valid_from_sim_utime = f.extreme() ? f.count() : m.header.sim_utime + 50000;
  return m;
}

template <>
inline attitude_estimate_t makeSample<attitude_estimate_t>(int variant) {
  SampleFiller f(variant, "attitude_estimate_t");
  attitude_estimate_t m{};
  m.header = f.header();
  f.unitQuaternion(m.q_ib);
  f.realArray(m.omega_b, 3, 0.05);
  f.realArray(m.gyro_bias_b, 3, 5e-7);
  for (double& sigma : m.sigma_att_rad) sigma = f.positive(1e-5);
  for (double& sigma : m.sigma_bias) sigma = f.positive(1e-8);
  f.realArray(m.covariance, 36, 1e-10);
  for (int i = 0; i < 6; ++i) m.covariance[7 * i] = f.positive(1e-10);  // variances
  m.state = static_cast<std::int8_t>(f.extreme() ? -7 : 1 + variant % 2);
  m.rejected_measurements = f.count32();
  return m;
}

template <>
inline attitude_reference_t makeSample<attitude_reference_t>(int variant) {
  SampleFiller f(variant, "attitude_reference_t");
  attitude_reference_t m{};
  m.header = f.header();
  m.mode = static_cast<std::int8_t>(f.extreme() ? 99 : variant % 5);
  f.unitQuaternion(m.q_ib);
  f.realArray(m.omega_b, 3, 0.01);
  f.realArray(m.alpha_b, 3, 1e-4);
  m.att_error_rad = f.extreme() ? f.real() : 1.5;
  m.rate_error_rad_s = f.positive(1e-3);
  return m;
}

template <>
inline sim_command_t makeSample<sim_command_t>(int variant) {
  SampleFiller f(variant, "sim_command_t");
  sim_command_t m{};
  m.header = f.header();
  m.target = f.text(0);
  m.verb = f.extreme() ? "" : "slew";
  f.unitQuaternion(m.q_ib);
  f.realArray(m.axis_i, 3);
  m.rate_rad_s = f.real(0.01);
  m.reference = f.text(1);
  m.args = f.text(2);
  return m;
}

template <>
inline sim_control_t makeSample<sim_control_t>(int variant) {
  SampleFiller f(variant, "sim_control_t");
  sim_control_t m{};
  m.header = f.header();
  m.action = static_cast<std::int8_t>(f.extreme() ? -128 : 1 + variant % 4);
  m.step_sim_utime = f.extreme() ? f.count() : 1000 * (variant + 1);
  return m;
}

template <>
inline resend_request_t makeSample<resend_request_t>(int variant) {
  SampleFiller f(variant, "resend_request_t");
  resend_request_t m{};
  m.header = f.header();
  m.channel = f.extreme() ? f.text(1) : "SC1_ATT_TRUTH";
  m.first_seq = f.extreme() ? f.count() : 1000 + variant;
  m.last_seq = f.extreme() ? f.count() : (variant % 2 ? -1 : m.first_seq + 10);
  m.requester = f.text(3);
  return m;
}

template <>
inline log_progress_t makeSample<log_progress_t>(int variant) {
  SampleFiller f(variant, "log_progress_t");
  log_progress_t m{};
  m.header = f.header();
  m.complete_sim_utime = f.count();
  m.events_written = f.count();
  m.bytes_written = f.count();
  return m;
}

template <>
inline scenario_t makeSample<scenario_t>(int variant) {
  SampleFiller f(variant, "scenario_t");
  scenario_t m{};
  m.header = f.header();
  m.attsim_version = f.extreme() ? "" : "0.1.0";
  m.scenario_yaml = f.text(3);
  m.run_id = f.text(2);
  return m;
}

template <>
inline heartbeat_t makeSample<heartbeat_t>(int variant) {
  SampleFiller f(variant, "heartbeat_t");
  heartbeat_t m{};
  m.header = f.header();
  m.process = f.extreme() ? f.text(0) : "attsim-star-tracker";
  m.pid = f.extreme() ? std::numeric_limits<std::int32_t>::max() : 4242 + variant;
  m.start_utime = f.count();
  m.sim_utime = f.count();
  m.rate_hz = f.positive(100.0);
  m.configured_rate_hz = f.positive(100.0);
  m.jitter_p99_us = f.positive(60.0);
  m.jitter_max_us = f.positive(600.0);
  m.msgs_in = f.count();
  m.msgs_out = f.count();
  m.decode_errors = f.count();
  m.rejected = f.count();
  m.seq_gaps = f.count();
  m.state = static_cast<std::int8_t>(f.extreme() ? 127 : variant % 6);
  m.note = f.text(2);
  return m;
}

}  // namespace attsim::test
