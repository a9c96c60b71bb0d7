// LcmNode: the one piece of LCM plumbing every attsim process uses (DESIGN.md §3, §4).
//
// It owns the lcm::LCM, applies the --prefix to channel names, and gives
//  - typed subscribe with std::function (LCM 1.3.1 has none): it subscribes raw and decodes
//    itself, so a datagram that fails to decode is counted (decode_errors), logged (rate
//    limited) and dropped; it never crashes the process (LCM's generated decode can even throw
//    std::length_error on a negative array length, which LCM's own typed handler would let
//    escape through C code);
//  - publish that fills header.utime / seq / publisher_id and keeps the last history_depth
//    encoded payloads per channel to answer resend requests (channel RESEND) with the same bytes;
//  - receive-side sequencing per (channel, publisher_id): gaps counted, duplicates and older
//    messages dropped, a larger publisher_id taken as a restart. Two delivery policies:
//    Latest (realtime: anything newer) and InOrder (lockstep: strictly in seq order, with resend
//    requests for what is missing, and a loud give-up after a limit);
//  - a loop (spin / spinOnce) that sleeps in ppoll() on LCM's file descriptor until the next
//    CLOCK_MONOTONIC timer or resend deadline: no busy waiting; SIGINT/SIGTERM stop it cleanly;
//  - HEARTBEAT at 1 Hz of wall clock with counters, state, note, sim time, and the achieved rate
//    and period jitter of the process's main output.
//
// Single-threaded: subscribe, publish, timers and spin must all be called from one thread (LCM's
// handle() rule). Only stop() may be called from another thread or a signal handler.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "attsim/header_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/message_checks.hpp"

