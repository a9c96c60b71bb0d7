// Gyro model tests: each checks a property of the noise physics (Allan deviation slopes and
// levels, exactness of the integrated angle, unbiased quantisation, least-squares calibration),
// not a recorded output.
#include "sensors/gyro_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/allan.hpp"
#include "core/random.hpp"

namespace attsim {
namespace {

constexpr double kRate_hz = 100.0;
constexpr double kPeriod_s = 1.0 / kRate_hz;
constexpr std::size_t kTwoHoursAt100Hz = 720000;
constexpr std::uint64_t kSeed = 20240513;

GyroParams noiseFree() {
  GyroParams p;
  p.rate_hz = kRate_hz;
  p.arw = 0.0;
  p.rrw = 0.0;
  p.bias_instability = 0.0;
  p.initial_bias_b.setZero();
  return p;
}

// Rate samples per axis of a gyro at rest (theta_b stays 0).
std::vector<std::vector<double>> zeroRateOutput(const GyroParams& params, std::size_t samples,
                                                std::uint64_t seed) {
  GyroModel gyro(params, seed);
  std::vector<std::vector<double>> rate(3, std::vector<double>(samples));
  for (std::size_t k = 0; k < samples; ++k) {
    const GyroSample s = gyro.sample(Vec3::Zero());
    for (int i = 0; i < 3; ++i) rate[i][k] = s.omega_b[i];
  }
  return rate;
}

double logSlope(double tau1, double sigma1, double tau2, double sigma2) {
  return std::log(sigma2 / sigma1) / std::log(tau2 / tau1);
}

TEST(GyroModel, DataSheetUnitsConvertToSi) {
  // 1 deg/sqrt(h) = (pi/180) / 60 rad/sqrt(s); 1 deg/h = (pi/180) / 3600 rad/s;
  // 1 deg/h/sqrt(h) = (pi/180) / 3600 / 60 rad/s^1.5.
  constexpr double kRoundoff = 1e-15;
  const double deg = std::acos(-1.0) / 180.0;
  EXPECT_NEAR(arwFromDegPerSqrtHour(1.0), deg / 60.0, kRoundoff);
  EXPECT_NEAR(rateFromDegPerHour(1.0), deg / 3600.0, kRoundoff);
  EXPECT_NEAR(rrwFromDegPerHourPerSqrtHour(1.0), deg / 3600.0 / 60.0, kRoundoff);
  // The textbook initial bias of 0.1 deg/h is the default.
  EXPECT_NEAR(GyroParams{}.initial_bias_b[0], rateFromDegPerHour(0.1), 1e-18);
}

TEST(GyroModel, ValidateRejectsBadParameters) {
  GyroParams p;
  EXPECT_NO_THROW(p.validate());
  p.arw = -1.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = GyroParams{};
  p.rate_hz = 0.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = GyroParams{};
  p.scale_factor_ppm = Vec3(1e6, 0, 0);  // a 100 % scale error: units mistake
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = GyroParams{};
  p.bias_correlation_time = 0.0;
  EXPECT_THROW(GyroModel(p, 1), std::invalid_argument);
  GyroModel gyro(GyroParams{}, 1);
  EXPECT_THROW(gyro.sample(Vec3::Zero(), 0.0), std::invalid_argument);
}

// A noise-free gyro returns the exact increment of theta_b, so its rate is the true mean rate
// over the interval even when the truth rate varies inside it (here faster than the sampling).
TEST(GyroModel, NoiseFreeGyroMeasuresTrueMeanRateWhateverTheTruthRate) {
  GyroParams params = noiseFree();
  params.max_rate_rad_s = 1e3;  // the truth below reaches 42 rad/s
  GyroModel gyro(params, kSeed);
  auto theta = [](double t) {
    return Vec3(0.3 * std::sin(73.0 * t), 0.01 * t * t, -0.2 * std::cos(211.0 * t) + 0.2);
  };
  constexpr double kRoundoff = 1e-15;  // [rad] a subtraction of angles of order 1
  Vec3 theta_previous = theta(0.0);
  for (int k = 1; k <= 1000; ++k) {
    const Vec3 theta_now = theta(k * kPeriod_s);
    const Vec3 expected = theta_now - theta_previous;
    theta_previous = theta_now;
    const GyroSample s = gyro.sample(theta_now);
    ASSERT_TRUE(s.valid);
    EXPECT_EQ(s.status, 0);
    EXPECT_LT((s.delta_theta_b - expected).cwiseAbs().maxCoeff(), kRoundoff);
    EXPECT_LT((s.omega_b - expected / kPeriod_s).cwiseAbs().maxCoeff(), kRoundoff / kPeriod_s);
    EXPECT_DOUBLE_EQ(s.interval_s, kPeriod_s);
  }
}

// IEEE 952: sigma(tau) = sigma_v / sqrt(tau) where ARW dominates. With the spacecraft-grade
// defaults RRW adds sigma_u^2 tau / 3 ~ 3e-20 to a variance of 1e-13 at tau = 1 s: negligible.
// 2 h at 100 Hz leaves 7200 clusters at 1 s (~1 % standard error), so 10 % is the brief's bound.
TEST(GyroModel, AllanDeviationMatchesArwAtOneSecond) {
  const GyroParams params;  // spacecraft-grade defaults
  const auto rate = zeroRateOutput(params, kTwoHoursAt100Hz, kSeed);
  constexpr double kArwTolerance = 0.10;
  constexpr double kSlopeTolerance = 0.05;  // sigma(0.1) and sigma(10) each known to ~2 %
  for (int axis = 0; axis < 3; ++axis) {
    const double sigma_1s = overlappingAllanDeviation(rate[axis], kPeriod_s, 100);
    EXPECT_NEAR(sigma_1s * std::sqrt(1.0) / params.arw, 1.0, kArwTolerance) << "axis " << axis;
    const double sigma_01s = overlappingAllanDeviation(rate[axis], kPeriod_s, 10);
    const double sigma_10s = overlappingAllanDeviation(rate[axis], kPeriod_s, 1000);
    EXPECT_NEAR(logSlope(0.1, sigma_01s, 10.0, sigma_10s), -0.5, kSlopeTolerance);
  }
}

// RRW: sigma(tau) = sigma_u sqrt(tau / 3), slope +1/2. With the spacecraft-grade sigma_u the
// ARW/RRW crossover is at tau_c = sqrt(3) sigma_v / sigma_u ~ 1700 s, where a 2 h record holds
// only ~4 clusters and the reading scatters by +-50 %. So this test raises sigma_u to 3e-7
// (tau_c ~ 1.8 s) and reads it at tau = 30 s, where ARW is (tau_c / tau)^2 = 0.4 % of the
// variance. Over 20 seeds (60 axes) sigma(30) sqrt(3/30) / sigma_u had mean 0.998 and standard
// deviation 0.044, so the brief's 20 % bound is 4.5 standard deviations.
TEST(GyroModel, AllanDeviationShowsRateRandomWalk) {
  GyroParams params;
  params.rrw = 3e-7;
  const auto rate = zeroRateOutput(params, kTwoHoursAt100Hz, kSeed + 1);
  constexpr double kRrwTolerance = 0.20;
  constexpr double kTau_s = 30.0, kShortTau_s = 3.0;
  // Slope from 3 s to 30 s: near the crossover ARW still lifts sigma(3 s), so compare with the
  // slope of the full curve sigma^2 = sigma_v^2 / tau + sigma_u^2 tau / 3 (0.433 here, tending to
  // +1/2 as tau grows). Over 30 axes the measured slope scattered by 0.016; 0.06 is ~4 of those.
  constexpr double kSlopeTolerance = 0.06;
  auto model_sigma = [&](double tau) {
    return std::sqrt(params.arw * params.arw / tau + params.rrw * params.rrw * tau / 3.0);
  };
  const double model_slope =
      logSlope(kShortTau_s, model_sigma(kShortTau_s), kTau_s, model_sigma(kTau_s));
  for (int axis = 0; axis < 3; ++axis) {
    const double sigma = overlappingAllanDeviation(rate[axis], kPeriod_s, 3000);
    EXPECT_NEAR(sigma * std::sqrt(3.0 / kTau_s) / params.rrw, 1.0, kRrwTolerance)
        << "axis " << axis;
    const double sigma_short = overlappingAllanDeviation(rate[axis], kPeriod_s, 300);
    EXPECT_NEAR(logSlope(kShortTau_s, sigma_short, kTau_s, sigma), model_slope, kSlopeTolerance)
        << "axis " << axis;
  }
  EXPECT_GT(model_slope, 0.4);  // already in the rising (RRW) branch
}

// Quantisation alone: the angle error is the carried remainder r_k, uniform over one quantum q
// when the truth moves by many quanta per sample, so the rate error (r_{k-1} - r_k) / dt has
// sigma(tau) = sqrt(3) Q / tau with IEEE 952's Q = q / sqrt(12), i.e. q / (2 tau), slope -1.
// The truth must move for quantisation to show: at rest a noise-free quantiser outputs zeros.
TEST(GyroModel, AllanDeviationShowsQuantisationSlopeMinusOne) {
  GyroParams params = noiseFree();
  params.quantization_rad = 1e-4;
  params.max_rate_rad_s = 10.0;  // far above the 0.2 rad/s truth: no clipping
  GyroModel gyro(params, kSeed);
  Random truth_random(kSeed, "quantisation-truth");
  constexpr std::size_t kSamples = 200000;
  std::vector<double> rate_error(kSamples);
  Vec3 theta = Vec3::Zero();
  for (std::size_t k = 0; k < kSamples; ++k) {
    // Increments with a sigma of 20 quanta make the remainder uniform to well below 1 %.
    const Vec3 increment(0.2 * truth_random.normal() * kPeriod_s, 0.0, 0.0);
    theta += increment;
    const GyroSample s = gyro.sample(theta);
    rate_error[k] = s.omega_b[0] - increment[0] / kPeriod_s;
  }
  // The estimator averages ~N second differences of independent remainders: < 1 % error.
  constexpr double kQuantisationTolerance = 0.03;
  const double q = params.quantization_rad;
  const double quantisation_coefficient = q / std::sqrt(12.0);  // IEEE 952 Q [rad]
  for (std::size_t m : {1u, 10u, 100u, 1000u}) {
    const double tau = static_cast<double>(m) * kPeriod_s;
    const double expected = std::sqrt(3.0) * quantisation_coefficient / tau;
    EXPECT_NEAR(overlappingAllanDeviation(rate_error, kPeriod_s, m) / expected, 1.0,
                kQuantisationTolerance)
        << "m = " << m;
  }
  const double slope = logSlope(0.1, overlappingAllanDeviation(rate_error, kPeriod_s, 10), 10.0,
                                overlappingAllanDeviation(rate_error, kPeriod_s, 1000));
  EXPECT_NEAR(slope, -1.0, 0.02);
}

// Carrying the remainder makes the summed output differ from the summed truth by less than half
// a quantum, however many samples. Rounding each increment alone would be biased: here 1.23
// quanta per sample would read as 1, a rate error of -19 %.
TEST(GyroModel, QuantisationHasNoBias) {
  GyroParams params = noiseFree();
  params.quantization_rad = 1e-4;
  GyroModel gyro(params, kSeed);
  const Vec3 omega_true_b(0.0123, -0.00777, 0.0);
  constexpr int kSamples = 100000;
  Vec3 theta = Vec3::Zero(), output_sum = Vec3::Zero();
  for (int k = 0; k < kSamples; ++k) {
    theta = omega_true_b * ((k + 1) * kPeriod_s);
    const GyroSample s = gyro.sample(theta);
    output_sum += s.delta_theta_b;
    for (int i = 0; i < 3; ++i) {
      const double quanta = s.delta_theta_b[i] / params.quantization_rad;
      ASSERT_NEAR(quanta, std::round(quanta), 1e-9) << "output is a multiple of the quantum";
    }
  }
  constexpr double kSumRoundoff = 1e-12;  // [rad] summing 1e5 angles of order 1e-4
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(std::abs(output_sum[i] - theta[i]), 0.5 * params.quantization_rad + kSumRoundoff);
  }

