// LcmNode against hostile datagrams (issue 10 items 3 and 6), over memq:// (no network): a decoded
// message whose content fails firstInvalidField() (NaN, Inf, bad lengths, bad strings) from a
// publisher_id the node does not follow yet is counted as rejected and never sequenced, so it
// can neither create a stream nor retire the real publisher's stream as a "restart"; nor can a
// well-formed one whose header.sim_utime is far ahead of every simulation time seen. Heartbeats
// and resend requests are not kept for resends (they made every process grow in the soak).
#include <gtest/gtest.h>
#include <malloc.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "attsim/gyro_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/message_checks.hpp"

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

std::vector<std::uint8_t> encodeGyro(std::int64_t publisher_id, std::int64_t seq, double omega_x,
                                     std::int64_t sim_utime = -1) {
  gyro_t gyro{};
  gyro.header.utime = wallUtimeNow();
  gyro.header.sim_utime = sim_utime >= 0 ? sim_utime : 10'000 * seq;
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

// A node subscribed to GYRO as every lockstep / realtime consumer of a sensor is (owed from seq 0,
// newest publisher only; delivery: the parameter), keeping the header of every delivered message.
class NodeGate : public ::testing::TestWithParam<Delivery> {
 protected:
  NodeGate() : node_(memqConfig()) {
    SubscribeOptions options;
    options.delivery = GetParam();
    options.owed_from_seq0 = true;
    options.newest_publisher_only = true;
    node_.subscribe<gyro_t>(
        "GYRO", [this](const gyro_t& msg, const RxInfo&) { delivered_.push_back(msg.header); },
        options);
  }
  // True once count messages have been delivered (within kDeliveryTimeoutS).
  bool delivered(std::size_t count) {
    return node_.spinUntil([&] { return delivered_.size() == count; }, kDeliveryTimeoutS);
  }
  std::vector<std::int64_t> deliveredSeqs() const {
    std::vector<std::int64_t> seqs;
    for (const header_t& h : delivered_) seqs.push_back(h.seq);
    return seqs;
  }
  std::vector<std::int64_t> deliveredIds() const {
    std::vector<std::int64_t> ids;
    for (const header_t& h : delivered_) ids.push_back(h.publisher_id);
    return ids;
  }

  LcmNode node_;
  std::vector<header_t> delivered_;
};

TEST_P(NodeGate, NonFiniteMessageFromUnknownPublisherIsRejectedAndDoesNotRetireTheRealStream) {
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 0, 0.1));
  ASSERT_TRUE(delivered(1));
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    publishRaw(node_, "GYRO", encodeGyro(kHostilePublisher, 0, bad));
    publishRaw(node_, "GYRO", encodeGyro(kHostilePublisher, 7, bad));
  }
  node_.spinUntil([] { return false; }, kQuietWaitS);
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 1, 0.2));
  ASSERT_TRUE(delivered(2));

  EXPECT_EQ(deliveredSeqs(), (std::vector<std::int64_t>{0, 1}));
  EXPECT_EQ(node_.counters().rejected, 6);
  EXPECT_EQ(node_.counters().new_publishers, 0);
  EXPECT_EQ(node_.counters().stale_publisher, 0);
  EXPECT_EQ(node_.counters().seq_gaps, 0);
  EXPECT_EQ(node_.counters().decode_errors, 0);
}

TEST_P(NodeGate, FarFutureMessageFromANewPublisherIsRejectedAndDoesNotRetireTheRealStream) {
  // A restart resumes at or before the time it left; a well-formed message far ahead of it from a
  // larger publisher_id is forged or corrupt (issue 10 item 2) and must not take the channel over.
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 0, 0.1));
  ASSERT_TRUE(delivered(1));
  constexpr std::int64_t kFarFutureUs = std::int64_t{1} << 60;  // ~36,000 years
  publishRaw(node_, "GYRO", encodeGyro(kHostilePublisher, 0, 0.1, kFarFutureUs));
  publishRaw(node_, "GYRO", encodeGyro(kHostilePublisher, 1, 0.1, 3'600'000'000));  // +1 h
  node_.spinUntil([] { return false; }, kQuietWaitS);
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 1, 0.2));
  ASSERT_TRUE(delivered(2));
  EXPECT_EQ(deliveredIds(), (std::vector<std::int64_t>{kRealPublisher, kRealPublisher}));
  EXPECT_EQ(node_.counters().rejected, 2);
  EXPECT_EQ(node_.counters().new_publishers, 0);
  EXPECT_EQ(node_.counters().stale_publisher, 0);
}

