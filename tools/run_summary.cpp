#include "tools/run_summary.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>

#include "attsim/attitude_estimate_t.hpp"
#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "core/channels.hpp"
#include "core/quaternion.hpp"
#include "logger/log_file.hpp"
#include "logger/log_tools.hpp"

namespace attsim::tools {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
constexpr double kSecondsPerMicro = 1e-6;

template <class Msg>
bool decodeEvent(const logger::LoggedEvent& event, Msg* msg) {
  try {
    const int size = static_cast<int>(event.data.size());
    return msg->decode(event.data.data(), 0, size) == size;
  } catch (const std::exception&) {
    return false;  // a corrupt length field throws in generated decode
  }
}

// Angle series against truth at equal sim_utime (both are published on the truth grid).
struct TimedAngle {
  double t_s;
  double angle_deg;
};

nlohmann::json segmentStats(const std::vector<TimedAngle>& series, const ScheduleSegment& segment) {
  std::vector<double> values;
  double settled_at_s = segment.start_s;  // first sample below threshold after the last above
  bool above = false;
  for (const auto& sample : series) {
    if (sample.t_s < segment.start_s || sample.t_s >= segment.end_s) continue;
    values.push_back(sample.angle_deg);
    if (sample.angle_deg >= kSettleThresholdDeg) {
      above = true;
    } else if (above) {
      above = false;
      settled_at_s = sample.t_s;
    }
  }
  nlohmann::json stats = seriesStats(values);
  if (!values.empty()) {
    stats["settled"] = !above;
    stats["settle_time_s"] =
        above ? nlohmann::json(nullptr) : nlohmann::json(settled_at_s - segment.start_s);
  }
  return stats;
}

}  // namespace

nlohmann::json seriesStats(std::vector<double> values) {
  nlohmann::json stats;
  stats["count"] = values.size();
  if (values.empty()) return stats;
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  const double n = static_cast<double>(values.size());
  stats["final"] = values.back();
  stats["mean"] = sum / n;
  stats["rms"] = std::sqrt(sum_sq / n);
  std::sort(values.begin(), values.end());
  // Nearest-rank percentile.
  const auto rank = static_cast<std::size_t>(std::ceil(0.95 * n));
  stats["p95"] = values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
  stats["max"] = values.back();
  return stats;
}

nlohmann::json channelStats(const std::string& log_path) {
  logger::LogSummary log;
  try {
    log = logger::summarizeLog(log_path);
  } catch (const std::exception& e) {
    return {{"error", e.what()}};
  }
  nlohmann::json summary;
  summary["events"] = log.events;
  nlohmann::json& channel_json = summary["channels"];
  channel_json = nlohmann::json::object();
  // Input outages (issue 10 item 5): holes in a scheduled channel's sim time, every channel.
  nlohmann::json& outages_json = summary["outages"];
  outages_json = nlohmann::json::array();
  for (const logger::ChannelSummary& channel : log.channels) {
    nlohmann::json entry{{"messages", channel.count},
                         {"publishers", channel.publishers},
                         {"seq_gaps", channel.seq_gaps},
                         {"duplicates", channel.duplicates}};
    for (const logger::Outage& outage : channel.outages) {
      outages_json.push_back(
          {{"channel", channel.channel},
           {"from_sim_s", static_cast<double>(outage.from_sim_utime) * kSecondsPerMicro},
           {"to_sim_s", static_cast<double>(outage.to_sim_utime) * kSecondsPerMicro},
           {"duration_s", outage.durationS()},
           {"missing", outage.missing},
           {"text", logger::describeOutage(channel.channel, outage)}});
    }
    if (channel.first_sim_utime >= 0) {
      entry["first_sim_s"] = static_cast<double>(channel.first_sim_utime) * kSecondsPerMicro;
      entry["last_sim_s"] = static_cast<double>(channel.last_sim_utime) * kSecondsPerMicro;
      // Distinct messages per second of simulation time: the rate the schedule asked for,
      // whatever the clock mode.
      const double distinct = static_cast<double>(channel.count - channel.duplicates);
      const double span_s =
          static_cast<double>(channel.last_sim_utime - channel.first_sim_utime) * kSecondsPerMicro;
      if (span_s > 0.0 && distinct > 1.0) entry["rate_sim_hz"] = (distinct - 1.0) / span_s;
    }
    channel_json[channel.channel] = entry;
  }
  return summary;
}

