// attsim-test-hostile-flooder: floods every attsim channel with hostile datagrams while a run is
// going, then reads every process's HEARTBEAT and checks that each hostile datagram it was sent
// was counted (issue 10 item 3). Runs only inside a private network namespace.
//
// Datagram kinds, round robin over the channels:
//   random      random bytes (0-400), so a random fingerprint              -> decode_errors
//   truncated   a message of the channel's type cut short                  -> decode_errors
//   trailing    a message of the channel's type with 1-16 bytes after it   -> decode_errors
//   length      a wrong variable-array or string length on the wire
//               (num_wheels / string length patched: too long, too short
//               or negative), or for types without one, cut short          -> decode_errors
//   nonfinite   the right type, one double NaN, +Inf or -Inf (types with no
//               double: an out-of-range enumeration / negative time)        -> rejected
//   huge        the right type, every double +-1e300, counters near 2^62,
//               from publisher ids below any real one (see README "Limits
//               and faults": a forged newer publisher_id is a restart)     -> never applied
//   farfuture   the right type, well formed, header.sim_utime (and the
//               type's own time: valid_from, exposure, complete, step) ~31
//               years ahead, from a publisher id above every real one (it
//               would be taken as a restart): ATT_TRUTH, GYRO, STAR_TRACKER,
//               ACTUATOR_CMD, LOG_PROGRESS, SIM_CONTROL                     -> rejected
// Headers of the first five kinds carry random publisher_id, seq and sim_utime.
// Then, after the counts are taken, resend storms: requests for the whole history of ATT_TRUTH and
// GYRO with last_seq = INT64_MAX (the owners republish, the receivers drop the copies).
//
// Output: one line per process: expected and counted decode errors and rejections; exit 1 if a
// process did not count at least kMinCountedFraction of what it was sent, counted more decode
// errors than it was sent, or did not report at all.
#include <poll.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/clock.hpp"
#include "core/message_checks.hpp"
#include "core/network_namespace.hpp"
#include "core/random.hpp"

namespace {
using namespace attsim;

// UDP on loopback drops a datagram when a receive buffer is full (a process not scheduled for a
// while on a loaded machine): the kernel counts those in /proc/net/snmp (Udp RcvbufErrors, per
// network namespace). A process must count at least what it was sent minus every drop in the
// namespace, and never less than kMinCountedFraction of it (a handler that does not count at all
// fails whatever the drops).
constexpr double kMinCountedFraction = 0.5;

// Udp RcvbufErrors of this network namespace, -1 if unreadable.
std::int64_t udpReceiveBufferErrors() {
  std::FILE* f = std::fopen("/proc/net/snmp", "r");
  if (f == nullptr) return -1;
  char line[1024];
  std::vector<std::string> names;
  std::int64_t result = -1;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (std::strncmp(line, "Udp: ", 5) != 0) continue;
    std::vector<std::string> fields;
    for (char* tok = std::strtok(line + 5, " \n"); tok != nullptr;
         tok = std::strtok(nullptr, " \n")) {
      fields.emplace_back(tok);
    }
    if (names.empty()) {
      names = fields;
      continue;
    }
    for (std::size_t i = 0; i < names.size() && i < fields.size(); ++i) {
      if (names[i] == "RcvbufErrors") result = std::atoll(fields[i].c_str());
    }
  }
  std::fclose(f);
  return result;
}

enum Kind { kRandom, kTruncated, kTrailing, kLength, kNonFinite, kHuge, kFarFuture, kKindCount };
const char* kKindNames[] = {"random",    "truncated", "trailing", "length",
                            "nonfinite", "huge",      "farfuture"};
// [us] ~31.7 years: a multiple of every truth period, so only its distance from now is wrong.
constexpr std::int64_t kFarFutureUs = 1'000'000'000'000'000;

