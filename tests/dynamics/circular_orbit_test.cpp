// Circular orbit geometry and the gravity-gradient torque, checked against Kepler and against the
// torque formula computed independently here, and gravity-gradient libration stability.
#include "dynamics/circular_orbit.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/random.hpp"
#include "dynamics/rigid_body_model.hpp"

namespace attsim::dynamics {
namespace {

OrbitParams sunSynchronousLike() {
  OrbitParams o;
  o.altitude = 500e3;
  o.inclination_rad = 97.4 * M_PI / 180.0;
  o.raan_rad = 0.6;
  o.phase_rad = 0.25;
  return o;
}

TEST(CircularOrbit, RadiusIsConstantAndPeriodIsKeplers) {
  const OrbitParams params = sunSynchronousLike();
  const CircularOrbit orbit(params);
  const double r = kEarthRadius + params.altitude;
  const double period = 2.0 * M_PI * std::sqrt(r * r * r / kEarthMu);
  // Positions are ~7e6 m built from cos/sin of arguments up to ~10 rad: a few ulp of 7e6 m.
  constexpr double kPositionRounding = 1e-8;  // [m] relative 1.5e-15
  EXPECT_DOUBLE_EQ(orbit.radius(), r);
  EXPECT_NEAR(orbit.period(), period, 1e-9);
  const Vec3 start = orbit.position_i(0.0);
  for (int sample = 0; sample < 120; ++sample) {  // two orbits, every 97.3 s
    const double t = 97.3 * sample;
    EXPECT_NEAR(orbit.position_i(t).norm(), r, kPositionRounding);
    EXPECT_NEAR(orbit.velocity_i(t).norm(), std::sqrt(kEarthMu / r), 1e-9);  // circular speed
    // Swept angle equals n t (mod 2π): cos of the angle between r(0) and r(t).
    EXPECT_NEAR(orbit.position_i(t).dot(start) / (r * r), std::cos(orbit.meanMotion() * t), 1e-12);
  }
  EXPECT_LT((orbit.position_i(period) - start).norm(), 1e-6);
  EXPECT_LT((orbit.position_i(0.5 * period) + start).norm(), 1e-6);
}

TEST(CircularOrbit, PlaneMatchesInclinationAndNodeAndVelocityIsTheDerivative) {
  const OrbitParams params = sunSynchronousLike();
  const CircularOrbit orbit(params);
  EXPECT_NEAR(std::acos(orbit.orbitNormal_i().z()), params.inclination_rad, 1e-12);
  // At u = 0 (t = −phase / n) the spacecraft crosses the equator northbound at the node.
  const double t_node = -params.phase_rad / orbit.meanMotion();
  const Vec3 node = orbit.position_i(t_node) / orbit.radius();
  EXPECT_NEAR(node.z(), 0.0, 1e-12);
  EXPECT_NEAR(std::atan2(node.y(), node.x()), params.raan_rad, 1e-12);
  EXPECT_GT(orbit.velocity_i(t_node).z(), 0.0);
  // Central difference with h = 10 ms: truncation h² r n³ / 6 ≈ 2e-7 m/s, rounding of 7e6 m
  // positions ~1e-9 m / 2h ≈ 5e-8 m/s.
  constexpr double kFiniteDifference = 1e-6;  // [m/s]
  constexpr double h = 0.01;                  // [s]
  for (double t : {0.0, 1234.5, 5000.0}) {
    const Vec3 fd = (orbit.position_i(t + h) - orbit.position_i(t - h)) / (2.0 * h);
    EXPECT_LT((fd - orbit.velocity_i(t)).norm(), kFiniteDifference);
  }
  EXPECT_LT(std::abs(orbit.position_i(100.0).dot(orbit.orbitNormal_i())), 1e-6);
}

TEST(CircularOrbit, NadirAheadByAngleAdditionMatchesTheDirectEvaluationToRounding) {
  // The truth model evaluates the nadir at t + h/2 and t + h by angle addition from u(t); it must
  // agree with the direct −r_i/r at those times to rounding, at any time of a long run (the
  // error of each call is its own: nothing accumulates).
  const CircularOrbit orbit(sunSynchronousLike());
  // A few ulp of the products (~1e-16 each), plus what rounding u = phase + n t and t + offset
  // costs either way: a few ulp of u (u < 20 rad here) — ~1e-14 in all.
  constexpr double kAngleAdditionRounding = 1e-14;
  const double h = 0.001;  // [s] the default step
  const double offsets[2] = {0.5 * h, h};
  Random rng(5, "test.nadir_ahead");
  for (int trial = 0; trial < 2000; ++trial) {
    const double t = rng.uniform(0.0, 1e4);  // [s] ~3 hours: a long run
    double c = 0.0, s = 0.0;
    orbit.argumentOfLatitude(t, &c, &s);
    // position_i is positionFromAngle_i of the same cos/sin: identical.
    EXPECT_EQ(orbit.positionFromAngle_i(c, s), orbit.position_i(t));
    for (double offset : offsets) {
      const double delta = orbit.meanMotion() * offset;
      const Vec3 ahead = orbit.nadirAhead_i(c, s, std::cos(delta), std::sin(delta));
      const Vec3 direct = -orbit.position_i(t + offset) / orbit.radius();
      EXPECT_LT((ahead - direct).norm(), kAngleAdditionRounding) << "t = " << t;
      EXPECT_NEAR(ahead.norm(), 1.0, kAngleAdditionRounding);
    }
  }
}

TEST(GravityGradient, ModelTorqueEqualsThreeMuOverRCubedNCrossJN) {
  Params p;  // DESIGN.md default body (products of inertia), gravity gradient only
  p.orbit = sunSynchronousLike();
  p.disturbances = DisturbanceParams{};
  p.disturbances.gravity_gradient = true;
  RigidBodyModel model(p);
  const CircularOrbit orbit(p.orbit);
  Random rng(11, "test.gravity_gradient");
  double largest = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const Quaternion q_ib = Quaternion::fromAxisAngle(
        Vec3(rng.normal(), rng.normal(), rng.normal()), rng.uniform(0.0, M_PI));
    State s = model.state();
    s.q_ib = q_ib;
    s.step_count = trial * 123'457;  // different orbit positions
    model.setState(s);
    const double t = model.time();
    // Independently: nadir into body axes with the Hamilton sandwich q* ⊗ v ⊗ q (seed eq 4
    // inverted), not the rotation matrix the model uses.
    const Vec3 r_i = orbit.position_i(t);
    const double r = r_i.norm();
    const Vec3 nadir_b = q_ib.conjugate().rotate(-r_i / r);
    const Vec3 expected = 3.0 * kEarthMu / (r * r * r) * nadir_b.cross(p.inertia_b * nadir_b);
    const Vec3 got = model.truth().torque_disturbance_b;
    largest = std::max(largest, expected.norm());
    // Relative rounding of a product of a few rotations and an inertia multiply.
    EXPECT_LT((got - expected).norm(), 1e-13 * 3.0 * kEarthMu / (r * r * r) * 14.0) << trial;
    EXPECT_LT((model.truth().position_i - r_i).norm(), 1e-9);
  }
  EXPECT_GT(largest, 1e-6);  // the attitudes were not all torque-free ones
  // Nadir along a principal axis: no torque.
  const Mat3 principal = Vec3(5.0, 6.0, 7.0).asDiagonal();
  const Vec3 r_i(7e6, 0.0, 0.0);
  EXPECT_LT(gravityGradientTorque_b(kEarthMu, r_i, Quaternion::identity(), principal).norm(),
            1e-20);
}

// LVLH frame: z to nadir, y along the negative orbit normal, x = y × z (along the velocity).
Quaternion lvlhAttitude(const CircularOrbit& orbit, double t) {
  const Vec3 z = -orbit.position_i(t).normalized();
  const Vec3 y = -orbit.orbitNormal_i();
  Mat3 r_il;
  r_il.col(0) = y.cross(z);
  r_il.col(1) = y;
  r_il.col(2) = z;
  return Quaternion::fromRotationMatrix(r_il);
}

// Largest angle between body and LVLH over `orbits` orbits, from a small libration at t = 0.
double maxLibration(const Mat3& inertia_b, double orbits, bool gravity_gradient) {
  Params p;
  p.step = 0.05;  // libration periods are ~1e3 s: 50 ms is RK4-exact for this purpose
  p.inertia_b = inertia_b;
  p.orbit.altitude = 500e3;
  p.orbit.inclination_rad = 0.9;
  p.disturbances = DisturbanceParams{};
  p.disturbances.gravity_gradient = gravity_gradient;
  RigidBodyModel model(p);
  const CircularOrbit& orbit = model.orbit();
  const Vec3 libration(0.01, -0.01, 0.01);  // [rad] body offset from LVLH
  const Quaternion q_lb = Quaternion::fromRotationVector(libration);
  const Quaternion q_ib = lvlhAttitude(orbit, 0.0) * q_lb;
  // The LVLH frame turns at n about the orbit normal; give the body that rate plus an error
  // (3e-5 rad/s in pitch: without a restoring torque the pitch angle drifts ~0.5 rad in 3 orbits).
  const Vec3 omega_b =
      q_ib.conjugate().rotate(orbit.meanMotion() * orbit.orbitNormal_i()) + Vec3(1e-5, 3e-5, -1e-5);
  model.setInitialConditions(q_ib, omega_b);
  const auto steps = static_cast<std::int64_t>(orbits * orbit.period() / p.step);
  double worst = 0.0;
  for (std::int64_t i = 0; i < steps; i += 200) {
    model.advance(200);
    worst = std::max(worst, angleBetween(model.truth().q_ib, lvlhAttitude(orbit, model.time())));
  }
  return worst;
}

TEST(GravityGradient, LagrangeStableAttitudeStaysBoundedOverSeveralOrbits) {
  // I_y (orbit normal) > I_x (along track) > I_z (nadir): the Lagrange region, stable in pitch,
  // roll and yaw (Wie, gravity-gradient stabilisation). Initial offset 0.017 rad, pitch rate
  // error 3e-5 rad/s: linear pitch libration at ω_p = n √(3 (I_x − I_z)/I_y) = 0.8 n has an
  // amplitude of 3e-5 / (0.8 n) ≈ 0.034 rad on top of the offset.
  const Mat3 lagrange = Vec3(12.0, 14.0, 9.0).asDiagonal();
  const double stable = maxLibration(lagrange, 3.0, true);
  // The same body and initial state with no gravity gradient drifts away (control case).
  const double torque_free = maxLibration(lagrange, 3.0, false);
  // Nadir axis with the LARGER moment than the along-track axis: pitch is unstable,
  // θ̈ = 3 n² (I_z − I_x)/I_y θ, growing ~e^{n t} — by 3 orbits the body has tumbled away.
  const double unstable = maxLibration(Vec3(9.0, 14.0, 12.0).asDiagonal(), 3.0, true);
  std::printf(
      "gravity gradient, 3 orbits: max libration stable %.4f rad, torque-free %.3f rad, "
      "unstable %.3f rad\n",
      stable, torque_free, unstable);
  constexpr double kBoundedLibration = 0.08;  // [rad] ~1.5x the linear-theory bound 0.051
  EXPECT_LT(stable, kBoundedLibration);
  EXPECT_GT(torque_free, 0.3);
  EXPECT_GT(unstable, 0.5);
}

// OrbitAngleSteps carries cos/sin u by angle addition between true sincos anchors: over a whole
// orbit its error stays within its documented bound, anchor_steps × 3 × 2⁻⁵³ (each addition: the
// rounding of cos n h, ~1 ulp, plus the products' rounding), and it grows with the anchor spacing
// as the bound says (the control case, 100× the spacing over the first 10^6 steps).
TEST(CircularOrbit, OrbitAngleStepsStayWithinTheirBoundOfSincos) {
  const CircularOrbit orbit(sunSynchronousLike());
  constexpr std::int64_t kStepUs = 1000;
  const auto worstError = [&](std::int64_t anchor_steps, std::int64_t steps) {
    OrbitAngleSteps angle(orbit, kStepUs, anchor_steps);
    double worst = 0.0;
    for (std::int64_t k = 0; k <= steps; ++k, angle.next()) {
      double c = 0.0, s = 0.0;
      orbit.argumentOfLatitude(static_cast<double>(k * kStepUs) * 1e-6, &c, &s);
      worst = std::max({worst, std::abs(angle.cosU() - c), std::abs(angle.sinU() - s)});
    }
    return worst;
  };
  const auto orbit_steps = static_cast<std::int64_t>(orbit.period() / (kStepUs * 1e-6)) + 1;
  const double worst_100 = worstError(kOrbitAnchorSteps, orbit_steps);
  const double worst_10000 = worstError(100 * kOrbitAnchorSteps, 1'000'000);
  std::printf("orbit angle by addition: worst |Δcos|, |Δsin| %.2e (anchor %lld steps, 1 orbit), "
              "%.2e (anchor %lld steps)\n",
              worst_100, static_cast<long long>(kOrbitAnchorSteps), worst_10000,
              static_cast<long long>(100 * kOrbitAnchorSteps));
  const double ulp = std::ldexp(1.0, -53);
  EXPECT_LE(worst_100, static_cast<double>(kOrbitAnchorSteps) * 3.0 * ulp);
  EXPECT_LE(worst_10000, static_cast<double>(100 * kOrbitAnchorSteps) * 3.0 * ulp);
  EXPECT_GT(worst_10000, worst_100);  // the error is the additions' (an anchor resets it)
}

// The value at a step is a pure function of the step: seek() lands on the same bits as stepping.
TEST(CircularOrbit, OrbitAngleStepsSeekGivesTheSameBitsAsStepping) {
  const CircularOrbit orbit(sunSynchronousLike());
  OrbitAngleSteps walked(orbit, 1000, kOrbitAnchorSteps);
  OrbitAngleSteps sought(orbit, 1000, kOrbitAnchorSteps);
  for (std::int64_t k = 0; k <= 25'037; ++k, walked.next()) {
    if (k % 997 == 0 || k % kOrbitAnchorSteps == kOrbitAnchorSteps - 1) {
      sought.seek(k);
      ASSERT_EQ(sought.step(), k);
      const double a[2] = {sought.cosU(), sought.sinU()}, b[2] = {walked.cosU(), walked.sinU()};
      ASSERT_EQ(std::memcmp(a, b, sizeof a), 0) << "step " << k;
    }
  }
}

}  // namespace
}  // namespace attsim::dynamics
