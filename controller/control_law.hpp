// Quaternion feedback control (Wie, Weiss & Arapostathis 1989, JGCD 12(3); rate-limited form of
// Wie & Lu 1995), derived for the body-frame error of this project: q = q_ref ⊗ δq, δq = [δρ; δq4],
// whose kinematics are δq̇ = ½ δq ⊗ [ω_e; 0] with ω_e = ω - R(δq)ᵀ ω_ref.
//
// With Euler's equation J ω̇ = u - ω × (Jω + h_w) and d/dt(R(δq)ᵀ ω_ref) = R(δq)ᵀ α_ref - ω_e ×
// R(δq)ᵀ ω_ref,
//   u = ω × (Jω + h_w) + J(α_ref_b - ω × ω_ref_b) - K_d (ω_e - ω_cmd) - K_i ∫ 2 s δρ dt,
//   ω_cmd = -sat_ω_max( K_d⁻¹ K_p s δρ ),   K_p = 2 ω_n² J,  K_d = 2 ζ ω_n J,  s = sgn(δq4) with
//   hysteresis,
// gives J ω̇_e = -K_d ω_e - K_p s δρ - K_i ∫... inside the rate limit: for small angles (δρ ≈ δθ/2)
// each axis is δθ̈ + 2ζω_n δθ̇ + ω_n² δθ (+ k_i ∫δθ) = 0.
#pragma once

#include "controller/guidance.hpp"
#include "core/quaternion.hpp"

namespace attsim {

struct ControlLawParams {
  Mat3 inertia_b = Mat3::Identity();  // [kg m²] spacecraft inertia (wheels included), body frame
  double natural_frequency = 0.5;     // [rad/s] ω_n of the attitude loop
  double damping = 0.9;               // [-] ζ
  // [-] integral gain k_i = ratio ω_n³ (per axis, times J); Routh stability needs ratio < 2ζ.
  double integral_ratio = 0.25;
  double integral_enable_angle_rad = 0.05;  // [rad] integrate only when the error is below this
  double integral_torque_limit = 0.02;      // [N m] clamp on each axis of the integral torque
  Vec3 max_torque_b =
      Vec3::Constant(0.1);       // [N m] per-axis limit; the vector is scaled, not clipped
  double max_rate = 0.02;        // [rad/s] largest rate the attitude loop commands
  double sign_hysteresis = 0.1;  // [-] δq4 must pass -threshold before s flips
  void validate() const;
};

struct ControlOutput {
  Vec3 torque_b = Vec3::Zero();            // [N m] commanded body torque, after limits
  Vec3 unlimited_torque_b = Vec3::Zero();  // [N m] before the torque limit
  bool torque_limited = false;
  bool rate_limited = false;              // the attitude loop's rate command was saturated
  double short_way_sign = 1.0;            // [-] s
  Vec3 attitude_error_b = Vec3::Zero();   // [rad] 2 s δρ (≈ δθ, body frame)
  Vec3 rate_error_b = Vec3::Zero();       // [rad/s] ω_e
  Vec3 integral_torque_b = Vec3::Zero();  // [N m] -K_i ∫ 2 s δρ dt
};

class QuaternionFeedbackControl {
 public:
  explicit QuaternionFeedbackControl(const ControlLawParams& params);

  // One control step of length dt_s (the integral is advanced by it). q_ib, omega_b: the estimate;
  // h_wheels_b: wheel angular momentum relative to the body [N m s], body frame.
  ControlOutput compute(const AttitudeReference& reference, const Quaternion& q_ib,
                        const Vec3& omega_b, const Vec3& h_wheels_b, double dt_s);
  // Forgets the integral, the short-way sign and the quaternion lift.
  void reset();
  const ControlLawParams& params() const { return params_; }

 private:
  ControlLawParams params_;
  Mat3 k_p_, k_d_, k_i_, k_i_inverse_;
  Vec3 integral_b_ = Vec3::Zero();  // [rad s] ∫ 2 s δρ dt
  double sign_ = 0.0;               // 0 until the first attitude step
  bool have_previous_ = false;
  Vec4 previous_q_ = Vec4::Zero();
  Vec4 previous_q_ref_ = Vec4::Zero();
};

}  // namespace attsim
