#include "core/lcm_node.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <limits>
#include <map>

#include "core/channels.hpp"
#include "core/kernel_channel_filter.hpp"
#include "core/receive_memory.hpp"

namespace attsim {
namespace {

constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";  // LCM 1.3.1 default
// Messages handled per spinOnce before timers get their turn, so a flood cannot starve the
// heartbeat or resend deadlines.
constexpr int kMaxMessagesPerSpin = 1000;
constexpr double kLogIntervalS = 1.0;  // [s] at most one log line per key per second

// a + b, clamped to the int64 range instead of overflowing: the counters below add amounts that
// come off the wire (a hostile seq or resend range may be near INT64_MAX), and a heartbeat must
// never carry a wrapped, negative count.
std::int64_t saturatingAdd(std::int64_t a, std::int64_t b) {
  std::int64_t sum = 0;
  if (!__builtin_add_overflow(a, b, &sum)) return sum;
  return b > 0 ? std::numeric_limits<std::int64_t>::max()
               : std::numeric_limits<std::int64_t>::min();
}

// A new publisher_id on a newest_publisher_only channel retires the stream followed so far (a
// restart). A restart resumes at or before the simulation time it left (the dynamics from its
// checkpoint, the others from the inputs they hear), so one whose first message is far AHEAD of
// every simulation time this node has seen is not a restart but a forged or corrupt datagram
// (issue 10): it is rejected, not sequenced, and the real stream stays. The lead allowed: 10 s,
// plus twice the wall time since that newest time was seen (realtime: a restart takes wall time,
// during which simulation time goes on at 1x).
constexpr std::int64_t kRestartMaxLeadUs = 10'000'000;  // [us]
constexpr double kRestartLeadPerWallS = 2.0;            // [s sim / s wall]

// header.sim_utime read off the wire: every attsim message opens with header_t (int64 utime,
// sim_utime, seq, publisher_id; big-endian) after the 8-byte fingerprint (tests/faults/
// node_gate_test checks this for every type). False when the datagram is too short.
bool wireHeaderSimUtime(const lcm::ReceiveBuffer& rbuf, std::int64_t* sim_utime) {
  constexpr std::size_t kOffset = 8 + 8;
  if (rbuf.data == nullptr || rbuf.data_size < kOffset + 8) return false;
  const auto* bytes = static_cast<const std::uint8_t*>(rbuf.data) + kOffset;
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];
  *sim_utime = static_cast<std::int64_t>(value);
  return true;
}

// requestMissing on a channel where nothing has been heard yet (a lockstep consumer owed from seq
// 0 waiting for its first input): the publisher has most likely not started, so asking every few
// ms is noise. The controller did so for the ~1 s between its start and the dynamics' (attsim run
// starts the dynamics last): 270 of a 120 s lockstep run's 434 RESEND requests, each multicast to
// every process (issue 9). At most one such request per channel per this period; a lost first
// message then costs at most this much once.
constexpr double kNothingHeardRequestS = 0.1;  // [s] wall time

// Process-wide: SIGINT/SIGTERM set the flag and write a byte to the pipe, which every node's
// ppoll also watches. (The signal may land on LCM's receive thread, so a flag alone would only
// be seen at the next timer.) Both operations are async-signal-safe.
std::atomic<bool> g_signal_stop{false};
int g_signal_pipe[2] = {-1, -1};

extern "C" void onStopSignal(int /*signo*/) {
  g_signal_stop.store(true);
  if (g_signal_pipe[1] >= 0) {
    const char byte = 's';
    [[maybe_unused]] const ssize_t n = write(g_signal_pipe[1], &byte, 1);
  }
}

void installStopSignalHandlers() {
  static bool installed = false;
  if (installed) return;
  installed = true;
  if (pipe2(g_signal_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    g_signal_pipe[0] = g_signal_pipe[1] = -1;
  }
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: ppoll returns EINTR
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

void drainFd(int fd) {
  char buffer[64];
  while (fd >= 0 && read(fd, buffer, sizeof buffer) > 0) {
  }
}

// Start time in us, unique within the process (tests create several nodes in one process).
std::int64_t uniquePublisherId(std::int64_t start_utime) {
  static std::atomic<std::int64_t> last{0};
  std::int64_t previous = last.load();
  std::int64_t id = start_utime;
  do {
    id = std::max(start_utime, previous + 1);
  } while (!last.compare_exchange_weak(previous, id));
  return id;
}

}  // namespace

std::string resolveLcmUrl(const std::string& explicit_url) {
  if (!explicit_url.empty()) return explicit_url;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && env[0] != '\0') return env;
  return kLcmDefaultUrl;
}

NodeConfig nodeConfigFrom(const NodeOptions& options, const std::string& process_name) {
  NodeConfig config;
  config.process_name = process_name;
  config.lcm_url = options.lcm_url;
  config.prefix = options.prefix;
  return config;
}

LcmNode::LcmNode(const NodeOptions& options, const std::string& process_name)
    : LcmNode(nodeConfigFrom(options, process_name)) {}

LcmNode::LcmNode(NodeConfig config)
    : config_(std::move(config)),
      url_(resolveLcmUrl(config_.lcm_url)),
      lcm_(url_),
      start_utime_(wallUtimeNow()),
      wall_publisher_id_(uniquePublisherId(start_utime_)) {
  publisher_id_ = config_.publisher_id > 0 ? config_.publisher_id : wall_publisher_id_;
  // Once per process, before the first subscription allocates LCM's receive ring: its pages
  // resident from the start, not as deep as the receive backlog has ever reached (issue 10 soak:
  // RSS crept up after warm-up with a flat heap; core/receive_memory.hpp).
  static const bool receive_memory_reserved = reserveReceiveMemory();
  if (!receive_memory_reserved) {
    spdlog::debug("could not reserve the LCM receive memory (mallopt refused)");
  }
  if (!lcm_.good()) {
    throw NodeError("cannot create LCM for URL '" + url_ +
                    "': check the URL; for udpm:// multicast must be routed on the interface "
                    "(ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo); LCM's own "
                    "message, if any, is printed above");
  }
  if (pipe2(wake_pipe_, O_NONBLOCK | O_CLOEXEC) != 0) {
    throw NodeError(std::string("pipe2 failed: ") + std::strerror(errno));
  }
  if (config_.install_signal_handlers) installStopSignalHandlers();
  if (config_.kernel_channel_filter) {
    const char* env = std::getenv("ATTSIM_KERNEL_CHANNEL_FILTER");
    filter_port_ = udpmPort(url_);
    filter_possible_ = filter_port_ != 0 && !(env != nullptr && std::string(env) == "0");
    // Before the first subscription, which makes LCM's receive socket.
    if (filter_possible_) sockets_before_ = udpSocketsBoundTo(filter_port_);
  }
  if (config_.serve_resend_requests) {
    lcm::Subscription* sub =
        subscribeFunction(channelName(channels::kResend), &LcmNode::onResendRequest, this);
    if (sub != nullptr) sub->setQueueCapacity(1000);
  }
  if (config_.heartbeat_period_s > 0.0) {
    addTimer(config_.heartbeat_period_s, [this] { publishHeartbeat(); });
  }
  spdlog::debug("LcmNode {} on {} prefix '{}' publisher_id {}", config_.process_name, url_,
                config_.prefix, publisher_id_);
}

LcmNode::~LcmNode() {
  for (int& fd : wake_pipe_) {
    if (fd >= 0) close(fd);
    fd = -1;
  }
}

// ---------------------------------------------------------------------------------- receive

void LcmNode::addSubscription(std::unique_ptr<detail::SubscriptionBase> subscription) {
  subscription->node = this;
  const std::string pattern = subscription->pattern();
  widenKernelFilter(pattern);
  lcm::Subscription* sub =
      lcm_.subscribeFunction(pattern, &LcmNode::onRawMessage, subscription.get());
  if (sub == nullptr) throw NodeError("LCM refused subscription to '" + pattern + "'");
  sub->setQueueCapacity(subscription->options().queue_capacity);
  // Kept before anything else may throw: LCM now holds a pointer to it.
  subscriptions_.push_back(std::move(subscription));
  establishKernelFilter(pattern);
}

void LcmNode::widenKernelFilter(const std::string& pattern) {
  if (!filter_possible_) return;
  if (!isLiteralChannel(pattern)) {
    giveUpKernelFilter("'" + pattern + "' is a pattern, not a channel name", false);
    return;
  }
  if (filter_fd_ >= 0) keepChannelInKernel(pattern);
}

void LcmNode::establishKernelFilter(const std::string& pattern) {
  // A pattern gave the filter up in widenKernelFilter, before LCM subscribed.
  if (!filter_possible_ || filter_fd_ >= 0) return;
  const std::vector<int> now = udpSocketsBoundTo(filter_port_);
  std::vector<int> fresh;
  std::set_difference(now.begin(), now.end(), sockets_before_.begin(), sockets_before_.end(),
                      std::back_inserter(fresh));
  if (fresh.size() != 1) {
    giveUpKernelFilter(std::to_string(fresh.size()) + " new UDP sockets on port " +
                           std::to_string(filter_port_) + " after LCM's first subscription",
                       true);
    return;
  }
  filter_fd_ = fresh.front();
  keepChannelInKernel(pattern);
}

void LcmNode::keepChannelInKernel(const std::string& channel) {
  if (std::find(filter_channels_.begin(), filter_channels_.end(), channel) ==
      filter_channels_.end()) {
    filter_channels_.push_back(channel);
  }
  std::string error;
  if (!attachSocketFilter(
          filter_fd_, channelFilterProgram(filter_channels_, kUdpFilterPayloadOffset), &error)) {
    giveUpKernelFilter(error, true);
    return;
  }
  spdlog::debug("{}: kernel keeps {} channel(s) on LCM's socket (fd {}), newest {}",
                config_.process_name, filter_channels_.size(), filter_fd_, channel);
}

void LcmNode::giveUpKernelFilter(const std::string& why, bool unexpected) {
  if (filter_fd_ >= 0 && !detachSocketFilter(filter_fd_)) {
    // Left attached it would drop a channel now subscribed: no run may go on like that.
    throw NodeError("cannot remove the kernel channel filter: " +
                    std::string(std::strerror(errno)));
  }
  filter_possible_ = false;
  filter_fd_ = -1;
  filter_channels_.clear();
  if (unexpected) {
    spdlog::info("{}: no kernel channel filter (every datagram wakes LCM's receive thread): {}",
                 config_.process_name, why);
  } else {
    spdlog::debug("{}: no kernel channel filter: {}", config_.process_name, why);
  }
}

std::vector<std::string> LcmNode::kernelFilterChannels() const {
  return filter_fd_ >= 0 ? filter_channels_ : std::vector<std::string>{};
}

void LcmNode::onRawMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                           detail::SubscriptionBase* subscription) {
  LcmNode* node = subscription->node;
  // Nothing may propagate through LCM's C frames: keep the exception, rethrow after handle().
  try {
    node->handleDatagram(*subscription, *rbuf, channel);
  } catch (...) {
    if (!node->pending_exception_) node->pending_exception_ = std::current_exception();
  }
}

