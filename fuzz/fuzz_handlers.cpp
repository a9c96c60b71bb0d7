// libFuzzer target: the message handlers of the processes, past decoding — what each process does
// with a decoded message (the adapters in dynamics/dynamics_config, sensors/sensor_messages and
// controller/controller_config, which the *_main.cpp handlers call), on the default scenario:
//  - attsim-dynamics: ACTUATOR_CMD -> commandFromMessage -> RigidBodyModel::setCommand -> steps;
//  - attsim-gyro / attsim-star-tracker: ATT_TRUTH -> truthProblem, thetaFromTruth,
//    starTrackerTruthFromMessage;
//  - attsim-controller: GYRO, STAR_TRACKER, ATT_TRUTH, SIM_COMMAND -> *FromMessage ->
//    ControllerCore (MEKF, guidance, control law, allocation) -> step at each control instant.
//
// Input: a sequence of records [type byte][length byte][payload]; each payload gets its type's
// fingerprint in front and goes through decodeChecked (as LcmNode does), then to the handler
// when it passes. Properties: no crash, no UB; whatever the accepted inputs, the dynamics state
// and every controller output (estimate, reference, torque) stay finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "controller/controller_config.hpp"
#include "core/message_checks.hpp"
#include "core/scenario.hpp"
#include "dynamics/dynamics_config.hpp"
#include "dynamics/rigid_body_model.hpp"
#include "fuzz/fuzz_common.hpp"
#include "sensors/sensor_messages.hpp"
#include "sensors/sensor_scenario.hpp"

namespace {
using namespace attsim;
using namespace attsim::dynamics;

struct World {
  Scenario scenario = Scenario::load("");
  Params dynamics_params = dynamicsParamsFromScenario(scenario);
  ControllerConfig controller_config = controllerConfigFromScenario(scenario);
  RateSchedule truth_schedule = RateSchedule::fromHz(scenario.getDouble("run.truth_rate_hz"), "truth");
  Vec3 sun_i = sunDirectionFromScenario(scenario);
};

const World& world() {
  static const World w;
  return w;
}

bool finite(const Vec3& v) { return v.allFinite(); }

void checkTruth(const RigidBodyModel& model) {
  const Truth t = model.truth();
  if (!finite(t.omega_b) || !std::isfinite(t.q_ib.w()) || !t.q_ib.vec().allFinite() ||
      !std::isfinite(t.kinetic_energy)) {
    fuzz::fail("dynamics state not finite after accepted commands");
  }
  for (double w : t.wheel_speed) {
    if (!std::isfinite(w)) fuzz::fail("wheel speed not finite");
  }
}

void checkOutput(const ControlStepOutput& out) {
  if (!finite(out.torque_b) || !out.wheel_torque.allFinite()) fuzz::fail("command not finite");
  if (!finite(out.estimate.omega_b) || !out.estimate.q_ib.vec().allFinite() ||
      !std::isfinite(out.estimate.q_ib.w()) || !out.estimate.covariance.allFinite()) {
    fuzz::fail("estimate not finite");
  }
  if (!out.reference.q_ib.vec().allFinite() || !finite(out.reference.omega_b)) {
    fuzz::fail("reference not finite");
  }
}

template <class T>
bool decode(const std::uint8_t* body, std::size_t size, T& out) {
  const std::vector<std::uint8_t> bytes = fuzz::withFingerprint<T>(body, size);
  return decodeChecked(bytes.data(), static_cast<int>(bytes.size()), out).ok();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const World& w = world();
  RigidBodyModel model(w.dynamics_params);
  ControllerCore core(w.controller_config);
  const SimMicros control_period = w.controller_config.control.period();
  SimMicros next_control = 0;
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::uint8_t kind = data[at];
    const std::size_t length = std::min<std::size_t>(data[at + 1], size - at - 2);
    const std::uint8_t* body = data + at + 2;
    at += 2 + length;
    switch (kind % 5) {
      case 0: {
        actuator_command_t msg;
        ActuatorCommand command;
        if (decode(body, length, msg) &&
            commandFromMessage(msg, model.params(), &command).empty()) {
          (void)model.setCommand(command);
          model.advance(10);
          checkTruth(model);
        }
        break;
      }
      case 1: {
        attitude_truth_t msg;
        if (!decode(body, length, msg)) break;
        if (truthProblem(msg, w.truth_schedule).empty()) {
          const Vec3 theta = thetaFromTruth(msg);
          const StarTrackerTruth st = starTrackerTruthFromMessage(msg, w.sun_i);
          (void)st;
          if (!finite(theta)) fuzz::fail("theta_b of an accepted truth not finite");
        }
        Quaternion q;
        Vec3 omega;
        if (truthFromMessage(msg, q, omega).empty()) core.onTruth(msg.header.sim_utime, q, omega);
        break;
      }
      case 2: {
        gyro_t msg;
        GyroIncrement sample;
        if (decode(body, length, msg) &&
            gyroIncrementFromMessage(msg, w.controller_config, sample).empty()) {
          core.onGyro(sample);
        }
        break;
      }
      case 3: {
        star_tracker_t msg;
        StarTrackerMeasurement m;
        if (decode(body, length, msg) && starTrackerFromMessage(msg, m).empty()) {
          (void)core.onStarTracker(m);
        }
        break;
      }
      case 4: {
        sim_command_t msg;
        GuidanceCommand command;
        if (decode(body, length, msg) &&
            guidanceCommandFromMessage(msg, w.controller_config, next_control, command).empty()) {
          core.command(command);
        }
        break;
      }
    }
    checkOutput(core.step(next_control));
    next_control += control_period;
  }
  return 0;
}
