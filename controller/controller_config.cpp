#include "controller/controller_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "core/channels.hpp"
#include "core/message_checks.hpp"

namespace attsim {
namespace {

constexpr double kRadPerDeg = M_PI / 180.0;
// [rad/s] floor of the MEKF's prior bias σ: the scenario's initial bias may be zero, and the
// filter's prior must still admit the textbook 0.1 °/h bias of a spacecraft-grade gyro.
constexpr double kMinPriorBiasSigma = 0.1 * kRadPerDeg / 3600.0;
// [-] |q| must be 1 within this for a received quaternion to be used (messages carry unit q).
constexpr double kUnitNormTolerance = 1e-6;

[[noreturn]] void fail(const Scenario& scenario, const std::string& key, const std::string& why) {
  throw ScenarioError(scenario.sourceName() + ": " + key + ": " + why);
}

RateSchedule schedule(const Scenario& s, const std::string& key) {
  try {
    return RateSchedule::fromHz(s.getDouble(key), key);
  } catch (const std::invalid_argument& e) {
    fail(s, key, e.what());
  }
}

GuidanceCommand scheduledCommand(const Scenario& s, std::size_t i) {
  const std::string base = "controller.schedule[" + std::to_string(i) + "]";
  GuidanceCommand c;
  c.at_sim_utime = secondsToMicros(s.getDouble(base + ".at"));
  c.verb = s.getString(base + ".verb");
  if (s.has(base + ".q_ib")) c.q_ib = s.getQuaternion(base + ".q_ib");
  if (s.has(base + ".reference")) c.reference = s.getString(base + ".reference");
  if (s.has(base + ".axis_i")) c.axis_i = s.getVec3(base + ".axis_i").normalized();
  if (s.has(base + ".rate")) c.rate_rad_s = s.getDouble(base + ".rate");
  const std::string problem = c.problem();
  if (!problem.empty()) fail(s, base, problem);
  return c;
}

bool unitQuaternion(const double* q) {
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(q[i])) return false;
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  return std::fabs(n - 1.0) < kUnitNormTolerance;
}

}  // namespace

std::string GuidanceCommand::problem() const {
  if (verb == "idle" || verb == "detumble") return "";
  if (verb == "slew") return q_ib ? "" : "slew needs q_ib";
  if (verb == "hold") return "";
  if (verb == "track") {
    if (reference == "nadir") return "";
    if (reference == "spin") {
      if (!axis_i.allFinite() || std::fabs(axis_i.norm() - 1.0) > 1e-6)
        return "track spin needs a unit axis_i";
      if (!std::isfinite(rate_rad_s)) return "track spin needs a finite rate";
      return "";
    }
    return "track reference must be nadir or spin, got '" + reference + "'";
  }
  return "unknown verb '" + verb + "' (slew, hold, track, detumble, idle)";
}

