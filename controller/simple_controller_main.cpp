// attsim-simple-controller: a deliberately simple second controller, the swap example of issue 7
// item 3. Same channels, same protocol (notes/protocol.md, both clock modes), same common CLI and
// heartbeat as attsim-controller, but no filter:
//   - attitude: the newest valid STAR_TRACKER quaternion (already body->inertial: the sensor
//     applies its mounting q_bs, star_tracker_t), propagated to the present by the gyro's angle
//     increments since its exposure, q ← q ⊗ exp(δθ_b) (seed eq 32 in body form, DESIGN.md §2);
//     no bias estimate, no gating;
//   - rate: the last gyro sample's delta_theta_b / interval_s;
//   - reference: the same Guidance model and scenario schedule as attsim-controller (detumble,
//     hold, slew, track), so both programs fly the same manoeuvres;
//   - control: rate damping while there is no attitude (or in detumble), else PD on the
//     short-way quaternion error with the reference acceleration fed forward:
//       ω_cmd = -sat_ω_max( ω_n/(2ζ) δθ ),  u = K_d (ω_cmd - (ω - ω_ref)) + J α_ref,
//     K_d = 2 ζ ω_n J, i.e. u = -ω_n² J δθ - 2ζω_n J ω_e inside the rate limit (per axis
//     δθ̈ + 2ζω_n δθ̇ + ω_n² δθ = 0 for small errors), the torque vector scaled to the per-axis limit;
//   - wheels: the same minimum-norm allocation (WheelAllocator), speeds dead-reckoned from the
//     commanded motor torques (as attsim-controller does, controller_config.hpp).
// Without a filter the star tracker's white noise goes straight into the loop, so it points
// worse than the MEKF controller on the same scenario (tests/tools/simple_controller_test.cpp).
//
// The logic below (SimpleController, InputBuffer) uses no LCM; main() is the bus and the loop.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "attsim/heartbeat_t.hpp"
#include "controller/controller_config.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/scenario.hpp"

namespace attsim {
namespace {

constexpr const char* kProcessName = "attsim-simple-controller";
constexpr double kRequestMissingPeriodS = 0.005;  // [s] wall time between re-requests (protocol)
constexpr double kStallWarningPeriodS = 1.0;      // [s] wall time between stall warnings
constexpr double kSpinWaitS = 0.002;              // [s] longest wait in one spinOnce
// [s] gyro increments kept to re-propagate a star-tracker attitude from its exposure time: the
// largest latency plus a margin (older exposures are propagated from the oldest increment kept).
constexpr double kGyroHistoryMarginS = 2.0;

// ---- model side (no LCM) ---------------------------------------------------------------------

class SimpleController {
 public:
  explicit SimpleController(const ControllerConfig& config)
      : config_(config),
        guidance_(config.guidance),
        allocator_(config.allocation.wheels.empty() ? WheelAllocationParams{} : config.allocation),
        rotor_momentum_(config.allocation.wheels.size(), 0.0),
        wheel_speed_(config.allocation.wheels.size(), 0.0) {
    const Mat3& J = config.control_law.inertia_b;
    k_d_ = 2.0 * config.control_law.damping * config.control_law.natural_frequency * J;
    const bool ideal = config.idealActuator();
    const double per_axis = config.control_law.max_torque_b.minCoeff();
    const WheelAllocator* allocator = &allocator_;
    guidance_.setTorqueCapability([ideal, per_axis, allocator](const Vec3& axis_b) {
      const double law = per_axis / axis_b.cwiseAbs().maxCoeff();
      return ideal ? law : std::min(law, allocator->maxTorqueAlong(axis_b));
    });
    // The tracker's 1σ per body axis: its sensor-frame noise (cross, cross, roll) through q_bs.
    R_bs_sq_ = config.mekf.q_bs.toRotationMatrix().cwiseAbs2();
  }

  void onGyro(const GyroIncrement& g) {
    if (g.sim_utime <= last_gyro_utime_) return;
    last_gyro_utime_ = g.sim_utime;
    if (!g.valid || !(g.dt_s > 0.0)) return;  // t = 0 sample: no interval
    rate_b_ = g.delta_theta_b / g.dt_s;
    have_rate_ = true;
    history_.push_back(g);
    const SimMicros keep = secondsToMicros(microsToSeconds(config_.star_tracker_latency_us) +
                                           kGyroHistoryMarginS);
    while (!history_.empty() && history_.front().sim_utime < g.sim_utime - keep)
      history_.pop_front();
    if (have_attitude_ && g.sim_utime > attitude_utime_) {
      q_ib_ = (q_ib_ * Quaternion::fromRotationVector(g.delta_theta_b)).normalized();
      attitude_utime_ = g.sim_utime;
    }
  }

