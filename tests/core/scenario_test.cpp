// Scenario loading: the embedded default, overlay semantics, --set, validation errors that name
// the file and the key, data-sheet units, and the toYaml round trip.
#include "core/scenario.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace attsim {
namespace {

// Values that pass through text are exact (17 significant digits); a unit conversion is one or two
// floating-point operations away from the reference.
constexpr double kConversionRelTolerance = 1e-15;

// A scenario file in a private temporary directory, removed at the end of the test.
class TempFile {
 public:
  explicit TempFile(const std::string& text, const std::string& name = "scenario.yaml") {
    char dir_template[] = "/tmp/attsim_scenario_test_XXXXXX";
    const char* dir = mkdtemp(dir_template);
    if (dir == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = dir;
    path_ = dir_ + "/" + name;
    std::ofstream(path_) << text;
  }
  ~TempFile() {
    std::remove(path_.c_str());
    rmdir(dir_.c_str());
  }
  const std::string& path() const { return path_; }

 private:
  std::string dir_;
  std::string path_;
};

// The ScenarioError message of loading text (as file scenario.yaml) with sets; "" if it loads.
std::string loadError(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    Scenario::loadText(text, "scenario.yaml", sets);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

::testing::AssertionResult mentions(const std::string& message,
                                    const std::vector<std::string>& parts) {
  if (message.empty()) return ::testing::AssertionFailure() << "no error was raised";
  for (const std::string& p : parts) {
    if (message.find(p) == std::string::npos)
      return ::testing::AssertionFailure() << "'" << message << "' does not mention '" << p << "'";
  }
  return ::testing::AssertionSuccess();
}

TEST(Scenario, EmbeddedDefaultLoadsWithDesignValues) {
  const Scenario s = Scenario::load("", {});
  EXPECT_EQ(s.sourceName(), Scenario::kDefaultSourceName);
  EXPECT_DOUBLE_EQ(s.getDouble("run.duration"), 600.0);
  EXPECT_EQ(s.getString("run.clock"), "lockstep");
  EXPECT_EQ(s.getInt("run.seed"), 1);
  EXPECT_EQ(s.getString("run.lcm_url"), "");
  EXPECT_DOUBLE_EQ(s.getDouble("run.step"), 0.001);
  EXPECT_DOUBLE_EQ(s.getDouble("run.truth_rate_hz"), 100.0);
  EXPECT_DOUBLE_EQ(s.getMat3("spacecraft.inertia")(0, 1), 0.3);
  EXPECT_DOUBLE_EQ(s.getMat3("spacecraft.inertia")(2, 2), 9.0);
  EXPECT_TRUE(s.getBool("disturbances.gravity_gradient"));
  // REFERENCES.md spacecraft-grade gyro: σ_v = √10·1e-7 rad/√s, σ_u = √10·1e-10 rad/s^1.5,
  // bias 0.1 °/h.
  EXPECT_NEAR(s.getDouble("sensors.gyro.arw"), std::sqrt(10.0) * 1e-7,
              kConversionRelTolerance * 1e-7);
  EXPECT_NEAR(s.getDouble("sensors.gyro.rrw"), std::sqrt(10.0) * 1e-10,
              kConversionRelTolerance * 1e-10);
  EXPECT_NEAR(s.getVec3("sensors.gyro.initial_bias_b").x(), 0.1 * units::kDegPerHrToRadPerS,
              kConversionRelTolerance * 1e-6);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.sigma_cross_arcsec"), 5.0);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.sigma_roll_arcsec"), 40.0);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.rate_hz"), 5.0);
  EXPECT_EQ(s.getString("controller.estimator"), "mekf");
  EXPECT_EQ(s.getStringList("processes.star_tracker.command"),
            std::vector<std::string>{"attsim-star-tracker"});
  EXPECT_EQ(s.keys("processes"),
            (std::vector<std::string>{"dynamics", "gyro", "star_tracker", "controller", "logger"}));
}

TEST(Scenario, DefaultScheduleIsDetumbleSlew90AboutZHoldTrack) {
  const Scenario s = Scenario::load("", {});
  ASSERT_EQ(s.listSize("controller.schedule"), 4u);
  EXPECT_EQ(s.getString("controller.schedule[0].verb"), "detumble");
  EXPECT_DOUBLE_EQ(s.getDouble("controller.schedule[1].at"), 120.0);
  EXPECT_EQ(s.getString("controller.schedule[1].verb"), "slew");
  const Quaternion target = s.getQuaternion("controller.schedule[1].q_ib");
  // Rotating body x by the target gives inertial y: 90° about z.
  const Vec3 x_i = target.rotate(Vec3::UnitX());
  EXPECT_NEAR(x_i.y(), 1.0, 1e-15);
  EXPECT_NEAR(angleBetween(target, Quaternion::identity()), M_PI / 2, 1e-15);
  EXPECT_EQ(s.getString("controller.schedule[2].verb"), "hold");
  EXPECT_DOUBLE_EQ(s.getDouble("controller.schedule[3].at"), 500.0);
  EXPECT_EQ(s.getString("controller.schedule[3].reference"), "nadir");
}

TEST(Scenario, DefaultWheelsAreAPyramidWhoseAxesSpanThreeDimensions) {
  const Scenario s = Scenario::load("", {});
  ASSERT_EQ(s.listSize("spacecraft.wheels"), 4u);
  const double cone_rad = std::acos(1.0 / std::sqrt(3.0));  // 54.7356°
  Eigen::Matrix<double, 3, 4> axes;
  for (std::size_t i = 0; i < 4; ++i) {
    const std::string w = "spacecraft.wheels[" + std::to_string(i) + "]";
    const Vec3 a = s.getVec3(w + ".axis_b");
    EXPECT_NEAR(a.norm(), 1.0, 1e-15);
    EXPECT_NEAR(std::acos(a.z()), cone_rad, 1e-12);
    EXPECT_DOUBLE_EQ(s.getDouble(w + ".inertia"), 0.01);
    EXPECT_DOUBLE_EQ(s.getDouble(w + ".max_torque"), 0.1);
    EXPECT_DOUBLE_EQ(s.getDouble(w + ".max_speed"), 600.0);
    EXPECT_DOUBLE_EQ(s.getDouble(w + ".viscous_friction"), 0.0);
    axes.col(static_cast<Eigen::Index>(i)) = a;
  }
  // A symmetric pyramid: the axes sum to a z vector and A Aᵀ = diag(4/3, 4/3, 4/3)
  // (equal torque authority on every body axis).
  const Mat3 gram = axes * axes.transpose();
  EXPECT_TRUE(gram.isApprox(Mat3::Identity() * 4.0 / 3.0, 1e-14));
}

TEST(Scenario, EmbeddedTextIsTheDefaultFile) {
  const std::string text(defaultScenarioYaml());
  EXPECT_NE(text.find("natural_frequency"), std::string::npos);
  EXPECT_EQ(Scenario::loadText(text, "copy.yaml").toYaml(), Scenario::load("").toYaml());
}

TEST(Scenario, EmbeddedTextMatchesTheSourceFileAndNeedsNoWorkingDirectory) {
  // The build regenerates the embedded copy whenever scenarios/default.yaml changes.
  std::ifstream in(std::string(ATTSIM_SCENARIO_DIR) + "/default.yaml", std::ios::binary);
  const std::string on_disk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(std::string(defaultScenarioYaml()), on_disk);
  char cwd[4096];
  ASSERT_NE(getcwd(cwd, sizeof cwd), nullptr);
  ASSERT_EQ(chdir("/"), 0);
  EXPECT_NO_THROW(Scenario::load("", {}));
  ASSERT_EQ(chdir(cwd), 0);
}

TEST(Scenario, ConcurrentLoadsAndReadsAgree) {
  const Scenario shared = Scenario::load("", {});
  const std::string expected = shared.toYaml();
  std::vector<std::thread> threads;
  std::vector<int> agree(4, 0);
  for (std::size_t t = 0; t < agree.size(); ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 5; ++i) {
        const Scenario own = Scenario::load("", {"run.seed=" + std::to_string(t)});
        const bool ok = own.getInt("run.seed") == static_cast<std::int64_t>(t) &&
                        shared.getDouble("spacecraft.wheels[3].max_speed") == 600.0 &&
                        shared.listSize("controller.schedule") == 4u;
        agree[t] += ok ? 1 : 0;
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (int a : agree) EXPECT_EQ(a, 5);
  EXPECT_EQ(shared.toYaml(), expected);
}

TEST(Scenario, FileOverlayMergesMapsKeyByKey) {
  TempFile file("sensors:\n  gyro:\n    rate_hz: 200\nrun: {truth_rate_hz: 200}\n");
  const Scenario s = Scenario::load(file.path(), {});
  EXPECT_EQ(s.sourceName(), file.path());
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.gyro.rate_hz"), 200.0);
  // Siblings keep their default values.
  EXPECT_NEAR(s.getDouble("sensors.gyro.arw"), std::sqrt(10.0) * 1e-7, 1e-22);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.rate_hz"), 5.0);
  EXPECT_DOUBLE_EQ(s.getDouble("run.duration"), 600.0);
}

TEST(Scenario, FileOverlayReplacesListsWhole) {
  const Scenario s = Scenario::loadText(
      "controller:\n  schedule:\n    - {at: 0, verb: hold}\n"
      "spacecraft:\n  wheels: [{axis_b: [1, 0, 0]}, {axis_b: [0, 2, 0], inertia: 0.02}]\n",
      "overlay.yaml");
  ASSERT_EQ(s.listSize("controller.schedule"), 1u);
  EXPECT_EQ(s.getString("controller.schedule[0].verb"), "hold");
  EXPECT_FALSE(s.has("controller.schedule[0].q_ib"));
  ASSERT_EQ(s.listSize("spacecraft.wheels"), 2u);
  // Missing wheel keys take the first default wheel's values; axes are normalised.
  EXPECT_DOUBLE_EQ(s.getDouble("spacecraft.wheels[0].inertia"), 0.01);
  EXPECT_DOUBLE_EQ(s.getDouble("spacecraft.wheels[1].inertia"), 0.02);
  EXPECT_EQ(s.getVec3("spacecraft.wheels[1].axis_b"), Vec3(0, 1, 0));
  // An empty wheel list is allowed (the ideal body-torque actuator).
  EXPECT_EQ(Scenario::loadText("spacecraft: {wheels: []}", "w.yaml").listSize("spacecraft.wheels"),
            0u);
}

TEST(Scenario, EmptyFileIsTheDefault) {
  EXPECT_EQ(Scenario::loadText("", "empty.yaml").toYaml(), Scenario::load("").toYaml());
  EXPECT_EQ(Scenario::loadText("# only a comment\n", "c.yaml").toYaml(),
            Scenario::load("").toYaml());
}

TEST(Scenario, SetOverridesScalarsListsAndNestedKeys) {
  TempFile file("run: {duration: 100}\n");
  const Scenario s = Scenario::load(
      file.path(), {"run.duration=42.5", "sensors.gyro.initial_bias_b=[1e-6, 2e-6, -3e-6]",
                    "controller.gains.damping=0.7", "run.prefix=SC1_", "run.lcm_url=",
                    "spacecraft.wheels[2].max_speed=300", "controller.schedule[1].at=150",
                    "processes.logger.enabled=false", "run.seed=12345678901"});
  EXPECT_DOUBLE_EQ(s.getDouble("run.duration"), 42.5);  // --set wins over the file
  EXPECT_EQ(s.getVec3("sensors.gyro.initial_bias_b"), Vec3(1e-6, 2e-6, -3e-6));
  EXPECT_DOUBLE_EQ(s.getDouble("controller.gains.damping"), 0.7);
  EXPECT_DOUBLE_EQ(s.getDouble("controller.gains.natural_frequency"), 0.5);
  EXPECT_EQ(s.getString("run.prefix"), "SC1_");
  EXPECT_EQ(s.getString("run.lcm_url"), "");
  EXPECT_DOUBLE_EQ(s.getDouble("spacecraft.wheels[2].max_speed"), 300.0);
  EXPECT_DOUBLE_EQ(s.getDouble("spacecraft.wheels[1].max_speed"), 600.0);
  EXPECT_DOUBLE_EQ(s.getDouble("controller.schedule[1].at"), 150.0);
  EXPECT_FALSE(s.getBool("processes.logger.enabled"));
  EXPECT_EQ(s.getInt("run.seed"), 12345678901);
}

TEST(Scenario, SetWithAMapValueMergesAndLaterSetsWin) {
  const Scenario s = Scenario::load(
      "", {"sensors.star_tracker={latency: 0.2, dropout_probability: 0.1}",
           "sensors.star_tracker.latency=0.25", "run.lcm_url=udpm://239.255.76.67:7667?ttl=0"});
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.latency"), 0.25);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.dropout_probability"), 0.1);
  EXPECT_DOUBLE_EQ(s.getDouble("sensors.star_tracker.rate_hz"), 5.0);
  EXPECT_EQ(s.getString("run.lcm_url"), "udpm://239.255.76.67:7667?ttl=0");
}