ControllerConfig controllerConfigFromScenario(const Scenario& s) {
  ControllerConfig c;
  c.control = schedule(s, "controller.rate_hz");
  c.gyro = schedule(s, "sensors.gyro.rate_hz");
  c.gyro_max_rate_rad_s = s.getDouble("sensors.gyro.max_rate");
  if (!(c.gyro_max_rate_rad_s > 0.0)) fail(s, "sensors.gyro.max_rate", "must be > 0");
  c.star_tracker = schedule(s, "sensors.star_tracker.rate_hz");
  c.truth = schedule(s, "run.truth_rate_hz");
  if (c.control.period() % c.truth.period() != 0)
    fail(s, "controller.rate_hz", "the control period must be a multiple of the truth period");
  if (c.gyro.period() % c.truth.period() != 0)
    fail(s, "sensors.gyro.rate_hz", "the gyro period must be a multiple of the truth period");
  c.star_tracker_latency_us = secondsToMicros(s.getDouble("sensors.star_tracker.latency"));
  c.estimator =
      s.getString("controller.estimator") == "truth" ? EstimatorKind::kTruth : EstimatorKind::kMekf;

  const Mat3 inertia_b = s.getMat3("spacecraft.inertia");

  // Wheels (scenario's list; empty: ideal actuator).
  c.allocation.wheels.clear();
  const std::size_t n_wheels = s.listSize("spacecraft.wheels");
  for (std::size_t i = 0; i < n_wheels; ++i) {
    const std::string base = "spacecraft.wheels[" + std::to_string(i) + "]";
    WheelSpec w;
    w.axis_b = s.getVec3(base + ".axis_b").normalized();
    if (s.has(base + ".inertia")) w.inertia = s.getDouble(base + ".inertia");
    if (s.has(base + ".max_torque")) w.max_torque = s.getDouble(base + ".max_torque");
    if (s.has(base + ".max_speed")) w.max_speed = s.getDouble(base + ".max_speed");
    c.allocation.wheels.push_back(w);
  }
  if (!c.allocation.wheels.empty()) {
    try {
      c.allocation.validate();
    } catch (const std::invalid_argument& e) {
      fail(s, "spacecraft.wheels", e.what());
    }
  }

  // MEKF: the gyro's noise model and the tracker mounting from the sensor sections. The prior
  // bias is zero (the filter does not know the true bias) with σ the scenario's largest bias.
  c.mekf.gyro_arw = s.getDouble("sensors.gyro.arw");
  c.mekf.gyro_rrw = s.getDouble("sensors.gyro.rrw");
  c.mekf.initial_bias_b = Vec3::Zero();
  c.mekf.initial_bias_sigma =
      std::max(s.getVec3("sensors.gyro.initial_bias_b").cwiseAbs().maxCoeff(), kMinPriorBiasSigma);
  // The gyro's bias also has a first-order Gauss-Markov term (sensors/gyro_model.hpp: stationary
  // σ_b = bias_instability, correlation time τ, ḃ = -b/τ + w, E[w(t)w(s)] = 2σ_b²/τ δ(t-s)); the
  // MEKF's bias is a random walk (β̇ = η_u, mekf.hpp), so it must be told that wander or it
  // trusts a bias estimate the gyro has left (scenarios/mems_gyro.yaml with rrw 0: error ~4x the
  // filter's σ). Over an interval Δt the Gauss-Markov increment has variance
  // 2σ_b²(1 - e^{-Δt/τ}) <= 2σ_b²Δt/τ, which is a random walk's of density σ_u² = 2σ_b²/τ: exact
  // for Δt << τ (the filter's correction time is seconds, τ minutes), conservative beyond. It adds
  // to the rate random walk (independent processes). The Gauss-Markov bias starts from its
  // stationary N(0, σ_b²) on top of the turn-on bias b0, so the prior's second moment per axis is
  // b0² + σ_b².
  const double sigma_gm = s.getDouble("sensors.gyro.bias_instability");
  if (sigma_gm > 0.0) {
    const double tau_gm = s.getDouble("sensors.gyro.bias_correlation_time");
    if (!(tau_gm > 0.0))
      fail(s, "sensors.gyro.bias_correlation_time", "must be > 0 with a bias_instability");
    c.mekf.gyro_rrw =
        std::sqrt(c.mekf.gyro_rrw * c.mekf.gyro_rrw + 2.0 * sigma_gm * sigma_gm / tau_gm);
    c.mekf.initial_bias_sigma = std::max(
        std::hypot(s.getVec3("sensors.gyro.initial_bias_b").cwiseAbs().maxCoeff(), sigma_gm),
        kMinPriorBiasSigma);
  }
  c.mekf.q_bs = s.getQuaternion("sensors.star_tracker.q_bs");
  try {
    c.mekf.validate();
  } catch (const std::invalid_argument& e) {
    fail(s, "sensors.gyro", e.what());
  }

  const double max_torque = s.getDouble("controller.limits.max_torque");
  const double max_rate = s.getDouble("controller.limits.max_rate");
  c.guidance.inertia_b = inertia_b;
  c.guidance.max_slew_rate = max_rate;
  c.guidance.max_torque = max_torque;
  c.guidance.detumble_rate_threshold = s.getDouble("controller.detumble.threshold");
  c.guidance.detumble_dwell_s = s.getDouble("controller.detumble.dwell");
  try {
    c.guidance.validate();
  } catch (const std::invalid_argument& e) {
    fail(s, "controller.limits", e.what());
  }

  c.control_law.inertia_b = inertia_b;
  c.control_law.natural_frequency = s.getDouble("controller.gains.natural_frequency");
  c.control_law.damping = s.getDouble("controller.gains.damping");
  // gains.integral is the integral corner frequency ω_i [rad/s]; the law's k_i = ratio ω_n³ J,
  // i.e. ratio = ω_i / ω_n (per axis, small angles: s³ + 2ζω_n s² + ω_n² s + ω_i ω_n² ).
  c.control_law.integral_ratio =
      s.getDouble("controller.gains.integral") / c.control_law.natural_frequency;
  if (c.control_law.integral_ratio >= 2.0 * c.control_law.damping)
    fail(s, "controller.gains.integral",
         "must be below 2 damping natural_frequency (Routh stability of the attitude loop)");
  c.control_law.max_torque_b = Vec3::Constant(max_torque);
  c.control_law.max_rate = max_rate;
  try {
    c.control_law.validate();
  } catch (const std::invalid_argument& e) {
    fail(s, "controller.gains", e.what());
  }

  c.orbit.altitude_m = s.getDouble("orbit.altitude");
  c.orbit.inclination_rad = s.getDouble("orbit.inclination_deg") * kRadPerDeg;
  c.orbit.raan_rad = s.getDouble("orbit.raan_deg") * kRadPerDeg;
  c.orbit.phase_rad = s.getDouble("orbit.phase_deg") * kRadPerDeg;
  c.orbit.mu_m3_s2 = s.getDouble("orbit.mu");

  c.command_timeout_s = s.getDouble("controller.command_timeout");
  // Coasting is flagged after five missed star-tracker samples, and the gyro is stale after
  // three missed samples (at the default rates 1 s and 30 ms).
  c.star_tracker_stale_s = 5.0 * c.star_tracker.periodSeconds();
  c.gyro_stale_s = 3.0 * c.gyro.periodSeconds();

  const std::size_t n_commands = s.listSize("controller.schedule");
  for (std::size_t i = 0; i < n_commands; ++i) c.schedule.push_back(scheduledCommand(s, i));
  return c;
}

