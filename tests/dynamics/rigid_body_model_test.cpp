// Physics tests of the rigid body + reaction wheel model: conservation laws, analytic solutions,
// the kinematics convention case, checkpoints and input rejection.
#include "dynamics/rigid_body_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "core/random.hpp"

namespace attsim::dynamics {
namespace {

// Inertia with products of inertia (the DESIGN.md default spacecraft).
const Mat3 kInertiaWithProducts =
    (Mat3() << 12.0, 0.3, -0.2, 0.3, 14.0, 0.1, -0.2, 0.1, 9.0).finished();

Params torqueFreeParams(const Mat3& inertia_b) {
  Params p;
  p.inertia_b = inertia_b;
  p.disturbances.gravity_gradient = false;
  return p;
}

// Rotational kinetic energy of a rigid body without wheels, computed here from its definition.
double rigidKineticEnergy(const Mat3& inertia_b, const Vec3& omega_b) {
  return 0.5 * omega_b.dot(inertia_b * omega_b);
}

struct Drift {
  double h_vector = 0.0;  // max |h_i(t) − h_i(0)| / |h_i(0)|
  double h_norm = 0.0;    // max ||h_i(t)| − |h_i(0)|| / |h_i(0)|
  double energy = 0.0;    // max |T(t) − T(0)| / T(0)
};

Drift torqueFreeDrift(RigidBodyModel& model, std::int64_t steps, std::int64_t check_every) {
  const Truth start = model.truth();
  const double h0 = start.h_total_i.norm();
  Drift d;
  for (std::int64_t done = 0; done < steps; done += check_every) {
    model.advance(check_every);
    const Truth now = model.truth();
    d.h_vector = std::max(d.h_vector, (now.h_total_i - start.h_total_i).norm() / h0);
    d.h_norm = std::max(d.h_norm, std::abs(now.h_total_i.norm() - h0) / h0);
    d.energy = std::max(d.energy,
                        std::abs(now.kinetic_energy - start.kinetic_energy) / start.kinetic_energy);
  }
  return d;
}

// ---- Conservation, torque-free ----------------------------------------------------------------

// The task's requirement (Basilisk demands the same of its RK4 rigid body).
constexpr double kConservationTolerance = 1e-10;

TEST(RigidBodyModel, TorqueFreeBodyWithProductsOfInertiaConservesMomentumAndEnergyOver1000s) {
  RigidBodyModel model(torqueFreeParams(kInertiaWithProducts));
  model.setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 2, 3), 0.7), Vec3(0.5, -0.4, 0.7));
  // The model's energy and momentum agree with their definitions for a wheel-less body.
  EXPECT_DOUBLE_EQ(model.truth().kinetic_energy,
                   rigidKineticEnergy(kInertiaWithProducts, Vec3(0.5, -0.4, 0.7)));
  EXPECT_LT((model.truth().h_total_i -
             model.state().q_ib.rotate(kInertiaWithProducts * Vec3(0.5, -0.4, 0.7)))
                .norm(),
            1e-14);
  const Drift d = torqueFreeDrift(model, 1'000'000, 1000);  // 1000 s at 1 ms
  std::printf("1000 s, products of inertia: drift |dh_i|/|h| %.3g, |h| %.3g, T %.3g\n", d.h_vector,
              d.h_norm, d.energy);
  EXPECT_LT(d.h_vector, kConservationTolerance);
  EXPECT_LT(d.h_norm, kConservationTolerance);
  EXPECT_LT(d.energy, kConservationTolerance);
  EXPECT_EQ(model.timeUs(), 1'000'000'000);  // integer time: exactly 1000 s, no drift
}