void LcmNode::handleDatagram(detail::SubscriptionBase& subscription, const lcm::ReceiveBuffer& rbuf,
                             const std::string& channel) {
  detail::Pending pending;
  std::string error;
  if (!subscription.decode(rbuf, channel, &pending, &error)) {
    ++counters_.decode_errors;
    std::int64_t suppressed = 0;
    if (rateLimited("decode:" + channel, &suppressed)) {
      spdlog::warn(
          "dropped undecodable datagram on {} ({} bytes, expected {}): {}{}", channel,
          rbuf.data_size, subscription.typeName(), error,
          suppressed > 0 ? fmt::format(" [{} more since last report]", suppressed) : std::string());
    }
    return;
  }

  const SubscribeOptions& options = subscription.options();
  const RxInfo& info = pending.info;
  auto& streams = subscription.streams();
  auto& newest = subscription.newestPublisher();
  if (!pending.invalid_content.empty() &&
      streams.find({channel, info.publisher_id}) == streams.end()) {
    countRejected(channel, pending.invalid_content + " (from unknown publisher_id " +
                               std::to_string(info.publisher_id) + ", not sequenced)");
    return;
  }
  auto newest_found = newest.find(channel);
  const bool channel_known = newest_found != newest.end();
  if (options.newest_publisher_only && channel_known) {
    const std::int64_t current_id = newest_found->second;
    if (info.publisher_id < current_id) {
      // An older instance (or a late datagram from it) after a restart: never mix the two.
      ++counters_.stale_publisher;
      return;
    }
    if (info.publisher_id > current_id) {
      std::int64_t sim_utime = 0;
      if (wireHeaderSimUtime(rbuf, &sim_utime) && !plausibleRestartTime(sim_utime)) {
        countRejected(channel,
                      fmt::format("publisher_id {} would replace publisher_id {} (a restart), but "
                                  "its header.sim_utime {} is far ahead of every simulation time "
                                  "seen (newest {}): not a restart, not sequenced",
                                  info.publisher_id, current_id, sim_utime,
                                  std::max(sim_time_seen_.sim_utime, sim_utime_)));
        return;
      }
      auto old = streams.find({channel, current_id});
      if (old != streams.end()) {
        if (!old->second.held.empty()) {
          giveUpGap(subscription, channel, old->second, "its publisher restarted");
        }
        streams.erase(old);
      }
    }
  }
  auto found = streams.find({channel, info.publisher_id});
  if (found == streams.end()) {
    detail::StreamState fresh;
    fresh.publisher_id = info.publisher_id;
    const bool started_after_subscribing = info.publisher_id > subscription.subscribedUtime();
    if (channel_known) {
      ++counters_.new_publishers;
      spdlog::info("new publisher on {}: publisher_id {} (newest before: {}){}", channel,
                   info.publisher_id, newest_found->second,
                   started_after_subscribing ? ", a restart: its sequence is owed from 0" : "");
    }
    fresh.next_seq = options.owed_from_seq0 || started_after_subscribing ? 0 : info.seq;
    fresh.highest_seen = fresh.next_seq - 1;
    found = streams
                .emplace(detail::SubscriptionBase::StreamKey{channel, info.publisher_id},
                         std::move(fresh))
                .first;
  }
  if (!channel_known || info.publisher_id > newest_found->second) {
    newest[channel] = info.publisher_id;
  }
  detail::StreamState& stream = found->second;

  if (info.seq > stream.highest_seen + 1) {
    // Saturating: a hostile seq (up to INT64_MAX) from a new publisher_id must not overflow the
    // counter (found by the hostile-input test: heartbeats carried negative seq_gaps).
    const std::int64_t missing = info.seq - (stream.highest_seen + 1);  // highest_seen >= -1
    counters_.seq_gaps = saturatingAdd(counters_.seq_gaps, missing);
  }
  stream.highest_seen = std::max(stream.highest_seen, info.seq);

  if (info.seq < stream.next_seq || stream.held.count(info.seq) != 0) {
    ++counters_.duplicates;
    return;
  }
  if (options.newest_publisher_only && pending.invalid_content.empty()) {
    std::int64_t sim_utime = 0;
    if (wireHeaderSimUtime(rbuf, &sim_utime) && sim_utime > sim_time_seen_.sim_utime) {
      sim_time_seen_ = SimTimeSeen{sim_utime, monotonicNow()};
    }
  }
  if (options.delivery == Delivery::Latest) {
    stream.next_seq = info.seq + 1;
    deliver(pending);
    return;
  }
  // InOrder
  if (info.seq == stream.next_seq) {
    stream.next_seq = info.seq + 1;
    deliver(pending);
    drainHeld(subscription, stream);
  } else {
    const std::int64_t seq = info.seq;
    stream.held.emplace(seq, std::move(pending));
    if (stream.held.size() > options.max_held) {
      giveUpGap(subscription, channel, stream, "too many messages held behind it");
    }
  }
  updateGap(subscription, stream, monotonicNow());
}