// ---- ControllerCore --------------------------------------------------------------------------

ControllerCore::ControllerCore(const ControllerConfig& config)
    : config_(config),
      mekf_(config.mekf),
      guidance_(config.guidance),
      control_law_(config.control_law),
      wheels_(config.allocation),
      commands_(config) {
  guidance_.setTorqueCapability(
      wheels_.torqueCapability(config.control_law.max_torque_b.minCoeff()));
}

void ControllerCore::onGyro(const GyroIncrement& sample) {
  if (sample.sim_utime <= last_gyro_utime_) return;
  last_gyro_utime_ = sample.sim_utime;
  if (sample.valid) last_gyro_rate_b_ = sample.omega_b;
  mekf_.propagate(sample);
}

MeasurementOutcome ControllerCore::onStarTracker(const StarTrackerMeasurement& measurement) {
  const MeasurementOutcome outcome = mekf_.update(measurement);
  if (outcome == MeasurementOutcome::kAccepted || outcome == MeasurementOutcome::kInitialised ||
      outcome == MeasurementOutcome::kReinitialised) {
    last_star_update_utime_ = std::max(last_star_update_utime_, measurement.exposure_sim_utime);
  }
  return outcome;
}

void ControllerCore::onTruth(SimMicros sim_utime, const Quaternion& q_ib, const Vec3& omega_b) {
  truth_.setTruth(sim_utime, q_ib, omega_b);
  have_truth_ = true;
}

void ControllerCore::command(const GuidanceCommand& command) { commands_.push(command); }

bool ControllerCore::estimatorInitialised() const {
  if (config_.estimator == EstimatorKind::kTruth) return have_truth_;
  return mekf_.initialised();  // estimate().state != kUninitialised
}

AttitudeEstimate ControllerCore::currentEstimate() const {
  if (config_.estimator == EstimatorKind::kTruth) return truth_.estimate();
  AttitudeEstimate e = mekf_.estimate();
  if (e.state == EstimatorState::kUninitialised) {
    // No attitude yet: the rate is still known from the gyro (detumble works on it alone).
    e.omega_b = last_gyro_rate_b_ - config_.mekf.initial_bias_b;
    e.sim_utime = last_gyro_utime_;
  }
  return e;
}

// ---- GuidanceCommands ------------------------------------------------------------------------

GuidanceCommands::GuidanceCommands(const ControllerConfig& config)
    : schedule_(config.schedule), orbit_(config.orbit) {}