TEST(RigidBodyModel, ReferenceCaseDriftIsAtRoundingLevelAt1msAndTruncationLevelAt10ms) {
  // REFERENCES.md: I = diag(500, 200, 300), ω0 = [0.5, −0.4, 0.7], 100 s: RK4 drift of T and |H|
  // ≈ 1e-14 at 1 ms and ≈ 2e-12 at 10 ms. At 1 ms we allow the rounding random walk of 1e5 steps
  // (~√1e5 × 1e-16 ≈ 3e-14) with margin; at 10 ms the O(dt^4) truncation must stay within 10x of
  // the published figure.
  constexpr double kDriftAt1ms = 1e-12;
  constexpr double kDriftAt10ms = 2e-11;
  const Mat3 inertia_b = Vec3(500.0, 200.0, 300.0).asDiagonal();
  const Vec3 omega0_b(0.5, -0.4, 0.7);

  RigidBodyModel fine(torqueFreeParams(inertia_b));
  fine.setInitialConditions(Quaternion::identity(), omega0_b);
  const Drift d1 = torqueFreeDrift(fine, 100'000, 100);

  Params coarse_params = torqueFreeParams(inertia_b);
  coarse_params.step = 0.01;
  RigidBodyModel coarse(coarse_params);
  coarse.setInitialConditions(Quaternion::identity(), omega0_b);
  const Drift d10 = torqueFreeDrift(coarse, 10'000, 10);

  std::printf("reference case 100 s: 1 ms drift T %.3g |H| %.3g; 10 ms drift T %.3g |H| %.3g\n",
              d1.energy, d1.h_norm, d10.energy, d10.h_norm);
  EXPECT_LT(d1.energy, kDriftAt1ms);
  EXPECT_LT(d1.h_norm, kDriftAt1ms);
  EXPECT_LT(d1.h_vector, kDriftAt1ms);
  EXPECT_LT(d10.energy, kDriftAt10ms);
  EXPECT_LT(d10.h_norm, kDriftAt10ms);
}

// ---- Axisymmetric body: analytic nutation and attitude ---------------------------------------

struct AxisymmetricCase {
  double transverse = 10.0;  // It [kg m^2]
  double axial = 15.0;       // Ia [kg m^2] about body z
  double spin = 1.0;         // n = ω3 [rad/s]
  double omega_perp = 0.2;   // ω⊥ [rad/s]
  double phase = 0.3;        // φ0 [rad]
  Quaternion q0 = Quaternion::fromAxisAngle(Vec3(0.3, -1.0, 0.5), 1.1);

  double lambda() const { return (axial - transverse) * spin / transverse; }  // REFERENCES.md
  Vec3 omega_b(double t) const {
    return {omega_perp * std::cos(lambda() * t + phase),
            omega_perp * std::sin(lambda() * t + phase), spin};
  }
  Vec3 h_b(double t) const {
    const Vec3 w = omega_b(t);
    return {transverse * w.x(), transverse * w.y(), axial * w.z()};
  }
  // ω_b = (|H|/It) ĥ_b − λ e3: a rotation at |H|/It about the inertially fixed H plus one at −λ
  // about the body-fixed symmetry axis, so q(t) = exp(|H|/It t ĥ_i) ⊗ q0 ⊗ exp(−λ t e3)
  // (differentiate: q̇ = ½ [ω_p ĥ_i; 0] ⊗ q + ½ q ⊗ [−λ e3; 0] = ½ q ⊗ [ω_b; 0]).
  Quaternion attitude(double t) const {
    const Vec3 h_i = q0.rotate(h_b(0.0));
    const double coning_rate = h_i.norm() / transverse;
    return Quaternion::fromRotationVector(coning_rate * t * h_i.normalized()) * q0 *
           Quaternion::fromRotationVector(-lambda() * t * Vec3::UnitZ());
  }
  Params params() const {
    return torqueFreeParams(Vec3(transverse, transverse, axial).asDiagonal());
  }
};

// RK4 global error at 1 ms over 100 s with rates ~1 rad/s is ~1e-11; the requirement is 1e-9.
constexpr double kAnalyticAttitudeTolerance = 1e-9;  // [rad]
constexpr double kAnalyticRateTolerance = 1e-10;     // [rad/s]

TEST(RigidBodyModel, AxisymmetricTorqueFreeBodyFollowsAnalyticNutationAndAttitude) {
  const AxisymmetricCase c;
  RigidBodyModel model(c.params());
  model.setInitialConditions(c.q0, c.omega_b(0.0));
  const double nutation0 =
      std::atan2(c.transverse * c.omega_perp, c.axial * c.spin);  // REFERENCES.md
  double worst_attitude = 0.0, worst_rate = 0.0, worst_nutation = 0.0;
  for (int second = 1; second <= 100; ++second) {
    model.advance(1000);
    const Truth truth = model.truth();
    const double t = model.time();
    worst_attitude = std::max(worst_attitude, angleBetween(truth.q_ib, c.attitude(t)));
    worst_rate = std::max(worst_rate, (truth.omega_b - c.omega_b(t)).norm());
    // Nutation: angle between the symmetry axis and H, both inertial.
    const double nutation = std::acos(
        std::clamp(truth.q_ib.rotate(Vec3::UnitZ()).dot(truth.h_total_i.normalized()), -1.0, 1.0));
    worst_nutation = std::max(worst_nutation, std::abs(nutation - nutation0));
  }
  std::printf("axisymmetric 100 s: attitude error %.3g rad, rate error %.3g rad/s, nutation %.3g\n",
              worst_attitude, worst_rate, worst_nutation);
  EXPECT_LT(worst_attitude, kAnalyticAttitudeTolerance);
  EXPECT_LT(worst_rate, kAnalyticRateTolerance);
  // acos near a 0.15 rad angle loses ~1e-16/sin(0.15) per ulp; 1e-9 is generous.
  EXPECT_LT(worst_nutation, 1e-9);
}

TEST(RigidBodyModel, QuaternionNormalisationDoesNotBiasTheAttitude) {
  // q̇ = ½ q ⊗ [ω; 0] is linear and homogeneous in q and RK4 is linear in it, so q/|q| follows the
  // same rotation whatever |q| is: normalising only removes the (tiny) norm error. Show it: the
  // same run with and without normalisation agrees to rounding, both meet the analytic solution,
  // and the unnormalised norm error stays at the rounding level.
  constexpr double kSameAttitude = 1e-12;  // [rad] rounding differences over 1e5 steps
  constexpr double kNormError = 1e-12;     // [-] RK4 norm defect O(dt^5) per step + rounding
  const AxisymmetricCase c;
  Params unnormalised_params = c.params();
  unnormalised_params.normalize_quaternion = false;
  RigidBodyModel normalised(c.params()), unnormalised(unnormalised_params);
  normalised.setInitialConditions(c.q0, c.omega_b(0.0));
  unnormalised.setInitialConditions(c.q0, c.omega_b(0.0));
  double worst_difference = 0.0, worst_norm_error = 0.0;
  for (int second = 1; second <= 100; ++second) {
    normalised.advance(1000);
    unnormalised.advance(1000);
    const Quaternion a = normalised.state().q_ib, b = unnormalised.state().q_ib;
    worst_difference = std::max(worst_difference, angleBetween(a, b.normalized()));
    worst_norm_error = std::max(worst_norm_error, std::abs(b.norm() - 1.0));
    EXPECT_NEAR(a.norm(), 1.0, 4 * std::numeric_limits<double>::epsilon());
  }
  const double t = normalised.time();
  std::printf("normalised vs not: %.3g rad apart, unnormalised |q|-1 up to %.3g\n",
              worst_difference, worst_norm_error);
  EXPECT_LT(worst_difference, kSameAttitude);
  EXPECT_LT(worst_norm_error, kNormError);
  EXPECT_LT(angleBetween(normalised.state().q_ib, c.attitude(t)), kAnalyticAttitudeTolerance);
  EXPECT_LT(angleBetween(unnormalised.state().q_ib.normalized(), c.attitude(t)),
            kAnalyticAttitudeTolerance);
}

// ---- Spin stability ---------------------------------------------------------------------------

const Mat3 kMaxIntMin = Vec3(3.0, 2.0, 1.0).asDiagonal();  // I_max about x, I_int y, I_min z

TEST(RigidBodyModel, IntermediateAxisSpinGrowsAtAnalyticRateAndFlips) {
  const double spin = 1.0;
  const double i_max = 3.0, i_int = 2.0, i_min = 1.0;
  const double sigma =
      spin * std::sqrt((i_max - i_int) * (i_int - i_min) / (i_max * i_min));  // REFERENCES.md
  RigidBodyModel model(torqueFreeParams(kMaxIntMin));
  const double perturbation = 1e-9;  // [rad/s] small enough to stay linear for ~25 s
  model.setInitialConditions(Quaternion::identity(), Vec3(perturbation, spin, 0.0));
  // The linearised solution mixes e^{+σt} and e^{−σt}; from t1 = 10 s (σ t1 = 5.8) the decaying
  // mode is < e^{−11.5} relative, and until t2 = 22 s the amplitude (~1e-4) keeps nonlinear
  // terms below ~1e-8 relative. So the measured slope matches σ to far better than 1e-4.
  constexpr double kGrowthRateTolerance = 1e-4;  // [-] relative
  model.advance(10'000);
  const double x1 = model.state().omega_b.x(), t1 = model.time();
  model.advance(12'000);
  const double x2 = model.state().omega_b.x(), t2 = model.time();
  const double measured = std::log(std::abs(x2 / x1)) / (t2 - t1);
  std::printf("Dzhanibekov: sigma analytic %.9f measured %.9f (rel %.2g)\n", sigma, measured,
              std::abs(measured / sigma - 1.0));
  EXPECT_NEAR(measured / sigma, 1.0, kGrowthRateTolerance);

  // After the exponential phase the spin axis flips: ω_y reverses.
  double min_omega_y = spin;
  for (int i = 0; i < 40'000; ++i) {
    model.step();
    min_omega_y = std::min(min_omega_y, model.state().omega_b.y());
  }
  EXPECT_LT(min_omega_y, -0.9 * spin);
}

TEST(RigidBodyModel, SpinAboutMajorAndMinorAxesStaysStable) {
  const double perturbation = 1e-3;  // [rad/s]
  // Linear theory: a perturbation about a major or minor axis oscillates with bounded amplitude
  // of the order of the initial one (ratio sqrt of inertia ratios, < 2 for this body).
  constexpr double kBoundedFactor = 3.0;
  for (int axis : {0, 2}) {
    RigidBodyModel model(torqueFreeParams(kMaxIntMin));
    Vec3 omega0 = Vec3::Constant(perturbation);
    omega0[axis] = 1.0;
    model.setInitialConditions(Quaternion::identity(), omega0);
    double worst = 0.0;
    for (int i = 0; i < 100; ++i) {
      model.advance(1000);
      Vec3 transverse = model.state().omega_b;
      transverse[axis] = 0.0;
      worst = std::max(worst, transverse.norm());
    }
    EXPECT_LT(worst, kBoundedFactor * perturbation * std::sqrt(2.0)) << "axis " << axis;
  }
}

// ---- Kinematics convention (DESIGN.md §2) -----------------------------------------------------

TEST(RigidBodyModel, BodyRateConventionCaseMatchesDesignValues) {
  RigidBodyModel model(torqueFreeParams(10.0 * Mat3::Identity()));  // isotropic: ω stays constant
  const Quaternion q0 = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  model.setInitialConditions(q0, Vec3(0.1, 0.0, 0.0));
  model.advance(10'000);
  const Quaternion expected = q0 * Quaternion(Vec3::UnitX() * std::sin(0.5), std::cos(0.5));
  const Quaternion q = model.truth().q_ib;
  constexpr double kExact = 1e-9;          // the task's requirement (RK4 at 1 ms is ~1e-15 here)
  constexpr double kPrintedDigits = 5e-7;  // DESIGN.md prints 6 decimals
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(q.coeffs()[i], expected.coeffs()[i], kExact) << i;
  const double printed[4] = {0.339005, 0.339005, 0.620545, 0.620545};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(q.coeffs()[i], printed[i], kPrintedDigits) << i;
  EXPECT_NEAR(model.truth().theta_b.x(), 1.0, 1e-12);  // ∫ ω dt = 0.1 × 10 s
}

// ---- Reaction wheels -------------------------------------------------------------------------

std::vector<ReactionWheelParams> pyramidWheels(double friction) {
  // Four wheels on a pyramid, 54.7° from the body z axis.
  std::vector<ReactionWheelParams> wheels;
  const double c = 1.0 / std::sqrt(3.0);
  for (const Vec3& a : {Vec3(c, c, c), Vec3(-c, c, c), Vec3(-c, -c, c), Vec3(c, -c, c)}) {
    ReactionWheelParams w;
    w.axis_b = a;
    w.inertia = 0.02;
    w.max_torque = 0.2;
    w.max_speed = 600.0;
    w.viscous_friction = friction;
    wheels.push_back(w);
  }
  return wheels;
}

TEST(RigidBodyModel, WheelTorqueMovesMomentumBetweenBodyAndRotorEquallyAndOppositely) {
  Params p = torqueFreeParams(kInertiaWithProducts);
  ReactionWheelParams wheel;
  wheel.axis_b = Vec3(1.0, 0.2, -0.1).normalized();
  wheel.inertia = 0.01;
  wheel.max_torque = 0.1;
  wheel.max_speed = 1e4;
  p.wheels = {wheel};
  RigidBodyModel model(p);
  model.setInitialConditions(Quaternion::fromAxisAngle(Vec3(0, 1, 1), 0.4), Vec3::Zero());
  const double torque = 0.05;  // [N m]
  ASSERT_TRUE(model.setCommand({Vec3::Zero(), {torque}}));
  // The system starts at rest, so h_i must stay 0: compare with the momentum moved, τ t.
  constexpr double kExchangeTolerance = 1e-12;  // [-] relative to τ t, rounding over 2e4 steps
  // ġ = τ is integrated exactly by RK4 (constant rate); what is left is rounding.
  constexpr double kExactImpulse = 1e-12;  // [-] relative
  for (int second = 1; second <= 20; ++second) {
    model.advance(1000);
    const Truth truth = model.truth();
    const double moved = torque * model.time();
    // Rotor axial momentum g = ∫ τ dt exactly (ġ = τ for an axisymmetric rotor).
    const double rotor_momentum = truth.h_wheels_b.norm();
    EXPECT_NEAR(rotor_momentum / moved, 1.0, kExactImpulse) << second;
    const Vec3 wheels_i = truth.q_ib.rotate(truth.h_wheels_b);
    const Vec3 body_i = truth.q_ib.rotate(truth.h_total_b - truth.h_wheels_b);
    EXPECT_LT((wheels_i + body_i).norm() / moved, kExchangeTolerance) << second;
    EXPECT_LT(truth.h_total_i.norm() / moved, kExchangeTolerance) << second;
    EXPECT_DOUBLE_EQ(truth.wheel_torque[0], torque);
    EXPECT_TRUE(truth.torque_control_b.isApprox(-torque * wheel.axis_b, 1e-15));
  }
}

TEST(RigidBodyModel, PyramidWheelsWithFrictionConserveTotalMomentumAndBalanceEnergy) {
  Params p = torqueFreeParams(kInertiaWithProducts);
  const double friction = 1e-4;  // [N m s/rad]
  p.wheels = pyramidWheels(friction);
  RigidBodyModel model(p);
  model.setInitialConditions(Quaternion::fromAxisAngle(Vec3(-1, 0.5, 2), 2.0),
                             Vec3(0.05, -0.03, 0.02), {100.0, -50.0, 30.0, 0.0});
  const Truth start = model.truth();
  const double dt = p.step;
  Random rng(7, "test.wheel_commands");
  // dT/dt = ω·τ_ext + Σ_k Ω_k u_k (derived in the header's notation); here τ_ext = 0. Integrate the
  // wheel power with Simpson's rule over step pairs during which the motor torque is constant.
  double work = 0.0, work_magnitude = 0.0, max_speed_seen = 0.0;
  double worst_h = 0.0;
  std::vector<double> command(4);
  for (int pair = 0; pair < 50'000; ++pair) {  // 100 s
    if (pair % 500 == 0) {                     // a new command every second
      for (double& c : command) c = rng.uniform(-0.2, 0.2);
      ASSERT_TRUE(model.setCommand({Vec3::Zero(), command}));
    }
    const std::vector<double> applied = model.truth().wheel_torque;
    auto power = [&] {
      double sum = 0.0;
      for (std::size_t k = 0; k < 4; ++k) {
        const double speed = model.state().wheel_speed[k];
        sum += speed * (applied[k] - friction * speed);
        max_speed_seen = std::max(max_speed_seen, std::abs(speed));
      }
      return sum;
    };
    const double p0 = power();
    model.step();
    const double p1 = power();
    model.step();
    const double p2 = power();
    work += dt / 3.0 * (p0 + 4.0 * p1 + p2);
    work_magnitude += dt / 3.0 * (std::abs(p0) + 4.0 * std::abs(p1) + std::abs(p2));
    if (pair % 500 == 499) {
      const Truth now = model.truth();
      worst_h =
          std::max(worst_h, (now.h_total_i - start.h_total_i).norm() / start.h_total_i.norm());
    }
  }
  ASSERT_LT(max_speed_seen, 0.5 * p.wheels[0].max_speed);  // the speed limit never acted
  const Truth end = model.truth();
  const double energy_change = end.kinetic_energy - start.kinetic_energy;
  std::printf(
      "pyramid + friction 100 s: |dh_i|/|h| %.3g, energy balance error %.3g of %.3g J moved\n",
      worst_h, std::abs(energy_change - work) / work_magnitude, work_magnitude);
  EXPECT_LT(worst_h, kConservationTolerance);
  // Simpson's error O(dt^4) and RK4's O(dt^4) are ~1e-13 here; 1e-9 leaves room for rounding.
  constexpr double kEnergyBalanceTolerance = 1e-9;
  EXPECT_LT(std::abs(energy_change - work) / work_magnitude, kEnergyBalanceTolerance);
}

TEST(RigidBodyModel, ViscousFrictionAloneDissipatesEnergyAndKeepsMomentum) {
  Params p = torqueFreeParams(kInertiaWithProducts);
  p.wheels = pyramidWheels(1e-3);
  RigidBodyModel model(p);
  model.setInitialConditions(Quaternion::identity(), Vec3(0.02, 0.01, -0.03),
                             {200.0, 100.0, -150.0, 50.0});
  const Truth start = model.truth();
  double previous_energy = start.kinetic_energy, worst_h = 0.0;
  bool monotone = true;
  for (int second = 0; second < 60; ++second) {
    model.advance(1000);
    const Truth now = model.truth();
    monotone = monotone && now.kinetic_energy < previous_energy;  // dT/dt = −Σ c Ω² < 0
    previous_energy = now.kinetic_energy;
    worst_h = std::max(worst_h, (now.h_total_i - start.h_total_i).norm() / start.h_total_i.norm());
  }
  EXPECT_TRUE(monotone);
  EXPECT_LT(previous_energy, 0.99 * start.kinetic_energy);
  EXPECT_LT(worst_h, kConservationTolerance);
}

TEST(RigidBodyModel, WheelTorqueAndSpeedLimitsAreRespected) {
  Params p = torqueFreeParams(kInertiaWithProducts);
  p.wheels = pyramidWheels(0.0);
  for (ReactionWheelParams& w : p.wheels) w.max_speed = 50.0;
  RigidBodyModel model(p);
  model.setInitialConditions(Quaternion::identity(), Vec3(0.01, 0.0, 0.0));
  ASSERT_TRUE(model.setCommand({Vec3::Zero(), {1.0, 1.0, -1.0, 0.05}}));
  const Truth first = model.truth();
  EXPECT_DOUBLE_EQ(first.wheel_torque[0], 0.2);  // clipped to max_torque
  EXPECT_DOUBLE_EQ(first.wheel_torque[2], -0.2);
  EXPECT_DOUBLE_EQ(first.wheel_torque[3], 0.05);  // within limits: unchanged
  // Reaching 50 rad/s at ~10 rad/s^2 takes ~5 s; run 10 s. The limiter predicts one Euler step
  // ahead and corrects the wheels one after another, so RK4's O(dt²) departure from the Euler
  // prediction and the cross-coupling of later corrections (rotor / body inertia ~ 2e-3 of a
  // 0.01 rad/s step) leave ~1e-5 rad/s.
  constexpr double kSpeedOvershoot = 1e-4;  // [rad/s]
  double fastest = 0.0;
  for (int i = 0; i < 10'000; ++i) {
    model.step();
    for (double speed : model.state().wheel_speed) fastest = std::max(fastest, std::abs(speed));
    for (double torque : model.truth().wheel_torque) ASSERT_LE(std::abs(torque), 0.2);
  }
  std::printf("speed limit 50 rad/s: fastest wheel %.9f rad/s\n", fastest);
  EXPECT_LE(fastest, 50.0 + kSpeedOvershoot);
  const Truth saturated = model.truth();
  EXPECT_GT(std::abs(saturated.wheel_speed[0]), 50.0 - 0.1);  // it did get there
  EXPECT_LT(std::abs(saturated.wheel_torque[0]), 0.2);        // and the drive backed off
  // Torque that slows a wheel at its speed limit is still allowed.
  ASSERT_TRUE(model.setCommand({Vec3::Zero(), {-1.0, -1.0, 1.0, 0.0}}));
  EXPECT_DOUBLE_EQ(model.truth().wheel_torque[0], -0.2);
  EXPECT_DOUBLE_EQ(model.truth().wheel_torque[2], 0.2);
}

TEST(RigidBodyModel, IdealActuatorTorqueChangesMomentumAtTheCommandedRate) {
  RigidBodyModel model(torqueFreeParams(10.0 * Mat3::Identity()));
  const Vec3 torque_b(0.01, 0.0, 0.0);  // about x: the body turns about x, so τ_i stays along x
  ASSERT_TRUE(model.setCommand({torque_b, {}}));
  model.advance(10'000);
  const Truth truth = model.truth();
  constexpr double kRounding = 1e-14;
  EXPECT_LT((truth.h_total_i - Vec3(0.1, 0.0, 0.0)).norm(), kRounding);
  EXPECT_LT((truth.omega_b - Vec3(0.01, 0.0, 0.0)).norm(), kRounding);
  EXPECT_EQ(truth.torque_control_b, torque_b);
  EXPECT_LT((truth.alpha_b - torque_b / 10.0).norm(), kRounding);

  // With wheels the command's torque_b is only informational: nothing external acts.
  Params p = torqueFreeParams(kInertiaWithProducts);
  p.wheels = pyramidWheels(0.0);
  RigidBodyModel wheeled(p);
  ASSERT_TRUE(wheeled.setCommand({Vec3(1.0, 1.0, 1.0), {0.0, 0.0, 0.0, 0.0}}));
  wheeled.advance(1000);
  EXPECT_EQ(wheeled.truth().h_total_i.norm(), 0.0);
}

TEST(RigidBodyModel, TorqueNoiseIntegratesToMomentumRandomWalkOfItsDensity) {
  Params p = torqueFreeParams(10.0 * Mat3::Identity());
  const double density = 1e-3;  // [N m/√Hz]
  p.disturbances.torque_noise_sigma = density;
  p.seed = 42;
  RigidBodyModel model(p);
  // Increments of h_i over 1 s are independent N(0, σ² × 1 s) per axis (isotropic noise stays
  // isotropic in the inertial frame). 900 samples: the variance has a standard error of
  // √(2/900) = 4.7 %, the mean σ/30; allow 5 standard errors.
  std::vector<double> increments;
  Vec3 previous = Vec3::Zero();
  for (int second = 0; second < 300; ++second) {
    model.advance(1000);
    const Vec3 h_i = model.truth().h_total_i;
    for (int a = 0; a < 3; ++a) increments.push_back(h_i[a] - previous[a]);
    previous = h_i;
  }
  double mean = 0.0, variance = 0.0;
  for (double x : increments) mean += x;
  mean /= static_cast<double>(increments.size());
  for (double x : increments) variance += (x - mean) * (x - mean);
  variance /= static_cast<double>(increments.size() - 1);
  const double expected = density * density * 1.0;
  std::printf("torque noise: increment variance / sigma^2 = %.4f, mean / sigma = %.4f\n",
              variance / expected, mean / density);
  EXPECT_NEAR(variance / expected, 1.0, 5.0 * std::sqrt(2.0 / 900.0));
  EXPECT_LT(std::abs(mean), 5.0 * density / 30.0);
}

// ---- Checkpoints -----------------------------------------------------------------------------

Params fullFeatureParams() {
  Params p;
  p.inertia_b = kInertiaWithProducts;
  p.wheels = pyramidWheels(2e-5);
  p.disturbances.gravity_gradient = true;
  p.disturbances.constant_torque_b = Vec3(1e-6, -2e-6, 5e-7);
  p.disturbances.torque_noise_sigma = 1e-5;
  p.orbit.inclination_rad = 97.4 * M_PI / 180.0;
  p.seed = 3;
  return p;
}

// A command schedule that depends only on the step count, so two runs can replay it exactly.
void runScheduled(RigidBodyModel& model, std::int64_t steps) {
  for (std::int64_t i = 0; i < steps; ++i) {
    if (model.stepCount() % 50 == 0) {  // a 20 Hz controller
      const double t = model.time();
      std::vector<double> torque(4);
      for (std::size_t k = 0; k < 4; ++k) torque[k] = 0.05 * std::sin(0.3 * t + 1.7 * double(k));
      ASSERT_TRUE(model.setCommand({Vec3::Zero(), torque}));
      ASSERT_TRUE(model.setExternalTorque(Vec3(0.0, 1e-5 * std::cos(t), 0.0)));
    }
    model.step();
  }
}

TEST(RigidBodyModel, CheckpointRestoreContinuesByteIdentically) {
  RigidBodyModel original(fullFeatureParams());
  original.setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 1, 0), 0.3),
                                Vec3(0.01, -0.02, 0.005), {10.0, 20.0, -30.0, 5.0});
  runScheduled(original, 10'000);
  const std::string checkpoint = original.state().serialize();
  runScheduled(original, 10'000);
  const std::string continued = original.state().serialize();

  RigidBodyModel restored(fullFeatureParams());
  restored.setState(State::deserialize(checkpoint));
  EXPECT_EQ(restored.state().serialize(), checkpoint);
  runScheduled(restored, 10'000);
  EXPECT_EQ(restored.state().serialize(), continued);
  EXPECT_EQ(restored.timeUs(), 20'000'000);
}

// The same from a checkpoint between two true sincos of the orbit angle (kOrbitAnchorSteps):
// the restored model recomputes the carried angle of that step bit for bit.
TEST(RigidBodyModel, CheckpointBetweenOrbitAngleAnchorsContinuesByteIdentically) {
  const std::int64_t off_anchor = 10 * kOrbitAnchorSteps + 37;
  RigidBodyModel original(fullFeatureParams());
  original.setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 1, 0), 0.3),
                                Vec3(0.01, -0.02, 0.005), {10.0, 20.0, -30.0, 5.0});
  runScheduled(original, off_anchor);
  const std::string checkpoint = original.state().serialize();
  runScheduled(original, 3 * kOrbitAnchorSteps);
  const std::string continued = original.state().serialize();

  RigidBodyModel restored(fullFeatureParams());
  restored.setState(State::deserialize(checkpoint));
  runScheduled(restored, 3 * kOrbitAnchorSteps);
  EXPECT_EQ(restored.state().serialize(), continued);
}

// truth() evaluates the next step's first RK4 stage, which step() reuses while nothing changed:
// calling truth() (between any input and state changes) must not change a single bit.
TEST(RigidBodyModel, TruthBetweenStepsDoesNotChangeTheTrajectory) {
  Params params = fullFeatureParams();
  params.wheels = pyramidWheels(0.0);  // frictionless: the once-per-step rotor terms too
  for (auto& wheel : params.wheels) wheel.max_speed = 25.0;  // the speed limiter engages
  RigidBodyModel plain(params), observed(params);
  for (RigidBodyModel* model : {&plain, &observed}) {
    model->setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 1, 0), 0.3),
                                Vec3(0.01, -0.02, 0.005), {20.0, -24.0, 24.9, 5.0});
  }
  for (std::int64_t i = 0; i < 5'000; ++i) {
    if (i % 7 == 0) (void)observed.truth();  // reused by the next step
    for (RigidBodyModel* model : {&plain, &observed}) {
      if (i % 50 == 0) {  // a command after a truth: the reuse must be dropped
        std::vector<double> torque(4);
        for (std::size_t k = 0; k < 4; ++k) torque[k] = 0.08 * std::sin(1e-3 * i + double(k));
        ASSERT_TRUE(model->setCommand({Vec3::Zero(), torque}));
      }
      if (i % 350 == 3) {
        ASSERT_TRUE(model->setExternalTorque(Vec3(1e-5, 0.0, -2e-5)));
      }
    }
    if (i % 23 == 0) (void)observed.truth();  // after the inputs changed: reused
    if (i == 2'500) {  // a restore after a truth: the reuse must be dropped
      (void)observed.truth();
      const State s = plain.state();
      plain.setState(s);
      observed.setState(s);
    }
    plain.step();
    observed.step();
  }
  EXPECT_EQ(observed.state().serialize(), plain.state().serialize());
  double worst_fraction = 0.0;
  for (double w : plain.state().wheel_speed) {
    worst_fraction = std::max(worst_fraction, std::abs(w) / 25.0);
  }
  EXPECT_GT(worst_fraction, 0.99);  // the limiter was at work
}

