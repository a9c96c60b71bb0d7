// Tests of the overlapping Allan deviation helper (core/allan.hpp) against processes whose Allan
// variance is known in closed form. Kept with the sensor tests, its only users so far.
#include "core/allan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/random.hpp"

namespace attsim {
namespace {

// White rate noise of variance s^2: AVAR(m) = s^2 / m exactly in expectation. The overlapping
// estimator has about 1.5 N / m equivalent degrees of freedom (Riley, NIST SP 1065 §5.2.4), so
// at N = 4e5 and m <= 100 its relative standard error is <= 1 %; 5 % is four of those.
constexpr double kWhiteNoiseRelativeTolerance = 0.05;

TEST(AllanDeviation, WhiteRateNoiseFallsAsOneOverSqrtTau) {
  constexpr std::size_t kSamples = 400000;
  constexpr double kPeriod_s = 0.01;
  constexpr double kSigma = 2.5;
  Random random(20240601, "allan-white");
  std::vector<double> rate(kSamples);
  for (double& y : rate) y = kSigma * random.normal();
  for (std::size_t m : {1u, 3u, 10u, 30u, 100u}) {
    const double expected = kSigma / std::sqrt(static_cast<double>(m));
    const double measured = overlappingAllanDeviation(rate, kPeriod_s, m);
    EXPECT_NEAR(measured / expected, 1.0, kWhiteNoiseRelativeTolerance) << "m = " << m;
  }
}

// A rate ramp y = R t has AVAR = R^2 tau^2 / 2 with no randomness at all: the second difference
// of the integrated angle of a linear rate is R tau^2 for every cluster.
TEST(AllanDeviation, RateRampGivesRTauOverSqrtTwo) {
  constexpr double kPeriod_s = 0.1;
  constexpr double kRamp = 3e-4;  // [unit/s]
  std::vector<double> rate(5000);
  for (std::size_t k = 0; k < rate.size(); ++k)
    rate[k] = kRamp * kPeriod_s * static_cast<double>(k);
  constexpr double kRoundoff = 1e-9;  // relative; the sums are exact to ~1e-13
  for (std::size_t m : {1u, 7u, 100u, 1000u}) {
    const double tau = static_cast<double>(m) * kPeriod_s;
    EXPECT_NEAR(overlappingAllanDeviation(rate, kPeriod_s, m) / (kRamp * tau / std::sqrt(2.0)), 1.0,
                kRoundoff);
  }
}

TEST(AllanDeviation, AngleAndRateFormsAgree) {
  Random random(5, "allan-forms");
  constexpr double kPeriod_s = 0.02;
  std::vector<double> rate(1000), angle(1001, 0.0);
  for (std::size_t k = 0; k < rate.size(); ++k) {
    rate[k] = random.normal();
    angle[k + 1] = angle[k] + rate[k] * kPeriod_s;
  }
  constexpr double kRoundoff = 1e-12;
  for (std::size_t m : {1u, 10u, 333u}) {
    EXPECT_NEAR(overlappingAllanDeviation(rate, kPeriod_s, m),
                overlappingAllanDeviationFromAngle(angle, kPeriod_s, m), kRoundoff);
  }
}

TEST(AllanDeviation, CurveCoversOneToHalfTheRecordAndRejectsBadInput) {
  std::vector<double> rate(1000, 1.0);
  const auto curve = overlappingAllanDeviationCurve(rate, 0.01, 10);
  ASSERT_FALSE(curve.empty());
  EXPECT_EQ(curve.front().cluster_size, 1u);
  EXPECT_LE(curve.back().cluster_size, 500u);
  for (std::size_t i = 1; i < curve.size(); ++i) {
    EXPECT_GT(curve[i].cluster_size, curve[i - 1].cluster_size);
    EXPECT_NEAR(curve[i].deviation, 0.0, 1e-12);  // a constant rate has no Allan deviation
  }
  EXPECT_THROW(overlappingAllanDeviation(rate, 0.01, 501), std::invalid_argument);
  EXPECT_THROW(overlappingAllanDeviation(rate, 0.0, 1), std::invalid_argument);
  EXPECT_THROW(overlappingAllanDeviation(rate, 0.01, 0), std::invalid_argument);
}

}  // namespace
}  // namespace attsim