// True unless sim_utime is too far ahead to be a restart's first message: ahead of the node's own
// simulation time (setSimUtime: "now" for this process) by more than the fixed lead, and ahead of
// the newest time it sequenced by more than the lead plus its growth with wall time.
bool LcmNode::plausibleRestartTime(std::int64_t sim_utime) const {
  constexpr double kLeadS = static_cast<double>(kRestartMaxLeadUs) * 1e-6;
  const auto leadS = [sim_utime](std::int64_t from) {
    return (static_cast<double>(sim_utime) - static_cast<double>(from)) * 1e-6;
  };
  if (leadS(sim_utime_) <= kLeadS) return true;
  if (sim_time_seen_.sim_utime < 0) return true;  // nothing sequenced yet: nothing to compare with
  return leadS(sim_time_seen_.sim_utime) <=
         kLeadS + kRestartLeadPerWallS * std::max(0.0, monotonicNow() - sim_time_seen_.wall_s);
}

void LcmNode::deliver(detail::Pending& pending) {
  ++counters_.msgs_in;
  pending.deliver(pending.info);
}

void LcmNode::drainHeld(detail::SubscriptionBase& /*subscription*/, detail::StreamState& stream) {
  while (!stream.held.empty() && stream.held.begin()->first == stream.next_seq) {
    detail::Pending pending = std::move(stream.held.begin()->second);
    stream.held.erase(stream.held.begin());
    ++stream.next_seq;  // before delivering, so a throwing handler leaves the state consistent
    deliver(pending);
  }
}