TEST(RigidBodyModel, StateBlobRoundTripsEveryBit) {
  State s;
  s.step_count = 123456789012LL;
  s.q_ib = Quaternion(-0.0, 1.0 / 3.0, std::nextafter(0.5, 1.0), -0.8);
  s.omega_b = Vec3(std::numeric_limits<double>::denorm_min(), -1e-300, 1e300);
  s.wheel_speed = {M_PI, -std::numeric_limits<double>::max()};
  s.theta_b = Vec3(0.1, 0.2, 0.3);
  s.command_torque_b = Vec3(-0.0, 0.0, 1e-17);
  s.command_wheel_torque = {0.1, -0.1};
  s.external_torque_b = Vec3(std::numeric_limits<double>::min(), 2.0, -3.0);
  const State back = State::deserialize(s.serialize());
  auto same_bits = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  EXPECT_EQ(back.step_count, s.step_count);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(same_bits(back.q_ib.coeffs()[i], s.q_ib.coeffs()[i]));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(same_bits(back.omega_b[i], s.omega_b[i]));
    EXPECT_TRUE(same_bits(back.command_torque_b[i], s.command_torque_b[i]));
    EXPECT_TRUE(same_bits(back.external_torque_b[i], s.external_torque_b[i]));
  }
  ASSERT_EQ(back.wheel_speed.size(), 2u);
  EXPECT_TRUE(same_bits(back.wheel_speed[1], s.wheel_speed[1]));
  EXPECT_EQ(back.serialize(), s.serialize());

  EXPECT_THROW(State::deserialize(""), std::invalid_argument);
  EXPECT_THROW(State::deserialize("attsim.dynamics.State v2\n"), std::invalid_argument);
  const std::string blob = s.serialize();
  EXPECT_THROW(State::deserialize(blob.substr(0, blob.size() / 2)), std::invalid_argument);
  EXPECT_THROW(State::deserialize(blob + "extra\n"), std::invalid_argument);
}

