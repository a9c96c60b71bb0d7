// attsim report: a short real run (every process, lockstep, inside the test's private network
// namespace) gives every plot as a valid PNG and a report.html that shows them; the gyro Allan
// deviation read off the run matches the configured angle random walk; a log with channels
// missing gives notes instead of plots, never a crash.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "core/network_namespace.hpp"
#include "core/quaternion.hpp"
#include "core/scenario.hpp"
#include "logger/log_file.hpp"
#include "tests/support/child_process.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/report_builder.hpp"

namespace fs = std::filesystem;

namespace {

// A plot of this project is several curves with axes and labels: pngcairo makes tens of kB.
// An empty or error image would be far smaller.
constexpr std::uintmax_t kMinPlotBytes = 8 * 1024;
// Sane image sizes for a report page (the scripts ask for 1000-1100 x 600-900).
constexpr std::uint32_t kMinPixels = 400;
constexpr std::uint32_t kMaxPixels = 4000;
// Run length: 20 s of sim time gives 2000 gyro samples, enough for the Allan checks below.
constexpr double kRunDurationS = 20.0;
// Overlapping Allan deviation at cluster size m from N samples has a relative standard error of
// about 1/sqrt(2 (N/m - 1)) for white noise (IEEE 952 annex C): 1.6 % at m = 1 and 5 % at m = 10
// with N = 2000. 4 standard errors of the m = 1 figure, and of the m <= 10 ones:
constexpr double kAllanTolAtTau0 = 0.07;
constexpr double kAllanTolUpTo10Tau0 = 0.20;
// A consistent filter has 99.7 % of errors inside 3 sigma per axis; 20 s of strongly correlated
// samples from one run is a weak statistic, so only a gross inconsistency fails.
constexpr double kMinFractionInside3Sigma = 0.9;
// A screenshot of the rendered page with seven images: far above an empty white page.
constexpr std::uintmax_t kMinScreenshotBytes = 100 * 1024;

using attsim_test::readFile;

std::uint32_t bigEndian32(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
  return v;
}

// PNG signature, then the IHDR chunk first with width and height (PNG spec §5.2, §11.2.2).
void expectValidPng(const fs::path& path, std::uintmax_t min_bytes) {
  ASSERT_TRUE(fs::exists(path)) << path;
  const std::string bytes = readFile(path);
  EXPECT_GE(bytes.size(), min_bytes) << path;
  ASSERT_GE(bytes.size(), 24u) << path;
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << path;
  EXPECT_EQ(bytes.substr(12, 4), "IHDR") << path;
  const std::uint32_t width = bigEndian32(bytes, 16);
  const std::uint32_t height = bigEndian32(bytes, 20);
  EXPECT_GE(width, kMinPixels) << path;
  EXPECT_LE(width, kMaxPixels) << path;
  EXPECT_GE(height, kMinPixels) << path;
  EXPECT_LE(height, kMaxPixels) << path;
}

// Runs argv with stdout/stderr to log; exit code, 128 + signal, or -1 after timeout.
using attsim_test::runChild;

fs::path freshDir(const std::string& name) {
  return attsim_test::freshTempDir("attsim_report_" + name + "_");
}

class ReportFromRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    attsim::requirePrivateNetworkNamespaceOrExit("report_tests (ReportFromRun)");
    // In the build tree, so the run stays there for a look after a failure.
    work_ = fs::current_path() / "report_test_run";
    fs::remove_all(work_);
    fs::create_directories(work_);
    run_dir_ = work_ / "run";
    run_status_ = runChild({ATTSIM_BINARY, "run", "--duration", std::to_string(kRunDurationS),
                              "--out", run_dir_.string(), "--progress", "none"},
                             work_ / "run.out", 150.0);
    if (run_status_ != 0) return;
    report_status_ = runChild({ATTSIM_BINARY, "report", run_dir_.string()},
                                work_ / "report.out", 60.0);
  }
  void SetUp() override {
    ASSERT_EQ(run_status_, 0) << readFile(work_ / "run.out");
    ASSERT_EQ(report_status_, 0) << readFile(work_ / "report.out");
  }

  static fs::path work_;
  static fs::path run_dir_;
  static int run_status_;
  static int report_status_;
};
fs::path ReportFromRun::work_;
fs::path ReportFromRun::run_dir_;
int ReportFromRun::run_status_ = -1;
int ReportFromRun::report_status_ = -1;

const std::vector<std::string> kAllPlots = {"pointing_error", "estimation_error", "body_rates",
                                            "torques",        "wheel_speeds",     "gyro_allan",
                                            "message_rates"};

TEST_F(ReportFromRun, EveryPlotIsAValidPngAndTheHtmlShowsThemAll) {
  const std::string html = readFile(run_dir_ / "report.html");
  ASSERT_FALSE(html.empty());
  for (const std::string& name : kAllPlots) {
    SCOPED_TRACE(name);
    expectValidPng(run_dir_ / "report" / (name + ".png"), kMinPlotBytes);
    EXPECT_TRUE(fs::exists(run_dir_ / "report" / (name + ".gp")));
    EXPECT_TRUE(fs::exists(run_dir_ / "report" / (name + ".dat")));
    EXPECT_NE(html.find("src=\"report/" + name + ".png\""), std::string::npos);
  }
  EXPECT_EQ(html.find("class=\"note\">skipped"), std::string::npos) << "a full run must skip no plot";
  // the summary figures of summary.json are shown
  EXPECT_NE(html.find("pointing_error_deg"), std::string::npos);
}

