// The attsim-controller adapter layer without LCM: scenario mapping, message checks, the lockstep
// "what is due by t_c" bookkeeping, and ControllerCore's behaviour at control instants.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "controller/controller_config.hpp"
#include "core/random.hpp"
#include "core/scenario.hpp"

namespace attsim {
namespace {

constexpr SimMicros kMs = 1000;

TEST(ControllerConfig, ScenarioMapsRatesWheelsGainsAndSchedule) {
  const Scenario s = Scenario::load("");
  const ControllerConfig c = controllerConfigFromScenario(s);
  EXPECT_EQ(c.control.period(), 50 * kMs);  // 20 Hz
  EXPECT_EQ(c.gyro.period(), 10 * kMs);
  EXPECT_EQ(c.star_tracker.period(), 200 * kMs);
  EXPECT_EQ(c.allocation.wheels.size(), s.listSize("spacecraft.wheels"));
  EXPECT_FALSE(c.idealActuator());
  EXPECT_DOUBLE_EQ(c.control_law.natural_frequency,
                   s.getDouble("controller.gains.natural_frequency"));
  EXPECT_DOUBLE_EQ(c.guidance.max_slew_rate, s.getDouble("controller.limits.max_rate"));
  ASSERT_EQ(c.schedule.size(), s.listSize("controller.schedule"));
  EXPECT_EQ(c.schedule[1].verb, "slew");
  EXPECT_EQ(c.schedule[1].at_sim_utime, 120 * 1000 * kMs);
  ASSERT_TRUE(c.schedule[1].q_ib.has_value());
  EXPECT_EQ(c.schedule[3].reference, "nadir");
  // The filter must not be told the true bias: zero prior, σ covering it.
  EXPECT_TRUE(c.mekf.initial_bias_b.isZero());
  EXPECT_GE(c.mekf.initial_bias_sigma,
            s.getVec3("sensors.gyro.initial_bias_b").cwiseAbs().maxCoeff());
}

// The gyro's Gauss-Markov bias (σ_b, τ) reaches the MEKF as rate random walk of the same
// short-term increments, Var[b(t+Δt) - b(t)] -> 2σ_b²Δt/τ: σ_u² = rrw² + 2σ_b²/τ; the prior
// covers the turn-on bias and the Gauss-Markov σ together. Without one, rrw passes unchanged.
TEST(ControllerConfig, GaussMarkovBiasReachesTheMekfAsRateRandomWalk) {
  const double sigma_b = 2.4e-5, tau = 300.0, rrw = 1e-8, b0 = 3e-5;  // as set below
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(
      "", {"sensors.gyro.bias_instability=2.4e-5", "sensors.gyro.bias_correlation_time=300",
           "sensors.gyro.rrw=1e-8", "sensors.gyro.initial_bias_b=[3e-5, 0, 0]"}));
  // Random walk over Δt = τ/1000: increment variance σ_u² Δt vs the Gauss-Markov
  // 2σ_b²(1 - e^{-Δt/τ}) + rrw² Δt, equal to first order in Δt/τ (relative 5e-4 here).
  const double dt = tau / 1000.0;
  const double gm_increment_var =
      2.0 * sigma_b * sigma_b * (1.0 - std::exp(-dt / tau)) + rrw * rrw * dt;
  EXPECT_NEAR(c.mekf.gyro_rrw * c.mekf.gyro_rrw * dt / gm_increment_var, 1.0, 1e-3);
  EXPECT_NEAR(c.mekf.initial_bias_sigma * c.mekf.initial_bias_sigma, b0 * b0 + sigma_b * sigma_b,
              1e-9 * b0 * b0);
  const Scenario plain = Scenario::load("");
  ASSERT_EQ(plain.getDouble("sensors.gyro.bias_instability"), 0.0);
  EXPECT_EQ(controllerConfigFromScenario(plain).mekf.gyro_rrw, plain.getDouble("sensors.gyro.rrw"));
}

TEST(ControllerConfig, EmptyWheelListMeansIdealActuatorWithNoWheelTorques) {
  const Scenario s = Scenario::load("", {"spacecraft.wheels=[]"});
  ControllerCore core(controllerConfigFromScenario(s));
  const ControlStepOutput out = core.step(0);
  const actuator_command_t msg = actuatorCommandToMessage(out);
  EXPECT_EQ(msg.num_wheels, 0);
  EXPECT_TRUE(msg.wheel_torque.empty());
  EXPECT_EQ(msg.valid_from_sim_utime, 0);
}

TEST(ControllerConfig, BadValuesNameTheKey) {
  try {
    controllerConfigFromScenario(Scenario::load("", {"controller.gains.integral=2"}));
    FAIL() << "an unstable integral gain was accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("controller.gains.integral"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(controllerConfigFromScenario(Scenario::load("", {"controller.rate_hz=30"})),
               ScenarioError);  // 33.3 ms is not a multiple of the 10 ms truth period
}

// A valid star-tracker sample at 200 ms: identity attitude and mount, typical sigmas.
star_tracker_t goodStarTracker() {
  star_tracker_t st{};
  st.header.sim_utime = 200 * kMs;
  st.exposure_sim_utime = 200 * kMs;
  st.q_ib[3] = 1.0;
  st.q_bs[3] = 1.0;
  st.sigma_cross_rad = 2.4e-5;
  st.sigma_roll_rad = 1.9e-4;
  st.valid = true;
  return st;
}

TEST(ControllerMessages, NonFiniteOrMalformedInputsAreRejectedWithAReason) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  gyro_t g{};
  g.header.sim_utime = 10 * kMs;
  g.interval_s = 0.01;
  g.valid = true;
  GyroIncrement increment;
  EXPECT_EQ(gyroIncrementFromMessage(g, c, increment), "");
  g.omega_b[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(gyroIncrementFromMessage(g, c, increment), "");
  g.omega_b[1] = 0.0;
  g.interval_s = 0.0;
  EXPECT_NE(gyroIncrementFromMessage(g, c, increment), "");  // valid sample with no interval

  star_tracker_t st = goodStarTracker();
  StarTrackerMeasurement m;
  EXPECT_EQ(starTrackerFromMessage(st, m), "");
  st.q_ib[0] = 0.5;  // not unit norm
  EXPECT_NE(starTrackerFromMessage(st, m), "");
  st.q_ib[0] = 0.0;
  st.exposure_sim_utime = 300 * kMs;  // exposed after it was published
  EXPECT_NE(starTrackerFromMessage(st, m), "");

  sim_command_t cmd{};
  cmd.verb = "wiggle";
  GuidanceCommand gc;
  EXPECT_NE(guidanceCommandFromMessage(cmd, c, 0, gc), "");
  cmd.verb = "slew";  // without a target
  EXPECT_NE(guidanceCommandFromMessage(cmd, c, 0, gc), "");
  cmd.q_ib[3] = 1.0;
  EXPECT_EQ(guidanceCommandFromMessage(cmd, c, 0, gc), "");
}

// Whether `why` is a rejection naming `field`.
::testing::AssertionResult rejectedNaming(const std::string& why, const std::string& field) {
  if (why.rfind(field, 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected a rejection naming " << field << ", got '"
                                       << why << "'";
}

gyro_t goodGyro(const ControllerConfig& c) {
  gyro_t g{};
  g.header.sim_utime = 100 * c.gyro.period();
  g.interval_s = c.gyro.periodSeconds();
  g.omega_b[0] = 0.01;
  g.delta_theta_b[0] = 0.01 * g.interval_s;
  g.valid = true;
  return g;
}

TEST(ControllerMessages, ImplausibleGyroValuesAreRejectedNamingTheField) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  const double range = c.gyro_max_rate_rad_s;  // sensors.gyro.max_rate, 0.5 rad/s by default
  GyroIncrement out;
  gyro_t g = goodGyro(c);
  ASSERT_EQ(gyroIncrementFromMessage(g, c, out), "");
  // At the margin still accepted (a saturated gyro reads exactly its range).
  g.omega_b[1] = range;
  g.delta_theta_b[1] = range * g.interval_s;
  EXPECT_EQ(gyroIncrementFromMessage(g, c, out), "");
  // The CI failure's input: ~2.7e185 rad/s passed the finiteness check.
  g = goodGyro(c);
  g.omega_b[2] = 2.7e185;
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "omega_b[2]"));
  g.omega_b[2] = -1.01 * kGyroRangeMargin * range;
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "omega_b[2]"));
  g = goodGyro(c);
  g.delta_theta_b[0] = 1.01 * kGyroRangeMargin * range * g.interval_s;
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "delta_theta_b[0]"));
  // A valid interval shorter than one gyro period, or one starting before t = 0.
  g = goodGyro(c);
  g.interval_s = 0.5 * c.gyro.periodSeconds();
  g.delta_theta_b[0] = 0.0;
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "interval_s"));
  g = goodGyro(c);
  g.interval_s = microsToSeconds(g.header.sim_utime) + 2.0 * c.gyro.periodSeconds();
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "interval_s"));
  g.valid = false;  // also for an invalid sample (the MEKF bridges its interval)
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "interval_s"));
  // What the gyro publishes after a truth gap: a valid interval of several periods.
  g = goodGyro(c);
  g.interval_s = 7.0 * c.gyro.periodSeconds();
  g.delta_theta_b[0] = 0.01 * g.interval_s;
  EXPECT_EQ(gyroIncrementFromMessage(g, c, out), "");
  // The t = 0 sample whose truth was rejected: invalid, one nominal period.
  g = goodGyro(c);
  g.header.sim_utime = 0;
  g.valid = false;
  g.omega_b[0] = g.delta_theta_b[0] = 0.0;
  EXPECT_EQ(gyroIncrementFromMessage(g, c, out), "");
  // The bound follows the scenario's range.
  const ControllerConfig wide =
      controllerConfigFromScenario(Scenario::load("", {"sensors.gyro.max_rate=4.36"}));
  g = goodGyro(wide);
  g.omega_b[0] = 4.0;
  g.delta_theta_b[0] = 4.0 * g.interval_s;
  EXPECT_EQ(gyroIncrementFromMessage(g, wide, out), "");
  EXPECT_TRUE(rejectedNaming(gyroIncrementFromMessage(g, c, out), "omega_b[0]"));
}

