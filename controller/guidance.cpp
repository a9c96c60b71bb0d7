#include "controller/guidance.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace attsim {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Slews shorter than this are holds: the axis of a smaller rotation is numerically meaningless.
constexpr double kMinSlewAngle = 1e-9;
// Finite-difference step for track references: a twentieth of the fastest rotation's radian time,
// which keeps the 5-point truncation error (~h⁴ ω⁶/90) far below rounding (~1e-16/h²).
constexpr double kStepPerRadian = 0.05;
constexpr double kMinDerivativeStep = 1e-3;  // [s]

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

Mat3 rotationX(double a) {
  Mat3 r;
  r << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return r;
}
Mat3 rotationZ(double a) {
  Mat3 r;
  r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return r;
}
}  // namespace

// ---------------------------------------------------------------- RestToRestProfile

RestToRestProfile::RestToRestProfile(double angle_rad, double max_rate_rad_s,
                                     double max_accel_rad_s2, double ramp_fraction)
    : angle_rad_(angle_rad) {
  require(angle_rad >= 0.0 && std::isfinite(angle_rad), "RestToRestProfile: angle must be >= 0");
  require(max_rate_rad_s > 0.0, "RestToRestProfile: max rate must be > 0");
  require(max_accel_rad_s2 > 0.0, "RestToRestProfile: max acceleration must be > 0");
  require(ramp_fraction >= 0.0 && ramp_fraction <= 0.5,
          "RestToRestProfile: ramp fraction must be in [0, 0.5]");
  if (angle_rad == 0.0) return;
  const double alpha = max_accel_rad_s2;
  const double f = ramp_fraction;
  // Each acceleration phase of length T_a gains α T_a (1 - f) of rate (a raised-cosine ramp of
  // length τ delivers α τ / 2) and, by the symmetry of its rate curve, covers ω_p T_a / 2.
  double peak = max_rate_rad_s;
  if (angle_rad < max_rate_rad_s * max_rate_rad_s / (alpha * (1.0 - f))) {
    peak = std::sqrt(angle_rad * alpha * (1.0 - f));  // no coast: θ = ω_p T_a
  }
  const double accel_phase = peak / (alpha * (1.0 - f));
  const double ramp = f * accel_phase;
  const double plateau = accel_phase - 2.0 * ramp;
  const double coast = std::max(0.0, (angle_rad - peak * accel_phase) / peak);
  peak_rate_ = peak;
  const double durations[7] = {ramp, plateau, ramp, coast, ramp, plateau, ramp};
  const double accels[8] = {0.0, alpha, alpha, 0.0, 0.0, -alpha, -alpha, 0.0};
  double t = 0.0, angle = 0.0, rate = 0.0;
  for (int i = 0; i < 7; ++i) {
    Segment s{t, durations[i], accels[i], accels[i + 1], angle, rate};
    segments_[segment_count_++] = s;
    const Sample end = [&] {
      // Evaluate this segment at its end (same formulas as at()).
      const double d = s.duration_s;
      const double mean = 0.5 * (s.accel_start + s.accel_end);
      const double half = 0.5 * (s.accel_end - s.accel_start);
      Sample out;
      out.rate_rad_s = s.rate_start + mean * d;
      out.angle_rad = s.angle_start + s.rate_start * d + 0.5 * mean * d * d +
                      half * (d / kPi) * (d / kPi) * (std::cos(kPi) - 1.0);
      return out;
    }();
    t += durations[i];
    angle = end.angle_rad;
    rate = end.rate_rad_s;
  }
  duration_s_ = t;
}

