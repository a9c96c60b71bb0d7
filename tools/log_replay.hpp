// `attsim replay`: republishes the payloads of an event log on the bus, unchanged.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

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

namespace attsim::tools {

// `attsim replay LOG --verify COMPONENT`: starts the component (a fresh process, in lockstep, on
// the scenario of the log's ATTSIM_SCENARIO event, with the log's --instance id), plays it the
// logged inputs in simulation-time order as the rest of the system would (answering its RESEND
// requests from the log, at most window_s of sim time ahead of the outputs it still owes), and
// compares every output it publishes with the logged one, in seq order: payload bytes apart
// from header.utime. See verifyComponent.
struct VerifyOptions {
  std::string log_path;
  std::string component;           // "controller", "gyro" or "star-tracker"
  std::string program;             // empty: processes.<component>.command of the logged
                                   // scenario, looked up next to attsim, then on PATH
  std::vector<std::string> sets;   // extra --set k=v given to the component (after the log's)
  std::string lcm_url;             // empty: $LCM_DEFAULT_URL, else LCM's default
  double output_timeout_s = 10.0;  // [s wall] longest wait for one owed output
  double window_s = 0.2;           // [s sim] inputs published ahead of the oldest owed output
  std::string log_level = "warn";  // the component's --log-level
};

struct VerifyDivergence {
  std::string channel;          // as logged (prefix included)
  std::int64_t seq = -1;        // [-] header.seq of the logged message
  std::int64_t sim_utime = -1;  // [us] header.sim_utime of the logged message
  std::string field;            // first differing field path ("" for a missing message)
  std::string logged_value;     // as text (17 significant digits for doubles)
  std::string replayed_value;
  std::optional<double> difference;  // replayed - logged, when both are numbers
  std::string what;                  // one line saying all of the above
};

struct VerifyResult {
  bool identical = false;
  std::int64_t inputs_published = 0;  // [-] logged input events played
  std::int64_t resent = 0;            // [-] payloads republished for RESEND requests
  std::int64_t outputs_compared = 0;  // [-] outputs received and compared (identical ones)
  std::int64_t outputs_logged = 0;    // [-] outputs of the component in the log
  std::int64_t extra_outputs = 0;     // [-] outputs beyond the logged ones (not compared)
  std::optional<VerifyDivergence> divergence;
  std::string component_command;  // the command line started
  double wall_s = 0.0;            // [s]
};

// Throws std::runtime_error when the verification cannot run: unreadable log, no scenario
// event, a log that is not a complete lockstep recording of one instance of the component, no
// program, LCM cannot start, the component exits early (its output is in the message).
VerifyResult verifyComponent(const VerifyOptions& options);

// One paragraph for the terminal: "identical: ..." or "DIVERGED: ...".
std::string formatVerifyResult(const VerifyOptions& options, const VerifyResult& result);

}  // namespace attsim::tools
