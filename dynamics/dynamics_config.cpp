#include "dynamics/dynamics_config.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace attsim::dynamics {
namespace {

constexpr double kRadPerDeg = M_PI / 180.0;
constexpr const char* kCheckpointMagic = "attsim-dynamics-checkpoint 1";

// A period in whole microseconds from a duration in seconds; throws naming the key otherwise.
SimMicros wholeMicros(double seconds, const std::string& key) {
  if (!std::isfinite(seconds) || seconds < 0.0) {
    throw std::invalid_argument(key + ": must be a finite number >= 0 s");
  }
  const SimMicros micros = secondsToMicros(seconds);
  if (std::fabs(microsToSeconds(micros) - seconds) > 1e-9 * std::max(1.0, seconds)) {
    throw std::invalid_argument(key + ": must be a whole number of microseconds");
  }
  return micros;
}

void requireMultiple(SimMicros value, SimMicros base, const std::string& what) {
  if (base <= 0 || value % base != 0) {
    throw std::invalid_argument(what);
  }
}

}  // namespace

void DynamicsProcessParams::validate() const {
  model.validate();
  const SimMicros step_us = model.stepUs();
  if (model.wheels.size() > 127) {
    throw std::invalid_argument(
        "spacecraft.wheels: at most 127 (num_wheels is an int8 on the wire)");
  }
  if (duration_us < 0) throw std::invalid_argument("run.duration: must be >= 0");
  requireMultiple(truth_period_us, step_us,
                  "run.truth_rate_hz: the truth period must be a multiple of run.step");
  if (controller_enabled) {
    // The controller acts at t_c on the gyro sample at t_c, made from the truth at t_c.
    requireMultiple(control_period_us, truth_period_us,
                    "controller.rate_hz: the control period must be a multiple of the truth "
                    "period (1/run.truth_rate_hz)");
  }
  if (command_timeout_us <= 0)
    throw std::invalid_argument("controller.command_timeout: must be > 0");
  if (!(lockstep_timeout_s > 0.0)) throw std::invalid_argument("run.lockstep_timeout: must be > 0");
  if (checkpoint_interval_us < 0)
    throw std::invalid_argument("run.checkpoint_interval: must be >= 0");
  if (checkpoint_interval_us > 0) {
    requireMultiple(checkpoint_interval_us, truth_period_us,
                    "run.checkpoint_interval: must be a multiple of the truth period");
  }
  if (clock != "lockstep" && clock != "realtime") {
    throw std::invalid_argument("run.clock: must be lockstep or realtime");
  }
}

Params dynamicsParamsFromScenario(const Scenario& scenario) {
  Params params;
  params.step = scenario.getDouble("run.step");
  params.inertia_b = scenario.getMat3("spacecraft.inertia");
  const std::size_t num_wheels = scenario.listSize("spacecraft.wheels");
  for (std::size_t i = 0; i < num_wheels; ++i) {
    const std::string key = "spacecraft.wheels[" + std::to_string(i) + "].";
    ReactionWheelParams wheel;
    wheel.axis_b = scenario.getVec3(key + "axis_b");
    wheel.inertia = scenario.getDouble(key + "inertia");
    wheel.max_torque = scenario.getDouble(key + "max_torque");
    wheel.max_speed = scenario.getDouble(key + "max_speed");
    wheel.viscous_friction = scenario.getDouble(key + "viscous_friction");
    params.wheels.push_back(wheel);
  }
  params.orbit.altitude = scenario.getDouble("orbit.altitude");
  params.orbit.inclination_rad = scenario.getDouble("orbit.inclination_deg") * kRadPerDeg;
  params.orbit.raan_rad = scenario.getDouble("orbit.raan_deg") * kRadPerDeg;
  params.orbit.phase_rad = scenario.getDouble("orbit.phase_deg") * kRadPerDeg;
  params.orbit.mu = scenario.getDouble("orbit.mu");
  params.disturbances.gravity_gradient = scenario.getBool("disturbances.gravity_gradient");
  params.disturbances.constant_torque_b = scenario.getVec3("disturbances.constant_torque_b");
  params.disturbances.torque_noise_sigma = scenario.getDouble("disturbances.torque_noise_sigma");
  const std::int64_t seed = scenario.getInt("run.seed");
  if (seed < 0) throw ScenarioError(scenario.sourceName() + ": run.seed: must be >= 0");
  params.seed = static_cast<std::uint64_t>(seed);
  try {
    params.validate();
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(scenario.sourceName() + ": " + error.what());
  }
  return params;
}