TEST(ControllerMessages, ImplausibleStarTrackerSigmasAreRejectedNamingTheField) {
  star_tracker_t st = goodStarTracker();
  StarTrackerMeasurement m;
  ASSERT_EQ(starTrackerFromMessage(st, m), "");
  st.sigma_cross_rad = 1e-300;  // R = 0: S = P + R singular once P converges
  EXPECT_TRUE(rejectedNaming(starTrackerFromMessage(st, m), "sigma_cross_rad"));
  st.sigma_cross_rad = 2.4e-5;
  st.sigma_roll_rad = 1e200;  // R = inf
  EXPECT_TRUE(rejectedNaming(starTrackerFromMessage(st, m), "sigma_roll_rad"));
  st.sigma_roll_rad = 2.0 * kMaxStarTrackerSigmaRad;
  EXPECT_TRUE(rejectedNaming(starTrackerFromMessage(st, m), "sigma_roll_rad"));
  st.valid = false;  // an invalid sample's sigmas are not used
  st.status = star_tracker_t::STATUS_TRUTH_INVALID;
  EXPECT_EQ(starTrackerFromMessage(st, m), "");
}

TEST(ControllerMessages, ImplausibleTruthAndSpinCommandsAreRejectedNamingTheField) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  attitude_truth_t t{};
  t.header.sim_utime = 2'000'000;  // 2 s
  t.q_ib[3] = 1.0;
  t.omega_b[0] = 0.3;
  t.theta_b[0] = 0.6;
  Quaternion q;
  Vec3 w;
  ASSERT_EQ(truthFromMessage(t, q, w), "");
  t.omega_b[1] = 1e185;
  EXPECT_TRUE(rejectedNaming(truthFromMessage(t, q, w), "omega_b[1]"));
  t.omega_b[1] = 0.0;
  t.theta_b[2] = 1e9;  // a running angle no bounded rate reaches in 2 s
  EXPECT_TRUE(rejectedNaming(truthFromMessage(t, q, w), "theta_b[2]"));

  sim_command_t cmd{};
  cmd.verb = "track";
  cmd.reference = "spin";
  cmd.axis_i[2] = 1.0;
  cmd.rate_rad_s = 0.5 * c.guidance.max_slew_rate;
  GuidanceCommand gc;
  EXPECT_EQ(guidanceCommandFromMessage(cmd, c, 0, gc), "");
  cmd.rate_rad_s = -1e300;
  EXPECT_TRUE(rejectedNaming(guidanceCommandFromMessage(cmd, c, 0, gc), "rate_rad_s"));
  cmd.rate_rad_s = 1.5 * c.guidance.max_slew_rate;
  EXPECT_TRUE(rejectedNaming(guidanceCommandFromMessage(cmd, c, 0, gc), "rate_rad_s"));
}