TEST(Scenario, SetOfAnUnknownKeyIsRejectedNamingTheSet) {
  const std::string e = loadError("", {"sensors.gyro.arww=1e-7"});
  EXPECT_TRUE(mentions(
      e, {"--set sensors.gyro.arww=1e-7", "'sensors.gyro.arww'", "unknown", "did you mean 'arw'"}));
  EXPECT_TRUE(mentions(loadError("", {"sensors.gyroo.arw=1e-7"}),
                       {"'sensors.gyroo'", "did you mean 'gyro'"}));
  EXPECT_TRUE(mentions(loadError("", {"run.duration"}), {"--set run.duration", "key=value"}));
  EXPECT_TRUE(mentions(loadError("", {"spacecraft.wheels[7].inertia=1"}),
                       {"'spacecraft.wheels[7]'", "does not exist"}));
  EXPECT_TRUE(mentions(loadError("", {"run.duration=[1, 2"}), {"--set", "not valid YAML"}));
}

TEST(Scenario, UnknownKeyInFileIsRejectedNamingFileAndKey) {
  TempFile file("sensors:\n  gyro:\n    arww: 1e-7\n");
  try {
    Scenario::load(file.path(), {});
    FAIL() << "unknown key accepted";
  } catch (const ScenarioError& e) {
    EXPECT_TRUE(mentions(
        e.what(), {file.path() + ": key 'sensors.gyro.arww' is unknown", "(did you mean 'arw'?)"}));
  }
  EXPECT_TRUE(mentions(loadError("sensor: {}"), {"scenario.yaml", "'sensor'", "'sensors'"}));
  EXPECT_TRUE(
      mentions(loadError("controller:\n  schedule:\n    - {at: 1, verb: slew, q_ib: [0,0,0,1], "
                         "rate: 2}\n"),
               {"'controller.schedule[0].rate'", "not a parameter of 'slew'"}));
  EXPECT_TRUE(mentions(loadError("spacecraft: {wheels: [{axis_b: [1,0,0], intertia: 1}]}"),
                       {"'spacecraft.wheels[0].intertia'", "did you mean 'inertia'"}));
  EXPECT_TRUE(mentions(loadError("run: {duration: 1}\nrun: {duration: 2}\n"), {"'run'", "twice"}));
}