  // With noise too, the mean increment error tends to zero within its standard error.
  GyroParams noisy = params;
  noisy.arw = 1e-4;
  GyroModel noisy_gyro(noisy, kSeed + 7);
  double error_sum = 0.0;
  Vec3 previous = Vec3::Zero();
  for (int k = 0; k < kSamples; ++k) {
    const Vec3 now = omega_true_b * ((k + 1) * kPeriod_s);
    error_sum += noisy_gyro.sample(now).delta_theta_b[0] - (now - previous)[0];
    previous = now;
  }
  // The errors telescope: sum = ARW noise sum (sigma_v sqrt(N dt)) minus the last remainder.
  const double standard_error = noisy.arw * std::sqrt(kSamples * kPeriod_s) / kSamples;
  constexpr double kStandardErrors = 4.0;
  EXPECT_LT(std::abs(error_sum / kSamples),
            kStandardErrors * standard_error + 0.5 * params.quantization_rad / kSamples);
}

TEST(GyroModel, SaturationIsFlaggedAndClipsAtMaxRate) {
  GyroParams params = noiseFree();
  params.max_rate_rad_s = 0.5;
  GyroModel gyro(params, kSeed);
  Vec3 theta = Vec3::Zero();
  theta += Vec3(0.1, 0.4, -0.2) * kPeriod_s;
  GyroSample below = gyro.sample(theta);
  EXPECT_TRUE(below.valid);
  EXPECT_EQ(below.status & GyroStatus::kSaturated, 0);

  theta += Vec3(0.1, -0.9, 0.3) * kPeriod_s;
  GyroSample above = gyro.sample(theta);
  EXPECT_TRUE(above.valid);
  EXPECT_NE(above.status & GyroStatus::kSaturated, 0);
  constexpr double kRoundoff = 1e-12;
  EXPECT_NEAR(above.omega_b[1], -params.max_rate_rad_s, kRoundoff);
  EXPECT_NEAR(above.omega_b[0], 0.1, kRoundoff);  // other axes untouched
  EXPECT_NEAR(above.omega_b[2], 0.3, kRoundoff);
}

// Least squares over a rate table: the summed increments of each segment obey
// sum(dtheta_meas) = A sum(dtheta_true) + bias * T, A = I + S + M. Solve for A and the bias from
// 10 table positions and compare with the configured errors.
TEST(GyroModel, ScaleFactorAndMisalignmentRecoveredByLeastSquares) {
  GyroParams params;  // spacecraft-grade noise and bias, plus the errors to recover
  params.scale_factor_ppm = Vec3(1500.0, -800.0, 400.0);
  params.misalignment_rad = Vec3(2e-4, -5e-4, 1e-3);
  params.misalignment_matrix(0, 1) = 3e-4;  // non-orthogonality on top of the rotation
  params.misalignment_matrix(2, 0) = -2e-4;
  params.quantization_rad = 1e-6;
  GyroModel gyro(params, kSeed);

  const double table_rate = rateFromDegPerSecond(10.0);
  const std::vector<Vec3> directions = {Vec3::UnitX(),
                                        -Vec3::UnitX(),
                                        Vec3::UnitY(),
                                        -Vec3::UnitY(),
                                        Vec3::UnitZ(),
                                        -Vec3::UnitZ(),
                                        Vec3(1, 1, 0).normalized(),
                                        Vec3(0, 1, -1).normalized(),
                                        Vec3(-1, 0, 1).normalized(),
                                        Vec3(1, 1, 1).normalized()};
  constexpr int kSamplesPerPosition = 3000;  // 30 s per table position
  const int rows = static_cast<int>(directions.size());
  Eigen::MatrixXd design(rows, 4), measured(rows, 3);
  Vec3 theta = Vec3::Zero();
  for (int r = 0; r < rows; ++r) {
    Vec3 true_sum = Vec3::Zero(), measured_sum = Vec3::Zero();
    for (int k = 0; k < kSamplesPerPosition; ++k) {
      const Vec3 increment = table_rate * directions[r] * kPeriod_s;
      theta += increment;
      true_sum += increment;
      measured_sum += gyro.sample(theta).delta_theta_b;
    }
    design.row(r) << true_sum.transpose(), kSamplesPerPosition * kPeriod_s;
    measured.row(r) = measured_sum.transpose();
  }
  // measured = design * X, X = [A^T; bias^T]
  const Eigen::MatrixXd solution = design.colPivHouseholderQr().solve(measured);
  const Mat3 sensor_matrix_estimate = solution.topRows(3).transpose();
  const Mat3 expected = params.sensorMatrix();
  constexpr double kRelativeTolerance = 0.01;  // the brief's 1 % of each configured term
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double configured = expected(i, j) - (i == j ? 1.0 : 0.0);
      const double estimated = sensor_matrix_estimate(i, j) - (i == j ? 1.0 : 0.0);
      ASSERT_NE(configured, 0.0);
      EXPECT_NEAR(estimated, configured, kRelativeTolerance * std::abs(configured))
          << "element (" << i << ", " << j << ")";
    }
  }
}

