#include "tools/montecarlo.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include "core/random.hpp"
#include "core/scenario.hpp"
#include "tools/in_process/in_process_runner.hpp"

namespace attsim::montecarlo {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// attitude_reference_t modes that carry an attitude reference (HOLD, SLEW, TRACK).
bool hasReference(std::int8_t mode) {
  return mode >= 2 && mode <= 4;
}

double settleTime(const std::vector<StepRecord>& records, double threshold_rad) {
  if (records.empty()) return kNaN;
  // Walk back from the end while the error is inside the band.
  std::size_t first_inside = records.size();
  for (std::size_t k = records.size(); k-- > 0;) {
    const StepRecord& r = records[k];
    if (!hasReference(r.mode) || r.pointing_error_b.norm() >= threshold_rad) break;
    first_inside = k;
  }
  if (first_inside == records.size()) return kNaN;
  return records[first_inside].t_s;
}

std::string sanitize(std::string text) {
  for (char& c : text) {
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ' ';
  }
  return text;
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) lines.push_back(line);
  }
  return lines;
}

// Nearest-rank percentile of sorted values, p in (0, 100].
double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const auto rank =
      static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

std::string formatDouble(double value) {
  if (std::isnan(value)) return "nan";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

VarySpec parseVarySpec(const std::string& text) {
  static const std::regex kPattern(
      R"(^\s*([A-Za-z0-9_.\[\]]+)\s*=\s*(normal|uniform)\s*\(\s*([^,\s]+)\s*,\s*([^)\s]+)\s*\)\s*$)");
  std::smatch m;
  if (!std::regex_match(text, m, kPattern)) {
    throw MonteCarloError("--vary '" + text +
                          "': expected key=normal(mu,sigma) or key=uniform(a,b)");
  }
  VarySpec spec;
  spec.key = m[1];
  spec.distribution =
      m[2] == "normal" ? VarySpec::Distribution::kNormal : VarySpec::Distribution::kUniform;
  try {
    std::size_t used_a = 0, used_b = 0;
    const std::string sa = m[3], sb = m[4];
    spec.a = std::stod(sa, &used_a);
    spec.b = std::stod(sb, &used_b);
    if (used_a != sa.size() || used_b != sb.size()) throw std::invalid_argument("trailing text");
  } catch (const std::exception&) {
    throw MonteCarloError("--vary '" + text + "': the parameters must be numbers");
  }
  if (!std::isfinite(spec.a) || !std::isfinite(spec.b)) {
    throw MonteCarloError("--vary '" + text + "': the parameters must be finite");
  }
  if (spec.distribution == VarySpec::Distribution::kNormal && spec.b < 0.0) {
    throw MonteCarloError("--vary '" + text + "': sigma must be >= 0");
  }
  if (spec.distribution == VarySpec::Distribution::kUniform && spec.a > spec.b) {
    throw MonteCarloError("--vary '" + text + "': uniform(a,b) needs a <= b");
  }
  return spec;
}

void CampaignConfig::validate() const {
  if (runs < 1) throw MonteCarloError("--runs must be >= 1");
  if (threads < 1) throw MonteCarloError("--threads must be >= 1");
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) {
    throw MonteCarloError("--shard K/N needs N >= 1 and 0 <= K < N");
  }
  if (duration_s && !(*duration_s >= 0.0 && std::isfinite(*duration_s))) {
    throw MonteCarloError("--duration must be a finite number >= 0");
  }
  if (!(window_start_s <= window_end_s)) {
    throw MonteCarloError("the statistics window needs start <= end");
  }
  if (!(settle_threshold_rad > 0.0)) throw MonteCarloError("the settle threshold must be > 0");
  for (const VarySpec& v : vary) {
    if (v.key == "run.seed" || v.key == "run.duration") {
      throw MonteCarloError("--vary " + v.key + ": set by the campaign itself");
    }
  }
}

