// The LCM side shared by attsim-gyro and attsim-star-tracker (notes/protocol.md): ATT_TRUTH in,
// one output channel out, on simulation time. The mains keep their CLI, configuration and
// sampler; this runs the truth subscription and the clock-mode watch around them:
//
// --clock lockstep: truth delivered strictly in order (Delivery::InOrder, owed from seq 0,
//   newest publisher only), lost datagrams re-requested; a silence on ATT_TRUTH is answered with
//   node.requestMissing (a lost LAST message shows no gap) and shown as STALLED after 1 s.
// --clock realtime: the newest truth (Delivery::Latest); when no truth arrives for more than
//   3 truth periods of wall time, the sampler is told simulation time goes on (on_stale).
// Truth that fails truthProblem() is counted (heartbeat `rejected`), logged rate-limited and
// never used: on_truth gets nullptr for it, so the sample due at its instant is published
// invalid; one at a time that is not a truth instant places nothing and is dropped.
#pragma once

#include <functional>
#include <string>

#include "attsim/attitude_truth_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/sim_time.hpp"

namespace attsim {

struct SensorProcessConfig {
  std::string output_channel;  // e.g. "GYRO" (for log lines)
  RateSchedule truth;          // the truth schedule (run.truth_rate_hz)
  ClockMode clock = ClockMode::Lockstep;
};

// What the sensor does; each callback publishes the samples it makes due.
struct SensorCallbacks {
  // Truth at instant sim_utime; truth == nullptr when the message failed truthProblem().
  std::function<void(SimMicros sim_utime, const attitude_truth_t* truth)> on_truth;
  // Realtime only: no truth for too long; simulation time is estimated to be now_sim_utime.
  std::function<void(SimMicros now_sim_utime)> on_stale;
};

// Subscribes ATT_TRUTH on node, sets the heartbeat RUNNING and spins until SIGINT/SIGTERM.
void runSensorProcess(LcmNode& node, const SensorProcessConfig& config,
                      const SensorCallbacks& callbacks);

}  // namespace attsim
