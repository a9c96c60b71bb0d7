#include "sensors/sensor_messages.hpp"

#include <limits>
#include <stdexcept>

#include "core/message_checks.hpp"

namespace attsim {

// ---- Truth message -> model inputs ----

std::string truthProblem(const attitude_truth_t& truth, const RateSchedule& truth_schedule) {
  std::string problem = firstContractViolation(truth);
  if (!problem.empty()) return problem;
  if (!truth_schedule.isInstant(truth.header.sim_utime)) {
    return "header.sim_utime " + std::to_string(truth.header.sim_utime) +
           " is not an instant of the truth schedule (period " +
           std::to_string(truth_schedule.period()) + " us)";
  }
  return {};
}

Vec3 thetaFromTruth(const attitude_truth_t& truth) {
  return Vec3(truth.theta_b[0], truth.theta_b[1], truth.theta_b[2]);
}

StarTrackerTruth starTrackerTruthFromMessage(const attitude_truth_t& truth,
                                             const Vec3& sun_direction_i) {
  StarTrackerTruth out;
  out.q_ib = Quaternion::fromArray(truth.q_ib);
  out.omega_b = Vec3(truth.omega_b[0], truth.omega_b[1], truth.omega_b[2]);
  out.sun_direction_i = sun_direction_i;
  out.position_i = Vec3(truth.position_i[0], truth.position_i[1], truth.position_i[2]);
  return out;
}

// ---- Model samples <-> messages ----

gyro_t gyroSampleToMessage(const GyroSample& sample, SimMicros sim_utime) {
  gyro_t out{};
  out.header.sim_utime = sim_utime;
  for (int axis = 0; axis < 3; ++axis) {
    out.omega_b[axis] = sample.omega_b[axis];
    out.delta_theta_b[axis] = sample.delta_theta_b[axis];
  }
  out.interval_s = sample.interval_s;
  out.valid = sample.valid ? 1 : 0;
  out.status = sample.status;
  return out;
}

GyroSample gyroSampleFromMessage(const gyro_t& message) {
  GyroSample out;
  out.omega_b = Vec3(message.omega_b[0], message.omega_b[1], message.omega_b[2]);
  out.delta_theta_b =
      Vec3(message.delta_theta_b[0], message.delta_theta_b[1], message.delta_theta_b[2]);
  out.interval_s = message.interval_s;
  out.valid = message.valid != 0;
  out.status = message.status;
  return out;
}

star_tracker_t starTrackerSampleToMessage(const StarTrackerSample& sample,
                                          SimMicros publish_sim_utime) {
  star_tracker_t out{};
  out.header.sim_utime = publish_sim_utime;
  out.exposure_sim_utime = sample.exposure_sim_utime;
  sample.q_ib.canonical().toArray(out.q_ib);
  sample.q_bs.canonical().toArray(out.q_bs);
  out.sigma_cross_rad = sample.sigma_cross_rad;
  out.sigma_roll_rad = sample.sigma_roll_rad;
  out.valid = sample.valid ? 1 : 0;
  out.status = sample.status;
  return out;
}

StarTrackerSample starTrackerSampleFromMessage(const star_tracker_t& message) {
  StarTrackerSample out;
  out.exposure_sim_utime = message.exposure_sim_utime;
  out.available_sim_utime = message.header.sim_utime;
  out.q_ib = Quaternion::fromArray(message.q_ib);
  out.q_bs = Quaternion::fromArray(message.q_bs);
  out.sigma_cross_rad = message.sigma_cross_rad;
  out.sigma_roll_rad = message.sigma_roll_rad;
  out.valid = message.valid != 0;
  out.status = message.status;
  return out;
}

void requireMultipleOfTruthPeriod(const RateSchedule& sensor, const RateSchedule& truth,
                                  const std::string& what) {
  if (sensor.period() < truth.period() || sensor.period() % truth.period() != 0) {
    throw std::invalid_argument(what + ": period " + std::to_string(sensor.period()) +
                                " us is not a multiple of the truth period " +
                                std::to_string(truth.period()) +
                                " us (run.truth_rate_hz): a sensor samples at truth instants");
  }
}

// ---- GyroSampler ----

GyroSampler::GyroSampler(const GyroParams& params, std::uint64_t seed,
                         const RateSchedule& truth_schedule)
    : model_(params, seed),
      truth_(truth_schedule),
      gyro_(RateSchedule::fromHz(params.rate_hz, "sensors.gyro.rate_hz")) {
  requireMultipleOfTruthPeriod(gyro_, truth_, "sensors.gyro.rate_hz");
}

gyro_t GyroSampler::invalidSample(SimMicros sim_utime, std::int32_t status) const {
  GyroSample sample;
  sample.valid = false;
  sample.status = status;
  sample.interval_s = gyro_.periodSeconds();
  return gyroSampleToMessage(sample, sim_utime);
}

std::vector<gyro_t> GyroSampler::onTruth(SimMicros sim_utime, const std::optional<Vec3>& theta_b) {
  std::vector<gyro_t> out;
  onTruth(sim_utime, theta_b, out);
  return out;
}

void GyroSampler::onTruth(SimMicros sim_utime, const std::optional<Vec3>& theta_b,
                          std::vector<gyro_t>& out) {
  out.clear();
  if (!started_) {
    // Start (t = 0, or mid-run after a restart): owe nothing before the first truth seen.
    started_ = true;
    next_index_ = gyro_.nextAtOrAfter(sim_utime) / gyro_.period();
  }
  // Instants the truth skipped: nothing to measure them with.
  while (nextSampleSimUtime() < sim_utime) {
    out.push_back(invalidSample(nextSampleSimUtime(), GyroStatus::kTruthStale));
    ++next_index_;
  }
  if (nextSampleSimUtime() != sim_utime) return;  // not a gyro instant, or already acted on
  ++next_index_;
  if (!theta_b) {
    out.push_back(invalidSample(sim_utime, GyroStatus::kTruthInvalid));
    return;
  }
  if (!reference_sim_utime_) {
    // First good truth: it is only the angle reference (no interval yet).
    model_.initialize(*theta_b);
    reference_sim_utime_ = sim_utime;
    GyroSample first;
    first.valid = false;
    first.interval_s = 0.0;
    out.push_back(gyroSampleToMessage(first, sim_utime));
    return;
  }
  // The increment since the last good truth is exact whatever happened in between (theta_b is a
  // running integral), so one sample over the whole span keeps the summed angle right.
  const double dt_s = microsToSeconds(sim_utime - *reference_sim_utime_);
  const GyroSample sample = model_.sample(*theta_b, dt_s);
  reference_sim_utime_ = sim_utime;
  out.push_back(gyroSampleToMessage(sample, sim_utime));
}

std::vector<gyro_t> GyroSampler::onStale(SimMicros until_sim_utime) {
  std::vector<gyro_t> out;
  if (!started_) return out;
  while (nextSampleSimUtime() <= until_sim_utime) {
    out.push_back(invalidSample(nextSampleSimUtime(), GyroStatus::kTruthStale));
    ++next_index_;
  }
  return out;
}

// ---- StarTrackerSampler ----

StarTrackerSampler::StarTrackerSampler(const StarTrackerParams& params, std::uint64_t seed,
                                       const RateSchedule& truth_schedule,
                                       const Vec3& sun_direction_i)
    : model_(params, seed),
      truth_(truth_schedule),
      tracker_(RateSchedule::fromHz(params.rate_hz, "sensors.star_tracker.rate_hz")),
      sun_direction_i_(sun_direction_i) {
  requireMultipleOfTruthPeriod(tracker_, truth_, "sensors.star_tracker.rate_hz");
  if (!sun_direction_i_.allFinite()) {
    throw std::invalid_argument("sensors.star_tracker.sun_direction_i: not finite");
  }
  setNextIndex(0);
}

void StarTrackerSampler::setNextIndex(std::int64_t index) {
  next_index_ = index;
  next_exposure_sim_utime_ = model_.params().exposureSimUtime(index);
}

SimMicros StarTrackerSampler::publishSimUtime(SimMicros exposure_sim_utime) const {
  return truth_.nextAtOrAfter(exposure_sim_utime + model_.params().latencyUtime());
}

void StarTrackerSampler::expose(SimMicros exposure_sim_utime, const attitude_truth_t* truth) {
  StarTrackerTruth input;
  if (truth != nullptr) {
    input = starTrackerTruthFromMessage(*truth, sun_direction_i_);
  } else {
    // No usable truth: the model reports kTruthInvalid and still draws its random numbers.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    input.q_ib = Quaternion(nan, nan, nan, nan);
  }
  const StarTrackerSample sample = model_.measure(input, exposure_sim_utime);
  pending_.push_back(starTrackerSampleToMessage(sample, publishSimUtime(exposure_sim_utime)));
}

void StarTrackerSampler::flush(SimMicros sim_utime, std::vector<star_tracker_t>& out) {
  while (!pending_.empty() && pending_.front().header.sim_utime <= sim_utime) {
    out.push_back(pending_.front());
    pending_.pop_front();
  }
}

std::vector<star_tracker_t> StarTrackerSampler::onTruth(SimMicros sim_utime,
                                                        const attitude_truth_t* truth) {
  std::vector<star_tracker_t> out;
  onTruth(sim_utime, truth, out);
  return out;
}

void StarTrackerSampler::onTruth(SimMicros sim_utime, const attitude_truth_t* truth,
                                 std::vector<star_tracker_t>& out) {
  out.clear();
  if (!started_) {
    started_ = true;
    setNextIndex(tracker_.nextAtOrAfter(sim_utime) / tracker_.period());
  }
  while (nextExposureSimUtime() < sim_utime) {
    expose(nextExposureSimUtime(), nullptr);  // skipped truth
    setNextIndex(next_index_ + 1);
  }
  if (nextExposureSimUtime() == sim_utime) {
    expose(sim_utime, truth);
    setNextIndex(next_index_ + 1);
  }
  flush(sim_utime, out);
}

std::vector<star_tracker_t> StarTrackerSampler::onStale(SimMicros until_sim_utime) {
  if (!started_) return {};
  while (nextExposureSimUtime() <= until_sim_utime) {
    expose(nextExposureSimUtime(), nullptr);
    setNextIndex(next_index_ + 1);
  }
  std::vector<star_tracker_t> out;
  flush(until_sim_utime, out);
  return out;
}

}  // namespace attsim
