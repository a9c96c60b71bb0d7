// Guidance: turns the commanded mode into a reference attitude q_ref(t) with its rate and
// acceleration, consistent with the body-frame kinematics of DESIGN.md §2:
//   q̇_ref = ½ q_ref ⊗ [ω_ref; 0],  q̈_ref = ½ q_ref ⊗ [α_ref; -½|ω_ref|²],
// ω_ref and α_ref expressed in the reference frame (the body frame once the body tracks it).
// Modes: idle (no control), detumble (rate damping only), hold (inertial target), slew (eigenaxis,
// short way, smoothed bang-coast-bang), track (a time-varying reference function).
#pragma once

#include <cstdint>
#include <functional>

#include "controller/estimator_types.hpp"
#include "core/quaternion.hpp"

namespace attsim {

enum class GuidanceMode : std::int8_t {
  kIdle = 0,
  kDetumble = 1,
  kHold = 2,
  kSlew = 3,
  kTrack = 4
};

// attitude_reference_t content.
struct AttitudeReference {
  GuidanceMode mode = GuidanceMode::kIdle;
  bool attitude_controlled =
      false;                      // false in idle and detumble: only the rate (zero) is a reference
  bool complete = false;          // slew finished, or detumble dwell satisfied
  Quaternion q_ib;                // [-] reference attitude, reference frame -> inertial
  Vec3 omega_b = Vec3::Zero();    // [rad/s] reference rate in the reference frame
  Vec3 alpha_b = Vec3::Zero();    // [rad/s²] reference acceleration in the reference frame
  double att_error_rad = 0.0;     // [rad] angle between q_ref and the estimate
  double rate_error_rad_s = 0.0;  // [rad/s] |ω̂ - ω_ref| with ω_ref rotated to the body frame
};

// Rest-to-rest angle profile: bang-coast-bang whose acceleration steps are replaced by
// raised-cosine ramps, each a fraction f of its acceleration phase. Cost over the bang-coast-bang
// minimum time: with a coast, at most (ω_max/α) f/(1-f); without, a factor 1/√(1-f) on 2√(θ/α).
class RestToRestProfile {
 public:
  struct Sample {
    double angle_rad = 0.0;     // [rad]
    double rate_rad_s = 0.0;    // [rad/s]
    double accel_rad_s2 = 0.0;  // [rad/s²]
  };
  RestToRestProfile() = default;
  // angle >= 0, max_rate > 0, max_accel > 0, ramp_fraction in [0, 0.5].
  RestToRestProfile(double angle_rad, double max_rate_rad_s, double max_accel_rad_s2,
                    double ramp_fraction);
  double duration_s() const { return duration_s_; }
  double peakRate() const { return peak_rate_; }
  Sample at(double t_s) const;
  // REFERENCES.md: T = θ/ω_max + ω_max/α if θ > ω_max²/α, else 2√(θ/α).
  static double bangCoastBangTime(double angle_rad, double max_rate_rad_s, double max_accel_rad_s2);

