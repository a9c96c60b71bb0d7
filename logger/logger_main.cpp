// attsim-logger: records every channel (or --channels REGEX) to a standard LCM event log.
// Payloads are written raw, as received (no decode). See logger/README.md for the protocol.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "attsim/log_progress_t.hpp"
#include "attsim/scenario_t.hpp"
#include "core/channels.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"
#include "core/realtime_sched.hpp"
#include "core/scenario.hpp"
#include "core/sim_time.hpp"
#include "logger/log_event_format.hpp"
#include "logger/log_file.hpp"
#include "logger/sequence_tracker.hpp"

namespace {
// [s] wall time a stream that is not behind the others may stay quiet before the logger asks
// its owner for anything after its last seq (a lost final message shows no hole).
constexpr double kQuietTailRequestS = 0.25;

using attsim::logger::SequenceTracker;

struct LoggerOptions {
  std::string channels = ".*";       // LCM regex, after the prefix
  std::string output;                // event log path; default RUN_DIR/log.lcm or ./log.lcm
  double flush_interval_ms = 100.0;  // [ms] wall time between flushes
  double split_mb = 0.0;             // [MB] start a new part past this size; 0: one file
  double recv_buf_mb = 16.0;         // [MB] udpm receive buffer asked for (kernel caps it)
  double progress_step_s = 0.1;   // [s sim] also flush + LOG_PROGRESS when complete advances this
  double resend_after_s = 0.005;  // [s wall] lockstep: a hole older than this is re-requested
  double resend_retry_s = 0.020;  // [s wall] between requests for the same hole
  int resend_max_attempts = 20;   // [-] requests for one hole before it is given up (counted lost);
                                  // lockstep: for half of run.lockstep_timeout (see main)
  int queue_capacity = 100000;    // [-] LCM subscription queue (its default 30 drops bursts)
};

// udpm: ask for a large receive buffer unless the URL already says how large.
std::string withReceiveBuffer(const std::string& url, double recv_buf_mb) {
  if (url.rfind("udpm://", 0) != 0 || url.find("recv_buf_size") != std::string::npos ||
      recv_buf_mb <= 0.0) {
    return url;
  }
  const auto bytes = static_cast<long long>(recv_buf_mb * 1024.0 * 1024.0);
  return url + (url.find('?') == std::string::npos ? "?" : "&") +
         "recv_buf_size=" + std::to_string(bytes);
}

class Recorder {
 public:
  Recorder(attsim::LcmNode& node, const LoggerOptions& options, bool lockstep,
           const std::string& output, bool new_segment)
      : node_(node),
        options_(options),
        writer_(output, static_cast<std::int64_t>(options.split_mb * 1024.0 * 1024.0), new_segment),
        // A restarted logger (a new segment) starts each stream at the first seq it hears: what
        // was published while no logger ran is in the previous part or, when the publishers'
        // resend histories no longer hold it, a hole `attsim log info` reports over the parts.
        // Owed from seq 0 it waited on messages nobody held any more until the dynamics, held
        // by flow control since the kill, hit its lockstep timeout (2 of 3 runs).
        tracker_(/*owed_from_seq0=*/lockstep && !new_segment),
        lockstep_(lockstep),
        restarted_(new_segment) {}

  void writeScenarioEvent(const attsim::Scenario& scenario, const std::string& run_id) {
    attsim::scenario_t event{};
    event.header.utime = attsim::wallUtimeNow();
    event.header.sim_utime = 0;
    event.header.seq = 0;
    event.header.publisher_id = node_.publisherId();
    event.attsim_version = ATTSIM_VERSION;
    event.scenario_yaml = scenario.toYaml();
    event.run_id = run_id;
    std::vector<std::uint8_t> bytes;
    std::string why;
    if (!attsim::encodeChecked(event, bytes, &why)) {
      throw std::runtime_error("cannot encode the scenario event: " + why);
    }
    writer_.write(node_.channelName(attsim::channels::kScenario), bytes.data(),
                  static_cast<std::int64_t>(bytes.size()), event.header.utime);
    writer_.flush();
  }

  void subscribe() {
    lcm::Subscription* subscription = node_.lcm().subscribeFunction(
        node_.channelName(options_.channels), &Recorder::onRawMessage, this);
    subscription->setQueueCapacity(options_.queue_capacity);
  }

