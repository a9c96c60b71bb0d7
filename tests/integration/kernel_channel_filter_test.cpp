// LcmNode's kernel channel filter over real udpm (LCM 1.3.1, UDP multicast on the loopback of a
// private network namespace made by scripts/netns-run; this program refuses to run elsewhere).
// A receiving node with the filter and a publishing node without one live in this process; what
// the kernel drops is read from /proc/net/udp (the "drops" of the receiver's socket), so each
// test tells "dropped by the kernel" apart from "dropped by LCM for want of a handler".
#include "core/kernel_channel_filter.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "attsim/gyro_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"

namespace attsim {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";  // TTL 0: never off the host
constexpr std::uint16_t kPort = 7667;
constexpr double kDeliveryTimeoutS = 10.0;  // [s] generous: a loaded 2-core machine
constexpr double kQuietWaitS = 0.3;         // [s] to show that something does not arrive
constexpr int kCount = 40;                  // messages per channel
constexpr std::size_t kBigBytes = 100'000;  // [B] sent in two fragments (LCM: < 64 kB each)

NodeConfig nodeConfig(const std::string& name, bool filter) {
  NodeConfig config;
  config.process_name = name;
  config.lcm_url = kUrl;
  config.heartbeat_period_s = 0.0;  // no traffic but the test's own
  config.install_signal_handlers = false;
  config.kernel_channel_filter = filter;
  return config;
}

// A node that only publishes: no subscription, so LCM gives it no receive socket.
NodeConfig publisherConfig() {
  NodeConfig config = nodeConfig("test-publisher", false);
  config.serve_resend_requests = false;
  return config;
}

// Kernel drops of the UDP socket fd (/proc/net/udp, matched by inode); -1 if not found.
long long kernelDrops(int fd) {
  struct stat st {};
  if (fstat(fd, &st) != 0) return -1;
  std::ifstream in("/proc/net/udp");
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::vector<std::string> f;
    for (std::string field; fields >> field;) f.push_back(field);
    // sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops
    if (f.size() >= 13 && std::stoull(f[9]) == st.st_ino) return std::stoll(f[12]);
  }
  return -1;
}

// Udp RcvbufErrors of this namespace (/proc/net/snmp): datagrams dropped for a full receive
// buffer, which the kernel also counts in a socket's drops. -1 if unreadable.
long long rcvbufErrors() {
  std::ifstream in("/proc/net/snmp");
  std::vector<std::string> names;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Udp: ", 0) != 0) continue;
    std::istringstream fields(line.substr(5));
    std::vector<std::string> f;
    for (std::string field; fields >> field;) f.push_back(field);
    if (names.empty()) {
      names = f;
      continue;
    }
    for (std::size_t i = 0; i < names.size() && i < f.size(); ++i) {
      if (names[i] == "RcvbufErrors") return std::stoll(f[i]);
    }
  }
  return -1;
}

// What the filter dropped on fd since (drops, rcvbuf) were read: its drops less overflows.
long long filteredSince(int fd, long long drops, long long rcvbuf) {
  return (kernelDrops(fd) - drops) - (rcvbufErrors() - rcvbuf);
}

struct RawCount {
  int messages = 0;
  std::size_t last_size = 0;
  static void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string&, RawCount* self) {
    ++self->messages;
    self->last_size = rbuf->data_size;
  }
};

void publishRaw(LcmNode& node, const std::string& channel, std::size_t size) {
  const std::vector<std::uint8_t> bytes(size, 0x5a);
  ASSERT_EQ(node.lcm().publish(channel, bytes.data(), static_cast<unsigned>(bytes.size())), 0);
}

gyro_t someGyro(int i) {
  gyro_t gyro{};
  gyro.header.sim_utime = 10'000LL * i;
  gyro.interval_s = 0.01;
  gyro.valid = true;
  return gyro;
}

