#include "sensors/sensor_scenario.hpp"

#include <stdexcept>
#include <string>

namespace attsim {

namespace {
constexpr const char* kGyro = "sensors.gyro.";
constexpr const char* kStarTracker = "sensors.star_tracker.";

template <typename Params>
Params validated(Params params, const Scenario& scenario, const char* section) {
  try {
    params.validate();
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(scenario.sourceName() + ": " + section + ": " + error.what());
  }
  return params;
}
}  // namespace

GyroParams gyroParamsFromScenario(const Scenario& scenario) {
  const std::string s = kGyro;
  GyroParams p;
  p.rate_hz = scenario.getDouble(s + "rate_hz");
  p.arw = scenario.getDouble(s + "arw");
  p.rrw = scenario.getDouble(s + "rrw");
  p.initial_bias_b = scenario.getVec3(s + "initial_bias_b");
  p.scale_factor_ppm = scenario.getVec3(s + "scale_factor_ppm");
  p.misalignment_rad = scenario.getVec3(s + "misalignment_rad");
  p.bias_instability = scenario.getDouble(s + "bias_instability");
  p.bias_correlation_time = scenario.getDouble(s + "bias_correlation_time");
  p.quantization_rad = scenario.getDouble(s + "quantization_rad");
  p.max_rate_rad_s = scenario.getDouble(s + "max_rate");
  return validated(p, scenario, "sensors.gyro");
}

StarTrackerParams starTrackerParamsFromScenario(const Scenario& scenario) {
  const std::string s = kStarTracker;
  StarTrackerParams p;
  p.rate_hz = scenario.getDouble(s + "rate_hz");
  p.sigma_cross_rad = radFromArcsec(scenario.getDouble(s + "sigma_cross_arcsec"));
  p.sigma_roll_rad = radFromArcsec(scenario.getDouble(s + "sigma_roll_arcsec"));
  p.latency_s = scenario.getDouble(s + "latency");
  p.q_bs = scenario.getQuaternion(s + "q_bs");
  p.boresight_s = scenario.getVec3(s + "boresight_s");
  p.dropout_probability = scenario.getDouble(s + "dropout_probability");
  p.sun_exclusion_rad = radFromDeg(scenario.getDouble(s + "sun_exclusion_deg"));
  // default.yaml: earth_exclusion_deg is the cone beyond the limb, 0 = off.
  const double earth_exclusion_deg = scenario.getDouble(s + "earth_exclusion_deg");
  p.earth_exclusion_enabled = earth_exclusion_deg > 0.0;
  p.earth_exclusion_margin_rad = radFromDeg(earth_exclusion_deg);
  p.max_rate_rad_s = scenario.getDouble(s + "max_rate");
  return validated(p, scenario, "sensors.star_tracker");
}

Vec3 sunDirectionFromScenario(const Scenario& scenario) {
  return scenario.getVec3(std::string(kStarTracker) + "sun_direction_i").normalized();
}

}  // namespace attsim