  void flushAndReport() {
    if (!write_failed_) {
      try {
        writer_.flush();
      } catch (const std::exception& error) {
        onWriteFailure(error.what());
      }
    }
    // The heartbeat's seq_gaps: the gaps this tracker found (LcmNode cannot see into the raw
    // subscription). Same meaning as LcmNode's own count: missing when found, resent or not.
    const std::int64_t gaps = tracker_.totalGapsDetected();
    if (gaps > gaps_in_heartbeat_) {
      node_.addSeqGaps(gaps - gaps_in_heartbeat_);
      gaps_in_heartbeat_ = gaps;
    }
    const std::int64_t complete = tracker_.completeSimUtime();
    if (complete >= 0) {
      attsim::log_progress_t progress{};
      progress.header.sim_utime = complete;
      progress.complete_sim_utime = complete;
      progress.events_written = writer_.eventsWritten();
      progress.bytes_written = writer_.bytesWritten();
      node_.publish(attsim::channels::kLogProgress, progress);
      last_reported_complete_ = complete;
      node_.setSimUtime(complete);
    }
    node_.setNote(note());
  }

  // Lockstep: re-request every hole of the scheduled streams (and the tail of one that fell
  // behind the others). Unscheduled channels (heartbeats, resend requests, progress) are counted
  // but not re-requested: their publishers do not keep them for resends.
  void serviceResends() {
    const double now_s = attsim::monotonicNow();
    if (restarted_ && !heardScheduled()) {
      // A restarted logger in lockstep hears nothing by itself: the dynamics holds at its window
      // since the kill (flow control) and so does everyone waiting on it. Ask every scheduled
      // channel's owner for what its resend history still holds (from seq 0: it sends what it
      // has); the first seq heard starts each stream, the rest is the hole log info reports.
      if (now_s >= restart_request_s_) {
        for (const char* channel : attsim::channels::kScheduled) {
          node_.requestResend(channel, 0, -1);
          ++resend_requests_;
        }
        restart_request_s_ = now_s + kRestartRequestS;
      }
      return;
    }
    std::int64_t most_complete = -1;
    for (const auto& [key, stream] : tracker_.streams()) {
      if (stream.scheduled) most_complete = std::max(most_complete, stream.complete_sim_utime);
    }
    std::vector<SequenceTracker::Key> give_up;
    for (auto it = tracker_.streams().begin(); it != tracker_.streams().end(); ++it) {
      const auto& [key, stream] = *it;
      if (!stream.scheduled) continue;
      // A stream with a newer publisher_id on its channel is retired (its publisher died and was
      // restarted): never ask for it. A request names the channel, not the publisher, so the
      // restarted one answers with its own messages from that seq on; asking for the retired
      // stream's tail every retry period (it lags for ever) flooded a lockstep run after a
      // dynamics restart with its history (1.78 M duplicate truth copies, ~0.7x real time).
      if (const auto next = std::next(it);
          next != tracker_.streams().end() && next->first.first == key.first) {
        continue;
      }
      HoleState& hole = holes_[key];
      if (!stream.early.empty()) {
        if (!hole.active || hole.front != stream.next_contiguous) {
          // A new front hole: its own attempt budget, first request after resend_after_s.
          const bool was_active = hole.active;
          hole.active = true;
          hole.front = stream.next_contiguous;
          hole.attempts = 0;
          if (!was_active) hole.next_request_s = now_s + options_.resend_after_s;
        }
        if (now_s < hole.next_request_s) continue;
        if (hole.attempts >= options_.resend_max_attempts) {
          give_up.push_back(key);
          continue;
        }
        requestHoles(key.first, stream);
        ++hole.attempts;
        hole.next_request_s = now_s + options_.resend_retry_s;
      } else {
        hole.active = false;
        // A lost last message shows no hole: ask when the stream has not moved for a while and
        // either lags the others, or has been quiet long enough that its very last message (the
        // end of a run, or of the only stream) may be the one lost.
        if (hole.tail_complete != stream.complete_sim_utime) {
          hole.tail_complete = stream.complete_sim_utime;
          hole.tail_since_s = now_s;
        } else {
          const bool lagging = stream.complete_sim_utime < most_complete;
          const double wait_s = lagging ? options_.resend_retry_s : kQuietTailRequestS;
          if (now_s - hole.tail_since_s > wait_s && now_s >= hole.next_request_s) {
            node_.requestResend(stripPrefix(key.first), stream.next_contiguous, -1);
            ++resend_requests_;
            hole.next_request_s = now_s + wait_s;
          }
        }
      }
    }
    for (const auto& key : give_up) {
      const attsim::logger::StreamStats* stream = tracker_.find(key);
      spdlog::error("{}: gave up on seq {}..{} of publisher {} after {} resend requests", key.first,
                    stream->next_contiguous, stream->early.begin()->first - 1, key.second,
                    options_.resend_max_attempts);
      tracker_.giveUpFront(key);
      holes_[key].active = false;
    }
  }