// The one UDP socket of this process bound to the bus port (the receiver's).
int receiverSocket() {
  const std::vector<int> fds = udpSocketsBoundTo(kPort);
  return fds.size() == 1 ? fds.front() : -1;
}

TEST(KernelChannelFilterUdpm, SubscribedChannelsArriveAndTheKernelDropsTheRest) {
  LcmNode receiver(nodeConfig("test-receiver", true));
  int gyros = 0;
  receiver.subscribe<gyro_t>("GYRO", [&](const gyro_t&, const RxInfo&) { ++gyros; });
  RawCount raw;
  // LCM's default queue of 30 would drop part of the burst below before the receiver spins.
  receiver.subscribeFunction("RAW_IN", &RawCount::onMessage, &raw)->setQueueCapacity(1000);
  EXPECT_EQ(receiver.kernelFilterChannels(),
            (std::vector<std::string>{"RESEND", "GYRO", "RAW_IN"}));
  const int fd = receiverSocket();
  ASSERT_GE(fd, 0);
  const long long drops_before = kernelDrops(fd);
  const long long rcvbuf_before = rcvbufErrors();
  ASSERT_GE(drops_before, 0);
  ASSERT_GE(rcvbuf_before, 0);

  LcmNode publisher(publisherConfig());
  for (int i = 0; i < kCount; ++i) {
    publisher.publish("GYRO", someGyro(i));
    publishRaw(publisher, "RAW_IN", 100);
    publishRaw(publisher, "ATT_TRUTH", 100);  // not subscribed
    publishRaw(publisher, "GYRO_2", 100);     // a longer name
    publishRaw(publisher, "RAW", 100);        // a shorter one
  }
  receiver.spinUntil([&] { return gyros == kCount && raw.messages == kCount; }, kDeliveryTimeoutS);
  EXPECT_EQ(gyros, kCount);
  EXPECT_EQ(raw.messages, kCount);
  EXPECT_EQ(receiver.counters().seq_gaps, 0);
  EXPECT_EQ(filteredSince(fd, drops_before, rcvbuf_before), 3 * kCount);

  // Large messages go in fragments, only the first naming the channel: all are kept, and LCM
  // reassembles them (one on a subscribed channel arrives whole; one on another channel is
  // dropped by LCM after reassembly, not by the kernel).
  // One at a time: two at once could overflow the socket's receive buffer (also a "drop").
  publishRaw(publisher, "OTHER_BIG", kBigBytes);
  receiver.spinOnce(kQuietWaitS);
  publishRaw(publisher, "RAW_IN", kBigBytes);
  receiver.spinUntil([&] { return raw.messages == kCount + 1; }, kDeliveryTimeoutS);
  EXPECT_EQ(raw.messages, kCount + 1);
  EXPECT_EQ(raw.last_size, kBigBytes);
  EXPECT_EQ(filteredSince(fd, drops_before, rcvbuf_before), 3 * kCount);
}

TEST(KernelChannelFilterUdpm, APatternSubscriptionRemovesTheFilter) {
  LcmNode receiver(nodeConfig("test-receiver", true));
  int gyros = 0;
  receiver.subscribe<gyro_t>("GYRO", [&](const gyro_t&, const RxInfo&) { ++gyros; });
  EXPECT_EQ(receiver.kernelFilterChannels(), (std::vector<std::string>{"RESEND", "GYRO"}));
  RawCount att;
  receiver.subscribeFunction("ATT_.*", &RawCount::onMessage, &att)->setQueueCapacity(1000);
  EXPECT_TRUE(receiver.kernelFilterChannels().empty());
  const int fd = receiverSocket();
  ASSERT_GE(fd, 0);
  const long long drops_before = kernelDrops(fd);

  LcmNode publisher(publisherConfig());
  for (int i = 0; i < kCount; ++i) {
    publisher.publish("GYRO", someGyro(i));
    publishRaw(publisher, "ATT_TRUTH", 100);
    publishRaw(publisher, "OTHER", 100);  // LCM drops it (no handler), not the kernel
  }
  receiver.spinUntil([&] { return gyros == kCount && att.messages == kCount; }, kDeliveryTimeoutS);
  EXPECT_EQ(gyros, kCount);
  EXPECT_EQ(att.messages, kCount);
  EXPECT_EQ(kernelDrops(fd), drops_before);
}