std::vector<std::string> runSets(const CampaignConfig& config, int index,
                                 std::vector<double>* varied) {
  std::vector<std::string> sets = config.sets;
  sets.push_back("run.seed=" + std::to_string(config.seed + static_cast<std::uint64_t>(index)));
  if (config.duration_s) sets.push_back("run.duration=" + formatDouble(*config.duration_s));
  // One stream per run index, so run i draws the same values alone, in any shard or thread.
  Random rng(config.seed, "montecarlo/" + std::to_string(index));
  for (const VarySpec& v : config.vary) {
    const double value = v.distribution == VarySpec::Distribution::kNormal ? rng.normal(v.a, v.b)
                                                                           : rng.uniform(v.a, v.b);
    if (varied) varied->push_back(value);
    sets.push_back(v.key + "=" + formatDouble(value));
  }
  return sets;
}

RunResult runOne(const CampaignConfig& config, int index) {
  RunResult result;
  result.index = index;
  result.seed = config.seed + static_cast<std::uint64_t>(index);
  const std::vector<std::string> sets = runSets(config, index, &result.varied);
  try {
    const Scenario scenario = Scenario::load(config.scenario_file, sets);
    InProcessOptions options;
    options.keep_records = true;
    options.window_start_s = config.window_start_s;
    options.window_end_s = config.window_end_s;
    const InProcessResult run = runInProcess(scenario, options);
    const InProcessSummary& s = run.summary;
    result.ok = true;
    result.pointing_rms_rad = s.pointing_rms_b.norm();
    result.pointing_max_rad = s.pointing_max_rad;
    result.settle_time_s = settleTime(run.records, config.settle_threshold_rad);
    result.estimation_rms_rad = s.estimation_rms_b.norm();
    result.mean_nees = s.nees_samples > 0 ? s.mean_nees : kNaN;
    result.fraction_within_3sigma = s.fraction_within_3sigma;
    result.final_rate_rad_s = s.final_rate_rad_s;
    result.wall_seconds = run.wall_seconds;
    result.sim_seconds = run.sim_seconds;
  } catch (const std::exception& e) {
    result.ok = false;
    result.error = sanitize(e.what());
  }
  return result;
}