void LcmNode::updateGap(const detail::SubscriptionBase& subscription, detail::StreamState& stream,
                        double now_s) {
  if (stream.held.empty()) {
    stream.gap_active = false;
    stream.attempts = 0;
    return;
  }
  if (!stream.gap_active || stream.gap_front != stream.next_seq) {
    stream.gap_active = true;
    stream.gap_front = stream.next_seq;
    stream.attempts = 0;
    stream.next_request_s = now_s + subscription.options().resend_after_s;
  }
}

void LcmNode::giveUpGap(detail::SubscriptionBase& subscription, const std::string& channel,
                        detail::StreamState& stream, const char* why) {
  if (stream.held.empty()) return;
  const std::int64_t first_missing = stream.next_seq;
  const std::int64_t resume_seq = stream.held.begin()->first;
  const std::int64_t lost = resume_seq - first_missing;
  ++counters_.gaps_given_up;
  counters_.msgs_lost += lost;
  spdlog::warn(
      "GAVE UP on {} seq {}..{} ({} message(s) from publisher {}) after {} resend request(s): "
      "{}; continuing from seq {}",
      channel, first_missing, resume_seq - 1, lost, stream.publisher_id, stream.attempts, why,
      resume_seq);
  stream.next_seq = resume_seq;
  stream.gap_active = false;
  drainHeld(subscription, stream);
  updateGap(subscription, stream, monotonicNow());
}

