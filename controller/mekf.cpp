#include "controller/mekf.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace attsim {

namespace {
// Below this rotation per sample the Φ coefficients use their Taylor series: the closed forms lose
// digits to cancellation (1 - cos θ), the series' next terms are < θ⁴/720 ≈ 1e-15 here.
constexpr double kSeriesAngle = 1e-3;
constexpr double kMicro = 1e-6;  // [s/µs]

std::int64_t toMicroseconds(double seconds) {
  return std::llround(seconds * 1e6);
}

void symmetrise(Mat6& p) {
  p = 0.5 * (p + p.transpose()).eval();
}

void requirePositive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("MekfParams.") + name + " must be positive and finite");
  }
}
}  // namespace

void MekfParams::validate() const {
  requirePositive(gyro_arw, "gyro_arw");
  if (!(gyro_rrw >= 0.0) || !std::isfinite(gyro_rrw)) {
    throw std::invalid_argument("MekfParams.gyro_rrw must be >= 0 and finite");
  }
  requirePositive(initial_bias_sigma, "initial_bias_sigma");
  if (!initial_bias_b.allFinite())
    throw std::invalid_argument("MekfParams.initial_bias_b not finite");
  if (!q_bs.allFinite() || std::abs(q_bs.norm() - 1.0) > 1e-6) {
    throw std::invalid_argument("MekfParams.q_bs must be a unit quaternion");
  }
  requirePositive(history_s, "history_s");
  requirePositive(gate_threshold, "gate_threshold");
  if (max_consecutive_rejections < 1) {
    throw std::invalid_argument("MekfParams.max_consecutive_rejections must be >= 1");
  }
  requirePositive(tracking_sigma_factor, "tracking_sigma_factor");
  requirePositive(tracking_bias_fraction, "tracking_bias_fraction");
}

Mekf::Mekf(const MekfParams& params) : params_(params) {
  params_.validate();
  history_window_us_ = toMicroseconds(params_.history_s);
}

