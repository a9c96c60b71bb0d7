// attsim-test-talker: publishes gyro_t messages through LcmNode at a fixed wall-clock rate, with
// some content-invalid (NaN) ones and some malformed datagrams sent raw on the same channel,
// then stays up to answer resend requests. Prints what it sent as one JSON line on stdout.
// Test-only program: refuses to run outside a private network namespace.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <vector>

#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "core/cli.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/random.hpp"

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim-test-talker");
  CLI::App app("integration-test talker");
  attsim::NodeOptions options;
  attsim::addNodeOptions(app, options);
  int count = 100;           // valid messages
  int nan_count = 0;         // messages with a NaN omega_b (decodable, content-invalid)
  int random_count = 0;      // random-byte datagrams
  int truncated_count = 0;   // gyro_t cut to half its length
  int wrong_type_count = 0;  // a heartbeat_t on the gyro channel
  double rate_hz = 1000.0;
  double linger_s = 1.0;
  std::uint64_t seed = 1;
  app.add_option("--count", count, "valid gyro_t messages to send");
  app.add_option("--nan", nan_count, "gyro_t messages with NaN omega_b");
  app.add_option("--random", random_count, "random-byte datagrams");
  app.add_option("--truncated", truncated_count, "truncated gyro_t datagrams");
  app.add_option("--wrong-type", wrong_type_count, "heartbeat_t datagrams on the gyro channel");
  app.add_option("--rate-hz", rate_hz, "messages per second of wall clock");
  app.add_option("--linger", linger_s, "seconds to stay up answering resend requests");
  app.add_option("--seed", seed, "seed of the random bytes");
  CLI11_PARSE(app, argc, argv);
  attsim::setupLogging("attsim-test-talker", options.log_level);

  attsim::LcmNode node(options, "attsim-test-talker");
  node.setMainOutput("GYRO", rate_hz);
  attsim::Random random(seed, "attsim-test-talker");

  // The schedule: valid and NaN messages in order, malformed datagrams spread between them.
  enum class Item { Valid, Nan, RandomBytes, Truncated, WrongType };
  std::vector<Item> schedule(static_cast<std::size_t>(count), Item::Valid);
  auto insertSpread = [&](Item item, int n) {
    for (int i = 0; i < n; ++i) {
      const auto at =
          static_cast<std::size_t>(random.uniform() * static_cast<double>(schedule.size()));
      schedule.insert(schedule.begin() + static_cast<std::ptrdiff_t>(at), item);
    }
  };
  insertSpread(Item::Nan, nan_count);
  insertSpread(Item::RandomBytes, random_count);
  insertSpread(Item::Truncated, truncated_count);
  insertSpread(Item::WrongType, wrong_type_count);

  const std::string channel = node.channelName("GYRO");
  std::size_t next = 0;
  std::int64_t sim_utime = 0;
  int raw_sent = 0;
  auto sendRaw = [&](const std::vector<std::uint8_t>& bytes) {
    if (node.lcm().publish(channel, bytes.data(), static_cast<unsigned>(bytes.size())) == 0) {
      ++raw_sent;
    }
  };
  node.setState(attsim::heartbeat_t::STATE_RUNNING, "sending");
  auto timer = node.addTimer(1.0 / rate_hz, [&] {
    if (next >= schedule.size()) return;
    const Item item = schedule[next++];
    attsim::gyro_t gyro{};
    gyro.header.sim_utime = sim_utime;
    gyro.interval_s = 1.0 / rate_hz;
    gyro.omega_b[0] = 1e-3;
    gyro.valid = true;
    switch (item) {
      case Item::Valid:
        sim_utime += 1000;
        node.publish("GYRO", gyro);
        break;
      case Item::Nan:
        sim_utime += 1000;
        gyro.omega_b[1] = std::numeric_limits<double>::quiet_NaN();
        node.publish("GYRO", gyro);
        break;
      case Item::RandomBytes: {
        std::vector<std::uint8_t> bytes(8 + static_cast<std::size_t>(random.uniform() * 200));
        for (auto& byte : bytes) byte = static_cast<std::uint8_t>(random.nextU64() & 0xFF);
        sendRaw(bytes);
        break;
      }
      case Item::Truncated: {
        gyro.header.seq = 999'999;  // never a real seq: it must not reach sequencing at all
        std::vector<std::uint8_t> bytes(static_cast<std::size_t>(gyro.getEncodedSize()));
        gyro.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
        bytes.resize(bytes.size() / 2);
        sendRaw(bytes);
        break;
      }
      case Item::WrongType: {
        attsim::heartbeat_t heartbeat{};
        heartbeat.process = "impostor";
        std::vector<std::uint8_t> bytes(static_cast<std::size_t>(heartbeat.getEncodedSize()));
        heartbeat.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
        sendRaw(bytes);
        break;
      }
    }
  });
  node.spinUntil([&] { return next >= schedule.size(); }, 3600.0);
  node.cancelTimer(timer);
  node.setState(attsim::heartbeat_t::STATE_RUNNING, "lingering for resend requests");
  node.spinUntil([] { return false; }, linger_s);

  const attsim::NodeCounters& c = node.counters();
  nlohmann::json out = {{"valid", count},
                        {"nan", nan_count},
                        {"malformed", random_count + truncated_count + wrong_type_count},
                        {"raw_sent", raw_sent},
                        {"msgs_out", c.msgs_out},
                        {"publish_errors", c.publish_errors},
                        {"resend_requests_served", c.resend_requests_served},
                        {"resent_msgs", c.resent_msgs},
                        {"publisher_id", node.publisherId()}};
  std::cout << out.dump() << std::endl;
  return c.publish_errors == 0 ? 0 : 1;
}
