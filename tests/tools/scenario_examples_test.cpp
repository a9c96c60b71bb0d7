// The example scenarios of scenarios/ (issue 7 item 5; scenarios/README.md): every *.yaml there
// resolves, and each example runs (in-process runner, tools/in_process: the same models and
// protocol timing as the processes, no LCM) and shows the physics its header promises.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/quaternion.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "dynamics/circular_orbit.hpp"
#include "dynamics/dynamics_config.hpp"
#include "dynamics/rigid_body_model.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim {
namespace {

namespace fs = std::filesystem;

constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
constexpr double kDegPerRad = 180.0 / M_PI;

std::string scenarioPath(const std::string& name) {
  return std::string(ATTSIM_SCENARIO_DIR) + "/" + name;
}

InProcessResult run(const std::string& name, const std::vector<std::string>& sets = {}) {
  return runInProcess(Scenario::load(scenarioPath(name), sets));
}

// Star-tracker 1σ per body axis with the default mounting (180° about body x: sensor x, y, z on
// body ±x, ±y, ±z): cross, cross, roll.
Vec3 starTrackerSigmaBody(const Scenario& s) {
  constexpr double kRadPerArcsec = 1.0 / kArcsecPerRad;
  const Mat3 R2 = s.getQuaternion("sensors.star_tracker.q_bs").toRotationMatrix().cwiseAbs2();
  const double c = s.getDouble("sensors.star_tracker.sigma_cross_arcsec") * kRadPerArcsec;
  const double r = s.getDouble("sensors.star_tracker.sigma_roll_arcsec") * kRadPerArcsec;
  return (R2 * Vec3(c * c, c * c, r * r)).cwiseSqrt();
}

// Per-axis RMS of the pointing error over records with t in [t0, t1).
Vec3 pointingRms(const InProcessResult& r, double t0, double t1, int* count = nullptr) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const StepRecord& rec : r.records) {
    if (rec.t_s < t0 || rec.t_s >= t1) continue;
    sum += rec.pointing_error_b.cwiseAbs2();
    ++n;
  }
  if (count != nullptr) *count = n;
  return n == 0 ? Vec3::Zero() : Vec3((sum / n).cwiseSqrt());
}

double maxPointingError(const InProcessResult& r, double t0, double t1) {
  double m = 0.0;
  for (const StepRecord& rec : r.records)
    if (rec.t_s >= t0 && rec.t_s < t1) m = std::max(m, rec.pointing_error_b.norm());
  return m;
}

// The examples this test knows, each checked below. A new example needs its own check here and a
// line in scenarios/README.md.
const std::set<std::string> kCheckedExamples{
    "default.yaml",        "detumble.yaml",   "slew_sequence.yaml",
    "nadir_tracking.yaml", "momentum_buildup.yaml", "mems_gyro.yaml",
    "datasheet_mems_gyro.yaml", "slew_only.yaml", "no_controller.yaml"};

TEST(ScenarioExamples, EveryScenarioFileResolves) {
  int files = 0;
  for (const auto& entry : fs::directory_iterator(ATTSIM_SCENARIO_DIR)) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    EXPECT_NO_THROW(Scenario::load(entry.path().string())) << entry.path();
    const std::string name = entry.path().filename().string();
    if (kCheckedExamples.count(name) == 0) {
      // Resolving is checked; its physics is not (say so instead of failing others' new files).
      std::printf("note: %s has no physics check in scenario_examples_test.cpp\n", name.c_str());
    }
  }
  EXPECT_GE(files, static_cast<int>(kCheckedExamples.size()));
  for (const std::string& name : kCheckedExamples)
    EXPECT_TRUE(fs::exists(scenarioPath(name))) << name;
}