std::vector<RunResult> runCampaign(const CampaignConfig& config) {
  config.validate();
  // A bad base scenario or an unknown vary key fails the whole campaign before any run; a drawn
  // value the scenario rejects fails only its run (runOne).
  CampaignConfig base_config = config;
  base_config.vary.clear();
  const Scenario base = Scenario::load(config.scenario_file, runSets(base_config, 0));
  for (const VarySpec& v : config.vary) {
    if (!base.has(v.key)) throw ScenarioError("--vary " + v.key + ": no such scenario key");
    (void)base.getDouble(v.key);  // throws ScenarioError if the key is not a number
  }

  std::vector<int> indices;
  for (int i = config.shard_index; i < config.runs; i += config.shard_count) indices.push_back(i);
  std::vector<RunResult> results(indices.size());
  // Simple pool: each worker takes the next index; each result has its own slot, so the output
  // does not depend on the thread count or the finishing order.
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k = next++; k < indices.size(); k = next++) {
      results[k] = runOne(config, indices[k]);
    }
  };
  const int thread_count =
      std::max(1, std::min<int>(config.threads, static_cast<int>(indices.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < thread_count; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return results;
}

std::string csvHeader(const CampaignConfig& config) {
  std::string header = "run,seed";
  for (const VarySpec& v : config.vary) header += "," + v.key;
  header +=
      ",status,pointing_rms_rad,pointing_max_rad,settle_time_s,estimation_rms_rad,mean_nees,"
      "fraction_within_3sigma,final_rate_rad_s";
  return header;
}

std::string csvRow(const RunResult& r) {
  std::string row = std::to_string(r.index) + "," + std::to_string(r.seed);
  for (double v : r.varied) row += "," + formatDouble(v);
  if (!r.ok) return row + ",error: " + r.error + ",,,,,,,";
  row += ",ok";
  for (double v : {r.pointing_rms_rad, r.pointing_max_rad, r.settle_time_s, r.estimation_rms_rad,
                   r.mean_nees, r.fraction_within_3sigma, r.final_rate_rad_s}) {
    row += "," + formatDouble(v);
  }
  return row;
}

std::string toCsv(const CampaignConfig& config, const std::vector<RunResult>& results) {
  std::string csv = csvHeader(config) + "\n";
  for (const RunResult& r : results) csv += csvRow(r) + "\n";
  return csv;
}

std::string mergeCsv(const std::vector<std::string>& csv_texts) {
  if (csv_texts.empty()) throw MonteCarloError("merge: no CSV given");
  std::string header;
  std::map<long long, std::string> rows;
  for (std::size_t f = 0; f < csv_texts.size(); ++f) {
    const std::vector<std::string> lines = splitLines(csv_texts[f]);
    if (lines.empty()) throw MonteCarloError("merge: CSV " + std::to_string(f + 1) + " is empty");
    if (f == 0) {
      header = lines[0];
    } else if (lines[0] != header) {
      throw MonteCarloError("merge: CSV " + std::to_string(f + 1) +
                            " has a different header (another campaign?)");
    }
    for (std::size_t k = 1; k < lines.size(); ++k) {
      const std::string& line = lines[k];
      long long index = -1;
      const auto comma = line.find(',');
      const auto parsed =
          std::from_chars(line.data(), line.data() + std::min(comma, line.size()), index);
      if (comma == std::string::npos || parsed.ec != std::errc() ||
          parsed.ptr != line.data() + comma || index < 0) {
        throw MonteCarloError("merge: CSV " + std::to_string(f + 1) + " line " +
                              std::to_string(k + 1) + " does not start with a run index");
      }
      if (!rows.emplace(index, line).second) {
        throw MonteCarloError("merge: run " + std::to_string(index) + " appears twice");
      }
    }
  }
  std::string merged = header + "\n";
  for (const auto& [index, line] : rows) merged += line + "\n";
  return merged;
}

std::string summaryTable(const std::vector<RunResult>& results) {
  struct Column {
    const char* name;
    const char* unit;
    double scale;
    double RunResult::*field;
  };
  constexpr double kArcsecPerRad = 180.0 / M_PI * 3600.0;
  const Column columns[] = {
      {"pointing error RMS", "arcsec", kArcsecPerRad, &RunResult::pointing_rms_rad},
      {"pointing error max", "arcsec", kArcsecPerRad, &RunResult::pointing_max_rad},
      {"settle time", "s", 1.0, &RunResult::settle_time_s},
      {"estimation error RMS", "arcsec", kArcsecPerRad, &RunResult::estimation_rms_rad},
      {"estimator mean NEES", "-", 1.0, &RunResult::mean_nees},
  };
  int ok = 0;
  for (const RunResult& r : results) ok += r.ok ? 1 : 0;
  std::ostringstream out;
  out << "runs: " << results.size() << " (" << ok << " ok, " << (results.size() - ok)
      << " failed)\n";
  char line[160];
  std::snprintf(line, sizeof(line), "%-22s %-7s %12s %12s %12s %8s\n", "metric", "unit", "p50",
                "p95", "max", "n");
  out << line;
  for (const Column& c : columns) {
    std::vector<double> values;
    int missing = 0;
    for (const RunResult& r : results) {
      if (!r.ok) continue;
      const double v = r.*(c.field);
      if (std::isnan(v)) {
        ++missing;
      } else {
        values.push_back(v * c.scale);
      }
    }
    std::sort(values.begin(), values.end());
    std::snprintf(line, sizeof(line), "%-22s %-7s %12.4g %12.4g %12.4g %8zu", c.name, c.unit,
                  percentile(values, 50), percentile(values, 95), percentile(values, 100),
                  values.size());
    out << line;
    if (missing > 0) out << "  (" << missing << " runs n/a)";
    out << "\n";
  }
  return out.str();
}

}  // namespace attsim::montecarlo