namespace attsim {

// The LCM instance could not be created (bad URL, or udpm's self test failed).
class NodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What the node knows about a delivered message besides its content.
struct RxInfo {
  std::string channel;            // full channel name as received (prefix included)
  std::int64_t recv_utime = 0;    // [us since Unix epoch] LCM's receive time
  std::int64_t sent_utime = 0;    // [us since Unix epoch] header.utime set by the publisher
  std::int64_t publisher_id = 0;  // [-] header.publisher_id
  std::int64_t seq = 0;           // [-] header.seq
};

enum class Delivery {
  Latest,   // realtime: deliver any message newer than the last one delivered
  InOrder,  // lockstep: deliver strictly in seq order; hold early ones, re-request missing ones
};

struct SubscribeOptions {
  Delivery delivery = Delivery::Latest;
  // A publisher that started (publisher_id = its start time) after this subscription was made
  // is owed from seq 0: whatever of it is missing was lost (e.g. after a restart). One that was
  // already running: true = owed from 0 too (InOrder asks its history for what came before we
  // subscribed: lockstep start-up); false = start at the first message seen.
  bool owed_from_seq0 = false;
  // Each (channel, publisher_id) is its own sequence. false: every publisher on the channel is
  // followed (HEARTBEAT, RESEND, commands: many publishers). true: only the newest publisher_id
  // (latest start time) is; a larger one retires the old stream (restart) and messages from
  // smaller ones are dropped (stale_publisher), so an old instance's data is never mixed in.
  bool newest_publisher_only = false;
  double resend_after_s = 0.005;  // [s] InOrder: wall time a gap may last before the 1st request
  double resend_retry_s = 0.020;  // [s] InOrder: wall time between requests for the same gap
  int resend_max_attempts = 10;   // [-] InOrder: requests for one gap before giving up on it
  std::size_t max_held = 1024;    // [-] InOrder: more held messages than this gives up the gap
  int queue_capacity = 1000;      // [-] LCM's per-subscription queue (LCM's default 30 drops
                                  //     silently when a burst arrives during a long handler)
};

struct NodeCounters {
  std::int64_t msgs_in = 0;          // messages delivered to handlers
  std::int64_t msgs_out = 0;         // messages published by the process (not heartbeats,
                                     // resend requests or resent copies)
  std::int64_t decode_errors = 0;    // datagrams that failed to decode (or had trailing bytes)
  std::int64_t rejected = 0;         // decoded but rejected for content by the caller
  std::int64_t seq_gaps = 0;         // seq numbers found missing on inputs (later resent or not)
  std::int64_t duplicates = 0;       // dropped: seq already delivered/held, or older than that
  std::int64_t stale_publisher = 0;  // dropped (newest_publisher_only): an older publisher_id
  std::int64_t new_publishers = 0;   // publisher_ids first seen on a channel that already had
                                     // one: a restart (or a second publisher)
  std::int64_t resend_requests_sent = 0;
  std::int64_t resend_requests_served = 0;  // requests answered from own history
  std::int64_t resent_msgs = 0;             // payloads republished for those requests
  std::int64_t resend_unavailable = 0;      // requested seq numbers not (or no longer) held
  std::int64_t gaps_given_up = 0;           // InOrder gaps abandoned after the resend limit
  std::int64_t msgs_lost = 0;               // seq numbers skipped by those give-ups
  std::int64_t publish_errors = 0;          // lcm publish() or encode failures
};

struct NodeConfig {
  std::string process_name = "attsim";  // e.g. "attsim-gyro" (heartbeat and log lines)
  std::string lcm_url;                  // empty: $LCM_DEFAULT_URL, else LCM's default
  std::string prefix;                   // prepended to every channel, e.g. "SC1_"
  double heartbeat_period_s = 1.0;      // [s] wall clock; <= 0: no heartbeat
  std::size_t history_depth = 512;      // [-] encoded payloads kept per channel for resends
  bool serve_resend_requests = true;    // subscribe RESEND and answer from history
  bool install_signal_handlers = true;  // SIGINT/SIGTERM make spin() return
  std::int64_t publisher_id = 0;        // [-] header.publisher_id; 0: the start time in us (unique
                                        //     per process). Lockstep: NodeOptions::instance
  // udpm: have the kernel drop datagrams of channels this node does not subscribe to, so LCM's
  // receive thread does not wake for them (core/kernel_channel_filter.hpp). Only for a process
  // whose every subscription goes through subscribe() / subscribeFunction() below (not through
  // lcm() directly: the filter would drop that channel) and names a literal channel; a regex
  // pattern turns it off. $ATTSIM_KERNEL_CHANNEL_FILTER=0 turns it off too.
  bool kernel_channel_filter = false;
};

// Node configuration from the common command-line options.
NodeConfig nodeConfigFrom(const NodeOptions& options, const std::string& process_name);

// The URL LCM will use: explicit, else $LCM_DEFAULT_URL, else LCM's built-in default.
std::string resolveLcmUrl(const std::string& explicit_url);

class LcmNode;

namespace detail {
// A decoded message waiting for delivery, type-erased so the sequencing is not a template.
struct Pending {
  RxInfo info;
  std::function<void(const RxInfo&)> deliver;
  // firstInvalidField() of the decoded message ("" when it holds finite numbers, consistent
  // lengths, valid strings). Such a message is sequenced and handed to the handler (which counts
  // the rejection) only when its (channel, publisher_id) stream already exists: a corrupt or
  // hostile datagram with an unknown publisher_id must not create a stream, and must not retire
  // the real publisher's stream as a "restart" (newest_publisher_only).
  std::string invalid_content;
};

struct StreamState {
  std::int64_t publisher_id = 0;
  std::int64_t next_seq = 0;             // Latest: last delivered + 1; InOrder: next to deliver
  std::int64_t highest_seen = -1;        // for gap counting
  std::map<std::int64_t, Pending> held;  // InOrder: early messages by seq
  bool gap_active = false;               // InOrder: next_seq is missing while later ones are held
  std::int64_t gap_front = 0;            // next_seq when the current gap was detected
  double next_request_s = 0.0;           // [s] monotonic deadline of the next resend request
  int attempts = 0;                      // resend requests sent for the current gap
};

class SubscriptionBase {
 public:
  SubscriptionBase(std::string pattern, SubscribeOptions options)
      : pattern_(std::move(pattern)), options_(options), subscribed_utime_(wallUtimeNow()) {}
  virtual ~SubscriptionBase() = default;
  SubscriptionBase(const SubscriptionBase&) = delete;
  SubscriptionBase& operator=(const SubscriptionBase&) = delete;

  // Decodes one datagram into *out. False (with *error) when it is not a valid message.
  virtual bool decode(const lcm::ReceiveBuffer& rbuf, const std::string& channel, Pending* out,
                      std::string* error) const = 0;
  virtual const char* typeName() const = 0;

  const std::string& pattern() const { return pattern_; }
  const SubscribeOptions& options() const { return options_; }
  std::int64_t subscribedUtime() const { return subscribed_utime_; }
  using StreamKey = std::pair<std::string, std::int64_t>;  // (full channel, publisher_id)
  std::map<StreamKey, StreamState>& streams() { return streams_; }
  std::map<std::string, std::int64_t>& newestPublisher() { return newest_publisher_; }
  LcmNode* node = nullptr;

