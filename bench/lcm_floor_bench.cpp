// The LCM floor on this machine (issue 9): what the bus itself allows, to compare the lockstep
// simulation against. Raw LCM 1.3.1 (no attsim node layer), one process per side.
//   lcm_floor_bench echo   [--url U] [--size B]           answers every PING with a PONG
//   lcm_floor_bench ping   [--url U] [--size B] [--count N]  one-way latency = RTT / 2, prints JSON
//   lcm_floor_bench sink   [--url U] [--seconds S]        counts FLOOD messages, prints JSON
//   lcm_floor_bench source [--url U] [--size B] [--count N] [--rate R]  publishes FLOOD (R msg/s,
//                                                          0 = as fast as possible), then FLOOD_END
// Payload B bytes (default 256, about an encoded ATT_TRUTH). Run only inside a private network
// namespace (scripts/netns-run): the default URL is loopback-scoped multicast (ttl=0).
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

struct Options {
  std::string mode;
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::size_t size = 256;
  long count = 20000;
  double seconds = 10.0;
  double rate = 0.0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

struct Echo {
  lcm::LCM* lcm;
  void onPing(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    lcm->publish("PONG", rbuf->data, rbuf->data_size);
  }
};

struct Pinger {
  std::int64_t expected = -1;
  bool got = false;
  void onPong(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    std::int64_t seq = 0;
    if (rbuf->data_size >= sizeof seq) std::memcpy(&seq, rbuf->data, sizeof seq);
    if (seq == expected) got = true;
  }
};

struct Sink {
  long received = 0;
  bool ended = false;
  std::int64_t first_ns = 0, last_ns = 0;
  long sent_reported = 0;
  void onFlood(const lcm::ReceiveBuffer*, const std::string&) {
    const std::int64_t t = nowNs();
    if (received == 0) first_ns = t;
    last_ns = t;
    ++received;
  }
  void onEnd(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (rbuf->data_size >= sizeof(std::int64_t)) {
      std::int64_t n = 0;
      std::memcpy(&n, rbuf->data, sizeof n);
      sent_reported = static_cast<long>(n);
    }
    ended = true;
  }
};

int runPing(lcm::LCM& lcm, const Options& o) {
  Pinger p;
  lcm.subscribe("PONG", &Pinger::onPong, &p);
  std::vector<std::uint8_t> buf(std::max<std::size_t>(o.size, 8), 0);
  // Wait for the echo to be up: ping until one answer comes back.
  bool up = false;
  for (int i = 0; i < 500 && !up; ++i) {
    p.expected = -2 - i;
    std::memcpy(buf.data(), &p.expected, 8);
    p.got = false;
    lcm.publish("PING", buf.data(), static_cast<unsigned>(buf.size()));
    lcm.handleTimeout(10);
    while (!p.got && lcm.handleTimeout(0) > 0) {
    }
    up = p.got;
  }
  if (!up) {
    std::fprintf(stderr, "lcm_floor_bench ping: no echo answered\n");
    return 1;
  }
  std::vector<double> one_way_us;
  one_way_us.reserve(static_cast<std::size_t>(o.count));
  long lost = 0;
  const std::int64_t start = nowNs();
  for (long i = 0; i < o.count; ++i) {
    p.expected = i;
    p.got = false;
    std::memcpy(buf.data(), &p.expected, 8);
    const std::int64_t t0 = nowNs();
    lcm.publish("PING", buf.data(), static_cast<unsigned>(buf.size()));
    while (!p.got) {
      if (lcm.handleTimeout(100) <= 0) break;  // 100 ms: lost
    }
    if (!p.got) {
      ++lost;
      continue;
    }
    one_way_us.push_back(static_cast<double>(nowNs() - t0) * 1e-3 / 2.0);
  }
  const double wall_s = static_cast<double>(nowNs() - start) * 1e-9;
  double mean = 0.0;
  for (double v : one_way_us) mean += v;
  if (!one_way_us.empty()) mean /= static_cast<double>(one_way_us.size());
  std::printf(
      "{\"size_bytes\": %zu, \"round_trips\": %zu, \"lost\": %ld, \"one_way_us_p50\": %.2f, "
      "\"one_way_us_p99\": %.2f, \"one_way_us_mean\": %.2f, \"one_way_us_max\": %.2f, "
      "\"wall_s\": %.3f}\n",
      buf.size(), one_way_us.size(), lost, percentile(one_way_us, 0.5),
      percentile(one_way_us, 0.99), mean, percentile(one_way_us, 1.0), wall_s);
  return 0;
}

int runSink(lcm::LCM& lcm, const Options& o) {
  Sink s;
  // LCM 1.3.1 drops silently beyond a subscription's queue (default 30): a burst must not be
  // lost there, only where the kernel or the receive thread cannot keep up.
  lcm.subscribe("FLOOD", &Sink::onFlood, &s)->setQueueCapacity(1000000);
  lcm.subscribe("FLOOD_END", &Sink::onEnd, &s);
  std::printf("{\"ready\": true}\n");
  std::fflush(stdout);
  const std::int64_t deadline = nowNs() + static_cast<std::int64_t>(o.seconds * 1e9);
  while (!s.ended && nowNs() < deadline) lcm.handleTimeout(100);
  const double span_s = static_cast<double>(s.last_ns - s.first_ns) * 1e-9;
  const double rate = span_s > 0.0 ? static_cast<double>(s.received - 1) / span_s : 0.0;
  std::printf("{\"received\": %ld, \"sent\": %ld, \"loss_fraction\": %.5f, \"span_s\": %.3f, "
              "\"received_per_s\": %.0f}\n",
              s.received, s.sent_reported,
              s.sent_reported > 0
                  ? 1.0 - static_cast<double>(s.received) / static_cast<double>(s.sent_reported)
                  : 0.0,
              span_s, rate);
  return 0;
}

int runSource(lcm::LCM& lcm, const Options& o) {
  std::vector<std::uint8_t> buf(std::max<std::size_t>(o.size, 8), 0);
  const std::int64_t start = nowNs();
  const double period_ns = o.rate > 0.0 ? 1e9 / o.rate : 0.0;
  for (long i = 0; i < o.count; ++i) {
    if (period_ns > 0.0) {  // absolute deadlines: publish message i at start + i T
      const std::int64_t due = start + static_cast<std::int64_t>(period_ns * static_cast<double>(i));
      while (nowNs() < due) {
      }
    }
    std::int64_t seq = i;
    std::memcpy(buf.data(), &seq, 8);
    lcm.publish("FLOOD", buf.data(), static_cast<unsigned>(buf.size()));
  }
  const double wall_s = static_cast<double>(nowNs() - start) * 1e-9;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::int64_t sent = o.count;
  for (int i = 0; i < 5; ++i) {  // repeated: the end marker itself may be dropped
    lcm.publish("FLOOD_END", &sent, sizeof sent);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::printf("{\"sent\": %ld, \"publish_wall_s\": %.3f, \"published_per_s\": %.0f}\n", o.count,
              wall_s, static_cast<double>(o.count) / wall_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (argc < 2) {
    std::fprintf(stderr, "usage: lcm_floor_bench echo|ping|sink|source [options]\n");
    return 2;
  }
  o.mode = argv[1];
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--url") {
      o.url = v;
    } else if (k == "--size") {
      o.size = static_cast<std::size_t>(std::atol(v));
    } else if (k == "--count") {
      o.count = std::atol(v);
    } else if (k == "--seconds") {
      o.seconds = std::atof(v);
    } else if (k == "--rate") {
      o.rate = std::atof(v);
    } else {
      std::fprintf(stderr, "lcm_floor_bench: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  lcm::LCM lcm(o.url);
  if (!lcm.good()) {
    std::fprintf(stderr, "lcm_floor_bench: cannot open %s\n", o.url.c_str());
    return 1;
  }
  if (o.mode == "echo") {
    Echo e{&lcm};
    lcm.subscribe("PING", &Echo::onPing, &e);
    while (true) lcm.handle();
  }
  if (o.mode == "ping") return runPing(lcm, o);
  if (o.mode == "sink") return runSink(lcm, o);
  if (o.mode == "source") return runSource(lcm, o);
  std::fprintf(stderr, "lcm_floor_bench: unknown mode %s\n", o.mode.c_str());
  return 2;
}