TEST(Scenario, WrongTypeIsRejectedNamingTheKey) {
  EXPECT_TRUE(
      mentions(loadError("run: {duration: fast}"), {"scenario.yaml", "'run.duration'", "number"}));
  EXPECT_TRUE(mentions(loadError("run: {duration: \"600\"}"), {"'run.duration'", "number"}));
  EXPECT_TRUE(mentions(loadError("disturbances: {gravity_gradient: 1}"),
                       {"'disturbances.gravity_gradient'", "true or false"}));
  EXPECT_TRUE(mentions(loadError("sensors: {gyro: 5}"), {"'sensors.gyro'", "map"}));
  EXPECT_TRUE(mentions(loadError("run: {seed: 1.5}"), {"'run.seed'", "integer"}));
  EXPECT_TRUE(mentions(loadError("run: {clock: realtim}"),
                       {"'run.clock'", "lockstep | realtime", "did you mean 'realtime'"}));
  EXPECT_TRUE(mentions(loadError("orbit: {altitude: .nan}"), {"'orbit.altitude'", "finite"}));
  EXPECT_TRUE(mentions(loadError("", {"controller.schedule[1].verb=jump"}),
                       {"--set", "'controller.schedule[1].verb'", "must be one of"}));
}

TEST(Scenario, WrongLengthIsRejectedNamingTheKey) {
  EXPECT_TRUE(mentions(loadError("spacecraft: {initial: {omega_b: [0.1, 0.2]}}"),
                       {"'spacecraft.initial.omega_b'", "list of 3 numbers"}));
  EXPECT_TRUE(mentions(loadError("spacecraft: {inertia: [[1, 0, 0], [0, 1, 0]]}"),
                       {"'spacecraft.inertia'", "3x3"}));
  EXPECT_TRUE(mentions(loadError("spacecraft: {inertia: [[1, 0, 0], [0, 1, 0], [0, 1]]}"),
                       {"'spacecraft.inertia[2]'", "3 numbers"}));
  EXPECT_TRUE(mentions(loadError("", {"sensors.star_tracker.q_bs=[0, 0, 1]"}),
                       {"'sensors.star_tracker.q_bs'", "4 numbers"}));
}