// The first-order Gauss-Markov bias: stationary sigma, autocorrelation e^{-lag/tau}, and the
// integral over one interval with the exact variance 2 sigma^2 tau^2 (x - 1 + e^{-x}), x = dt/tau.
// At x = 0.1 that is 3.3 % below the rectangle rule's sigma^2 dt^2, which the test resolves.
TEST(GyroModel, GaussMarkovBiasHasConfiguredSigmaCorrelationAndExactIntegral) {
  GyroParams params = noiseFree();
  params.rate_hz = 10.0;
  params.bias_instability = 1e-5;
  params.bias_correlation_time = 1.0;
  GyroModel gyro(params, kSeed);
  const double dt = params.samplePeriod();
  constexpr int kSamples = 2000000;  // 2e5 s = 2e5 correlation times
  constexpr int kLag = 10;           // one correlation time
  std::vector<double> bias(kSamples);
  double bias_sq = 0.0, angle_sq = 0.0;
  for (int k = 0; k < kSamples; ++k) {
    const GyroSample s = gyro.sample(Vec3::Zero());
    bias[k] = gyro.state().markov_bias_b[0];
    bias_sq += bias[k] * bias[k];
    angle_sq += s.delta_theta_b[0] * s.delta_theta_b[0];
  }
  double lagged = 0.0;
  for (int k = 0; k + kLag < kSamples; ++k) lagged += bias[k] * bias[k + kLag];
  const double variance = bias_sq / kSamples;
  const double sigma2 = params.bias_instability * params.bias_instability;
  // ~1e5 independent stretches of 2 tau: relative standard error of a variance ~ 0.5 %.
  constexpr double kVarianceTolerance = 0.03;
  EXPECT_NEAR(variance / sigma2, 1.0, kVarianceTolerance);
  constexpr double kCorrelationTolerance = 0.02;
  EXPECT_NEAR(lagged / (kSamples - kLag) / variance, std::exp(-1.0), kCorrelationTolerance);
  const double x = dt / params.bias_correlation_time;
  const double exact_angle_variance = 2.0 * sigma2 * (x - 1.0 + std::exp(-x));  // tau = 1 s
  // Half the 3.3 % rectangle-rule error; the estimate's standard error is ~0.3 %.
  constexpr double kAngleVarianceTolerance = 0.015;
  EXPECT_NEAR(angle_sq / kSamples / exact_angle_variance, 1.0, kAngleVarianceTolerance);
}