// The embedded default (detumble, 90° slew, hold, nadir tracking): with the geometry of
// scenarios/default.yaml (orbit.phase_deg 270) the star tracker sees the sky in the hold and in
// the track once acquired (from 560 s: the 85° acquisition turns faster than its max_rate), so the
// estimator never coasts there; the hold points below the tracker's σ per axis (issue 5: hold RMS
// < σ), the track below 2σ.
TEST(ScenarioExamples, DefaultHoldAndTrackSeeTheSkyAndPointBelowTrackerSigma) {
  const Scenario s = Scenario::load(scenarioPath("default.yaml"));
  const InProcessResult r = runInProcess(s);
  const Vec3 sigma_b = starTrackerSigmaBody(s);
  // Blind (coasting) is expected only while the body turns faster than the tracker's max_rate:
  // the slew and the acquisition of the nadir track; the hold and the settled track see the sky.
  int coasting = 0;
  for (const StepRecord& rec : r.records)
    if (((rec.t_s >= 400.0 && rec.t_s < 500.0) || rec.t_s >= 560.0) && rec.coasting) ++coasting;
  EXPECT_EQ(coasting, 0) << "star tracker blind during the hold or the settled track";
  int n = 0;
  const Vec3 hold_rms = pointingRms(r, 400.0, 500.0, &n);
  EXPECT_GT(n, 1000);
  for (int i = 0; i < 3; ++i) EXPECT_LT(hold_rms[i], sigma_b[i]) << "axis " << i;
  const Vec3 track_rms = pointingRms(r, 560.0, 600.0);
  for (int i = 0; i < 3; ++i) EXPECT_LT(track_rms[i], 2.0 * sigma_b[i]) << "axis " << i;
  std::printf("default: hold RMS %.2f\" %.2f\" %.2f\", track RMS %.2f\" %.2f\" %.2f\"\n",
              hold_rms[0] * kArcsecPerRad, hold_rms[1] * kArcsecPerRad,
              hold_rms[2] * kArcsecPerRad, track_rms[0] * kArcsecPerRad,
              track_rms[1] * kArcsecPerRad, track_rms[2] * kArcsecPerRad);
}

// Detumble from 5 °/s per axis: |ω| ends below the threshold, the wheels took the momentum
// without reaching their speed limit, and the guidance switched to hold.
TEST(ScenarioExamples, DetumbleBringsTheRateBelowTheThresholdWithinWheelLimits) {
  const Scenario s = Scenario::load(scenarioPath("detumble.yaml"));
  const InProcessResult r = runInProcess(s);
  const double threshold = s.getDouble("controller.detumble.threshold");
  ASSERT_FALSE(r.records.empty());
  EXPECT_GT(r.records.front().omega_b.norm(), 50.0 * threshold) << "starts tumbling";
  EXPECT_LT(r.summary.final_rate_rad_s, threshold);
  EXPECT_LT(r.summary.max_wheel_speed_fraction, 1.0);
  double below_at_s = -1.0;
  double hold_at_s = -1.0;
  for (const StepRecord& rec : r.records) {
    if (below_at_s < 0 && rec.omega_b.norm() < threshold) below_at_s = rec.t_s;
    if (hold_at_s < 0 && rec.mode == 2) hold_at_s = rec.t_s;
  }
  std::printf("detumble: |ω| below %.4f rad/s at %.2f s, hold from %.2f s, final |ω| %.2e rad/s\n",
              threshold, below_at_s, hold_at_s, r.summary.final_rate_rad_s);
  EXPECT_EQ(r.records.back().mode, 2) << "hold after the detumble dwell";
}

// Slew sequence: each hold after a slew points within 0.01° (the issue 5 settle figure) before the
// next command, and each slew really turned the body (error ≥ 45° at its start).
TEST(ScenarioExamples, SlewSequenceSettlesInEveryHold) {
  const InProcessResult r = run("slew_sequence.yaml");
  constexpr double kSettledRad = 0.01 / kDegPerRad;
  for (const auto& [t0, t1] : std::vector<std::pair<double, double>>{
           {90.0, 100.0}, {200.0, 210.0}, {220.0, 230.0}, {340.0, 360.0}}) {
    EXPECT_LT(maxPointingError(r, t0, t1), kSettledRad) << "window " << t0 << "-" << t1;
  }
  // The attitude really moved: truth at the holds differs from the start by the slew angles.
  auto truthAt = [&](double t) {
    for (const StepRecord& rec : r.records)
      if (rec.t_s >= t) return rec.q_true_ib;
    return r.records.back().q_true_ib;
  };
  const Quaternion start = truthAt(0.0);
  EXPECT_NEAR(angleBetween(start, truthAt(100.0)) * kDegPerRad, 90.0, 0.05);
  EXPECT_NEAR(angleBetween(truthAt(100.0), truthAt(210.0)) * kDegPerRad, 60.0, 0.05);
  EXPECT_NEAR(angleBetween(start, truthAt(359.0)) * kDegPerRad, 0.0, 0.05);
}