  void onStarTracker(const StarTrackerMeasurement& m) {
    if (!m.valid || m.exposure_sim_utime < last_exposure_utime_) return;
    last_exposure_utime_ = m.exposure_sim_utime;
    q_ib_ = m.q_ib;
    attitude_utime_ = m.exposure_sim_utime;
    // Bring it to the newest gyro time with the increments after the exposure.
    for (const GyroIncrement& g : history_) {
      if (g.sim_utime <= m.exposure_sim_utime) continue;
      q_ib_ = (q_ib_ * Quaternion::fromRotationVector(g.delta_theta_b)).normalized();
      attitude_utime_ = g.sim_utime;
    }
    have_attitude_ = true;
    const Vec3 var_s(m.sigma_cross_rad * m.sigma_cross_rad, m.sigma_cross_rad * m.sigma_cross_rad,
                     m.sigma_roll_rad * m.sigma_roll_rad);
    sigma_b_ = (R_bs_sq_ * var_s).cwiseSqrt();
  }

  void command(const GuidanceCommand& c) { pending_.push_back(c); }

  ControlStepOutput step(SimMicros t_c) {
    ControlStepOutput out;
    out.sim_utime = t_c;
    const double t_s = microsToSeconds(t_c);
    const double dt_s = config_.control.periodSeconds();

    AttitudeEstimate e;
    e.sim_utime = t_c;
    e.q_ib = q_ib_;
    e.omega_b = have_rate_ ? rate_b_ : Vec3::Zero();
    e.state = !have_attitude_ ? EstimatorState::kUninitialised : EstimatorState::kTracking;
    if (have_attitude_) {
      e.sigma_att_rad = sigma_b_;
      e.covariance.topLeftCorner<3, 3>() = sigma_b_.cwiseAbs2().asDiagonal();
    }

    // Scheduled commands due by t_c; one started mid-run (restart) takes only the last one due.
    std::deque<GuidanceCommand> due;
    while (next_scheduled_ < config_.schedule.size() &&
           config_.schedule[next_scheduled_].at_sim_utime <= t_c) {
      if (first_step_) due.clear();
      due.push_back(config_.schedule[next_scheduled_++]);
    }
    first_step_ = false;
    pending_.insert(pending_.begin(), due.begin(), due.end());
    while (!pending_.empty()) {
      if (!apply(pending_.front(), t_s, e)) break;  // needs an attitude: wait for it
      pending_.pop_front();
    }

    AttitudeReference reference = guidance_.update(t_s, e);
    if (!have_attitude_ && reference.attitude_controlled) {
      reference.attitude_controlled = false;
      reference.mode = GuidanceMode::kDetumble;
      reference.omega_b.setZero();
      reference.alpha_b.setZero();
      out.note = "no attitude yet: rate damping until the first star-tracker measurement";
    }
    if (have_attitude_ &&
        microsToSeconds(t_c - last_exposure_utime_) > config_.star_tracker_stale_s) {
      out.coasting = true;
      e.state = EstimatorState::kConverging;
      if (out.note.empty()) out.note = "star tracker stale: attitude propagated on the gyro alone";
    }

    out.torque_b = controlTorque(reference, e);
    out.control.torque_b = out.torque_b;

    updateWheelSpeeds(e.omega_b);
    if (!config_.idealActuator()) {
      const Eigen::VectorXd speed = Eigen::Map<const Eigen::VectorXd>(
          wheel_speed_.data(), static_cast<Eigen::Index>(wheel_speed_.size()));
      const WheelAllocation allocation = allocator_.allocate(out.torque_b, speed, dt_s);
      out.wheel_torque = allocation.wheel_torque;
      out.momentum = allocator_.momentum(speed);
      for (std::size_t k = 0; k < rotor_momentum_.size(); ++k) {
        const double limit = config_.allocation.wheels[k].max_torque;
        rotor_momentum_[k] +=
            std::clamp(out.wheel_torque[static_cast<Eigen::Index>(k)], -limit, limit) * dt_s;
      }
      if (out.momentum.near_saturation && out.note.empty()) out.note = "wheels near saturation";
    }
    out.estimator_initialised = have_attitude_;
    out.reference = reference;
    out.estimate = e;
    return out;
  }

