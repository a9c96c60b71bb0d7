// Control-law tests in closed loop with a rigid body integrated here (RK4 on Euler's equations and
// q̇ = ½ q ⊗ [ω; 0]), the controller running at 20 Hz with a zero-order hold.
#include "controller/control_law.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "controller/guidance.hpp"
#include "core/random.hpp"

namespace attsim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kControlDt = 0.05;  // [s] 20 Hz (DESIGN.md §4)
constexpr int kSubsteps = 5;         // RK4 steps per control period (10 ms)

Mat3 scenarioInertia() {
  Mat3 j;
  j << 12, 0.3, -0.2, 0.3, 14, 0.1, -0.2, 0.1, 9;
  return j;
}

struct RigidBody {
  Mat3 inertia_b;
  Quaternion q_ib;
  Vec3 omega_b = Vec3::Zero();

  // J ω̇ = τ - ω × Jω, q̇ = ½ q ⊗ [ω; 0] (DESIGN.md §2), classic RK4 with the torque held.
  void step(const Vec3& torque_b, double dt) {
    const Mat3 j_inv = inertia_b.inverse();
    auto omega_dot = [&](const Vec3& w) {
      return Vec3(j_inv * (torque_b - w.cross(inertia_b * w)));
    };
    auto q_dot = [](const Quaternion& q, const Vec3& w) { return quatRateFromBodyRate(q, w); };
    const Vec3 k1w = omega_dot(omega_b);
    const Quaternion k1q = q_dot(q_ib, omega_b);
    const Vec3 w2 = omega_b + 0.5 * dt * k1w;
    const Quaternion q2 = q_ib + k1q * (0.5 * dt);
    const Vec3 k2w = omega_dot(w2);
    const Quaternion k2q = q_dot(q2, w2);
    const Vec3 w3 = omega_b + 0.5 * dt * k2w;
    const Quaternion q3 = q_ib + k2q * (0.5 * dt);
    const Vec3 k3w = omega_dot(w3);
    const Quaternion k3q = q_dot(q3, w3);
    const Vec3 w4 = omega_b + dt * k3w;
    const Quaternion q4 = q_ib + k3q * dt;
    const Vec3 k4w = omega_dot(w4);
    const Quaternion k4q = q_dot(q4, w4);
    omega_b += dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
    q_ib = (q_ib + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0)).normalized();
  }
};

ControlLawParams defaultParams() {
  ControlLawParams p;
  p.inertia_b = scenarioInertia();
  return p;
}

AttitudeReference holdReference(const Quaternion& q) {
  AttitudeReference r;
  r.mode = GuidanceMode::kHold;
  r.attitude_controlled = true;
  r.q_ib = q;
  return r;
}

struct LoopResult {
  double final_error_rad = 0.0;
  double final_rate = 0.0;
  double max_rate = 0.0;
  double max_torque_ratio = 0.0;  // max_i |u_i| / limit_i
  int sign_switches = 0;
};

// Hold loop; disturbance_b added to the body torque; attitude_noise_rad: white noise on the
// attitude the controller sees (truth otherwise).
LoopResult runHold(QuaternionFeedbackControl& control, RigidBody& body, const Quaternion& target,
                   double duration_s, const Vec3& disturbance_b = Vec3::Zero(),
                   double attitude_noise_rad = 0.0, std::uint64_t seed = 1) {
  Random rng(seed, "control-noise");
  LoopResult r;
  double previous_sign = 0.0;
  const AttitudeReference ref = holdReference(target);
  for (int k = 0; k < std::lround(duration_s / kControlDt); ++k) {
    Quaternion q_seen = body.q_ib;
    if (attitude_noise_rad > 0.0) {
      q_seen = q_seen *
               errorQuaternion(attitude_noise_rad * Vec3(rng.normal(), rng.normal(), rng.normal()));
    }
    const ControlOutput out =
        control.compute(ref, q_seen.canonical(), body.omega_b, Vec3::Zero(), kControlDt);
    if (previous_sign != 0.0 && out.short_way_sign != previous_sign) ++r.sign_switches;
    previous_sign = out.short_way_sign;
    r.max_torque_ratio =
        std::max(r.max_torque_ratio,
                 out.torque_b.cwiseAbs().cwiseQuotient(control.params().max_torque_b).maxCoeff());
    for (int s = 0; s < kSubsteps; ++s)
      body.step(out.torque_b + disturbance_b, kControlDt / kSubsteps);
    r.max_rate = std::max(r.max_rate, body.omega_b.norm());
  }
  r.final_error_rad = angleBetween(body.q_ib, target);
  r.final_rate = body.omega_b.norm();
  return r;
}