DynamicsProcessParams dynamicsProcessParamsFromScenario(const Scenario& scenario) {
  DynamicsProcessParams p;
  p.model = dynamicsParamsFromScenario(scenario);
  p.initial_q_ib = scenario.getQuaternion("spacecraft.initial.q_ib");
  p.initial_omega_b = scenario.getVec3("spacecraft.initial.omega_b");
  const std::string& file = scenario.sourceName();
  try {
    p.duration_us = wholeMicros(scenario.getDouble("run.duration"), "run.duration");
    p.truth_period_us =
        RateSchedule::fromHz(scenario.getDouble("run.truth_rate_hz"), "run.truth_rate_hz").period();
    p.controller_enabled = scenario.getBool("processes.controller.enabled");
    p.control_period_us =
        RateSchedule::fromHz(scenario.getDouble("controller.rate_hz"), "controller.rate_hz")
            .period();
    p.command_timeout_us =
        wholeMicros(scenario.getDouble("controller.command_timeout"), "controller.command_timeout");
    p.lockstep_timeout_s = scenario.getDouble("run.lockstep_timeout");
    p.checkpoint_interval_us =
        wholeMicros(scenario.getDouble("run.checkpoint_interval"), "run.checkpoint_interval");
    p.logger_enabled =
        scenario.has("processes.logger") && scenario.getBool("processes.logger.enabled");
    p.clock = scenario.getString("run.clock");
    p.validate();
  } catch (const std::invalid_argument& error) {
    throw ScenarioError(file + ": " + error.what());
  }
  return p;
}

namespace {

// to = from; a few wheels: an element loop when the size already matches (a reused message).
void copyInto(const std::vector<double>& from, std::vector<double>& to) {
  if (to.size() != from.size()) {
    to = from;
    return;
  }
  for (std::size_t k = 0; k < from.size(); ++k) to[k] = from[k];
}

}  // namespace

attitude_truth_t truthToMessage(const Truth& truth) {
  attitude_truth_t msg{};
  truthToMessage(truth, msg);
  return msg;
}

void truthToMessage(const Truth& truth, attitude_truth_t& msg) {
  msg.header = header_t{};
  msg.header.sim_utime = truth.time_us;
  // memcpy: the same values as element assignments, without the compiler's checks whether msg
  // overlaps truth (it cannot).
  const Vec4& q = truth.q_ib.coeffs();  // scalar-last storage, canonical (q4 >= 0)
  std::memcpy(msg.q_ib, q.data(), sizeof msg.q_ib);
  std::memcpy(msg.omega_b, truth.omega_b.data(), sizeof msg.omega_b);
  std::memcpy(msg.alpha_b, truth.alpha_b.data(), sizeof msg.alpha_b);
  std::memcpy(msg.torque_control_b, truth.torque_control_b.data(), sizeof msg.torque_control_b);
  // The message has one disturbance field; wheel friction is internal (body <-> rotor) and is
  // not a disturbance of the system, so it is not added here.
  std::memcpy(msg.torque_disturbance_b, truth.torque_disturbance_b.data(),
              sizeof msg.torque_disturbance_b);
  std::memcpy(msg.h_total_i, truth.h_total_i.data(), sizeof msg.h_total_i);
  std::memcpy(msg.theta_b, truth.theta_b.data(), sizeof msg.theta_b);
  std::memcpy(msg.position_i, truth.position_i.data(), sizeof msg.position_i);
  msg.num_wheels = static_cast<std::int8_t>(truth.wheel_speed.size());
  copyInto(truth.wheel_speed, msg.wheel_speed);
  copyInto(truth.wheel_torque, msg.wheel_torque);
  msg.kinetic_energy = truth.kinetic_energy;
}

