// Inputs and output shared by the attitude estimators (MEKF and the truth pass-through).
// Times are simulation time in µs since scenario start (header_t.sim_utime), so a measurement's
// exposure time can be matched exactly against gyro sample times.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "core/quaternion.hpp"

namespace attsim {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// One rate-integrating gyro sample (gyro_t): the increment covers (sim_utime - dt, sim_utime].
// Not named GyroSample: sensors/gyro_model.hpp has an attsim::GyroSample (the sensor's output), and
// two classes of one name in one namespace break any program linking both (the in-process runner).
struct GyroIncrement {
  std::int64_t sim_utime = 0;  // [µs] end of the sample interval
  double dt_s = 0.0;           // [s] sample interval
  Vec3 delta_theta_b =
      Vec3::Zero();             // [rad] measured angle increment over the interval, body frame
  Vec3 omega_b = Vec3::Zero();  // [rad/s] measured rate at the end of the interval, body frame
  bool valid = true;
};

// One star-tracker attitude (star_tracker_t), already rotated to the body frame by the sensor
// (q_ib = q_is ⊗ q_bs*). Its noise is specified in the sensor frame.
struct StarTrackerMeasurement {
  std::int64_t exposure_sim_utime = 0;  // [µs] instant the attitude refers to
  Quaternion q_ib;                      // [-] measured body->inertial attitude
  double sigma_cross_rad = 0.0;         // [rad] 1σ noise about the sensor x and y axes
  double sigma_roll_rad = 0.0;          // [rad] 1σ noise about the boresight (sensor z)
  bool valid = true;
};

enum class EstimatorState : std::int8_t { kUninitialised = 0, kConverging = 1, kTracking = 2 };

// What every estimator publishes (attitude_estimate_t plus the full covariance).
struct AttitudeEstimate {
  std::int64_t sim_utime = 0;         // [µs] time the estimate refers to
  Quaternion q_ib;                    // [-] estimated body->inertial attitude, q4 >= 0
  Vec3 omega_b = Vec3::Zero();        // [rad/s] ω̂ = ω̃ - β̂, body frame
  Vec3 gyro_bias_b = Vec3::Zero();    // [rad/s] β̂, body frame
  Vec3 sigma_att_rad = Vec3::Zero();  // [rad] 1σ of the body-frame attitude error per axis
  Vec3 sigma_bias = Vec3::Zero();     // [rad/s] 1σ of the bias error per axis
  Mat6 covariance = Mat6::Zero();     // [rad², rad²/s, rad²/s²] P of [δθ_b; Δβ]
  EstimatorState state = EstimatorState::kUninitialised;
};

}  // namespace attsim