nlohmann::json attitudeStats(const std::string& log_path, const std::string& prefix,
                             const std::vector<ScheduleSegment>& segments) {
  using Q4 = std::array<double, 4>;
  std::map<std::int64_t, Q4> truth_by_time;  // sim_utime -> q_ib
  std::vector<std::pair<std::int64_t, Q4>> references;
  std::vector<std::pair<std::int64_t, Q4>> estimates;
  auto toQ4 = [](const double* q) { return Q4{q[0], q[1], q[2], q[3]}; };
  const std::string truth_channel = prefix + channels::kAttTruth;
  const std::string reference_channel = prefix + channels::kAttReference;
  const std::string estimate_channel = prefix + channels::kAttEstimate;
  try {
    logger::LogFileReader reader(log_path);
    logger::LoggedEvent event;
    while (reader.next(&event)) {
      if (event.channel == truth_channel) {
        attitude_truth_t truth{};
        if (decodeEvent(event, &truth)) truth_by_time[truth.header.sim_utime] = toQ4(truth.q_ib);
      } else if (event.channel == reference_channel) {
        attitude_reference_t reference{};
        if (decodeEvent(event, &reference)) {
          references.emplace_back(reference.header.sim_utime, toQ4(reference.q_ib));
        }
      } else if (event.channel == estimate_channel) {
        attitude_estimate_t estimate{};
        if (decodeEvent(event, &estimate)) {
          estimates.emplace_back(estimate.header.sim_utime, toQ4(estimate.q_ib));
        }
      }
    }
  } catch (const std::exception& e) {
    return {{"error", e.what()}};
  }

  nlohmann::json summary;
  auto againstTruth = [&](const std::vector<std::pair<std::int64_t, Q4>>& series) {
    std::vector<TimedAngle> out;
    for (const auto& [sim_utime, q4] : series) {
      const auto truth = truth_by_time.find(sim_utime);
      const Quaternion q = Quaternion::fromArray(q4.data());
      if (truth == truth_by_time.end() || !q.allFinite() || q.norm() < 0.5) continue;
      out.push_back(
          {static_cast<double>(sim_utime) * kSecondsPerMicro,
           angleBetween(Quaternion::fromArray(truth->second.data()), q.normalized()) * kDegPerRad});
    }
    std::sort(out.begin(), out.end(),
              [](const TimedAngle& a, const TimedAngle& b) { return a.t_s < b.t_s; });
    return out;
  };
  const std::vector<TimedAngle> pointing = againstTruth(references);
  const std::vector<TimedAngle> estimation = againstTruth(estimates);
  auto values = [](const std::vector<TimedAngle>& series) {
    std::vector<double> out;
    for (const auto& sample : series) out.push_back(sample.angle_deg);
    return out;
  };
  summary["pointing_error_deg"] = seriesStats(values(pointing));
  summary["estimation_error_deg"] = seriesStats(values(estimation));
  summary["settle_threshold_deg"] = kSettleThresholdDeg;
  nlohmann::json& segment_json = summary["segments"];
  segment_json = nlohmann::json::array();
  for (const auto& segment : segments) {
    segment_json.push_back({{"verb", segment.verb},
                            {"start_s", segment.start_s},
                            {"end_s", segment.end_s},
                            {"pointing_error_deg", segmentStats(pointing, segment)},
                            {"estimation_error_deg", segmentStats(estimation, segment)}});
  }
  return summary;
}

nlohmann::json summarizeLog(const std::string& log_path, const std::string& prefix,
                            const std::vector<ScheduleSegment>& segments) {
  nlohmann::json summary = channelStats(log_path);
  if (summary.contains("error")) return summary;
  summary.update(attitudeStats(log_path, prefix, segments));
  return summary;
}

}  // namespace attsim::tools
