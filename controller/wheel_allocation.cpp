#include "controller/wheel_allocation.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace attsim {

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}
// For a literal: no std::string is built unless it throws (allocate and wheelMomentum_b check
// every control step; their messages are longer than the short-string buffer, a heap allocation).
void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

Eigen::Matrix<double, Eigen::Dynamic, 3> minimumNormInverse(const Eigen::MatrixXd& a) {
  // Complete orthogonal decomposition gives the Moore-Penrose inverse, A⁺ = Aᵀ(AAᵀ)⁻¹ at full rank
  // and still the least-squares minimum-norm answer when excluded wheels leave fewer than three
  // axes.
  return a.completeOrthogonalDecomposition().pseudoInverse();
}
}  // namespace

std::vector<WheelSpec> pyramidWheels(double elevation_rad, double inertia, double max_torque,
                                     double max_speed) {
  constexpr double kQuarterPi = 0.78539816339744831;
  std::vector<WheelSpec> wheels;
  for (int k = 0; k < 4; ++k) {
    const double azimuth = kQuarterPi * (2 * k + 1);
    WheelSpec w;
    w.axis_b = Vec3(std::cos(elevation_rad) * std::cos(azimuth),
                    std::cos(elevation_rad) * std::sin(azimuth), std::sin(elevation_rad));
    w.inertia = inertia;
    w.max_torque = max_torque;
    w.max_speed = max_speed;
    wheels.push_back(w);
  }
  return wheels;
}

void WheelAllocationParams::validate() const {
  require(!wheels.empty(), "WheelAllocationParams.wheels must not be empty");
  Eigen::MatrixXd a(3, wheels.size());
  for (std::size_t k = 0; k < wheels.size(); ++k) {
    const std::string at = "WheelAllocationParams.wheels[" + std::to_string(k) + "].";
    require(wheels[k].axis_b.allFinite() && wheels[k].axis_b.norm() > 0.0,
            at + "axis_b must be nonzero");
    require(wheels[k].inertia > 0.0, at + "inertia must be > 0");
    require(wheels[k].max_torque > 0.0, at + "max_torque must be > 0");
    require(wheels[k].max_speed > 0.0, at + "max_speed must be > 0");
    a.col(static_cast<Eigen::Index>(k)) = wheels[k].axis_b.normalized();
  }
  require(a.fullPivLu().rank() == 3, "WheelAllocationParams.wheels must span three axes");
  require(momentum_warning_fraction > 0.0 && momentum_warning_fraction <= 1.0,
          "WheelAllocationParams.momentum_warning_fraction must be in (0, 1]");
}

WheelAllocator::WheelAllocator(const WheelAllocationParams& params) : params_(params) {
  params_.validate();
  axes_b_.resize(3, wheelCount());
  for (int k = 0; k < wheelCount(); ++k) axes_b_.col(k) = params_.wheels[k].axis_b.normalized();
  pinv_ = minimumNormInverse(axes_b_);
}

WheelAllocation WheelAllocator::allocate(const Vec3& torque_desired_b,
                                         const Eigen::VectorXd& wheel_speed, double dt_s) const {
  const int n = wheelCount();
  require(wheel_speed.size() == n, "WheelAllocator::allocate: wheel_speed has the wrong size");
  WheelAllocation out;
  out.speed_limited.assign(static_cast<std::size_t>(n), false);
  Eigen::VectorXd tau = -pinv_ * torque_desired_b;
  // Exclude wheels at their speed limit whose torque would push them further; re-solve with the
  // rest. Each pass excludes at least one more wheel, so n passes suffice.
  for (int pass = 0; pass < n; ++pass) {
    bool changed = false;
    for (int k = 0; k < n; ++k) {
      const bool at_limit = std::abs(wheel_speed[k]) >= params_.wheels[k].max_speed;
      if (!out.speed_limited[k] && at_limit && tau[k] * wheel_speed[k] > 0.0) {
        out.speed_limited[k] = true;
        changed = true;
      }
    }
    if (!changed) break;
    Eigen::MatrixXd a_active = axes_b_;
    for (int k = 0; k < n; ++k) {
      if (out.speed_limited[k]) a_active.col(k).setZero();
    }
    tau = -minimumNormInverse(a_active) * torque_desired_b;
  }
  double scale = 1.0;
  for (int k = 0; k < n; ++k) {
    const WheelSpec& w = params_.wheels[k];
    if (std::abs(tau[k]) > w.max_torque) scale = std::min(scale, w.max_torque / std::abs(tau[k]));
    if (dt_s > 0.0 && tau[k] * wheel_speed[k] > 0.0) {
      // Room left before the speed limit, as torque over dt: |Ω + τ dt / I| ≤ Ω_max.
      const double room = std::max(0.0, w.max_speed - std::abs(wheel_speed[k])) * w.inertia / dt_s;
      if (std::abs(tau[k]) > room) scale = std::min(scale, room / std::abs(tau[k]));
    }
  }
  out.torque_scale = scale;
  out.torque_limited = scale < 1.0;
  tau *= scale;  // the same products as tau * scale, without another vector
  out.wheel_torque = std::move(tau);
  out.achieved_torque_b = -axes_b_ * out.wheel_torque;
  return out;
}

double WheelAllocator::maxTorqueAlong(const Vec3& axis_b) const {
  const Eigen::VectorXd per_unit = pinv_ * axis_b.normalized();
  double limit = std::numeric_limits<double>::infinity();
  for (int k = 0; k < wheelCount(); ++k) {
    if (std::abs(per_unit[k]) > 0.0) {
      limit = std::min(limit, params_.wheels[k].max_torque / std::abs(per_unit[k]));
    }
  }
  return limit;
}

Vec3 WheelAllocator::wheelMomentum_b(const Eigen::VectorXd& wheel_speed) const {
  require(wheel_speed.size() == wheelCount(), "WheelAllocator: wheel_speed has the wrong size");
  Vec3 h = Vec3::Zero();
  for (int k = 0; k < wheelCount(); ++k) {
    h += axes_b_.col(k) * (params_.wheels[k].inertia * wheel_speed[k]);
  }
  return h;
}

MomentumReport WheelAllocator::momentum(const Eigen::VectorXd& wheel_speed) const {
  MomentumReport report;
  report.wheel_momentum_b = wheelMomentum_b(wheel_speed);
  report.speed_fraction.resize(wheelCount());
  for (int k = 0; k < wheelCount(); ++k) {
    report.speed_fraction[k] = std::abs(wheel_speed[k]) / params_.wheels[k].max_speed;
  }
  report.max_speed_fraction = report.speed_fraction.maxCoeff();
  report.near_saturation = report.max_speed_fraction > params_.momentum_warning_fraction;
  return report;
}

}  // namespace attsim
