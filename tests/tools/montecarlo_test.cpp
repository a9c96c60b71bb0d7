// attsim montecarlo: campaign reproducibility (a run alone = the same run in a campaign, any
// thread count, any shard), merge = unsharded bytes, and the statistics of the varied draws.
#include "tools/montecarlo.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim::montecarlo {
namespace {

// Short hold runs with the star tracker clear of the Earth (orbit phase 270°, as the closed-loop
// tests), so every metric (pointing, settle, NEES) is defined. 30 s keeps a run ~0.1 s.
CampaignConfig holdCampaign(int runs) {
  CampaignConfig c;
  c.runs = runs;
  c.seed = 40;
  c.duration_s = 30.0;
  c.sets = {"spacecraft.initial.omega_b=[0.001, -0.0005, 0.0002]", "orbit.phase_deg=270",
            "controller.schedule=[{at: 0, verb: hold, q_ib: [0, 0, 0, 1]}]"};
  c.vary = {parseVarySpec("sensors.star_tracker.sigma_cross_arcsec=uniform(2,8)"),
            parseVarySpec("controller.gains.natural_frequency=normal(0.5, 0.05)")};
  return c;
}

TEST(MonteCarloVary, ParsesNormalAndUniformAndRejectsMalformedSpecs) {
  const VarySpec n = parseVarySpec("sensors.gyro.arw=normal(3e-7, 1e-8)");
  EXPECT_EQ(n.key, "sensors.gyro.arw");
  EXPECT_EQ(n.distribution, VarySpec::Distribution::kNormal);
  EXPECT_EQ(n.a, 3e-7);
  EXPECT_EQ(n.b, 1e-8);
  const VarySpec u = parseVarySpec("orbit.phase_deg=uniform(-10,10)");
  EXPECT_EQ(u.distribution, VarySpec::Distribution::kUniform);
  EXPECT_EQ(u.a, -10.0);
  EXPECT_EQ(u.b, 10.0);
  for (const char* bad : {"a.b=normal(1)", "a.b=gauss(0,1)", "a.b=normal(0,-1)", "a.b=uniform(2,1)",
                          "a.b=uniform(x,1)", "normal(0,1)", "a.b=normal(nan,1)"}) {
    EXPECT_THROW(parseVarySpec(bad), MonteCarloError) << bad;
  }
}

// The draws of run i come from their own stream: over many runs they have the distribution's
// moments (sample mean within 5 standard errors) and stay inside uniform bounds.
TEST(MonteCarloVary, DrawsOverRunsHaveTheRequestedMeanAndSpread) {
  CampaignConfig c;
  c.seed = 7;
  c.vary = {parseVarySpec("x.a=normal(2.0, 0.5)"), parseVarySpec("x.b=uniform(-1, 3)")};
  constexpr int kRuns = 4000;
  constexpr double kStandardErrors = 5.0;  // false-failure odds ~1e-6 per moment
  double sum_n = 0, sum_n2 = 0, sum_u = 0, min_u = 1e9, max_u = -1e9;
  for (int i = 0; i < kRuns; ++i) {
    std::vector<double> v;
    runSets(c, i, &v);
    ASSERT_EQ(v.size(), 2u);
    sum_n += v[0];
    sum_n2 += v[0] * v[0];
    sum_u += v[1];
    min_u = std::min(min_u, v[1]);
    max_u = std::max(max_u, v[1]);
  }
  const double mean_n = sum_n / kRuns;
  const double var_n = sum_n2 / kRuns - mean_n * mean_n;
  EXPECT_NEAR(mean_n, 2.0, kStandardErrors * 0.5 / std::sqrt(kRuns));
  // var of the sample variance of a normal: 2σ⁴/(N-1)
  EXPECT_NEAR(var_n, 0.25, kStandardErrors * std::sqrt(2.0 * std::pow(0.5, 4) / (kRuns - 1)));
  const double uniform_sigma = 4.0 / std::sqrt(12.0);
  EXPECT_NEAR(sum_u / kRuns, 1.0, kStandardErrors * uniform_sigma / std::sqrt(kRuns));
  EXPECT_GE(min_u, -1.0);
  EXPECT_LT(max_u, 3.0);
  // Different runs draw different values; the same run draws the same ones.
  std::vector<double> a, b, a2;
  runSets(c, 1, &a);
  runSets(c, 2, &b);
  runSets(c, 1, &a2);
  EXPECT_NE(a, b);
  EXPECT_EQ(a, a2);
}

TEST(MonteCarloCampaign, EachRunEqualsTheSameSeedRunAlone) {
  const CampaignConfig c = holdCampaign(3);
  const std::vector<RunResult> results = runCampaign(c);
  ASSERT_EQ(results.size(), 3u);
  for (const RunResult& r : results) {
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.seed, c.seed + static_cast<std::uint64_t>(r.index));
    // The run alone: the user's --set list plus the run's seed, duration and drawn values, as
    // one would type them from the CSV row.
    std::vector<std::string> sets = c.sets;
    sets.push_back("run.seed=" + std::to_string(r.seed));
    sets.push_back("run.duration=30");
    sets.push_back("sensors.star_tracker.sigma_cross_arcsec=" + formatDouble(r.varied[0]));
    sets.push_back("controller.gains.natural_frequency=" + formatDouble(r.varied[1]));
    const InProcessResult alone = runInProcess(Scenario::load("", sets));
    EXPECT_EQ(alone.summary.pointing_rms_b.norm(), r.pointing_rms_rad);
    EXPECT_EQ(alone.summary.pointing_max_rad, r.pointing_max_rad);
    EXPECT_EQ(alone.summary.estimation_rms_b.norm(), r.estimation_rms_rad);
    EXPECT_EQ(alone.summary.mean_nees, r.mean_nees);
    EXPECT_EQ(alone.summary.final_rate_rad_s, r.final_rate_rad_s);
    // and runOne of that index alone gives the same CSV row.
    EXPECT_EQ(csvRow(runOne(c, r.index)), csvRow(r));
    // Hold from a small rate: the error settles into the 0.1° band within the run.
    EXPECT_FALSE(std::isnan(r.settle_time_s));
    EXPECT_LT(r.settle_time_s, 30.0);
  }
  EXPECT_NE(results[0].pointing_rms_rad, results[1].pointing_rms_rad);  // independent seeds
}