TEST(Scenario, NonUnitQuaternionIsRejectedAndNearUnitIsNormalised) {
  EXPECT_TRUE(mentions(loadError("spacecraft: {initial: {q_ib: [0, 0, 0.7, 0.7]}}"),
                       {"'spacecraft.initial.q_ib'", "unit quaternion", "norm"}));
  EXPECT_TRUE(
      mentions(loadError("controller: {schedule: [{at: 0, verb: slew, q_ib: [1, 1, 0, 0]}]}"),
               {"'controller.schedule[0].q_ib'", "unit quaternion"}));
  // 7-digit values (DESIGN.md's 0.7071068) are 1e-8 off unit norm: accepted and normalised.
  const Scenario s =
      Scenario::loadText("spacecraft: {initial: {q_ib: [0, 0, 0.7071068, 0.7071068]}}", "q.yaml");
  EXPECT_NEAR(s.getQuaternion("spacecraft.initial.q_ib").norm(), 1.0, 1e-15);
  EXPECT_NEAR(s.getVector("spacecraft.initial.q_ib")[3], std::sqrt(0.5), 1e-15);
}

TEST(Scenario, OutOfRangeValuesAreRejectedNamingTheKey) {
  EXPECT_TRUE(
      mentions(loadError("sensors: {gyro: {rate_hz: -100}}"), {"'sensors.gyro.rate_hz'", "> 0"}));
  EXPECT_TRUE(mentions(loadError("", {"controller.rate_hz=0"}), {"'controller.rate_hz'", "> 0"}));
  EXPECT_TRUE(mentions(loadError("sensors: {star_tracker: {sigma_roll_arcsec: -1}}"),
                       {"'sensors.star_tracker.sigma_roll_arcsec'", ">= 0"}));
  EXPECT_TRUE(mentions(loadError("sensors: {gyro: {arw: -1e-7}}"), {"'sensors.gyro.arw'", ">= 0"}));
  EXPECT_TRUE(mentions(loadError("sensors: {star_tracker: {dropout_probability: 1.5}}"),
                       {"'sensors.star_tracker.dropout_probability'", "[0, 1]"}));
  EXPECT_TRUE(mentions(loadError("processes: {gyro: {max_restarts: -1}}"),
                       {"'processes.gyro.max_restarts'", ">= 0"}));
  EXPECT_TRUE(mentions(loadError("", {"spacecraft.wheels[0].axis_b=[0, 0, 0]"}),
                       {"'spacecraft.wheels[0].axis_b'", "zero"}));
  // Physics: principal moments 1, 1, 3 violate I1 + I2 >= I3; a negative moment is not a body.
  EXPECT_TRUE(mentions(loadError("spacecraft: {inertia: [[1, 0, 0], [0, 1, 0], [0, 0, 3]]}"),
                       {"'spacecraft.inertia'", "triangle"}));
  EXPECT_TRUE(mentions(loadError("spacecraft: {inertia: [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}"),
                       {"'spacecraft.inertia'", "positive definite"}));
  EXPECT_TRUE(mentions(loadError("spacecraft: {inertia: [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]}"),
                       {"'spacecraft.inertia'", "symmetric"}));
  // Timing: 3 ms does not divide the 10 ms truth period; a sensor cannot outrun the truth.
  EXPECT_TRUE(mentions(loadError("run: {step: 0.003}"), {"'run.truth_rate_hz'", "whole number"}));
  EXPECT_TRUE(mentions(loadError("sensors: {gyro: {rate_hz: 200}}"),
                       {"'sensors.gyro.rate_hz'", "above run.truth_rate_hz"}));
  EXPECT_TRUE(
      mentions(loadError("controller: {schedule: [{at: 10, verb: hold}, {at: 5, verb: idle}]}"),
               {"'controller.schedule[1].at'", "time order"}));
}

