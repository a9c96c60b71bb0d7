#include "logger/log_tools.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "attsim/heartbeat_t.hpp"
#include "attsim/scenario_t.hpp"
#include "core/message_checks.hpp"
#include "logger/log_event_format.hpp"
#include "logger/log_file.hpp"
#include "logger/message_flattening.hpp"
#include "logger/sequence_tracker.hpp"

namespace attsim::logger {
namespace {

std::string hexFingerprint(std::int64_t fingerprint) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "0x%016llx", static_cast<unsigned long long>(fingerprint));
  return buffer;
}

std::int64_t fileSize(const std::string& path) {
  struct stat info {};
  return ::stat(path.c_str(), &info) == 0 ? static_cast<std::int64_t>(info.st_size) : 0;
}

std::string formatSimSeconds(std::int64_t sim_utime) {
  if (sim_utime < 0) return "-";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.6f", static_cast<double>(sim_utime) * 1e-6);
  return buffer;
}

// Holes of one scheduled channel: sim_times sorted and unique.
void findOutages(const std::vector<std::int64_t>& sim_times, ChannelSummary* channel) {
  if (sim_times.size() < 3) return;
  std::vector<std::int64_t> spacing;
  spacing.reserve(sim_times.size() - 1);
  for (std::size_t i = 1; i < sim_times.size(); ++i) {
    spacing.push_back(sim_times[i] - sim_times[i - 1]);
  }
  // The median: the schedule's period however many holes there are (fewer than half).
  std::nth_element(spacing.begin(), spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                   spacing.end());
  const std::int64_t period = spacing[spacing.size() / 2];
  channel->period_us = period;
  if (period <= 0) return;
  const std::int64_t threshold = std::max(kOutageMinPeriods * period, kOutageMinUs);
  for (std::size_t i = 1; i < sim_times.size(); ++i) {
    const std::int64_t hole = sim_times[i] - sim_times[i - 1];
    if (hole <= threshold) continue;
    Outage outage;
    outage.from_sim_utime = sim_times[i - 1];
    outage.to_sim_utime = sim_times[i];
    outage.missing = (hole + period / 2) / period - 1;
    channel->outages.push_back(outage);
  }
}

}  // namespace

std::string describeOutage(const std::string& channel, const Outage& outage) {
  char line[256];
  std::snprintf(line, sizeof line,
                "%s: no message for %.3f s of sim time from t = %.3f s to %.3f s (%lld missing)",
                channel.c_str(), outage.durationS(), static_cast<double>(outage.from_sim_utime) * 1e-6,
                static_cast<double>(outage.to_sim_utime) * 1e-6,
                static_cast<long long>(outage.missing));
  return line;
}