namespace detail {

// Why an ACTUATOR_CMD is unusable (commandFromMessage), "" when it is usable.
std::string commandProblem(const actuator_command_t& message, const Params& params) {
  const double bound = params.max_command_magnitude;
  auto check = [bound](double value, const std::string& name) -> std::string {
    if (!std::isfinite(value)) return name + ": not finite";
    if (std::fabs(value) > bound) {
      return name + ": |" + std::to_string(value) + "| N m beyond the plausible " +
             std::to_string(bound) + " N m (corrupt command)";
    }
    return std::string();
  };
  for (int i = 0; i < 3; ++i) {
    std::string why = check(message.torque_b[i], "torque_b[" + std::to_string(i) + "]");
    if (!why.empty()) return why;
  }
  if (message.num_wheels < 0 ||
      static_cast<std::size_t>(message.num_wheels) != message.wheel_torque.size()) {
    return "wheel_torque: size " + std::to_string(message.wheel_torque.size()) + " != num_wheels " +
           std::to_string(message.num_wheels);
  }
  if (static_cast<std::size_t>(message.num_wheels) != params.wheels.size()) {
    return "num_wheels: " + std::to_string(message.num_wheels) + " but the spacecraft has " +
           std::to_string(params.wheels.size());
  }
  for (std::size_t k = 0; k < message.wheel_torque.size(); ++k) {
    std::string why = check(message.wheel_torque[k], "wheel_torque[" + std::to_string(k) + "]");
    if (!why.empty()) return why;
  }
  if (message.valid_from_sim_utime < 0) return "valid_from_sim_utime: negative";
  return std::string();
}

// commandProblem(message, params).empty() without building any text (one command per control
// instant): the same conditions, in the same order (CommandFastCheckAgreesWithTheNamedChecks).
bool commandUsable(const actuator_command_t& message, const Params& params) {
  const double bound = params.max_command_magnitude;
  auto usable = [bound](double value) {
    return std::isfinite(value) && !(std::fabs(value) > bound);
  };
  for (int i = 0; i < 3; ++i) {
    if (!usable(message.torque_b[i])) return false;
  }
  if (message.num_wheels < 0 ||
      static_cast<std::size_t>(message.num_wheels) != message.wheel_torque.size() ||
      static_cast<std::size_t>(message.num_wheels) != params.wheels.size()) {
    return false;
  }
  for (const double value : message.wheel_torque) {
    if (!usable(value)) return false;
  }
  return message.valid_from_sim_utime >= 0;
}

}  // namespace detail

std::string commandFromMessage(const actuator_command_t& message, const Params& params,
                               ActuatorCommand* command) {
  if (!detail::commandUsable(message, params)) return detail::commandProblem(message, params);
  command->torque_b = Vec3(message.torque_b[0], message.torque_b[1], message.torque_b[2]);
  command->wheel_torque = message.wheel_torque;
  return std::string();
}

void writeCheckpoint(const std::string& path, const Checkpoint& checkpoint) {
  const std::string temp = path + ".tmp";
  {
    std::ofstream out(temp, std::ios::trunc);
    out << kCheckpointMagic << '\n'
        << "active_command_valid_from " << checkpoint.active_command_valid_from << '\n'
        << "last_command_instant_seen " << checkpoint.last_command_instant_seen << '\n'
        << checkpoint.state.serialize();
    out.flush();
    if (!out) throw std::runtime_error("cannot write checkpoint " + temp);
  }
  // fsync the data before the rename, so the rename can never expose an empty file.
  FILE* file = std::fopen(temp.c_str(), "r");
  if (file != nullptr) {
    fsync(fileno(file));
    std::fclose(file);
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    throw std::runtime_error("cannot rename " + temp + " to " + path + ": " + std::strerror(errno));
  }
}

Checkpoint readCheckpoint(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("no checkpoint at " + path);
  std::string magic;
  std::getline(in, magic);
  if (magic != kCheckpointMagic) throw std::runtime_error(path + ": not a dynamics checkpoint");
  Checkpoint checkpoint;
  std::string key;
  in >> key >> checkpoint.active_command_valid_from;
  if (key != "active_command_valid_from") throw std::runtime_error(path + ": corrupt checkpoint");
  in >> key >> checkpoint.last_command_instant_seen;
  if (key != "last_command_instant_seen" || !in) {
    throw std::runtime_error(path + ": corrupt checkpoint");
  }
  in.ignore(1, '\n');
  std::stringstream rest;
  rest << in.rdbuf();
  try {
    checkpoint.state = State::deserialize(rest.str());
  } catch (const std::invalid_argument& error) {
    throw std::runtime_error(path + ": " + error.what());
  }
  return checkpoint;
}

}  // namespace attsim::dynamics
