#include "controller/control_law.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace attsim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// Scale v so that no |v_i| exceeds limit_i, keeping its direction; returns the scale used.
double scaleToLimits(Vec3& v, const Vec3& limit) {
  double scale = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(v[i]) > limit[i]) scale = std::min(scale, limit[i] / std::abs(v[i]));
  }
  v *= scale;
  return scale;
}

// Picks the sign of a quaternion nearest the previous one, so that the controller sees a continuous
// path: q and -q are one attitude (eq 7), and a representation flip (e.g. a canonical q4 >= 0 in a
// message) must not be taken for motion through 180°, or the hysteresis would be defeated.
Quaternion lift(const Quaternion& q, bool have_previous, const Vec4& previous) {
  if (have_previous && q.coeffs().dot(previous) < 0.0) return -q;
  return q;
}
}  // namespace

void ControlLawParams::validate() const {
  require(inertia_b.allFinite() && inertia_b.isApprox(inertia_b.transpose(), 1e-12),
          "ControlLawParams.inertia_b must be symmetric");
  require(natural_frequency > 0.0, "ControlLawParams.natural_frequency must be > 0");
  require(damping > 0.0, "ControlLawParams.damping must be > 0");
  require(integral_ratio >= 0.0 && integral_ratio < 2.0 * damping,
          "ControlLawParams.integral_ratio must be in [0, 2 damping) (Routh)");
  require(integral_enable_angle_rad >= 0.0,
          "ControlLawParams.integral_enable_angle_rad must be >= 0");
  require(integral_torque_limit >= 0.0, "ControlLawParams.integral_torque_limit must be >= 0");
  require((max_torque_b.array() > 0.0).all(), "ControlLawParams.max_torque_b must be > 0");
  require(max_rate > 0.0, "ControlLawParams.max_rate must be > 0");
  require(sign_hysteresis >= 0.0 && sign_hysteresis < 1.0,
          "ControlLawParams.sign_hysteresis must be in [0, 1)");
}

QuaternionFeedbackControl::QuaternionFeedbackControl(const ControlLawParams& params)
    : params_(params) {
  params_.validate();
  const double wn = params_.natural_frequency;
  k_p_ = 2.0 * wn * wn * params_.inertia_b;
  k_d_ = 2.0 * params_.damping * wn * params_.inertia_b;
  k_i_ = params_.integral_ratio * wn * wn * wn * params_.inertia_b;
  k_i_inverse_ = params_.integral_ratio > 0.0 ? Mat3(k_i_.inverse()) : Mat3(Mat3::Zero());
}

void QuaternionFeedbackControl::reset() {
  integral_b_.setZero();
  sign_ = 0.0;
  have_previous_ = false;
}

ControlOutput QuaternionFeedbackControl::compute(const AttitudeReference& reference,
                                                 const Quaternion& q_ib_in, const Vec3& omega_b,
                                                 const Vec3& h_wheels_b, double dt_s) {
  ControlOutput out;
  if (reference.mode == GuidanceMode::kIdle) {
    reset();
    return out;
  }
  const Mat3& j = params_.inertia_b;
  const Vec3 gyroscopic_b = omega_b.cross(j * omega_b + h_wheels_b);  // ω × (Jω + h_w)
  Vec3 u = Vec3::Zero();
  if (!reference.attitude_controlled) {
    // Detumble: rate damping on the gyro alone, ω_ref = 0.
    integral_b_.setZero();
    out.rate_error_b = omega_b;
    u = gyroscopic_b - k_d_ * omega_b;
  } else {
    const Quaternion q_ib = lift(q_ib_in.normalized(), have_previous_, previous_q_);
    const Quaternion q_ref = lift(reference.q_ib.normalized(), have_previous_, previous_q_ref_);
    previous_q_ = q_ib.coeffs();
    previous_q_ref_ = q_ref.coeffs();
    have_previous_ = true;

    const Quaternion dq = q_ref.conjugate() * q_ib;  // q = q_ref ⊗ δq: body-frame error
    // Short-way sign with hysteresis: keep s until δq4 is past the threshold on the other side.
    if (sign_ == 0.0) {
      sign_ = dq.scalar() >= 0.0 ? 1.0 : -1.0;
    } else if (sign_ * dq.scalar() < -params_.sign_hysteresis) {
      sign_ = -sign_;
    }
    const Vec3 e_rho = sign_ * dq.vec();
    const Mat3 r_br = dq.toRotationMatrix().transpose();  // reference frame -> body
    const Vec3 omega_ref_b = r_br * reference.omega_b;
    const Vec3 alpha_ref_b = r_br * reference.alpha_b;
    const Vec3 omega_e = omega_b - omega_ref_b;
    out.rate_error_b = omega_e;
    out.attitude_error_b = 2.0 * e_rho;

    // ω_cmd = -K_d⁻¹ K_p s δρ = -(ω_n/ζ) s δρ, its norm limited (keeps the eigenaxis direction).
    Vec3 omega_cmd = -(params_.natural_frequency / params_.damping) * e_rho;
    if (omega_cmd.norm() > params_.max_rate) {
      omega_cmd *= params_.max_rate / omega_cmd.norm();
      out.rate_limited = true;
    }
    const Vec3 feedforward_b = j * (alpha_ref_b - omega_b.cross(omega_ref_b));
    const Vec3 base = gyroscopic_b + feedforward_b - k_d_ * (omega_e - omega_cmd);

    // Integral with anti-windup: integrate only near the target and only if the result is not
    // saturated (conditional integration), and clamp the integral torque per axis.
    Vec3 integral_candidate = integral_b_;
    if (params_.integral_ratio > 0.0 &&
        out.attitude_error_b.norm() < params_.integral_enable_angle_rad) {
      integral_candidate += out.attitude_error_b * dt_s;
      Vec3 integral_torque = -k_i_ * integral_candidate;
      for (int i = 0; i < 3; ++i) {
        integral_torque[i] = std::clamp(integral_torque[i], -params_.integral_torque_limit,
                                        params_.integral_torque_limit);
      }
      integral_candidate = -k_i_inverse_ * integral_torque;
      Vec3 trial = base + integral_torque;
      if (scaleToLimits(trial, params_.max_torque_b) < 1.0) integral_candidate = integral_b_;
    }
    integral_b_ = integral_candidate;
    out.integral_torque_b = -k_i_ * integral_b_;
    u = base + out.integral_torque_b;
  }
  out.short_way_sign = sign_ == 0.0 ? 1.0 : sign_;
  out.unlimited_torque_b = u;
  out.torque_limited = scaleToLimits(u, params_.max_torque_b) < 1.0;
  out.torque_b = u;
  return out;
}

}  // namespace attsim