TEST(Scenario, ScheduleItemsAreCheckedByVerb) {
  EXPECT_TRUE(mentions(loadError("controller: {schedule: [{at: 0, verb: slew}]}"),
                       {"'controller.schedule[0].q_ib'", "required for 'slew'"}));
  EXPECT_TRUE(mentions(loadError("controller: {schedule: [{at: 0, verb: track, reference: spin}]}"),
                       {"'controller.schedule[0].reference'", "axis_i and rate"}));
  EXPECT_TRUE(mentions(loadError("controller: {schedule: [{verb: idle}]}"),
                       {"'controller.schedule[0].at'", "required"}));
  const Scenario s = Scenario::loadText(
      "controller: {schedule: [{at: 0, verb: track, reference: spin, axis_i: [0, 0, 5], rate: "
      "0.01}]}",
      "spin.yaml");
  EXPECT_EQ(s.getVec3("controller.schedule[0].axis_i"), Vec3(0, 0, 1));
  EXPECT_DOUBLE_EQ(s.getDouble("controller.schedule[0].rate"), 0.01);
}

TEST(Scenario, ProcessEntriesMayBeReplacedOrAdded) {
  const Scenario s = Scenario::loadText(
      "processes:\n  controller: {command: [my-fsw, --fast]}\n  monitor: {command: "
      "[attsim-monitor]}\n",
      "p.yaml");
  EXPECT_EQ(s.getStringList("processes.controller.command"),
            (std::vector<std::string>{"my-fsw", "--fast"}));
  EXPECT_EQ(s.getString("processes.controller.restart"), "on-failure");
  EXPECT_EQ(s.getString("processes.monitor.restart"), "on-failure");
  EXPECT_TRUE(s.getBool("processes.monitor.enabled"));
  EXPECT_EQ(s.getInt("processes.monitor.max_restarts"), 3);
  EXPECT_TRUE(mentions(loadError("processes: {extra: {enabled: true}}"),
                       {"'processes.extra.command'", "required"}));
  EXPECT_TRUE(mentions(loadError("processes: {gyro: {restart: sometimes}}"),
                       {"'processes.gyro.restart'", "on-failure | always | never"}));
}

