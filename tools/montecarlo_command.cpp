// attsim montecarlo [SCENARIO] --runs N ... and attsim montecarlo merge CSV... (issue 9 item 3).
// The campaign logic is tools/montecarlo.{hpp,cpp}; this file is the CLI only.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>

#include "core/scenario.hpp"
#include "tools/commands.hpp"
#include "tools/montecarlo.hpp"

namespace attsim::tools {

namespace {

struct MonteCarloCliOptions {
  std::string scenario_file;
  std::vector<std::string> sets;
  std::vector<std::string> vary;
  int runs = 0;
  int threads = 1;
  std::optional<std::uint64_t> seed;
  std::string shard = "0/1";
  std::string out_dir = ".";
  std::optional<double> duration_s;
  double settle_threshold_deg = 0.1;
  double window_start_s = 0.0;
  double window_end_s = 1e300;
  std::vector<std::string> merge_inputs;
  std::string merge_out;
};

std::string csvFileName(const montecarlo::CampaignConfig& c) {
  if (c.shard_count == 1) return "montecarlo.csv";
  return "montecarlo.shard-" + std::to_string(c.shard_index) + "-of-" +
         std::to_string(c.shard_count) + ".csv";
}

int runMonteCarlo(const MonteCarloCliOptions& o) {
  using namespace montecarlo;
  CampaignConfig config;
  try {
    config.scenario_file = o.scenario_file;
    config.sets = o.sets;
    config.runs = o.runs;
    config.threads = o.threads;
    config.duration_s = o.duration_s;
    config.settle_threshold_rad = o.settle_threshold_deg * M_PI / 180.0;
    config.window_start_s = o.window_start_s;
    config.window_end_s = o.window_end_s;
    for (const std::string& v : o.vary) config.vary.push_back(parseVarySpec(v));
    std::smatch m;
    static const std::regex kShard(R"(^(\d+)/(\d+)$)");
    if (!std::regex_match(o.shard, m, kShard)) {
      throw MonteCarloError("--shard '" + o.shard + "': expected K/N, e.g. 3/10");
    }
    config.shard_index = std::stoi(m[1]);
    config.shard_count = std::stoi(m[2]);
    // Default base seed: the scenario's run.seed.
    config.seed = o.seed ? *o.seed
                         : static_cast<std::uint64_t>(
                               Scenario::load(o.scenario_file, o.sets).getInt("run.seed"));
    config.validate();
  } catch (const ScenarioError& e) {
    std::cerr << "attsim montecarlo: " << e.what() << "\n";
    return kConfigErrorExitCode;
  } catch (const std::exception& e) {
    std::cerr << "attsim montecarlo: " << e.what() << "\n";
    return kConfigErrorExitCode;
  }

  const auto start = std::chrono::steady_clock::now();
  std::vector<RunResult> results;
  try {
    results = runCampaign(config);
  } catch (const std::exception& e) {
    std::cerr << "attsim montecarlo: " << e.what() << "\n";
    return kConfigErrorExitCode;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  const std::filesystem::path csv_path = std::filesystem::path(o.out_dir) / csvFileName(config);
  {
    std::ofstream out(csv_path, std::ios::binary | std::ios::trunc);
    out << toCsv(config, results);
    if (!out) {
      std::cerr << "attsim montecarlo: cannot write " << csv_path.string() << "\n";
      return 1;
    }
  }
  double sim_s = 0.0;
  for (const RunResult& r : results) sim_s += r.sim_seconds;
  std::cout << "attsim montecarlo: base seed " << config.seed << ", shard " << config.shard_index
            << "/" << config.shard_count << ", " << config.threads << " thread(s)\n"
            << summaryTable(results);
  std::cout << "wall " << wall_s << " s, " << sim_s << " s simulated ("
            << (wall_s > 0 ? sim_s / wall_s : 0.0) << "x real time over all threads)\n"
            << "per-run results: " << csv_path.string() << "\n";
  for (const RunResult& r : results) {
    if (!r.ok) {
      std::cerr << "attsim montecarlo: run " << r.index << " failed: " << r.error << "\n";
    }
  }
  return 0;
}

int runMerge(const MonteCarloCliOptions& o) {
  try {
    std::vector<std::string> texts;
    for (const std::string& path : o.merge_inputs) {
      std::ifstream in(path, std::ios::binary);
      if (!in) throw montecarlo::MonteCarloError("merge: cannot read " + path);
      std::ostringstream text;
      text << in.rdbuf();
      texts.push_back(text.str());
    }
    const std::string merged = montecarlo::mergeCsv(texts);
    if (o.merge_out.empty()) {
      std::cout << merged;
    } else {
      std::ofstream out(o.merge_out, std::ios::binary | std::ios::trunc);
      out << merged;
      if (!out) throw montecarlo::MonteCarloError("merge: cannot write " + o.merge_out);
    }
  } catch (const std::exception& e) {
    std::cerr << "attsim montecarlo " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

void addMonteCarloCommands(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<MonteCarloCliOptions>();
  CLI::App* mc = app.add_subcommand(
      "montecarlo",
      "Monte Carlo campaign of in-process runs (no LCM): run i uses run.seed = S + i and draws "
      "the --vary keys from its own stream; prints p50/p95/max of the metrics and writes one CSV "
      "row per run");
  mc->add_option("scenario", o->scenario_file,
                 "scenario YAML file (default: the embedded default scenario)")
      ->check(CLI::ExistingFile);
  mc->add_option("--runs", o->runs, "number of runs in the whole campaign")
      ->check(CLI::PositiveNumber);
  mc->add_option("--threads", o->threads, "worker threads (results do not depend on it)")
      ->check(CLI::PositiveNumber);
  mc->add_option("--seed", o->seed, "base seed S (default: the scenario's run.seed)");
  mc->add_option("--vary", o->vary,
                 "vary a real scenario key per run: key=normal(mu,sigma) or key=uniform(a,b) "
                 "(repeatable; draw order = option order)")
      ->allow_extra_args(false);
  mc->add_option("--set", o->sets, "override a scenario key for every run: key=value (repeatable)")
      ->allow_extra_args(false);
  mc->add_option("--shard", o->shard,
                 "K/N: run only the run indices i with i % N == K (merge the shards' CSVs with "
                 "`attsim montecarlo merge`)");
  mc->add_option("--out", o->out_dir,
                 "directory for montecarlo.csv (montecarlo.shard-K-of-N.csv for a shard)");
  mc->add_option("--duration", o->duration_s, "simulation time per run [s] (run.duration)")
      ->check(CLI::NonNegativeNumber);
  mc->add_option("--settle-threshold-deg", o->settle_threshold_deg,
                 "pointing error band [deg] for the settle time")
      ->check(CLI::PositiveNumber);

  mc->add_option("--window-start", o->window_start_s,
                 "statistics (pointing, estimation, NEES) from this sim time [s] (default 0)");
  mc->add_option("--window-end", o->window_end_s,
                 "statistics up to this sim time [s] (default: the end of the run)");

  CLI::App* merge = mc->add_subcommand(
      "merge", "combine shard CSVs into the CSV of the whole campaign (sorted by run index)");
  merge->add_option("csv", o->merge_inputs, "shard CSV files")
      ->required()
      ->check(CLI::ExistingFile);
  merge->add_option("-o,--output", o->merge_out, "output file (default: standard output)");
  merge->callback([o, exit_code] { *exit_code = runMerge(*o); });

  mc->callback([o, merge, exit_code] {
    if (merge->parsed()) return;
    if (o->runs < 1) {
      std::cerr << "attsim montecarlo: --runs N is required\n";
      *exit_code = kConfigErrorExitCode;
      return;
    }
    *exit_code = runMonteCarlo(*o);
  });
}

}  // namespace attsim::tools