 private:
  bool apply(const GuidanceCommand& c, double t_s, const AttitudeEstimate& e) {
    const bool needs_attitude = c.verb == "slew" || (c.verb == "hold" && !c.q_ib) ||
                                (c.verb == "track" && c.reference != "nadir");
    if (needs_attitude && !have_attitude_) {
      if (guidance_.mode() != GuidanceMode::kDetumble) guidance_.commandDetumble(t_s);
      return false;
    }
    if (c.verb == "idle") {
      guidance_.commandIdle();
    } else if (c.verb == "detumble") {
      guidance_.commandDetumble(t_s);
    } else if (c.verb == "hold") {
      guidance_.commandHold(c.q_ib ? *c.q_ib : e.q_ib);
    } else if (c.verb == "slew") {
      guidance_.commandSlew(t_s, *c.q_ib, e.q_ib);
    } else if (c.verb == "track") {
      if (c.reference == "nadir")
        guidance_.commandTrackNadir(config_.orbit);
      else
        guidance_.commandTrackSpin(t_s, c.axis_i, c.rate_rad_s, e.q_ib);
    }
    return true;
  }

  Vec3 controlTorque(AttitudeReference& reference, const AttitudeEstimate& e) const {
    if (reference.mode == GuidanceMode::kIdle) return Vec3::Zero();
    const ControlLawParams& p = config_.control_law;
    Vec3 rate_command_b = Vec3::Zero();
    Vec3 feedforward_b = Vec3::Zero();
    Vec3 rate_error_b = e.omega_b;
    if (reference.attitude_controlled) {
      // Short way: q and -q are the same attitude (seed eq 7), take the error with δq4 >= 0.
      const Quaternion dq = reference.q_ib.conjugate() * e.q_ib;
      const Vec3 dtheta_b = 2.0 * (dq.scalar() < 0.0 ? -dq.vec() : dq.vec());
      rate_command_b = -(p.natural_frequency / (2.0 * p.damping)) * dtheta_b;
      const double n = rate_command_b.norm();
      if (n > p.max_rate) rate_command_b *= p.max_rate / n;
      rate_error_b = e.omega_b - reference.omega_b;
      feedforward_b = p.inertia_b * reference.alpha_b;
      reference.att_error_rad = angleBetween(reference.q_ib, e.q_ib);
    }
    reference.rate_error_rad_s = rate_error_b.norm();
    Vec3 u_b = k_d_ * (rate_command_b - rate_error_b) + feedforward_b;
    // Scale the vector (keep its direction) so that no axis exceeds its limit.
    double scale = 1.0;
    for (int i = 0; i < 3; ++i)
      if (std::fabs(u_b[i]) > p.max_torque_b[i]) scale = std::min(scale, p.max_torque_b[i] / std::fabs(u_b[i]));
    return u_b * scale;
  }

  void updateWheelSpeeds(const Vec3& omega_b) {
    for (std::size_t k = 0; k < wheel_speed_.size(); ++k) {
      const WheelSpec& w = config_.allocation.wheels[k];
      wheel_speed_[k] = rotor_momentum_[k] / w.inertia - w.axis_b.normalized().dot(omega_b);
    }
  }