void GuidanceCommands::applyDue(SimMicros t_c, Guidance& guidance, bool have_attitude,
                                const Quaternion& q_ib) {
  if (first_step_) {
    std::size_t last_due = schedule_.size();
    while (next_scheduled_ < schedule_.size() && schedule_[next_scheduled_].at_sim_utime <= t_c) {
      last_due = next_scheduled_++;
    }
    if (last_due < schedule_.size()) pending_.push_front(schedule_[last_due]);
    first_step_ = false;
  } else {
    std::deque<GuidanceCommand> due;
    while (next_scheduled_ < schedule_.size() && schedule_[next_scheduled_].at_sim_utime <= t_c) {
      due.push_back(schedule_[next_scheduled_++]);
    }
    // Scheduled commands come before live ones that are still waiting for an estimate.
    pending_.insert(pending_.begin(), due.begin(), due.end());
  }
  const double t_s = microsToSeconds(t_c);
  while (!pending_.empty()) {
    if (!apply(pending_.front(), t_s, guidance, have_attitude, q_ib)) break;  // wait for it
    pending_.pop_front();
  }
}

bool GuidanceCommands::apply(const GuidanceCommand& c, double t_s, Guidance& guidance,
                             bool have_attitude, const Quaternion& q_ib) {
  const bool needs_attitude = c.verb == "slew" || (c.verb == "hold" && !c.q_ib) ||
                              (c.verb == "track" && c.reference != "nadir");
  if (needs_attitude && !have_attitude) {
    if (guidance.mode() != GuidanceMode::kDetumble) guidance.commandDetumble(t_s);
    return false;
  }
  if (c.verb == "idle") {
    guidance.commandIdle();
  } else if (c.verb == "detumble") {
    guidance.commandDetumble(t_s);
  } else if (c.verb == "hold") {
    guidance.commandHold(c.q_ib ? *c.q_ib : q_ib);
  } else if (c.verb == "slew") {
    guidance.commandSlew(t_s, *c.q_ib, q_ib);
  } else if (c.verb == "track") {
    if (c.reference == "nadir")
      guidance.commandTrackNadir(orbit_);
    else
      guidance.commandTrackSpin(t_s, c.axis_i, c.rate_rad_s, q_ib);
  } else {
    ++unknown_verbs_;  // GuidanceCommand::problem() keeps these out; counted, never applied
  }
  return true;
}

// ---- WheelDeadReckoning ----------------------------------------------------------------------

WheelDeadReckoning::WheelDeadReckoning(const WheelAllocationParams& allocation)
    : wheels_(allocation.wheels),
      // An ideal actuator allocates nothing; the default wheel set only keeps the allocator valid.
      allocator_(allocation.wheels.empty() ? WheelAllocationParams{} : allocation),
      rotor_momentum_(allocation.wheels.size(), 0.0),
      wheel_speed_(allocation.wheels.size(), 0.0),
      speed_vector_(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(allocation.wheels.size()))) {}

void WheelDeadReckoning::updateSpeeds(const Vec3& omega_b) {
  for (std::size_t k = 0; k < wheel_speed_.size(); ++k) {
    const WheelSpec& w = wheels_[k];
    wheel_speed_[k] = rotor_momentum_[k] / w.inertia - w.axis_b.dot(omega_b);
    speed_vector_[static_cast<Eigen::Index>(k)] = wheel_speed_[k];
  }
}

Vec3 WheelDeadReckoning::wheelMomentum_b() const {
  return ideal() ? Vec3::Zero() : allocator_.wheelMomentum_b(speedVector());
}

WheelStep WheelDeadReckoning::allocate(const Vec3& torque_b, double dt_s) {
  WheelStep step;
  if (ideal()) return step;
  const Eigen::VectorXd& speed = speedVector();
  step.wheel_torque = allocator_.allocate(torque_b, speed, dt_s).wheel_torque;
  step.momentum = allocator_.momentum(speed);
  // Dead reckoning of the rotors' absolute momentum over the hold interval (ġ_k = τ_k).
  for (std::size_t k = 0; k < rotor_momentum_.size(); ++k) {
    const double limit = wheels_[k].max_torque;
    rotor_momentum_[k] +=
        std::clamp(step.wheel_torque[static_cast<Eigen::Index>(k)], -limit, limit) * dt_s;
  }
  if (step.momentum.near_saturation) step.note = "wheels near saturation";
  return step;
}

std::function<double(const Vec3&)> WheelDeadReckoning::torqueCapability(
    double per_axis_max_torque) const {
  const bool ideal_actuator = ideal();
  const WheelAllocator* allocator = &allocator_;
  return [ideal_actuator, per_axis_max_torque, allocator](const Vec3& axis_b) {
    const double law = per_axis_max_torque / axis_b.cwiseAbs().maxCoeff();
    return ideal_actuator ? law : std::min(law, allocator->maxTorqueAlong(axis_b));
  };
}