  void close() {
    if (!write_failed_) {
      try {
        writer_.flush();
      } catch (const std::exception& error) {
        onWriteFailure(error.what());
      }
    }
    writer_.close();
  }

  bool writeFailed() const { return write_failed_; }

  void reportAtExit() const {
    if (write_failed_) {
      spdlog::error(
          "the log is incomplete: writing stopped at sim time {:.6f} s ({}); {} events "
          "received after that were not written",
          attsim::microsToSeconds(failed_at_complete_), failure_, events_dropped_);
    }
    spdlog::info("wrote {} events, {} bytes in {} part(s) ending {}", writer_.eventsWritten(),
                 writer_.bytesWritten(), writer_.partCount(), writer_.currentPartPath());
    for (const auto& [key, stream] : tracker_.streams()) {
      const bool bad = stream.missingNow() > 0 || stream.lost > 0;
      const auto level = bad ? spdlog::level::warn : spdlog::level::info;
      spdlog::log(level,
                  "{} publisher {}: {} msgs, seq {}..{}, gaps detected {}, missing {}, lost {}, "
                  "duplicates {}",
                  key.first, key.second, stream.received, stream.first_seq, stream.highest_seq,
                  stream.gaps_detected, stream.missingNow(), stream.lost, stream.duplicates);
    }
    spdlog::info("sequence gaps: detected {}, missing in log {}, given up {}, resend requests {}",
                 tracker_.totalGapsDetected(), tracker_.totalMissingNow(), tracker_.totalLost(),
                 resend_requests_);
  }

  std::int64_t missingInLog() const { return tracker_.totalMissingNow() + tracker_.totalLost(); }

 private:
  struct HoleState {
    bool active = false;
    std::int64_t front = 0;
    int attempts = 0;
    double next_request_s = 0.0;
    std::int64_t tail_complete = -2;
    double tail_since_s = 0.0;
  };

  static void onRawMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                           Recorder* self) {
    self->record(*rbuf, channel);
  }

  void record(const lcm::ReceiveBuffer& rbuf, const std::string& channel) {
    // Only the simulation-time streams are sequenced: in lockstep every process publishes
    // HEARTBEAT and RESEND with the same publisher_id (--instance), so seq numbers on those
    // channels collide and say nothing about loss; they are written as they come.
    attsim::logger::PayloadHeader header;
    if (attsim::logger::peekAttsimHeader(rbuf.data, rbuf.data_size, &header) &&
        attsim::logger::isScheduledType(header.fingerprint) && sequenced(header.publisher_id)) {
      const auto verdict = tracker_.observe(channel, header.publisher_id, header.seq,
                                            header.sim_utime, /*scheduled=*/true);
      // A resent copy (or a duplicate datagram) of a seq already on disk is not written twice.
      if (verdict == SequenceTracker::Verdict::kDuplicate) return;
    }
    if (write_failed_) {
      ++events_dropped_;
    } else {
      try {
        writer_.write(channel, rbuf.data, rbuf.data_size, rbuf.recv_utime);
      } catch (const std::exception& error) {
        ++events_dropped_;
        onWriteFailure(error.what());
      }
    }
    // The first report goes out at once: a lockstep dynamics holds at its window from t = 0
    // until it hears from the logger (dynamics_main.cpp), whatever --progress-step says.
    const std::int64_t complete = tracker_.completeSimUtime();
    if (complete >= 0 &&
        (last_reported_complete_ < 0 ||
         complete - last_reported_complete_ >= attsim::secondsToMicros(options_.progress_step_s))) {
      flushAndReport();
    }
  }

