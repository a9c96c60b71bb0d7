// attsim-controller without LCM: scenario -> model parameters and schedule, the per-control-instant
// logic shared by the process (controller_main.cpp) and the in-process runner
// (tools/in_process/), and the message <-> model struct mapping with validation.
//
// Timing (notes/protocol.md): the controller acts at every control instant t_c = k T_ctrl. Before
// acting it consumes, in simulation-time order (ties: GYRO before STAR_TRACKER), every input with
// header.sim_utime <= t_c; ControllerCore does not order inputs itself, its callers do
// (LockstepInputQueue below for the process, the runner's loop for the in-process run).
//
// Wheel speeds: the controller does not subscribe ATT_TRUTH (DESIGN.md §1), so it dead-reckons
// each rotor's absolute axial momentum g_k from its own commanded (torque-limited) motor torques,
// ġ_k = τ_k (rigid_body_model.hpp), and gets the relative speed Ω_k = g_k / Jw_k - a_k·ω̂. This is
// exact without friction and speed clipping; a restarted controller starts again from g = 0.
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_estimate_t.hpp"
#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/sim_command_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "controller/control_law.hpp"
#include "controller/guidance.hpp"
#include "controller/mekf.hpp"
#include "controller/truth_estimator.hpp"
#include "controller/wheel_allocation.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"

namespace attsim {

enum class EstimatorKind { kMekf, kTruth };

// One guidance command, from controller.schedule or from SIM_COMMAND.
struct GuidanceCommand {
  SimMicros at_sim_utime = 0;      // [µs] when it takes effect (schedule `at`)
  std::string verb;                // idle | detumble | hold | slew | track
  std::optional<Quaternion> q_ib;  // [-] target (slew: required; hold: optional)
  std::string reference;           // track: nadir | spin
  Vec3 axis_i = Vec3::UnitZ();     // [-] track spin: unit axis, inertial
  double rate_rad_s = 0.0;         // [rad/s] track spin rate
  // Empty when the command is well formed, else what is wrong with it.
  std::string problem() const;
};

struct ControllerConfig {
  RateSchedule control;                   // controller.rate_hz
  RateSchedule gyro;                      // sensors.gyro.rate_hz
  RateSchedule star_tracker;              // sensors.star_tracker.rate_hz
  RateSchedule truth;                     // run.truth_rate_hz
  double gyro_max_rate_rad_s = 0.5;       // [rad/s] sensors.gyro.max_rate (range per axis)
  SimMicros star_tracker_latency_us = 0;  // [µs] sensors.star_tracker.latency
  EstimatorKind estimator = EstimatorKind::kMekf;
  MekfParams mekf;
  GuidanceParams guidance;
  ControlLawParams control_law;
  WheelAllocationParams allocation;       // wheels empty: ideal body-torque actuator (num_wheels 0)
  CircularOrbit orbit;                    // for nadir tracking
  std::vector<GuidanceCommand> schedule;  // time order
  double command_timeout_s = 0.5;         // [s] controller.command_timeout (dynamics' watchdog)
  // [s] no accepted star-tracker update for this long: the estimate is flagged as coasting.
  double star_tracker_stale_s = 1.0;
  // [s] no gyro sample for this long: the MEKF is propagated on the last rate to t_c.
  double gyro_stale_s = 0.05;
  bool idealActuator() const { return allocation.wheels.empty(); }
};

// Throws ScenarioError naming the key and the file.
ControllerConfig controllerConfigFromScenario(const Scenario& scenario);

// What the controller publishes at one control instant (model side of the three messages).
struct ControlStepOutput {
  SimMicros sim_utime = 0;
  AttitudeEstimate estimate;
  bool estimator_initialised = false;
  bool coasting = false;  // stale star tracker or gyro: the estimate is propagated on the last rate
  std::int64_t rejected_measurements = 0;
  AttitudeReference reference;
  ControlOutput control;
  Vec3 torque_b = Vec3::Zero();  // [N m] commanded body torque
  Eigen::VectorXd wheel_torque;  // [N m] per wheel (size 0: ideal actuator)
  MomentumReport momentum;       // from the dead-reckoned wheel speeds
  std::string note;              // for the heartbeat ("" when nominal)
};

// ---- guidance commands: the schedule and live commands ---------------------------------------
// A controller's scheduled (controller.schedule) and live (SIM_COMMAND) commands, applied to its
// Guidance at control instants; shared by ControllerCore and attsim-simple-controller.
class GuidanceCommands {
 public:
  explicit GuidanceCommands(const ControllerConfig& config);  // its schedule and orbit
  // A live command: applied at the next control instant.
  void push(const GuidanceCommand& command) { pending_.push_back(command); }
  // At control instant t_c (increasing): the scheduled commands due by t_c (at the first call,
  // e.g. a restart mid-run, only the last one due: the mode the run is in), ahead of the live ones
  // still waiting, applied in order at t_c with the attitude estimate q_ib. One that needs an
  // attitude while have_attitude is false waits, with all after it, for the first estimate, and
  // the rate is damped meanwhile (a restarted controller must not leave the body free).
  void applyDue(SimMicros t_c, Guidance& guidance, bool have_attitude, const Quaternion& q_ib);
  std::int64_t unknownVerbs() const { return unknown_verbs_; }

