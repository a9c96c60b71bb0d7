// Pass-through "estimator" for debugging the loop without estimation error (controller.estimator:
// truth): it reports the true attitude and rate in the same struct the MEKF fills.
#pragma once

#include <cstdint>

#include "controller/estimator_types.hpp"

namespace attsim {

class TruthEstimator {
 public:
  // q_ib, omega_b as in attitude_truth_t.
  void setTruth(std::int64_t sim_utime, const Quaternion& q_ib, const Vec3& omega_b) {
    estimate_.sim_utime = sim_utime;
    estimate_.q_ib = q_ib.normalized().canonical();
    estimate_.omega_b = omega_b;
    estimate_.state = EstimatorState::kTracking;  // zero error, zero covariance
  }
  const AttitudeEstimate& estimate() const { return estimate_; }

 private:
  AttitudeEstimate estimate_;
};

}  // namespace attsim
