#include "tools/in_process/in_process_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "controller/controller_config.hpp"
#include "dynamics/dynamics_config.hpp"
#include "sensors/sensor_messages.hpp"
#include "sensors/sensor_scenario.hpp"

namespace attsim {

InProcessResult runInProcess(const Scenario& scenario, const InProcessOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const dynamics::DynamicsProcessParams dyn = dynamics::dynamicsProcessParamsFromScenario(scenario);
  const ControllerConfig ctrl = controllerConfigFromScenario(scenario);
  const std::int64_t seed_signed = scenario.getInt("run.seed");
  const auto seed = static_cast<std::uint64_t>(seed_signed);
  const bool controller_enabled = dyn.controller_enabled;

  dynamics::RigidBodyModel model(dyn.model);
  model.setInitialConditions(dyn.initial_q_ib, dyn.initial_omega_b);
  const RateSchedule truth_schedule(dyn.truth_period_us);
  GyroSampler gyro(gyroParamsFromScenario(scenario), seed, truth_schedule);
  StarTrackerSampler star(starTrackerParamsFromScenario(scenario), seed, truth_schedule,
                          sunDirectionFromScenario(scenario));
  ControllerCore controller(ctrl);
  const bool use_truth = ctrl.estimator == EstimatorKind::kTruth;

  InProcessResult result;
  InProcessSummary& sum = result.summary;
  Vec3 pointing_sq = Vec3::Zero();
  Vec3 estimation_sq = Vec3::Zero();
  double nees_total = 0.0;
  std::int64_t within = 0;
  std::int64_t within_total = 0;
  int pointing_count = 0;
  int estimator_count = 0;

  const std::int64_t steps_per_truth = dyn.truth_period_us / dyn.model.stepUs();
  const SimMicros end_us = dyn.duration_us;
  // Reused every instant (each is overwritten whole): their vectors keep their capacity, so the
  // loop does not allocate for them.
  attitude_truth_t truth_msg{};
  std::vector<gyro_t> gyro_msgs;
  std::vector<star_tracker_t> star_msgs;
  actuator_command_t cmd_msg{};
  dynamics::ActuatorCommand command;
  for (SimMicros t = 0; t <= end_us; t += dyn.truth_period_us) {
    const dynamics::Truth truth = model.truth();
    dynamics::truthToMessage(truth, truth_msg);
    const bool truth_ok = truthProblem(truth_msg, truth_schedule).empty();
    if (!truth_ok) ++result.messages_rejected;

    // Sensors act on this truth message; their outputs go to the controller in time order,
    // GYRO before STAR_TRACKER (both carry sim_utime t).
    gyro.onTruth(t, truth_ok ? std::optional<Vec3>(thetaFromTruth(truth_msg)) : std::nullopt,
                 gyro_msgs);
    star.onTruth(t, truth_ok ? &truth_msg : nullptr, star_msgs);
    if (use_truth) {
      Quaternion q;
      Vec3 w;
      if (truthFromMessage(truth_msg, q, w).empty())
        controller.onTruth(t, q, w);
      else
        ++result.messages_rejected;
    }
    for (const gyro_t& m : gyro_msgs) {
      GyroIncrement g;
      if (gyroIncrementFromMessage(m, ctrl, g).empty())
        controller.onGyro(g);
      else
        ++result.messages_rejected;
    }
    for (const star_tracker_t& m : star_msgs) {
      StarTrackerMeasurement s;
      if (starTrackerFromMessage(m, s).empty())
        controller.onStarTracker(s);
      else
        ++result.messages_rejected;
    }

    if (controller_enabled && ctrl.control.isInstant(t)) {
      const ControlStepOutput out = controller.step(t);
      actuatorCommandToMessage(out, cmd_msg);
      if (dynamics::commandFromMessage(cmd_msg, dyn.model, &command).empty()) {
        model.setCommand(command);
      } else {
        ++result.messages_rejected;
      }

      StepRecord r;
      r.t_s = microsToSeconds(t);
      r.mode = static_cast<std::int8_t>(out.reference.mode);
      r.estimator_initialised = out.estimator_initialised;
      r.coasting = out.coasting;
      r.omega_b = truth.omega_b;
      r.q_true_ib = truth.q_ib;
      r.reference_rate_rad_s = out.reference.omega_b.norm();
      r.torque_b = out.torque_b;
      if (out.reference.attitude_controlled)
        r.pointing_error_b = attitudeErrorVector(out.reference.q_ib, truth.q_ib);
      if (out.estimator_initialised && !use_truth) {
        r.estimation_error_b = attitudeErrorVector(out.estimate.q_ib, truth.q_ib);
        r.bias_error_b = gyro.model().currentBias_b() - out.estimate.gyro_bias_b;
        r.sigma_att_rad = out.estimate.sigma_att_rad;
        Vec6 x;
        x << r.estimation_error_b, r.bias_error_b;
        r.nees = x.dot(out.estimate.covariance.ldlt().solve(x));
      }
      for (std::size_t k = 0; k < truth.wheel_speed.size(); ++k) {
        r.max_wheel_speed_fraction =
            std::max(r.max_wheel_speed_fraction,
                     std::fabs(truth.wheel_speed[k]) / dyn.model.wheels[k].max_speed);
      }
      sum.max_wheel_speed_fraction =
          std::max(sum.max_wheel_speed_fraction, r.max_wheel_speed_fraction);

      if (r.t_s >= options.window_start_s && r.t_s <= options.window_end_s) {
        ++sum.samples;
        if (out.reference.attitude_controlled) {
          ++pointing_count;
          pointing_sq += r.pointing_error_b.cwiseAbs2();
          sum.pointing_max_rad = std::max(sum.pointing_max_rad, r.pointing_error_b.norm());
        }
        if (r.estimator_initialised && !use_truth) {
          ++estimator_count;
          estimation_sq += r.estimation_error_b.cwiseAbs2();
          nees_total += r.nees;
          for (int i = 0; i < 3; ++i) {
            ++within_total;
            if (std::fabs(r.estimation_error_b[i]) < 3.0 * r.sigma_att_rad[i]) ++within;
          }
        }
      }
      if (options.keep_records) result.records.push_back(r);
    }
    if (t == end_us) {
      sum.final_rate_rad_s = truth.omega_b.norm();
      break;
    }
    model.advance(steps_per_truth);
  }

  if (pointing_count > 0) sum.pointing_rms_b = (pointing_sq / pointing_count).cwiseSqrt();
  if (estimator_count > 0) {
    sum.estimation_rms_b = (estimation_sq / estimator_count).cwiseSqrt();
    sum.mean_nees = nees_total / estimator_count;
    sum.nees_samples = estimator_count;
    sum.fraction_within_3sigma = static_cast<double>(within) / static_cast<double>(within_total);
  }
  result.star_tracker_rejected = controller.mekf().counters().rejected_outliers;
  result.star_tracker_invalid = controller.mekf().counters().rejected_invalid;
  result.star_tracker_too_old = controller.mekf().counters().rejected_too_old;
  result.sim_seconds = microsToSeconds(end_us);
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace attsim