// ---- Bad input --------------------------------------------------------------------------------

TEST(RigidBodyModel, NonFiniteOrHugeInputsAreRejectedAndNeverIntegrated) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Params p = torqueFreeParams(kInertiaWithProducts);
  p.wheels = pyramidWheels(1e-5);
  RigidBodyModel model(p), twin(p);
  const ActuatorCommand good{Vec3::Zero(), {0.01, -0.02, 0.03, 0.0}};
  ASSERT_TRUE(model.setCommand(good));
  ASSERT_TRUE(twin.setCommand(good));

  EXPECT_FALSE(model.setCommand({Vec3::Zero(), {nan, 0.0, 0.0, 0.0}}));
  EXPECT_FALSE(model.setCommand({Vec3::Zero(), {0.0, inf, 0.0, 0.0}}));
  EXPECT_FALSE(model.setCommand({Vec3::Zero(), {0.0, 0.0, -inf, 0.0}}));
  EXPECT_FALSE(model.setCommand({Vec3::Zero(), {0.0, 0.0, 0.0, 1e300}}));
  EXPECT_FALSE(model.setCommand({Vec3(nan, 0.0, 0.0), {0.0, 0.0, 0.0, 0.0}}));
  EXPECT_FALSE(model.setCommand({Vec3::Zero(), {0.0, 0.0, 0.0}}));  // wrong wheel count
  EXPECT_FALSE(model.setExternalTorque(Vec3(0.0, inf, 0.0)));
  EXPECT_FALSE(model.setExternalTorque(Vec3(0.0, 0.0, -1e200)));
  EXPECT_EQ(model.state().command_wheel_torque, good.wheel_torque);  // previous command held

  State corrupt = model.state();
  corrupt.omega_b.y() = nan;
  EXPECT_THROW(model.setState(corrupt), std::invalid_argument);
  corrupt = model.state();
  corrupt.q_ib = Quaternion(0.0, 0.0, 0.0, 2.0);
  EXPECT_THROW(model.setState(corrupt), std::invalid_argument);
  corrupt = model.state();
  corrupt.wheel_speed.push_back(0.0);
  EXPECT_THROW(model.setState(corrupt), std::invalid_argument);
  EXPECT_THROW(model.setInitialConditions(Quaternion::identity(), Vec3(inf, 0, 0)),
               std::invalid_argument);
  EXPECT_THROW(model.setInitialConditions(Quaternion(nan, 0, 0, 1), Vec3::Zero()),
               std::invalid_argument);

  model.advance(1000);
  twin.advance(1000);
  const Truth truth = model.truth();
  EXPECT_TRUE(truth.q_ib.allFinite() && truth.omega_b.allFinite() && truth.h_total_i.allFinite());
  EXPECT_EQ(model.state().serialize(), twin.state().serialize());  // as if never sent

  RigidBodyModel ideal(torqueFreeParams(kInertiaWithProducts));
  EXPECT_FALSE(ideal.setCommand({Vec3(0.0, 0.0, 1e300), {}}));
  EXPECT_FALSE(ideal.setCommand({Vec3(-inf, 0.0, 0.0), {}}));
  EXPECT_FALSE(ideal.setCommand({Vec3::Zero(), {0.1}}));  // no wheels to command
  ideal.advance(10);
  EXPECT_EQ(ideal.truth().omega_b, Vec3::Zero());
}

