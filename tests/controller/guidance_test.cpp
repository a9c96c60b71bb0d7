// Guidance tests: reference kinematics against finite differences of q_ref(t), slew time against
// the bang-coast-bang minimum, the short way, and track references against their analytic rates.
#include "controller/guidance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "controller/wheel_allocation.hpp"
#include "core/random.hpp"

namespace attsim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Mat3 scenarioInertia() {
  Mat3 j;
  j << 12, 0.3, -0.2, 0.3, 14, 0.1, -0.2, 0.1, 9;  // DESIGN.md §5 default, kg m²
  return j;
}

AttitudeEstimate estimateAt(const Quaternion& q, const Vec3& omega_b = Vec3::Zero()) {
  AttitudeEstimate e;
  e.q_ib = q;
  e.omega_b = omega_b;
  e.state = EstimatorState::kTracking;
  return e;
}

// Rate and acceleration from 5-point finite differences of q_ref(t), inverted with the core
// functions (DESIGN.md §2) — an independent check of the analytic ω_ref, α_ref.
ReferenceState finiteDifference(Guidance& g, double t, double h) {
  return referenceFromAttitudeFunction(
      [&g](double tt) { return g.update(tt, estimateAt(Quaternion::identity())).q_ib; }, t, h);
}

TEST(RestToRestProfile, EndsAtRestAtTheAngleWithinRateAndAccelerationLimits) {
  // Rounding of the closed-form segment sums: ~1e-15 relative.
  constexpr double kTolerance = 1e-12;
  for (double angle : {1e-4, 0.05, 0.5, 1.0, 3.1}) {
    const double max_rate = 0.02, max_accel = 0.005;
    const RestToRestProfile p(angle, max_rate, max_accel, 0.1);
    EXPECT_NEAR(p.at(p.duration_s() * (1 - 1e-12)).angle_rad, angle, kTolerance);
    EXPECT_NEAR(p.at(p.duration_s() * (1 - 1e-12)).rate_rad_s, 0.0, kTolerance);
    double previous = 0.0;
    for (int i = 0; i <= 2000; ++i) {
      const auto s = p.at(p.duration_s() * i / 2000.0);
      EXPECT_LE(s.rate_rad_s, max_rate + kTolerance);
      EXPECT_GE(s.rate_rad_s, -kTolerance);  // rest to rest, no reversal
      EXPECT_LE(std::abs(s.accel_rad_s2), max_accel + kTolerance);
      EXPECT_GE(s.angle_rad, previous - kTolerance);
      previous = s.angle_rad;
    }
  }
}

TEST(Guidance, SlewRateAndAccelerationMatchFiniteDifferencesOfAttitude) {
  // h = 1 ms: 5-point truncation where snap jumps at ramp ends is ~ h² × snap ≈ 1e-11, rounding
  // ~1e-16/h² ≈ 1e-10 rad/s² for α and ~1e-13 rad/s for ω.
  constexpr double kStep = 1e-3;
  constexpr double kRateTolerance = 1e-10;  // [rad/s]
  constexpr double kAccelTolerance = 1e-8;  // [rad/s²]
  GuidanceParams p;
  p.inertia_b = scenarioInertia();
  Guidance g(p);
  const Quaternion start = Quaternion::fromAxisAngle(Vec3(0.3, -1, 0.2), 0.7);
  const Quaternion target = start * Quaternion::fromAxisAngle(Vec3(1, 2, -1), 90 * kDeg);
  g.commandSlew(10.0, target, start);
  const double duration = g.slewProfile().duration_s();
  double worst_rate = 0, worst_accel = 0;
  for (int i = 1; i < 400; ++i) {
    const double t = 10.0 + duration * i / 400.0;
    const AttitudeReference ref = g.update(t, estimateAt(start));
    const ReferenceState fd = finiteDifference(g, t, kStep);
    worst_rate = std::max(worst_rate, (fd.omega_b - ref.omega_b).norm());
    worst_accel = std::max(worst_accel, (fd.alpha_b - ref.alpha_b).norm());
  }
  std::printf("slew FD check: worst |Δω| %.3g rad/s, worst |Δα| %.3g rad/s²\n", worst_rate,
              worst_accel);
  EXPECT_LT(worst_rate, kRateTolerance);
  EXPECT_LT(worst_accel, kAccelTolerance);
  const AttitudeReference done = g.update(10.0 + duration + 1.0, estimateAt(target));
  EXPECT_TRUE(done.complete);
  EXPECT_LT(angleBetween(done.q_ib, target), 1e-12);
  EXPECT_EQ(done.omega_b, Vec3::Zero());
}

TEST(Guidance, SlewTimeWithinTwentyPercentOfBangCoastBangMinimum) {
  constexpr double kAllowedOverMinimum = 1.20;  // the task's requirement
  const WheelAllocator wheels{WheelAllocationParams{}};
  GuidanceParams p;
  p.inertia_b = scenarioInertia();
  p.torque_fraction = 1.0;  // compare with the minimum for the full torque along ê
  Guidance g(p);
  g.setTorqueCapability([&wheels](const Vec3& axis) { return wheels.maxTorqueAlong(axis); });
  Random rng(3, "slew-time");
  double worst_ratio = 0.0;
  for (double angle_deg : {0.5, 2.0, 5.0, 10.0, 30.0, 90.0, 179.0}) {
    for (int trial = 0; trial < 5; ++trial) {
      const Quaternion start =
          Quaternion::fromRotationVector(Vec3(rng.normal(), rng.normal(), rng.normal()));
      const Vec3 axis = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
      g.commandSlew(0.0, start * Quaternion::fromAxisAngle(axis, angle_deg * kDeg), start);
      const double alpha = wheels.maxTorqueAlong(axis) / axis.dot(p.inertia_b * axis);
      EXPECT_NEAR(g.slewAccelLimit(), alpha, 1e-12 * alpha);
      const double minimum =
          RestToRestProfile::bangCoastBangTime(angle_deg * kDeg, p.max_slew_rate, alpha);
      const double ratio = g.slewProfile().duration_s() / minimum;
      worst_ratio = std::max(worst_ratio, ratio);
      EXPECT_GE(ratio, 1.0 - 1e-12);  // nothing beats bang-coast-bang
      EXPECT_LE(ratio, kAllowedOverMinimum) << angle_deg << " deg";
    }
  }
  std::printf("slew time / bang-coast-bang minimum: worst %.4f\n", worst_ratio);
}

