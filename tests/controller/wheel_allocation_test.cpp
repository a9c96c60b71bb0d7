#include "controller/wheel_allocation.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>

#include "core/random.hpp"

namespace attsim {
namespace {

constexpr double kTight = 1e-14;  // [N m] rounding of a 3×4 pseudo-inverse product

TEST(WheelAllocator, PyramidTorquesReproduceDesiredBodyTorqueWithMinimumNorm) {
  const WheelAllocator alloc{WheelAllocationParams{}};
  const auto& a = alloc.axisMatrix();
  EXPECT_LT((a * a.transpose() - 4.0 / 3.0 * Mat3::Identity()).norm(), 1e-14);  // isotropic pyramid
  // Null space of A (one dimension for four wheels): minimum norm means τ ⊥ null(A).
  const Eigen::VectorXd null =
      Eigen::JacobiSVD<Eigen::MatrixXd>(a, Eigen::ComputeFullV).matrixV().col(3);
  Random rng(5, "allocation");
  for (int i = 0; i < 100; ++i) {
    const Vec3 u(0.05 * rng.normal(), 0.05 * rng.normal(), 0.05 * rng.normal());
    const WheelAllocation w = alloc.allocate(u, Eigen::VectorXd::Zero(4));
    if (w.torque_limited) continue;
    EXPECT_LT((a * w.wheel_torque + u).norm(), kTight);  // B τ_w = -τ_desired
    EXPECT_LT((w.achieved_torque_b - u).norm(), kTight);
    EXPECT_LT(std::abs(w.wheel_torque.dot(null)), kTight);
  }
}

TEST(WheelAllocator, TorqueLimitScalesWholeVectorKeepingDirection) {
  const WheelAllocator alloc{WheelAllocationParams{}};
  const Vec3 u(0.5, -0.3, 0.2);  // far beyond 0.1 N m wheels
  const WheelAllocation w = alloc.allocate(u, Eigen::VectorXd::Zero(4));
  EXPECT_TRUE(w.torque_limited);
  EXPECT_NEAR(w.wheel_torque.cwiseAbs().maxCoeff(), 0.1, 1e-15);
  EXPECT_LT(w.achieved_torque_b.normalized().cross(u.normalized()).norm(), 1e-14);
  EXPECT_GT(w.achieved_torque_b.dot(u), 0.0);
  // maxTorqueAlong is exactly the largest unscaled torque along that axis.
  const double max_along = alloc.maxTorqueAlong(u.normalized());
  EXPECT_NEAR(w.achieved_torque_b.norm(), max_along, 1e-14);
  EXPECT_FALSE(alloc.allocate(u.normalized() * max_along * (1 - 1e-9), Eigen::VectorXd::Zero(4))
                   .torque_limited);
}

TEST(WheelAllocator, WheelAtSpeedLimitGetsNoTorquePushingItFurther) {
  const WheelAllocator alloc{WheelAllocationParams{}};
  const Vec3 u(0.01, 0.02, -0.015);
  const WheelAllocation free = alloc.allocate(u, Eigen::VectorXd::Zero(4));
  // Put wheel k at its limit in the direction its torque would push it.
  for (int k = 0; k < 4; ++k) {
    Eigen::VectorXd speed = Eigen::VectorXd::Constant(4, 100.0);
    speed[k] = std::copysign(600.0, free.wheel_torque[k]);
    const WheelAllocation w = alloc.allocate(u, speed);
    EXPECT_TRUE(w.speed_limited[k]);
    EXPECT_LE(w.wheel_torque[k] * speed[k], 0.0);
    EXPECT_LT((w.achieved_torque_b - u).norm(), kTight);  // three wheels still span the body
    // The opposite torque (which slows it) is still allowed.
    speed[k] = -speed[k];
    EXPECT_FALSE(alloc.allocate(u, speed).speed_limited[k]);
  }
  // Predicted overspeed within dt: the vector is scaled so that the wheel just reaches its limit.
  Eigen::VectorXd speed = Eigen::VectorXd::Zero(4);
  speed[0] = std::copysign(599.9, free.wheel_torque[0]);
  const double dt = 0.05;
  const WheelAllocation w = alloc.allocate(u, speed, dt);
  EXPECT_LE(std::abs(speed[0] + w.wheel_torque[0] * dt / 0.01), 600.0 + 1e-9);
  EXPECT_LT(w.achieved_torque_b.normalized().cross(u.normalized()).norm(), 1e-14);
}

TEST(WheelAllocator, MomentumReportFlagsWheelsAboveEightyPercent) {
  const WheelAllocator alloc{WheelAllocationParams{}};
  Eigen::VectorXd speed(4);
  speed << 100, -200, 300, -470;
  EXPECT_FALSE(alloc.momentum(speed).near_saturation);
  speed[3] = -490;
  const MomentumReport r = alloc.momentum(speed);
  EXPECT_TRUE(r.near_saturation);
  EXPECT_NEAR(r.max_speed_fraction, 490.0 / 600.0, 1e-15);
  EXPECT_LT((r.wheel_momentum_b - 0.01 * alloc.axisMatrix() * speed).norm(), 1e-15);
}

TEST(WheelAllocator, AnyNumberOfWheels) {
  WheelAllocationParams p;
  p.wheels.clear();
  for (const Vec3& axis : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)})
    p.wheels.push_back({axis, 0.01, 0.1, 600});
  const WheelAllocator three(p);
  const Vec3 u(0.01, -0.02, 0.03);
  EXPECT_LT((three.allocate(u, Eigen::VectorXd::Zero(3)).wheel_torque + u).norm(), kTight);
  Random rng(9, "six-wheels");
  p.wheels.clear();
  for (int k = 0; k < 6; ++k) {
    p.wheels.push_back({Vec3(rng.normal(), rng.normal(), rng.normal()), 0.01, 0.1, 600});
  }
  const WheelAllocator six(p);
  EXPECT_LT((six.allocate(u, Eigen::VectorXd::Zero(6)).achieved_torque_b - u).norm(), kTight);
  p.wheels.resize(2);
  EXPECT_THROW(WheelAllocator{p}, std::invalid_argument);  // two wheels cannot span three axes
}

}  // namespace
}  // namespace attsim