LogSummary summarizeLog(const std::string& path) {
  LogSummary summary;
  LogFileReader reader(path);
  summary.parts = reader.parts();
  for (const auto& part : summary.parts) summary.file_bytes += fileSize(part);
  std::map<std::string, ChannelSummary> channels;
  std::map<std::string, std::set<std::int64_t>> publishers;
  std::map<std::string, std::vector<std::int64_t>> scheduled_times;  // for the outages
  SequenceTracker tracker(/*owed_from_seq0=*/false);
  std::map<std::pair<std::string, std::string>, SequenceTracker> heartbeat_streams;
  LoggedEvent event;
  while (reader.next(&event)) {
    if (summary.events == 0) {
      summary.first_utime = event.timestamp;
      summary.first_channel = event.channel;
    }
    summary.last_utime = event.timestamp;
    ++summary.events;
    ChannelSummary& channel = channels[event.channel];
    if (channel.count == 0) {
      channel.channel = event.channel;
      channel.first_utime = event.timestamp;
      std::int64_t fingerprint = 0;
      if (peekFingerprint(event.data.data(), event.data.size(), &fingerprint)) {
        const std::string name = attsimTypeName(fingerprint);
        channel.type_name = name.empty() ? "unknown " + hexFingerprint(fingerprint) : name;
      } else {
        channel.type_name = "unknown (payload < 8 bytes)";
      }
    }
    ++channel.count;
    channel.payload_bytes += static_cast<std::int64_t>(event.data.size());
    channel.last_utime = event.timestamp;
    PayloadHeader header;
    if (!peekAttsimHeader(event.data.data(), event.data.size(), &header)) continue;
    if (header.fingerprint == scenario_t::getHash() && summary.attsim_version.empty()) {
      scenario_t scenario;
      // decodeChecked: a log may hold corrupt or hostile payloads; the generated decode throws
      // on some (a zero string length) and overflows on others (core/message_checks.hpp).
      if (decodeChecked(event.data.data(), static_cast<int>(event.data.size()), scenario).ok()) {
        summary.attsim_version = scenario.attsim_version;
      }
    }
    // min and max, not first and last logged: resent copies arrive late.
    if (channel.first_sim_utime < 0 || header.sim_utime < channel.first_sim_utime) {
      channel.first_sim_utime = header.sim_utime;
    }
    channel.last_sim_utime = std::max(channel.last_sim_utime, header.sim_utime);
    if (summary.first_sim_utime < 0 || header.sim_utime < summary.first_sim_utime) {
      summary.first_sim_utime = header.sim_utime;
    }
    summary.last_sim_utime = std::max(summary.last_sim_utime, header.sim_utime);
    publishers[event.channel].insert(header.publisher_id);
    // Sequence gaps: the simulation-time streams, and heartbeats per process. Other channels
    // (RESEND, commands) have many publishers that share a publisher_id in lockstep.
    if (isScheduledType(header.fingerprint)) {
      tracker.observe(event.channel, header.publisher_id, header.seq, header.sim_utime, true);
      scheduled_times[event.channel].push_back(header.sim_utime);
    } else if (header.fingerprint == heartbeat_t::getHash()) {
      heartbeat_t heartbeat;
      if (decodeChecked(event.data.data(), static_cast<int>(event.data.size()), heartbeat).ok()) {
        heartbeat_streams[{event.channel, heartbeat.process}].observe(
            event.channel, header.publisher_id, header.seq, header.sim_utime, false);
      }
    }
  }
  summary.duration_s = static_cast<double>(summary.last_utime - summary.first_utime) * 1e-6;
  for (const auto& [key, stream] : tracker.streams()) {
    channels[key.first].seq_gaps += stream.missingNow();
    channels[key.first].duplicates += stream.duplicates;
  }
  for (const auto& [key, process_tracker] : heartbeat_streams) {
    channels[key.first].seq_gaps += process_tracker.totalMissingNow();
    channels[key.first].duplicates += process_tracker.totalDuplicates();
  }
  for (auto& [name, channel] : channels) {
    channel.publishers = static_cast<std::int64_t>(publishers[name].size());
    if (channel.count > 1 && channel.last_utime > channel.first_utime) {
      channel.rate_hz = static_cast<double>(channel.count - 1) * 1e6 /
                        static_cast<double>(channel.last_utime - channel.first_utime);
    }
    if (channel.count > 1 && channel.last_sim_utime > channel.first_sim_utime) {
      channel.sim_rate_hz = static_cast<double>(channel.count - 1) * 1e6 /
                            static_cast<double>(channel.last_sim_utime - channel.first_sim_utime);
    }
    if (auto times = scheduled_times.find(name); times != scheduled_times.end()) {
      std::vector<std::int64_t>& t = times->second;
      std::sort(t.begin(), t.end());
      t.erase(std::unique(t.begin(), t.end()), t.end());
      findOutages(t, &channel);
      std::vector<std::int64_t>().swap(t);
    }
    summary.seq_gaps += channel.seq_gaps;
    summary.outages += static_cast<std::int64_t>(channel.outages.size());
    summary.channels.push_back(channel);
  }
  return summary;
}

std::string formatLogSummary(const LogSummary& summary) {
  std::ostringstream out;
  out << "log:        " << summary.parts.front();
  if (summary.parts.size() > 1) out << " (+" << summary.parts.size() - 1 << " split parts)";
  out << "\nevents:     " << summary.events << " (" << summary.file_bytes << " bytes)\n";
  char line[512];
  std::snprintf(line, sizeof line, "duration:   %.6f s (log time)\n", summary.duration_s);
  out << line;
  out << "sim time:   " << formatSimSeconds(summary.first_sim_utime) << " .. "
      << formatSimSeconds(summary.last_sim_utime) << " s\n";
  out << "seq gaps:   " << summary.seq_gaps << "\n";
  if (!summary.attsim_version.empty()) out << "attsim:     " << summary.attsim_version << "\n";
  std::snprintf(line, sizeof line, "%-24s %-28s %9s %10s %10s %12s %12s %5s %6s\n", "channel",
                "type", "count", "rate_hz", "sim_hz", "first_sim_s", "last_sim_s", "pubs", "gaps");
  out << line;
  for (const auto& c : summary.channels) {
    std::snprintf(line, sizeof line, "%-24s %-28s %9lld %10.3f %10.3f %12s %12s %5lld %6lld\n",
                  c.channel.c_str(), c.type_name.c_str(), static_cast<long long>(c.count),
                  c.rate_hz, c.sim_rate_hz, formatSimSeconds(c.first_sim_utime).c_str(),
                  formatSimSeconds(c.last_sim_utime).c_str(), static_cast<long long>(c.publishers),
                  static_cast<long long>(c.seq_gaps));
    out << line;
  }
  for (const auto& c : summary.channels) {
    for (const auto& outage : c.outages) out << "outage:     " << describeOutage(c.channel, outage) << "\n";
  }
  return out.str();
}

