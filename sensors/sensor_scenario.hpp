// Scenario keys (sensors.gyro.*, sensors.star_tracker.*, see scenarios/default.yaml) -> model
// parameters, in one place for the gyro and star-tracker processes and the in-process runner.
// The scenario has already converted data-sheet alternates to SI; this converts the remaining
// _arcsec / _deg keys and validates. No LCM, no logging: errors are thrown.
#pragma once

#include "core/scenario.hpp"
#include "sensors/gyro_model.hpp"
#include "sensors/star_tracker_model.hpp"

namespace attsim {

// Throws ScenarioError naming the key and the scenario file when a value fails the model's
// validate().
GyroParams gyroParamsFromScenario(const Scenario& scenario);
StarTrackerParams starTrackerParamsFromScenario(const Scenario& scenario);
// The scenario's fixed Sun direction (sensors.star_tracker.sun_direction_i), unit, inertial; the
// adapter passes it in StarTrackerTruth::sun_direction_i.
Vec3 sunDirectionFromScenario(const Scenario& scenario);

}  // namespace attsim
