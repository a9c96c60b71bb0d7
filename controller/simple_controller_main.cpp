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
// The logic below (SimpleController) uses no LCM; the bus, the CLI and the clock-mode loop are
// runControllerProcess (controller_process.hpp), the same as attsim-controller's.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <string>

#include "controller/controller_config.hpp"
#include "controller/controller_process.hpp"

namespace attsim {
namespace {

// [s] gyro increments kept to re-propagate a star-tracker attitude from its exposure time: the
// largest latency plus a margin (older exposures are propagated from the oldest increment kept).
constexpr double kGyroHistoryMarginS = 2.0;

// ---- model side (no LCM) ---------------------------------------------------------------------

class SimpleController : public ControllerLogic {
 public:
  explicit SimpleController(const ControllerConfig& config)
      : config_(config), guidance_(config.guidance), wheels_(config.allocation), commands_(config) {
    const Mat3& J = config.control_law.inertia_b;
    k_d_ = 2.0 * config.control_law.damping * config.control_law.natural_frequency * J;
    guidance_.setTorqueCapability(
        wheels_.torqueCapability(config.control_law.max_torque_b.minCoeff()));
    // The tracker's 1σ per body axis: its sensor-frame noise (cross, cross, roll) through q_bs.
    R_bs_sq_ = config.mekf.q_bs.toRotationMatrix().cwiseAbs2();
  }

  void onGyro(const GyroIncrement& g) override {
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

  void onStarTracker(const StarTrackerMeasurement& m) override {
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

  // Not subscribed (this controller flies on the sensors only, ControllerProgram::reads_truth).
  void onTruth(SimMicros, const Quaternion&, const Vec3&) override {}

  void command(const GuidanceCommand& c) override { commands_.push(c); }

  ControlStepOutput step(SimMicros t_c) override {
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

    // Scheduled commands due by t_c (one started mid-run takes only the last one due), then the
    // live ones.
    commands_.applyDue(t_c, guidance_, have_attitude_, e.q_ib);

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

    wheels_.updateSpeeds(e.omega_b);
    WheelStep wheel_step = wheels_.allocate(out.torque_b, dt_s);
    out.wheel_torque = std::move(wheel_step.wheel_torque);
    out.momentum = std::move(wheel_step.momentum);
    if (out.note.empty()) out.note = wheel_step.note;
    out.estimator_initialised = have_attitude_;
    out.reference = reference;
    out.estimate = e;
    return out;
  }

 private:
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

  ControllerConfig config_;
  Guidance guidance_;
  WheelDeadReckoning wheels_;
  Mat3 k_d_ = Mat3::Zero();
  Mat3 R_bs_sq_ = Mat3::Identity();
  GuidanceCommands commands_;
  std::deque<GyroIncrement> history_;
  SimMicros last_gyro_utime_ = -1;
  SimMicros last_exposure_utime_ = -1;
  SimMicros attitude_utime_ = -1;
  bool have_rate_ = false;
  bool have_attitude_ = false;
  Vec3 rate_b_ = Vec3::Zero();
  Quaternion q_ib_;
  Vec3 sigma_b_ = Vec3::Zero();
};

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  attsim::ControllerProgram program;
  program.name = "attsim-simple-controller";
  program.description =
      "attsim-simple-controller: rate damping + PD on the raw star-tracker attitude (no filter) "
      "over LCM";
  program.reads_truth = false;
  program.make = [](const attsim::ControllerConfig& config) {
    return std::make_unique<attsim::SimpleController>(config);
  };
  try {
    return attsim::runControllerProcess(argc, argv, program);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