void expectInvalid(const Params& p, const std::string& field) {
  try {
    p.validate();
    ADD_FAILURE() << "accepted bad " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(RigidBodyModelParams, ValidateRejectsBadValuesNamingTheField) {
  const Params good = fullFeatureParams();
  EXPECT_NO_THROW(good.validate());
  Params p = good;
  p.step = 0.0;
  expectInvalid(p, "step");
  p = good;
  p.step = 0.0010005;  // 1000.5 µs
  expectInvalid(p, "step");
  p = good;
  p.inertia_b(0, 1) = 0.5;  // asymmetric
  expectInvalid(p, "inertia_b");
  p = good;
  p.inertia_b = Vec3(1.0, 1.0, -1.0).asDiagonal();
  expectInvalid(p, "inertia_b");
  p = good;
  p.inertia_b = Vec3(1.0, 1.0, 3.0).asDiagonal();  // no real body has these principal moments
  expectInvalid(p, "inertia_b");
  p = good;
  p.wheels[1].axis_b = Vec3::Zero();
  expectInvalid(p, "wheels[1].axis_b");
  p = good;
  p.wheels[0].inertia = -1.0;
  expectInvalid(p, "wheels[0].inertia");
  p = good;
  p.wheels[2].max_speed = 0.0;
  expectInvalid(p, "wheels[2].max_speed");
  p = good;
  p.wheels[3].viscous_friction = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(p, "wheels[3].viscous_friction");
  p = good;
  p.wheels[0].inertia = 20.0;  // more than the whole spacecraft about that axis
  expectInvalid(p, "wheels");
  p = good;
  p.orbit.altitude = std::numeric_limits<double>::infinity();
  expectInvalid(p, "orbit.altitude");
  p = good;
  p.disturbances.torque_noise_sigma = -1.0;
  expectInvalid(p, "disturbances.torque_noise_sigma");
  p = good;
  p.disturbances.constant_torque_b.x() = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(p, "disturbances.constant_torque_b");
  EXPECT_THROW(RigidBodyModel{p}, std::invalid_argument);
}

}  // namespace
}  // namespace attsim::dynamics