// Nadir tracking: after acquisition the body turns at the orbital rate about body -y and points
// within twice the tracker's σ per axis (issue 5: track RMS < 2x the hold figure).
TEST(ScenarioExamples, NadirTrackingTurnsAtTheOrbitalRate) {
  const Scenario s = Scenario::load(scenarioPath("nadir_tracking.yaml"));
  const InProcessResult r = runInProcess(s);
  const double radius = dynamics::kEarthRadius + s.getDouble("orbit.altitude");
  const double n = std::sqrt(s.getDouble("orbit.mu") / (radius * radius * radius));
  // [rad/s] pointing at arcseconds with ω_n = 0.5 rad/s leaves rate errors of ~1e-5 rad/s.
  constexpr double kRateTolerance = 2e-5;
  const Vec3 expected_b(0.0, -n, 0.0);
  for (const StepRecord& rec : r.records) {
    if (rec.t_s >= 400.0) {
      ASSERT_LT((rec.omega_b - expected_b).norm(), kRateTolerance) << rec.t_s;
    }
  }
  const Vec3 sigma_b = starTrackerSigmaBody(s);
  const Vec3 rms = pointingRms(r, 400.0, 600.0);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rms[i], 2.0 * sigma_b[i]) << "axis " << i;
}

// Momentum build-up: holding an inertial attitude under gravity gradient, the total angular
// momentum changes by ∫ τ_gg dt (conservation), the body stays at rest, so the wheels take it
// all: ∫ R(q) u dt = -∫ τ_gg,i dt for the commanded body torque u, and the wheel speeds grow.
TEST(ScenarioExamples, MomentumBuildUpMatchesTheGravityGradientImpulse) {
  constexpr double kDurationS = 1500.0;  // a quarter orbit: brief, the growth already clear
  const Scenario s =
      Scenario::load(scenarioPath("momentum_buildup.yaml"),
                     {"run.duration=" + std::to_string(kDurationS)});
  const InProcessResult r = runInProcess(s);
  dynamics::OrbitParams op;
  op.altitude = s.getDouble("orbit.altitude");
  op.inclination_rad = s.getDouble("orbit.inclination_deg") / kDegPerRad;
  op.raan_rad = s.getDouble("orbit.raan_deg") / kDegPerRad;
  op.phase_rad = s.getDouble("orbit.phase_deg") / kDegPerRad;
  op.mu = s.getDouble("orbit.mu");
  const dynamics::CircularOrbit orbit(op);
  const Mat3 J = s.getMat3("spacecraft.inertia");
  const double dt = 1.0 / s.getDouble("controller.rate_hz");
  Vec3 gg_impulse_i = Vec3::Zero();
  Vec3 control_impulse_i = Vec3::Zero();
  double fraction_early = 0.0;
  for (const StepRecord& rec : r.records) {
    const Vec3 tau_gg_b =
        dynamics::gravityGradientTorque_b(op.mu, orbit.position_i(rec.t_s), rec.q_true_ib, J);
    gg_impulse_i += rec.q_true_ib.rotate(tau_gg_b) * dt;
    control_impulse_i += rec.q_true_ib.rotate(rec.torque_b) * dt;
    if (rec.t_s <= 100.0) fraction_early = rec.max_wheel_speed_fraction;
  }
  // The impulse grows: the secular part -(3/2) n² ĥ×Jĥ is ~4e-5 N m here, so ≥ 0.02 N m s.
  EXPECT_GT(gg_impulse_i.norm(), 0.02);
  // Rectangle rule at 20 Hz and the arcsecond-level body motion: agreement to a few percent.
  constexpr double kRelativeTolerance = 0.05;
  EXPECT_LT((control_impulse_i + gg_impulse_i).norm(), kRelativeTolerance * gg_impulse_i.norm())
      << "control " << control_impulse_i.transpose() << " gg " << gg_impulse_i.transpose();
  EXPECT_GT(r.records.back().max_wheel_speed_fraction, 3.0 * fraction_early + 0.005);
  const Vec3 sigma_b = starTrackerSigmaBody(s);
  const Vec3 rms = pointingRms(r, 100.0, kDurationS);
  for (int i = 0; i < 3; ++i) EXPECT_LT(rms[i], sigma_b[i]) << "axis " << i;
  std::printf("momentum build-up: ∫τ_gg = %.4f N m s over %.0f s, wheel speed %.3f of max\n",
              gg_impulse_i.norm(), kDurationS, r.records.back().max_wheel_speed_fraction);
}