// Fills every field of a message through visitFields (the fields are the object's own members,
// so writing through them is legal). Modes: plausible small values, or huge ones.
struct Filler {
  Random* rng;
  bool huge = false;
  std::vector<double*> doubles;  // every double field, for the nonfinite kind
  void beginStruct(const char*) {}
  void endStruct() {}
  double number() { return huge ? (rng->bernoulli(0.5) ? 1e300 : -1e300) : rng->uniform(-1, 1); }
  void value(const char* name, const std::int8_t& x) {
    auto& v = const_cast<std::int8_t&>(x);
    v = std::strcmp(name, "num_wheels") == 0 ? 4 : static_cast<std::int8_t>(huge ? 127 : 1);
  }
  void value(const char*, const std::int32_t& x) {
    const_cast<std::int32_t&>(x) = huge ? std::numeric_limits<std::int32_t>::max() : 1;
  }
  void value(const char*, const std::int64_t& x) {
    const_cast<std::int64_t&>(x) = huge ? (std::int64_t{1} << 62) : 1000;
  }
  void value(const char*, const double& x) {
    auto& v = const_cast<double&>(x);
    v = number();
    doubles.push_back(&v);
  }
  void value(const char*, const std::string& x) { const_cast<std::string&>(x) = "hostile"; }
  void array(const char*, const double* x, int n) {
    for (int i = 0; i < n; ++i) {
      auto* v = const_cast<double*>(x + i);
      *v = number();
      doubles.push_back(v);
    }
  }
  void vector(const char*, const std::vector<double>& x, const char*, int declared) {
    auto& v = const_cast<std::vector<double>&>(x);
    v.assign(static_cast<std::size_t>(std::max(declared, 0)), 0.0);
    for (double& d : v) {
      d = number();
      doubles.push_back(&d);
    }
  }
};

// Offset of the first variable length on the wire (int8 num_wheels or a string's int32 length):
// 8 fingerprint + 32 header bytes + the fixed doubles before it. -1: none.
template <class T>
int lengthFieldOffset() {
  if constexpr (std::is_same_v<T, attitude_truth_t>) return 8 + 32 + 16 * 8;
  if constexpr (std::is_same_v<T, actuator_command_t>) return 8 + 32 + 3 * 8;
  if constexpr (std::is_same_v<T, sim_command_t> || std::is_same_v<T, heartbeat_t> ||
                std::is_same_v<T, resend_request_t>) {
    return 8 + 32;
  }
  if constexpr (std::is_same_v<T, gyro_t> || std::is_same_v<T, star_tracker_t>) {
    // gyro_t: 6 doubles + interval + valid, then status (int32): not a length. Cut short instead.
    return -1;
  }
  return -1;
}

void putBigEndian32(std::vector<std::uint8_t>& bytes, std::size_t at, std::int32_t value) {
  const auto u = static_cast<std::uint32_t>(value);
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<std::uint8_t>(u >> (24 - 8 * i));
}

struct ChannelStats {
  std::int64_t undecodable = 0;  // random, truncated, trailing, length
  std::int64_t invalid = 0;      // nonfinite (decoded, content rejected)
  std::int64_t huge = 0;
  std::int64_t far_future = 0;  // farfuture (decoded, rejected for its time)
};

class Flooder {
 public:
  Flooder(lcm::LCM& lcm, std::uint64_t seed) : lcm_(lcm), rng_(seed, "hostile-flooder") {}