 private:
  // Applies one now; false if it needs an attitude that does not exist yet.
  bool apply(const GuidanceCommand& command, double t_s, Guidance& guidance, bool have_attitude,
             const Quaternion& q_ib);

  std::vector<GuidanceCommand> schedule_;  // time order
  CircularOrbit orbit_;                    // for nadir tracking
  std::size_t next_scheduled_ = 0;
  bool first_step_ = true;
  std::deque<GuidanceCommand> pending_;  // waiting for the next control instant or an estimate
  std::int64_t unknown_verbs_ = 0;
};

// ---- wheels: dead-reckoned speeds and allocation ---------------------------------------------
// The wheel side of a control instant, shared by ControllerCore and attsim-simple-controller: the
// rotors' absolute momentum g_k dead-reckoned from the commanded (torque-limited) motor torques
// (header comment), the relative speeds Ω_k from g_k and the rate estimate, and the minimum-norm
// allocation (WheelAllocator) of the body torque on those speeds. No wheels: an ideal actuator,
// nothing allocated.
struct WheelStep {
  Eigen::VectorXd wheel_torque;  // [N m] motor torque per wheel (size 0: ideal actuator)
  MomentumReport momentum;       // of the speeds the allocation used
  std::string note;              // "wheels near saturation", or "" (for the heartbeat)
};

class WheelDeadReckoning {
 public:
  explicit WheelDeadReckoning(const WheelAllocationParams& allocation);
  bool ideal() const { return wheels_.empty(); }
  // Ω_k = g_k / Jw_k - a_k·ω̂ from the rate estimate ω̂ [rad/s], body frame.
  void updateSpeeds(const Vec3& omega_b);
  // [N m s] Σ a_k Jw_k Ω_k at the speeds of the last updateSpeeds (zero for an ideal actuator).
  Vec3 wheelMomentum_b() const;
  // Allocates torque_b [N m] at those speeds, then dead-reckons g_k over the hold interval dt_s
  // [s] with each motor torque clipped to its limit (ġ_k = τ_k).
  WheelStep allocate(const Vec3& torque_b, double dt_s);
  const std::vector<double>& speeds() const { return wheel_speed_; }
  // [N m] torque available along a unit body axis for a control law whose per-axis limit is
  // per_axis_max_torque (it scales the vector, so along ê it allows max/‖ê‖∞), the wheels' limit
  // too unless ideal. For Guidance::setTorqueCapability; refers to this object.
  std::function<double(const Vec3&)> torqueCapability(double per_axis_max_torque) const;

 private:
  const Eigen::VectorXd& speedVector() const { return speed_vector_; }
  std::vector<WheelSpec> wheels_;
  WheelAllocator allocator_;
  std::vector<double> rotor_momentum_;  // [N m s] g_k, dead-reckoned
  std::vector<double> wheel_speed_;     // [rad/s] Ω_k relative to the body, from g_k and ω̂
  Eigen::VectorXd speed_vector_;        // the same values, for the allocator (no copy per step)
};

class ControllerCore {
 public:
  explicit ControllerCore(const ControllerConfig& config);

  // Inputs, in simulation-time order (callers order them; see header comment).
  void onGyro(const GyroIncrement& sample);
  MeasurementOutcome onStarTracker(const StarTrackerMeasurement& measurement);
  void onTruth(SimMicros sim_utime, const Quaternion& q_ib, const Vec3& omega_b);
  // A live command (SIM_COMMAND): applied at the next control instant.
  void command(const GuidanceCommand& command);