ControlStepOutput ControllerCore::step(SimMicros t_c) {
  ControlStepOutput out;
  out.sim_utime = t_c;
  const double dt_s = config_.control.periodSeconds();

  // A silent gyro: coast the MEKF on the last measured rate up to t_c (an invalid sample makes
  // the filter bridge the interval with that rate, mekf.hpp).
  if (config_.estimator == EstimatorKind::kMekf && last_gyro_utime_ >= 0 &&
      microsToSeconds(t_c - last_gyro_utime_) > config_.gyro_stale_s) {
    GyroIncrement bridge;
    bridge.sim_utime = t_c;
    bridge.dt_s = microsToSeconds(t_c - last_gyro_utime_);
    bridge.omega_b = last_gyro_rate_b_;
    bridge.delta_theta_b = last_gyro_rate_b_ * bridge.dt_s;
    bridge.valid = false;
    mekf_.propagate(bridge);
    last_gyro_utime_ = t_c;
    out.coasting = true;
    out.note = "gyro stale: coasting on the last rate";
  }

  AttitudeEstimate estimate = currentEstimate();

  // Scheduled commands due by t_c (a controller that starts mid-run takes only the last one
  // due) and the live ones waiting.
  commands_.applyDue(t_c, guidance_, estimatorInitialised(), estimate.q_ib);

  out.estimator_initialised = estimatorInitialised();
  AttitudeReference reference = guidance_.update(microsToSeconds(t_c), estimate);
  if (!out.estimator_initialised && reference.attitude_controlled) {
    // An attitude mode without an attitude (e.g. right after a restart): damp the rate only
    // until the first star-tracker measurement initialises the filter.
    reference.attitude_controlled = false;
    reference.mode = GuidanceMode::kDetumble;
    reference.omega_b.setZero();
    reference.alpha_b.setZero();
    out.note = "no attitude yet: rate damping until the first star-tracker measurement";
  }

  if (config_.estimator == EstimatorKind::kMekf && out.estimator_initialised &&
      microsToSeconds(t_c - last_star_update_utime_) > config_.star_tracker_stale_s) {
    out.coasting = true;
    if (out.note.empty()) out.note = "star tracker stale: estimator coasting on the gyro";
  }

  wheels_.updateSpeeds(estimate.omega_b);
  out.control = control_law_.compute(reference, estimate.q_ib, estimate.omega_b,
                                     wheels_.wheelMomentum_b(), dt_s);
  out.torque_b = out.control.torque_b;
  WheelStep wheel_step = wheels_.allocate(out.control.torque_b, dt_s);
  out.wheel_torque = std::move(wheel_step.wheel_torque);
  out.momentum = std::move(wheel_step.momentum);
  if (out.note.empty()) out.note = wheel_step.note;

  out.reference = reference;
  out.estimate = estimate;
  out.estimate.sim_utime = t_c;
  if (out.coasting && out.estimate.state == EstimatorState::kTracking)
    out.estimate.state = EstimatorState::kConverging;  // flagged: not tracking on fresh data
  out.rejected_measurements = mekf_.counters().rejected_outliers;
  return out;
}

// ---- messages <-> structs --------------------------------------------------------------------

// Plausibility bounds of the adapters below (header comment):
//  - kGyroRangeMargin: the gyro model clips each sensed axis at sensors.gyro.max_rate
//    (sensors/gyro_model.cpp) and its quantisation carries less than one quantum, far below the
//    range over a period; twice the range is therefore no gyro output, whatever the noise.
//  - kMinStarTrackerSigmaRad = 1e-9 rad (0.2 mas): 1000x finer than the best star trackers
//    (~0.2"); below it R vanishes next to the filter's covariance and S = P + R can be singular.
//  - kMaxStarTrackerSigmaRad = 0.1 rad (5.7 deg): a tracker claiming a worse 1-sigma has no
//    attitude solution to give (the default cross/roll sigmas are 5" and 40").
// [-] a valid gyro interval may be short of one period by the rounding of microsToSeconds only.
constexpr double kIntervalRelativeTolerance = 1e-9;

// A value for a rejection reason: 7 significant digits (std::to_string prints 2.7e185 as 186
// digits and 1e-9 as 0.000000).
static std::string shortNumber(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.7g", x);
  return text;
}

