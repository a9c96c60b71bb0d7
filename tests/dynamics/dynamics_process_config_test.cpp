// dynamics/dynamics_config: scenario -> params, truth -> message, command validation, checkpoints.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <map>

#include "core/message_checks.hpp"
#include "dynamics/dynamics_config.hpp"
#include "tests/support/random_pick.hpp"
#include "tests/support/temp_dir.hpp"

namespace attsim::dynamics {
namespace {

TEST(DynamicsConfig, DefaultScenarioMapsEveryKeyTheProcessReads) {
  const Scenario scenario = Scenario::load("");
  const DynamicsProcessParams p = dynamicsProcessParamsFromScenario(scenario);
  EXPECT_EQ(p.model.stepUs(), 1000);
  EXPECT_EQ(p.truth_period_us, 10000);
  EXPECT_EQ(p.control_period_us, 50000);
  EXPECT_EQ(p.command_timeout_us, 500000);
  EXPECT_EQ(p.duration_us, 600 * kMicrosPerSecond);
  EXPECT_EQ(p.checkpoint_interval_us, 10 * kMicrosPerSecond);
  EXPECT_TRUE(p.controller_enabled);
  ASSERT_EQ(p.model.wheels.size(), 4u);
  EXPECT_NEAR(p.model.wheels[1].axis_b.norm(), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(p.model.orbit.inclination_rad, 97.4 * M_PI / 180.0);
  EXPECT_EQ(p.model.inertia_b, scenario.getMat3("spacecraft.inertia"));
}

TEST(DynamicsConfig, ControlPeriodThatIsNotATruthMultipleIsAScenarioError) {
  // 30 Hz is a whole number of us? No (33333.3 us): the scenario loader refuses it; 40 Hz
  // (25 ms) is valid for the loader but not a multiple of the 10 ms truth period.
  const Scenario scenario = Scenario::load("", {"controller.rate_hz=40"});
  EXPECT_THROW(dynamicsProcessParamsFromScenario(scenario), ScenarioError);
  const Scenario disabled =
      Scenario::load("", {"controller.rate_hz=40", "processes.controller.enabled=false"});
  EXPECT_NO_THROW(dynamicsProcessParamsFromScenario(disabled));
}

actuator_command_t validCommand(std::size_t wheels) {
  actuator_command_t msg{};
  msg.num_wheels = static_cast<std::int8_t>(wheels);
  msg.wheel_torque.assign(wheels, 0.01);
  msg.valid_from_sim_utime = 50000;
  return msg;
}

TEST(DynamicsConfig, CommandValidationRejectsCorruptValuesAndWrongSizes) {
  Params params;
  params.wheels.resize(4);
  ActuatorCommand command;
  EXPECT_EQ(commandFromMessage(validCommand(4), params, &command), "");
  EXPECT_EQ(command.wheel_torque.size(), 4u);

  auto reason = [&](actuator_command_t msg) {
    ActuatorCommand unused;
    return commandFromMessage(msg, params, &unused);
  };
  actuator_command_t msg = validCommand(4);
  msg.torque_b[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(reason(msg).find("torque_b[1]"), std::string::npos);
  msg = validCommand(4);
  msg.wheel_torque[3] = -std::numeric_limits<double>::infinity();
  EXPECT_NE(reason(msg).find("wheel_torque[3]"), std::string::npos);
  msg = validCommand(4);
  msg.wheel_torque[0] = 10 * params.max_command_magnitude;
  EXPECT_NE(reason(msg).find("corrupt"), std::string::npos);
  EXPECT_NE(reason(validCommand(3)).find("num_wheels"), std::string::npos);
  msg = validCommand(4);
  msg.num_wheels = 5;  // length field and vector disagree
  EXPECT_NE(reason(msg).find("size"), std::string::npos);
  msg = validCommand(4);
  msg.valid_from_sim_utime = -1;
  EXPECT_NE(reason(msg).find("valid_from"), std::string::npos);
}

TEST(DynamicsConfig, TruthMessageCarriesTheModelTruthAndPassesTheContract) {
  Params params;
  params.wheels.resize(2);
  params.wheels[1].axis_b = Vec3::UnitY();
  RigidBodyModel model(params);
  model.setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 2, 3).normalized(), 2.5),
                             Vec3(0.01, -0.02, 0.03), {10.0, -20.0});
  model.advance(137);
  const Truth truth = model.truth();
  const attitude_truth_t msg = truthToMessage(truth);
  EXPECT_EQ(firstContractViolation(msg), "");
  EXPECT_EQ(msg.header.sim_utime, 137000);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(msg.q_ib[i], truth.q_ib.coeffs()[i]);
  EXPECT_GE(msg.q_ib[3], 0.0);
  EXPECT_EQ(msg.num_wheels, 2);
  EXPECT_EQ(msg.wheel_speed, truth.wheel_speed);
  EXPECT_EQ(msg.h_total_i[2], truth.h_total_i[2]);
  EXPECT_EQ(msg.theta_b[0], truth.theta_b[0]);
  EXPECT_EQ(msg.kinetic_energy, truth.kinetic_energy);
}

TEST(DynamicsConfig, CheckpointRoundTripRestoresTheRunBitForBit) {
  Params params;
  params.wheels.resize(3);
  params.disturbances.torque_noise_sigma = 1e-5;
  RigidBodyModel original(params);
  original.setInitialConditions(Quaternion::fromAxisAngle(Vec3::UnitZ(), 1.0),
                                Vec3(0.05, 0.01, -0.02));
  ActuatorCommand command;
  command.wheel_torque = {0.01, -0.02, 0.03};
  ASSERT_TRUE(original.setCommand(command));
  original.advance(1234);

  const std::filesystem::path dir = attsim_test::freshTempDir("attsim-ckpt-");
  const std::string path = (dir / "checkpoint").string();
  Checkpoint checkpoint{original.state(), 1200000, 1250000};
  writeCheckpoint(path, checkpoint);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp")) << "temp file renamed away";
  const Checkpoint back = readCheckpoint(path);
  std::filesystem::remove_all(dir);
  EXPECT_EQ(back.active_command_valid_from, 1200000);
  EXPECT_EQ(back.last_command_instant_seen, 1250000);

  RigidBodyModel restored(params);
  restored.setState(back.state);
  original.advance(500);
  restored.advance(500);
  EXPECT_EQ(restored.state().serialize(), original.state().serialize());
  EXPECT_THROW(readCheckpoint(path), std::runtime_error);
}

// commandFromMessage checks every ACTUATOR_CMD without building text and names the reason only
// for a refused one: both parts must agree on every command. Fields drawn on both sides of every
// bound (magnitude, finiteness, wheel counts and vector sizes, valid_from); 200,000, seeded.
TEST(DynamicsProcessConfig, CommandFastCheckAgreesWithTheNamedChecks) {
  attsim_test::RandomPick pick(20261221);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  int accepted = 0;
  std::map<std::string, int> reasons;  // refusals by the field named first
  for (int i = 0; i < 200'000; ++i) {
    Params params;
    params.max_command_magnitude = pick({1e3, 0.5});
    params.wheels.resize(static_cast<std::size_t>(pick({0, 3, 4, 4})));
    const double bound = params.max_command_magnitude;
    auto value = [&] {
      return pick({0.0, -0.0, 0.25, -bound, bound, bound * 1.0000001, nan, inf});
    };
    actuator_command_t message{};
    for (double& t : message.torque_b) t = pick({0, 0, 1}) == 0 ? value() : 0.1;
    message.num_wheels = static_cast<std::int8_t>(pick({0, 3, 4, 4, 4, -1, 5}));
    const int size = pick({0, 0, 0, 1}) == 1 ? static_cast<int>(pick({0, 3, 4, 5}))
                                             : std::max(0, static_cast<int>(message.num_wheels));
    message.wheel_torque.resize(static_cast<std::size_t>(size));
    for (double& t : message.wheel_torque) t = pick({0, 0, 0, 1}) == 1 ? value() : -0.01;
    message.valid_from_sim_utime = static_cast<std::int64_t>(pick({0, 50'000, 50'000, -1}));
    const bool fast = detail::commandUsable(message, params);
    const std::string text = detail::commandProblem(message, params);
    ASSERT_EQ(fast, text.empty()) << "command " << i << ": named checks say '" << text << "'";
    if (fast) ++accepted;
    if (!fast) ++reasons[text.substr(0, text.find_first_of(":["))];
  }
  // Acceptance and every one of the named checks drawn often enough to mean something.
  EXPECT_GT(accepted, 1'000);
  for (const char* field : {"torque_b", "wheel_torque", "num_wheels", "valid_from_sim_utime"}) {
    EXPECT_GT(reasons[field], 100) << field;
  }
}

}  // namespace
}  // namespace attsim::dynamics
