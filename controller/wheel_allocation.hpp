// Reaction-wheel torque allocation: minimum-norm pseudo-inverse for any number of wheels.
// Wheel k with spin axis a_k (body frame) and motor torque τ_k gains ḣ_k = τ_k; the body feels the
// reaction -a_k τ_k, so a desired body torque u needs -A τ = u, A = [a_1 … a_N]:
//   τ = -A⁺ u,  A⁺ = Aᵀ (A Aᵀ)⁻¹  (the least Σ τ_k² among all exact solutions).
// Limits: a wheel at its speed limit gets no torque that would speed it up further (the others
// re-solve without it); if any |τ_k| then exceeds its torque limit the WHOLE vector is scaled, so
// the body torque keeps its direction.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/quaternion.hpp"

namespace attsim {

struct WheelSpec {
  Vec3 axis_b = Vec3::UnitX();  // [-] spin axis, body frame (normalised on use)
  double inertia = 0.01;        // [kg m²] about the spin axis
  double max_torque = 0.1;      // [N m] motor torque limit
  double max_speed = 600.0;     // [rad/s] speed limit relative to the body
};

// Four wheels on a pyramid about body z: azimuths 45°, 135°, 225°, 315°, elevation from the xy
// plane (default atan(1/√2) = 35.26°, which makes A Aᵀ = (4/3) I: the same capability about every
// axis).
std::vector<WheelSpec> pyramidWheels(double elevation_rad = 0.6154797086703873,
                                     double inertia = 0.01, double max_torque = 0.1,
                                     double max_speed = 600.0);

struct WheelAllocationParams {
  std::vector<WheelSpec> wheels = pyramidWheels();
  double momentum_warning_fraction = 0.8;  // [-] speed fraction that raises the momentum flag
  void validate() const;
};

struct WheelAllocation {
  Eigen::VectorXd wheel_torque;           // [N m] motor torque per wheel
  Vec3 achieved_torque_b = Vec3::Zero();  // [N m] -A τ, the body torque these produce
  double torque_scale = 1.0;              // [-] scale applied for the torque limits (1: none)
  bool torque_limited = false;
  std::vector<bool> speed_limited;  // wheel k was excluded at its speed limit
};

struct MomentumReport {
  Eigen::VectorXd speed_fraction;        // [-] |Ω_k| / Ω_max,k
  double max_speed_fraction = 0.0;       // [-]
  bool near_saturation = false;          // max fraction above momentum_warning_fraction
  Vec3 wheel_momentum_b = Vec3::Zero();  // [N m s] Σ a_k I_k Ω_k
};

class WheelAllocator {
 public:
  explicit WheelAllocator(const WheelAllocationParams& params);

  // wheel_speed: Ω_k [rad/s] relative to the body. dt_s > 0 also scales the torque so that no wheel
  // is driven past its speed limit within the next dt_s.
  WheelAllocation allocate(const Vec3& torque_desired_b, const Eigen::VectorXd& wheel_speed,
                           double dt_s = 0.0) const;
  // [N m] largest body torque along a unit axis with every wheel inside its torque limit.
  double maxTorqueAlong(const Vec3& axis_b) const;
  MomentumReport momentum(const Eigen::VectorXd& wheel_speed) const;
  Vec3 wheelMomentum_b(const Eigen::VectorXd& wheel_speed) const;

  int wheelCount() const { return static_cast<int>(params_.wheels.size()); }
  const Eigen::Matrix<double, 3, Eigen::Dynamic>& axisMatrix() const { return axes_b_; }   // A
  const Eigen::Matrix<double, Eigen::Dynamic, 3>& pseudoInverse() const { return pinv_; }  // A⁺

 private:
  WheelAllocationParams params_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> axes_b_;
  Eigen::Matrix<double, Eigen::Dynamic, 3> pinv_;
};

}  // namespace attsim