// The MEMS-grade gyro (ARW 276x the default, a 5 °/h Gauss-Markov bias, sensors.gyro.rrw 0): the
// attitude drifts between star-tracker samples and coasts on this gyro while the tracker is blind
// in the slew (120-157 s), so the estimate is several times worse than with the default gyro, and
// the filter knows it. The MEKF models the bias as a random walk and is given the Gauss-Markov
// wander as σ_u² = 2σ_b²/τ (controller_config.cpp). Measured (in-process, 50-200 s): mean NEES
// 5.6; without that term (σ_u = rrw = 0, as before) 7.3, inside the bounds too, but the coast
// error was larger (x axis 97" RMS against a claimed 63", now 54" against 71"; total 81" -> 64").
TEST(ScenarioExamples, MemsGyroEstimatesWorseThanTheDefaultAndTheFilterIsConsistent) {
  const std::vector<std::string> window{"run.duration=200"};
  InProcessOptions options;
  options.window_start_s = 50.0;
  const Scenario mems = Scenario::load(scenarioPath("mems_gyro.yaml"), window);
  const Scenario base = Scenario::load(scenarioPath("default.yaml"), window);
  const InProcessResult m = runInProcess(mems, options);
  const InProcessResult d = runInProcess(base, options);
  constexpr double kWorseFactor = 5.0;  // ARW ratio 276: √276 ≈ 17 in the drift per sample
  EXPECT_GT(m.summary.estimation_rms_b.norm(), kWorseFactor * d.summary.estimation_rms_b.norm());
  EXPECT_GT(m.summary.fraction_within_3sigma, 0.95);
  // Consistency: NEES of x = [δθ; Δβ] is χ²(6) for a consistent filter; the time mean over the
  // window must lie in the single-run 95 % interval of χ²(6) (REFERENCES.md: [1.24, 14.45]).
  constexpr double kNeesLower = 1.24, kNeesUpper = 14.45;
  ASSERT_GT(m.summary.nees_samples, 1000);
  EXPECT_GT(m.summary.mean_nees, kNeesLower);
  EXPECT_LT(m.summary.mean_nees, kNeesUpper);
  // The same in each phase: the held attitude before the slew, the slew (tracker blind, coasting
  // on the gyro) and the hold after it: window mean NEES below the χ²(6) bound, per-axis RMS error
  // below 3 times the filter's RMS σ.
  for (const auto& [t0, t1] :
       std::vector<std::pair<double, double>>{{60.0, 115.0}, {120.0, 160.0}, {170.0, 200.0}}) {
    Vec3 error_sq = Vec3::Zero(), sigma_sq = Vec3::Zero();
    int n = 0;
    double nees = 0.0;
    for (const StepRecord& rec : m.records) {
      if (rec.t_s < t0 || rec.t_s >= t1 || !rec.estimator_initialised) continue;
      error_sq += rec.estimation_error_b.cwiseAbs2();
      sigma_sq += rec.sigma_att_rad.cwiseAbs2();
      nees += rec.nees;
      ++n;
    }

    ASSERT_GT(n, 0);
    EXPECT_LT(nees / n, kNeesUpper) << t0 << " s";
    for (int i = 0; i < 3; ++i)
      EXPECT_LT(std::sqrt(error_sq[i] / n), 3.0 * std::sqrt(sigma_sq[i] / n)) << t0 << " s, axis " << i;
    std::printf("MEMS %.0f-%.0f s: NEES %.2f, RMS %.1f %.1f %.1f\" vs filter σ %.1f %.1f %.1f\"\n",
                t0, t1, nees / n,
                std::sqrt(error_sq[0] / n) * kArcsecPerRad, std::sqrt(error_sq[1] / n) * kArcsecPerRad,
                std::sqrt(error_sq[2] / n) * kArcsecPerRad, std::sqrt(sigma_sq[0] / n) * kArcsecPerRad,
                std::sqrt(sigma_sq[1] / n) * kArcsecPerRad, std::sqrt(sigma_sq[2] / n) * kArcsecPerRad);
  }
  std::printf("estimation RMS default %.2f\" MEMS %.2f\" (norm), MEMS within 3σ %.3f, mean NEES "
              "%.2f over %d instants\n",
              d.summary.estimation_rms_b.norm() * kArcsecPerRad,
              m.summary.estimation_rms_b.norm() * kArcsecPerRad, m.summary.fraction_within_3sigma,
              m.summary.mean_nees, m.summary.nees_samples);
}