// Property: whatever accepted inputs arrive (here: every message drawn at or inside the edges of
// the plausibility bounds, seeded), the controller's estimate, reference and torque stay finite.
TEST(ControllerCore, AcceptedInputsAtTheBoundsKeepEveryOutputFinite) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  Random rng(20261214, "controller-bounds-property");
  constexpr int kRuns = 20;
  constexpr int kControlSteps = 200;  // 10 s of sim time each
  int accepted_gyro = 0, accepted_star = 0;
  for (int run = 0; run < kRuns; ++run) {
    ControllerCore core(c);
    const double range = kGyroRangeMargin * c.gyro_max_rate_rad_s;
    // An extreme value inside a bound: the bound itself (either sign) or uniform within it.
    auto edge = [&rng](double bound) {
      const double u = rng.uniform();
      if (u < 0.4) return u < 0.2 ? bound : -bound;
      return rng.uniform(-bound, bound);
    };
    for (int k = 0; k < kControlSteps; ++k) {
      const SimMicros t_c = k * c.control.period();
      for (SimMicros t = t_c - c.control.period() + c.gyro.period(); t <= t_c;
           t += c.gyro.period()) {
        if (t <= 0) continue;
        gyro_t g{};
        g.header.sim_utime = t;
        g.valid = rng.uniform() < 0.9;
        g.interval_s = c.gyro.periodSeconds();
        for (int i = 0; i < 3; ++i) {
          g.omega_b[i] = edge(range);
          g.delta_theta_b[i] = edge(range * g.interval_s);
        }
        GyroIncrement sample;
        if (gyroIncrementFromMessage(g, c, sample).empty()) {
          core.onGyro(sample);
          ++accepted_gyro;
        }
      }
      if (c.star_tracker.isInstant(t_c)) {
        star_tracker_t st{};
        st.header.sim_utime = t_c;
        st.exposure_sim_utime = t_c;
        const Vec4 q = Vec4(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
        for (int i = 0; i < 4; ++i) st.q_ib[i] = q[i];
        st.q_bs[3] = 1.0;
        const double log_min = std::log(kMinStarTrackerSigmaRad);
        const double log_max = std::log(kMaxStarTrackerSigmaRad);
        st.sigma_cross_rad = std::exp(rng.uniform(log_min, log_max));
        st.sigma_roll_rad = std::exp(rng.uniform(log_min, log_max));
        st.valid = true;
        StarTrackerMeasurement m;
        if (starTrackerFromMessage(st, m).empty()) {
          (void)core.onStarTracker(m);
          ++accepted_star;
        }
      }
      const ControlStepOutput out = core.step(t_c);
      ASSERT_TRUE(out.torque_b.allFinite()) << "run " << run << " t_c " << t_c;
      ASSERT_TRUE(out.wheel_torque.allFinite()) << "run " << run << " t_c " << t_c;
      ASSERT_TRUE(out.estimate.omega_b.allFinite() && out.estimate.q_ib.vec().allFinite() &&
                  std::isfinite(out.estimate.q_ib.w()) && out.estimate.covariance.allFinite())
          << "run " << run << " t_c " << t_c;
      ASSERT_TRUE(out.reference.q_ib.vec().allFinite() && out.reference.omega_b.allFinite())
          << "run " << run << " t_c " << t_c;
    }
  }
  // The property was exercised: most drawn inputs are inside the bounds and were applied.
  EXPECT_GT(accepted_gyro, kRuns * kControlSteps * 4);
  EXPECT_EQ(accepted_star, kRuns * kControlSteps / 4);
}