 private:
  std::string pattern_;
  SubscribeOptions options_;
  std::int64_t subscribed_utime_;  // [us since Unix epoch] when the subscription was made
  std::map<StreamKey, StreamState> streams_;
  std::map<std::string, std::int64_t> newest_publisher_;  // by full channel
};

template <class Msg>
class TypedSubscription final : public SubscriptionBase {
 public:
  using Handler = std::function<void(const Msg&, const RxInfo&)>;
  TypedSubscription(std::string pattern, SubscribeOptions options, Handler handler)
      : SubscriptionBase(std::move(pattern), options), handler_(std::move(handler)) {}

  bool decode(const lcm::ReceiveBuffer& rbuf, const std::string& channel, Pending* out,
              std::string* error) const override {
    // Before the generated decode: it overflows on some string lengths (message_checks.hpp).
    if (std::string problem = wireLayoutProblem<Msg>(rbuf.data, static_cast<int>(rbuf.data_size));
        !problem.empty()) {
      std::int64_t fingerprint = 0;
      if (readFingerprint(rbuf.data, static_cast<int>(rbuf.data_size), &fingerprint) &&
          fingerprint == Msg::getHash()) {
        *error = problem;
        return false;
      }
      // Another type: let decode() say "fingerprint mismatch" as before.
    }
    auto msg = std::make_shared<Msg>();
    int status = -1;
    try {
      status = msg->decode(rbuf.data, 0, static_cast<int>(rbuf.data_size));
    } catch (const std::exception& e) {
      // Generated decode resizes vectors by a length read from the wire: a corrupt negative or
      // huge length throws (std::length_error, std::bad_alloc) instead of returning < 0.
      *error = std::string("decode threw ") + e.what();
      return false;
    }
    if (status < 0) {
      *error =
          "not a valid " + std::string(Msg::getTypeName()) + " (fingerprint mismatch or truncated)";
      return false;
    }
    if (static_cast<std::uint32_t>(status) != rbuf.data_size) {
      *error = std::to_string(rbuf.data_size - static_cast<std::uint32_t>(status)) +
               " trailing bytes after a " + Msg::getTypeName();
      return false;
    }
    out->info.channel = channel;
    out->info.recv_utime = rbuf.recv_utime;
    out->info.sent_utime = msg->header.utime;
    out->info.publisher_id = msg->header.publisher_id;
    out->info.seq = msg->header.seq;
    out->invalid_content = firstInvalidField(*msg);
    const Handler* handler = &handler_;
    out->deliver = [handler, msg](const RxInfo& info) { (*handler)(*msg, info); };
    return true;
  }
  const char* typeName() const override { return Msg::getTypeName(); }

 private:
  Handler handler_;
};
}  // namespace detail

class LcmNode {
 public:
  using TimerId = std::int64_t;

  // Throws NodeError when LCM cannot be created for the URL.
  explicit LcmNode(NodeConfig config);
  LcmNode(const NodeOptions& options, const std::string& process_name);
  ~LcmNode();
  LcmNode(const LcmNode&) = delete;
  LcmNode& operator=(const LcmNode&) = delete;

  const std::string& processName() const { return config_.process_name; }
  const std::string& prefix() const { return config_.prefix; }
  const std::string& url() const { return url_; }  // as resolved; LCM's default spelled out
  // Channel name on the bus: prefix + channel.
  std::string channelName(const std::string& channel) const { return config_.prefix + channel; }
  std::int64_t publisherId() const { return publisher_id_; }
  std::int64_t startUtime() const { return start_utime_; }

  // Typed subscription on prefix + channel (an LCM regex). The handler runs inside spin*().
  template <class Msg>
  void subscribe(const std::string& channel, std::function<void(const Msg&, const RxInfo&)> handler,
                 SubscribeOptions options = {}) {
    addSubscription(std::make_unique<detail::TypedSubscription<Msg>>(channelName(channel), options,
                                                                     std::move(handler)));
  }

  // Raw LCM subscription on a full channel name (prefix included), known to the kernel filter.
  template <class Context>
  lcm::Subscription* subscribeFunction(const std::string& full_channel,
                                       void (*handler)(const lcm::ReceiveBuffer*,
                                                       const std::string&, Context*),
                                       Context* context) {
    widenKernelFilter(full_channel);
    lcm::Subscription* sub = lcm_.subscribeFunction(full_channel, handler, context);
    if (sub != nullptr) establishKernelFilter(full_channel);
    return sub;
  }

  // The channels the kernel filter keeps (full names), empty when no filter is attached.
  std::vector<std::string> kernelFilterChannels() const;