  template <class T>
  void send(const std::string& channel, Kind kind) {
    T msg{};
    Filler filler{&rng_, kind == kHuge, {}};
    visitFields(msg, filler);
    msg.header.utime = wallUtimeNow();
    msg.header.sim_utime = static_cast<std::int64_t>(rng_.nextU64() % 1000000000ull);
    msg.header.seq = static_cast<std::int64_t>(rng_.nextU64() >> 1);
    msg.header.publisher_id = static_cast<std::int64_t>(rng_.nextU64());
    bool counted_invalid = false;
    if (kind == kNonFinite) {
      if (!filler.doubles.empty()) {
        const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::infinity(),
                              -std::numeric_limits<double>::infinity()};
        *filler.doubles[rng_.nextU64() % filler.doubles.size()] = bad[rng_.nextU64() % 3];
        counted_invalid = true;
      } else if constexpr (std::is_same_v<T, sim_control_t>) {
        msg.action = 99;  // no such action: the dynamics' handler rejects it
        counted_invalid = true;
      } else if constexpr (std::is_same_v<T, log_progress_t>) {
        msg.complete_sim_utime = -5;  // negative time: the dynamics' handler rejects it
        counted_invalid = true;
      }
    }
    if (kind == kFarFuture) {
      constexpr bool kTimed =
          std::is_same_v<T, attitude_truth_t> || std::is_same_v<T, gyro_t> ||
          std::is_same_v<T, star_tracker_t> || std::is_same_v<T, actuator_command_t> ||
          std::is_same_v<T, log_progress_t> || std::is_same_v<T, sim_control_t>;
      if constexpr (!kTimed) {
        return;  // no simulation time this type is judged by
      } else {
        msg.header.sim_utime = kFarFutureUs;
        // A new id each time: on channels followed for every publisher (LOG_PROGRESS,
        // SIM_CONTROL) a repeated (id, seq) would be dropped as a duplicate, not judged.
        msg.header.seq = 0;
        msg.header.publisher_id = std::numeric_limits<std::int64_t>::max() - ++far_future_ids_;
        // Otherwise plausible content: unit quaternions, the default wheel count.
        if constexpr (std::is_same_v<T, attitude_truth_t> || std::is_same_v<T, star_tracker_t>) {
          msg.q_ib[0] = msg.q_ib[1] = msg.q_ib[2] = 0.0;
          msg.q_ib[3] = 1.0;
        }
        if constexpr (std::is_same_v<T, star_tracker_t>) {
          msg.q_bs[0] = msg.q_bs[1] = msg.q_bs[2] = 0.0;
          msg.q_bs[3] = 1.0;
          msg.exposure_sim_utime = kFarFutureUs;
          msg.sigma_cross_rad = msg.sigma_roll_rad = 2.4e-5;
          msg.valid = 1;
          msg.status = 0;
        }
        if constexpr (std::is_same_v<T, gyro_t>) {
          msg.interval_s = 0.01;
          msg.valid = 1;
          msg.status = 0;
        }
        if constexpr (std::is_same_v<T, actuator_command_t>) msg.valid_from_sim_utime = kFarFutureUs;
        if constexpr (std::is_same_v<T, log_progress_t>) msg.complete_sim_utime = kFarFutureUs;
        if constexpr (std::is_same_v<T, sim_control_t>) {
          msg.action = sim_control_t::ACTION_STEP;
          msg.step_sim_utime = std::numeric_limits<std::int64_t>::max();
        }
      }
    }
    if (kind == kHuge) {
      // Below every real publisher: lockstep ids are --instance numbers >= 1, realtime ids are
      // start times in us. Realistic times: a forged far-future sim_utime is a limit (README).
      msg.header.publisher_id = -1 - static_cast<std::int64_t>(rng_.nextU64() % 1000);
      // sim_utime 0: `attsim run` takes its progress from any ATT_TRUTH publisher (a limit).
      msg.header.sim_utime = 0;
      if constexpr (std::is_same_v<T, sim_command_t>) msg.verb = "hostile";
      if constexpr (std::is_same_v<T, sim_control_t>) msg.action = 100;
      if constexpr (std::is_same_v<T, heartbeat_t>) msg.pid = 1 << 30;
    }
    const int size = msg.getEncodedSize();
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    msg.encode(bytes.data(), 0, size);
    ChannelStats& stats = stats_[channel];
    switch (kind) {
      case kRandom: {
        bytes.resize(rng_.nextU64() % 401);
        for (auto& b : bytes) b = static_cast<std::uint8_t>(rng_.nextU64());
        ++stats.undecodable;
        break;
      }
      case kTruncated:
        bytes.resize(rng_.nextU64() % bytes.size());
        ++stats.undecodable;
        break;
      case kTrailing:
        for (std::uint64_t n = 1 + rng_.nextU64() % 16; n > 0; --n) {
          bytes.push_back(static_cast<std::uint8_t>(rng_.nextU64()));
        }
        ++stats.undecodable;
        break;
      case kLength: {
        const int at = lengthFieldOffset<T>();
        if (at < 0) {
          bytes.resize(bytes.size() / 2);
        } else if constexpr (std::is_same_v<T, attitude_truth_t> ||
                             std::is_same_v<T, actuator_command_t>) {
          const std::int8_t wrong[] = {-3, 0, 3, 5, 100};  // the message holds 4
          bytes[static_cast<std::size_t>(at)] =
              static_cast<std::uint8_t>(wrong[rng_.nextU64() % 5]);
        } else {
          const std::int32_t wrong[] = {-7, 0, 1 << 30, 3};  // "hostile" + '\0' is 8
          putBigEndian32(bytes, static_cast<std::size_t>(at), wrong[rng_.nextU64() % 4]);
        }
        ++stats.undecodable;
        break;
      }
      case kNonFinite:
        if (counted_invalid) ++stats.invalid;
        break;
      case kHuge:
        ++stats.huge;
        break;
      case kFarFuture:
        ++stats.far_future;
        break;
      case kKindCount:
        break;
    }
    if (kind == kNonFinite && !counted_invalid) return;  // nothing invalid to say for this type
    lcm_.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
    ++sent_[kind];
  }

  void resendStorm() {
    for (const char* channel : {"ATT_TRUTH", "GYRO"}) {
      resend_request_t request{};
      request.header.utime = wallUtimeNow();
      request.header.publisher_id = -42;
      request.channel = channel;
      request.first_seq = 0;
      request.last_seq = std::numeric_limits<std::int64_t>::max();
      request.requester = "hostile-flooder";
      lcm_.publish("RESEND", &request);
      ++storms_;
    }
  }

  const std::map<std::string, ChannelStats>& stats() const { return stats_; }
  std::int64_t sent(Kind kind) const { return sent_[kind]; }
  std::int64_t storms() const { return storms_; }

 private:
  lcm::LCM& lcm_;
  Random rng_;
  std::map<std::string, ChannelStats> stats_;
  std::int64_t sent_[kKindCount] = {};
  std::int64_t storms_ = 0;
  std::int64_t far_future_ids_ = 0;
};