std::string gyroIncrementFromMessage(const gyro_t& msg, const ControllerConfig& config,
                                     GyroIncrement& out) {
  std::string why = firstInvalidField(msg);
  if (!why.empty()) return why;
  if (msg.header.sim_utime < 0) return "header.sim_utime negative";
  if (msg.valid && !(msg.interval_s > 0.0)) return "interval_s must be > 0 for a valid sample";
  if (msg.interval_s < 0.0) return "interval_s negative";
  const double period_s = config.gyro.periodSeconds();
  if (msg.valid && msg.interval_s < period_s * (1.0 - kIntervalRelativeTolerance)) {
    return "interval_s: " + shortNumber(msg.interval_s) + " s shorter than the gyro period " +
           shortNumber(period_s) + " s (sensors.gyro.rate_hz)";
  }
  // An interval ends at header.sim_utime and starts at a gyro instant >= 0.
  const double latest_start_s = microsToSeconds(msg.header.sim_utime) + period_s;
  if (msg.interval_s > latest_start_s * (1.0 + kIntervalRelativeTolerance)) {
    return "interval_s: " + shortNumber(msg.interval_s) +
           " s starts before t = 0 (header.sim_utime " + std::to_string(msg.header.sim_utime) +
           " us)";
  }
  const double max_rate = kGyroRangeMargin * config.gyro_max_rate_rad_s;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(msg.omega_b[i]) > max_rate) {
      return "omega_b[" + std::to_string(i) + "]: |" + shortNumber(msg.omega_b[i]) +
             "| rad/s beyond " + shortNumber(kGyroRangeMargin) +
             " x sensors.gyro.max_rate " + shortNumber(config.gyro_max_rate_rad_s);
    }
    if (std::fabs(msg.delta_theta_b[i]) > max_rate * msg.interval_s) {
      return "delta_theta_b[" + std::to_string(i) + "]: |" + shortNumber(msg.delta_theta_b[i]) +
             "| rad beyond " + shortNumber(kGyroRangeMargin) +
             " x sensors.gyro.max_rate x interval_s " + shortNumber(msg.interval_s);
    }
  }
  out.sim_utime = msg.header.sim_utime;
  out.dt_s = msg.interval_s;
  out.delta_theta_b = Vec3(msg.delta_theta_b[0], msg.delta_theta_b[1], msg.delta_theta_b[2]);
  out.omega_b = Vec3(msg.omega_b[0], msg.omega_b[1], msg.omega_b[2]);
  out.valid = msg.valid;
  return {};  // no text built for a usable message (one per gyro sample)
}

std::string starTrackerFromMessage(const star_tracker_t& msg, StarTrackerMeasurement& out) {
  std::string why = firstInvalidField(msg);
  if (!why.empty()) return why;
  if (msg.exposure_sim_utime < 0 || msg.exposure_sim_utime > msg.header.sim_utime)
    return "exposure_sim_utime outside [0, header.sim_utime]";
  if (msg.valid) {
    if (!unitQuaternion(msg.q_ib)) return "q_ib not a unit quaternion";
    if (!(msg.sigma_cross_rad > 0.0) || !(msg.sigma_roll_rad > 0.0))
      return "sigma_cross_rad and sigma_roll_rad must be > 0";
    const double sigmas[2] = {msg.sigma_cross_rad, msg.sigma_roll_rad};
    const char* names[2] = {"sigma_cross_rad", "sigma_roll_rad"};
    for (int k = 0; k < 2; ++k) {
      if (sigmas[k] < kMinStarTrackerSigmaRad || sigmas[k] > kMaxStarTrackerSigmaRad) {
        return std::string(names[k]) + ": " + shortNumber(sigmas[k]) + " rad outside [" +
               shortNumber(kMinStarTrackerSigmaRad) + ", " +
               shortNumber(kMaxStarTrackerSigmaRad) + "] (no star tracker)";
      }
    }
  }
  out.exposure_sim_utime = msg.exposure_sim_utime;
  out.q_ib = msg.valid ? Quaternion::fromArray(msg.q_ib).normalized() : Quaternion::identity();
  out.sigma_cross_rad = msg.sigma_cross_rad;
  out.sigma_roll_rad = msg.sigma_roll_rad;
  out.valid = msg.valid;
  return {};
}

std::string truthFromMessage(const attitude_truth_t& msg, Quaternion& q_ib, Vec3& omega_b) {
  // The contract includes the plausible body rate and running angle (core/message_checks.cpp).
  std::string why = firstContractViolation(msg);
  if (!why.empty()) return why;
  if (!unitQuaternion(msg.q_ib)) return "q_ib not a unit quaternion";
  q_ib = Quaternion::fromArray(msg.q_ib).normalized();
  omega_b = Vec3(msg.omega_b[0], msg.omega_b[1], msg.omega_b[2]);
  return {};
}