  // Publishes a copy of msg on prefix + channel with header.utime (wall us), header.seq (+1 per
  // channel from 0) and header.publisher_id filled in; header.sim_utime is the caller's.
  // Returns the seq given, or -1 if it could not be encoded. A failed lcm publish still
  // consumes the seq and keeps the payload, so receivers see a gap and can ask for it.
  // Variable-length arrays: LCM's encode does not check vector sizes against their length
  // field, so the caller must.
  template <class Msg>
  std::int64_t publish(const std::string& channel, const Msg& msg) {
    return publishTyped(channelName(channel), msg, /*internal=*/false);
  }

  // Asks the owner of prefix + channel to republish seq [first_seq, last_seq] (-1: all after).
  void requestResend(const std::string& channel, std::int64_t first_seq, std::int64_t last_seq);
  // Lockstep helper: for every InOrder stream on prefix + channel (each publisher followed), asks
  // for everything from the next seq it is owed (use it when a message due by now has not arrived).
  // With nothing received yet on an InOrder subscription owed from seq 0, asks for seq 0 onwards,
  // at most once per 0.1 s per channel. False if the channel has no InOrder stream to ask for
  // (true also when a nothing-heard request was held back: the caller need not ask itself).
  bool requestMissing(const std::string& channel);

  // Periodic wall-clock timer (CLOCK_MONOTONIC, absolute deadlines, missed ticks skipped).
  TimerId addTimer(double period_s, std::function<void()> callback);
  void cancelTimer(TimerId id);

  // Serves messages, timers and resend deadlines until stop() or SIGINT/SIGTERM. Publishes a
  // heartbeat on entry and a STATE_STOPPING heartbeat on exit.
  void spin();
  // Waits up to max_wait_s (less if a timer is due) for messages, handles what is there, runs
  // due timers. Returns the number of LCM messages handled. Rethrows a handler's exception.
  int spinOnce(double max_wait_s);
  // spinOnce until done() or timeout_s of wall time or stop; returns done().
  bool spinUntil(const std::function<bool()>& done, double timeout_s);
  // Async-signal-safe and thread-safe: makes spin() return.
  void stop();
  bool stopRequested() const;

  // Heartbeat content (heartbeat_t::STATE_*).
  void setState(std::int8_t state, const std::string& note = std::string());
  void setNote(const std::string& note) { note_ = note; }
  void setSimUtime(std::int64_t sim_utime) { sim_utime_ = sim_utime; }
  std::int8_t state() const { return state_; }
  // Every publish on prefix + channel feeds mainOutputStats(): rate and jitter in the heartbeat.
  void setMainOutput(const std::string& channel, double configured_rate_hz);
  PeriodStats& mainOutputStats() { return main_output_stats_; }
  void publishHeartbeat();

  const NodeCounters& counters() const { return counters_; }
  // For messages that decoded but failed the caller's content checks (NaN, bad sizes).
  void countRejected();
  void countRejected(const std::string& channel, const std::string& reason);
  // For a process that sequences some inputs itself (the logger's raw subscription): adds its
  // newly found missing seq numbers to the heartbeat's seq_gaps.
  void addSeqGaps(std::int64_t missing) { counters_.seq_gaps += missing; }

  // The underlying LCM, e.g. for raw publish in tests or lcm::LogFile-free tools. With
  // NodeConfig::kernel_channel_filter, subscribe through this node, never lcm() directly: the
  // kernel would drop that channel.
  lcm::LCM& lcm() { return lcm_; }

 private:
  struct History {
    std::int64_t next_seq = 0;
    std::deque<std::vector<std::uint8_t>> payloads;  // payloads[i] has seq first_seq + i
    std::int64_t first_seq = 0;
  };
  struct Timer {
    double period_s = 1.0;
    double next_s = 0.0;
    std::function<void()> callback;
  };
  struct RateLimit {
    double last_s = -1e300;
    std::int64_t suppressed = 0;
  };
  // Newest header.sim_utime sequenced on the newest_publisher_only subscriptions, and when: what
  // a restart's first message is checked against (plausibleRestartTime, issue 10).
  struct SimTimeSeen {
    std::int64_t sim_utime = -1;  // [us] simulation time; -1: nothing sequenced yet
    double wall_s = 0.0;          // [s] monotonic, when it was sequenced
  };