struct Heartbeats {
  std::map<std::string, heartbeat_t> latest;  // by process name
  std::set<std::string> contract_reported;
  static void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string&, Heartbeats* self) {
    heartbeat_t hb;
    const DecodeResult result =
        decodeChecked(rbuf->data, static_cast<int>(rbuf->data_size), hb, CheckLevel::kStructure);
    if (!result.ok()) return;
    if (hb.process.rfind("attsim-", 0) != 0) return;
    // A real process's heartbeat that breaks the contract is reported (once per process).
    if (const std::string why = firstContractViolation(hb); !why.empty()) {
      if (self->contract_reported.insert(hb.process).second) {
        std::printf("flooder: heartbeat of %s breaks the contract: %s\n", hb.process.c_str(),
                    why.c_str());
      }
    }
    auto found = self->latest.find(hb.process);
    if (found == self->latest.end() || hb.header.utime >= found->second.header.utime) {
      self->latest[hb.process] = hb;
    }
  }
};

void handleFor(lcm::LCM& lcm, double seconds) {
  const double end = monotonicNow() + seconds;
  while (true) {
    const double left = end - monotonicNow();
    if (left <= 0) break;
    pollfd fd{lcm.getFileno(), POLLIN, 0};
    if (::poll(&fd, 1, static_cast<int>(left * 1000) + 1) > 0) lcm.handle();
  }
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"attsim-test-hostile-flooder: hostile datagrams on every channel, then checks counts"};
  double flood_s = 10.0;
  double rate_hz = 1000.0;
  std::uint64_t seed = 7;
  std::string url;
  double wait_up_s = 20.0;
  app.add_option("--flood", flood_s, "seconds of flooding");
  app.add_option("--rate", rate_hz, "hostile datagrams per second (all channels)");
  app.add_option("--seed", seed, "random seed");
  app.add_option("--lcm-url", url, "LCM URL");
  app.add_option("--wait-up", wait_up_s, "seconds to wait for every process to be RUNNING");
  CLI11_PARSE(app, argc, argv);
  requirePrivateNetworkNamespaceOrExit("attsim-test-hostile-flooder");

  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "flooder: LCM not good\n");
    return 2;
  }
  Heartbeats heartbeats;
  lcm.subscribeFunction("HEARTBEAT", &Heartbeats::onMessage, &heartbeats)->setQueueCapacity(10000);

  // Which process decodes which channel (DESIGN §1 and each *_main.cpp), default scenario (MEKF
  // controller). Every LcmNode also decodes RESEND. The logger records the rest raw (no decode).
  const std::map<std::string, std::set<std::string>> decodes = {
      {"attsim-dynamics", {"ACTUATOR_CMD", "SIM_CONTROL", "LOG_PROGRESS", "RESEND"}},
      {"attsim-gyro", {"ATT_TRUTH", "RESEND"}},
      {"attsim-star-tracker", {"ATT_TRUTH", "RESEND"}},
      {"attsim-controller", {"GYRO", "STAR_TRACKER", "SIM_COMMAND", "RESEND"}},
      {"attsim-logger", {"RESEND"}},
  };

  // Wait until every process says RUNNING (the dynamics last): counts before that would be lost.
  const double up_deadline = monotonicNow() + wait_up_s;
  auto allRunning = [&] {
    for (const auto& [name, channels] : decodes) {
      auto found = heartbeats.latest.find(name);
      if (found == heartbeats.latest.end() ||
          found->second.state != heartbeat_t::STATE_RUNNING) {
        return false;
      }
    }
    return true;
  };
  while (!allRunning()) {
    if (monotonicNow() > up_deadline) {
      std::fprintf(stderr, "flooder: not every process RUNNING after %.0f s\n", wait_up_s);
      return 1;
    }
    handleFor(lcm, 0.1);
  }
  std::map<std::string, heartbeat_t> before = heartbeats.latest;
  const std::int64_t drops_before = udpReceiveBufferErrors();
  std::printf("flooder: every process RUNNING; flooding %.1f s at %.0f datagrams/s\n", flood_s,
              rate_hz);

  Flooder flooder(lcm, seed);
  struct Target {
    const char* name;
    std::function<void(Kind)> send;
  };