std::string guidanceCommandFromMessage(const sim_command_t& msg, const ControllerConfig& config,
                                       SimMicros now_sim_utime, GuidanceCommand& out) {
  std::string why = firstInvalidField(msg);
  if (!why.empty()) return why;
  GuidanceCommand c;
  c.at_sim_utime = now_sim_utime;
  c.verb = msg.verb;
  if (c.verb == "slew" || (c.verb == "hold" && !(msg.q_ib[0] == 0.0 && msg.q_ib[1] == 0.0 &&
                                                 msg.q_ib[2] == 0.0 && msg.q_ib[3] == 0.0))) {
    // hold with an all-zero q_ib means "hold the current attitude".
    if (!unitQuaternion(msg.q_ib)) return "q_ib not a unit quaternion";
    c.q_ib = Quaternion::fromArray(msg.q_ib).normalized();
  }
  c.reference = msg.reference;
  c.axis_i = Vec3(msg.axis_i[0], msg.axis_i[1], msg.axis_i[2]);
  c.rate_rad_s = msg.rate_rad_s;
  why = c.problem();
  if (!why.empty()) return why;
  // The controller limits every commanded body rate to controller.limits.max_rate; a spin it
  // cannot follow is not a command (and an unbounded one overflowed the reference).
  if (c.verb == "track" && c.reference == "spin" &&
      std::fabs(c.rate_rad_s) > config.guidance.max_slew_rate) {
    return "rate_rad_s: |" + shortNumber(c.rate_rad_s) +
           "| rad/s beyond controller.limits.max_rate " + shortNumber(config.guidance.max_slew_rate);
  }
  out = c;
  return "";
}

actuator_command_t actuatorCommandToMessage(const ControlStepOutput& out) {
  actuator_command_t msg{};
  actuatorCommandToMessage(out, msg);
  return msg;
}

void actuatorCommandToMessage(const ControlStepOutput& out, actuator_command_t& msg) {
  msg.header = header_t{};
  msg.header.sim_utime = out.sim_utime;
  for (int i = 0; i < 3; ++i) msg.torque_b[i] = out.torque_b[i];
  msg.num_wheels = static_cast<std::int8_t>(out.wheel_torque.size());
  msg.wheel_torque.assign(out.wheel_torque.data(),
                          out.wheel_torque.data() + out.wheel_torque.size());
  msg.valid_from_sim_utime = out.sim_utime;
}

attitude_estimate_t estimateToMessage(const ControlStepOutput& out) {
  attitude_estimate_t msg{};
  msg.header.sim_utime = out.sim_utime;
  const AttitudeEstimate& e = out.estimate;
  e.q_ib.canonical().toArray(msg.q_ib);
  for (int i = 0; i < 3; ++i) {
    msg.omega_b[i] = e.omega_b[i];
    msg.gyro_bias_b[i] = e.gyro_bias_b[i];
    msg.sigma_att_rad[i] = e.sigma_att_rad[i];
    msg.sigma_bias[i] = e.sigma_bias[i];
  }
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) msg.covariance[6 * r + c] = e.covariance(r, c);
  msg.state = static_cast<std::int8_t>(e.state);
  msg.rejected_measurements = static_cast<std::int32_t>(out.rejected_measurements);
  return msg;
}

attitude_reference_t referenceToMessage(const ControlStepOutput& out) {
  attitude_reference_t msg{};
  msg.header.sim_utime = out.sim_utime;
  const AttitudeReference& r = out.reference;
  msg.mode = static_cast<std::int8_t>(r.mode);
  r.q_ib.canonical().toArray(msg.q_ib);
  for (int i = 0; i < 3; ++i) {
    msg.omega_b[i] = r.omega_b[i];
    msg.alpha_b[i] = r.alpha_b[i];
  }
  msg.att_error_rad = r.att_error_rad;
  msg.rate_error_rad_s = r.rate_error_rad_s;
  return msg;
}

// ---- LockstepInputQueue ----------------------------------------------------------------------

LockstepInputQueue::LockstepInputQueue(const ControllerConfig& config) : config_(config) {}

void LockstepInputQueue::noteSeen(SimMicros t) {
  if (first_seen_ < 0 || t < first_seen_) first_seen_ = t;
}

