// The work behind `attsim log info` and `attsim export` (tools/log_commands.cpp is only the CLI):
// reading any LCM event log (attsim-logger's, split or not, or lcm-logger's) and summarising or
// exporting it. No LCM transport.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace attsim::logger {

// A hole in a simulation-time stream (issue 10 item 5): no message of the channel, from any
// publisher, for much longer than its period (see kOutageMinPeriods / kOutageMinS). In realtime
// it is an input outage (a link or a publisher down); in lockstep, messages lost for good.
struct Outage {
  std::int64_t from_sim_utime = 0;  // [us] last message before the hole
  std::int64_t to_sim_utime = 0;    // [us] first message after it
  std::int64_t missing = 0;         // [-] messages the channel's period puts in between
  double durationS() const { return static_cast<double>(to_sim_utime - from_sim_utime) * 1e-6; }
};
// [-] a hole counts as an outage only past this many periods: a lost datagram or two (even a
// burst at 20 % loss) stays below it.
constexpr std::int64_t kOutageMinPeriods = 5;
// [us] and only past this much simulation time (a slow channel's few periods are not an outage).
constexpr std::int64_t kOutageMinUs = 500'000;

struct ChannelSummary {
  std::string channel;
  std::string type_name;              // "attsim.gyro_t", or "unknown 0x<fingerprint>"
  std::int64_t count = 0;             // [-] events
  std::int64_t payload_bytes = 0;     // [B]
  std::int64_t first_utime = 0;       // [us since Unix epoch] first event's log timestamp
  std::int64_t last_utime = 0;        // [us since Unix epoch]
  std::int64_t first_sim_utime = -1;  // [us] smallest header.sim_utime; -1: no attsim header
  std::int64_t last_sim_utime = -1;   // [us] largest header.sim_utime
  double rate_hz = 0.0;               // [Hz] (count - 1) / log-time span
  double sim_rate_hz = 0.0;           // [Hz] (count - 1) / sim-time span (0 when no sim time)
  std::int64_t publishers = 0;        // [-] distinct header.publisher_id
  std::int64_t seq_gaps = 0;          // [-] seq numbers missing from the log (holes per publisher)
  std::int64_t duplicates = 0;        // [-] seq numbers logged more than once
  std::int64_t period_us = 0;         // [us] median spacing of distinct sim times (scheduled only)
  std::vector<Outage> outages;        // scheduled channels: holes in sim time, in time order
};

struct LogSummary {
  std::vector<std::string> parts;
  std::int64_t events = 0;
  std::int64_t file_bytes = 0;   // [B] all parts
  std::int64_t first_utime = 0;  // [us since Unix epoch]
  std::int64_t last_utime = 0;
  double duration_s = 0.0;            // [s] log-time span
  std::int64_t first_sim_utime = -1;  // [us] over all attsim messages
  std::int64_t last_sim_utime = -1;
  std::int64_t seq_gaps = 0;
  std::int64_t outages = 0;              // [-] over every channel
  std::string first_channel;             // channel of the first event (ATTSIM_SCENARIO for attsim)
  std::string attsim_version;            // from the scenario event, if any
  std::vector<ChannelSummary> channels;  // sorted by channel name
};

// Throws std::runtime_error if the log cannot be read.
LogSummary summarizeLog(const std::string& path);
std::string formatLogSummary(const LogSummary& summary);
// One line: "ATT_TRUTH: no message for 2.050 s of sim time from t = 6.010 s to 8.060 s (204
// missing)".
std::string describeOutage(const std::string& channel, const Outage& outage);
std::string logSummaryJson(const LogSummary& summary);

struct ExportOptions {
  std::string channel_regex = ".*";  // whole channel name must match (as LCM does)
  std::optional<double> from_sim_s;  // [s] keep sim_utime >= from
  std::optional<double> to_sim_s;    // [s] keep sim_utime <= to
};

struct ExportResult {
  std::vector<std::string> files;    // CSV files written
  std::int64_t rows = 0;             // [-] messages written
  std::int64_t skipped_unknown = 0;  // [-] events with no attsim type (not exported)
  std::int64_t skipped_bad = 0;      // [-] attsim fingerprint but the payload did not decode
};

// One CSV per channel, DIR/<channel>.csv: a header row of flattened field paths (the union over
// the channel's messages in first-seen order, e.g. when num_wheels changes), then one row per
// message; the first column, log_utime, is the event's log timestamp. Throws std::runtime_error.
ExportResult exportCsv(const std::string& log_path, const std::string& dir,
                       const ExportOptions& options);

// CSV field quoting (RFC 4180): quoted when it holds a comma, quote or line break.
std::string csvField(const std::string& text);

}  // namespace attsim::logger