TEST(LockstepInputQueue, ActsOnlyWhenEveryGyroAndStarTrackerSampleDueHasArrived) {
  const ControllerConfig c =
      controllerConfigFromScenario(Scenario::load("", {"sensors.star_tracker.latency=0.03"}));
  LockstepInputQueue q(c);
  EXPECT_FALSE(q.missingBy(0).empty());  // nothing yet
  GyroIncrement g;
  g.valid = false;
  q.addGyro(0, g, true);
  // t_c = 0: the star tracker's t = 0 exposure is published at 30 ms, so only GYRO is due.
  EXPECT_TRUE(q.missingBy(0).empty());
  EXPECT_EQ(q.firstControlInstant(), 0);
  for (SimMicros t = 10 * kMs; t <= 40 * kMs; t += 10 * kMs) q.addGyro(t, g, true);
  // t_c = 50 ms: gyro 50 ms and the star-tracker sample exposed at 0 (published at 30 ms).
  std::vector<std::string> missing = q.missingBy(50 * kMs);
  ASSERT_EQ(missing.size(), 2u);
  EXPECT_EQ(missing[0], "GYRO");
  EXPECT_EQ(missing[1], "STAR_TRACKER");
  q.addGyro(50 * kMs, g, false);  // arrived but rejected for content: still counts as arrived
  StarTrackerMeasurement m;
  m.exposure_sim_utime = 0;
  m.valid = false;
  q.addStarTracker(30 * kMs, m, true);
  EXPECT_TRUE(q.missingBy(50 * kMs).empty());
}