TEST(QuaternionFeedbackControl, HoldConvergesFromLargeErrorWithinTorqueAndRateLimits) {
  constexpr double kFinalError = 1e-6;  // [rad] exponential convergence, ~150 s of settling
  constexpr double kRateOvershoot =
      1.1;  // the rate limit is a command; the body may overshoot it a little
  QuaternionFeedbackControl control(defaultParams());
  RigidBody body{scenarioInertia(), Quaternion::fromAxisAngle(Vec3(1, -2, 0.5), 120 * kDeg),
                 Vec3(0.01, -0.02, 0.005)};
  const Quaternion target = Quaternion::identity();
  const LoopResult r = runHold(control, body, target, 400.0);
  std::printf("hold from 120°: final error %.3g rad, max rate %.4f rad/s, max torque/limit %.3f\n",
              r.final_error_rad, r.max_rate, r.max_torque_ratio);
  EXPECT_LT(r.final_error_rad, kFinalError);
  EXPECT_LT(r.final_rate, kFinalError);
  EXPECT_LE(r.max_torque_ratio, 1.0 + 1e-12);
  EXPECT_LE(r.max_rate,
            kRateOvershoot * std::max(control.params().max_rate, Vec3(0.01, -0.02, 0.005).norm()));
}

TEST(QuaternionFeedbackControl, SmallErrorDecaysAtTheDesignedNaturalFrequency) {
  // Small angles: δθ̈ + 2ζω_n δθ̇ + ω_n² δθ = 0 (integral off). Compare with the analytic response
  // from rest; the 20 Hz zero-order hold delays the loop by ~dt/2, worth a few % at ω_n = 0.5.
  constexpr double kRelativeTolerance = 0.05;
  ControlLawParams p = defaultParams();
  p.integral_ratio = 0.0;
  QuaternionFeedbackControl control(p);
  const double theta0 = 1e-3;
  RigidBody body{scenarioInertia(), Quaternion::fromAxisAngle(Vec3::UnitZ(), theta0)};
  const double wn = p.natural_frequency, zeta = p.damping, wd = wn * std::sqrt(1 - zeta * zeta);
  const AttitudeReference ref = holdReference(Quaternion::identity());
  for (int k = 1; k <= std::lround(6.0 / kControlDt); ++k) {
    const ControlOutput out =
        control.compute(ref, body.q_ib, body.omega_b, Vec3::Zero(), kControlDt);
    for (int s = 0; s < kSubsteps; ++s) body.step(out.torque_b, kControlDt / kSubsteps);
  }
  const double t = 6.0;
  const double expected =
      theta0 * std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
  const double actual = 2.0 * body.q_ib.vec().z();
  std::printf("step response at 6 s: %.4g rad, analytic %.4g rad\n", actual, expected);
  EXPECT_NEAR(actual, expected, kRelativeTolerance * theta0);
}

TEST(QuaternionFeedbackControl, IntegralTermRemovesConstantDisturbance) {
  const Vec3 disturbance_b(2e-3, -1e-3, 5e-4);  // [N m], well inside the integral clamp (0.02)
  constexpr double kWithIntegral = 1e-6;        // [rad]
  constexpr double kProportionalMatch = 0.02;   // steady error of P-D alone vs 2|K_p⁻¹ d|
  ControlLawParams p = defaultParams();
  {
    QuaternionFeedbackControl control(p);
    RigidBody body{scenarioInertia(), Quaternion::identity()};
    const LoopResult r = runHold(control, body, Quaternion::identity(), 400.0, disturbance_b);
    std::printf("constant disturbance, with integral: final error %.3g rad\n", r.final_error_rad);
    EXPECT_LT(r.final_error_rad, kWithIntegral);
  }
  p.integral_ratio = 0.0;
  QuaternionFeedbackControl control(p);
  RigidBody body{scenarioInertia(), Quaternion::identity()};
  const LoopResult r = runHold(control, body, Quaternion::identity(), 400.0, disturbance_b);
  // K_p δρ = d in steady state, δθ = 2 δρ.
  const Mat3 k_p = 2.0 * p.natural_frequency * p.natural_frequency * p.inertia_b;
  const double expected = 2.0 * (k_p.inverse() * disturbance_b).norm();
  std::printf("constant disturbance, no integral: %.4g rad (analytic %.4g rad)\n",
              r.final_error_rad, expected);
  EXPECT_NEAR(r.final_error_rad, expected, kProportionalMatch * expected);
}