  template <class Msg>
  std::int64_t publishTyped(const std::string& full_channel, const Msg& msg, bool internal) {
    History& history = histories_[full_channel];
    Msg out = msg;
    out.header.utime = wallUtimeNow();
    out.header.seq = history.next_seq;
    // Heartbeats and resend requests are wall-clock traffic, never part of a deterministic
    // payload: they carry the start-time id so that processes sharing a lockstep --instance id
    // stay distinct streams (and a restart is still a larger id).
    out.header.publisher_id = internal ? wall_publisher_id_ : publisher_id_;
    const int size = out.getEncodedSize();
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    if (size <= 0 || out.encode(bytes.data(), 0, size) != size) {
      noteEncodeFailure(full_channel);
      return -1;
    }
    return publishEncoded(full_channel, history, std::move(bytes), internal);
  }

  void addSubscription(std::unique_ptr<detail::SubscriptionBase> subscription);
  // Kernel channel filter. Before LCM subscribes to pattern: a regex gives the filter up (removes
  // it if attached), an attached filter is widened to a name, so nothing on the new channel is
  // dropped once LCM takes it. After LCM's first subscription (which made its receive socket):
  // the socket is found and the filter attached. giveUpKernelFilter removes it for good (logged
  // at info when unexpected).
  void widenKernelFilter(const std::string& pattern);
  void establishKernelFilter(const std::string& pattern);
  void keepChannelInKernel(const std::string& channel);
  void giveUpKernelFilter(const std::string& why, bool unexpected);
  static void onRawMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                           detail::SubscriptionBase* subscription);
  static void onResendRequest(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                              LcmNode* node);
  void handleDatagram(detail::SubscriptionBase& subscription, const lcm::ReceiveBuffer& rbuf,
                      const std::string& channel);
  void handleResendRequest(const lcm::ReceiveBuffer& rbuf, const std::string& channel);
  void deliver(detail::Pending& pending);
  void drainHeld(detail::SubscriptionBase& subscription, detail::StreamState& stream);
  void updateGap(const detail::SubscriptionBase& subscription, detail::StreamState& stream,
                 double now_s);
  // False when a new publisher_id's first message (header.sim_utime) is too far ahead to be a
  // restart: a forged or corrupt datagram.
  bool plausibleRestartTime(std::int64_t sim_utime) const;
  void giveUpGap(detail::SubscriptionBase& subscription, const std::string& channel,
                 detail::StreamState& stream, const char* why);
  void serviceGaps(double now_s);
  double earliestDeadline() const;
  void runDueTimers(double now_s);
  std::int64_t publishEncoded(const std::string& full_channel, History& history,
                              std::vector<std::uint8_t>&& bytes, bool internal);
  void sendResendRequest(const std::string& full_channel, std::int64_t first_seq,
                         std::int64_t last_seq);
  void noteEncodeFailure(const std::string& full_channel);
  // True when a message about key may be logged now (at most one per second per key).
  bool rateLimited(const std::string& key, std::int64_t* suppressed);

  NodeConfig config_;
  std::string url_;
  lcm::LCM lcm_;
  std::int64_t start_utime_ = 0;
  std::int64_t publisher_id_ = 0;       // data messages (lockstep: deterministic --instance)
  std::int64_t wall_publisher_id_ = 0;  // heartbeats and resend requests: unique start time
  int wake_pipe_[2] = {-1, -1};         // stop() writes here to wake ppoll from another thread
  // Kernel channel filter: wanted and still possible; the udpm port; the UDP sockets bound to it
  // before LCM made its receive socket (at the first subscription), then that socket (LCM owns
  // it) and the channels kept.
  bool filter_possible_ = false;
  std::uint16_t filter_port_ = 0;
  std::vector<int> sockets_before_;
  int filter_fd_ = -1;
  std::vector<std::string> filter_channels_;
  std::atomic<bool> stop_requested_{false};
  std::exception_ptr pending_exception_;

  std::vector<std::unique_ptr<detail::SubscriptionBase>> subscriptions_;
  std::map<std::string, History> histories_;
  std::map<TimerId, Timer> timers_;
  TimerId next_timer_id_ = 1;
  std::map<std::string, RateLimit> rate_limits_;
  SimTimeSeen sim_time_seen_;
  // [s] monotonic time of requestMissing's last "from seq 0" request, by full channel, for the
  // channels nothing has been heard on (at most one per 0.1 s each).
  std::map<std::string, double> nothing_heard_request_s_;

  NodeCounters counters_;
  std::int8_t state_ = heartbeat_t::STATE_STARTING;
  std::string note_;
  std::int64_t sim_utime_ = 0;
  std::string main_output_channel_;
  PeriodStats main_output_stats_;
};

}  // namespace attsim