TEST(ControllerCore, RestartedControllerTakesTheModeInForceAndWaitsForAnAttitude) {
  // A controller started at t = 300 s of the default scenario (slew at 120 s, hold from 400 s):
  // it must not replay the detumble, and with no star-tracker measurement yet it damps the rate.
  ControllerCore core(controllerConfigFromScenario(Scenario::load("")));
  GyroIncrement g;
  g.sim_utime = 300 * 1000 * kMs;
  g.dt_s = 0.01;
  g.omega_b = Vec3(1e-3, 0, 0);
  g.delta_theta_b = g.omega_b * g.dt_s;
  core.onGyro(g);
  const ControlStepOutput first = core.step(g.sim_utime);
  EXPECT_FALSE(first.estimator_initialised);
  EXPECT_EQ(first.reference.mode, GuidanceMode::kDetumble);  // rate damping only
  EXPECT_LT(first.torque_b.x(), 0.0);                        // opposes the rate
  StarTrackerMeasurement m;
  m.exposure_sim_utime = g.sim_utime;
  m.q_ib = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 3);
  m.sigma_cross_rad = 2.4e-5;
  m.sigma_roll_rad = 1.9e-4;
  EXPECT_EQ(core.onStarTracker(m), MeasurementOutcome::kInitialised);
  const ControlStepOutput second = core.step(g.sim_utime + 50 * kMs);
  EXPECT_TRUE(second.estimator_initialised);
  EXPECT_EQ(second.reference.mode, GuidanceMode::kSlew);  // the pending slew, from the estimate
}

TEST(ControllerCore, SilentGyroIsBridgedOnTheLastRateAndFlagged) {
  ControllerCore core(controllerConfigFromScenario(Scenario::load("")));
  GyroIncrement g;
  g.sim_utime = 10 * kMs;
  g.dt_s = 0.01;
  g.omega_b = Vec3(0, 0, 1e-3);
  g.delta_theta_b = g.omega_b * g.dt_s;
  core.onGyro(g);
  StarTrackerMeasurement m;
  m.exposure_sim_utime = 10 * kMs;
  m.sigma_cross_rad = 2.4e-5;
  m.sigma_roll_rad = 1.9e-4;
  core.onStarTracker(m);
  const ControlStepOutput out = core.step(1000 * kMs);  // 990 ms without a gyro sample
  EXPECT_TRUE(out.coasting);
  EXPECT_FALSE(out.note.empty());
  EXPECT_NE(out.estimate.state, EstimatorState::kTracking);
  // Coasted on the last rate: about 1e-3 rad/s × 0.99 s about z.
  EXPECT_NEAR(out.estimate.q_ib.toRotationVector().z(), 0.99e-3, 1e-5);
}