TEST_F(ReportFromRun, GyroAllanDeviationFollowsTheConfiguredAngleRandomWalk) {
  const attsim::tools::ReportResult result = attsim::tools::buildReport(run_dir_.string());
  const attsim::tools::ReportFigures& f = result.figures;
  ASSERT_GT(f.gyro_arw, 0.0);
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(axis);
    ASSERT_FALSE(f.gyro_allan[axis].empty());
    const attsim::AllanPoint& first = f.gyro_allan[axis].front();
    EXPECT_EQ(first.cluster_size, 1u);
    // white rate noise: sigma(tau) = sigma_v / sqrt(tau)
    const double expected0 = f.gyro_arw / std::sqrt(first.tau_s);
    EXPECT_NEAR(first.deviation / expected0, 1.0, kAllanTolAtTau0)
        << "tau " << first.tau_s << " adev " << first.deviation << " expected " << expected0;
    for (const attsim::AllanPoint& p : f.gyro_allan[axis]) {
      if (p.cluster_size > 10) break;
      const double expected = f.gyro_arw / std::sqrt(p.tau_s);
      EXPECT_NEAR(p.deviation / expected, 1.0, kAllanTolUpTo10Tau0) << "tau " << p.tau_s;
    }
  }
}

TEST_F(ReportFromRun, EstimationErrorStaysInsideTheEstimatorsThreeSigma) {
  const attsim::tools::ReportResult result = attsim::tools::buildReport(run_dir_.string());
  const attsim::tools::ReportFigures& f = result.figures;
  ASSERT_GT(f.estimate_samples, 0u);
  EXPECT_GT(f.pointing_samples, 0u);
  const double fraction =
      static_cast<double>(f.estimate_inside_3sigma) / static_cast<double>(f.estimate_samples);
  EXPECT_GE(fraction, kMinFractionInside3Sigma)
      << f.estimate_inside_3sigma << " of " << f.estimate_samples;
}

// Headless chromium renders the page with its images (presence, not pixels).
TEST_F(ReportFromRun, HeadlessChromiumRendersTheReport) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed";
  }
  const fs::path shot = work_ / "report_screenshot.png";
  const fs::path profile = work_ / "chromium-profile";
  const int status = runChild(
      {"chromium", "--headless", "--no-sandbox", "--disable-gpu", "--user-data-dir=" + profile.string(),
       "--screenshot=" + shot.string(), "--window-size=1200,3000",
       "file://" + fs::absolute(run_dir_ / "report.html").string()},
      work_ / "chromium.out", 90.0);
  ASSERT_EQ(status, 0) << readFile(work_ / "chromium.out");
  expectValidPng(shot, kMinScreenshotBytes);
}

// A log of torque-free dynamics only (no sensors, no controller): the plots that need the other
// channels are skipped with a note naming the channel; the rest are drawn.
TEST(ReportMissingChannels, LogWithOnlyTruthSkipsThePlotsItCannotDrawWithANote) {
  const fs::path dir = freshDir("truth_only");
  const attsim::Scenario scenario = attsim::Scenario::load("");
  {
    std::ofstream out(dir / "scenario.yaml");
    out << scenario.toYaml();
  }
  {
    attsim::logger::LogFileWriter writer((dir / "log.lcm").string(), 0);
    constexpr int kWheels = 4;
    constexpr double kRate = 0.01;  // [rad/s] constant body rate about x
    for (int k = 0; k <= 200; ++k) {
      attsim::attitude_truth_t truth{};
      truth.header.sim_utime = k * 10000;
      truth.header.seq = k;
      truth.header.publisher_id = 1;
      const double t = k * 0.01;
      const attsim::Quaternion q =
          attsim::Quaternion::fromAxisAngle(attsim::Vec3::UnitX(), kRate * t);
      q.toArray(truth.q_ib);
      truth.omega_b[0] = kRate;
      truth.theta_b[0] = kRate * t;
      truth.num_wheels = kWheels;
      truth.wheel_speed.assign(kWheels, 10.0 + k * 0.1);
      truth.wheel_torque.assign(kWheels, 0.0);
      std::vector<std::uint8_t> buffer(static_cast<std::size_t>(truth.getEncodedSize()));
      truth.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
      writer.write("ATT_TRUTH", buffer.data(), static_cast<std::int64_t>(buffer.size()),
                   1'700'000'000'000'000 + k * 10000);
    }
  }
  const attsim::tools::ReportResult result = attsim::tools::buildReport(dir.string());
  const std::string html = readFile(dir / "report.html");
  for (const attsim::tools::ReportPlot& plot : result.plots) {
    SCOPED_TRACE(plot.name);
    const bool needs_more = plot.name == "pointing_error" || plot.name == "estimation_error" ||
                            plot.name == "torques" || plot.name == "gyro_allan";
    EXPECT_EQ(plot.drawn, !needs_more);
    if (needs_more) {
      EXPECT_NE(plot.note.find("skipped: no "), std::string::npos) << plot.note;
      EXPECT_NE(html.find(plot.note), std::string::npos);
      EXPECT_EQ(html.find("report/" + plot.name + ".png"), std::string::npos);
    } else {
      expectValidPng(dir / "report" / (plot.name + ".png"), kMinPlotBytes);
      EXPECT_NE(html.find("report/" + plot.name + ".png"), std::string::npos);
    }
  }
  EXPECT_NE(html.find("No summary.json"), std::string::npos);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

TEST(ReportMissingChannels, RunDirectoryWithoutALogIsAnErrorNotACrash) {
  const fs::path dir = freshDir("empty");
  EXPECT_THROW(attsim::tools::buildReport(dir.string()), std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
