// Closed-loop physics of the whole simulation on the in-process runner (tools/in_process/): the
// same models and message adapters as the processes, no LCM, so it is fast. Issue 5 item 5.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "controller/controller_config.hpp"
#include "controller/guidance.hpp"
#include "controller/wheel_allocation.hpp"
#include "core/scenario.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim {
namespace {

constexpr double kArcsec = M_PI / 180.0 / 3600.0;
constexpr double kDeg = M_PI / 180.0;

// Hold under gravity gradient plus a constant disturbance; integral action removes the steady
// error (gains.integral 0.1 rad/s, ratio 0.2 < 2ζ). Orbit phase 270°: the spacecraft starts over
// the southern polar region where the boresight (inertial +z) looks at the zenith, and stays more
// than 50° clear of the Earth's limb cone for the 600 s (at phase 0 it enters the cone after 31 s
// and the run would be a gyro-only coast).
std::vector<std::string> holdSets(int seed) {
  return {"run.duration=600",
          "run.seed=" + std::to_string(seed),
          "spacecraft.initial.omega_b=[0, 0, 0]",
          "orbit.phase_deg=270",
          "disturbances.gravity_gradient=true",
          "disturbances.constant_torque_b=[2e-5, -1e-5, 1.5e-5]",
          "controller.gains.integral=0.1",
          "controller.schedule=[{at: 0, verb: hold, q_ib: [0, 0, 0, 1]}]"};
}

// Two-sided 95 % bounds on the mean of N NEES values of an n-state error, i.e. χ²(nN)/N, by the
// Wilson–Hilferty approximation (within 0.01 of the exact REFERENCES.md values for n 6, N 50).
void chiSquareMeanBounds(int n, int runs, double* low, double* high) {
  const double k = n * runs;
  const double z = 1.959963984540054;  // standard normal 97.5 % quantile
  const double c = 2.0 / (9.0 * k);
  *low = k * std::pow(1.0 - c - z * std::sqrt(c), 3) / runs;
  *high = k * std::pow(1.0 - c + z * std::sqrt(c), 3) / runs;
}

// Star-tracker σ per body axis for the default mounting (boresight = body z).
Vec3 starTrackerSigmaBody(const Scenario& s) {
  const double cross = s.getDouble("sensors.star_tracker.sigma_cross_arcsec") * kArcsec;
  const double roll = s.getDouble("sensors.star_tracker.sigma_roll_arcsec") * kArcsec;
  return Vec3(cross, cross, roll);
}

void expectNeesConsistent(int runs) {
  // NEES of the 6 error states, averaged over the instants after a 50 s convergence allowance
  // and over `runs` seeds, inside the χ² bounds for N = runs (the time average has a smaller
  // spread than one instant, so the bounds are conservative).
  constexpr double kConvergenceAllowanceS = 50.0;
  double total = 0.0;
  double within_total = 0.0;
  double worst_within = 1.0;
  for (int seed = 1; seed <= runs; ++seed) {
    InProcessOptions options;
    options.keep_records = false;
    options.window_start_s = kConvergenceAllowanceS;
    const InProcessResult r = runInProcess(Scenario::load("", holdSets(seed)), options);
    ASSERT_GT(r.summary.nees_samples, 0);
    EXPECT_EQ(r.star_tracker_invalid, 0) << "seed " << seed << ": tracker blinded";
    total += r.summary.mean_nees;
    within_total += r.summary.fraction_within_3sigma;
    worst_within = std::min(worst_within, r.summary.fraction_within_3sigma);
  }
  double low = 0.0, high = 0.0;
  chiSquareMeanBounds(6, runs, &low, &high);
  const double mean = total / runs;
  ::testing::Test::RecordProperty("mean_nees", std::to_string(mean));
  const double within = within_total / runs;
  std::printf(
      "mean NEES over %d runs of 600 s hold: %.3f (95 %% bounds [%.2f, %.2f]); %.4f of "
      "axis samples within 3 sigma (worst single run %.4f)\n",
      runs, mean, low, high, within, worst_within);
  EXPECT_GT(mean, low);
  EXPECT_LT(mean, high);
  // Issue 5: each axis inside ±3σ at least 99 % of the time, over all runs (one run's error is
  // correlated over tens of seconds, so a single run can spend a few % outside: seen 97 %).
  EXPECT_GE(within, 0.99);
}

TEST(ClosedLoopInProcess, EstimatorNeesOverTenHoldRunsWithinChiSquareBounds) {
  expectNeesConsistent(10);
}

// The 50-run version of the issue (about 90 s): label "long" (ctest -L long).
TEST(ClosedLoopInProcessLong, EstimatorNeesOverFiftyHoldRunsWithinChiSquareBounds) {
  expectNeesConsistent(50);
}

TEST(ClosedLoopInProcess, HoldPointingRmsOverLast200sBelowStarTrackerSigmaPerAxis) {
  const Scenario s = Scenario::load("", holdSets(1));
  InProcessOptions options;
  options.window_start_s = 400.0;
  const InProcessResult r = runInProcess(s, options);
  const Vec3 sigma = starTrackerSigmaBody(s);
  const Vec3 rms = r.summary.pointing_rms_b;
  std::printf(
      "hold pointing RMS over the last 200 s: [%.2f, %.2f, %.2f] arcsec (sigma [%.0f, "
      "%.0f, %.0f]); estimation RMS [%.2f, %.2f, %.2f] arcsec; %.2f s wall for 600 s\n",
      rms[0] / kArcsec, rms[1] / kArcsec, rms[2] / kArcsec, sigma[0] / kArcsec, sigma[1] / kArcsec,
      sigma[2] / kArcsec, r.summary.estimation_rms_b[0] / kArcsec,
      r.summary.estimation_rms_b[1] / kArcsec, r.summary.estimation_rms_b[2] / kArcsec,
      r.wall_seconds);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rms[i], sigma[i]) << "axis " << i;
    // Issue 5: steady-state estimation error below the single-measurement σ on each axis.
    EXPECT_LT(r.summary.estimation_rms_b[i], sigma[i]) << "axis " << i;
  }
  EXPECT_EQ(r.messages_rejected, 0);
  EXPECT_EQ(r.star_tracker_invalid, 0)
      << "the star tracker was blinded: the test geometry is wrong";
}