// ---- the pieces both controller processes share (controller_config.hpp) ------------------------

// Angular momentum: the body torque the wheels exert is the reaction to their own, so over any
// sequence of commands the dead-reckoned wheel momentum Σ a_k g_k changes by minus the body-torque
// impulse (-A τ = u per step), as long as no motor torque is clipped.
TEST(WheelDeadReckoning, WheelMomentumTakesMinusTheBodyTorqueImpulse) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  WheelDeadReckoning wheels(c.allocation);
  ASSERT_FALSE(wheels.ideal());
  const double dt_s = c.control.periodSeconds();
  const Vec3 omega_b(1e-3, -2e-3, 5e-4);  // [rad/s] a constant rate estimate
  Vec3 impulse_b = Vec3::Zero();
  for (int k = 0; k < 200; ++k) {
    wheels.updateSpeeds(omega_b);
    const Vec3 u_b = 1e-3 * Vec3(std::sin(0.1 * k), std::cos(0.07 * k), 0.5);  // [N m]
    const WheelStep step = wheels.allocate(u_b, dt_s);
    ASSERT_EQ(step.wheel_torque.size(), static_cast<Eigen::Index>(c.allocation.wheels.size()));
    impulse_b += u_b * dt_s;
  }
  // g_k = Jw_k (Ω_k + a_k·ω): recover the absolute momentum from the speeds.
  wheels.updateSpeeds(omega_b);
  Vec3 h_wheels_b = Vec3::Zero();
  for (std::size_t k = 0; k < c.allocation.wheels.size(); ++k) {
    const WheelSpec& w = c.allocation.wheels[k];
    h_wheels_b += w.axis_b * w.inertia * (wheels.speeds()[k] + w.axis_b.dot(omega_b));
  }
  // 200 pseudo-inverse solves and sums of ~5e-3 N m s: agreement to rounding (~1e-16 each).
  constexpr double kMomentumTolerance = 1e-13;  // [N m s]
  EXPECT_LT((h_wheels_b + impulse_b).norm(), kMomentumTolerance)
      << h_wheels_b.transpose() << " vs impulse " << impulse_b.transpose();
  EXPECT_GT(impulse_b.norm(), 1e-3);  // [N m s] a real impulse, far above the tolerance
}

TEST(WheelDeadReckoning, NoWheelsAllocateNothingAndCapabilityIsTheLawsLimit) {
  WheelAllocationParams none;
  none.wheels.clear();
  WheelDeadReckoning wheels(none);
  EXPECT_TRUE(wheels.ideal());
  wheels.updateSpeeds(Vec3(0.1, 0, 0));
  const WheelStep step = wheels.allocate(Vec3(1, 2, 3), 0.05);
  EXPECT_EQ(step.wheel_torque.size(), 0);
  EXPECT_TRUE(step.note.empty());
  EXPECT_TRUE(wheels.wheelMomentum_b().isZero());
  // Per-axis limit 0.1 N m scales the vector: along (1, 1, 0)/√2 it allows 0.1 √2.
  EXPECT_DOUBLE_EQ(wheels.torqueCapability(0.1)(Vec3(1, 1, 0).normalized()), 0.1 * std::sqrt(2.0));
}