TEST(Guidance, SlewsOf179And181DegreesBothGoTheShortWay) {
  GuidanceParams p;
  p.inertia_b = scenarioInertia();
  Guidance g(p);
  const Quaternion start = Quaternion::fromAxisAngle(Vec3(1, 1, 1), 0.4);
  g.commandSlew(0.0, start * Quaternion::fromAxisAngle(Vec3::UnitZ(), 179 * kDeg), start);
  EXPECT_NEAR(g.slewProfile().at(1e9).angle_rad, 179 * kDeg, 1e-12);
  EXPECT_NEAR(g.slewAxis_b().z(), 1.0, 1e-12);
  g.commandSlew(0.0, start * Quaternion::fromAxisAngle(Vec3::UnitZ(), 181 * kDeg), start);
  EXPECT_NEAR(g.slewProfile().at(1e9).angle_rad, 179 * kDeg, 1e-12);
  EXPECT_NEAR(g.slewAxis_b().z(), -1.0, 1e-12);  // 181° about +z is 179° about -z
  const double half = g.slewProfile().duration_s() / 2;
  EXPECT_LT(g.update(half, estimateAt(start)).omega_b.z(), 0.0);
}

TEST(Guidance, SpinTrackRatesMatchAnalyticBodyRates) {
  constexpr double kRateTolerance = 1e-12;   // [rad/s] FD with h = 1 s on a 0.01 rad/s spin
  constexpr double kAccelTolerance = 1e-12;  // [rad/s²]
  GuidanceParams p;
  Guidance g(p);
  const Vec3 axis_i = Vec3(0.2, -0.5, 1.0).normalized();
  const double rate = 0.01;
  const Quaternion q0 = Quaternion::fromAxisAngle(Vec3(1, 0, 0), 0.3);
  g.commandTrackSpin(5.0, axis_i, rate, q0);
  for (double t : {5.0, 50.0, 333.3}) {
    const AttitudeReference ref = g.update(t, estimateAt(q0));
    // ω_b = R_ibᵀ axis rate; α_b = 0 (ω_i constant, and ω_b × ω_b = 0).
    const Vec3 expected = ref.q_ib.toRotationMatrix().transpose() * axis_i * rate;
    EXPECT_LT((ref.omega_b - expected).norm(), kRateTolerance) << t;
    EXPECT_LT(ref.alpha_b.norm(), kAccelTolerance) << t;
  }
  EXPECT_LT(angleBetween(g.update(5.0, estimateAt(q0)).q_ib, q0), 1e-12);
}

TEST(Guidance, NadirTrackPointsZDownWithOrbitRateAboutNegativeY) {
  constexpr double kRateTolerance = 1e-12;   // [rad/s] (n ≈ 1.1e-3)
  constexpr double kAccelTolerance = 1e-12;  // [rad/s²]
  CircularOrbit orbit;
  orbit.altitude_m = 500e3;
  orbit.inclination_rad = 97.4 * kDeg;
  orbit.raan_rad = 30 * kDeg;
  orbit.phase_rad = 10 * kDeg;
  const double n = orbit.meanMotion();
  EXPECT_NEAR(2 * kPi / n, 5676.98, 0.5);  // 500 km circular period, ~94.6 min
  GuidanceParams p;
  Guidance g(p);
  g.commandTrackNadir(orbit);
  for (double t : {0.0, 1234.5, 4000.0}) {
    const AttitudeReference ref = g.update(t, estimateAt(Quaternion::identity()));
    const Vec3 z_i = ref.q_ib.rotate(Vec3::UnitZ());
    EXPECT_LT((z_i + orbit.position_i(t).normalized()).norm(), 1e-12);
    EXPECT_LT((ref.omega_b - Vec3(0, -n, 0)).norm(), kRateTolerance) << t;
    EXPECT_LT(ref.alpha_b.norm(), kAccelTolerance) << t;
  }
}

TEST(Guidance, DetumbleCompletesAfterDwellAndHoldsCurrentAttitude) {
  GuidanceParams p;
  p.detumble_rate_threshold = 1e-3;
  p.detumble_dwell_s = 10.0;
  Guidance g(p);
  g.commandDetumble(0.0);
  const Quaternion q = Quaternion::fromAxisAngle(Vec3(0, 1, 0), 1.0);
  EXPECT_FALSE(g.update(1.0, estimateAt(q, Vec3(0.01, 0, 0))).complete);
  EXPECT_FALSE(g.update(2.0, estimateAt(q, Vec3(5e-4, 0, 0))).attitude_controlled);
  EXPECT_FALSE(g.update(11.9, estimateAt(q, Vec3(5e-4, 0, 0))).complete);
  const AttitudeReference done = g.update(12.0, estimateAt(q, Vec3(5e-4, 0, 0)));
  EXPECT_TRUE(done.complete);
  EXPECT_EQ(g.mode(), GuidanceMode::kHold);
  EXPECT_LT(angleBetween(done.q_ib, q), 1e-12);
}

}  // namespace
}  // namespace attsim
