#include "sensors/sensor_process.hpp"

#include <spdlog/spdlog.h>

#include "attsim/heartbeat_t.hpp"
#include "sensors/sensor_messages.hpp"

namespace attsim {
namespace {

constexpr const char* kTruthChannel = "ATT_TRUTH";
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

  auto setRunning = [&] {
    if (stalled) {
      stalled = false;
      if (!lockstep)
        spdlog::info("ATT_TRUTH is back at sim t = {:.3f} s", microsToSeconds(last_truth_sim));
      node.setState(heartbeat_t::STATE_RUNNING, std::string(toString(config.clock)));
    }
  };

  SubscribeOptions subscribe;
  subscribe.delivery = lockstep ? Delivery::InOrder : Delivery::Latest;
  // Lockstep: every truth message is owed from seq 0 (publisher ids are --instance numbers, not
  // start times, so "started after us" cannot be told from them).
  subscribe.owed_from_seq0 = lockstep;
  subscribe.newest_publisher_only = true;  // a restarted dynamics replaces the old stream
  node.subscribe<attitude_truth_t>(
      kTruthChannel,
      [&](const attitude_truth_t& truth, const RxInfo& info) {
        const SimMicros t = truth.header.sim_utime;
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
        callbacks.on_truth(t, problem.empty() ? &truth : nullptr);
      },
      subscribe);

  node.addTimer(kWatchPeriodS, [&] {
    if (!have_truth) return;
    const double now_s = monotonicNow();
    const double silence_s = now_s - last_truth_wall_s;
    if (lockstep) {
      const double retry_s = silence_s > kStalledAfterS ? kResendIdleS : kResendRetryS;
      if (silence_s > kResendAfterS && now_s - last_request_s >= retry_s) {
        node.requestMissing(kTruthChannel);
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