TEST(GyroModel, NonFiniteTruthGivesInvalidSamplesThenResynchronises) {
  GyroModel gyro(noiseFree(), kSeed);
  const Vec3 omega(0.01, 0.02, 0.03);
  EXPECT_TRUE(gyro.sample(omega * kPeriod_s).valid);
  const GyroSample bad = gyro.sample(Vec3(NAN, 0, 0));
  EXPECT_FALSE(bad.valid);
  EXPECT_EQ(bad.status, GyroStatus::kTruthInvalid);
  const GyroSample resync = gyro.sample(omega * 3 * kPeriod_s);  // re-establishes the reference
  EXPECT_FALSE(resync.valid);
  const GyroSample good = gyro.sample(omega * 4 * kPeriod_s);
  ASSERT_TRUE(good.valid);
  EXPECT_LT((good.omega_b - omega).norm(), 1e-12);
}

TEST(GyroModel, SameSeedSameOutputDifferentSeedsDiffer) {
  const GyroParams params;
  GyroModel a(params, 42), b(params, 42), c(params, 43);
  bool any_difference = false;
  for (int k = 1; k <= 1000; ++k) {
    const Vec3 theta = Vec3(0.01, -0.02, 0.005) * (k * kPeriod_s);
    const GyroSample sa = a.sample(theta), sb = b.sample(theta), sc = c.sample(theta);
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(sa.delta_theta_b[i], sb.delta_theta_b[i]);  // bit-identical
      any_difference = any_difference || sa.delta_theta_b[i] != sc.delta_theta_b[i];
    }
  }
  EXPECT_TRUE(any_difference);
}

}  // namespace
}  // namespace attsim