TEST(Scenario, YamlSyntaxErrorNamesFileLineAndColumn) {
  TempFile file("run:\n  duration: 600\n  clock: [lockstep\nsensors: {}\n", "broken.yaml");
  try {
    Scenario::load(file.path(), {});
    FAIL() << "syntax error accepted";
  } catch (const ScenarioError& e) {
    const std::string message = e.what();
    // yaml-cpp notices the unclosed flow list on a later line; the message must say which.
    EXPECT_NE(message.find(file.path() + ":"), std::string::npos) << message;
    EXPECT_NE(message.find("YAML syntax error"), std::string::npos) << message;
    int line = 0, column = 0;
    ASSERT_EQ(std::sscanf(message.c_str() + file.path().size(), ":%d:%d:", &line, &column), 2)
        << message;
    EXPECT_GE(line, 3) << message;
    EXPECT_LE(line, 4) << message;
    EXPECT_GE(column, 1);
  }
  const std::string tab_error = loadError("run:\n  duration: 1\n    clock: x\n");
  EXPECT_TRUE(mentions(tab_error, {"scenario.yaml:3:", "YAML syntax error"}));
}

TEST(Scenario, MissingFileIsAnError) {
  try {
    Scenario::load("/nonexistent/dir/none.yaml", {});
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_TRUE(mentions(e.what(), {"/nonexistent/dir/none.yaml", "cannot open"}));
  }
}