TEST_P(NodeGate, RestartAtOrBeforeTheCurrentTimeStillRetiresTheOldStream) {
  // The far-future rule must leave real restarts alone: a larger publisher_id whose first message
  // is at an earlier time (the dynamics resuming from a checkpoint) or slightly later (a realtime
  // restart takes wall time) is the new stream.
  for (std::int64_t seq = 0; seq < 3; ++seq) {
    publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, seq, 0.1, 100'000'000 + 10'000 * seq));
  }
  ASSERT_TRUE(delivered(3));
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher + 1, 0, 0.1, 80'000'000));  // earlier
  ASSERT_TRUE(delivered(4));
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher + 2, 0, 0.1, 105'000'000));  // +5 s
  ASSERT_TRUE(delivered(5));
  EXPECT_EQ(deliveredIds().back(), kRealPublisher + 2);
  EXPECT_EQ(node_.counters().new_publishers, 2);
  EXPECT_EQ(node_.counters().rejected, 0);
}

TEST_P(NodeGate, NonFiniteMessageFromTheFollowedPublisherStillReachesTheHandler) {
  // Lockstep consumers count a rejected message as "arrived" for its instant (the last valid
  // input stays): the node must keep handing the followed publisher's messages over.
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 0, 0.1));
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 1, std::nan("")));
  publishRaw(node_, "GYRO", encodeGyro(kRealPublisher, 2, 0.3));
  ASSERT_TRUE(delivered(3));
  EXPECT_EQ(node_.counters().rejected, 0);  // the handler judges (and counts) it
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

// The node reads header.sim_utime straight off the wire (bytes 16..23, big-endian) for the rule
// above: true for every message type (each opens with header_t after the fingerprint).
template <class T>
void expectSimUtimeAtByte16() {
  T msg{};
  msg.header.sim_utime = 0x0102030405060708;
  if constexpr (std::is_same_v<T, header_t>) msg.sim_utime = 0x0102030405060708;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  ASSERT_GT(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), 23);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(bytes[static_cast<std::size_t>(16 + i)], i + 1) << T::getTypeName() << " byte " << i;
  }
}
// header_t itself has no header member: it is its own layout.
template <>
void expectSimUtimeAtByte16<header_t>() {
  header_t msg{};
  msg.sim_utime = 0x0102030405060708;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  ASSERT_GT(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), 23);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(bytes[static_cast<std::size_t>(16 + i)], i + 1);
}

TEST(NodeGateWire, EveryMessageTypeCarriesHeaderSimUtimeAtBytes16To23) {
#define ATTSIM_CHECK_SIM_UTIME_OFFSET(T) expectSimUtimeAtByte16<T>();
  ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_CHECK_SIM_UTIME_OFFSET)
#undef ATTSIM_CHECK_SIM_UTIME_OFFSET
}

// Soak memory (issue 10 item 6): a node kept the last history_depth heartbeats and resend
// requests for resends nobody makes, ~200 B each: the dynamics (history 4096) grew ~0.8 MB over
// 68 min of wall time that way. Now they are not kept.
TEST(NodeMemory, HeartbeatsAndResendRequestsAreNotKeptForResends) {
  NodeConfig config = memqConfig();
  config.history_depth = 4096;  // the dynamics' depth
  LcmNode node(config);
  constexpr int kHeartbeats = 8000;
  // Heap in use may grow by allocator bookkeeping, never by one payload per heartbeat (8000 x
  // ~200 B = 1.6 MB before the fix, capped at 4096 of them = 0.8 MB).
  constexpr std::size_t kMaxHeapGrowthBytes = 64 * 1024;
  for (int i = 0; i < 100; ++i) {  // warm-up: maps, strings, memq's queue
    node.publishHeartbeat();
    node.requestResend("GYRO", i, i);
    node.spinOnce(0.0);
  }
  const std::size_t before = mallinfo2().uordblks;
  for (int i = 0; i < kHeartbeats; ++i) {
    node.publishHeartbeat();
    node.requestResend("GYRO", i, i);
    node.spinOnce(0.0);  // memq queues what it loops back until handled
  }
  const std::size_t after = mallinfo2().uordblks;
  EXPECT_LT(after > before ? after - before : 0, kMaxHeapGrowthBytes);

  int copies = 0;
  node.lcm().subscribeFunction(
      node.channelName("HEARTBEAT"),
      +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &copies);
  resend_request_t request{};
  request.header.publisher_id = -42;
  request.channel = node.channelName("HEARTBEAT");
  request.first_seq = 0;
  request.last_seq = -1;
  request.requester = "test";
  ASSERT_EQ(node.lcm().publish(node.channelName("RESEND"), &request), 0);
  ASSERT_TRUE(node.spinUntil([&] { return node.counters().resend_requests_served == 1; },
                             kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().resent_msgs, 0);
  EXPECT_EQ(node.counters().resend_unavailable, kHeartbeats + 100);
  EXPECT_EQ(copies, 0);
}

}  // namespace