void LcmNode::serviceGaps(double now_s) {
  // By index: a handler run by a give-up may add subscriptions.
  for (std::size_t i = 0; i < subscriptions_.size(); ++i) {
    detail::SubscriptionBase* subscription = subscriptions_[i].get();
    if (subscription->options().delivery != Delivery::InOrder) continue;
    for (auto& [key, stream] : subscription->streams()) {
      const std::string& channel = key.first;
      if (!stream.gap_active || now_s < stream.next_request_s) continue;
      if (stream.attempts >= subscription->options().resend_max_attempts) {
        giveUpGap(*subscription, channel, stream, "resend limit reached");
        continue;
      }
      const std::int64_t last_missing = stream.held.begin()->first - 1;
      sendResendRequest(channel, stream.next_seq, last_missing);
      ++stream.attempts;
      stream.next_request_s = now_s + subscription->options().resend_retry_s;
      spdlog::debug("resend request {} seq {}..{} (attempt {})", channel, stream.next_seq,
                    last_missing, stream.attempts);
    }
  }
}

double LcmNode::earliestDeadline() const {
  double earliest = std::numeric_limits<double>::infinity();
  for (const auto& [id, timer] : timers_) earliest = std::min(earliest, timer.next_s);
  for (const auto& subscription : subscriptions_) {
    if (subscription->options().delivery != Delivery::InOrder) continue;
    for (const auto& entry : subscription->streams()) {
      if (entry.second.gap_active) earliest = std::min(earliest, entry.second.next_request_s);
    }
  }
  return earliest;
}

// ----------------------------------------------------------------------------------- resend

void LcmNode::requestResend(const std::string& channel, std::int64_t first_seq,
                            std::int64_t last_seq) {
  sendResendRequest(channelName(channel), first_seq, last_seq);
}

bool LcmNode::requestMissing(const std::string& channel) {
  const std::string full = channelName(channel);
  bool sent = false;
  bool owed_from_start = false;
  for (auto& subscription : subscriptions_) {
    if (subscription->options().delivery != Delivery::InOrder) continue;
    if (subscription->pattern() == full && subscription->options().owed_from_seq0) {
      owed_from_start = true;
    }
    for (const auto& [key, stream] : subscription->streams()) {
      if (key.first != full) continue;
      sendResendRequest(full, stream.next_seq, -1);
      sent = true;
    }
  }
  // Nothing received yet on a stream owed from seq 0 (e.g. the first messages went out before we
  // subscribed): ask for everything, otherwise a lockstep run could wait forever at t = 0. At
  // most once per kNothingHeardRequestS; true also when this call was held back, so that the
  // caller does not fall back to a request of its own (requestResend(channel, 0, -1)).
  if (!sent && owed_from_start) {
    const double now_s = monotonicNow();
    auto [last_request, first_request] = nothing_heard_request_s_.try_emplace(full, now_s);
    if (first_request || now_s - last_request->second >= kNothingHeardRequestS) {
      last_request->second = now_s;
      sendResendRequest(full, 0, -1);
    }
    sent = true;
  }
  return sent;
}