  ControllerConfig config_;
  Guidance guidance_;
  WheelAllocator allocator_;
  Mat3 k_d_ = Mat3::Zero();
  Mat3 R_bs_sq_ = Mat3::Identity();
  std::size_t next_scheduled_ = 0;
  bool first_step_ = true;
  std::deque<GuidanceCommand> pending_;
  std::deque<GyroIncrement> history_;
  SimMicros last_gyro_utime_ = -1;
  SimMicros last_exposure_utime_ = -1;
  SimMicros attitude_utime_ = -1;
  bool have_rate_ = false;
  bool have_attitude_ = false;
  Vec3 rate_b_ = Vec3::Zero();
  Quaternion q_ib_;
  Vec3 sigma_b_ = Vec3::Zero();
  std::vector<double> rotor_momentum_;
  std::vector<double> wheel_speed_;
};

// Lockstep bookkeeping (protocol.md), the same rule as LockstepInputQueue: at t_c every gyro
// instant <= t_c and every star-tracker sample published by t_c (exposure + latency <= t_c) is
// owed, counted from the first input seen (a restart joining a running simulation).
class InputBuffer {
 public:
  explicit InputBuffer(const ControllerConfig& config) : config_(config) {}
  void addGyro(SimMicros t, const GyroIncrement& g, bool usable) {
    noteSeen(t);
    last_gyro_ = std::max(last_gyro_, t);
    gyro_.emplace(t, Entry{usable, g, {}});
  }
  void addStarTracker(SimMicros t, const StarTrackerMeasurement& m, bool usable) {
    noteSeen(t);
    last_star_ =
        std::max(last_star_, usable ? m.exposure_sim_utime : t - config_.star_tracker_latency_us);
    star_.emplace(t, Entry{usable, {}, m});
  }
  SimMicros firstSeen() const { return first_seen_; }
  SimMicros firstControlInstant() const {
    return first_seen_ < 0 ? 0 : config_.control.nextAtOrAfter(first_seen_);
  }
  std::vector<std::string> missingBy(SimMicros t_c) const {
    if (first_seen_ < 0) return {"GYRO", "STAR_TRACKER"};
    std::vector<std::string> missing;
    const SimMicros gyro_due = config_.gyro.lastAtOrBefore(t_c);
    if (gyro_due >= first_seen_ && last_gyro_ < gyro_due) missing.push_back("GYRO");
    const SimMicros latest_exposure = t_c - config_.star_tracker_latency_us;
    if (latest_exposure >= 0) {
      const SimMicros star_due = config_.star_tracker.lastAtOrBefore(latest_exposure);
      if (star_due + config_.star_tracker_latency_us >= first_seen_ && last_star_ < star_due)
        missing.push_back("STAR_TRACKER");
    }
    return missing;
  }
  // Every held input with sim_utime <= t_c, in time order, ties GYRO first.
  void deliverUpTo(SimMicros t_c, SimpleController& controller) {
    while (true) {
      const SimMicros tg = gyro_.empty() ? INT64_MAX : gyro_.begin()->first;
      const SimMicros ts = star_.empty() ? INT64_MAX : star_.begin()->first;
      const SimMicros t = std::min(tg, ts);
      if (t == INT64_MAX || t > t_c) return;
      if (tg == t) {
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

 private:
  struct Entry {
    bool usable = false;
    GyroIncrement gyro;
    StarTrackerMeasurement star;
  };
  void noteSeen(SimMicros t) {
    if (first_seen_ < 0 || t < first_seen_) first_seen_ = t;
  }
  ControllerConfig config_;
  SimMicros first_seen_ = -1;
  SimMicros last_gyro_ = -1, last_star_ = -1;
  std::multimap<SimMicros, Entry> gyro_, star_;
};

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// ---- the process -----------------------------------------------------------------------------

int run(int argc, char** argv) {
  CLI::App app(
      "attsim-simple-controller: rate damping + PD on the raw star-tracker attitude (no filter) "
      "over LCM");
  NodeOptions options;
  addNodeOptions(app, options);
  CLI11_PARSE(app, argc, argv);
  setupLogging(kProcessName, options.log_level);

  ControllerConfig config;
  std::string clock;
  double lockstep_timeout_s = 30.0;
  try {
    const Scenario scenario = Scenario::load(options.scenario_file, options.sets);
    config = controllerConfigFromScenario(scenario);
    clock = options.clock.empty() ? scenario.getString("run.clock") : options.clock;
    lockstep_timeout_s = scenario.getDouble("run.lockstep_timeout");
  } catch (const ScenarioError& e) {
    spdlog::error("{}", e.what());
    return kConfigErrorExitCode;
  }
  const bool lockstep = clock == "lockstep";
  if (config.estimator == EstimatorKind::kTruth)
    spdlog::warn("controller.estimator: truth is ignored: this controller uses the sensors only");

  NodeConfig node_config = nodeConfigFrom(options, kProcessName);
  if (lockstep) node_config.publisher_id = options.instance;  // deterministic (protocol.md)
  std::unique_ptr<LcmNode> node_ptr;
  try {
    node_ptr = std::make_unique<LcmNode>(node_config);
  } catch (const NodeError& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  LcmNode& node = *node_ptr;
  node.setMainOutput("ACTUATOR_CMD", 1.0 / config.control.periodSeconds());

  SimpleController controller(config);
  InputBuffer buffer(config);

  SubscribeOptions input_options;
  input_options.delivery = lockstep ? Delivery::InOrder : Delivery::Latest;
  input_options.owed_from_seq0 = lockstep;
  input_options.newest_publisher_only = true;

  SimMicros latest_input_utime = -1;  // realtime: the newest simulation time any input reached
  node.subscribe<gyro_t>(
      "GYRO",
      [&](const gyro_t& msg, const RxInfo& info) {
        GyroIncrement sample;
        const std::string why = gyroIncrementFromMessage(msg, sample);
        if (!why.empty()) node.countRejected(info.channel, why);
        if (lockstep) {
          buffer.addGyro(msg.header.sim_utime, sample, why.empty());
        } else if (why.empty()) {
          controller.onGyro(sample);
          latest_input_utime = std::max(latest_input_utime, msg.header.sim_utime);
        }
      },
      input_options);
  node.subscribe<star_tracker_t>(
      "STAR_TRACKER",
      [&](const star_tracker_t& msg, const RxInfo& info) {
        StarTrackerMeasurement m;
        const std::string why = starTrackerFromMessage(msg, m);
        if (!why.empty()) node.countRejected(info.channel, why);
        if (lockstep) {
          buffer.addStarTracker(msg.header.sim_utime, m, why.empty());
        } else if (why.empty()) {
          controller.onStarTracker(m);
          latest_input_utime = std::max(latest_input_utime, msg.header.sim_utime);
        }
      },
      input_options);
  SimMicros next_control = -1;  // -1: not started
  node.subscribe<sim_command_t>(
      "SIM_COMMAND",
      [&](const sim_command_t& msg, const RxInfo& info) {
        if (!msg.target.empty() && msg.target != kProcessName && msg.target != "controller" &&
            msg.target != options.prefix) {
          return;  // addressed to someone else
        }
        GuidanceCommand command;
        const std::string why =
            guidanceCommandFromMessage(msg, std::max<SimMicros>(next_control, 0), command);
        if (!why.empty()) {
          node.countRejected(info.channel, why);
          spdlog::warn("SIM_COMMAND rejected: {}", why);
          return;
        }
        spdlog::info("SIM_COMMAND {} (applied at the next control instant)", command.verb);
        controller.command(command);
      },
      SubscribeOptions{});

  std::string last_note;
  auto act = [&](SimMicros t_c) {
    const ControlStepOutput out = controller.step(t_c);
    node.publish("ACTUATOR_CMD", actuatorCommandToMessage(out));
    node.publish("ATT_ESTIMATE", estimateToMessage(out));
    node.publish("ATT_REFERENCE", referenceToMessage(out));
    node.setSimUtime(t_c);
    if (out.note != last_note) {
      if (!out.note.empty())
        spdlog::warn("t = {:.3f} s: {}", microsToSeconds(t_c), out.note);
      else
        spdlog::info("t = {:.3f} s: nominal again", microsToSeconds(t_c));
      last_note = out.note;
    }
    node.setState(heartbeat_t::STATE_RUNNING, out.note);
  };

  node.setState(heartbeat_t::STATE_STARTING, "waiting for the first input");
  double waiting_since_s = -1.0;
  double last_request_s = -1e300;
  double last_warning_s = -1e300;
  try {
    while (!node.stopRequested()) {
      node.spinOnce(kSpinWaitS);
      if (!lockstep) {
        if (latest_input_utime >= 0 && next_control < 0)
          next_control = config.control.nextAtOrAfter(latest_input_utime);
        while (next_control >= 0 && next_control <= latest_input_utime) {
          act(next_control);
          next_control += config.control.period();
        }
        continue;
      }
      while (!node.stopRequested()) {
        if (next_control < 0 && buffer.firstSeen() >= 0) next_control = buffer.firstControlInstant();
        const std::vector<std::string> missing =
            buffer.missingBy(std::max<SimMicros>(next_control, 0));
        if (!missing.empty()) {
          const double now = monotonicNow();
          if (waiting_since_s < 0) waiting_since_s = now;
          if (now - last_request_s > kRequestMissingPeriodS) {
            for (const std::string& channel : missing)
              if (!node.requestMissing(channel)) node.requestResend(channel, 0, -1);
            last_request_s = now;
          }
          if (now - waiting_since_s > kStallWarningPeriodS &&
              now - last_warning_s > kStallWarningPeriodS) {
            const std::string note =
                "waiting for " + joined(missing) + " due by t = " +
                std::to_string(microsToSeconds(std::max<SimMicros>(next_control, 0))) + " s";
            spdlog::warn("{}", note);
            node.setState(heartbeat_t::STATE_STALLED, note);
            last_warning_s = now;
          }
          if (now - waiting_since_s > lockstep_timeout_s) {
            spdlog::error("lockstep timeout: no {} for {:.1f} s of wall time", joined(missing),
                          lockstep_timeout_s);
            return 1;
          }
          break;
        }
        waiting_since_s = -1.0;
        buffer.deliverUpTo(next_control, controller);
        act(next_control);
        next_control += config.control.period();
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  const NodeCounters& c = node.counters();
  spdlog::info("stopped: {} messages in, {} out, {} rejected, {} decode errors", c.msgs_in,
               c.msgs_out, c.rejected, c.decode_errors);
  return 0;
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  try {
    return attsim::run(argc, argv);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