 private:
  struct Segment {
    double start_s, duration_s, accel_start, accel_end, angle_start, rate_start;
  };
  Segment segments_[7] = {};
  int segment_count_ = 0;
  double angle_rad_ = 0.0;
  double duration_s_ = 0.0;
  double peak_rate_ = 0.0;
};

// Circular orbit for nadir pointing. Position r_i(t) = R3(Ω) R1(i) r [cos u, sin u, 0],
// u = phase + n t with t the simulation time (the orbit's phase is given at t = 0).
struct CircularOrbit {
  double altitude_m = 500e3;          // [m] above earth_radius_m
  double inclination_rad = 1.7;       // [rad]
  double raan_rad = 0.0;              // [rad] right ascension of the ascending node
  double phase_rad = 0.0;             // [rad] argument of latitude at t = 0
  double mu_m3_s2 = 3.986004418e14;   // [m³/s²] Earth's gravitational parameter (WGS-84)
  double earth_radius_m = 6378137.0;  // [m] WGS-84 equatorial radius
  void validate() const;
  double radius_m() const { return earth_radius_m + altitude_m; }
  double meanMotion() const;          // [rad/s] n = √(μ/r³)
  Vec3 position_i(double t_s) const;  // [m]
  Vec3 orbitNormal_i() const;         // [-] unit r × v
};

// Nadir pointing on a circular orbit: body z to nadir (-r̂), body y to the negative orbit normal,
// body x = y × z (along the velocity): the usual LVLH frame. Its rate is n about body -y.
Quaternion nadirAttitude(const CircularOrbit& orbit, double t_s);

// Constant-rate spin about an inertial axis: q(t) = exp(axis_i rate (t - t0)) ⊗ q0 (left factor:
// an inertial-frame rotation).
Quaternion spinAttitude(const Quaternion& q0_ib, const Vec3& axis_i, double rate_rad_s, double t0_s,
                        double t_s);

// Reference rate and acceleration of any attitude function from 5-point central differences of
// q(t) (signs aligned to q(t)), inverted through ω = 2 vec(q* ⊗ q̇), α = 2 vec(q* ⊗ q̈)
// (bodyRateFromQuatRate / bodyAccelFromQuatAccel, the body-frame inverses of seed eq 32 and 34).
struct ReferenceState {
  Quaternion q_ib;
  Vec3 omega_b = Vec3::Zero();  // [rad/s]
  Vec3 alpha_b = Vec3::Zero();  // [rad/s²]
};
using AttitudeFunction = std::function<Quaternion(double t_s)>;
ReferenceState referenceFromAttitudeFunction(const AttitudeFunction& q_of_t, double t_s,
                                             double step_s);

struct GuidanceParams {
  Mat3 inertia_b = Mat3::Identity();      // [kg m²] spacecraft inertia, body frame
  double max_slew_rate = 0.0175;          // [rad/s] slew rate limit (1 °/s)
  double max_torque = 0.1;                // [N m] torque along any axis if no capability is given
  double torque_fraction = 0.8;           // [-] share of that torque the slew profile may use
  double ramp_fraction = 0.1;             // [-] RestToRestProfile ramp fraction, in [0, 0.5]
  double detumble_rate_threshold = 1e-3;  // [rad/s] |ω̂| below which the body counts as detumbled
  double detumble_dwell_s = 10.0;         // [s] ... continuously for this long
  bool hold_after_detumble = true;        // [-] switch to hold at the current attitude when done
  double max_derivative_step_s = 1.0;     // [s] largest finite-difference step for track references
  void validate() const;
};

// Largest body torque [N m] available along a unit axis (e.g. WheelAllocator::maxTorqueAlong).
using TorqueCapability = std::function<double(const Vec3& axis_b)>;

class Guidance {
 public:
  explicit Guidance(const GuidanceParams& params);
  void setTorqueCapability(TorqueCapability capability) { capability_ = std::move(capability); }

  void commandIdle();
  void commandDetumble(double t_s);
  void commandHold(const Quaternion& q_target_ib);
  // Eigenaxis slew the short way from the estimate at command time to the target, at rest at both
  // ends. Angles below 1e-9 rad become a hold.
  void commandSlew(double t_s, const Quaternion& q_target_ib, const Quaternion& q_estimate_ib);
  void commandTrackSpin(double t_s, const Vec3& axis_i, double rate_rad_s,
                        const Quaternion& q_start_ib);
  void commandTrackNadir(const CircularOrbit& orbit);
  // Any reference function; rate_scale_rad_s (its fastest rate) sets the derivative step.
  void commandTrack(AttitudeFunction q_of_t, double rate_scale_rad_s);

  // The reference at time t given the current estimate (used for detumble completion and errors).
  AttitudeReference update(double t_s, const AttitudeEstimate& estimate);

  GuidanceMode mode() const { return mode_; }
  const RestToRestProfile& slewProfile() const { return profile_; }
  Vec3 slewAxis_b() const { return slew_axis_b_; }
  // [rad/s²] acceleration limit the current slew used: torque_fraction u_max(ê) / (êᵀ J ê).
  double slewAccelLimit() const { return slew_accel_limit_; }

 private:
  GuidanceParams params_;
  TorqueCapability capability_;
  GuidanceMode mode_ = GuidanceMode::kIdle;
  Quaternion hold_target_ib_;
  // slew
  double slew_start_s_ = 0.0;
  Quaternion slew_start_ib_;
  Vec3 slew_axis_b_ = Vec3::UnitX();
  double slew_accel_limit_ = 0.0;
  RestToRestProfile profile_;
  // track
  AttitudeFunction track_function_;
  double track_step_s_ = 1.0;
  // detumble
  bool detumble_below_ = false;
  double detumble_below_since_s_ = 0.0;
};

}  // namespace attsim