TEST(MonteCarloCampaign, CsvDoesNotDependOnTheThreadCount) {
  CampaignConfig c = holdCampaign(4);
  c.threads = 1;
  const std::string one = toCsv(c, runCampaign(c));
  c.threads = 2;
  const std::string two = toCsv(c, runCampaign(c));
  EXPECT_EQ(one, two);
  EXPECT_EQ(std::count(one.begin(), one.end(), '\n'), 5);  // header + 4 rows
}

TEST(MonteCarloCampaign, MergedShardsEqualTheUnshardedCsvByteForByte) {
  CampaignConfig c = holdCampaign(5);
  const std::string whole = toCsv(c, runCampaign(c));
  std::vector<std::string> shards;
  for (int k : {2, 0, 1}) {  // any order of shard files
    CampaignConfig s = c;
    s.shard_index = k;
    s.shard_count = 3;
    shards.push_back(toCsv(s, runCampaign(s)));
  }
  EXPECT_EQ(mergeCsv(shards), whole);
  // A shard given twice or a shard of another campaign is refused.
  EXPECT_THROW(mergeCsv({shards[0], shards[0]}), MonteCarloError);
  CampaignConfig other = c;
  other.vary.pop_back();
  EXPECT_THROW(mergeCsv({shards[0], toCsv(other, {})}), MonteCarloError);
}

// Statistics over a window that leaves out the initial rate transient: no larger than over the
// whole run (the maximum over a subset cannot exceed the maximum over the set).
TEST(MonteCarloCampaign, WindowLeavesOutTheTransient) {
  CampaignConfig whole = holdCampaign(1);
  CampaignConfig late = whole;
  late.window_start_s = 20.0;
  const RunResult a = runCampaign(whole).at(0);
  const RunResult b = runCampaign(late).at(0);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_LE(b.pointing_max_rad, a.pointing_max_rad);
  EXPECT_GT(b.pointing_max_rad, 0.0);
  EXPECT_EQ(a.settle_time_s, b.settle_time_s);  // settle time looks at the whole run
  late.window_end_s = 10.0;
  EXPECT_THROW(runCampaign(late), MonteCarloError);
}

TEST(MonteCarloCampaign, BadVariedKeyFailsBeforeAnyRun) {
  CampaignConfig c = holdCampaign(2);
  c.vary.push_back(parseVarySpec("sensors.gyro.no_such_key=normal(0,1)"));
  EXPECT_THROW(runCampaign(c), ScenarioError);
  c.vary.pop_back();
  // A draw the scenario rejects (negative sigma) fails that run only.
  c.vary.push_back(parseVarySpec("sensors.star_tracker.sigma_roll_arcsec=uniform(-2,-1)"));
  c.duration_s = 1.0;
  const std::vector<RunResult> results = runCampaign(c);
  ASSERT_EQ(results.size(), 2u);
  for (const RunResult& r : results) {
    EXPECT_FALSE(r.ok);
    EXPECT_NE(csvRow(r).find("error: "), std::string::npos);
  }
  c.vary.pop_back();
  c.shard_index = 3;
  c.shard_count = 3;
  EXPECT_THROW(runCampaign(c), MonteCarloError);
}

std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The CLI end to end: two shards + merge equal the unsharded CSV written by the command.
TEST(MonteCarloCommand, ShardsMergedByTheCommandEqualTheUnshardedCsv) {
  namespace fs = std::filesystem;
  const fs::path dir = attsim_test::freshTempDir("attsim_mc_test_");
  const std::string base = std::string(ATTSIM_BINARY) +
                           " montecarlo --runs 3 --duration 10 --seed 5 --threads 2"
                           " --vary 'sensors.star_tracker.sigma_cross_arcsec=uniform(2,8)'"
                           " --set orbit.phase_deg=270 ";
  ASSERT_EQ(std::system((base + "--out " + (dir / "all").string() + " > /dev/null").c_str()), 0);
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(std::system((base + "--shard " + std::to_string(k) + "/2 --out " +
                           (dir / "shards").string() + " > /dev/null")
                              .c_str()),
              0);
  }
  const fs::path merged = dir / "merged.csv";
  ASSERT_EQ(std::system((std::string(ATTSIM_BINARY) + " montecarlo merge " +
                         (dir / "shards" / "montecarlo.shard-1-of-2.csv").string() + " " +
                         (dir / "shards" / "montecarlo.shard-0-of-2.csv").string() + " -o " +
                         merged.string())
                            .c_str()),
            0);
  const std::string whole = readFile(dir / "all" / "montecarlo.csv");
  EXPECT_EQ(std::count(whole.begin(), whole.end(), '\n'), 4);
  EXPECT_EQ(readFile(merged), whole);
  // A bad --vary is a configuration error (exit 2).
  const int status = std::system(
      (std::string(ATTSIM_BINARY) + " montecarlo --runs 1 --vary 'x=normal(0,-1)' 2> /dev/null")
          .c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace attsim::montecarlo