void LcmNode::sendResendRequest(const std::string& full_channel, std::int64_t first_seq,
                                std::int64_t last_seq) {
  resend_request_t request;
  request.header.sim_utime = sim_utime_;
  request.channel = full_channel;
  request.first_seq = first_seq;
  request.last_seq = last_seq;
  request.requester = config_.prefix + config_.process_name;
  if (publishTyped(channelName(channels::kResend), request, /*internal=*/true) >= 0) {
    ++counters_.resend_requests_sent;
  }
}

void LcmNode::onResendRequest(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                              LcmNode* node) {
  try {
    node->handleResendRequest(*rbuf, channel);
  } catch (...) {
    if (!node->pending_exception_) node->pending_exception_ = std::current_exception();
  }
}

void LcmNode::handleResendRequest(const lcm::ReceiveBuffer& rbuf, const std::string& channel) {
  resend_request_t request;
  int status = -1;
  try {
    status = request.decode(rbuf.data, 0, static_cast<int>(rbuf.data_size));
  } catch (const std::exception&) {
    status = -1;
  }
  if (status < 0 || static_cast<std::uint32_t>(status) != rbuf.data_size) {
    ++counters_.decode_errors;
    std::int64_t suppressed = 0;
    if (rateLimited("decode:" + channel, &suppressed)) {
      spdlog::warn("dropped undecodable datagram on {} ({} bytes, expected resend_request_t)",
                   channel, rbuf.data_size);
    }
    return;
  }
  // Our own request, looped back (requests carry the unique start-time id; the name is checked
  // too, belt and braces).
  if (request.header.publisher_id == wall_publisher_id_ &&
      request.requester == config_.prefix + config_.process_name) {
    return;
  }
  auto found = histories_.find(request.channel);
  if (found == histories_.end()) return;  // not ours to answer
  History& history = found->second;
  ++counters_.resend_requests_served;
  const std::int64_t newest = history.next_seq - 1;
  const std::int64_t first = std::max<std::int64_t>(request.first_seq, 0);
  const std::int64_t last = request.last_seq < 0 ? newest : request.last_seq;
  // Only the part of [first, last] still in history is republished; the rest is counted, not
  // looped over (a request may name any range).
  const std::int64_t kept_first = std::max(first, history.first_seq);
  const std::int64_t kept_last = std::min(last, newest);
  // A request starting past our next seq cannot come from a follower of our stream (it never
  // heard a seq we have not published): it follows an older instance on this channel, of which
  // we are the restart, and has lost all we published so far, so it keeps asking by the dead
  // stream's numbers (the lockstep dynamics after a controller restart whose whole first burst it
  // lost: 1046 requests for ACTUATOR_CMD 1201.. that the restart, at seq 102, left unanswered
  // until run.lockstep_timeout). Our newest message shows it the new stream, which it then asks
  // for by our numbers.
  if (first > newest + 1 && !history.payloads.empty()) {
    const std::vector<std::uint8_t>& bytes = history.payloads.back();
    if (lcm_.publish(request.channel, bytes.data(), static_cast<unsigned>(bytes.size())) == 0) {
      ++counters_.resent_msgs;
    } else {
      ++counters_.publish_errors;
    }
  }
  // first >= 0, so last - first cannot overflow; its + 1 can (a request up to INT64_MAX).
  const std::int64_t span = last >= first ? last - first : -1;
  std::int64_t unavailable = span < 0 ? 0 : saturatingAdd(span, 1);
  for (std::int64_t seq = kept_first; seq <= kept_last; ++seq) {
    const auto index = static_cast<std::size_t>(seq - history.first_seq);
    const std::vector<std::uint8_t>& bytes = history.payloads[index];
    --unavailable;
    // The same bytes as the first time, header included: consumers drop the copy they have.
    if (lcm_.publish(request.channel, bytes.data(), static_cast<unsigned>(bytes.size())) == 0) {
      ++counters_.resent_msgs;
    } else {
      ++counters_.publish_errors;
    }
  }
  if (unavailable > 0) {
    counters_.resend_unavailable = saturatingAdd(counters_.resend_unavailable, unavailable);
    std::int64_t suppressed = 0;
    if (rateLimited("unavailable:" + request.channel, &suppressed)) {
      spdlog::warn("{} asked for {} seq {}..{}: {} of them not in history (kept {}..{})",
                   request.requester, request.channel, request.first_seq, request.last_seq,
                   unavailable, history.first_seq, newest);
    }
  }
}

// ---------------------------------------------------------------------------------- publish

