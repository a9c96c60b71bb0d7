// Monte Carlo campaigns over the in-process runner (issue 9 item 3): `attsim montecarlo`.
//
// Run i of a campaign with base seed S is the scenario with run.seed = S + i and each --vary key
// drawn, in the order the --vary options were given, from attsim::Random(S, "montecarlo/<i>").
// So a run depends only on (scenario, sets, S, i, vary list): it is reproducible alone (load the
// scenario with runSets(config, i) and call runInProcess), whatever the thread count or shard.
//
// Results go to a CSV with one row per run, sorted by run index, numbers printed as the shortest
// text that reads back as the same double (std::to_chars), no wall-clock column: the same
// campaign gives the same bytes, and mergeCsv() of its shards gives exactly the unsharded file.
//
// No LCM and no logging here (the CLI is tools/montecarlo_command.cpp).
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace attsim::montecarlo {

class MonteCarloError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One --vary option: key=normal(mu,sigma) or key=uniform(a,b).
struct VarySpec {
  enum class Distribution { kNormal, kUniform };
  std::string key;  // dotted scenario path of a real-valued key
  Distribution distribution = Distribution::kNormal;
  double a = 0.0;  // normal: mean;  uniform: low
  double b = 0.0;  // normal: sigma; uniform: high
};
// Throws MonteCarloError naming the text for a malformed spec, sigma < 0 or a > b.
VarySpec parseVarySpec(const std::string& text);

struct CampaignConfig {
  std::string scenario_file;         // "" = embedded default
  std::vector<std::string> sets;     // --set overrides applied before the per-run ones
  int runs = 1;                      // [-] runs in the whole campaign (indices 0..runs-1)
  int threads = 1;                   // [-] worker threads
  std::uint64_t seed = 1;            // [-] base seed S
  std::vector<VarySpec> vary;        // draw order = this order
  int shard_index = 0;               // [-] K of --shard K/N: run the indices with i % N == K
  int shard_count = 1;               // [-] N
  std::optional<double> duration_s;  // [s] overrides run.duration
  // [s] pointing/estimation/NEES statistics use the control instants in [start, end] (the settle
  // time always looks at the whole run)
  double window_start_s = 0.0;
  double window_end_s = 1e300;
  double settle_threshold_rad = 1.7453292519943295e-3;  // [rad] settle band (0.1 deg)
  void validate() const;                                // throws MonteCarloError
};

// The run's metrics. Pointing uses every control instant with an attitude reference, NEES every
// instant with an initialised estimator (InProcessSummary).
struct RunResult {
  int index = 0;               // [-] run index i
  std::uint64_t seed = 0;      // [-] run.seed = S + i
  std::vector<double> varied;  // drawn values, in CampaignConfig::vary order
  bool ok = false;             // false: the scenario was rejected (error says why)
  std::string error;
  double pointing_rms_rad = 0.0;  // [rad] |per-axis RMS| of the pointing error
  double pointing_max_rad = 0.0;  // [rad] max |δθ|
  // [s] first control instant from which |δθ| stays inside the settle band to the end of the
  // run (the last reference change the controller makes, e.g. a slew end, counts); NaN if the
  // error is outside the band at the end of the run or there is no reference.
  double settle_time_s = 0.0;
  double estimation_rms_rad = 0.0;      // [rad] |per-axis RMS| of the estimation error
  double mean_nees = 0.0;               // [-] mean 6-state NEES (expected 6 for a consistent MEKF)
  double fraction_within_3sigma = 0.0;  // [-]
  double final_rate_rad_s = 0.0;        // [rad/s]
  double wall_seconds = 0.0;            // [s] not in the CSV (not reproducible)
  double sim_seconds = 0.0;             // [s] not in the CSV
};

// The --set strings of run i after config.sets: run.seed, run.duration (if given), varied keys.
std::vector<std::string> runSets(const CampaignConfig& config, int index,
                                 std::vector<double>* varied = nullptr);
// Runs one run (any index, shard or not). Never throws for a bad varied value: ok = false.
RunResult runOne(const CampaignConfig& config, int index);
// Runs the indices of the shard on config.threads threads; results sorted by index.
// Throws MonteCarloError/ScenarioError if the base scenario (run 0's sets) does not load.
std::vector<RunResult> runCampaign(const CampaignConfig& config);

std::string csvHeader(const CampaignConfig& config);
std::string csvRow(const RunResult& result);
std::string toCsv(const CampaignConfig& config, const std::vector<RunResult>& results);
// Combines shard CSV texts (same header) into the CSV of the whole campaign, rows sorted by run
// index. Throws MonteCarloError for different headers, a malformed row or a duplicated index.
std::string mergeCsv(const std::vector<std::string>& csv_texts);

// Percentiles (nearest rank) p50/p95/max of the metrics over the ok runs, as a text table.
std::string summaryTable(const std::vector<RunResult>& results);

// Shortest text that reads back as the same double ("nan" for NaN).
std::string formatDouble(double value);

}  // namespace attsim::montecarlo
