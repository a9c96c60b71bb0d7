// The LCM side shared by attsim-controller and attsim-simple-controller (notes/protocol.md), as
// sensors/sensor_process is for the sensors: the common CLI, the scenario, the node, the input
// and SIM_COMMAND subscriptions and the clock-mode loop. A main supplies only what its controller
// does at an input and at a control instant (ControllerLogic).
//
//   subscribes GYRO, STAR_TRACKER (ATT_TRUTH instead with controller.estimator: truth, for a
//              program that reads it), SIM_COMMAND
//   publishes  ACTUATOR_CMD, ATT_ESTIMATE, ATT_REFERENCE at every control instant t_c = k T_ctrl
//
// --clock lockstep: inputs InOrder (LockstepInputQueue); acts at t_c only when every input due by
//   t_c has arrived. While it waits it asks for the missing ones (node.requestMissing) every 5 ms
//   of wall time, starting only after a first 5 ms (the due input is normally a hop away: asking
//   at once sent a RESEND on most control frames of a loss-free run), warns once per second
//   (heartbeat STALLED) and fails after run.lockstep_timeout. A lost input is re-requested until
//   that timeout, not given up after the node's default 10 requests. A first start (--instance 1)
//   is owed every input from seq 0; a restart (--instance > 1) joins a running simulation whose
//   early inputs are gone from the publishers' histories and starts at the first it hears.
// --clock realtime: inputs Latest, applied on arrival; control instants run as the inputs'
//   simulation time passes them.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "controller/controller_config.hpp"

namespace attsim {

// What a controller does, with no LCM: inputs in simulation-time order, then a step at each
// control instant (ControllerCore's interface).
class ControllerLogic {
 public:
  virtual ~ControllerLogic() = default;
  virtual void onGyro(const GyroIncrement& sample) = 0;
  virtual void onStarTracker(const StarTrackerMeasurement& measurement) = 0;
  virtual void onTruth(SimMicros sim_utime, const Quaternion& q_ib, const Vec3& omega_b) = 0;
  // A live command (SIM_COMMAND), applied at the next control instant.
  virtual void command(const GuidanceCommand& command) = 0;
  virtual ControlStepOutput step(SimMicros t_c) = 0;
  // Appended to the "stopped: ..." log line (e.g. ", 3 star-tracker measurements gated out").
  virtual std::string stopSummary() const { return ""; }
};

struct ControllerProgram {
  std::string name;         // process name: heartbeat, SIM_COMMAND target, log lines
  std::string description;  // CLI help text
  // false: the program flies on the sensors only; controller.estimator: truth is warned about
  // and ignored (it subscribes STAR_TRACKER, not ATT_TRUTH).
  bool reads_truth = true;
  // Builds the controller from the scenario's configuration.
  std::function<std::unique_ptr<ControllerLogic>(const ControllerConfig&)> make;
};

// The whole process: parses argv (core/cli.hpp addNodeOptions), loads the scenario (a
// ScenarioError: one line, exit kConfigErrorExitCode), runs until SIGINT/SIGTERM (exit 0) or a
// lockstep timeout / fatal error (exit 1). Returns the exit code.
int runControllerProcess(int argc, char** argv, const ControllerProgram& program);

}  // namespace attsim
