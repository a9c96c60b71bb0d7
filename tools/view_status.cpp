#include "tools/view_status.hpp"

#include <cstdio>
#include <sstream>

namespace attsim::tools {

void StatusTable::onHeartbeat(const heartbeat_t& hb, std::int64_t now_us) {
  auto it = rows_.find(hb.process);
  if (it != rows_.end() && it->second.last.pid != hb.pid &&
      hb.start_utime < it->second.last.start_utime) {
    return;  // a stray beat of the previous incarnation
  }
  ProcessStatusRow& row = rows_[hb.process];
  row.last = hb;
  row.received_us = now_us;
}

std::string StatusTable::stateName(const ProcessStatusRow& row, std::int64_t now_us) {
  const double silent_s = 1e-6 * static_cast<double>(now_us - row.received_us);
  if (silent_s > kStatusStaleAfterS) return "STALE";
  switch (row.last.state) {
    case heartbeat_t::STATE_STARTING:
      return "STARTING";
    case heartbeat_t::STATE_RUNNING:
      return "RUNNING";
    case heartbeat_t::STATE_STALLED:
      return "STALLED";
    case heartbeat_t::STATE_PAUSED:
      return "PAUSED";
    case heartbeat_t::STATE_STOPPING:
      return "STOPPING";
    case heartbeat_t::STATE_ERROR:
      return "ERROR";
    default:
      return "STATE" + std::to_string(static_cast<int>(row.last.state));
  }
}

std::string StatusTable::render(std::int64_t now_us) const {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof line,
                "%-24s %8s %-8s %9s %9s %10s %10s %10s %10s %6s %6s %6s %11s %6s  %s\n", "PROCESS",
                "PID", "STATE", "RATE_HZ", "CFG_HZ", "JIT99_US", "JITMAX_US", "MSGS_IN", "MSGS_OUT",
                "DECERR", "REJ", "GAPS", "SIM_S", "AGE_S", "NOTE");
  out << line;
  for (const auto& [name, row] : rows_) {
    const heartbeat_t& hb = row.last;
    std::snprintf(line, sizeof line,
                  "%-24s %8d %-8s %9.2f %9.2f %10.1f %10.1f %10lld %10lld %6lld %6lld %6lld %11.3f "
                  "%6.1f  %s\n",
                  name.c_str(), hb.pid, stateName(row, now_us).c_str(), hb.rate_hz,
                  hb.configured_rate_hz, hb.jitter_p99_us, hb.jitter_max_us,
                  static_cast<long long>(hb.msgs_in), static_cast<long long>(hb.msgs_out),
                  static_cast<long long>(hb.decode_errors), static_cast<long long>(hb.rejected),
                  static_cast<long long>(hb.seq_gaps), 1e-6 * static_cast<double>(hb.sim_utime),
                  1e-6 * static_cast<double>(now_us - row.received_us), hb.note.c_str());
    out << line;
  }
  return out.str();
}

}  // namespace attsim::tools
