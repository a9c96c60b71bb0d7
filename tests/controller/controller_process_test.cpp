// The attsim-controller adapter layer without LCM: scenario mapping, message checks, the lockstep
// "what is due by t_c" bookkeeping, and ControllerCore's behaviour at control instants.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "controller/controller_config.hpp"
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

TEST(ControllerMessages, NonFiniteOrMalformedInputsAreRejectedWithAReason) {
  gyro_t g{};
  g.header.sim_utime = 10 * kMs;
  g.interval_s = 0.01;
  g.valid = true;
  GyroIncrement increment;
  EXPECT_EQ(gyroIncrementFromMessage(g, increment), "");
  g.omega_b[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(gyroIncrementFromMessage(g, increment), "");
  g.omega_b[1] = 0.0;
  g.interval_s = 0.0;
  EXPECT_NE(gyroIncrementFromMessage(g, increment), "");  // valid sample with no interval

  star_tracker_t st{};
  st.header.sim_utime = 200 * kMs;
  st.exposure_sim_utime = 200 * kMs;
  st.q_ib[3] = 1.0;
  st.q_bs[3] = 1.0;
  st.sigma_cross_rad = 2.4e-5;
  st.sigma_roll_rad = 1.9e-4;
  st.valid = true;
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
  EXPECT_NE(guidanceCommandFromMessage(cmd, 0, gc), "");
  cmd.verb = "slew";  // without a target
  EXPECT_NE(guidanceCommandFromMessage(cmd, 0, gc), "");
  cmd.q_ib[3] = 1.0;
  EXPECT_EQ(guidanceCommandFromMessage(cmd, 0, gc), "");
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

}  // namespace
}  // namespace attsim