TEST(Scenario, DatasheetUnitsConvertToSi) {
  // 0.15 deg/√h: √h = 60 √s, so σ_v = 0.15·π/180/60 rad/√s.
  const Scenario s = Scenario::loadText(
      "sensors:\n  gyro:\n    arw_deg_per_sqrt_hr: 0.15\n    rrw_deg_per_hr_per_sqrt_hr: 0.02\n"
      "    bias_instability_deg_per_hr: 0.5\n    initial_bias_deg_per_hr: [1, -2, 3]\n",
      "datasheet.yaml");
  const double arw_expected = 0.15 * M_PI / 180.0 / 60.0;
  const double rrw_expected = 0.02 * M_PI / 180.0 / std::pow(3600.0, 1.5);
  const double bias_expected = 0.5 * M_PI / 180.0 / 3600.0;
  EXPECT_NEAR(s.getDouble("sensors.gyro.arw"), arw_expected,
              kConversionRelTolerance * arw_expected);
  EXPECT_NEAR(s.getDouble("sensors.gyro.rrw"), rrw_expected,
              kConversionRelTolerance * rrw_expected);
  EXPECT_NEAR(s.getDouble("sensors.gyro.bias_instability"), bias_expected,
              kConversionRelTolerance * bias_expected);
  const Vec3 bias = s.getVec3("sensors.gyro.initial_bias_b");
  EXPECT_NEAR(bias.y(), -2.0 * M_PI / 180.0 / 3600.0, kConversionRelTolerance * 1e-5);
  EXPECT_NEAR(bias.z(), 3.0 * M_PI / 180.0 / 3600.0, kConversionRelTolerance * 1e-5);
  // The resolved scenario holds SI keys only; the helper returns the same value.
  EXPECT_FALSE(s.has("sensors.gyro.arw_deg_per_sqrt_hr"));
  EXPECT_EQ(s.getSiOrDatasheet("sensors.gyro", "arw", "arw_deg_per_sqrt_hr",
                               units::kDegPerSqrtHrToRadPerSqrtS),
            s.getDouble("sensors.gyro.arw"));
  // --set with a data-sheet key works the same way and replaces a file's SI value.
  const Scenario t = Scenario::loadText("sensors: {gyro: {arw: 1e-6}}", "si.yaml",
                                        {"sensors.gyro.arw_deg_per_sqrt_hr=0.15"});
  EXPECT_NEAR(t.getDouble("sensors.gyro.arw"), arw_expected,
              kConversionRelTolerance * arw_expected);
}