RestToRestProfile::Sample RestToRestProfile::at(double t_s) const {
  Sample out;
  if (segment_count_ == 0 || t_s <= 0.0) return out;
  if (t_s >= duration_s_) {
    out.angle_rad = angle_rad_;
    return out;
  }
  int i = 0;
  while (i + 1 < segment_count_ && t_s >= segments_[i + 1].start_s) ++i;
  const Segment& s = segments_[i];
  const double d = s.duration_s;
  const double x = t_s - s.start_s;
  // accel(x) = mean - half cos(π x / d): a raised-cosine blend from accel_start to accel_end.
  const double mean = 0.5 * (s.accel_start + s.accel_end);
  const double half = 0.5 * (s.accel_end - s.accel_start);
  const double phase = d > 0.0 ? kPi * x / d : 0.0;
  const double d_pi = d / kPi;
  out.accel_rad_s2 = mean - half * std::cos(phase);
  out.rate_rad_s = s.rate_start + mean * x - half * d_pi * std::sin(phase);
  out.angle_rad = s.angle_start + s.rate_start * x + 0.5 * mean * x * x +
                  half * d_pi * d_pi * (std::cos(phase) - 1.0);
  return out;
}

double RestToRestProfile::bangCoastBangTime(double angle_rad, double max_rate_rad_s,
                                            double max_accel_rad_s2) {
  if (angle_rad > max_rate_rad_s * max_rate_rad_s / max_accel_rad_s2) {
    return angle_rad / max_rate_rad_s + max_rate_rad_s / max_accel_rad_s2;
  }
  return 2.0 * std::sqrt(angle_rad / max_accel_rad_s2);
}

// ---------------------------------------------------------------- references

void CircularOrbit::validate() const {
  require(altitude_m > -earth_radius_m && std::isfinite(altitude_m), "CircularOrbit.altitude_m");
  require(mu_m3_s2 > 0.0, "CircularOrbit.mu_m3_s2 must be > 0");
  require(earth_radius_m > 0.0, "CircularOrbit.earth_radius_m must be > 0");
  require(std::isfinite(inclination_rad) && std::isfinite(raan_rad) && std::isfinite(phase_rad),
          "CircularOrbit angles must be finite");
}

double CircularOrbit::meanMotion() const {
  const double r = radius_m();
  return std::sqrt(mu_m3_s2 / (r * r * r));
}

Vec3 CircularOrbit::position_i(double t_s) const {
  const double u = phase_rad + meanMotion() * t_s;
  return rotationZ(raan_rad) * rotationX(inclination_rad) *
         Vec3(radius_m() * std::cos(u), radius_m() * std::sin(u), 0.0);
}

Vec3 CircularOrbit::orbitNormal_i() const {
  return rotationZ(raan_rad) * rotationX(inclination_rad) * Vec3::UnitZ();
}

Quaternion nadirAttitude(const CircularOrbit& orbit, double t_s) {
  const Vec3 z_b_in_i = -orbit.position_i(t_s).normalized();  // nadir
  const Vec3 y_b_in_i = -orbit.orbitNormal_i();               // negative orbit normal
  const Vec3 x_b_in_i = y_b_in_i.cross(z_b_in_i);             // along the velocity
  Mat3 r_ib;
  r_ib.col(0) = x_b_in_i;
  r_ib.col(1) = y_b_in_i;
  r_ib.col(2) = z_b_in_i;
  return Quaternion::fromRotationMatrix(r_ib);
}

Quaternion spinAttitude(const Quaternion& q0_ib, const Vec3& axis_i, double rate_rad_s, double t0_s,
                        double t_s) {
  return Quaternion::fromRotationVector(axis_i.normalized() * (rate_rad_s * (t_s - t0_s))) * q0_ib;
}

