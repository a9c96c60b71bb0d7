// `attsim status`: the table of processes built from HEARTBEAT messages. No LCM here: the command
// (tools/view_commands.cpp) feeds decoded heartbeats in, so the table logic is testable alone.
//
// Keyed by process name, not by header.publisher_id: in lockstep every process started with the
// same --instance shares a publisher id (protocol.md), so ids do not tell processes apart.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "attsim/heartbeat_t.hpp"

namespace attsim::tools {

// [s] wall time without a heartbeat after which a process is shown STALE (heartbeats are 1 Hz, so
// this is three missed beats: one lost datagram or a slow beat does not flip the state).
constexpr double kStatusStaleAfterS = 3.0;

struct ProcessStatusRow {
  heartbeat_t last;              // newest heartbeat of this process
  std::int64_t received_us = 0;  // [us, any monotonic wall clock] when `last` arrived
};

class StatusTable {
 public:
  // Records a heartbeat received at wall time now_us. A heartbeat from a new pid (a restart)
  // replaces the old one; an older start_utime with another pid is ignored (a late datagram of a
  // process that has since been restarted).
  void onHeartbeat(const heartbeat_t& hb, std::int64_t now_us);

  // Every process seen so far, by name.
  const std::map<std::string, ProcessStatusRow>& rows() const { return rows_; }

  // "STARTING", "RUNNING", ... from heartbeat_t::STATE_*, or "STALE" when silent longer than
  // kStatusStaleAfterS at now_us.
  static std::string stateName(const ProcessStatusRow& row, std::int64_t now_us);

  // The table as text: a header line and one line per process, sorted by name.
  std::string render(std::int64_t now_us) const;

 private:
  std::map<std::string, ProcessStatusRow> rows_;
};

}  // namespace attsim::tools
