// Sensor models <-> LCM messages, and the sampling schedule of the sensor processes
// (/work/notes/protocol.md, DESIGN.md §4). No LCM transport and no logging here: only the generated
// message types, so the in-process runner and unit tests use exactly what the processes use.
//
// Schedule (both clock modes; lockstep sees every truth message in order, realtime the newest):
//  - GyroSampler: one GYRO at every gyro instant k * T_gyro (T_gyro a multiple of T_truth), acting
//    on the ATT_TRUTH with that sim_utime. The increment is theta_b(t_k) - theta_b(t_ref), t_ref
//    the last instant with good truth, so the measured rate is the exact mean over the published
//    interval_s (usually T_gyro; longer after bad or missing truth). The first sample (t = 0, or
//    the first instant seen after a mid-run start) has no interval: valid = false, status 0.
//    Rejected truth at an instant: valid = false, STATUS_TRUTH_INVALID. An instant the truth
//    skipped (a message given up in lockstep, not delivered in realtime, or stale truth):
//    valid = false, STATUS_TRUTH_STALE.
//  - StarTrackerSampler: exposes at every k * T_st (a multiple of T_truth) from the truth at that
//    instant and publishes the sample at the first truth instant >= exposure + latency
//    (header.sim_utime = that instant, exposure_sim_utime = exposure). Exposures with rejected,
//    skipped or stale truth are published valid = false, STATUS_TRUTH_INVALID ("truth stale or not
//    finite"). The model is called for every exposure (with a non-finite truth when there is
//    none), so it draws the same random numbers per exposure whatever happened to the truth.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "core/sim_time.hpp"
#include "sensors/gyro_model.hpp"
#include "sensors/star_tracker_model.hpp"

namespace attsim {

// ---- Truth message -> model inputs ----

// Why a decoded ATT_TRUTH must not be used, or "" when it may: a non-finite field or inconsistent
// wheel arrays (firstInvalidField), a q_ib that is not unit norm within kUnitQuaternionTolerance
// (or q4 < 0), num_wheels < 0, or a sim_utime that is negative or not an instant of the truth
// schedule (the dynamics only publishes at k * T_truth).
std::string truthProblem(const attitude_truth_t& truth, const RateSchedule& truth_schedule);

Vec3 thetaFromTruth(const attitude_truth_t& truth);  // [rad] theta_b, body axes
// The star tracker's inputs at the truth's instant; sun_direction_i from the scenario.
StarTrackerTruth starTrackerTruthFromMessage(const attitude_truth_t& truth,
                                             const Vec3& sun_direction_i);

// ---- Model samples <-> messages (header.utime, seq and publisher_id are the node's) ----

gyro_t gyroSampleToMessage(const GyroSample& sample, SimMicros sim_utime);
GyroSample gyroSampleFromMessage(const gyro_t& message);
// publish_sim_utime: the truth instant the sample is published at (header.sim_utime).
star_tracker_t starTrackerSampleToMessage(const StarTrackerSample& sample,
                                          SimMicros publish_sim_utime);
StarTrackerSample starTrackerSampleFromMessage(const star_tracker_t& message);

// Throws std::invalid_argument naming `what` unless the sensor period is a positive multiple of the
// truth period (a sensor acts on truth instants only).
void requireMultipleOfTruthPeriod(const RateSchedule& sensor, const RateSchedule& truth,
                                  const std::string& what);

// ---- Sampling schedule ----

class GyroSampler {
 public:
  // Throws std::invalid_argument if params are invalid or T_gyro is not a multiple of T_truth.
  GyroSampler(const GyroParams& params, std::uint64_t seed, const RateSchedule& truth_schedule);

  // One truth message in simulation-time order (lockstep: every one; realtime: the newest).
  // theta_b: its running angle when it passed truthProblem(), nullopt when it was rejected (its
  // sim_utime must still be a truth instant). Returns the GYRO messages due, in time order.
  // Truth older than what was already acted on is ignored.
  std::vector<gyro_t> onTruth(SimMicros sim_utime, const std::optional<Vec3>& theta_b);
  // The same into `out` (cleared first; its capacity is reused: no allocation per instant).
  void onTruth(SimMicros sim_utime, const std::optional<Vec3>& theta_b, std::vector<gyro_t>& out);
  // Realtime, truth stale: every gyro instant <= until_sim_utime not yet published, as invalid
  // STATUS_TRUTH_STALE samples.
  std::vector<gyro_t> onStale(SimMicros until_sim_utime);

  bool started() const { return started_; }
  SimMicros nextSampleSimUtime() const { return next_index_ * gyro_.period(); }
  const GyroModel& model() const { return model_; }
  const RateSchedule& schedule() const { return gyro_; }

 private:
  gyro_t invalidSample(SimMicros sim_utime, std::int32_t status) const;

  GyroModel model_;
  RateSchedule truth_;
  RateSchedule gyro_;
  bool started_ = false;         // a truth message has been seen
  std::int64_t next_index_ = 0;  // next gyro instant to publish: next_index_ * T_gyro
  std::optional<SimMicros> reference_sim_utime_;  // instant of the model's angle reference
};

class StarTrackerSampler {
 public:
  // Throws std::invalid_argument if params are invalid, T_st is not a multiple of T_truth or
  // sun_direction_i is not finite.
  StarTrackerSampler(const StarTrackerParams& params, std::uint64_t seed,
                     const RateSchedule& truth_schedule, const Vec3& sun_direction_i);

  // As GyroSampler::onTruth; truth is nullptr when the message was rejected. Returns the
  // STAR_TRACKER messages whose publication instant is <= sim_utime, in time order.
  std::vector<star_tracker_t> onTruth(SimMicros sim_utime, const attitude_truth_t* truth);
  // The same into `out` (cleared first; its capacity is reused: no allocation per instant).
  void onTruth(SimMicros sim_utime, const attitude_truth_t* truth, std::vector<star_tracker_t>& out);
  // Realtime, truth stale: exposures <= until_sim_utime become invalid samples, and every pending
  // sample due by until_sim_utime is returned.
  std::vector<star_tracker_t> onStale(SimMicros until_sim_utime);

  // [us] first truth instant >= exposure + latency.
  SimMicros publishSimUtime(SimMicros exposure_sim_utime) const;
  SimMicros nextExposureSimUtime() const { return next_exposure_sim_utime_; }
  const StarTrackerModel& model() const { return model_; }
  const RateSchedule& schedule() const { return tracker_; }

 private:
  void expose(SimMicros exposure_sim_utime, const attitude_truth_t* truth);
  void flush(SimMicros sim_utime, std::vector<star_tracker_t>& out);  // appends
  void setNextIndex(std::int64_t index);  // next_index_ and next_exposure_sim_utime_

  StarTrackerModel model_;
  RateSchedule truth_;
  RateSchedule tracker_;
  Vec3 sun_direction_i_;
  bool started_ = false;
  std::int64_t next_index_ = 0;         // next exposure: exposureSimUtime(next_index_)
  SimMicros next_exposure_sim_utime_ = 0;  // that instant, kept by setNextIndex
  std::deque<star_tracker_t> pending_;  // exposed, waiting for exposure + latency
};

}  // namespace attsim