  // Lockstep publisher ids are --instance numbers (1 + restarts; protocol.md), or start times in
  // us (LcmNode's default: test and tool publishers). A scheduled message with any other id is no
  // attsim process's (forged or corrupt; issue 10). It is written like everything else but not
  // sequenced: a resend request names a channel, not a publisher, so its "holes" were
  // re-requested from the real owner, which republished its whole history every 20 ms per forged
  // stream (a resend storm that drowned a flooded lockstep run: 4.6 M UDP drops in 5 s), and its
  // incompleteness held LOG_PROGRESS back.
  bool sequenced(std::int64_t publisher_id) const {
    constexpr std::int64_t kMaxLockstepInstance = 1'000'000;
    constexpr std::int64_t kMaxPublisherAgeUs =
        30LL * 24 * 3600 * 1'000'000;                                // started <= 30 d ago
    constexpr std::int64_t kClockSlackUs = 24LL * 3600 * 1'000'000;  // clocks a day apart at most
    if (!lockstep_ || (publisher_id >= 1 && publisher_id <= kMaxLockstepInstance)) return true;
    return publisher_id >= node_.startUtime() - kMaxPublisherAgeUs &&
           publisher_id <= attsim::wallUtimeNow() + kClockSlackUs;
  }

  // One resend request per hole (at most kMaxRangesPerRequest, front first).
  void requestHoles(const std::string& channel, const attsim::logger::StreamStats& stream) {
    constexpr int kMaxRangesPerRequest = 32;
    std::int64_t expected = stream.next_contiguous;
    int ranges = 0;
    for (const auto& [seq, sim_utime] : stream.early) {
      if (seq > expected) {
        node_.requestResend(stripPrefix(channel), expected, seq - 1);
        ++resend_requests_;
        if (++ranges >= kMaxRangesPerRequest) break;
      }
      expected = seq + 1;
    }
  }

  std::string stripPrefix(const std::string& channel) const {
    const std::string& prefix = node_.prefix();
    return channel.rfind(prefix, 0) == 0 ? channel.substr(prefix.size()) : channel;
  }

  // The disk is full (or another write error): the log cannot grow any more. Everything before
  // the failing event is a valid log (a half-written last event is ignored by every reader), so
  // the file is closed and left as it is; the logger keeps running, says so in every heartbeat
  // (STATE_ERROR + note) and keeps publishing LOG_PROGRESS from what it receives, so the
  // simulation is not held up by flow control for a log that can no longer be written.
  void onWriteFailure(const std::string& what) {
    if (write_failed_) return;
    write_failed_ = true;
    failure_ = what;
    failed_at_complete_ = std::max<std::int64_t>(tracker_.completeSimUtime(), 0);
    writer_.close();
    spdlog::error(
        "cannot write the log any more: {}; the log ends at sim time {:.6f} s ({} events)"
        "; the simulation goes on, the rest is NOT recorded",
        what, attsim::microsToSeconds(failed_at_complete_), writer_.eventsWritten());
    node_.setState(attsim::heartbeat_t::STATE_ERROR, note());
    // At once, not at the next 1 s heartbeat: a short run may end before that (the disk-full
    // test failed on a quiet machine: a 60 s lockstep run took 0.45 s).
    node_.publishHeartbeat();
  }

  std::string note() const {
    if (write_failed_) {
      return "LOG WRITE FAILED (" + failure_ + "): log ends at sim " +
             std::to_string(attsim::microsToSeconds(failed_at_complete_)) + " s after " +
             std::to_string(writer_.eventsWritten()) + " events; " +
             std::to_string(events_dropped_) + " events not recorded";
    }
    return "events " + std::to_string(writer_.eventsWritten()) + ", gaps detected " +
           std::to_string(tracker_.totalGapsDetected()) + ", missing " +
           std::to_string(tracker_.totalMissingNow()) + ", lost " +
           std::to_string(tracker_.totalLost());
  }

  attsim::LcmNode& node_;
  LoggerOptions options_;
  attsim::logger::LogFileWriter writer_;
  SequenceTracker tracker_;
  bool lockstep_ = false;   // lockstep: publisher ids are --instance numbers
  bool restarted_ = false;  // a restart (--instance > 1): writes a new segment
  // [s wall] between a restarted logger's requests while it has heard no scheduled message.
  static constexpr double kRestartRequestS = 0.5;
  double restart_request_s_ = 0.0;