TEST(Scenario, SiAndDatasheetKeyTogetherAreAnError) {
  EXPECT_TRUE(mentions(
      loadError("sensors: {gyro: {arw: 3e-7, arw_deg_per_sqrt_hr: 0.1}}"),
      {"scenario.yaml", "'sensors.gyro.arw_deg_per_sqrt_hr'", "'sensors.gyro.arw'", "both"}));
  EXPECT_TRUE(mentions(loadError("sensors: {gyro: {initial_bias_deg_per_hr: [1, 2]}}"),
                       {"'sensors.gyro.initial_bias_deg_per_hr'", "3 numbers"}));
  EXPECT_TRUE(mentions(loadError("sensors: {gyro: {arw_deg_per_sqrt_hr: -0.1}}"),
                       {"'sensors.gyro.arw'", ">= 0"}));
}

TEST(Scenario, GettersNameTheKeyOnMisuse) {
  const Scenario s = Scenario::load("", {});
  EXPECT_THROW(s.getDouble("run.clock"), ScenarioError);
  EXPECT_THROW(s.getVec3("spacecraft.initial.q_ib"), ScenarioError);
  EXPECT_THROW(s.getInt("run.duration"), ScenarioError);
  try {
    s.getDouble("sensors.gyro.nothing");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_TRUE(mentions(e.what(), {"'sensors.gyro.nothing'", "not in the scenario"}));
  }
  EXPECT_FALSE(s.has("sensors.gyro.nothing"));
  EXPECT_TRUE(s.has("controller.schedule[3]"));
  const YAML::Node wheels = s.node("spacecraft.wheels");
  EXPECT_TRUE(wheels.IsSequence());
  EXPECT_EQ(wheels.size(), 4u);
}

TEST(Scenario, ToYamlRoundTripsExactly) {
  // Values that need all 17 digits, normalised quaternions and converted units must survive.
  const Scenario s = Scenario::loadText(
      "spacecraft: {initial: {q_ib: [0.1, 0.2, 0.3, 0.927361849549570]}}\n"
      "sensors: {gyro: {arw_deg_per_sqrt_hr: 0.15}}\n",
      "round.yaml",
      {"run.duration=0.1", "run.prefix=SC1_", "orbit.raan_deg=0.30000000000000004",
       "processes.monitor={command: [attsim-monitor, --verbose]}", "run.lcm_url="});
  const std::string text = s.toYaml();
  TempFile file(text, "resolved.yaml");
  const Scenario again = Scenario::load(file.path(), {});
  EXPECT_EQ(again.toYaml(), text);
  EXPECT_EQ(again.getDouble("sensors.gyro.arw"), s.getDouble("sensors.gyro.arw"));
  EXPECT_EQ(again.getDouble("orbit.raan_deg"), 0.30000000000000004);
  EXPECT_EQ(again.getQuaternion("spacecraft.initial.q_ib").coeffs(),
            s.getQuaternion("spacecraft.initial.q_ib").coeffs());
  EXPECT_EQ(again.getString("run.prefix"), "SC1_");
  EXPECT_EQ(again.getString("run.lcm_url"), "");
  EXPECT_EQ(again.getStringList("processes.monitor.command"),
            (std::vector<std::string>{"attsim-monitor", "--verbose"}));
  EXPECT_EQ(again.getMat3("spacecraft.inertia"), s.getMat3("spacecraft.inertia"));
  EXPECT_EQ(again.getDouble("run.duration"), 0.1);  // exact: text written with 17 digits
}

TEST(Scenario, ExampleScenariosLoad) {
  for (const char* name : {"slew_only.yaml", "datasheet_mems_gyro.yaml", "no_controller.yaml"}) {
    const std::string path = std::string(ATTSIM_SCENARIO_DIR) + "/" + name;
    EXPECT_NO_THROW(Scenario::load(path, {})) << path;
  }
}

}  // namespace
}  // namespace attsim
