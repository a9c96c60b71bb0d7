// Star tracker model tests: noise statistics in the sensor frame with a non-trivial mounting,
// dropout statistics, exclusion geometry built by hand, rate limit, latency and determinism.
#include "sensors/star_tracker_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "core/random.hpp"

namespace attsim {
namespace {

constexpr std::uint64_t kSeed = 777;
constexpr double kEarthRadius_m = 6378137.0;
constexpr double kPi = 3.14159265358979323846;

// A mounting that mixes every axis: sensor -> body.
Quaternion skewMounting() {
  return Quaternion::fromAxisAngle(Vec3(1.0, 2.0, 3.0), 1.1);
}

// The attitude q_ib that turns body vector from_b onto inertial direction to_i (shortest arc).
Quaternion pointing(const Vec3& from_b, const Vec3& to_i) {
  const Vec3 a = from_b.normalized(), b = to_i.normalized();
  const Vec3 axis = a.cross(b);
  if (axis.norm() < 1e-12)
    return a.dot(b) > 0 ? Quaternion::identity()
                        : Quaternion::fromAxisAngle(a.unitOrthogonal(), kPi);
  return Quaternion::fromAxisAngle(axis, std::atan2(axis.norm(), a.dot(b)));
}

double degToRad(double deg) {
  return deg * kPi / 180.0;
}

TEST(StarTrackerModel, DefaultsAreFiveAndFortyArcsecAtFiveHertz) {
  const StarTrackerParams p;
  EXPECT_NEAR(p.sigma_cross_rad, radFromArcsec(5.0), 1e-18);
  EXPECT_NEAR(p.sigma_roll_rad, radFromArcsec(40.0), 1e-18);
  EXPECT_DOUBLE_EQ(p.rate_hz, 5.0);
  EXPECT_NO_THROW(p.validate());
}

TEST(StarTrackerModel, ValidateRejectsBadParameters) {
  StarTrackerParams p;
  p.sigma_cross_rad = -1e-6;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = StarTrackerParams{};
  p.dropout_probability = 1.5;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = StarTrackerParams{};
  p.boresight_s = Vec3::UnitX();  // roll is defined about sensor z
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = StarTrackerParams{};
  p.q_bs = Quaternion(0.0, 0.0, 0.0, 2.0);
  EXPECT_THROW(StarTrackerModel(p, 1), std::invalid_argument);
}

// Over 10,000 samples at varied attitudes, the error rotation expressed about the SENSOR axes has
// the configured sigma (std within 5 %, about 7 standard errors of a 10^4-sample std) and zero
// mean (within 3 standard errors), and the normalised squared error follows chi^2(3N).
TEST(StarTrackerModel, ErrorAboutEachSensorAxisHasConfiguredSigmaAndChiSquare) {
  StarTrackerParams params;
  params.q_bs = skewMounting();
  StarTrackerModel tracker(params, kSeed);
  Random attitude_random(kSeed, "attitudes");
  const Mat3 R_bs = params.q_bs.toRotationMatrix();
  const Vec3 sigma_s(params.sigma_cross_rad, params.sigma_cross_rad, params.sigma_roll_rad);
  constexpr int kSamples = 10000;
  Vec3 sum = Vec3::Zero(), sum_sq = Vec3::Zero();
  double chi_square = 0.0;
  for (int k = 0; k < kSamples; ++k) {
    StarTrackerTruth truth;
    truth.q_ib = Quaternion(attitude_random.normal(), attitude_random.normal(),
                            attitude_random.normal(), attitude_random.normal())
                     .normalized();
    const StarTrackerSample s = tracker.measure(truth, k * 200000);
    ASSERT_TRUE(s.valid);
    ASSERT_EQ(s.status, StarTrackerStatus::kOk);
    ASSERT_GE(s.q_ib.scalar(), 0.0);
    ASSERT_NEAR(s.q_ib.norm(), 1.0, 1e-12);
    // q_m = q_ib ⊗ δq(δθ_b): the exact body-frame error rotation, then into sensor axes.
    const Vec3 error_b = (truth.q_ib.conjugate() * s.q_ib).toRotationVector();
    const Vec3 error_s = R_bs.transpose() * error_b;
    sum += error_s;
    sum_sq += error_s.cwiseProduct(error_s);
    chi_square += error_s.cwiseQuotient(sigma_s).squaredNorm();
  }
  constexpr double kSigmaTolerance = 0.05;
  constexpr double kMeanStandardErrors = 3.0;
  for (int i = 0; i < 3; ++i) {
    const double mean = sum[i] / kSamples;
    const double std_dev = std::sqrt(sum_sq[i] / kSamples - mean * mean);
    EXPECT_NEAR(std_dev / sigma_s[i], 1.0, kSigmaTolerance) << "sensor axis " << i;
    EXPECT_LT(std::abs(mean), kMeanStandardErrors * sigma_s[i] / std::sqrt(kSamples))
        << "sensor axis " << i;
  }
  // chi^2(n) has mean n and variance 2n; n = 3N. Four standard deviations.
  const double dof = 3.0 * kSamples;
  constexpr double kChiSquareStandardDeviations = 4.0;
  EXPECT_NEAR(chi_square, dof, kChiSquareStandardDeviations * std::sqrt(2.0 * dof));
}

// The cross-boresight noise stays across the boresight: the boresight direction moves by the
// cross error only, never by roll. A check of the mounting algebra independent of the above.
TEST(StarTrackerModel, RollNoiseDoesNotMoveTheBoresight) {
  StarTrackerParams params;
  params.q_bs = skewMounting();
  params.sigma_cross_rad = 0.0;
  params.sigma_roll_rad = 1e-2;  // large, so any leak would show
  StarTrackerModel tracker(params, kSeed);
  StarTrackerTruth truth;
  truth.q_ib = Quaternion::fromAxisAngle(Vec3(0.3, -1.0, 0.2), 0.7);
  const Vec3 boresight_true_i = tracker.boresight_i(truth.q_ib);
  for (int k = 0; k < 100; ++k) {
    const StarTrackerSample s = tracker.measure(truth, k);
    ASSERT_TRUE(s.valid);
    EXPECT_LT((tracker.boresight_i(s.q_ib) - boresight_true_i).norm(), 1e-14);
    EXPECT_GT(angleBetween(s.q_ib, truth.q_ib), 0.0);
  }
}

// Binomial: with p = 0.2 over 10,000 samples the dropout fraction has standard error 0.004.
TEST(StarTrackerModel, DropoutFractionMatchesProbability) {
  StarTrackerParams params;
  params.dropout_probability = 0.2;
  StarTrackerModel tracker(params, kSeed);
  constexpr int kSamples = 10000;
  int dropouts = 0;
  for (int k = 0; k < kSamples; ++k) {
    const StarTrackerSample s = tracker.measure(StarTrackerTruth{}, k);
    if (s.status == StarTrackerStatus::kDropout) {
      EXPECT_FALSE(s.valid);
      ++dropouts;
    } else {
      EXPECT_TRUE(s.valid);
    }
  }
  const double p = params.dropout_probability;
  const double standard_error = std::sqrt(p * (1.0 - p) / kSamples);
  constexpr double kStandardErrors = 4.0;
  EXPECT_NEAR(static_cast<double>(dropouts) / kSamples, p, kStandardErrors * standard_error);
}

// Boresight along body -y (sensor z turned by +90 deg about x); identity attitude. The Sun in
// the x-y plane at angle a from -y is excluded for a < 30 deg, visible beyond.
TEST(StarTrackerModel, SunInsideExclusionConeInvalidatesSample) {
  StarTrackerParams params;
  params.q_bs = Quaternion::fromAxisAngle(Vec3::UnitX(), kPi / 2.0);
  StarTrackerModel tracker(params, kSeed);
  StarTrackerTruth truth;
  ASSERT_LT((tracker.boresight_i(truth.q_ib) - Vec3(0.0, -1.0, 0.0)).norm(), 1e-15);
  auto sun_at = [](double angle_deg) {
    const double a = degToRad(angle_deg);
    return Vec3(std::sin(a), -std::cos(a), 0.0);
  };
  for (double angle_deg : {0.0, 10.0, 29.9}) {
    truth.sun_direction_i = sun_at(angle_deg);
    const StarTrackerSample s = tracker.measure(truth, 0);
    EXPECT_FALSE(s.valid) << angle_deg;
    EXPECT_EQ(s.status, StarTrackerStatus::kExclusion) << angle_deg;
  }
  for (double angle_deg : {30.1, 90.0, 180.0}) {
    truth.sun_direction_i = sun_at(angle_deg);
    const StarTrackerSample s = tracker.measure(truth, 0);
    EXPECT_TRUE(s.valid) << angle_deg;
    EXPECT_EQ(s.status, StarTrackerStatus::kOk) << angle_deg;
  }
  truth.sun_direction_i.setZero();  // no Sun given: no Sun check
  EXPECT_TRUE(tracker.measure(truth, 0).valid);
  params.sun_exclusion_rad = 0.0;  // a zero cone is off (the scenario's sun_exclusion_deg: 0)
  StarTrackerModel unguarded(params, kSeed);
  truth.sun_direction_i = sun_at(0.0);
  EXPECT_TRUE(unguarded.measure(truth, 0).valid);
}

// 500 km above a spherical Earth the limb is asin(Re / r) = 68.0 deg from nadir; with a 20 deg
// margin the boresight must be more than 88.0 deg from nadir. The boresight is turned to an
// exact angle from nadir by the attitude, with a skew mounting.
TEST(StarTrackerModel, EarthInsideLimbPlusMarginInvalidatesSample) {
  StarTrackerParams params;
  params.q_bs = skewMounting();
  params.earth_exclusion_margin_rad = degToRad(20.0);
  StarTrackerModel tracker(params, kSeed);
  const Vec3 position_i = Vec3(1.0, -2.0, 0.5).normalized() * (kEarthRadius_m + 500e3);
  const Vec3 nadir_i = -position_i.normalized();
  const double cone_rad = std::asin(kEarthRadius_m / position_i.norm()) + degToRad(20.0);
  EXPECT_NEAR(tracker.earthAngularRadius(position_i),
              std::asin(kEarthRadius_m / (kEarthRadius_m + 500e3)), 1e-15);
  const Vec3 boresight_b = params.q_bs.rotate(Vec3::UnitZ());
  const Vec3 side_i = nadir_i.unitOrthogonal();
  for (double offset_deg : {-60.0, -5.0, -0.1, 0.1, 5.0, 60.0}) {
    const double angle = cone_rad + degToRad(offset_deg);
    const Vec3 boresight_i = std::cos(angle) * nadir_i + std::sin(angle) * side_i;
    StarTrackerTruth truth;
    truth.q_ib = pointing(boresight_b, boresight_i);
    truth.position_i = position_i;
    ASSERT_NEAR(tracker.nadirAngle(truth.q_ib, position_i), angle, 1e-12);
    const StarTrackerSample s = tracker.measure(truth, 0);
    if (offset_deg < 0.0) {
      EXPECT_EQ(s.status, StarTrackerStatus::kExclusion) << offset_deg;
      EXPECT_FALSE(s.valid);
    } else {
      EXPECT_EQ(s.status, StarTrackerStatus::kOk) << offset_deg;
      EXPECT_TRUE(s.valid);
    }
  }
  // Disabled (the scenario's earth_exclusion_deg: 0): even nadir pointing gives a solution.
  params.earth_exclusion_enabled = false;
  StarTrackerModel unguarded(params, kSeed);
  StarTrackerTruth nadir_pointing;
  nadir_pointing.q_ib = pointing(boresight_b, nadir_i);
  nadir_pointing.position_i = position_i;
  EXPECT_TRUE(unguarded.measure(nadir_pointing, 0).valid);
}

TEST(StarTrackerModel, RateAboveLimitInvalidatesSample) {
  StarTrackerParams params;
  params.max_rate_rad_s = 0.02;
  StarTrackerModel tracker(params, kSeed);
  StarTrackerTruth truth;
  const Vec3 axis = Vec3(1.0, -1.0, 2.0).normalized();  // the limit is on |omega|, not per axis
  truth.omega_b = axis * 0.0199;
  EXPECT_TRUE(tracker.measure(truth, 0).valid);
  truth.omega_b = axis * 0.0201;
  const StarTrackerSample fast = tracker.measure(truth, 0);
  EXPECT_FALSE(fast.valid);
  EXPECT_EQ(fast.status, StarTrackerStatus::kRateTooHigh);
}

TEST(StarTrackerModel, LatencyIsReportedExactlyAndScheduleDoesNotDrift) {
  StarTrackerParams params;
  params.latency_s = 0.137;
  params.rate_hz = 3.0;  // a period of 333333.3 us: rounding must not accumulate
  StarTrackerModel tracker(params, kSeed);
  EXPECT_EQ(params.exposureSimUtime(0), 0);
  EXPECT_EQ(params.exposureSimUtime(1), 333333);
  EXPECT_EQ(params.exposureSimUtime(3000), 1000000000);
  for (std::int64_t k = 0; k < 100; ++k) {
    const std::int64_t exposure = params.exposureSimUtime(k);
    const StarTrackerSample s = tracker.measure(StarTrackerTruth{}, exposure);
    EXPECT_EQ(s.exposure_sim_utime, exposure);
    EXPECT_EQ(s.available_sim_utime - s.exposure_sim_utime, 137000);
  }
  // Invalid samples carry the same timing.
  StarTrackerTruth bad;
  bad.q_ib = Quaternion(NAN, 0, 0, 1);
  const StarTrackerSample s = tracker.measure(bad, 5000000);
  EXPECT_FALSE(s.valid);
  EXPECT_EQ(s.status, StarTrackerStatus::kTruthInvalid);
  EXPECT_EQ(s.available_sim_utime, 5137000);
}

TEST(StarTrackerModel, SameSeedSameOutputDifferentSeedsDiffer) {
  StarTrackerParams params;
  params.q_bs = skewMounting();
  params.dropout_probability = 0.1;
  StarTrackerModel a(params, 9), b(params, 9), c(params, 10);
  StarTrackerTruth truth;
  truth.q_ib = Quaternion::fromAxisAngle(Vec3(0, 0, 1), 1.0);
  bool any_difference = false;
  for (int k = 0; k < 500; ++k) {
    const StarTrackerSample sa = a.measure(truth, k), sb = b.measure(truth, k),
                            sc = c.measure(truth, k);
    ASSERT_EQ(sa.valid, sb.valid);
    ASSERT_EQ(sa.status, sb.status);
    for (int i = 0; i < 4; ++i) ASSERT_EQ(sa.q_ib.coeffs()[i], sb.q_ib.coeffs()[i]);
    any_difference = any_difference || sa.q_ib.coeffs() != sc.q_ib.coeffs();
  }
  EXPECT_TRUE(any_difference);
}

// Excluded samples still consume their random numbers, so the noise of sample k is the same
// whether or not earlier samples were excluded.
TEST(StarTrackerModel, ExclusionDoesNotShiftTheNoiseOfLaterSamples) {
  StarTrackerParams params;
  StarTrackerModel clear(params, kSeed), blinded(params, kSeed);
  StarTrackerTruth truth, sun_in_view;
  sun_in_view.sun_direction_i = Vec3::UnitZ();  // along the boresight at identity
  for (int k = 0; k < 10; ++k) {
    clear.measure(truth, k);
    EXPECT_FALSE(blinded.measure(sun_in_view, k).valid);
  }
  const StarTrackerSample a = clear.measure(truth, 10), b = blinded.measure(truth, 10);
  EXPECT_EQ(a.q_ib.coeffs(), b.q_ib.coeffs());
}

}  // namespace
}  // namespace attsim