TEST(ClosedLoopInProcess, SlewOf90DegreesAboutNonPrincipalAxisNearMinimumTimeAndSettles) {
  const Vec3 axis = Vec3(1.0, 1.0, 1.0).normalized();
  const Quaternion target = Quaternion::fromAxisAngle(axis, 90.0 * kDeg);
  const double slew_start_s = 20.0;
  char target_text[160];
  std::snprintf(target_text, sizeof target_text, "[%.17g, %.17g, %.17g, %.17g]", target.x(),
                target.y(), target.z(), target.w());
  const Scenario s = Scenario::load(
      "", {"run.duration=140", "spacecraft.initial.omega_b=[0, 0, 0]",
           "controller.schedule=[{at: 0, verb: hold, q_ib: [0, 0, 0, 1]}, {at: 20, verb: slew, "
           "q_ib: " +
               std::string(target_text) + "}]"});
  const InProcessResult r = runInProcess(s, {});

  // Bang-coast-bang minimum time for the rate limit and the full torque available along ê
  // (REFERENCES.md): the tighter of the control law's per-axis limit and the wheels.
  const ControllerConfig config = controllerConfigFromScenario(s);
  const WheelAllocator wheels(config.allocation);
  const double u_max =
      std::min(config.control_law.max_torque_b.minCoeff() / axis.cwiseAbs().maxCoeff(),
               wheels.maxTorqueAlong(axis));
  const double alpha = u_max / axis.dot(config.guidance.inertia_b * axis);
  const double t_min =
      RestToRestProfile::bangCoastBangTime(90.0 * kDeg, config.guidance.max_slew_rate, alpha);

  double profile_end_s = -1.0;
  double max_tracking_error = 0.0;
  for (const StepRecord& rec : r.records) {
    if (rec.t_s <= slew_start_s) continue;
    if (rec.reference_rate_rad_s > 0.0) profile_end_s = rec.t_s;
    max_tracking_error = std::max(max_tracking_error, rec.pointing_error_b.norm());
  }
  ASSERT_GT(profile_end_s, 0.0);
  // Settling: from the first instant after which the error stays below 0.01°.
  constexpr double kSettledRad = 0.01 * kDeg;
  double settled_at_s = -1.0;
  for (const StepRecord& rec : r.records) {
    if (rec.t_s < profile_end_s) continue;
    if (rec.pointing_error_b.norm() >= kSettledRad)
      settled_at_s = -1.0;
    else if (settled_at_s < 0)
      settled_at_s = rec.t_s;
  }
  const double slew_time = profile_end_s - slew_start_s;
  std::printf(
      "slew 90 deg about [1 1 1]/sqrt3: profile %.2f s (bang-coast-bang minimum %.2f s, "
      "ratio %.3f), max tracking error %.4f deg, settled < 0.01 deg %.2f s after the "
      "profile\n",
      slew_time, t_min, slew_time / t_min, max_tracking_error / kDeg, settled_at_s - profile_end_s);
  EXPECT_LE(slew_time, 1.2 * t_min);
  EXPECT_LT(max_tracking_error, 0.1 * kDeg);
  ASSERT_GE(settled_at_s, 0.0);
  EXPECT_LE(settled_at_s - profile_end_s, 20.0);
  EXPECT_LT(r.summary.max_wheel_speed_fraction, 1.0);
}