TEST(QuaternionFeedbackControl, HysteresisPreventsChatteringNear180Degrees) {
  // Start at rest 179.8° from the target while the attitude the controller sees has 0.3° noise:
  // δq4 ≈ 0.0017 ± 0.003, so a plain sign switch flips at random and the body dithers.
  const double noise = 0.3 * kDeg;
  const Quaternion start = Quaternion::fromAxisAngle(Vec3(0.3, 1, -0.2), 179.8 * kDeg);
  ControlLawParams p = defaultParams();
  QuaternionFeedbackControl with(p);
  RigidBody body_with{scenarioInertia(), start};
  const LoopResult r_with =
      runHold(with, body_with, Quaternion::identity(), 30.0, Vec3::Zero(), noise);
  p.sign_hysteresis = 0.0;
  QuaternionFeedbackControl without(p);
  RigidBody body_without{scenarioInertia(), start};
  const LoopResult r_without =
      runHold(without, body_without, Quaternion::identity(), 30.0, Vec3::Zero(), noise);
  std::printf(
      "near 180°: sign switches with hysteresis %d (error after 30 s %.1f°), without %d (%.1f°)\n",
      r_with.sign_switches, r_with.final_error_rad / kDeg, r_without.sign_switches,
      r_without.final_error_rad / kDeg);
  EXPECT_EQ(r_with.sign_switches, 0);
  EXPECT_LT(r_with.final_error_rad, 170 * kDeg);  // committed to one direction and moving
  EXPECT_GT(r_without.sign_switches, 10);
}

TEST(QuaternionFeedbackControl, RepresentationFlipOfTheEstimateDoesNotReverseTorque) {
  QuaternionFeedbackControl control(defaultParams());
  const Quaternion q = Quaternion::fromAxisAngle(Vec3(0, 0, 1), 170 * kDeg);
  const AttitudeReference ref = holdReference(Quaternion::identity());
  const ControlOutput a = control.compute(ref, q, Vec3::Zero(), Vec3::Zero(), kControlDt);
  const ControlOutput b = control.compute(ref, -q, Vec3::Zero(), Vec3::Zero(), kControlDt);
  EXPECT_LT((a.torque_b - b.torque_b).norm(), 1e-15);
}

TEST(QuaternionFeedbackControl, SlewIsTrackedWithFeedforward) {
  // Guidance slew of 90° with the profile using 80 % of the torque; the loop follows q_ref closely.
  constexpr double kTrackingError = 2e-3;  // [rad] during the slew
  constexpr double kFinalError = 1e-5;     // [rad] 60 s after the end
  GuidanceParams gp;
  gp.inertia_b = scenarioInertia();
  gp.max_torque = 0.1;
  Guidance guidance(gp);
  QuaternionFeedbackControl control(defaultParams());
  RigidBody body{scenarioInertia(), Quaternion::fromAxisAngle(Vec3(1, 0, 0), 0.2)};
  const Quaternion target = body.q_ib * Quaternion::fromAxisAngle(Vec3(0.2, 0.4, 1), 90 * kDeg);
  AttitudeEstimate est;
  est.q_ib = body.q_ib;
  guidance.commandSlew(0.0, target, est.q_ib);
  const double end = guidance.slewProfile().duration_s();
  double worst = 0.0;
  for (int k = 0; k < std::lround((end + 60.0) / kControlDt); ++k) {
    const double t = k * kControlDt;
    est.q_ib = body.q_ib;
    est.omega_b = body.omega_b;
    const AttitudeReference ref = guidance.update(t, est);
    if (t < end) worst = std::max(worst, ref.att_error_rad);
    const ControlOutput out =
        control.compute(ref, body.q_ib, body.omega_b, Vec3::Zero(), kControlDt);
    for (int s = 0; s < kSubsteps; ++s) body.step(out.torque_b, kControlDt / kSubsteps);
  }
  std::printf("90° slew in %.1f s: worst tracking error %.3g rad, final %.3g rad\n", end, worst,
              angleBetween(body.q_ib, target));
  EXPECT_LT(worst, kTrackingError);
  EXPECT_LT(angleBetween(body.q_ib, target), kFinalError);
}

TEST(QuaternionFeedbackControl, DetumbleDampsRate) {
  QuaternionFeedbackControl control(defaultParams());
  RigidBody body{scenarioInertia(), Quaternion::identity(), Vec3(0.05, -0.04, 0.03)};
  AttitudeReference ref;
  ref.mode = GuidanceMode::kDetumble;
  for (int k = 0; k < std::lround(120.0 / kControlDt); ++k) {
    const ControlOutput out =
        control.compute(ref, body.q_ib, body.omega_b, Vec3::Zero(), kControlDt);
    for (int s = 0; s < kSubsteps; ++s) body.step(out.torque_b, kControlDt / kSubsteps);
  }
  EXPECT_LT(body.omega_b.norm(), 1e-6);
}

}  // namespace
}  // namespace attsim
