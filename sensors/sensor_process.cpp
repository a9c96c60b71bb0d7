#include "sensors/sensor_process.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "attsim/heartbeat_t.hpp"
#include "core/channels.hpp"
#include "sensors/sensor_messages.hpp"

namespace attsim {
namespace {

// [-] realtime: truth is stale after this many truth periods of wall time without one (protocol).
constexpr double kStaleTruthPeriods = 3.0;
// [s] lockstep: silence on ATT_TRUTH after which the last message may have been lost, so we ask
// for anything after it (a lost LAST message shows no gap); then every kResendRetryS, slowing to
// kResendIdleS once the silence is long (a run that is over, or stalled elsewhere).
constexpr double kResendAfterS = 0.005;
constexpr double kResendRetryS = 0.020;
constexpr double kResendIdleS = 1.0;
constexpr double kStalledAfterS = 1.0;  // [s] lockstep silence reported as STALLED in the heartbeat
constexpr double kWatchPeriodS = 0.005;  // [s] wall-clock period of the stale/resend watch
// [s] lockstep: with no truth yet, ask the dynamics for its history this long after start and
// then at this period. A sensor started into a stalled run (a restart: the dynamics waits for the
// controller, which waits for this sensor) would otherwise never hear truth.
constexpr double kNoTruthRequestS = 1.0;
// A restarted lockstep sensor hears the dynamics' whole truth history (seconds of it) in one
// burst. Sampling all of it would publish a burst of old samples larger than this sensor's own
// resend history, which the controller (owed them in order) could then not recover. So it holds
// the truth until the bus has been quiet this long (the run is stalled waiting for it) ...
constexpr double kRestartSettleS = 0.2;  // [s]
// ... and samples only the newest kRestartWindowUs of it: more than one control period plus
// the star tracker's exposure period and latency, which is what the controller can still need.
constexpr SimMicros kRestartWindowUs = 2'000'000;  // [us]
// A truth instant further ahead of the newest one than the dynamics can have gone since is not
// real (a forged or corrupt header.sim_utime, issue 10): the sampler owes one sample per instant
// it skips, so acting on it would compute and publish one stale sample per instant up to it
// (unbounded time, memory and traffic from one datagram). The lead allowed is a fixed part plus
// a part that grows with the wall time since the newest truth, so a real jump is never locked
// out: its allowance grows until it is taken.
//  - realtime: simulation time follows the wall clock; after a lag the dynamics catches up at
//    most 1 s (its re-anchoring bound, kMaxLagS in dynamics_main.cpp), so 1 s + 2x the silence.
//  - lockstep: truth is delivered in seq order, one truth period after the other; a larger step
//    follows only truth given up as lost (more than max_held behind a gap), so the bound is loose:
//    60 s + 1000x the silence (faster than any lockstep run here, 94x measured: README).
constexpr SimMicros kRealtimeMaxLeadUs = 1'000'000;  // [us]
constexpr double kRealtimeLeadPerWallS = 2.0;        // [s sim / s wall]
constexpr SimMicros kLockstepMaxLeadUs = 60'000'000;  // [us]
constexpr double kLockstepLeadPerWallS = 1000.0;      // [s sim / s wall]

}  // namespace

void runSensorProcess(LcmNode& node, const SensorProcessConfig& config,
                      const SensorCallbacks& callbacks) {
  const bool lockstep = config.clock == ClockMode::Lockstep;
  const double stale_after_s = kStaleTruthPeriods * config.truth.periodSeconds();

  bool have_truth = false;
  double last_truth_wall_s = 0.0;  // [s] monotonic arrival of the last truth message
  SimMicros last_truth_sim = 0;    // [us] newest truth instant seen
  double last_request_s = 0.0;     // [s] monotonic time of the last lockstep resend request
  bool stalled = false;            // heartbeat says STALLED (lockstep wait or stale truth)
  // Restart (lockstep): truth held until the history burst is over (kRestartSettleS).
  struct HeldTruth {
    SimMicros sim_utime;
    bool valid;
    attitude_truth_t msg;
  };
  std::vector<HeldTruth> restart_held;

  auto setRunning = [&] {
    if (stalled) {
      stalled = false;
      if (!lockstep)
        spdlog::info("ATT_TRUTH is back at sim t = {:.3f} s", microsToSeconds(last_truth_sim));
      node.setState(heartbeat_t::STATE_RUNNING, std::string(toString(config.clock)));
    }
  };

  // Lockstep publisher ids are --instance numbers; > 1 is a restart (the launcher passes 1 + the
  // number of restarts) joining a running simulation whose early truth is no longer in the
  // dynamics' history: such a sensor starts at the first truth it hears (the oldest resent one;
  // the controller drops samples at instants it has already acted on).
  const bool restarted = lockstep && node.publisherId() > 1;
  bool holding_restart = restarted;
  SubscribeOptions subscribe;
  subscribe.delivery = lockstep ? Delivery::InOrder : Delivery::Latest;
  // Lockstep: every truth message is owed from seq 0 (publisher ids are --instance numbers, not
  // start times, so "started after us" cannot be told from them).
  subscribe.owed_from_seq0 = lockstep && !restarted;
  // Lockstep: never give a lost truth datagram up (the run would differ); the resend period
  // stays the node's, and a stall that lasts ends the run in the dynamics and controller after
  // run.lockstep_timeout.
  if (lockstep) subscribe.resend_max_attempts = std::numeric_limits<int>::max();
  subscribe.newest_publisher_only = true;  // a restarted dynamics replaces the old stream
  node.subscribe<attitude_truth_t>(
      channels::kAttTruth,
      [&](const attitude_truth_t& truth, const RxInfo& info) {
        const SimMicros t = truth.header.sim_utime;
        if (have_truth && t > last_truth_sim) {
          const double silence_s = monotonicNow() - last_truth_wall_s;
          const double lead_s = microsToSeconds(t - last_truth_sim);
          const double allowed_s =
              lockstep ? microsToSeconds(kLockstepMaxLeadUs) + kLockstepLeadPerWallS * silence_s
                       : microsToSeconds(kRealtimeMaxLeadUs) + kRealtimeLeadPerWallS * silence_s;
          if (lead_s > allowed_s) {
            node.countRejected(
                info.channel,
                fmt::format("header.sim_utime {} is {:.3f} s ahead of the newest truth (sim t = "
                            "{:.3f} s, {:.3f} s of wall time ago; at most {:.3f} s possible): "
                            "not sampled",
                            t, lead_s, microsToSeconds(last_truth_sim), silence_s, allowed_s));
            return;
          }
        }
        const std::string problem = truthProblem(truth, config.truth);
        if (!problem.empty()) {
          node.countRejected(info.channel, problem);
          // A time that is not a truth instant places nothing: no sample can be attributed to it.
          if (t < 0 || !config.truth.isInstant(t)) return;
        }
        have_truth = true;
        last_truth_wall_s = monotonicNow();
        if (t > last_truth_sim) last_truth_sim = t;
        node.setSimUtime(last_truth_sim);
        setRunning();
        if (holding_restart) {
          restart_held.push_back(HeldTruth{t, problem.empty(), truth});
          return;
        }
        callbacks.on_truth(t, problem.empty() ? &truth : nullptr);
      },
      subscribe);

  const double start_s = monotonicNow();
  double next_no_truth_request_s = start_s + kNoTruthRequestS;
  node.addTimer(kWatchPeriodS, [&] {
    if (!have_truth) {
      const double now_s = monotonicNow();
      if (lockstep && now_s >= next_no_truth_request_s) {
        // No stream known yet (nothing received, or not owed from 0): ask for all it holds.
        if (!node.requestMissing(channels::kAttTruth))
          node.requestResend(channels::kAttTruth, 0, -1);
        next_no_truth_request_s = now_s + kNoTruthRequestS;
      }
      return;
    }
    const double now_s = monotonicNow();
    const double silence_s = now_s - last_truth_wall_s;
    if (holding_restart && silence_s > kRestartSettleS) {
      holding_restart = false;
      std::stable_sort(restart_held.begin(), restart_held.end(),
                       [](const HeldTruth& a, const HeldTruth& b) {
                         return a.sim_utime < b.sim_utime;
                       });
      const SimMicros from = last_truth_sim - kRestartWindowUs;
      std::size_t used = 0;
      for (const HeldTruth& h : restart_held) {
        if (h.sim_utime < from) continue;
        ++used;
        callbacks.on_truth(h.sim_utime, h.valid ? &h.msg : nullptr);
      }
      spdlog::info("restart: heard {} truth messages of the dynamics' history up to sim t = {:.3f} "
                   "s; sampling the newest {} (from sim t = {:.3f} s)",
                   restart_held.size(), microsToSeconds(last_truth_sim), used,
                   microsToSeconds(from));
      restart_held.clear();
      restart_held.shrink_to_fit();
    }
    if (lockstep) {
      const double retry_s = silence_s > kStalledAfterS ? kResendIdleS : kResendRetryS;
      if (silence_s > kResendAfterS && now_s - last_request_s >= retry_s) {
        node.requestMissing(channels::kAttTruth);
        last_request_s = now_s;
      }
      if (silence_s > kStalledAfterS && !stalled) {
        stalled = true;
        node.setState(heartbeat_t::STATE_STALLED,
                      fmt::format("waiting for ATT_TRUTH after sim t = {:.3f} s",
                                  microsToSeconds(last_truth_sim)));
      }
      return;
    }
    if (silence_s <= stale_after_s) return;
    // Realtime: simulation time goes on with the wall clock; the samples due are invalid.
    const SimMicros now_sim = last_truth_sim + secondsToMicros(silence_s);
    if (!stalled) {
      stalled = true;
      spdlog::warn(
          "ATT_TRUTH stale: none for {:.3f} s of wall time after sim t = {:.3f} s; "
          "publishing invalid {} samples",
          silence_s, microsToSeconds(last_truth_sim), config.output_channel);
      node.setState(heartbeat_t::STATE_STALLED, "ATT_TRUTH stale");
    }
    callbacks.on_stale(now_sim);
  });

  node.setState(heartbeat_t::STATE_RUNNING, std::string(toString(config.clock)));
  node.spin();
}

}  // namespace attsim
