// `attsim replay`: republishes the payloads of an event log on the bus, unchanged.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace attsim::tools {

struct ReplayOptions {
  std::string log_path;
  std::string lcm_url;               // empty: $LCM_DEFAULT_URL, else LCM's default
  std::string channel_regex = ".*";  // whole channel name must match
  double speed = 1.0;                // [-] log-time pacing factor; <= 0 or fast: no pacing
  bool fast = false;                 // as fast as possible
  std::optional<double> from_sim_s;  // [s] attsim messages with sim time before are skipped
  std::optional<double> to_sim_s;    // [s] ... after are skipped
};

struct ReplayResult {
  std::int64_t published = 0;
  std::int64_t skipped = 0;
  double wall_s = 0.0;  // [s]
};

// Throws std::runtime_error (unreadable log, LCM cannot start).
ReplayResult replayLog(const ReplayOptions& options);

}  // namespace attsim::tools