ReferenceState referenceFromAttitudeFunction(const AttitudeFunction& q_of_t, double t_s,
                                             double step_s) {
  const Quaternion q0 = q_of_t(t_s).normalized();
  Vec4 q[5];
  for (int k = -2; k <= 2; ++k) {
    Vec4 c = (k == 0 ? q0 : q_of_t(t_s + k * step_s).normalized()).coeffs();
    if (c.dot(q0.coeffs()) < 0.0) c = -c;  // q and -q are one attitude (eq 7); keep q(t) smooth
    q[k + 2] = c;
  }
  const Vec4 q_dot = (q[0] - 8.0 * q[1] + 8.0 * q[3] - q[4]) / (12.0 * step_s);
  const Vec4 q_ddot =
      (-q[0] + 16.0 * q[1] - 30.0 * q[2] + 16.0 * q[3] - q[4]) / (12.0 * step_s * step_s);
  ReferenceState out;
  out.q_ib = q0;
  out.omega_b = bodyRateFromQuatRate(q0, Quaternion(q_dot));
  out.alpha_b = bodyAccelFromQuatAccel(q0, Quaternion(q_ddot));
  return out;
}

// ---------------------------------------------------------------- Guidance

void GuidanceParams::validate() const {
  require(inertia_b.allFinite() && inertia_b.isApprox(inertia_b.transpose(), 1e-12),
          "GuidanceParams.inertia_b must be symmetric");
  require(Eigen::SelfAdjointEigenSolver<Mat3>(inertia_b).eigenvalues().minCoeff() > 0.0,
          "GuidanceParams.inertia_b must be positive definite");
  require(max_slew_rate > 0.0, "GuidanceParams.max_slew_rate must be > 0");
  require(max_torque > 0.0, "GuidanceParams.max_torque must be > 0");
  require(torque_fraction > 0.0 && torque_fraction <= 1.0,
          "GuidanceParams.torque_fraction must be in (0, 1]");
  require(ramp_fraction >= 0.0 && ramp_fraction <= 0.5,
          "GuidanceParams.ramp_fraction must be in [0, 0.5]");
  require(detumble_rate_threshold > 0.0, "GuidanceParams.detumble_rate_threshold must be > 0");
  require(detumble_dwell_s >= 0.0, "GuidanceParams.detumble_dwell_s must be >= 0");
  require(max_derivative_step_s >= kMinDerivativeStep,
          "GuidanceParams.max_derivative_step_s must be >= 1e-3");
}

Guidance::Guidance(const GuidanceParams& params) : params_(params) {
  params_.validate();
}

void Guidance::commandIdle() {
  mode_ = GuidanceMode::kIdle;
}

void Guidance::commandDetumble(double t_s) {
  mode_ = GuidanceMode::kDetumble;
  detumble_below_ = false;
  detumble_below_since_s_ = t_s;
}

void Guidance::commandHold(const Quaternion& q_target_ib) {
  mode_ = GuidanceMode::kHold;
  hold_target_ib_ = q_target_ib.normalized();
}

void Guidance::commandSlew(double t_s, const Quaternion& q_target_ib,
                           const Quaternion& q_estimate_ib) {
  const Quaternion start = q_estimate_ib.normalized();
  // Short way: the canonical error rotation has angle in [0, π] (179° and 181° both give ≤ 180°).
  const Vec3 rotation_b = (start.conjugate() * q_target_ib.normalized()).toRotationVector();
  const double angle = rotation_b.norm();
  if (angle < kMinSlewAngle) {
    commandHold(q_target_ib);
    return;
  }
  mode_ = GuidanceMode::kSlew;
  slew_start_s_ = t_s;
  slew_start_ib_ = start;
  slew_axis_b_ = rotation_b / angle;
  hold_target_ib_ = start * Quaternion::fromRotationVector(rotation_b);
  const double u_max = capability_ ? capability_(slew_axis_b_) : params_.max_torque;
  // α_max = u_max / (êᵀ J ê): for an eigenaxis rotation the torque along ê drives J-weighted ê only
  // (the gyroscopic part ω × Jω is what torque_fraction leaves room for).
  slew_accel_limit_ =
      params_.torque_fraction * u_max / slew_axis_b_.dot(params_.inertia_b * slew_axis_b_);
  profile_ =
      RestToRestProfile(angle, params_.max_slew_rate, slew_accel_limit_, params_.ramp_fraction);
}