std::int64_t LcmNode::publishEncoded(const std::string& full_channel, History& history,
                                     std::vector<std::uint8_t>&& bytes, bool internal) {
  const std::int64_t seq = history.next_seq++;
  const int status = lcm_.publish(full_channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  if (status == 0) {
    if (!internal) ++counters_.msgs_out;
  } else {
    ++counters_.publish_errors;
    std::int64_t suppressed = 0;
    if (rateLimited("publish:" + full_channel, &suppressed)) {
      spdlog::warn("publish on {} failed (seq {}); kept for resend", full_channel, seq);
    }
  }
  if (internal) {
    // Heartbeats and resend requests are never asked for again (the logger re-requests only
    // scheduled channels, nothing else asks), so none is kept: keeping them grew every process
    // by up to history_depth payloads per channel, one heartbeat per second of wall time and one
    // per resend request (the 24 h soak's "memory growth", ~200 B each; heaptrack, issue 10).
    // A resend request for them finds nothing held (counted resend_unavailable).
    history.first_seq = history.next_seq;
    return seq;
  }
  if (history.payloads.empty()) history.first_seq = seq;
  history.payloads.push_back(std::move(bytes));
  while (history.payloads.size() > std::max<std::size_t>(config_.history_depth, 1)) {
    history.payloads.pop_front();
    ++history.first_seq;
  }
  if (!internal && full_channel == main_output_channel_) main_output_stats_.record(monotonicNow());
  return seq;
}

void LcmNode::noteEncodeFailure(const std::string& full_channel) {
  ++counters_.publish_errors;
  std::int64_t suppressed = 0;
  if (rateLimited("encode:" + full_channel, &suppressed)) {
    spdlog::error("could not encode a message for {} (array length fields vs sizes?)",
                  full_channel);
  }
}

// ------------------------------------------------------------------------------- heartbeats

void LcmNode::setState(std::int8_t state, const std::string& note) {
  state_ = state;
  note_ = note;
}

void LcmNode::setMainOutput(const std::string& channel, double configured_rate_hz) {
  main_output_channel_ = channelName(channel);
  main_output_stats_.setConfiguredRate(configured_rate_hz);
}

void LcmNode::publishHeartbeat() {
  const PeriodStats::Summary output = main_output_stats_.takeSummary(monotonicNow());
  heartbeat_t heartbeat;
  heartbeat.header.sim_utime = sim_utime_;
  heartbeat.process = config_.prefix + config_.process_name;
  heartbeat.pid = static_cast<std::int32_t>(getpid());
  heartbeat.start_utime = start_utime_;
  heartbeat.sim_utime = sim_utime_;
  heartbeat.rate_hz = output.rate_hz;
  heartbeat.configured_rate_hz = main_output_stats_.configuredRate();
  heartbeat.jitter_p99_us = output.jitter_p99_us;
  heartbeat.jitter_max_us = output.jitter_max_us;
  heartbeat.msgs_in = counters_.msgs_in;
  heartbeat.msgs_out = counters_.msgs_out;
  heartbeat.decode_errors = counters_.decode_errors;
  heartbeat.rejected = counters_.rejected;
  heartbeat.seq_gaps = counters_.seq_gaps;
  heartbeat.state = state_;
  heartbeat.note = note_;
  publishTyped(channelName(channels::kHeartbeat), heartbeat, /*internal=*/true);
}

void LcmNode::countRejected() {
  ++counters_.rejected;
}

void LcmNode::countRejected(const std::string& channel, const std::string& reason) {
  ++counters_.rejected;
  std::int64_t suppressed = 0;
  if (rateLimited("rejected:" + channel, &suppressed)) {
    spdlog::warn(
        "rejected a message on {}: {}{}", channel, reason,
        suppressed > 0 ? fmt::format(" [{} more since last report]", suppressed) : std::string());
  }
}

bool LcmNode::rateLimited(const std::string& key, std::int64_t* suppressed) {
  RateLimit& limit = rate_limits_[key];
  const double now_s = monotonicNow();
  if (now_s - limit.last_s < kLogIntervalS) {
    ++limit.suppressed;
    return false;
  }
  *suppressed = limit.suppressed;
  limit.suppressed = 0;
  limit.last_s = now_s;
  return true;
}

// ------------------------------------------------------------------------------ loop/timers

LcmNode::TimerId LcmNode::addTimer(double period_s, std::function<void()> callback) {
  if (!(period_s > 0.0) || !std::isfinite(period_s)) {
    throw std::invalid_argument("timer period must be a positive number of seconds");
  }
  const TimerId id = next_timer_id_++;
  timers_[id] = Timer{period_s, monotonicNow() + period_s, std::move(callback)};
  return id;
}

void LcmNode::cancelTimer(TimerId id) {
  timers_.erase(id);
}

void LcmNode::runDueTimers(double now_s) {
  std::vector<TimerId> due;
  for (const auto& [id, timer] : timers_) {
    if (timer.next_s <= now_s) due.push_back(id);
  }
  for (TimerId id : due) {
    auto found = timers_.find(id);
    if (found == timers_.end()) continue;  // cancelled by an earlier callback
    Timer& timer = found->second;
    // Absolute deadlines: no drift; ticks missed while busy are skipped, not bunched.
    timer.next_s += timer.period_s;
    if (timer.next_s <= now_s) {
      timer.next_s += std::ceil((now_s - timer.next_s) / timer.period_s + 1e-12) * timer.period_s;
      if (timer.next_s <= now_s) timer.next_s += timer.period_s;
    }
    std::function<void()> callback = timer.callback;  // the callback may cancel its own timer
    callback();
  }
}

int LcmNode::spinOnce(double max_wait_s) {
  const double now_s = monotonicNow();
  double deadline_s = now_s + std::max(0.0, std::isfinite(max_wait_s) ? max_wait_s : 3600.0);
  deadline_s = std::min(deadline_s, earliestDeadline());
  const double wait_s = std::max(0.0, deadline_s - now_s);

  pollfd fds[3] = {
      {lcm_.getFileno(), POLLIN, 0}, {wake_pipe_[0], POLLIN, 0}, {g_signal_pipe[0], POLLIN, 0}};
  const nfds_t nfds = config_.install_signal_handlers && g_signal_pipe[0] >= 0 ? 3 : 2;
  timespec timeout{};
  timeout.tv_sec = static_cast<time_t>(wait_s);
  timeout.tv_nsec = static_cast<long>((wait_s - static_cast<double>(timeout.tv_sec)) * 1e9);
  const int ready = stopRequested() ? 0 : ppoll(fds, nfds, &timeout, nullptr);
  if (ready < 0 && errno != EINTR) {
    throw NodeError(std::string("ppoll failed: ") + std::strerror(errno));
  }
  if (ready > 0) {
    if ((fds[1].revents & POLLIN) != 0) drainFd(wake_pipe_[0]);
    if (nfds == 3 && (fds[2].revents & POLLIN) != 0) {
      // Leave a byte for the other nodes of this process; the flag is what matters.
      g_signal_stop.store(true);
    }
  }

  int handled = 0;
  if (ready > 0 && (fds[0].revents & POLLIN) != 0) {
    while (handled < kMaxMessagesPerSpin) {
      const int status = lcm_.handleTimeout(0);
      if (status <= 0) break;
      ++handled;
      if (pending_exception_) {
        std::exception_ptr exception = pending_exception_;
        pending_exception_ = nullptr;
        std::rethrow_exception(exception);
      }
    }
  }
  const double after_s = monotonicNow();
  runDueTimers(after_s);
  serviceGaps(after_s);
  return handled;
}

bool LcmNode::spinUntil(const std::function<bool()>& done, double timeout_s) {
  const double deadline_s = monotonicNow() + timeout_s;
  while (!done()) {
    const double left_s = deadline_s - monotonicNow();
    if (left_s <= 0.0 || stopRequested()) return done();
    spinOnce(std::min(left_s, 0.1));
  }
  return true;
}

void LcmNode::spin() {
  if (state_ == heartbeat_t::STATE_STARTING) state_ = heartbeat_t::STATE_RUNNING;
  if (config_.heartbeat_period_s > 0.0) publishHeartbeat();
  while (!stopRequested()) spinOnce(1.0);
  state_ = heartbeat_t::STATE_STOPPING;
  if (config_.heartbeat_period_s > 0.0) publishHeartbeat();
  spdlog::info("{} stopping", config_.process_name);
}

void LcmNode::stop() {
  stop_requested_.store(true);
  if (wake_pipe_[1] >= 0) {
    const char byte = 'w';
    [[maybe_unused]] const ssize_t n = write(wake_pipe_[1], &byte, 1);
  }
}

bool LcmNode::stopRequested() const {
  return stop_requested_.load() || (config_.install_signal_handlers && g_signal_stop.load());
}

}  // namespace attsim
