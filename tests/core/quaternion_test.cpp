#include "core/quaternion.hpp"

#include <gtest/gtest.h>

namespace attsim {
namespace {

// DESIGN.md §2: the case that tells body-rate kinematics from the literal reading of seed eq 32.
TEST(QuaternionKinematics, BodyRateConventionCase) {
  const Quaternion q0 = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  const Vec3 omega_b(0.1, 0.0, 0.0);
  const Quaternion q = propagateWithBodyRate(q0, omega_b, 10.0);
  EXPECT_NEAR(q.x(), 0.339005, 1e-6);
  EXPECT_NEAR(q.y(), 0.339005, 1e-6);
  EXPECT_NEAR(q.z(), 0.620545, 1e-6);
  EXPECT_NEAR(q.w(), 0.620545, 1e-6);
}

}  // namespace
}  // namespace attsim
