// MEKF tests: the transition matrix against a numerical Jacobian of the propagation, and filter
// consistency on simulated gyro (Farrenkopf model) and star-tracker (sensor-frame noise) data.
#include "controller/mekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <deque>
#include <memory>
#include <vector>

#include "controller/truth_estimator.hpp"
#include "core/random.hpp"

namespace attsim {
namespace {

constexpr double kArcsec = 4.84813681109536e-6;  // [rad]
constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------- Φ against a numerical Jacobian

// One deterministic propagation step of the true state [q, β] and the estimate [q̂, β̂] with the same
// measured increment; returns the error [δθ; Δβ] after it (δθ through the exact logarithm).
Vec6 propagatedError(const Quaternion& q_hat, const Vec3& bias_hat, const Vec6& error0,
                     const Vec3& delta_theta_meas, double dt) {
  const Quaternion q_true = q_hat * Quaternion::fromRotationVector(error0.head<3>());
  const Vec3 bias_true = bias_hat + error0.tail<3>();
  const Quaternion q_true_next =
      q_true * Quaternion::fromRotationVector(delta_theta_meas - bias_true * dt);
  const Quaternion q_hat_next =
      q_hat * Quaternion::fromRotationVector(delta_theta_meas - bias_hat * dt);
  Vec6 out;
  out.head<3>() = (q_hat_next.conjugate() * q_true_next).toRotationVector();
  out.tail<3>() = bias_true - bias_hat;
  return out;
}

TEST(Mekf, TransitionMatrixMatchesNumericalJacobianOfPropagation) {
  // Central differences: truncation ~ h² × curvature (~1) and rounding ~ 1e-16 / h ≈ 1e-10.
  constexpr double kStep = 1e-6;
  constexpr double kTolerance = 1e-8;
  const double dt = 0.01;
  Random rng(42, "mekf-phi");
  // Small, textbook-sized and very large rotations per sample (the last one rules out any
  // first-order approximation of Φ11 and Φ12, and the sign of [ω̂×]).
  for (double rotation : {1e-5, 1e-3, 0.05, 0.8}) {
    const Quaternion q_hat =
        Quaternion::fromRotationVector(Vec3(rng.normal(), rng.normal(), rng.normal()));
    const Vec3 bias_hat(1e-3 * rng.normal(), 1e-3 * rng.normal(), 1e-3 * rng.normal());
    const Vec3 axis = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    const Vec3 delta_theta_meas = axis * rotation + bias_hat * dt;
    const Mat6 phi = Mekf::transitionMatrix(delta_theta_meas - bias_hat * dt, dt);
    Mat6 numeric;
    for (int c = 0; c < 6; ++c) {
      Vec6 e = Vec6::Zero();
      e[c] = kStep;
      numeric.col(c) = (propagatedError(q_hat, bias_hat, e, delta_theta_meas, dt) -
                        propagatedError(q_hat, bias_hat, -e, delta_theta_meas, dt)) /
                       (2.0 * kStep);
    }
    EXPECT_LT((phi - numeric).cwiseAbs().maxCoeff(), kTolerance) << "rotation " << rotation;
    // Φ11 is R(Δθ̂)ᵀ.
    const Mat3 r =
        Quaternion::fromRotationVector(delta_theta_meas - bias_hat * dt).toRotationMatrix();
    EXPECT_LT((phi.topLeftCorner<3, 3>() - r.transpose()).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(Mekf, MeasurementNoiseIsRotatedFromSensorToBody) {
  const Quaternion q_bs = Quaternion::fromAxisAngle(Vec3(1, 0, 0), kPi / 2);  // sensor z -> body -y
  const Mat3 r_b = Mekf::measurementNoiseBody(q_bs, 1.0, 10.0);
  EXPECT_NEAR(r_b(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(r_b(1, 1), 100.0, 1e-12);  // roll about the boresight, now body y
  EXPECT_NEAR(r_b(2, 2), 1.0, 1e-12);
}

// ---------------------------------------------------------------- simulated sensors

struct SimulationConfig {
  double duration_s = 600.0;
  double gyro_dt_s = 0.01;                   // 100 Hz
  int tracker_every = 20;                    // 5 Hz
  double sigma_v = std::sqrt(10.0) * 1e-7;   // [rad/√s] REFERENCES.md spacecraft-grade gyro
  double sigma_u = std::sqrt(10.0) * 1e-10;  // [rad/s^1.5]
  double initial_bias_sigma = 4.8e-7;        // [rad/s] ~0.1 °/h
  double sigma_cross = 5.0 * kArcsec;
  double sigma_roll = 40.0 * kArcsec;
  Quaternion q_bs = Quaternion::fromAxisAngle(Vec3(1, 1, 0), 0.5);
  double latency_s = 0.0;     // exposure -> arrival
  double rate_mean = 0.01;    // [rad/s] about a fixed body axis
  double rate_swing = 0.005;  // [rad/s] slow sinusoidal change of the rate
  double rate_period_s = 300.0;
  bool apply_at_exposure_time = true;
  int record_every = 100;  // record the errors once per second
};

struct Record {
  double t_s;
  Vec6 error;  // [δθ; Δβ], truth relative to estimate
  Mat6 covariance;
};

struct SimulationResult {
  std::vector<Record> records;
  Record final_record{};  // after every measurement has arrived
  Vec3 sensor_sigma_b;
  MekfCounters counters;
  std::vector<std::pair<double, double>> rejections;  // (time [s], d²) of gated-out measurements
};

MekfParams filterParams(const SimulationConfig& c) {
  MekfParams p;
  p.gyro_arw = c.sigma_v;
  p.gyro_rrw = c.sigma_u;
  p.initial_bias_sigma = c.initial_bias_sigma;
  p.q_bs = c.q_bs;
  p.apply_at_exposure_time = c.apply_at_exposure_time;
  return p;
}

// Truth on a fixed body axis, so q(t+Δt) = q(t) ⊗ exp(∫ω dt) is exact; the gyro is Farrenkopf's
// model (REFERENCES.md); the tracker measures q ⊗ δq(R_bs δθ_s), δθ_s ~ N(0, diag(σc², σc², σr²)).
SimulationResult simulate(const SimulationConfig& c, std::uint64_t seed) {
  Random truth_rng(seed, "truth");
  Random gyro_rng(seed, "gyro");
  Random tracker_rng(seed, "star-tracker");
  Mekf mekf(filterParams(c));
  const Mat3 r_bs = c.q_bs.toRotationMatrix();

  Quaternion q_true = Quaternion::fromRotationVector(
      Vec3(truth_rng.normal(), truth_rng.normal(), truth_rng.normal()));
  const Vec3 axis_b = Vec3(truth_rng.normal(), truth_rng.normal(), truth_rng.normal()).normalized();
  Vec3 bias(truth_rng.normal(0.0, c.initial_bias_sigma),
            truth_rng.normal(0.0, c.initial_bias_sigma),
            truth_rng.normal(0.0, c.initial_bias_sigma));
  const double dt = c.gyro_dt_s;
  const double w_period = 2.0 * kPi / c.rate_period_s;
  const double sigma_gyro_rate =
      std::sqrt(c.sigma_v * c.sigma_v / dt + c.sigma_u * c.sigma_u * dt / 12.0);
  const auto dt_us = static_cast<std::int64_t>(std::llround(dt * 1e6));
  const auto latency_us = static_cast<std::int64_t>(std::llround(c.latency_s * 1e6));
  std::deque<std::pair<std::int64_t, StarTrackerMeasurement>> in_flight;  // arrival time, message

  SimulationResult result;
  result.sensor_sigma_b =
      Mekf::measurementNoiseBody(c.q_bs, c.sigma_cross, c.sigma_roll).diagonal().cwiseSqrt();
  const long steps = std::lround(c.duration_s / dt);
  for (long k = 0; k < steps; ++k) {
    const double t0 = k * dt, t1 = (k + 1) * dt;
    const Vec3 increment_true =
        axis_b * (c.rate_mean * dt +
                  c.rate_swing / w_period * (std::cos(w_period * t0) - std::cos(w_period * t1)));
    q_true = (q_true * Quaternion::fromRotationVector(increment_true)).normalized();
    const Vec3 bias_next = bias + c.sigma_u * std::sqrt(dt) *
                                      Vec3(gyro_rng.normal(), gyro_rng.normal(), gyro_rng.normal());
    const Vec3 rate_noise =
        sigma_gyro_rate * Vec3(gyro_rng.normal(), gyro_rng.normal(), gyro_rng.normal());
    GyroIncrement g;
    g.sim_utime = (k + 1) * dt_us;
    g.dt_s = dt;
    g.delta_theta_b = increment_true + 0.5 * (bias + bias_next) * dt + rate_noise * dt;
    g.omega_b = g.delta_theta_b / dt;
    bias = bias_next;
    mekf.propagate(g);

    if ((k + 1) % c.tracker_every == 0) {
      const Vec3 noise_s(tracker_rng.normal(0.0, c.sigma_cross),
                         tracker_rng.normal(0.0, c.sigma_cross),
                         tracker_rng.normal(0.0, c.sigma_roll));
      StarTrackerMeasurement m;
      m.exposure_sim_utime = g.sim_utime;
      m.q_ib = (q_true * errorQuaternion(r_bs * noise_s)).canonical();
      m.sigma_cross_rad = c.sigma_cross;
      m.sigma_roll_rad = c.sigma_roll;
      in_flight.emplace_back(g.sim_utime + latency_us, m);
    }
    while (!in_flight.empty() && in_flight.front().first <= g.sim_utime) {
      if (mekf.update(in_flight.front().second) == MeasurementOutcome::kRejectedOutlier) {
        result.rejections.emplace_back(t1, mekf.lastMahalanobisSquared());
      }
      in_flight.pop_front();
    }
    const AttitudeEstimate est = mekf.estimate();
    if ((k + 1) % c.record_every == 0 && est.state != EstimatorState::kUninitialised) {
      Record r;
      r.t_s = t1;
      r.error.head<3>() = attitudeErrorVector(est.q_ib, q_true);  // q = q̂ ⊗ δq(δθ)
      r.error.tail<3>() = bias - est.gyro_bias_b;
      r.covariance = est.covariance;
      result.records.push_back(r);
    }
  }
  // Deliver what is still in flight and record the final state once more.
  for (const auto& [arrival, m] : in_flight) mekf.update(m);
  const AttitudeEstimate est = mekf.estimate();
  result.final_record.t_s = c.duration_s;
  result.final_record.error.head<3>() = attitudeErrorVector(est.q_ib, q_true);
  result.final_record.error.tail<3>() = bias - est.gyro_bias_b;
  result.final_record.covariance = est.covariance;
  result.counters = mekf.counters();
  return result;
}

double nees(const Record& r) {
  // Scale to unit diagonal first: P mixes rad² (~1e-10) and (rad/s)² (~1e-15) entries.
  const Vec6 d = r.covariance.diagonal().cwiseSqrt();
  const Mat6 p_scaled =
      d.cwiseInverse().asDiagonal() * r.covariance * d.cwiseInverse().asDiagonal();
  const Vec6 e_scaled = r.error.cwiseQuotient(d);
  return e_scaled.dot(p_scaled.ldlt().solve(e_scaled));
}

TEST(Mekf, ConsistentOnSimulatedDataNeesWithinChiSquareBounds) {
  // REFERENCES.md: 95 % bounds of the N = 50 average of a χ²(6) NEES.
  constexpr int kRuns = 50;
  constexpr double kNeesLow = 5.08, kNeesHigh = 7.00;
  // A consistent filter has each epoch's 50-run average inside the bounds 95 % of the time;
  // epochs are correlated, so allow some shortfall.
  constexpr double kMinFractionOfEpochsInside = 0.90;
  constexpr double kMinFractionInside3Sigma = 0.99;  // 99.73 % for a Gaussian
  const SimulationConfig config;
  std::vector<double> nees_sum;
  std::vector<double> times;
  long inside_3sigma = 0, samples_3sigma = 0;
  Vec3 steady_sq = Vec3::Zero();
  long steady_count = 0;
  Vec3 sensor_sigma_b = Vec3::Zero();
  std::int64_t total_rejections = 0;
  for (int run = 0; run < kRuns; ++run) {
    const SimulationResult res = simulate(config, 1000 + run);
    sensor_sigma_b = res.sensor_sigma_b;
    if (nees_sum.empty()) {
      nees_sum.assign(res.records.size(), 0.0);
      for (const auto& r : res.records) times.push_back(r.t_s);
    }
    ASSERT_EQ(res.records.size(), nees_sum.size());
    total_rejections += res.counters.rejected_outliers;
    for (const auto& [t, d2] : res.rejections) {
      std::printf("run %d: measurement at %.1f s gated out, d² = %.2f\n", run, t, d2);
    }
    for (std::size_t i = 0; i < res.records.size(); ++i) {
      const Record& r = res.records[i];
      nees_sum[i] += nees(r);
      for (int a = 0; a < 3; ++a) {
        samples_3sigma += 1;
        if (std::abs(r.error[a]) <= 3.0 * std::sqrt(r.covariance(a, a))) inside_3sigma += 1;
      }
      if (r.t_s > config.duration_s / 2) {
        steady_sq += r.error.head<3>().cwiseAbs2();
        steady_count += 1;
      }
    }
  }
  double total = 0.0;
  int epochs_inside = 0;
  for (double s : nees_sum) {
    const double avg = s / kRuns;
    total += avg;
    if (avg >= kNeesLow && avg <= kNeesHigh) ++epochs_inside;
  }
  const double mean_nees = total / static_cast<double>(nees_sum.size());
  const double fraction_epochs =
      static_cast<double>(epochs_inside) / static_cast<double>(nees_sum.size());
  const double fraction_3sigma =
      static_cast<double>(inside_3sigma) / static_cast<double>(samples_3sigma);
  const Vec3 steady_rms = (steady_sq / static_cast<double>(steady_count)).cwiseSqrt();
  std::printf(
      "MEKF NEES: mean over epochs of the 50-run average %.3f, epochs inside [5.08, 7.00] "
      "%.1f %%, |δθ_i| <= 3σ %.3f %%\n",
      mean_nees, 100 * fraction_epochs, 100 * fraction_3sigma);
  std::printf(
      "MEKF steady-state RMS error [arcsec] %.3f %.3f %.3f vs single-measurement σ %.3f %.3f "
      "%.3f\n",
      steady_rms[0] / kArcsec, steady_rms[1] / kArcsec, steady_rms[2] / kArcsec,
      sensor_sigma_b[0] / kArcsec, sensor_sigma_b[1] / kArcsec, sensor_sigma_b[2] / kArcsec);
  // 50 runs × 3000 measurements at a gate tail probability of 1e-6: 0.15 expected false rejections
  // (Poisson: P(≥ 3) = 5e-4).
  EXPECT_LE(total_rejections, 2);
  EXPECT_GE(mean_nees, kNeesLow);
  EXPECT_LE(mean_nees, kNeesHigh);
  EXPECT_GE(fraction_epochs, kMinFractionOfEpochsInside);
  EXPECT_GE(fraction_3sigma, kMinFractionInside3Sigma);
  for (int a = 0; a < 3; ++a) EXPECT_LT(steady_rms[a], sensor_sigma_b[a]) << "axis " << a;
}

// Mean body-frame attitude error over the second half of a run.
Vec3 meanSteadyError(const SimulationResult& res, double duration_s) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const auto& r : res.records) {
    if (r.t_s > duration_s / 2) {
      sum += r.error.head<3>();
      ++n;
    }
  }
  return sum / n;
}

TEST(Mekf, LatentMeasurementsAppliedAtExposureTimeLeaveNoBias) {
  SimulationConfig config;
  config.duration_s = 200.0;
  config.latency_s = 0.2;
  config.rate_swing = 0.0;  // constant 0.01 rad/s: the uncompensated lag is ω × latency = 2 mrad
  const double lag_rad = config.rate_mean * config.latency_s;
  // Compensated: the mean error must be far below the lag (a tenth) and below the sensor noise.
  constexpr double kCompensatedFractionOfLag = 0.1;
  const SimulationResult compensated = simulate(config, 7);
  const Vec3 mean_comp = meanSteadyError(compensated, config.duration_s);
  config.apply_at_exposure_time = false;
  const SimulationResult lagging = simulate(config, 7);
  const Vec3 mean_lag = meanSteadyError(lagging, config.duration_s);
  std::printf(
      "latency 0.2 s: mean error with rollback %.3g rad, applied at arrival %.3g rad "
      "(ω × latency = %.3g rad)\n",
      mean_comp.norm(), mean_lag.norm(), lag_rad);
  EXPECT_LT(mean_comp.norm(), kCompensatedFractionOfLag * lag_rad);
  EXPECT_LT(mean_comp.norm(), compensated.sensor_sigma_b.minCoeff());
  // Applied at arrival the estimate lags by the rotation during the latency (within 10 %).
  EXPECT_NEAR(mean_lag.norm(), lag_rad, 0.1 * lag_rad);
}

TEST(Mekf, RollbackGivesTheSameEstimateAsZeroLatency) {
  // The same data, delivered 0.2 s late and rolled back, must reproduce the zero-latency filter
  // once everything has arrived: the re-run repeats the same operations, so only rounding may
  // differ.
  constexpr double kAttitudeTolerance = 1e-12;  // [rad]
  constexpr double kRelativeCovarianceTolerance = 1e-9;
  SimulationConfig config;
  config.duration_s = 60.0;
  const SimulationResult prompt = simulate(config, 11);
  config.latency_s = 0.2;
  const SimulationResult late = simulate(config, 11);
  EXPECT_LT((prompt.final_record.error - late.final_record.error).head<3>().norm(),
            kAttitudeTolerance);
  EXPECT_LT((prompt.final_record.covariance - late.final_record.covariance).norm(),
            kRelativeCovarianceTolerance * prompt.final_record.covariance.norm());
  EXPECT_EQ(prompt.counters.accepted, late.counters.accepted);
}

// A converged filter fed by simulate()'s generators but driven step by step from the test.
class MekfGateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    MekfParams p;
    p.q_bs = q_bs_;
    mekf_ = std::make_unique<Mekf>(p);
  }
  StarTrackerMeasurement measurement(std::int64_t t_us, const Quaternion& q) const {
    StarTrackerMeasurement m;
    m.exposure_sim_utime = t_us;
    m.q_ib = q;
    m.sigma_cross_rad = 5 * kArcsec;
    m.sigma_roll_rad = 40 * kArcsec;
    return m;
  }
  // Noise-free run at constant rate for duration_s, tracker at 5 Hz.
  void run(double duration_s) {
    for (int k = 0; k < std::lround(duration_s * 100); ++k) {
      GyroIncrement g;
      g.sim_utime = now_us_ + 10000;
      g.dt_s = 0.01;
      g.delta_theta_b = omega_b_ * 0.01;
      g.omega_b = omega_b_;
      q_true_ = q_true_ * Quaternion::fromRotationVector(omega_b_ * 0.01);
      now_us_ = g.sim_utime;
      mekf_->propagate(g);
      if (now_us_ % 200000 == 0) mekf_->update(measurement(now_us_, q_true_));
    }
  }
  Quaternion q_bs_ = Quaternion::fromAxisAngle(Vec3(0, 1, 0), 0.3);
  Vec3 omega_b_ = Vec3(0.01, -0.004, 0.002);
  Quaternion q_true_ = Quaternion::fromAxisAngle(Vec3(1, 2, 3), 1.0);
  std::int64_t now_us_ = 0;
  std::unique_ptr<Mekf> mekf_;
};

TEST_F(MekfGateTest, UninitialisedUntilFirstMeasurementThenTracking) {
  EXPECT_EQ(mekf_->estimate().state, EstimatorState::kUninitialised);
  run(0.1);
  EXPECT_EQ(mekf_->estimate().state, EstimatorState::kUninitialised);
  run(0.2);
  EXPECT_EQ(mekf_->counters().initialisations, 1);
  EXPECT_EQ(mekf_->estimate().state, EstimatorState::kConverging);  // bias still unknown
  run(300.0);
  EXPECT_EQ(mekf_->estimate().state, EstimatorState::kTracking);
}

TEST_F(MekfGateTest, RejectsTenDegreeOutlierAndCountsIt) {
  constexpr double kUnaffected = 1e-9;  // [rad] a rejected measurement must not move the estimate
  run(100.0);
  const Quaternion before = mekf_->estimate().q_ib;
  const Quaternion outlier =
      q_true_ * Quaternion::fromAxisAngle(Vec3(1, -1, 0.5), 10.0 * kPi / 180);
  EXPECT_EQ(mekf_->update(measurement(now_us_, outlier)), MeasurementOutcome::kRejectedOutlier);
  EXPECT_EQ(mekf_->counters().rejected_outliers, 1);
  EXPECT_GT(mekf_->lastMahalanobisSquared(), 1e6);
  EXPECT_LT(angleBetween(before, mekf_->estimate().q_ib), kUnaffected);
  run(1.0);  // good measurements reset the run of rejections
  EXPECT_EQ(mekf_->counters().consecutive_rejections, 0);
  EXPECT_LT(mekf_->lastMahalanobisSquared(), 30.66);
}

TEST_F(MekfGateTest, ReinitialisesAfterTooManyConsecutiveRejections) {
  run(50.0);
  const Quaternion moved = q_true_ * Quaternion::fromAxisAngle(Vec3(0, 0, 1), 10.0 * kPi / 180);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(mekf_->update(measurement(now_us_, moved)), MeasurementOutcome::kRejectedOutlier);
  }
  EXPECT_EQ(mekf_->update(measurement(now_us_, moved)), MeasurementOutcome::kReinitialised);
  EXPECT_EQ(mekf_->counters().initialisations, 2);
  EXPECT_LT(angleBetween(mekf_->estimate().q_ib, moved), 1e-12);
  mekf_->requestReinitialisation();
  EXPECT_EQ(mekf_->update(measurement(now_us_, q_true_)), MeasurementOutcome::kInitialised);
  EXPECT_EQ(mekf_->counters().initialisations, 3);
}

TEST_F(MekfGateTest, TooOldAndFutureMeasurementsAreHandled) {
  run(10.0);
  EXPECT_EQ(mekf_->update(measurement(now_us_ - 3000000, q_true_)),
            MeasurementOutcome::kRejectedTooOld);
  const Quaternion q_future = q_true_ * Quaternion::fromRotationVector(omega_b_ * 0.05);
  EXPECT_EQ(mekf_->update(measurement(now_us_ + 50000, q_future)), MeasurementOutcome::kPending);
  const auto accepted = mekf_->counters().accepted;
  run(0.05);  // the gyro reaches the exposure time: the pending measurement is used
  EXPECT_EQ(mekf_->counters().accepted, accepted + 1);
  StarTrackerMeasurement bad = measurement(now_us_, q_true_);
  bad.valid = false;
  EXPECT_EQ(mekf_->update(bad), MeasurementOutcome::kRejectedInvalid);
}

TEST(TruthEstimator, PassesTruthThroughInTheEstimateStruct) {
  TruthEstimator truth;
  const Quaternion q = Quaternion(0.1, 0.2, 0.3, -0.9).normalized();
  truth.setTruth(123, q, Vec3(1, 2, 3));
  EXPECT_EQ(truth.estimate().sim_utime, 123);
  EXPECT_GE(truth.estimate().q_ib.w(), 0.0);
  EXPECT_LT(angleBetween(truth.estimate().q_ib, q), 1e-12);
  EXPECT_EQ(truth.estimate().omega_b, Vec3(1, 2, 3));
  EXPECT_EQ(truth.estimate().state, EstimatorState::kTracking);
}

}  // namespace
}  // namespace attsim