std::string logSummaryJson(const LogSummary& summary) {
  nlohmann::json json;
  json["parts"] = summary.parts;
  json["events"] = summary.events;
  json["file_bytes"] = summary.file_bytes;
  json["duration_s"] = summary.duration_s;
  json["first_sim_utime"] = summary.first_sim_utime;
  json["last_sim_utime"] = summary.last_sim_utime;
  json["seq_gaps"] = summary.seq_gaps;
  json["first_channel"] = summary.first_channel;
  json["attsim_version"] = summary.attsim_version;
  json["outages"] = summary.outages;
  json["channels"] = nlohmann::json::array();
  for (const auto& c : summary.channels) {
    nlohmann::json outages = nlohmann::json::array();
    for (const auto& o : c.outages) {
      outages.push_back({{"from_sim_utime", o.from_sim_utime},
                         {"to_sim_utime", o.to_sim_utime},
                         {"duration_s", o.durationS()},
                         {"missing", o.missing},
                         {"text", describeOutage(c.channel, o)}});
    }
    json["channels"].push_back({{"channel", c.channel},
                                {"type", c.type_name},
                                {"count", c.count},
                                {"payload_bytes", c.payload_bytes},
                                {"rate_hz", c.rate_hz},
                                {"sim_rate_hz", c.sim_rate_hz},
                                {"first_sim_utime", c.first_sim_utime},
                                {"last_sim_utime", c.last_sim_utime},
                                {"publishers", c.publishers},
                                {"seq_gaps", c.seq_gaps},
                                {"duplicates", c.duplicates},
                                {"period_us", c.period_us},
                                {"outages", outages}});
  }
  return json.dump(2);
}

std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

ExportResult exportCsv(const std::string& log_path, const std::string& dir,
                       const ExportOptions& options) {
  const std::regex channel_regex(options.channel_regex, std::regex::extended);
  auto keep = [&](const LoggedEvent& event, FlatMessage* flat, ExportResult* result) {
    if (!std::regex_match(event.channel, channel_regex)) return false;
    std::string error;
    if (!flattenAttsimPayload(event.data.data(), event.data.size(), flat, &error)) {
      std::int64_t fingerprint = 0;
      const bool known = peekFingerprint(event.data.data(), event.data.size(), &fingerprint) &&
                         !attsimTypeName(fingerprint).empty();
      if (result != nullptr) ++(known ? result->skipped_bad : result->skipped_unknown);
      return false;
    }
    if (options.from_sim_s || options.to_sim_s) {
      PayloadHeader header;
      if (!peekAttsimHeader(event.data.data(), event.data.size(), &header)) return false;
      const double sim_s = static_cast<double>(header.sim_utime) * 1e-6;
      if (options.from_sim_s && sim_s < *options.from_sim_s) return false;
      if (options.to_sim_s && sim_s > *options.to_sim_s) return false;
    }
    return true;
  };

  // Pass 1: the columns of each channel (union of field paths, in first-seen order).
  std::map<std::string, std::vector<std::string>> columns;
  std::map<std::string, std::set<std::string>> column_sets;
  {
    LogFileReader reader(log_path);
    LoggedEvent event;
    FlatMessage flat;
    while (reader.next(&event)) {
      if (!keep(event, &flat, nullptr)) continue;
      auto& set = column_sets[event.channel];
      auto& list = columns[event.channel];
      for (const auto& path : flat.paths) {
        if (set.insert(path).second) list.push_back(path);
      }
    }
  }
  ::mkdir(dir.c_str(), 0777);  // may exist; a failure shows when the first file is opened
  // Pass 2: rows.
  ExportResult result;
  std::map<std::string, std::unique_ptr<std::ofstream>> files;
  std::map<std::string, std::map<std::string, std::size_t>> column_index;
  for (const auto& [channel, list] : columns) {
    std::string file_name = channel;
    for (char& c : file_name) {
      if (c == '/' || c == '\0') c = '_';
    }
    const std::string file_path = dir + "/" + file_name + ".csv";
    auto file = std::make_unique<std::ofstream>(file_path);
    if (!*file) throw std::runtime_error("cannot write " + file_path);
    *file << "log_utime";
    for (std::size_t i = 0; i < list.size(); ++i) {
      *file << ',' << csvField(list[i]);
      column_index[channel][list[i]] = i;
    }
    *file << '\n';
    files[channel] = std::move(file);
    result.files.push_back(file_path);
  }
  LogFileReader reader(log_path);
  LoggedEvent event;
  FlatMessage flat;
  std::vector<std::string> row;
  while (reader.next(&event)) {
    if (!keep(event, &flat, &result)) continue;
    const auto& index = column_index[event.channel];
    row.assign(index.size(), std::string());
    for (std::size_t i = 0; i < flat.paths.size(); ++i) {
      row[index.at(flat.paths[i])] = flat.values[i];
    }
    std::ofstream& file = *files[event.channel];
    file << event.timestamp;
    for (const auto& cell : row) file << ',' << csvField(cell);
    file << '\n';
    ++result.rows;
  }
  for (auto& [channel, file] : files) {
    file->flush();
    if (!*file) throw std::runtime_error("write error on the CSV of " + channel);
  }
  return result;
}

}  // namespace attsim::logger