void Guidance::commandTrackSpin(double t_s, const Vec3& axis_i, double rate_rad_s,
                                const Quaternion& q_start_ib) {
  const Quaternion q0 = q_start_ib.normalized();
  const Vec3 axis = axis_i.normalized();
  commandTrack(
      [q0, axis, rate_rad_s, t_s](double t) { return spinAttitude(q0, axis, rate_rad_s, t_s, t); },
      std::abs(rate_rad_s));
}

void Guidance::commandTrackNadir(const CircularOrbit& orbit) {
  orbit.validate();
  commandTrack([orbit](double t) { return nadirAttitude(orbit, t); }, orbit.meanMotion());
}

void Guidance::commandTrack(AttitudeFunction q_of_t, double rate_scale_rad_s) {
  mode_ = GuidanceMode::kTrack;
  track_function_ = std::move(q_of_t);
  track_step_s_ = params_.max_derivative_step_s;
  if (rate_scale_rad_s > 0.0) {
    track_step_s_ = std::clamp(kStepPerRadian / rate_scale_rad_s, kMinDerivativeStep,
                               params_.max_derivative_step_s);
  }
}

AttitudeReference Guidance::update(double t_s, const AttitudeEstimate& estimate) {
  AttitudeReference ref;
  ref.mode = mode_;
  ref.q_ib = estimate.q_ib;
  switch (mode_) {
    case GuidanceMode::kIdle:
      break;
    case GuidanceMode::kDetumble: {
      if (estimate.omega_b.norm() < params_.detumble_rate_threshold) {
        if (!detumble_below_) {
          detumble_below_ = true;
          detumble_below_since_s_ = t_s;
        }
      } else {
        detumble_below_ = false;
      }
      ref.complete = detumble_below_ && (t_s - detumble_below_since_s_ >= params_.detumble_dwell_s);
      if (ref.complete && params_.hold_after_detumble) {
        commandHold(estimate.q_ib);
        ref.mode = mode_;
        ref.attitude_controlled = true;
        ref.q_ib = hold_target_ib_;
      }
      break;
    }
    case GuidanceMode::kHold:
      ref.attitude_controlled = true;
      ref.q_ib = hold_target_ib_;
      break;
    case GuidanceMode::kSlew: {
      ref.attitude_controlled = true;
      const double elapsed = t_s - slew_start_s_;
      const RestToRestProfile::Sample s = profile_.at(elapsed);
      // q_ref = q0 ⊗ exp(ê θ(t)); ê is fixed in the body, so ω_ref = ê θ̇ and α_ref = ê θ̈ exactly.
      ref.q_ib = slew_start_ib_ * Quaternion::fromRotationVector(slew_axis_b_ * s.angle_rad);
      ref.omega_b = slew_axis_b_ * s.rate_rad_s;
      ref.alpha_b = slew_axis_b_ * s.accel_rad_s2;
      ref.complete = elapsed >= profile_.duration_s();
      if (ref.complete) ref.q_ib = hold_target_ib_;
      break;
    }
    case GuidanceMode::kTrack: {
      ref.attitude_controlled = true;
      const ReferenceState r = referenceFromAttitudeFunction(track_function_, t_s, track_step_s_);
      ref.q_ib = r.q_ib;
      ref.omega_b = r.omega_b;
      ref.alpha_b = r.alpha_b;
      break;
    }
  }
  if (ref.attitude_controlled) {
    ref.att_error_rad = angleBetween(ref.q_ib, estimate.q_ib);
    // ω_ref into the body frame: R_br = R(δq)ᵀ with δq = q_ref* ⊗ q.
    const Mat3 r_rb = (ref.q_ib.conjugate() * estimate.q_ib).toRotationMatrix();
    ref.rate_error_rad_s = (estimate.omega_b - r_rb.transpose() * ref.omega_b).norm();
  } else {
    ref.rate_error_rad_s = estimate.omega_b.norm();
  }
  return ref;
}

}  // namespace attsim