TEST(KernelChannelFilterUdpm, OffByDefaultAndByTheEnvironment) {
  {
    LcmNode receiver(nodeConfig("test-receiver", false));
    receiver.subscribe<gyro_t>("GYRO", [](const gyro_t&, const RxInfo&) {});
    EXPECT_TRUE(receiver.kernelFilterChannels().empty());
  }
  ASSERT_EQ(setenv("ATTSIM_KERNEL_CHANNEL_FILTER", "0", 1), 0);
  LcmNode receiver(nodeConfig("test-receiver", true));
  ASSERT_EQ(unsetenv("ATTSIM_KERNEL_CHANNEL_FILTER"), 0);
  receiver.subscribe<gyro_t>("GYRO", [](const gyro_t&, const RxInfo&) {});
  EXPECT_TRUE(receiver.kernelFilterChannels().empty());
  const int fd = receiverSocket();
  ASSERT_GE(fd, 0);
  const long long drops_before = kernelDrops(fd);
  LcmNode publisher(publisherConfig());
  for (int i = 0; i < kCount; ++i) publishRaw(publisher, "OTHER", 100);
  receiver.spinOnce(kQuietWaitS);
  EXPECT_EQ(kernelDrops(fd), drops_before);
}

TEST(KernelChannelFilterUdpm, TwoNodesInOneProcessEachFilterTheirOwnSocket) {
  LcmNode gyro_node(nodeConfig("test-gyro-side", true));
  int gyros = 0;
  gyro_node.subscribe<gyro_t>("GYRO", [&](const gyro_t&, const RxInfo&) { ++gyros; });
  LcmNode raw_node(nodeConfig("test-raw-side", true));
  RawCount raw;
  raw_node.subscribeFunction("RAW_IN", &RawCount::onMessage, &raw)->setQueueCapacity(1000);
  EXPECT_EQ(gyro_node.kernelFilterChannels(), (std::vector<std::string>{"RESEND", "GYRO"}));
  EXPECT_EQ(raw_node.kernelFilterChannels(), (std::vector<std::string>{"RESEND", "RAW_IN"}));
  const std::vector<int> sockets = udpSocketsBoundTo(kPort);
  ASSERT_EQ(sockets.size(), 2u);
  // (raw_node's first subscription ran LCM's self test: gyro_node's socket dropped that.)
  const long long drops_before[2] = {kernelDrops(sockets[0]), kernelDrops(sockets[1])};
  const long long rcvbuf_before = rcvbufErrors();

  LcmNode publisher(publisherConfig());
  for (int i = 0; i < kCount; ++i) {
    publisher.publish("GYRO", someGyro(i));
    publishRaw(publisher, "RAW_IN", 100);
  }
  const double deadline = monotonicNow() + kDeliveryTimeoutS;
  while ((gyros < kCount || raw.messages < kCount) && monotonicNow() < deadline) {
    gyro_node.spinOnce(0.01);
    raw_node.spinOnce(0.01);
  }
  EXPECT_EQ(gyros, kCount);
  EXPECT_EQ(raw.messages, kCount);
  // Each socket dropped the other node's channel: kCount datagrams each.
  EXPECT_EQ(rcvbufErrors(), rcvbuf_before);  // else the counts below would include overflows
  EXPECT_EQ(kernelDrops(sockets[0]) - drops_before[0], kCount);
  EXPECT_EQ(kernelDrops(sockets[1]) - drops_before[1], kCount);
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  // Before anything opens a socket: never on the host network.
  attsim::requirePrivateNetworkNamespaceOrExit("kernel_channel_filter_udpm_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