  // Acts at control instant t_c (must be a control instant, increasing).
  ControlStepOutput step(SimMicros t_c);

  const ControllerConfig& config() const { return config_; }
  const Mekf& mekf() const { return mekf_; }
  const std::vector<double>& wheelSpeedEstimate() const { return wheels_.speeds(); }
  std::int64_t rejectedCommands() const { return commands_.unknownVerbs(); }

 private:
  bool estimatorInitialised() const;
  AttitudeEstimate currentEstimate() const;

  ControllerConfig config_;
  Mekf mekf_;
  TruthEstimator truth_;
  bool have_truth_ = false;
  Guidance guidance_;
  QuaternionFeedbackControl control_law_;
  WheelDeadReckoning wheels_;
  GuidanceCommands commands_;
  SimMicros last_gyro_utime_ = -1;
  SimMicros last_star_update_utime_ = -1;  // exposure time of the last accepted measurement
  Vec3 last_gyro_rate_b_ = Vec3::Zero();
};

// ---- messages <-> model structs ------------------------------------------------------------
// Each from*Message returns "" and fills `out` when the message may be used, else the reason
// naming the field (the caller counts it with node.countRejected(channel, why) and does not
// apply it). Beyond finiteness, every accepted value is physically plausible for the scenario,
// so that no accepted message can make the estimate or the command non-finite (a hostile or
// corrupt datagram of ~1e185 rad/s did, fuzz/corpus/fuzz_handlers):
//  - GYRO: |omega_b[i]| <= kGyroRangeMargin x sensors.gyro.max_rate (the sensor clips each axis
//    at its range), |delta_theta_b[i]| <= the same rate x interval_s; a valid sample's interval
//    is at least one gyro period, and no interval starts before t = 0 (interval_s <=
//    header.sim_utime + one period: the t = 0 sample with rejected truth carries one period);
//  - STAR_TRACKER: a valid sample's sigmas within [kMinStarTrackerSigmaRad,
//    kMaxStarTrackerSigmaRad];
//  - ATT_TRUTH: firstContractViolation (body rate and running angle bounded there);
//  - SIM_COMMAND: a track-spin rate within controller.limits.max_rate.
constexpr double kGyroRangeMargin = 2.0;            // [-] see controller_config.cpp
constexpr double kMinStarTrackerSigmaRad = 1e-9;    // [rad] see controller_config.cpp
constexpr double kMaxStarTrackerSigmaRad = 0.1;     // [rad] see controller_config.cpp
std::string gyroIncrementFromMessage(const gyro_t& msg, const ControllerConfig& config,
                                     GyroIncrement& out);
std::string starTrackerFromMessage(const star_tracker_t& msg, StarTrackerMeasurement& out);
std::string truthFromMessage(const attitude_truth_t& msg, Quaternion& q_ib, Vec3& omega_b);
std::string guidanceCommandFromMessage(const sim_command_t& msg, const ControllerConfig& config,
                                       SimMicros now_sim_utime, GuidanceCommand& out);

actuator_command_t actuatorCommandToMessage(const ControlStepOutput& out);
// The same into `msg`, every field overwritten (a reused message keeps its wheel vector's capacity).
void actuatorCommandToMessage(const ControlStepOutput& out, actuator_command_t& msg);
attitude_estimate_t estimateToMessage(const ControlStepOutput& out);
attitude_reference_t referenceToMessage(const ControlStepOutput& out);

// ---- lockstep input bookkeeping --------------------------------------------------------------
// Holds received GYRO / STAR_TRACKER / ATT_TRUTH samples and says when every input due by a
// control instant t_c has arrived (protocol.md): gyro instants <= t_c, star-tracker samples whose
// publication instant (first truth instant >= exposure + latency) is <= t_c, truth at t_c when
// the truth estimator is used. Inputs at or before `start` (a restart joining a running
// simulation) are not owed.
class LockstepInputQueue {
 public:
  explicit LockstepInputQueue(const ControllerConfig& config);
  void addGyro(SimMicros sim_utime, const GyroIncrement& sample, bool usable);
  void addStarTracker(SimMicros sim_utime, const StarTrackerMeasurement& m, bool usable);
  void addTruth(SimMicros sim_utime, const Quaternion& q_ib, const Vec3& omega_b, bool usable);
  // First simulation time seen on any input (-1 before any).
  SimMicros firstSeen() const { return first_seen_; }
  // The first control instant this controller acts at (>= first input seen).
  SimMicros firstControlInstant() const;
  // Names of the channels (GYRO, STAR_TRACKER, ATT_TRUTH) whose due message by t_c is missing.
  std::vector<std::string> missingBy(SimMicros t_c) const;
  // Feeds every held input with sim_utime <= t_c to the controller (ControllerCore or any type
  // with its onTruth / onGyro / onStarTracker), in time order; at equal times truth first (it is
  // the source the sensors sampled), then GYRO, then STAR_TRACKER (protocol.md).
  template <class Controller>
  void deliverUpTo(SimMicros t_c, Controller& controller);