// At equal simulation times truth comes first (the source the sensors sampled), then GYRO, then
// STAR_TRACKER (protocol.md); an input at or before an instant already delivered (a restarted
// publisher replaying its stream) is dropped, never applied twice.
TEST(LockstepInputQueue, DeliversInTimeOrderTruthGyroStarTrackerAndDropsLateRepeats) {
  ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  LockstepInputQueue q(c);
  struct Recorder {
    std::vector<std::string> seen;
    void onTruth(SimMicros t, const Quaternion&, const Vec3&) {
      seen.push_back("T" + std::to_string(t / kMs));
    }
    void onGyro(const GyroIncrement& g) { seen.push_back("G" + std::to_string(g.sim_utime / kMs)); }
    void onStarTracker(const StarTrackerMeasurement& m) {
      seen.push_back("S" + std::to_string(m.exposure_sim_utime / kMs));
    }
  } recorder;
  GyroIncrement g;
  StarTrackerMeasurement m;
  m.exposure_sim_utime = 10 * kMs;
  q.addStarTracker(20 * kMs, m, true);
  g.sim_utime = 20 * kMs;
  q.addGyro(20 * kMs, g, true);
  q.addTruth(20 * kMs, Quaternion::identity(), Vec3::Zero(), true);
  g.sim_utime = 10 * kMs;
  q.addGyro(10 * kMs, g, true);
  g.sim_utime = 60 * kMs;
  q.addGyro(60 * kMs, g, true);  // after t_c: held
  g.sim_utime = 30 * kMs;
  q.addGyro(30 * kMs, g, false);  // rejected for content: counts, never applied
  q.deliverUpTo(50 * kMs, recorder);
  EXPECT_EQ(recorder.seen, (std::vector<std::string>{"G10", "T20", "G20", "S10"}));
  g.sim_utime = 40 * kMs;
  q.addGyro(40 * kMs, g, true);  // a late repeat of an instant already delivered
  q.deliverUpTo(100 * kMs, recorder);
  EXPECT_EQ(recorder.seen, (std::vector<std::string>{"G10", "T20", "G20", "S10", "G60"}));
}

// controller.estimator: truth takes ATT_TRUTH in place of STAR_TRACKER (found stalled: a
// lockstep run with the truth estimator waited for the tracker at t = 0 until its timeout).
TEST(LockstepInputQueue, TruthEstimatorOwesAttTruthAndNotTheStarTracker) {
  const ControllerConfig c =
      controllerConfigFromScenario(Scenario::load("", {"controller.estimator=truth"}));
  ASSERT_EQ(c.star_tracker_latency_us, 0);  // the tracker's t = 0 sample is published at 0
  LockstepInputQueue q(c);
  EXPECT_EQ(q.missingBy(0), (std::vector<std::string>{"GYRO", "ATT_TRUTH"}));
  GyroIncrement g;
  g.valid = false;
  q.addGyro(0, g, true);
  EXPECT_EQ(q.missingBy(0), (std::vector<std::string>{"ATT_TRUTH"}));
  q.addTruth(0, Quaternion::identity(), Vec3::Zero(), true);
  EXPECT_TRUE(q.missingBy(0).empty());
}

// Realtime: a STAR_TRACKER sample reaching control instant t_c before the GYRO sample of t_c does
// not make the controller act (it would command on the 10 ms old gyro sample: bench/run's GYRO ->
// ACTUATOR_CMD p99 of 10 ms); the gyro sample does, at once.
TEST(RealtimePacing, ActsOnAnInstantWhenItsGyroSampleArrivesNotOnAStarTrackerOfTheSameInstant) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load("", {}));
  ASSERT_EQ(c.control.period(), 50 * kMs);
  ASSERT_EQ(c.gyro.period(), 10 * kMs);
  RealtimePacing p(c);
  EXPECT_DOUBLE_EQ(p.graceSeconds(), 0.005);  // half a gyro period
  EXPECT_FALSE(p.take(0.0).has_value());      // nothing heard
  p.onInput(0, true, 0.0);
  EXPECT_EQ(p.take(0.0), std::optional<SimMicros>(0));
  EXPECT_FALSE(p.take(0.0).has_value());
  for (SimMicros t = 10 * kMs; t <= 40 * kMs; t += 10 * kMs) p.onInput(t, true, 0.01);
  EXPECT_FALSE(p.take(0.04).has_value());  // 50 ms not reached
  p.onInput(50 * kMs, false, 1.0);         // STAR_TRACKER of 50 ms first
  EXPECT_FALSE(p.take(1.0).has_value());
  EXPECT_DOUBLE_EQ(p.waitBudget(1.001, 0.002), 0.002);    // the receive wait is not cut short...
  EXPECT_NEAR(p.waitBudget(1.004, 0.002), 0.001, 1e-12);  // ...until the grace is ending
  EXPECT_FALSE(p.take(1.0049).has_value());
  p.onInput(50 * kMs, true, 1.0049);  // its GYRO, within the grace
  EXPECT_EQ(p.take(1.0049), std::optional<SimMicros>(50 * kMs));
  EXPECT_EQ(p.nextControl(), 100 * kMs);
  EXPECT_DOUBLE_EQ(p.waitBudget(1.005, 0.002), 0.002);  // nothing pending
}

