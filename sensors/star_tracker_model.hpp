// Star tracker model: an attitude solution of the body frame from a camera mounted with q_bs.
//
// Noise is a small rotation in the SENSOR frame, delta_theta_s ~ N(0, diag(sc^2, sc^2, sr^2)),
// cross-boresight about sensor x, y and roll about the boresight (sensor z) (REFERENCES.md;
// Markley & Crassidis 2014 §5.5). The measurement is the true attitude perturbed by that rotation
// carried into the body frame:
//   q_m = q_ib ⊗ δq(R_bs δθ_s) = q_ib ⊗ q_bs ⊗ δq(δθ_s) ⊗ q_bs*,   published with q4 >= 0,
// so the body-frame error attitudeErrorVector(q_ib, q_m) equals R_bs δθ_s.
//
// Every scheduled sample gives an output; when there is no measurement, valid = false and
// status says why (values of star_tracker_t): Sun or Earth inside its exclusion cone (2), body
// rate above the tracking limit (3), random dropout (1), truth not finite (4). The sample exposed
// at t_e becomes available at t_e + latency.
#pragma once

#include <cstdint>

#include "core/quaternion.hpp"
#include "core/random.hpp"

namespace attsim {

double radFromArcsec(double angle_arcsec);
double radFromDeg(double angle_deg);

// The same values as star_tracker_t.STATUS_* (tests/sensors checks that they agree).
struct StarTrackerStatus {
  static constexpr std::int32_t kOk = 0;
  static constexpr std::int32_t kDropout = 1;
  static constexpr std::int32_t kExclusion = 2;  // Sun or Earth inside its exclusion cone
  static constexpr std::int32_t kRateTooHigh = 3;
  static constexpr std::int32_t kTruthInvalid = 4;  // truth stale or not finite
};

struct StarTrackerParams {
  double rate_hz = 5.0;                           // [Hz] sample (exposure) rate
  double sigma_cross_rad = 2.42406840554768e-5;   // [rad] 1-sigma about sensor x and y (5 arcsec)
  double sigma_roll_rad = 1.93925472443814e-4;    // [rad] 1-sigma about the boresight (40 arcsec)
  double latency_s = 0.0;                         // [s] exposure to availability
  Quaternion q_bs = Quaternion::identity();       // [-] mounting, sensor -> body, scalar-last
  Vec3 boresight_s = Vec3::UnitZ();               // [-] boresight, sensor frame (must be +z)
  double dropout_probability = 0.0;               // [-] chance a sample has no solution
  double sun_exclusion_rad = 0.5235987755982988;  // [rad] Sun exclusion half-cone (30 deg)
  bool earth_exclusion_enabled = true;            // [-] false: no Earth check (scenario: 0 = off)
  double earth_exclusion_margin_rad = 0.3490658503988659;  // [rad] cone beyond the limb (20 deg)
  double earth_radius_m = 6378137.0;  // [m] Earth radius for the limb (WGS-84 a)
  double max_rate_rad_s = 0.035;      // [rad/s] tracking limit on |omega_b| (~2 deg/s)

  // Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
  double samplePeriod() const { return 1.0 / rate_hz; }  // [s]
  // [us since scenario start] exposure instant of sample number index (index * 1e6 / rate_hz,
  // rounded once, so no drift accumulates).
  std::int64_t exposureSimUtime(std::int64_t index) const;
  std::int64_t latencyUtime() const;  // [us] latency_s rounded to the microsecond
};

// The truth the tracker needs at its exposure instant.
struct StarTrackerTruth {
  Quaternion q_ib = Quaternion::identity();  // [-] true attitude, body -> inertial
  Vec3 omega_b = Vec3::Zero();               // [rad/s] true body rate
  Vec3 sun_direction_i = Vec3::Zero();       // [-] towards the Sun, inertial; zero: no Sun check
  Vec3 position_i = Vec3::Zero();            // [m] spacecraft position, inertial (Earth-centred);
                                             //     zero: no Earth check
};

struct StarTrackerSample {
  std::int64_t exposure_sim_utime = 0;   // [us] instant the measurement refers to
  std::int64_t available_sim_utime = 0;  // [us] exposure + latency: when it may be published
  Quaternion q_ib =
      Quaternion::identity();  // [-] measured body attitude, q4 >= 0 (identity if invalid)
  Quaternion q_bs = Quaternion::identity();  // [-] mounting used
  double sigma_cross_rad = 0.0;              // [rad] as configured
  double sigma_roll_rad = 0.0;               // [rad] as configured
  bool valid = false;
  std::int32_t status = StarTrackerStatus::kOk;
};

class StarTrackerModel {
 public:
  // The random stream is Random(seed, "star_tracker").
  StarTrackerModel(const StarTrackerParams& params, std::uint64_t seed);

  // The sample exposed at exposure_sim_utime, from the truth at that instant. Every call draws
  // the same random numbers (3 normals, 1 uniform) whatever the outcome, so the noise of a sample
  // does not depend on how many earlier ones were excluded.
  StarTrackerSample measure(const StarTrackerTruth& truth, std::int64_t exposure_sim_utime);

  // Geometry, exposed for tests and the adapter's diagnostics.
  Vec3 boresight_i(const Quaternion& q_ib) const;
  // Angle between the boresight and the Sun direction [rad].
  double sunAngle(const Quaternion& q_ib, const Vec3& sun_direction_i) const;
  // Angle between the boresight and nadir -r/|r| [rad], and the Earth's angular radius
  // asin(Re/|r|).
  double nadirAngle(const Quaternion& q_ib, const Vec3& position_i) const;
  double earthAngularRadius(const Vec3& position_i) const;
  bool sunExcluded(const Quaternion& q_ib, const Vec3& sun_direction_i) const;
  bool earthExcluded(const Quaternion& q_ib, const Vec3& position_i) const;

  std::int64_t availableSimUtime(std::int64_t exposure_sim_utime) const {
    return exposure_sim_utime + latency_utime_;
  }
  const StarTrackerParams& params() const { return params_; }

 private:
  StarTrackerParams params_;
  Quaternion q_bs_;
  std::int64_t latency_utime_;
  Random random_;
};

}  // namespace attsim