 private:
  struct Entry {
    bool usable = false;  // false: arrived (it counts as received) but rejected for content
    GyroIncrement gyro;
    StarTrackerMeasurement star;
    Quaternion q_ib;
    Vec3 omega_b = Vec3::Zero();
  };
  void noteSeen(SimMicros t);
  ControllerConfig config_;
  SimMicros first_seen_ = -1;
  SimMicros last_gyro_ = -1, last_star_ = -1, last_truth_ = -1;
  // Newest control instant delivered: an input at or before it arriving later (a restarted
  // sensor or dynamics replaying its stream) would be applied twice or out of order; dropped.
  SimMicros delivered_until_ = -1;
  std::multimap<SimMicros, Entry> gyro_, star_, truth_;
};

template <class Controller>
void LockstepInputQueue::deliverUpTo(SimMicros t_c, Controller& controller) {
  delivered_until_ = std::max(delivered_until_, t_c);
  while (true) {
    const SimMicros tg = gyro_.empty() ? INT64_MAX : gyro_.begin()->first;
    const SimMicros ts = star_.empty() ? INT64_MAX : star_.begin()->first;
    const SimMicros tt = truth_.empty() ? INT64_MAX : truth_.begin()->first;
    const SimMicros t = std::min({tg, ts, tt});
    if (t == INT64_MAX || t > t_c) return;
    if (tt == t) {
      const Entry e = truth_.begin()->second;
      truth_.erase(truth_.begin());
      if (e.usable) controller.onTruth(t, e.q_ib, e.omega_b);
    } else if (tg == t) {
      const Entry e = gyro_.begin()->second;
      gyro_.erase(gyro_.begin());
      if (e.usable) controller.onGyro(e.gyro);
    } else {
      const Entry e = star_.begin()->second;
      star_.erase(star_.begin());
      if (e.usable) controller.onStarTracker(e.star);
    }
  }
}

// ---- realtime pacing -------------------------------------------------------------------------
// When a realtime controller acts (DESIGN.md §4: on simulation time carried in messages). At
// control instant t_c it acts once the sample every command is computed from has arrived: the GYRO
// sample due by t_c (the estimator propagates on it), or ATT_TRUTH at t_c with the truth
// estimator. An input reaching t_c (the STAR_TRACKER sample of the same instant often beats the
// gyro's) starts a wall-time grace of half a gyro (truth) period; if the pacing sample has not
// come by its end (lost, or its sensor stopped), the controller acts without it.
// Acting on the first input to reach t_c sent ~1 % of commands out on the previous gyro sample,
// 10 ms old (bench/run, the p99 of GYRO -> ACTUATOR_CMD latency).
class RealtimePacing {
 public:
  explicit RealtimePacing(const ControllerConfig& config);
  // An accepted input with this header.sim_utime; `paces`: the GYRO (ATT_TRUTH with the truth
  // estimator) the controller waits for. now_s: monotonic wall time [s].
  void onInput(SimMicros sim_utime, bool paces, double now_s);
  // The control instant to act at now, if one is due (then the next one is considered).
  std::optional<SimMicros> take(double now_s);
  // [s] wall time until a pending grace ends (for the receive wait), or `longest` if none.
  double waitBudget(double now_s, double longest) const;
  double graceSeconds() const { return grace_s_; }
  SimMicros nextControl() const { return next_control_; }  // -1 before any input

 private:
  bool paced(SimMicros t_c) const;
  ControllerConfig config_;
  double grace_s_ = 0.0;
  SimMicros next_control_ = -1;   // -1: no input yet
  SimMicros latest_input_ = -1;   // newest sim time any input reached
  SimMicros latest_pacing_ = -1;  // newest sim time of the pacing input
  double due_since_s_ = -1.0;     // wall time an input first reached next_control_ (-1: not yet)
};

}  // namespace attsim