// Realtime: a gyro sample that never comes (lost, or the gyro stopped) holds an instant for one
// grace, measured from the first input that reached it; instants that became due together are
// then all taken (one grace per input that moved time on, not one per instant). A later gyro
// sample (the one due was lost) paces the instant at once.
TEST(RealtimePacing, ActsWithoutTheGyroSampleAfterTheGraceAndOnALaterSampleAtOnce) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load("", {}));
  RealtimePacing p(c);
  p.onInput(0, true, 0.0);
  ASSERT_EQ(p.take(0.0), std::optional<SimMicros>(0));
  p.onInput(50 * kMs, false, 2.0);  // STAR_TRACKER only
  EXPECT_FALSE(p.take(2.0049).has_value());
  EXPECT_EQ(p.take(2.0051), std::optional<SimMicros>(50 * kMs));
  p.onInput(200 * kMs, false, 3.0);  // 100, 150, 200 ms due at once, still no gyro
  EXPECT_FALSE(p.take(3.004).has_value());
  EXPECT_EQ(p.take(3.0051), std::optional<SimMicros>(100 * kMs));
  EXPECT_EQ(p.take(3.0051), std::optional<SimMicros>(150 * kMs));
  EXPECT_EQ(p.take(3.0051), std::optional<SimMicros>(200 * kMs));
  EXPECT_FALSE(p.take(10.0).has_value());  // 250 ms not reached
  p.onInput(260 * kMs, true, 4.0);         // the gyro back; its 250 ms sample was lost
  EXPECT_EQ(p.take(4.0), std::optional<SimMicros>(250 * kMs));
}

// With the truth estimator the command is computed from ATT_TRUTH: it paces, the gyro does not,
// and the grace is half a truth period.
TEST(RealtimePacing, TruthEstimatorIsPacedByAttTruth) {
  const ControllerConfig c =
      controllerConfigFromScenario(Scenario::load("", {"controller.estimator=truth"}));
  ASSERT_EQ(c.truth.period(), 10 * kMs);
  RealtimePacing p(c);
  EXPECT_DOUBLE_EQ(p.graceSeconds(), 0.005);
  p.onInput(0, false, 0.0);  // GYRO of t = 0
  EXPECT_FALSE(p.take(0.0049).has_value());
  p.onInput(0, true, 0.0049);  // ATT_TRUTH of t = 0
  EXPECT_EQ(p.take(0.0049), std::optional<SimMicros>(0));
}

// A controller's first control instant mid-run (a restart) takes only the scheduled command in
// force; a command that needs an attitude waits for one, damping the rate meanwhile, and keeps
// its place ahead of later live commands.
TEST(GuidanceCommands, FirstInstantTakesTheModeInForceAndAttitudeCommandsWait) {
  const ControllerConfig c = controllerConfigFromScenario(Scenario::load(""));
  ASSERT_GE(c.schedule.size(), 3u);
  GuidanceCommands commands(c);
  Guidance guidance(c.guidance);
  const SimMicros t_c = c.schedule[1].at_sim_utime + 50 * kMs;  // just after the slew's start
  commands.applyDue(t_c, guidance, false, Quaternion::identity());
  EXPECT_EQ(guidance.mode(), GuidanceMode::kDetumble) << "the slew needs an attitude";
  GuidanceCommand idle;
  idle.verb = "idle";
  commands.push(idle);
  commands.applyDue(t_c + 50 * kMs, guidance, false, Quaternion::identity());
  EXPECT_EQ(guidance.mode(), GuidanceMode::kDetumble) << "the live idle waits behind the slew";
  commands.applyDue(t_c + 100 * kMs, guidance, true, Quaternion::identity());
  EXPECT_EQ(guidance.mode(), GuidanceMode::kIdle) << "slew applied, then the live idle";
  EXPECT_EQ(commands.unknownVerbs(), 0);
}

}  // namespace
}  // namespace attsim
