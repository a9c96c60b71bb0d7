// LcmNode against hostile datagrams (issue 10 item 3), over memq:// (no network): a decoded
// message whose content fails firstInvalidField() (NaN, Inf, bad lengths, bad strings) from a
// publisher_id the node does not follow yet is counted as rejected and never sequenced, so it
// can neither create a stream nor retire the real publisher's stream as a "restart".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "attsim/gyro_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"

namespace {
using namespace attsim;

constexpr double kDeliveryTimeoutS = 2.0;  // [s] memq deliveries take microseconds; busy machine
constexpr double kQuietWaitS = 0.05;       // [s] to show that something does NOT arrive
// A real publisher's id: a start time in us, long before the test subscribes.
constexpr std::int64_t kRealPublisher = 1'700'000'000'000'000;
// A hostile id larger than the real one: would be taken as a restart of it.
constexpr std::int64_t kHostilePublisher = std::numeric_limits<std::int64_t>::max() - 5;

NodeConfig memqConfig() {
  NodeConfig config;
  config.process_name = "attsim-test-gate";
  config.lcm_url = "memq://";
  config.heartbeat_period_s = 0.0;
  config.install_signal_handlers = false;
  return config;
}

std::vector<std::uint8_t> encodeGyro(std::int64_t publisher_id, std::int64_t seq, double omega_x) {
  gyro_t gyro{};
  gyro.header.utime = wallUtimeNow();
  gyro.header.sim_utime = 10'000 * seq;
  gyro.header.seq = seq;
  gyro.header.publisher_id = publisher_id;
  gyro.omega_b[0] = omega_x;
  gyro.interval_s = 0.01;
  gyro.valid = true;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(gyro.getEncodedSize()));
  gyro.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

void publishRaw(LcmNode& node, const std::string& channel, const std::vector<std::uint8_t>& bytes) {
  ASSERT_EQ(node.lcm().publish(node.channelName(channel), bytes.data(),
                               static_cast<unsigned>(bytes.size())),
            0);
}

class NodeGate : public ::testing::TestWithParam<Delivery> {};

TEST_P(NodeGate, NonFiniteMessageFromUnknownPublisherIsRejectedAndDoesNotRetireTheRealStream) {
  LcmNode node(memqConfig());
  SubscribeOptions options;
  options.delivery = GetParam();
  options.owed_from_seq0 = true;
  options.newest_publisher_only = true;
  std::vector<std::int64_t> delivered_seqs;
  node.subscribe<gyro_t>(
      "GYRO", [&](const gyro_t& msg, const RxInfo&) { delivered_seqs.push_back(msg.header.seq); },
      options);

  publishRaw(node, "GYRO", encodeGyro(kRealPublisher, 0, 0.1));
  ASSERT_TRUE(node.spinUntil([&] { return delivered_seqs.size() == 1; }, kDeliveryTimeoutS));
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    publishRaw(node, "GYRO", encodeGyro(kHostilePublisher, 0, bad));
    publishRaw(node, "GYRO", encodeGyro(kHostilePublisher, 7, bad));
  }
  node.spinUntil([] { return false; }, kQuietWaitS);
  publishRaw(node, "GYRO", encodeGyro(kRealPublisher, 1, 0.2));
  ASSERT_TRUE(node.spinUntil([&] { return delivered_seqs.size() == 2; }, kDeliveryTimeoutS));

  EXPECT_EQ(delivered_seqs, (std::vector<std::int64_t>{0, 1}));
  EXPECT_EQ(node.counters().rejected, 6);
  EXPECT_EQ(node.counters().new_publishers, 0);
  EXPECT_EQ(node.counters().stale_publisher, 0);
  EXPECT_EQ(node.counters().seq_gaps, 0);
  EXPECT_EQ(node.counters().decode_errors, 0);
}

TEST_P(NodeGate, NonFiniteMessageFromTheFollowedPublisherStillReachesTheHandler) {
  // Lockstep consumers count a rejected message as "arrived" for its instant (the last valid
  // input stays): the node must keep handing the followed publisher's messages over.
  LcmNode node(memqConfig());
  SubscribeOptions options;
  options.delivery = GetParam();
  options.owed_from_seq0 = true;
  options.newest_publisher_only = true;
  int handled = 0;
  node.subscribe<gyro_t>("GYRO", [&](const gyro_t&, const RxInfo&) { ++handled; }, options);
  publishRaw(node, "GYRO", encodeGyro(kRealPublisher, 0, 0.1));
  publishRaw(node, "GYRO", encodeGyro(kRealPublisher, 1, std::nan("")));
  publishRaw(node, "GYRO", encodeGyro(kRealPublisher, 2, 0.3));
  ASSERT_TRUE(node.spinUntil([&] { return handled == 3; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().rejected, 0);  // the handler judges (and counts) it
}

TEST(NodeGateCounters, HostileSeqNumbersFromNewPublishersDoNotOverflowSeqGaps) {
  LcmNode node(memqConfig());
  int handled = 0;
  node.subscribe<gyro_t>("GYRO", [&](const gyro_t&, const RxInfo&) { ++handled; });
  // Publisher ids after the subscription (a "restart": owed from seq 0), seq near INT64_MAX.
  const std::int64_t now = wallUtimeNow() + 1'000'000;
  for (int i = 0; i < 3; ++i) {
    gyro_t gyro{};
    gyro.header.utime = wallUtimeNow();
    gyro.header.seq = std::numeric_limits<std::int64_t>::max() - i;
    gyro.header.publisher_id = now + i;
    gyro.interval_s = 0.01;
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(gyro.getEncodedSize()));
    gyro.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    publishRaw(node, "GYRO", bytes);
  }
  ASSERT_TRUE(node.spinUntil([&] { return handled == 3; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().seq_gaps, std::numeric_limits<std::int64_t>::max());
}

INSTANTIATE_TEST_SUITE_P(Delivery, NodeGate,
                         ::testing::Values(Delivery::Latest, Delivery::InOrder),
                         [](const ::testing::TestParamInfo<Delivery>& info) {
                           return info.param == Delivery::Latest ? "Latest" : "InOrder";
                         });

TEST(NodeGateResend, RequestUpToInt64MaxIsServedAndItsCountSaturates) {
  NodeConfig config = memqConfig();
  LcmNode node(config);
  gyro_t gyro{};
  gyro.interval_s = 0.01;
  for (int i = 0; i < 3; ++i) node.publish("GYRO", gyro);
  int copies = 0;
  node.lcm().subscribeFunction(
      node.channelName("GYRO"),
      +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &copies);
  for (int i = 0; i < 3; ++i) {
    resend_request_t request{};
    request.header.publisher_id = -42;
    request.channel = node.channelName("GYRO");
    request.first_seq = 0;
    request.last_seq = std::numeric_limits<std::int64_t>::max();
    request.requester = "hostile";
    ASSERT_EQ(node.lcm().publish(node.channelName("RESEND"), &request), 0);
  }
  ASSERT_TRUE(node.spinUntil([&] { return copies >= 9; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().resent_msgs, 9);
  EXPECT_EQ(node.counters().resend_unavailable, std::numeric_limits<std::int64_t>::max());
}

}  // namespace
