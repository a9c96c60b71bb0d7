// The scenario -> model parameter mapping: the embedded default gives the models' own defaults
// (so the two cannot drift apart), the MEMS overlay gives MEMS-grade values, and a value the
// model rejects comes back as a ScenarioError naming the key.
#include "sensors/sensor_scenario.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace attsim {
namespace {

constexpr double kRoundoff = 1e-15;  // relative; values pass through one unit conversion

void expectRelNear(double actual, double expected, const char* what) {
  EXPECT_NEAR(actual, expected, kRoundoff * std::max(1.0, std::abs(expected)) + 1e-300) << what;
}

TEST(SensorScenario, DefaultScenarioGivesTheModelDefaults) {
  const Scenario scenario = Scenario::load("");
  const GyroParams gyro = gyroParamsFromScenario(scenario);
  const GyroParams model_default;
  EXPECT_DOUBLE_EQ(gyro.rate_hz, model_default.rate_hz);
  expectRelNear(gyro.arw, model_default.arw, "arw");
  expectRelNear(gyro.rrw, model_default.rrw, "rrw");
  for (int i = 0; i < 3; ++i)
    expectRelNear(gyro.initial_bias_b[i], model_default.initial_bias_b[i], "bias");
  EXPECT_EQ(gyro.scale_factor_ppm, model_default.scale_factor_ppm);
  EXPECT_EQ(gyro.misalignment_rad, model_default.misalignment_rad);
  EXPECT_DOUBLE_EQ(gyro.bias_instability, model_default.bias_instability);
  EXPECT_DOUBLE_EQ(gyro.bias_correlation_time, model_default.bias_correlation_time);
  EXPECT_DOUBLE_EQ(gyro.quantization_rad, model_default.quantization_rad);
  EXPECT_DOUBLE_EQ(gyro.max_rate_rad_s, model_default.max_rate_rad_s);

  const StarTrackerParams tracker = starTrackerParamsFromScenario(scenario);
  const StarTrackerParams tracker_default;
  EXPECT_DOUBLE_EQ(tracker.rate_hz, tracker_default.rate_hz);
  expectRelNear(tracker.sigma_cross_rad, tracker_default.sigma_cross_rad, "sigma_cross");
  expectRelNear(tracker.sigma_roll_rad, tracker_default.sigma_roll_rad, "sigma_roll");
  EXPECT_DOUBLE_EQ(tracker.latency_s, tracker_default.latency_s);
  EXPECT_EQ(tracker.q_bs.coeffs(), Quaternion(1, 0, 0, 0).coeffs());  // default.yaml: boresight -z
  EXPECT_EQ(tracker.boresight_s, tracker_default.boresight_s);
  EXPECT_DOUBLE_EQ(tracker.dropout_probability, tracker_default.dropout_probability);
  expectRelNear(tracker.sun_exclusion_rad, tracker_default.sun_exclusion_rad, "sun");
  EXPECT_TRUE(tracker.earth_exclusion_enabled);
  expectRelNear(tracker.earth_exclusion_margin_rad, tracker_default.earth_exclusion_margin_rad,
                "earth");
  EXPECT_DOUBLE_EQ(tracker.max_rate_rad_s, tracker_default.max_rate_rad_s);
  EXPECT_NEAR(sunDirectionFromScenario(scenario).norm(), 1.0, 1e-15);
}

TEST(SensorScenario, MemsOverlayGivesMemsGradeGyroAndLeavesTheRest) {
  const Scenario scenario =
      Scenario::load(std::string(ATTSIM_SOURCE_DIR) + "/scenarios/mems_gyro.yaml");
  const GyroParams gyro = gyroParamsFromScenario(scenario);
  expectRelNear(gyro.arw, arwFromDegPerSqrtHour(0.3), "arw");
  expectRelNear(gyro.bias_instability, rateFromDegPerHour(5.0), "bias_instability");
  EXPECT_DOUBLE_EQ(gyro.rrw, 0.0);
  expectRelNear(gyro.initial_bias_b[1], rateFromDegPerHour(-5.0), "initial bias");
  EXPECT_DOUBLE_EQ(gyro.rate_hz, GyroParams{}.rate_hz);  // untouched keys keep the default
  expectRelNear(starTrackerParamsFromScenario(scenario).sigma_cross_rad,
                StarTrackerParams{}.sigma_cross_rad, "star tracker untouched");
}

TEST(SensorScenario, ValueTheModelRejectsIsAScenarioErrorNamingTheKey) {
  try {
    starTrackerParamsFromScenario(
        Scenario::load("", {"sensors.star_tracker.boresight_s=[1, 0, 0]"}));
    FAIL() << "expected ScenarioError";
  } catch (const ScenarioError& error) {
    EXPECT_NE(std::string(error.what()).find("boresight_s"), std::string::npos) << error.what();
  }
  // earth_exclusion_deg: 0 switches the Earth check off, as default.yaml documents.
  EXPECT_FALSE(starTrackerParamsFromScenario(
                   Scenario::load("", {"sensors.star_tracker.earth_exclusion_deg=0"}))
                   .earth_exclusion_enabled);
}

}  // namespace
}  // namespace attsim