TEST(ClosedLoopInProcess,
     DetumbleFromFiveDegreesPerSecondPerAxisReachesThresholdWithinWheelLimits) {
  const Scenario s = Scenario::load(
      "", {"run.duration=300", "spacecraft.initial.omega_b=[0.0872665, 0.0872665, 0.0872665]",
           "controller.schedule=[{at: 0, verb: detumble}]"});
  const InProcessResult r = runInProcess(s, {});
  const double threshold = s.getDouble("controller.detumble.threshold");
  double reached_s = -1.0;
  for (const StepRecord& rec : r.records) {
    if (rec.omega_b.norm() < threshold) {
      reached_s = rec.t_s;
      break;
    }
  }
  std::printf(
      "detumble from 5 deg/s per axis: |omega| < %.4f rad/s at %.1f s, final %.2e rad/s, "
      "max wheel speed %.1f %% of the limit\n",
      threshold, reached_s, r.summary.final_rate_rad_s, 100.0 * r.summary.max_wheel_speed_fraction);
  ASSERT_GE(reached_s, 0.0);
  EXPECT_LT(r.summary.final_rate_rad_s, threshold);
  EXPECT_LT(r.summary.max_wheel_speed_fraction, 1.0);
}

TEST(ClosedLoopInProcess, NadirTrackRmsBelowTwiceTheHoldFigure) {
  // Start on the nadir reference (so the test measures tracking, not acquisition), with the star
  // tracker looking at the zenith (180° about body x) and the Sun away from the orbit plane, so
  // neither the Earth nor the Sun blinds it.
  const Scenario base = Scenario::load("", holdSets(1));  // the hold test's orbit
  const ControllerConfig config = controllerConfigFromScenario(base);
  const Quaternion q0 = nadirAttitude(config.orbit, 0.0).canonical();
  const double n = config.orbit.meanMotion();
  char q_text[160], w_text[120];
  std::snprintf(q_text, sizeof q_text, "spacecraft.initial.q_ib=[%.17g, %.17g, %.17g, %.17g]",
                q0.x(), q0.y(), q0.z(), q0.w());
  std::snprintf(w_text, sizeof w_text, "spacecraft.initial.omega_b=[0, %.17g, 0]", -n);
  std::vector<std::string> sets = holdSets(1);
  sets.pop_back();
  sets.pop_back();  // keep the integral gain; replace the schedule below
  sets.push_back("controller.gains.integral=0.1");
  sets.push_back(q_text);
  sets.push_back(w_text);
  sets.push_back("sensors.star_tracker.q_bs=[1, 0, 0, 0]");
  sets.push_back("sensors.star_tracker.sun_direction_i=[0, -1, 0]");
  sets.push_back("controller.schedule=[{at: 0, verb: track, reference: nadir}]");
  InProcessOptions options;
  options.window_start_s = 400.0;
  const InProcessResult track = runInProcess(Scenario::load("", sets), options);
  const InProcessResult hold = runInProcess(Scenario::load("", holdSets(1)), options);
  const Vec3 t = track.summary.pointing_rms_b / kArcsec;
  const Vec3 h = hold.summary.pointing_rms_b / kArcsec;
  std::printf("nadir track RMS [%.2f, %.2f, %.2f] arcsec vs hold [%.2f, %.2f, %.2f]\n", t[0], t[1],
              t[2], h[0], h[1], h[2]);
  for (int i = 0; i < 3; ++i) EXPECT_LT(t[i], 2.0 * h[i]) << "axis " << i;
  int coasting = 0;
  for (const StepRecord& rec : track.records) coasting += rec.coasting ? 1 : 0;
  EXPECT_EQ(coasting, 0) << "the star tracker was blinded: the test geometry is wrong";
}

}  // namespace
}  // namespace attsim
