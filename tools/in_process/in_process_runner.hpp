// In-process runner: attsim-dynamics, attsim-gyro, attsim-star-tracker and attsim-controller in
// one loop with no LCM (DESIGN.md §5 `--in-process`; the engine for Monte Carlo and the speed
// reference). It follows notes/protocol.md's lockstep timing exactly and passes the same message
// structs the processes exchange, built and checked by the same adapter functions
// (dynamics_config, sensor_messages, controller_config), so one scenario gives the same physics
// as the multi-process run:
//   for each truth instant t = k T_truth:
//     truth(t) -> GyroSampler / StarTrackerSampler (GYRO at t, STAR_TRACKER published at t)
//     if t is a control instant: the controller consumes the inputs with sim_utime <= t (GYRO
//       before STAR_TRACKER) and its ACTUATOR_CMD (valid from t) is held by the dynamics
//     integrate to the next truth instant.
// Truth values the processes never see (the gyro's true bias) are read from the models to form
// estimation errors and NEES.
#pragma once

#include <cstdint>
#include <vector>

#include "core/quaternion.hpp"
#include "core/scenario.hpp"

namespace attsim {

struct InProcessOptions {
  bool keep_records = true;     // [-] keep one StepRecord per control instant
  double window_start_s = 0.0;  // [s] summary statistics use control instants in
  double window_end_s = 1e300;  // [s]   [window_start_s, window_end_s]
};

// The state at one control instant t_c, after the controller acted.
struct StepRecord {
  double t_s = 0.0;      // [s] control instant
  std::int8_t mode = 0;  // attitude_reference_t.mode
  bool estimator_initialised = false;
  bool coasting = false;
  Vec3 pointing_error_b = Vec3::Zero();  // [rad] true attitude vs reference, body frame
                                         //   (q_true = q_ref ⊗ δq(δθ)); 0 without a reference
  Vec3 estimation_error_b = Vec3::Zero();  // [rad] q_true = q̂ ⊗ δq(δθ), body frame
  Vec3 bias_error_b = Vec3::Zero();        // [rad/s] true gyro bias − estimated
  Vec3 sigma_att_rad = Vec3::Zero();       // [rad] estimator's 1σ per axis
  double nees = 0.0;                  // [-] xᵀP⁻¹x of x = [δθ; Δβ] (0 if not initialised)
  Quaternion q_true_ib;               // [-] true attitude (ATT_TRUTH at t_c)
  Vec3 omega_b = Vec3::Zero();        // [rad/s] true body rate
  double reference_rate_rad_s = 0.0;  // [rad/s] |ω_ref| (a slew profile is moving)
  Vec3 torque_b = Vec3::Zero();       // [N m] commanded body torque
  double max_wheel_speed_fraction = 0.0;  // [-] max_k |Ω_k| / Ω_max,k (true speeds)
};

// Summary over the window of InProcessOptions (only instants with an initialised estimator count
// for the estimator figures; every instant with an attitude reference counts for pointing).
struct InProcessSummary {
  int samples = 0;                       // control instants in the window
  Vec3 pointing_rms_b = Vec3::Zero();    // [rad] per axis
  double pointing_max_rad = 0.0;         // [rad] max |δθ|
  Vec3 estimation_rms_b = Vec3::Zero();  // [rad] per axis
  double mean_nees = 0.0;                // [-] mean of the 6-state NEES
  int nees_samples = 0;
  double fraction_within_3sigma = 0.0;    // [-] share of (instant, axis) with |δθ| < 3σ
  double max_wheel_speed_fraction = 0.0;  // [-] over the whole run
  double final_rate_rad_s = 0.0;          // [rad/s] |ω| at the end of the run
};

struct InProcessResult {
  std::vector<StepRecord> records;
  InProcessSummary summary;
  double sim_seconds = 0.0;                // [s] simulated
  double wall_seconds = 0.0;               // [s] spent
  std::int64_t star_tracker_rejected = 0;  // gated out by the MEKF
  std::int64_t star_tracker_invalid = 0;   // flagged invalid by the tracker (dropout, exclusion...)
  std::int64_t star_tracker_too_old = 0;   // exposure older than the MEKF's history
  std::int64_t messages_rejected = 0;      // adapter checks failed (should be 0)
};

// Runs the whole scenario (run.duration). Throws ScenarioError for a bad scenario.
InProcessResult runInProcess(const Scenario& scenario, const InProcessOptions& options = {});

}  // namespace attsim