// Data-sheet units are converted on load (0.3 °/√h = 0.3 π/180 / 60 rad/√s) and the run works.
TEST(ScenarioExamples, DatasheetGyroConvertsUnitsAndRuns) {
  const Scenario s = Scenario::load(scenarioPath("datasheet_mems_gyro.yaml"), {"run.duration=60"});
  EXPECT_NEAR(s.getDouble("sensors.gyro.arw"), 0.3 / kDegPerRad / 60.0, 1e-15);
  const InProcessResult r = runInProcess(s);
  EXPECT_GT(r.summary.samples, 1000);
  EXPECT_LT(r.summary.final_rate_rad_s, 0.05) << "detumbling, not diverging";
}

// Slew only: 90° about z from rest, settled within 0.01° well before the end.
TEST(ScenarioExamples, SlewOnlyEndsSettledAtTheTarget) {
  const InProcessResult r = run("slew_only.yaml");
  EXPECT_LT(maxPointingError(r, 150.0, 200.0), 0.01 / kDegPerRad);
  EXPECT_NEAR(angleBetween(r.records.front().q_true_ib, r.records.back().q_true_ib) * kDegPerRad,
              90.0, 0.05);
}

// No controller, no wheels, no gravity gradient: torque-free, so the inertial angular momentum and
// the kinetic energy stay constant (RK4 at 1 ms: ~1e-13 relative). The in-process runner records
// only control instants, so this one drives the dynamics model the scenario configures directly.
TEST(ScenarioExamples, NoControllerConservesMomentumAndEnergy) {
  const Scenario s = Scenario::load(scenarioPath("no_controller.yaml"));
  const dynamics::DynamicsProcessParams p = dynamics::dynamicsProcessParamsFromScenario(s);
  EXPECT_FALSE(p.controller_enabled);
  dynamics::RigidBodyModel model(p.model);
  model.setInitialConditions(p.initial_q_ib, p.initial_omega_b);
  const dynamics::Truth t0 = model.truth();
  ASSERT_GT(t0.h_total_i.norm(), 0.0);
  constexpr double kRelativeDrift = 1e-9;  // far above RK4's round-off, far below any torque
  const std::int64_t steps_per_second = secondsToMicros(1.0) / secondsToMicros(s.getDouble("run.step"));
  for (int second = 0; second < 60; ++second) {
    model.advance(steps_per_second);
    const dynamics::Truth t = model.truth();
    EXPECT_LT((t.h_total_i - t0.h_total_i).norm(), kRelativeDrift * t0.h_total_i.norm());
    EXPECT_NEAR(t.kinetic_energy, t0.kinetic_energy, kRelativeDrift * t0.kinetic_energy);
  }
  // It really tumbles (the attitude moved), so the conservation is not trivial.
  EXPECT_GT(angleBetween(t0.q_ib, model.truth().q_ib), 0.1);
}

}  // namespace
}  // namespace attsim