#define ATTSIM_FLOOD_CHANNEL(NAME, T) \
  Target { NAME, [&flooder](Kind k) { flooder.send<T>(NAME, k); } }
  const Target channels[] = {
      ATTSIM_FLOOD_CHANNEL("ATT_TRUTH", attitude_truth_t),
      ATTSIM_FLOOD_CHANNEL("GYRO", gyro_t),
      ATTSIM_FLOOD_CHANNEL("STAR_TRACKER", star_tracker_t),
      ATTSIM_FLOOD_CHANNEL("ACTUATOR_CMD", actuator_command_t),
      ATTSIM_FLOOD_CHANNEL("ATT_ESTIMATE", attitude_estimate_t),
      ATTSIM_FLOOD_CHANNEL("ATT_REFERENCE", attitude_reference_t),
      ATTSIM_FLOOD_CHANNEL("SIM_COMMAND", sim_command_t),
      ATTSIM_FLOOD_CHANNEL("SIM_CONTROL", sim_control_t),
      ATTSIM_FLOOD_CHANNEL("RESEND", resend_request_t),
      ATTSIM_FLOOD_CHANNEL("LOG_PROGRESS", log_progress_t),
      ATTSIM_FLOOD_CHANNEL("HEARTBEAT", heartbeat_t),
  };