  bool heardScheduled() const {
    for (const auto& [key, stream] : tracker_.streams()) {
      if (stream.scheduled) return true;
    }
    return false;
  }
  std::map<SequenceTracker::Key, HoleState> holes_;
  std::int64_t last_reported_complete_ = -1;
  bool write_failed_ = false;  // a write or flush failed (disk full): nothing more is written
  std::string failure_;        // its error text
  std::int64_t failed_at_complete_ = 0;  // [us sim] complete mark when it failed
  std::int64_t events_dropped_ = 0;      // [-] events received after the failure
  std::int64_t gaps_in_heartbeat_ = 0;   // [-] tracker gaps already added to the node's seq_gaps
  std::int64_t resend_requests_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"attsim-logger: records LCM channels to a standard LCM event log"};
  attsim::NodeOptions node_options;
  attsim::addNodeOptions(app, node_options);
  LoggerOptions options;
  app.add_option("--channels", options.channels,
                 "LCM regex of channels to record (after --prefix)");
  app.add_option("-o,--output", options.output,
                 "event log path (default RUN_DIR/log.lcm, else ./log.lcm); parts LOG.1, LOG.2...");
  app.add_option("--flush-interval", options.flush_interval_ms, "ms of wall time between flushes")
      ->check(CLI::PositiveNumber);
  app.add_option("--split-mb", options.split_mb, "start a new part past this size (MB); 0: never")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--recv-buf-mb", options.recv_buf_mb,
                 "udpm receive buffer to ask for (MB; capped by net.core.rmem_max)")
      ->check(CLI::NonNegativeNumber);
  app.add_option(
         "--progress-step", options.progress_step_s,
         "also flush and publish LOG_PROGRESS when the log is complete this much further (s sim)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  attsim::setupLogging("attsim-logger", node_options.log_level);

  try {
    const attsim::Scenario scenario =
        attsim::Scenario::load(node_options.scenario_file, node_options.sets);
    const std::string clock =
        node_options.clock.empty() ? scenario.getString("run.clock") : node_options.clock;
    const bool lockstep = clock == "lockstep";
    if (lockstep) {
      // Nothing is lost by waiting in lockstep (the dynamics waits for the log at its window),
      // so a hole is asked for as long as the others wait for a lost input, up to half of
      // run.lockstep_timeout (then it is counted lost and the run goes on before the dynamics
      // would time out). 20 requests, 0.4 s, gave a hole up on a loaded machine (load 17)
      // while its owner still held it: the zero-gap test failed.
      const double give_up_after_s = 0.5 * scenario.getDouble("run.lockstep_timeout");
      options.resend_max_attempts =
          std::max(options.resend_max_attempts,
                   static_cast<int>(std::ceil(give_up_after_s / options.resend_retry_s)));
    }
    if (options.output.empty()) {
      options.output = node_options.run_dir.empty() ? "log.lcm" : node_options.run_dir + "/log.lcm";
    }
    if (!lockstep) {
      // At SCHED_FIFO (attsim run --realtime-priority) every process starts at one priority; the
      // logger is off the control chain but wakes for every datagram, so it goes one below the
      // rest and the chain preempts it (before LCM's receive thread is created: it inherits).
      if (const std::string problem = attsim::raiseFifoPriority(-1); !problem.empty()) {
        spdlog::warn("{}", problem);
      }
    }
    attsim::NodeConfig config = attsim::nodeConfigFrom(node_options, "attsim-logger");
    config.lcm_url = withReceiveBuffer(attsim::resolveLcmUrl(config.lcm_url), options.recv_buf_mb);
    attsim::LcmNode node(config);
    // A restart (--instance 1 + restarts) keeps what the previous logger wrote: a new segment.
    Recorder recorder(node, options, lockstep, options.output, node_options.instance > 1);
    std::string run_id = node_options.run_dir;
    if (const auto slash = run_id.find_last_of('/'); slash != std::string::npos) {
      run_id = run_id.substr(slash + 1);
    }
    recorder.writeScenarioEvent(scenario, run_id);
    recorder.subscribe();
    node.addTimer(options.flush_interval_ms * 1e-3, [&recorder] { recorder.flushAndReport(); });
    if (lockstep) node.addTimer(0.002, [&recorder] { recorder.serviceResends(); });
    node.setState(attsim::heartbeat_t::STATE_RUNNING);
    spdlog::info("recording {} on {} to {} ({} clock)", node.channelName(options.channels),
                 node.url(), options.output, clock);
    node.spin();
    recorder.close();
    recorder.reportAtExit();
    return recorder.writeFailed() ? 1 : 0;
  } catch (const attsim::ScenarioError& error) {
    spdlog::error("{}", error.what());
    return attsim::kConfigErrorExitCode;
  } catch (const std::exception& error) {
    spdlog::error("{}", error.what());
    return 1;
  }
}