void LockstepInputQueue::addGyro(SimMicros t, const GyroIncrement& sample, bool usable) {
  if (t <= delivered_until_) return;
  noteSeen(t);
  last_gyro_ = std::max(last_gyro_, t);
  Entry e;
  e.usable = usable;
  e.gyro = sample;
  gyro_.emplace(t, e);
}

void LockstepInputQueue::addStarTracker(SimMicros t, const StarTrackerMeasurement& m, bool usable) {
  if (t <= delivered_until_) return;
  noteSeen(t);
  last_star_ =
      std::max(last_star_, usable ? m.exposure_sim_utime : t - config_.star_tracker_latency_us);
  Entry e;
  e.usable = usable;
  e.star = m;
  star_.emplace(t, e);
}

void LockstepInputQueue::addTruth(SimMicros t, const Quaternion& q_ib, const Vec3& omega_b,
                                  bool usable) {
  if (t <= delivered_until_) return;
  noteSeen(t);
  last_truth_ = std::max(last_truth_, t);
  Entry e;
  e.usable = usable;
  e.q_ib = q_ib;
  e.omega_b = omega_b;
  truth_.emplace(t, e);
}

SimMicros LockstepInputQueue::firstControlInstant() const {
  return first_seen_ < 0 ? 0 : config_.control.nextAtOrAfter(first_seen_);
}

std::vector<std::string> LockstepInputQueue::missingBy(SimMicros t_c) const {
  std::vector<std::string> missing;
  // With the truth estimator the controller takes ATT_TRUTH instead of STAR_TRACKER (it does not
  // subscribe the tracker, so owing it would stall the run at the first sample).
  const bool use_truth = config_.estimator == EstimatorKind::kTruth;
  if (first_seen_ < 0) {
    missing = {channels::kGyro, use_truth ? channels::kAttTruth : channels::kStarTracker};
    return missing;
  }
  const SimMicros gyro_due = config_.gyro.lastAtOrBefore(t_c);
  if (gyro_due >= first_seen_ && last_gyro_ < gyro_due) missing.push_back(channels::kGyro);
  // t_c is a truth instant, so the sample exposed at e is published by t_c iff e + latency <= t_c.
  const SimMicros latest_exposure_time = t_c - config_.star_tracker_latency_us;
  if (!use_truth && latest_exposure_time >= 0) {
    const SimMicros star_due = config_.star_tracker.lastAtOrBefore(latest_exposure_time);
    if (star_due + config_.star_tracker_latency_us >= first_seen_ && last_star_ < star_due)
      missing.push_back(channels::kStarTracker);
  }
  if (use_truth && last_truth_ < t_c) missing.push_back(channels::kAttTruth);
  return missing;
}

// ---- RealtimePacing --------------------------------------------------------------------------

RealtimePacing::RealtimePacing(const ControllerConfig& config)
    : config_(config),
      grace_s_(0.5 * (config.estimator == EstimatorKind::kTruth ? config.truth.periodSeconds()
                                                                : config.gyro.periodSeconds())) {}

void RealtimePacing::onInput(SimMicros sim_utime, bool paces, double now_s) {
  latest_input_ = std::max(latest_input_, sim_utime);
  if (paces) latest_pacing_ = std::max(latest_pacing_, sim_utime);
  if (next_control_ < 0) next_control_ = config_.control.nextAtOrAfter(latest_input_);
  if (due_since_s_ < 0 && next_control_ <= latest_input_) due_since_s_ = now_s;
}

bool RealtimePacing::paced(SimMicros t_c) const {
  const SimMicros due =
      config_.estimator == EstimatorKind::kTruth ? t_c : config_.gyro.lastAtOrBefore(t_c);
  return latest_pacing_ >= due;
}

std::optional<SimMicros> RealtimePacing::take(double now_s) {
  if (next_control_ < 0 || next_control_ > latest_input_) return std::nullopt;
  if (!paced(next_control_) && now_s - due_since_s_ < grace_s_) return std::nullopt;
  const SimMicros t_c = next_control_;
  next_control_ += config_.control.period();
  // An instant already due became due no earlier than this one: its grace keeps that start (a
  // silent gyro costs one grace per input that moves time on, not one per control instant).
  if (next_control_ > latest_input_) due_since_s_ = -1.0;
  return t_c;
}

double RealtimePacing::waitBudget(double now_s, double longest) const {
  if (due_since_s_ < 0 || next_control_ > latest_input_ || paced(next_control_)) return longest;
  return std::clamp(due_since_s_ + grace_s_ - now_s, 0.0, longest);
}

}  // namespace attsim