Mat6 Mekf::transitionMatrix(const Vec3& delta_theta_hat_b, double dt_s) {
  const double theta = delta_theta_hat_b.norm();  // w Δt
  const Mat3 k = skew(delta_theta_hat_b);         // [ω̂×] Δt
  const Mat3 k2 = k * k;
  double sin_over, one_minus_cos_over, theta_minus_sin_over;  // sinθ/θ, (1-cosθ)/θ², (θ-sinθ)/θ³
  if (theta < kSeriesAngle) {
    const double t2 = theta * theta;
    sin_over = 1.0 - t2 / 6.0;
    one_minus_cos_over = 0.5 - t2 / 24.0;
    theta_minus_sin_over = 1.0 / 6.0 - t2 / 120.0;
  } else {
    sin_over = std::sin(theta) / theta;
    one_minus_cos_over = (1.0 - std::cos(theta)) / (theta * theta);
    theta_minus_sin_over = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  Mat6 phi = Mat6::Identity();
  // Φ11 = exp(-[Δθ̂×]) = R(Δθ̂)ᵀ: the body-frame error is carried into the new body frame.
  phi.topLeftCorner<3, 3>() = Mat3::Identity() - sin_over * k + one_minus_cos_over * k2;
  // Φ12 = -Δt J_r(Δθ̂) = [ω̂×](1-cos)/w² - IΔt - [ω̂×]²(wΔt - sin)/w³  (REFERENCES.md).
  phi.topRightCorner<3, 3>() =
      dt_s * (-Mat3::Identity() + one_minus_cos_over * k - theta_minus_sin_over * k2);
  return phi;
}

Mat6 Mekf::processNoise(double dt_s, double sigma_v, double sigma_u) {
  // δθ(Δt) = -∫η_v - ∫(Δt - s) η_u ds and Δβ(Δt) = ∫η_u give these variances and the negative
  // cross term (the Farrenkopf gyro model of REFERENCES.md reproduces them exactly).
  const double su2 = sigma_u * sigma_u;
  Mat6 q = Mat6::Zero();
  q.topLeftCorner<3, 3>() =
      (sigma_v * sigma_v * dt_s + su2 * dt_s * dt_s * dt_s / 3.0) * Mat3::Identity();
  q.topRightCorner<3, 3>() = -0.5 * su2 * dt_s * dt_s * Mat3::Identity();
  q.bottomLeftCorner<3, 3>() = q.topRightCorner<3, 3>();
  q.bottomRightCorner<3, 3>() = su2 * dt_s * Mat3::Identity();
  return q;
}

Mat3 Mekf::measurementNoiseBody(const Quaternion& q_bs, double sigma_cross_rad,
                                double sigma_roll_rad) {
  const Mat3 r_bs = q_bs.toRotationMatrix();
  const Vec3 variance_s(sigma_cross_rad * sigma_cross_rad, sigma_cross_rad * sigma_cross_rad,
                        sigma_roll_rad * sigma_roll_rad);
  return r_bs * variance_s.asDiagonal() * r_bs.transpose();
}

void Mekf::propagateState(FilterState& state, const Vec3& delta_theta_b, double dt_s,
                          std::int64_t end_utime) const {
  state.sim_utime = end_utime;
  if (!state.initialised || dt_s <= 0.0) return;
  const Vec3 delta_theta_hat_b = delta_theta_b - state.bias_b * dt_s;  // Δθ̂ = Δθ - β̂ Δt
  const Mat6 phi = transitionMatrix(delta_theta_hat_b, dt_s);
  // q̂ ← q̂ ⊗ exp(Δθ̂): exact for a constant rate over the sample (DESIGN.md §2 kinematics).
  state.q_ib = (state.q_ib * Quaternion::fromRotationVector(delta_theta_hat_b)).normalized();
  // Φ P Φᵀ by blocks, Φ = [A B; 0 I] (Φ21 = 0, Φ22 = I exactly): with [M1 M2] = the top rows of
  // Φ P, Φ P Φᵀ = [M1 Aᵀ + M2 Bᵀ, M2; M2ᵀ, P22]. A third of the multiplications of the 6x6 form.
  const Mat3 a = phi.topLeftCorner<3, 3>();
  const Mat3 b = phi.topRightCorner<3, 3>();
  Mat6& p = state.covariance;
  const Mat3 m1 = a * p.topLeftCorner<3, 3>() + b * p.bottomLeftCorner<3, 3>();
  const Mat3 m2 = a * p.topRightCorner<3, 3>() + b * p.bottomRightCorner<3, 3>();
  p.topLeftCorner<3, 3>() = m1 * a.transpose() + m2 * b.transpose();
  p.topRightCorner<3, 3>() = m2;
  p.bottomLeftCorner<3, 3>() = m2.transpose();
  if (dt_s != noise_dt_s_) {
    noise_ = processNoise(dt_s, params_.gyro_arw, params_.gyro_rrw);
    noise_dt_s_ = dt_s;
  }
  p += noise_;
  symmetrise(state.covariance);
}

void Mekf::propagatePartial(FilterState& state, const GyroIncrement& sample,
                            std::int64_t to_utime) const {
  const std::int64_t dt_us = std::max<std::int64_t>(1, toMicroseconds(sample.dt_s));
  const std::int64_t start_utime = sample.sim_utime - dt_us;
  if (state.sim_utime < start_utime) {
    // A gap with no gyro data: hold the last measured rate (and let P grow over it).
    const double gap_s = static_cast<double>(start_utime - state.sim_utime) * kMicro;
    propagateState(state, state.omega_measured_b * gap_s, gap_s, start_utime);
  }
  const std::int64_t span_us = to_utime - state.sim_utime;
  if (span_us <= 0) return;
  // Constant rate within one sample: a part of the interval gets the same part of the increment.
  const double fraction = static_cast<double>(span_us) / static_cast<double>(dt_us);
  propagateState(state, sample.delta_theta_b * fraction, static_cast<double>(span_us) * kMicro,
                 to_utime);
  if (to_utime == sample.sim_utime) state.omega_measured_b = sample.omega_b;
}

bool Mekf::measurementWellFormed(const StarTrackerMeasurement& m) const {
  return m.valid && m.q_ib.allFinite() && m.q_ib.norm() > 0.5 && m.sigma_cross_rad > 0.0 &&
         m.sigma_roll_rad > 0.0 && std::isfinite(m.sigma_cross_rad) &&
         std::isfinite(m.sigma_roll_rad);
}

Mekf::ApplyResult Mekf::applyMeasurement(FilterState& state, const StarTrackerMeasurement& m,
                                         bool gate) {
  const Mat3 r_b = measurementNoiseBody(params_.q_bs, m.sigma_cross_rad, m.sigma_roll_rad);
  // z = 2 vec(q̂⁻¹ ⊗ q_m), sign-canonical: the body-frame error of q̂ seen by the tracker, H = [I 0].
  const Vec3 z = attitudeErrorVector(state.q_ib, m.q_ib.normalized());
  const Mat3 s = state.covariance.topLeftCorner<3, 3>() + r_b;
  const Mat3 s_inv = s.inverse();
  const double d2 = z.dot(s_inv * z);
  if (gate) {
    last_mahalanobis_sq_ = d2;
    if (!(d2 <= params_.gate_threshold)) return ApplyResult::kRejected;
  }
  const Eigen::Matrix<double, 6, 3> k = state.covariance.leftCols<3>() * s_inv;  // P Hᵀ S⁻¹
  const Vec6 dx = k * z;
  Mat6 i_kh = Mat6::Identity();
  i_kh.leftCols<3>() -= k;
  // Joseph form: stays symmetric positive definite whatever the rounding in K.
  state.covariance = i_kh * state.covariance * i_kh.transpose() + k * r_b * k.transpose();
  // Reset: fold δθ into q̂ (q = q̂ ⊗ δq) and Δβ into β̂; the error state is zero again.
  const Vec3 dtheta_b = dx.head<3>();
  state.q_ib = (state.q_ib * errorQuaternion(dtheta_b)).normalized();
  state.bias_b += dx.tail<3>();
  if (params_.reset_covariance_jacobian) {
    // New error δθ' = log(δq(a)* ⊗ δq(a + e)) ≈ (I - ½[a×]) e  (Markley 2003, reset step).
    Mat6 g = Mat6::Identity();
    g.topLeftCorner<3, 3>() -= 0.5 * skew(dtheta_b);
    state.covariance = g * state.covariance * g.transpose();
  }
  symmetrise(state.covariance);
  last_sensor_sigma_b_ = r_b.diagonal().cwiseSqrt();
  return ApplyResult::kAccepted;
}

Mekf::FilterState Mekf::initialState(const StarTrackerMeasurement& m) const {
  FilterState state;
  state.sim_utime = m.exposure_sim_utime;
  state.initialised = true;
  state.q_ib = m.q_ib.normalized();
  state.bias_b = params_.initial_bias_b;
  // The estimate is the measurement, so its error is the measurement noise; the bias is unknown.
  state.covariance.setZero();
  state.covariance.topLeftCorner<3, 3>() =
      measurementNoiseBody(params_.q_bs, m.sigma_cross_rad, m.sigma_roll_rad);
  state.covariance.bottomRightCorner<3, 3>() =
      params_.initial_bias_sigma * params_.initial_bias_sigma * Mat3::Identity();
  return state;
}

MeasurementOutcome Mekf::initialiseAt(const StarTrackerMeasurement& m, MeasurementOutcome outcome) {
  const std::int64_t t_e = m.exposure_sim_utime;
  std::size_t j = 0;  // first sample ending after t_e
  while (j < history_.size() && history_[j].sample.sim_utime <= t_e) ++j;
  const Vec3 omega_measured_b =
      (j < history_.size()) ? history_[j].sample.omega_b : current().omega_measured_b;
  FilterState state = initialState(m);
  state.omega_measured_b = omega_measured_b;
  HistoryRing replayed;
  for (std::size_t k = j; k < history_.size(); ++k) {
    GyroIncrement sample = history_[k].sample;
    const std::int64_t dt_us = std::max<std::int64_t>(1, toMicroseconds(sample.dt_s));
    if (k == j && t_e > sample.sim_utime - dt_us) {
      // Keep only the part after t_e, so that later rollbacks from the new base start at t_e.
      const std::int64_t tail_us = sample.sim_utime - t_e;
      sample.delta_theta_b *= static_cast<double>(tail_us) / static_cast<double>(dt_us);
      sample.dt_s = static_cast<double>(tail_us) * kMicro;
    }
    propagatePartial(state, sample, sample.sim_utime);
    replayed.push_back({sample, state});
  }
  base_ = initialState(m);
  base_.omega_measured_b = omega_measured_b;
  has_time_ = true;
  history_ = std::move(replayed);
  last_sensor_sigma_b_ = measurementNoiseBody(params_.q_bs, m.sigma_cross_rad, m.sigma_roll_rad)
                             .diagonal()
                             .cwiseSqrt();
  accepted_in_window_.clear();
  reinitialise_requested_ = false;
  counters_.initialisations += 1;
  counters_.consecutive_rejections = 0;
  return outcome;
}

MeasurementOutcome Mekf::rollBackAndUpdate(const StarTrackerMeasurement& m) {
  const std::int64_t t_e = m.exposure_sim_utime;
  std::size_t j = history_.size();  // first sample ending after t_e (search from the newest)
  while (j > 0 && history_[j - 1].sample.sim_utime > t_e) --j;
  FilterState state = (j == 0) ? base_ : history_[j - 1].after;

  // Everything exposed after the rollback point is applied again, in time order; the new
  // measurement goes after any already-accepted one with the same exposure time.
  std::vector<StarTrackerMeasurement> events;
  for (const auto& a : accepted_in_window_) {
    if (a.exposure_sim_utime > state.sim_utime) events.push_back(a);
  }
  const auto new_position =
      std::upper_bound(events.begin(), events.end(), m,
                       [](const StarTrackerMeasurement& x, const StarTrackerMeasurement& y) {
                         return x.exposure_sim_utime < y.exposure_sim_utime;
                       });
  const std::size_t new_index = static_cast<std::size_t>(new_position - events.begin());
  events.insert(new_position, m);

  std::size_t e = 0;
  auto applyEvent = [&](FilterState& s) {
    const bool is_new = (e == new_index);
    const ApplyResult result = applyMeasurement(s, events[e], is_new);
    ++e;
    return !(is_new && result == ApplyResult::kRejected);
  };
  while (e < events.size() && events[e].exposure_sim_utime <= state.sim_utime) {
    if (!applyEvent(state)) return MeasurementOutcome::kRejectedOutlier;
  }
  const FilterState anchor = state;
  std::vector<HistoryEntry> replayed;
  for (std::size_t k = j; k < history_.size(); ++k) {
    const GyroIncrement& sample = history_[k].sample;
    while (e < events.size() && events[e].exposure_sim_utime <= sample.sim_utime) {
      propagatePartial(state, sample, events[e].exposure_sim_utime);
      if (!applyEvent(state)) return MeasurementOutcome::kRejectedOutlier;
    }
    propagatePartial(state, sample, sample.sim_utime);
    replayed.push_back({sample, state});
  }
  // Accepted: commit the re-run part of the history.
  if (j == 0) {
    base_ = anchor;
  } else {
    history_[j - 1].after = anchor;
  }
  for (std::size_t k = j; k < history_.size(); ++k) history_[k] = replayed[k - j];
  const auto insert_at =
      std::upper_bound(accepted_in_window_.begin(), accepted_in_window_.end(), m,
                       [](const StarTrackerMeasurement& x, const StarTrackerMeasurement& y) {
                         return x.exposure_sim_utime < y.exposure_sim_utime;
                       });
  accepted_in_window_.insert(insert_at, m);
  return MeasurementOutcome::kAccepted;
}

MeasurementOutcome Mekf::update(const StarTrackerMeasurement& measurement) {
  if (!measurementWellFormed(measurement)) {
    counters_.rejected_invalid += 1;
    return MeasurementOutcome::kRejectedInvalid;
  }
  StarTrackerMeasurement m = measurement;
  if (has_time_ && !params_.apply_at_exposure_time) {
    m.exposure_sim_utime = std::max(m.exposure_sim_utime, current().sim_utime);
  }
  if (has_time_ && m.exposure_sim_utime > current().sim_utime) {
    const auto at =
        std::upper_bound(pending_.begin(), pending_.end(), m,
                         [](const StarTrackerMeasurement& x, const StarTrackerMeasurement& y) {
                           return x.exposure_sim_utime < y.exposure_sim_utime;
                         });
    pending_.insert(at, m);
    return MeasurementOutcome::kPending;
  }
  if (has_time_ && m.exposure_sim_utime < base_.sim_utime) {
    counters_.rejected_too_old += 1;
    return MeasurementOutcome::kRejectedTooOld;
  }
  if (!current().initialised || reinitialise_requested_) {
    return initialiseAt(m, MeasurementOutcome::kInitialised);
  }
  const MeasurementOutcome outcome = rollBackAndUpdate(m);
  if (outcome == MeasurementOutcome::kRejectedOutlier) {
    counters_.rejected_outliers += 1;
    counters_.consecutive_rejections += 1;
    if (counters_.consecutive_rejections >= params_.max_consecutive_rejections) {
      // Either the tracker is persistently wrong or the estimate is lost; a lost estimate never
      // comes back through the gate, so start again from the measurement.
      return initialiseAt(m, MeasurementOutcome::kReinitialised);
    }
    return outcome;
  }
  counters_.accepted += 1;
  counters_.consecutive_rejections = 0;
  return outcome;
}

void Mekf::requestReinitialisation() {
  reinitialise_requested_ = true;
}

void Mekf::trimHistory() {
  const std::int64_t now = current().sim_utime;
  while (history_.size() > 1 && history_.front().sample.sim_utime < now - history_window_us_) {
    base_ = history_.front().after;
    history_.pop_front();
  }
  while (!accepted_in_window_.empty() &&
         accepted_in_window_.front().exposure_sim_utime <= base_.sim_utime) {
    accepted_in_window_.pop_front();
  }
}

void Mekf::processPending() {
  while (!pending_.empty() && pending_.front().exposure_sim_utime <= current().sim_utime) {
    const StarTrackerMeasurement m = pending_.front();
    pending_.pop_front();
    update(m);
  }
}

void Mekf::propagate(const GyroIncrement& sample) {
  if (has_time_ && sample.sim_utime <= current().sim_utime) return;  // stale or duplicate
  GyroIncrement s = sample;
  const std::int64_t dt_us = std::max<std::int64_t>(1, toMicroseconds(s.dt_s));
  if (!has_time_) {
    base_.sim_utime = s.sim_utime - dt_us;
    has_time_ = true;
  }
  if (!s.valid || !s.delta_theta_b.allFinite() || !s.omega_b.allFinite() || !(s.dt_s > 0.0)) {
    counters_.invalid_gyro_samples += 1;
    s.dt_s = static_cast<double>(dt_us) * kMicro;
    s.omega_b = current().omega_measured_b;
    s.delta_theta_b = s.omega_b * s.dt_s;
  }
  // The new entry starts as a copy of the current state and is propagated in place.
  const bool from_base = history_.empty();
  HistoryEntry& entry = history_.push_back_slot();
  entry.sample = s;
  entry.after = from_base ? base_ : history_[history_.size() - 2].after;
  propagatePartial(entry.after, s, s.sim_utime);
  trimHistory();
  processPending();
}

AttitudeEstimate Mekf::estimate() const {
  const FilterState& s = current();
  AttitudeEstimate out;
  out.sim_utime = s.sim_utime;
  if (!s.initialised) return out;
  out.q_ib = s.q_ib.canonical();
  out.gyro_bias_b = s.bias_b;
  out.omega_b = s.omega_measured_b - s.bias_b;  // ω̂ = ω̃ - β̂
  out.covariance = s.covariance;
  out.sigma_att_rad = s.covariance.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
  out.sigma_bias = s.covariance.diagonal().tail<3>().cwiseMax(0.0).cwiseSqrt();
  const bool attitude_ok =
      (out.sigma_att_rad.array() < params_.tracking_sigma_factor * last_sensor_sigma_b_.array())
          .all();
  const bool bias_ok =
      (out.sigma_bias.array() < params_.tracking_bias_fraction * params_.initial_bias_sigma).all();
  out.state = (attitude_ok && bias_ok) ? EstimatorState::kTracking : EstimatorState::kConverging;
  return out;
}

}  // namespace attsim
