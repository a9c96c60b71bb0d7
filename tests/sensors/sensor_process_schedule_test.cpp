// The sampling schedule of the sensor processes (sensors/sensor_messages.hpp) without LCM:
// which message is published for which truth, at which simulation time, with which status.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "core/message_checks.hpp"
#include "core/scenario.hpp"
#include "sensors/sensor_messages.hpp"
#include "sensors/sensor_scenario.hpp"

namespace attsim {
namespace {

constexpr std::uint64_t kSeed = 5;
const RateSchedule kTruth(10'000);  // 100 Hz truth

// A noise-free gyro: the measured increment is then exactly the truth's.
GyroParams idealGyro(double rate_hz) {
  GyroParams p;
  p.rate_hz = rate_hz;
  p.arw = 0.0;
  p.rrw = 0.0;
  p.initial_bias_b = Vec3::Zero();
  return p;
}

Vec3 thetaAt(SimMicros t) {  // constant rate [0.01, -0.02, 0.03] rad/s
  return Vec3(0.01, -0.02, 0.03) * microsToSeconds(t);
}

TEST(GyroSampler, PublishesEveryGyroInstantWithTheExactMeanRateAndAnInvalidFirstSample) {
  GyroSampler sampler(idealGyro(50.0), kSeed, kTruth);  // 50 Hz: every other truth
  std::vector<gyro_t> out;
  for (SimMicros t = 0; t <= 100'000; t += kTruth.period()) {
    for (const gyro_t& g : sampler.onTruth(t, thetaAt(t))) out.push_back(g);
  }
  ASSERT_EQ(out.size(), 6u);  // 0, 20, ..., 100 ms
  EXPECT_FALSE(out[0].valid);
  EXPECT_EQ(out[0].status, 0);
  EXPECT_EQ(out[0].header.sim_utime, 0);
  for (std::size_t k = 1; k < out.size(); ++k) {
    EXPECT_EQ(out[k].header.sim_utime, static_cast<SimMicros>(k) * 20'000);
    EXPECT_TRUE(out[k].valid);
    EXPECT_DOUBLE_EQ(out[k].interval_s, 0.02);
    // Ideal gyro: the mean rate over the interval is the constant true rate (1e-15: rounding).
    EXPECT_NEAR(out[k].omega_b[1], -0.02, 1e-15);
    EXPECT_NEAR(out[k].delta_theta_b[2], 0.03 * 0.02, 1e-15);
    EXPECT_TRUE(firstContractViolation(out[k]).empty()) << firstContractViolation(out[k]);
  }
}

TEST(GyroSampler, RejectedTruthGivesAnInvalidSampleAndTheNextSpansTheGapExactly) {
  GyroSampler sampler(idealGyro(100.0), kSeed, kTruth);
  sampler.onTruth(0, thetaAt(0));
  sampler.onTruth(10'000, thetaAt(10'000));
  const std::vector<gyro_t> bad = sampler.onTruth(20'000, std::nullopt);
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_FALSE(bad[0].valid);
  EXPECT_EQ(bad[0].status, gyro_t::STATUS_TRUTH_INVALID);
  const std::vector<gyro_t> next = sampler.onTruth(30'000, thetaAt(30'000));
  ASSERT_EQ(next.size(), 1u);
  EXPECT_TRUE(next[0].valid);
  EXPECT_DOUBLE_EQ(next[0].interval_s, 0.02);
  EXPECT_NEAR(next[0].delta_theta_b[0], 0.01 * 0.02, 1e-15);
}

TEST(GyroSampler, SkippedAndStaleInstantsArePublishedInvalidOnceAndTimeNeverGoesBack) {
  GyroSampler sampler(idealGyro(100.0), kSeed, kTruth);
  sampler.onTruth(0, thetaAt(0));
  // 10 and 20 ms never arrive.
  const std::vector<gyro_t> jump = sampler.onTruth(30'000, thetaAt(30'000));
  ASSERT_EQ(jump.size(), 3u);
  EXPECT_EQ(jump[0].status, gyro_t::STATUS_TRUTH_STALE);
  EXPECT_EQ(jump[1].header.sim_utime, 20'000);
  EXPECT_TRUE(jump[2].valid);
  EXPECT_DOUBLE_EQ(jump[2].interval_s, 0.03);
  // Stale up to 65 ms: 40, 50, 60.
  const std::vector<gyro_t> stale = sampler.onStale(65'000);
  ASSERT_EQ(stale.size(), 3u);
  for (const gyro_t& g : stale) EXPECT_EQ(g.status, gyro_t::STATUS_TRUTH_STALE);
  // Truth for an instant already published is ignored; the next one spans from 30 ms.
  EXPECT_TRUE(sampler.onTruth(60'000, thetaAt(60'000)).empty());
  const std::vector<gyro_t> back = sampler.onTruth(70'000, thetaAt(70'000));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(back[0].valid);
  EXPECT_DOUBLE_EQ(back[0].interval_s, 0.04);
}

TEST(GyroSampler, StartingMidRunOwesNothingBeforeTheFirstTruth) {
  GyroSampler sampler(idealGyro(100.0), kSeed, kTruth);
  const std::vector<gyro_t> first = sampler.onTruth(500'000, thetaAt(500'000));
  ASSERT_EQ(first.size(), 1u);
  EXPECT_FALSE(first[0].valid);  // only the angle reference
  EXPECT_EQ(first[0].header.sim_utime, 500'000);
}

TEST(GyroSampler, RefusesAGyroPeriodThatIsNotAMultipleOfTheTruthPeriod) {
  EXPECT_THROW(GyroSampler(idealGyro(40.0), kSeed, RateSchedule(15'000)), std::invalid_argument);
  EXPECT_THROW(GyroSampler(idealGyro(200.0), kSeed, kTruth), std::invalid_argument);
}

attitude_truth_t truthMessage(SimMicros t) {
  attitude_truth_t m{};
  m.header.sim_utime = t;
  m.q_ib[3] = 1.0;
  return m;
}

TEST(StarTrackerSampler, PublishesAtTheFirstTruthInstantAfterExposurePlusLatency) {
  StarTrackerParams p;
  p.rate_hz = 10.0;
  p.latency_s = 0.025;  // between truth instants: published 30 ms after exposure
  StarTrackerSampler sampler(p, kSeed, kTruth, Vec3::UnitX());
  std::vector<star_tracker_t> out;
  for (SimMicros t = 0; t <= 300'000; t += kTruth.period()) {
    const attitude_truth_t m = truthMessage(t);
    for (const star_tracker_t& s : sampler.onTruth(t, &m)) out.push_back(s);
  }
  ASSERT_EQ(out.size(), 3u);  // exposures 0, 100, 200 ms; 300 ms is published at 330 ms
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].exposure_sim_utime, static_cast<SimMicros>(k) * 100'000);
    EXPECT_EQ(out[k].header.sim_utime, out[k].exposure_sim_utime + 30'000);
    EXPECT_TRUE(out[k].valid);
    EXPECT_TRUE(firstContractViolation(out[k]).empty()) << firstContractViolation(out[k]);
  }
}

TEST(StarTrackerSampler, RejectedSkippedAndStaleTruthGiveInvalidSamplesOnSchedule) {
  StarTrackerParams p;
  p.rate_hz = 50.0;  // every other truth instant
  StarTrackerSampler sampler(p, kSeed, kTruth, Vec3::UnitX());
  const attitude_truth_t m0 = truthMessage(0);
  ASSERT_EQ(sampler.onTruth(0, &m0).size(), 1u);
  const std::vector<star_tracker_t> rejected = sampler.onTruth(20'000, nullptr);
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected[0].status, star_tracker_t::STATUS_TRUTH_INVALID);
  const attitude_truth_t m = truthMessage(80'000);  // 40 and 60 ms skipped
  const std::vector<star_tracker_t> jump = sampler.onTruth(80'000, &m);
  ASSERT_EQ(jump.size(), 3u);
  EXPECT_EQ(jump[0].exposure_sim_utime, 40'000);
  EXPECT_EQ(jump[0].status, star_tracker_t::STATUS_TRUTH_INVALID);
  EXPECT_EQ(jump[1].exposure_sim_utime, 60'000);
  EXPECT_TRUE(jump[2].valid);
  const std::vector<star_tracker_t> stale = sampler.onStale(125'000);
  ASSERT_EQ(stale.size(), 2u);  // 100, 120 ms
  EXPECT_EQ(stale[1].header.sim_utime, 120'000);
  EXPECT_FALSE(stale[1].valid);
}

TEST(TruthChecks, RejectNanUnnormalisedAndOffScheduleTruth) {
  attitude_truth_t m = truthMessage(20'000);
  EXPECT_EQ(truthProblem(m, kTruth), "");
  m.theta_b[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(truthProblem(m, kTruth).find("theta_b"), std::string::npos) << truthProblem(m, kTruth);
  m = truthMessage(20'000);
  m.q_ib[3] = 0.5;
  EXPECT_NE(truthProblem(m, kTruth).find("q_ib"), std::string::npos);
  m = truthMessage(20'001);
  EXPECT_NE(truthProblem(m, kTruth).find("schedule"), std::string::npos);
  m = truthMessage(0);
  m.num_wheels = 2;  // wheel_speed has 0 entries
  EXPECT_FALSE(truthProblem(m, kTruth).empty());
}

// A finite but implausible truth (the fuzzers' ~1e185 rad/s) is rejected naming the field: no
// body turns faster than 1000 rad/s, and theta_b, the running integral of omega_b from t = 0,
// cannot exceed that rate times the elapsed time.
TEST(TruthChecks, RejectImplausibleBodyRateAndRunningAngle) {
  attitude_truth_t m = truthMessage(2'000'000);  // t = 2 s
  m.omega_b[0] = 999.0;
  m.theta_b[0] = 1999.0;
  ASSERT_EQ(truthProblem(m, kTruth), "");
  m.omega_b[2] = -2.7e185;
  EXPECT_EQ(truthProblem(m, kTruth).rfind("omega_b[2]", 0), 0u) << truthProblem(m, kTruth);
  m.omega_b[2] = 0.0;
  m.theta_b[1] = 2001.0;
  EXPECT_EQ(truthProblem(m, kTruth).rfind("theta_b[1]", 0), 0u) << truthProblem(m, kTruth);
}

TEST(SensorMessages, SamplesRoundTripThroughTheirMessages) {
  GyroSample g;
  g.omega_b = Vec3(1e-3, -2e-3, 3e-3);
  g.delta_theta_b = g.omega_b * 0.01;
  g.interval_s = 0.01;
  g.valid = true;
  g.status = GyroStatus::kSaturated;
  const GyroSample g2 = gyroSampleFromMessage(gyroSampleToMessage(g, 40'000));
  EXPECT_EQ(g2.omega_b, g.omega_b);
  EXPECT_EQ(g2.delta_theta_b, g.delta_theta_b);
  EXPECT_EQ(g2.status, g.status);
  EXPECT_TRUE(g2.valid);

  StarTrackerSample s;
  s.exposure_sim_utime = 200'000;
  s.q_ib = Quaternion::fromAxisAngle(Vec3(1, 2, 3).normalized(), 2.5);
  s.q_bs = Quaternion(1, 0, 0, 0);
  s.sigma_cross_rad = 1e-5;
  s.sigma_roll_rad = 1e-4;
  s.valid = true;
  const star_tracker_t msg = starTrackerSampleToMessage(s, 210'000);
  EXPECT_GE(msg.q_ib[3], 0.0);  // published with q4 >= 0 (DESIGN.md §2)
  const StarTrackerSample s2 = starTrackerSampleFromMessage(msg);
  EXPECT_EQ(s2.exposure_sim_utime, 200'000);
  EXPECT_EQ(s2.available_sim_utime, 210'000);
  EXPECT_LT(attitudeErrorVector(s.q_ib, s2.q_ib).norm(), 1e-15);  // same attitude (q ~ -q)
}

// The default mounting (scenarios/default.yaml): nadir tracking points body +z at nadir, so a
// boresight along body +z would stare at the Earth; the default q_bs (180 deg about x) looks
// along body -z, at zenith, where neither the Earth nor its 20 deg margin can reach.
TEST(DefaultScenario, StarTrackerSeesTheSkyDuringNadirTracking) {
  const Scenario scenario = Scenario::load("");
  const StarTrackerParams params = starTrackerParamsFromScenario(scenario);
  const StarTrackerModel tracker(params, kSeed);
  const double radius_m = 6378137.0 + scenario.getDouble("orbit.altitude");
  for (double phase = 0.0; phase < 6.3; phase += 0.5) {
    const Vec3 position_i = radius_m * Vec3(std::cos(phase), 0.0, std::sin(phase));
    // Body +z along nadir -r, body x along the orbit track: a rotation with R_ib e_z = -r/|r|.
    const Vec3 z_i = -position_i.normalized();
    const Vec3 x_i = Vec3(-std::sin(phase), 0.0, std::cos(phase));
    Mat3 r_ib;
    r_ib << x_i, z_i.cross(x_i), z_i;
    const Quaternion q_ib = Quaternion::fromRotationMatrix(r_ib);
    ASSERT_LT((q_ib.rotate(Vec3::UnitZ()) - z_i).norm(), 1e-12);
    EXPECT_NEAR(tracker.nadirAngle(q_ib, position_i), M_PI, 1e-9);  // boresight at zenith
    EXPECT_FALSE(tracker.earthExcluded(q_ib, position_i)) << "phase " << phase;
    StarTrackerParams along_plus_z = params;
    along_plus_z.q_bs = Quaternion::identity();
    EXPECT_TRUE(StarTrackerModel(along_plus_z, kSeed).earthExcluded(q_ib, position_i));
  }
}

}  // namespace
}  // namespace attsim