#undef ATTSIM_FLOOD_CHANNEL
  constexpr std::int64_t kChannels = sizeof(channels) / sizeof(channels[0]);

  const double start = monotonicNow();
  const double period = 1.0 / rate_hz;
  std::int64_t k = 0;
  while (monotonicNow() - start < flood_s) {
    channels[k % kChannels].send(static_cast<Kind>((k / kChannels) % kKindCount));
    ++k;
    // Absolute deadlines; heartbeats are handled while waiting.
    const double next = start + static_cast<double>(k) * period;
    const double wait = next - monotonicNow();
    if (wait > 0) handleFor(lcm, wait);
  }
  std::printf("flooder: sent");
  for (int kind = 0; kind < kKindCount; ++kind) {
    std::printf(" %s %lld", kKindNames[kind], static_cast<long long>(flooder.sent(static_cast<Kind>(kind))));
  }
  std::printf(", resend storms %lld, in %.2f s\n", static_cast<long long>(flooder.storms()),
              monotonicNow() - start);
  // Counts made during the flood are in the first heartbeat sent after it (1 Hz of wall time;
  // a busy process may send it late): wait for one from every process, at most 8 s.
  const std::int64_t flood_end_utime = wallUtimeNow();
  auto heartbeatsAfter = [&](std::int64_t utime, double timeout_s) {
    const double deadline = monotonicNow() + timeout_s;
    while (monotonicNow() < deadline) {
      bool all = true;
      for (const auto& [name, channels_decoded] : decodes) {
        auto found = heartbeats.latest.find(name);
        if (found == heartbeats.latest.end() || found->second.header.utime <= utime) all = false;
      }
      if (all) return true;
      handleFor(lcm, 0.1);
    }
    return false;
  };
  handleFor(lcm, 0.5);
  heartbeatsAfter(flood_end_utime + 200000, 8.0);
  const std::int64_t drops = std::max<std::int64_t>(udpReceiveBufferErrors() - drops_before, 0);
  std::printf("flooder: UDP receive-buffer drops in the namespace during the flood: %lld\n",
              static_cast<long long>(drops));

  int failures = 0;
  for (const auto& [name, channels_decoded] : decodes) {
    std::int64_t want_decode = 0;
    std::int64_t want_rejected = 0;
    for (const auto& channel : channels_decoded) {
      auto found = flooder.stats().find(channel);
      if (found == flooder.stats().end()) continue;
      want_decode += found->second.undecodable;
      if (channel != "RESEND") want_rejected += found->second.invalid + found->second.far_future;
    }
    auto now = heartbeats.latest.find(name);
    auto then = before.find(name);
    if (now == heartbeats.latest.end() || then == before.end() ||
        now->second.pid != then->second.pid) {
      std::printf("flooder: %-20s no heartbeat after the flood (or restarted): FAIL\n", name.c_str());
      ++failures;
      continue;
    }
    const std::int64_t got_decode = now->second.decode_errors - then->second.decode_errors;
    const std::int64_t got_rejected = now->second.rejected - then->second.rejected;
    auto enough = [drops](std::int64_t got, std::int64_t want) {
      return got >= want - drops && got >= kMinCountedFraction * static_cast<double>(want);
    };
    const bool decode_ok = enough(got_decode, want_decode) && got_decode <= want_decode;
    const bool rejected_ok = enough(got_rejected, want_rejected);
    std::printf(
        "flooder: %-20s decode_errors %6lld of %6lld sent, rejected %6lld of %6lld sent, "
        "state %d: %s\n",
        name.c_str(), static_cast<long long>(got_decode), static_cast<long long>(want_decode),
        static_cast<long long>(got_rejected), static_cast<long long>(want_rejected),
        now->second.state, decode_ok && rejected_ok ? "ok" : "FAIL");
    if (!decode_ok || !rejected_ok) ++failures;
  }
  // Resend storms last (their republished copies overflow receive buffers, which would blur the
  // counts above): 10 requests for the whole history of ATT_TRUTH and GYRO up to INT64_MAX;
  // every process must still be alive and heartbeating afterwards.
  const std::map<std::string, heartbeat_t> before_storm = heartbeats.latest;
  for (int i = 0; i < 5; ++i) {
    flooder.resendStorm();
    handleFor(lcm, 0.2);
  }
  heartbeatsAfter(wallUtimeNow() + 200000, 8.0);
  for (const auto& [name, channels_decoded] : decodes) {
    auto then = before_storm.find(name);
    if (then == before_storm.end()) continue;
    const heartbeat_t& hb = then->second;
    auto now = heartbeats.latest.find(name);
    const bool alive = now != heartbeats.latest.end() && now->second.pid == hb.pid &&
                       now->second.header.utime > hb.header.utime;
    std::printf("flooder: %-20s after %lld resend storms: %s\n", name.c_str(),
                static_cast<long long>(flooder.storms()), alive ? "alive" : "FAIL (no heartbeat)");
    if (!alive) ++failures;
  }
  return failures == 0 ? 0 : 1;
}
