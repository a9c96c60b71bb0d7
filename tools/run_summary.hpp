// What `attsim run` writes into summary.json about the simulation itself, computed from the
// run's event log (log.lcm): per-channel message counts and sequence gaps, pointing error
// (truth vs reference) and estimation error (truth vs estimate), per schedule segment with a
// settle time. No LCM transport here (lcm::LogFile only).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace attsim::tools {

// The pointing error counts as settled once it stays below this to the end of a segment. 0.1° is
// well above the MEKF's steady pointing noise with the default sensors (arcseconds) and well
// below a slew's error, so it marks the end of a manoeuvre without noise crossings.
constexpr double kSettleThresholdDeg = 0.1;

struct ScheduleSegment {
  double start_s = 0.0;  // [s] sim time the command takes effect
  double end_s = 0.0;    // [s] next command or end of run
  std::string verb;      // detumble, slew, hold, track, idle
};

// Summary of log_path (every split part). prefix: the run's channel prefix. Returns {"error": ...}
// when the log cannot be read. Fields: events, channels{NAME: {messages, publishers, seq_gaps,
// duplicates, first_sim_s, last_sim_s, rate_sim_hz}} (counted by the logger library,
// logger/log_tools.hpp), outages[{channel, from_sim_s, to_sim_s, duration_s, missing, text}]
// (holes in a scheduled channel's sim time, logger::Outage), and the attitudeStats() of prefix.
nlohmann::json summarizeLog(const std::string& log_path, const std::string& prefix,
                            const std::vector<ScheduleSegment>& segments);

// events and channels{...} of log_path as in summarizeLog; {"error": ...} when unreadable.
nlohmann::json channelStats(const std::string& log_path);

// Pointing error (prefix + ATT_TRUTH vs prefix + ATT_REFERENCE) and estimation error (truth vs
// prefix + ATT_ESTIMATE) of one spacecraft: pointing_error_deg{...}, estimation_error_deg{...},
// settle_threshold_deg, segments[...] (see run_summary.cpp). {"error": ...} when unreadable.
nlohmann::json attitudeStats(const std::string& log_path, const std::string& prefix,
                             const std::vector<ScheduleSegment>& segments);

// Statistics of a series of values: count, mean, rms, p95, max, final.
nlohmann::json seriesStats(std::vector<double> values);

}  // namespace attsim::tools
