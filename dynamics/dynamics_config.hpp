// The dynamics component's adapter layer (no LCM transport, no logging): scenario -> parameters,
// model Truth -> attitude_truth_t, actuator_command_t -> model input (with validation), and the
// checkpoint file of attsim-dynamics. attsim-dynamics (dynamics_main.cpp) and the in-process runner
// both use it, so the two cannot disagree on what a scenario key or a message field means.
#pragma once

#include <cstdint>
#include <string>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "dynamics/rigid_body_model.hpp"

namespace attsim::dynamics {

// Everything attsim-dynamics reads from a scenario (run, spacecraft, orbit, disturbances,
// controller.rate_hz / command_timeout, processes.controller / logger .enabled).
struct DynamicsProcessParams {
  Params model;                           // [-] the rigid-body model's parameters
  Quaternion initial_q_ib;                // [-] spacecraft.initial.q_ib, body -> inertial
  Vec3 initial_omega_b = Vec3::Zero();    // [rad/s] spacecraft.initial.omega_b
  SimMicros duration_us = 0;              // [us] run.duration
  SimMicros truth_period_us = 10000;      // [us] 1 / run.truth_rate_hz (a multiple of the step)
  bool controller_enabled = true;         // [-] processes.controller.enabled: wait for commands
  SimMicros control_period_us = 50000;    // [us] 1 / controller.rate_hz (a multiple of the step)
  SimMicros command_timeout_us = 500000;  // [us] controller.command_timeout (realtime watchdog)
  double lockstep_timeout_s = 30.0;       // [s] run.lockstep_timeout: wall time a stall may last
  SimMicros checkpoint_interval_us = 0;   // [us] run.checkpoint_interval; 0: no checkpoints
  bool logger_enabled = false;            // [-] processes.logger.enabled: logger flow control
  std::string clock = "lockstep";         // [-] run.clock (the --clock flag overrides it)

  // Throws std::invalid_argument naming the scenario key at fault.
  void validate() const;
};

// Scenario -> model parameters only (the in-process runner's entry point).
// Throws ScenarioError (bad or missing key) or std::invalid_argument (model rejects a value).
Params dynamicsParamsFromScenario(const Scenario& scenario);
// Scenario -> everything the process needs. Validates; errors name the scenario key.
DynamicsProcessParams dynamicsProcessParamsFromScenario(const Scenario& scenario);

// Truth -> ATT_TRUTH payload. header.sim_utime = truth.time_us; utime/seq/publisher_id are the
// node's. Quaternion canonical (q4 >= 0, Truth already is). Wheel vectors sized num_wheels.
attitude_truth_t truthToMessage(const Truth& truth);
// The same into `msg`, every field overwritten (the in-process runner reuses one message, so its
// wheel vectors keep their capacity: no allocation per truth instant).
void truthToMessage(const Truth& truth, attitude_truth_t& msg);

// ACTUATOR_CMD -> model input. Returns "" and fills *command when the message is usable, else a
// one-line reason naming the field: non-finite values, wrong array length, a wheel count that is
// not the model's, a negative valid_from, or a magnitude beyond params.max_command_magnitude
// (corrupt, not something to saturate). Saturation to the wheels' limits is the model's job.
std::string commandFromMessage(const actuator_command_t& message, const Params& params,
                               ActuatorCommand* command);

namespace detail {
// commandFromMessage's check in two parts: without text (every command), and the reason for a
// command that fails it. Declared for the test that keeps them equal.
bool commandUsable(const actuator_command_t& message, const Params& params);
std::string commandProblem(const actuator_command_t& message, const Params& params);
}  // namespace detail

// What a checkpoint holds: the model state (exact) and the process's command bookkeeping.
struct Checkpoint {
  State state;                                  // [-] RigidBodyModel::state(), bit exact
  std::int64_t active_command_valid_from = -1;  // [us] valid_from of the held command; -1: none
  std::int64_t last_command_instant_seen = -1;  // [us] newest valid_from received (lockstep wait)
};

// File name of the checkpoint inside --run-dir.
constexpr const char* kCheckpointFileName = "dynamics.checkpoint";

// Writes atomically (temp file in the same directory, fsync, rename), so a kill at any moment
// leaves either the previous checkpoint or the new one. Throws std::runtime_error on I/O failure.
void writeCheckpoint(const std::string& path, const Checkpoint& checkpoint);
// Throws std::runtime_error when the file is missing or not a checkpoint.
Checkpoint readCheckpoint(const std::string& path);

}  // namespace attsim::dynamics
