// Unit tests of LcmNode over memq:// (LCM's real in-process transport: no network at all).
// One memq LCM instance only talks to itself, so other publishers (other publisher ids, gaps,
// duplicates, restarts) are played by encoding messages with hand-made headers and publishing
// the bytes raw through node.lcm().
#include "core/lcm_node.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <iterator>
#include <thread>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/random.hpp"

namespace attsim {
namespace {

// [s] generous bound for memq deliveries that normally take microseconds (CI machines are busy).
constexpr double kDeliveryTimeoutS = 2.0;
// [s] short wait used to show that something does NOT arrive.
constexpr double kQuietWaitS = 0.05;
// A fake publisher id: a "process start time" in us, long before any test subscribes.
constexpr std::int64_t kPublisherA = 1'700'000'000'000'000;

NodeConfig memqConfig(const std::string& name = "test-node") {
  NodeConfig config;
  config.process_name = name;
  config.lcm_url = "memq://";
  config.heartbeat_period_s = 0.0;         // heartbeats only where a test asks for them
  config.install_signal_handlers = false;  // one test raises SIGTERM in a child process
  return config;
}

gyro_t makeGyro(std::int64_t sim_utime) {
  gyro_t gyro{};
  gyro.header.sim_utime = sim_utime;
  gyro.omega_b[0] = 1e-3 * static_cast<double>(sim_utime);
  gyro.omega_b[1] = -2e-3;
  gyro.omega_b[2] = 3e-3;
  gyro.interval_s = 0.01;
  gyro.valid = true;
  return gyro;
}

// A gyro_t as another process would have published it.
std::vector<std::uint8_t> encodeForeignGyro(std::int64_t publisher_id, std::int64_t seq) {
  gyro_t gyro = makeGyro(10'000 * seq);
  gyro.header.publisher_id = publisher_id;
  gyro.header.seq = seq;
  gyro.header.utime = wallUtimeNow();
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(gyro.getEncodedSize()));
  gyro.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

void publishRaw(LcmNode& node, const std::string& full_channel,
                const std::vector<std::uint8_t>& bytes) {
  ASSERT_EQ(node.lcm().publish(full_channel, bytes.data(), static_cast<unsigned>(bytes.size())), 0);
}

void publishForeignGyro(LcmNode& node, std::int64_t publisher_id, std::int64_t seq) {
  publishRaw(node, node.channelName("GYRO"), encodeForeignGyro(publisher_id, seq));
}

// Records what a typed subscription delivered.
struct Received {
  std::vector<std::int64_t> seqs;
  std::vector<std::int64_t> publisher_ids;
  std::vector<RxInfo> infos;
  std::vector<gyro_t> messages;
};

void subscribeRecording(LcmNode& node, Received& received, SubscribeOptions options = {}) {
  node.subscribe<gyro_t>(
      "GYRO",
      [&received](const gyro_t& msg, const RxInfo& info) {
        received.seqs.push_back(info.seq);
        received.publisher_ids.push_back(info.publisher_id);
        received.infos.push_back(info);
        received.messages.push_back(msg);
      },
      options);
}

// Records resend requests seen on the bus (the node under test hears its own requests).
struct ResendLog {
  std::vector<resend_request_t> requests;
};

void subscribeResendLog(LcmNode& node, ResendLog& log) {
  node.subscribe<resend_request_t>("RESEND", [&log](const resend_request_t& msg, const RxInfo&) {
    log.requests.push_back(msg);
  });
}

TEST(LcmNode, TypedSubscribeDeliversDecodedMessagesOnPrefixedChannel) {
  NodeConfig config = memqConfig();
  config.prefix = "SC1_";
  LcmNode node(config);
  Received received;
  subscribeRecording(node, received);
  int unprefixed = 0;
  node.subscribe<gyro_t>("^GYRO$", [&](const gyro_t&, const RxInfo&) { ++unprefixed; });

  const std::int64_t before_utime = wallUtimeNow();
  for (std::int64_t k = 0; k < 3; ++k) EXPECT_EQ(node.publish("GYRO", makeGyro(10'000 * k)), k);
  const std::int64_t after_utime = wallUtimeNow();
  ASSERT_TRUE(node.spinUntil([&] { return received.seqs.size() == 3; }, kDeliveryTimeoutS));

  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 1, 2}));
  for (std::size_t k = 0; k < 3; ++k) {
    const gyro_t expected = makeGyro(10'000 * static_cast<std::int64_t>(k));
    const gyro_t& got = received.messages[k];
    EXPECT_EQ(received.infos[k].channel, "SC1_GYRO");
    EXPECT_EQ(got.header.sim_utime, expected.header.sim_utime);  // the caller's, untouched
    EXPECT_EQ(got.header.publisher_id, node.publisherId());
    EXPECT_GE(got.header.utime, before_utime);
    EXPECT_LE(got.header.utime, after_utime);
    EXPECT_EQ(got.omega_b[0], expected.omega_b[0]);  // bit-exact through encode/decode
    EXPECT_EQ(got.valid, expected.valid);
    EXPECT_GT(received.infos[k].recv_utime, 0);
  }
  EXPECT_EQ(unprefixed, 0);  // "GYRO" itself is another simulation's channel
  EXPECT_EQ(node.counters().msgs_out, 3);
  EXPECT_EQ(node.counters().msgs_in, 3);
  EXPECT_EQ(node.counters().seq_gaps, 0);
}

TEST(LcmNode, PublishNumbersEachChannelIndependentlyFromZero) {
  LcmNode node(memqConfig());
  EXPECT_EQ(node.publish("GYRO", makeGyro(0)), 0);
  EXPECT_EQ(node.publish("GYRO", makeGyro(1)), 1);
  EXPECT_EQ(node.publish("OTHER", makeGyro(2)), 0);
  EXPECT_EQ(node.publish("GYRO", makeGyro(3)), 2);
  EXPECT_EQ(node.counters().msgs_out, 4);
}

TEST(LcmNode, TwoNodesInOneProcessHaveDistinctPublisherIds) {
  LcmNode first(memqConfig("first"));
  LcmNode second(memqConfig("second"));
  EXPECT_NE(first.publisherId(), second.publisherId());
}

TEST(LcmNode, LatestCountsGapsAndDropsDuplicatesAndOlderMessages) {
  LcmNode node(memqConfig());
  Received received;
  subscribeRecording(node, received);  // Latest is the default
  for (std::int64_t seq : {0, 1, 4, 4, 2, 5}) publishForeignGyro(node, kPublisherA, seq);
  ASSERT_TRUE(node.spinUntil([&] { return node.counters().duplicates == 2; }, kDeliveryTimeoutS));
  node.spinOnce(kQuietWaitS);

  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 1, 4, 5}));
  EXPECT_EQ(node.counters().seq_gaps, 2);    // 2 and 3 were missing when 4 arrived
  EXPECT_EQ(node.counters().duplicates, 2);  // 4 again, and 2 after 4 (out of order: never applied)
  EXPECT_EQ(node.counters().msgs_in, 4);
}

TEST(LcmNode, NewPublisherIdIsARestartNotAGapAndTheOldOneIsIgnored) {
  LcmNode node(memqConfig());
  Received received;
  SubscribeOptions options;
  options.newest_publisher_only = true;
  subscribeRecording(node, received, options);
  // Publisher ids are start times: the restarted instance started after we subscribed.
  const std::int64_t restarted_id = wallUtimeNow() + 1'000'000;
  for (std::int64_t seq = 0; seq < 5; ++seq) publishForeignGyro(node, kPublisherA, seq);
  for (std::int64_t seq = 0; seq < 3; ++seq) publishForeignGyro(node, restarted_id, seq);
  publishForeignGyro(node, kPublisherA, 5);  // the old instance, still (or late) on the bus
  ASSERT_TRUE(
      node.spinUntil([&] { return node.counters().stale_publisher == 1; }, kDeliveryTimeoutS));

  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 1, 2, 3, 4, 0, 1, 2}));
  EXPECT_EQ(received.publisher_ids.back(), restarted_id);
  EXPECT_EQ(node.counters().new_publishers, 1);
  EXPECT_EQ(node.counters().seq_gaps, 0);
  EXPECT_EQ(node.counters().duplicates, 0);
}

TEST(LcmNode, PublisherStartedAfterSubscribingIsOwedFromSeqZero) {
  LcmNode node(memqConfig());
  Received latest;
  subscribeRecording(node, latest);
  const std::int64_t restarted_id = wallUtimeNow() + 1'000'000;
  publishForeignGyro(node, restarted_id, 2);  // its seq 0 and 1 were lost
  ASSERT_TRUE(node.spinUntil([&] { return latest.seqs.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().seq_gaps, 2);

  LcmNode in_order_node(memqConfig());
  Received in_order;
  SubscribeOptions options;
  options.delivery = Delivery::InOrder;
  subscribeRecording(in_order_node, in_order, options);
  ResendLog resend_log;
  subscribeResendLog(in_order_node, resend_log);
  publishForeignGyro(in_order_node, restarted_id, 2);
  ASSERT_TRUE(
      in_order_node.spinUntil([&] { return !resend_log.requests.empty(); }, kDeliveryTimeoutS));
  EXPECT_TRUE(in_order.seqs.empty());  // held until 0 and 1 come
  EXPECT_EQ(resend_log.requests[0].first_seq, 0);
  EXPECT_EQ(resend_log.requests[0].last_seq, 1);
}

TEST(LcmNode, EveryPublisherOnASharedChannelIsFollowedSeparately) {
  LcmNode node(memqConfig());
  Received received;
  subscribeRecording(node, received);  // e.g. HEARTBEAT: one channel, many processes
  constexpr std::int64_t kPublisherC = kPublisherA + 1;
  for (std::int64_t seq = 10; seq < 13; ++seq) {
    publishForeignGyro(node, kPublisherC, seq + 100);
    publishForeignGyro(node, kPublisherA, seq);
  }
  ASSERT_TRUE(node.spinUntil([&] { return received.seqs.size() == 6; }, kDeliveryTimeoutS));
  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{110, 10, 111, 11, 112, 12}));
  EXPECT_EQ(node.counters().seq_gaps, 0);  // both were running before we subscribed
  EXPECT_EQ(node.counters().stale_publisher, 0);
  EXPECT_EQ(node.counters().duplicates, 0);
  EXPECT_EQ(node.counters().new_publishers, 1);
}

TEST(LcmNode, LateJoinerStartsWhereItJoinedUnlessOwedFromZero) {
  LcmNode node(memqConfig());
  Received joined;
  subscribeRecording(node, joined);
  publishForeignGyro(node, kPublisherA, 7);
  ASSERT_TRUE(node.spinUntil([&] { return joined.seqs.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().seq_gaps, 0);

  LcmNode owed_node(memqConfig());
  Received owed;
  SubscribeOptions options;
  options.owed_from_seq0 = true;
  subscribeRecording(owed_node, owed, options);
  publishForeignGyro(owed_node, kPublisherA, 7);
  ASSERT_TRUE(owed_node.spinUntil([&] { return owed.seqs.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(owed_node.counters().seq_gaps, 7);  // 0..6 were owed and never seen
}

TEST(LcmNode, InOrderHoldsEarlyMessagesRequestsTheMissingOneAndDeliversInOrder) {
  LcmNode node(memqConfig("consumer"));
  Received received;
  SubscribeOptions options;
  options.delivery = Delivery::InOrder;
  subscribeRecording(node, received, options);
  ResendLog resend_log;
  subscribeResendLog(node, resend_log);

  for (std::int64_t seq : {0, 1, 3, 4}) publishForeignGyro(node, kPublisherA, seq);
  ASSERT_TRUE(node.spinUntil([&] { return !resend_log.requests.empty(); }, kDeliveryTimeoutS));
  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 1}));  // 3 and 4 held, not skipped
  const resend_request_t& request = resend_log.requests.front();
  EXPECT_EQ(request.channel, "GYRO");
  EXPECT_EQ(request.first_seq, 2);
  EXPECT_EQ(request.last_seq, 2);
  EXPECT_EQ(request.requester, "consumer");

  publishForeignGyro(node, kPublisherA, 2);  // the owner answers
  ASSERT_TRUE(node.spinUntil([&] { return received.seqs.size() == 5; }, kDeliveryTimeoutS));
  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(node.counters().seq_gaps, 1);
  EXPECT_EQ(node.counters().gaps_given_up, 0);
  EXPECT_GE(node.counters().resend_requests_sent, 1);

  publishForeignGyro(node, kPublisherA, 2);  // a second answer to a repeated request
  node.spinOnce(kQuietWaitS);
  EXPECT_EQ(received.seqs.size(), 5u);
  EXPECT_EQ(node.counters().duplicates, 1);
}

TEST(LcmNode, InOrderGivesUpLoudlyAfterTheResendLimitAndContinues) {
  LcmNode node(memqConfig());
  Received received;
  SubscribeOptions options;
  options.delivery = Delivery::InOrder;
  options.resend_after_s = 0.002;
  options.resend_retry_s = 0.005;
  options.resend_max_attempts = 3;
  subscribeRecording(node, received, options);
  ResendLog resend_log;
  subscribeResendLog(node, resend_log);

  for (std::int64_t seq : {0, 2, 3}) publishForeignGyro(node, kPublisherA, seq);  // 1 is lost
  ASSERT_TRUE(
      node.spinUntil([&] { return node.counters().gaps_given_up == 1; }, kDeliveryTimeoutS));
  node.spinOnce(kQuietWaitS);  // let the last looped-back request arrive in the log

  EXPECT_EQ(received.seqs, (std::vector<std::int64_t>{0, 2, 3}));
  EXPECT_EQ(node.counters().resend_requests_sent, 3);
  EXPECT_EQ(resend_log.requests.size(), 3u);
  EXPECT_EQ(node.counters().msgs_lost, 1);
  EXPECT_EQ(node.counters().seq_gaps, 1);

  publishForeignGyro(node, kPublisherA, 1);  // too late: applying it now would be out of order
  node.spinOnce(kQuietWaitS);
  EXPECT_EQ(received.seqs.size(), 3u);
  EXPECT_EQ(node.counters().duplicates, 1);
}

TEST(LcmNode, RequestMissingAsksForEverythingFromTheNextOwedSeq) {
  LcmNode node(memqConfig());
  Received received;
  SubscribeOptions options;
  options.delivery = Delivery::InOrder;
  subscribeRecording(node, received, options);
  ResendLog resend_log;
  subscribeResendLog(node, resend_log);

  EXPECT_FALSE(node.requestMissing("GYRO"));  // nobody followed yet: no one to ask
  for (std::int64_t seq = 0; seq < 3; ++seq) publishForeignGyro(node, kPublisherA, seq);
  ASSERT_TRUE(node.spinUntil([&] { return received.seqs.size() == 3; }, kDeliveryTimeoutS));
  EXPECT_TRUE(node.requestMissing("GYRO"));
  ASSERT_TRUE(node.spinUntil([&] { return resend_log.requests.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(resend_log.requests[0].first_seq, 3);
  EXPECT_EQ(resend_log.requests[0].last_seq, -1);
}

// The first messages of a lockstep run can go out before a consumer subscribed: a consumer owed
// everything from seq 0 that has received nothing must still be able to ask, or it waits forever.
TEST(LcmNode, RequestMissingWithNothingReceivedAsksFromSeqZeroWhenOwedFromStart) {
  LcmNode node(memqConfig());
  Received received;
  SubscribeOptions options;
  options.delivery = Delivery::InOrder;
  options.owed_from_seq0 = true;
  subscribeRecording(node, received, options);
  ResendLog resend_log;
  subscribeResendLog(node, resend_log);

  EXPECT_TRUE(node.requestMissing("GYRO"));
  ASSERT_TRUE(node.spinUntil([&] { return resend_log.requests.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(resend_log.requests[0].channel, node.channelName("GYRO"));
  EXPECT_EQ(resend_log.requests[0].first_seq, 0);
  EXPECT_EQ(resend_log.requests[0].last_seq, -1);
}

// Lockstep processes share deterministic --instance ids on their data; heartbeats and resend
// requests are wall-clock traffic and keep a unique start-time id, so a HEARTBEAT subscriber
// follows each process as its own stream.
TEST(LcmNode, InstanceIdGoesOnDataWhileHeartbeatsKeepAUniqueId) {
  NodeConfig first_config = memqConfig("first");
  first_config.publisher_id = 1;
  first_config.heartbeat_period_s = 0.05;
  LcmNode node(first_config);
  std::vector<heartbeat_t> heartbeats;
  node.subscribe<heartbeat_t>(
      "HEARTBEAT", [&](const heartbeat_t& msg, const RxInfo&) { heartbeats.push_back(msg); });
  Received received;
  subscribeRecording(node, received);
  node.publish("GYRO", makeGyro(0));
  ASSERT_TRUE(node.spinUntil([&] { return !heartbeats.empty() && !received.seqs.empty(); },
                             kDeliveryTimeoutS));
  EXPECT_EQ(received.messages[0].header.publisher_id, 1);
  EXPECT_EQ(node.publisherId(), 1);
  EXPECT_NE(heartbeats[0].header.publisher_id, 1);
  EXPECT_GE(heartbeats[0].header.publisher_id, node.startUtime());
}

TEST(LcmNode, AnswersResendRequestsWithTheSameBytes) {
  LcmNode node(memqConfig());
  // Raw capture of what goes on the bus for GYRO.
  struct Capture {
    std::vector<std::vector<std::uint8_t>> payloads;
    static void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string&, Capture* self) {
      const auto* data = static_cast<const std::uint8_t*>(rbuf->data);
      self->payloads.emplace_back(data, data + rbuf->data_size);
    }
  } capture;
  node.lcm().subscribeFunction("GYRO", &Capture::onMessage, &capture);

  for (std::int64_t k = 0; k < 5; ++k) node.publish("GYRO", makeGyro(10'000 * k));
  ASSERT_TRUE(node.spinUntil([&] { return capture.payloads.size() == 5; }, kDeliveryTimeoutS));

  resend_request_t request{};
  request.header.publisher_id = kPublisherA;  // someone else asks
  request.channel = "GYRO";
  request.first_seq = 1;
  request.last_seq = 3;
  request.requester = "test";
  node.lcm().publish("RESEND", &request);
  ASSERT_TRUE(node.spinUntil([&] { return capture.payloads.size() == 8; }, kDeliveryTimeoutS));
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(capture.payloads[5 + k], capture.payloads[1 + k]);
  EXPECT_EQ(node.counters().resend_requests_served, 1);
  EXPECT_EQ(node.counters().resent_msgs, 3);
  EXPECT_EQ(node.counters().msgs_out, 5);  // resent copies are not new output

  request.first_seq = 3;  // 3 and 4 exist, 5..9 were never published
  request.last_seq = 9;
  node.lcm().publish("RESEND", &request);
  ASSERT_TRUE(node.spinUntil([&] { return capture.payloads.size() == 10; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().resend_unavailable, 5);

  request.channel = "NOT_MINE";
  node.lcm().publish("RESEND", &request);
  node.spinOnce(kQuietWaitS);
  EXPECT_EQ(node.counters().resend_requests_served, 2);
}

TEST(LcmNode, ResendHistoryKeepsOnlyTheLastHistoryDepthPayloads) {
  NodeConfig config = memqConfig();
  config.history_depth = 4;
  LcmNode node(config);
  for (std::int64_t k = 0; k < 10; ++k) node.publish("GYRO", makeGyro(k));
  resend_request_t request{};
  request.header.publisher_id = kPublisherA;
  request.channel = "GYRO";
  request.first_seq = 0;
  request.last_seq = -1;  // everything it still has: 6..9
  node.lcm().publish("RESEND", &request);
  ASSERT_TRUE(node.spinUntil([&] { return node.counters().resend_requests_served == 1; },
                             kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().resent_msgs, 4);
  EXPECT_EQ(node.counters().resend_unavailable, 6);
}

TEST(LcmNode, AHugeResendRangeIsAnsweredWithoutWalkingIt) {
  LcmNode node(memqConfig());
  for (std::int64_t k = 0; k < 3; ++k) node.publish("GYRO", makeGyro(k));
  resend_request_t request{};
  request.header.publisher_id = kPublisherA;
  request.channel = "GYRO";
  request.first_seq = 0;
  request.last_seq = std::int64_t{1} << 50;  // a corrupt or hostile request
  node.lcm().publish("RESEND", &request);
  const double start = monotonicNow();
  ASSERT_TRUE(node.spinUntil([&] { return node.counters().resend_requests_served == 1; },
                             kDeliveryTimeoutS));
  constexpr double kMaxAnswerS = 0.5;  // walking 2^50 seq numbers would take days
  EXPECT_LT(monotonicNow() - start, kMaxAnswerS);
  EXPECT_EQ(node.counters().resent_msgs, 3);
  EXPECT_EQ(node.counters().resend_unavailable, (std::int64_t{1} << 50) + 1 - 3);
}

TEST(LcmNode, UndecodableDatagramsAreCountedDroppedAndSurvived) {
  LcmNode node(memqConfig());
  Received received;
  subscribeRecording(node, received);
  int truth_delivered = 0;
  node.subscribe<attitude_truth_t>(
      "ATT_TRUTH", [&](const attitude_truth_t&, const RxInfo&) { ++truth_delivered; });

  Random random(42, "lcm_node_test");
  std::vector<std::uint8_t> noise(97);
  for (auto& byte : noise) byte = static_cast<std::uint8_t>(random.nextU64() & 0xFF);
  publishRaw(node, "GYRO", noise);  // 1: random bytes

  std::vector<std::uint8_t> truncated = encodeForeignGyro(kPublisherA, 0);
  truncated.resize(truncated.size() / 2);
  publishRaw(node, "GYRO", truncated);  // 2: a gyro_t cut short

  heartbeat_t wrong_type{};
  std::vector<std::uint8_t> wrong(static_cast<std::size_t>(wrong_type.getEncodedSize()));
  wrong_type.encode(wrong.data(), 0, static_cast<int>(wrong.size()));
  publishRaw(node, "GYRO", wrong);  // 3: another type on the channel (fingerprint mismatch)

  std::vector<std::uint8_t> padded = encodeForeignGyro(kPublisherA, 0);
  padded.push_back(0);
  publishRaw(node, "GYRO", padded);  // 4: a valid gyro_t followed by a stray byte

  publishRaw(node, "GYRO", {});  // 5: empty datagram

  // 6: a truth message whose int8 num_wheels is -1 on the wire. LCM's generated decode then
  // calls vector::resize(size_t(-1)) and throws std::length_error.
  attitude_truth_t truth{};
  truth.num_wheels = 0;
  std::vector<std::uint8_t> negative(static_cast<std::size_t>(truth.getEncodedSize()));
  truth.encode(negative.data(), 0, static_cast<int>(negative.size()));
  const std::size_t num_wheels_offset =
      8 + static_cast<std::size_t>(truth.header._getEncodedSizeNoHash()) + 16 * sizeof(double);
  ASSERT_EQ(negative.at(num_wheels_offset), 0);
  negative[num_wheels_offset] = 0xFF;
  publishRaw(node, "ATT_TRUTH", negative);
  constexpr std::int64_t kMalformedSent = 6;

  publishForeignGyro(node, kPublisherA, 0);  // and life goes on
  ASSERT_TRUE(node.spinUntil([&] { return received.seqs.size() == 1; }, kDeliveryTimeoutS));
  EXPECT_EQ(node.counters().decode_errors, kMalformedSent);
  EXPECT_EQ(truth_delivered, 0);
  EXPECT_EQ(node.counters().msgs_in, 1);
}

TEST(LcmNode, CountRejectedIsReportedSeparatelyFromDecodeErrors) {
  LcmNode node(memqConfig());
  node.countRejected();
  node.countRejected("GYRO", "omega_b[0] is NaN");
  EXPECT_EQ(node.counters().rejected, 2);
  EXPECT_EQ(node.counters().decode_errors, 0);
}

TEST(LcmNode, HandlerExceptionsReachTheCallerOfSpinOnce) {
  LcmNode node(memqConfig());
  node.subscribe<gyro_t>("GYRO",
                         [](const gyro_t&, const RxInfo&) { throw std::runtime_error("boom"); });
  node.publish("GYRO", makeGyro(0));
  EXPECT_THROW(node.spinUntil([] { return false; }, kDeliveryTimeoutS), std::runtime_error);
}

TEST(LcmNode, HeartbeatReportsCountersStateAndMainOutputRate) {
  NodeConfig config = memqConfig("attsim-gyro");
  config.prefix = "SC2_";
  config.heartbeat_period_s = 0.2;
  LcmNode node(config);
  std::vector<heartbeat_t> heartbeats;
  node.subscribe<heartbeat_t>(
      "HEARTBEAT", [&](const heartbeat_t& msg, const RxInfo&) { heartbeats.push_back(msg); });
  Received received;
  subscribeRecording(node, received);

  constexpr double kOutputRateHz = 100.0;
  node.setMainOutput("GYRO", kOutputRateHz);
  node.setState(heartbeat_t::STATE_RUNNING, "sampling");
  node.setSimUtime(123'456);
  node.countRejected();
  std::int64_t published = 0;
  node.addTimer(1.0 / kOutputRateHz, [&] { node.publish("GYRO", makeGyro(published++)); });
  ASSERT_TRUE(node.spinUntil([&] { return heartbeats.size() >= 3; }, 5.0));

  const heartbeat_t& last = heartbeats.back();
  EXPECT_EQ(last.process, "SC2_attsim-gyro");
  EXPECT_EQ(last.pid, static_cast<std::int32_t>(getpid()));
  EXPECT_EQ(last.start_utime, node.startUtime());
  EXPECT_EQ(last.sim_utime, 123'456);
  EXPECT_EQ(last.state, heartbeat_t::STATE_RUNNING);
  EXPECT_EQ(last.note, "sampling");
  EXPECT_EQ(last.rejected, 1);
  EXPECT_EQ(last.decode_errors, 0);
  EXPECT_EQ(last.seq_gaps, 0);
  EXPECT_GT(last.msgs_out, 0);
  EXPECT_LE(last.msgs_out, published);
  EXPECT_EQ(last.configured_rate_hz, kOutputRateHz);
  // The reported rate is the outputs in the heartbeat's window over its length. Count them
  // independently from what was received (header.utime between the last two heartbeats); the
  // windows' edges differ by the few microseconds between taking the summary and stamping the
  // heartbeat, so allow one output at each edge.
  const heartbeat_t& previous = heartbeats[heartbeats.size() - 2];
  const double window_s = 1e-6 * static_cast<double>(last.header.utime - previous.header.utime);
  int outputs_in_window = 0;
  for (const gyro_t& gyro : received.messages) {
    if (gyro.header.utime > previous.header.utime && gyro.header.utime <= last.header.utime) {
      ++outputs_in_window;
    }
  }
  constexpr double kEdgeOutputs = 2.0;
  EXPECT_NEAR(last.rate_hz, outputs_in_window / window_s, kEdgeOutputs / window_s);
  // Never above the configured rate (ticks more than a period late are skipped, not bunched).
  // How close to it the machine keeps is a scheduling figure: bench/timer_floor_bench.
  EXPECT_LE(last.rate_hz, kOutputRateHz + kEdgeOutputs / window_s);
  EXPECT_GE(last.jitter_max_us, last.jitter_p99_us);
  EXPECT_EQ(last.header.publisher_id, node.publisherId());
  // Heartbeats are the node's own traffic: not counted as the process's output.
  EXPECT_EQ(node.counters().msgs_out, published);
}

TEST(LcmNode, TimersKeepTheirPeriodWithoutDriftOrBusyWaiting) {
  LcmNode node(memqConfig());
  constexpr double kPeriodS = 0.1;
  constexpr double kRunS = 4.0;
  // Every 4th callback blocks the loop for 1.5 periods, so the tick after it fires half a period
  // late. Absolute deadlines (t0 + k period) put the tick after that back on the grid, only half
  // a period later; a relative timer (next = fire time + period, or end of callback + period)
  // can never fire two ticks less than a period apart. No wake-up latency enters this unless it
  // exceeds a quarter period (25 ms) after every one of the ten blocks: how late a loaded
  // machine wakes a sleeper is measured by bench/timer_floor_bench, not asserted here.
  constexpr double kBlockS = 1.5 * kPeriodS;
  constexpr double kCatchUpIntervalS = 0.75 * kPeriodS;
  std::vector<double> tick_times_s;
  const double t0 = monotonicNow();
  node.addTimer(kPeriodS, [&] {
    tick_times_s.push_back(monotonicNow());
    if (tick_times_s.size() % 4 == 3) {
      std::this_thread::sleep_for(std::chrono::duration<double>(kBlockS));
    }
  });
  timespec cpu_start{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu_start);
  const double wall_start = monotonicNow();
  node.spinUntil([] { return false; }, kRunS);
  const double wall_s = monotonicNow() - wall_start;
  timespec cpu_end{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu_end);
  const double cpu_s = static_cast<double>(cpu_end.tv_sec - cpu_start.tv_sec) +
                       1e-9 * static_cast<double>(cpu_end.tv_nsec - cpu_start.tv_nsec);

  const int nominal_ticks = static_cast<int>(kRunS / kPeriodS);
  const int ticks = static_cast<int>(tick_times_s.size());
  EXPECT_LE(ticks, nominal_ticks);
  ASSERT_GE(ticks, 8);
  // A tick serves deadline k = floor((t - t0) / period), never one before the first, never one
  // twice (a late tick skips what it overslept, it does not bunch).
  long previous_deadline = 0;
  double shortest_interval_s = INFINITY;
  for (std::size_t i = 0; i < tick_times_s.size(); ++i) {
    const long deadline = static_cast<long>(std::floor((tick_times_s[i] - t0) / kPeriodS));
    EXPECT_GT(deadline, previous_deadline) << "tick before the first deadline or bunched";
    previous_deadline = deadline;
    if (i > 0) {
      shortest_interval_s = std::min(shortest_interval_s, tick_times_s[i] - tick_times_s[i - 1]);
    }
  }
  RecordProperty("shortest_interval_us", std::to_string(1e6 * shortest_interval_s));
  RecordProperty("cpu_fraction", std::to_string(cpu_s / wall_s));
  RecordProperty("ticks", ticks);
  EXPECT_LT(shortest_interval_s, kCatchUpIntervalS) << "no tick caught up with the grid";
  // A busy loop would burn ~100 % of a core (its share of one under load); sleeping in ppoll
  // costs well under 5 %.
  constexpr double kMaxCpuFraction = 0.05;
  EXPECT_LT(cpu_s / wall_s, kMaxCpuFraction);
}

TEST(LcmNode, StopFromAnotherThreadWakesSpin) {
  LcmNode node(memqConfig());  // no timers at all: spin would sleep its full wait otherwise
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    node.stop();
  });
  const double start = monotonicNow();
  node.spin();
  const double elapsed = monotonicNow() - start;
  stopper.join();
  constexpr double kMaxStopLatencyS = 0.5;  // spin's own wait is 1 s; the wake pipe cuts it
  EXPECT_LT(elapsed, kMaxStopLatencyS);
  EXPECT_EQ(node.state(), heartbeat_t::STATE_STOPPING);
}

TEST(LcmNode, SigtermStopsSpinCleanlyWithAFinalHeartbeat) {
  // In a child process: the signal flag is process-wide and stays set.
  int ready_pipe[2];
  ASSERT_EQ(pipe(ready_pipe), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(ready_pipe[0]);
    NodeConfig config = memqConfig("sigterm-child");
    config.install_signal_handlers = true;
    config.heartbeat_period_s = 10.0;
    LcmNode node(config);
    int stopping_heartbeats = 0;
    node.subscribe<heartbeat_t>("HEARTBEAT", [&](const heartbeat_t& msg, const RxInfo&) {
      if (msg.state == heartbeat_t::STATE_STOPPING) ++stopping_heartbeats;
    });
    const char byte = 'r';
    if (write(ready_pipe[1], &byte, 1) != 1) _exit(10);
    node.spin();  // returns on SIGTERM
    // The final heartbeat went out; hear it (handlers still work after stop).
    for (int i = 0; i < 100 && stopping_heartbeats == 0; ++i) {
      node.lcm().handleTimeout(10);
    }
    _exit(stopping_heartbeats == 1 ? 0 : 11);
  }
  close(ready_pipe[1]);
  char byte = 0;
  ASSERT_EQ(read(ready_pipe[0], &byte, 1), 1);
  close(ready_pipe[0]);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // let it enter ppoll
  const double start = monotonicNow();
  kill(child, SIGTERM);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  const double elapsed = monotonicNow() - start;
  ASSERT_TRUE(WIFEXITED(status)) << "child killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  constexpr double kMaxStopLatencyS = 0.5;  // the self-pipe wakes ppoll at once
  EXPECT_LT(elapsed, kMaxStopLatencyS);
}

TEST(LcmNode, UnusableUrlFailsWithAClearError) {
  NodeConfig config = memqConfig();
  config.lcm_url = "nosuchprovider://";
  try {
    LcmNode node(config);
    FAIL() << "expected NodeError";
  } catch (const NodeError& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchprovider://"), std::string::npos);
  }
}

TEST(LcmUrl, ExplicitBeatsEnvironmentBeatsDefault) {
  const char* saved = std::getenv("LCM_DEFAULT_URL");
  const std::string saved_value = saved != nullptr ? saved : "";
  setenv("LCM_DEFAULT_URL", "memq://", 1);
  EXPECT_EQ(resolveLcmUrl("udpm://239.255.76.67:7667?ttl=0"), "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(resolveLcmUrl(""), "memq://");
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(resolveLcmUrl(""), "udpm://239.255.76.67:7667?ttl=0");
  if (saved != nullptr) setenv("LCM_DEFAULT_URL", saved_value.c_str(), 1);
}

TEST(PeriodStats, RateAndJitterOfAPeriodicOutputWithOneLatePeriod) {
  constexpr double kRateHz = 100.0;
  constexpr double kPeriodS = 1.0 / kRateHz;
  constexpr double kLateS = 0.003;   // one output 3 ms late
  constexpr double kExactUs = 1e-3;  // [us] float rounding of times around 1e3 s
  PeriodStats stats(kRateHz);
  const double t0 = 1000.0;
  // Outputs at k * period, k = 0..100, except output 50 which is late; its neighbours'
  // periods are +3 ms and -3 ms.
  for (int k = 0; k <= 100; ++k) {
    stats.record(t0 + k * kPeriodS + (k == 50 ? kLateS : 0.0));
  }
  const PeriodStats::Summary summary = stats.takeSummary(t0 + 101 * kPeriodS);
  EXPECT_EQ(summary.count, 101);
  EXPECT_NEAR(summary.rate_hz, kRateHz, 1e-9 * kRateHz);
  EXPECT_NEAR(summary.jitter_max_us, 1e6 * kLateS, kExactUs);
  // 2 of 100 periods are off: the 99th percentile (nearest rank 99) is one of them.
  EXPECT_NEAR(summary.jitter_p99_us, 1e6 * kLateS, kExactUs);

  // Next window: perfect periods -> zero jitter; the previous output anchors the first period.
  for (int k = 101; k <= 200; ++k) stats.record(t0 + k * kPeriodS);
  const PeriodStats::Summary next = stats.takeSummary(t0 + 201 * kPeriodS);
  EXPECT_EQ(next.count, 100);
  EXPECT_NEAR(next.jitter_max_us, 0.0, kExactUs);
  EXPECT_NEAR(next.rate_hz, kRateHz, 1e-6 * kRateHz);
}

TEST(PeriodStats, WithoutAConfiguredRateJitterIsAboutTheMeanPeriod) {
  PeriodStats stats;                                   // lockstep: no nominal wall-clock rate
  for (int k = 0; k < 10; ++k) stats.record(2.0 * k);  // exactly every 2 s
  const PeriodStats::Summary summary = stats.takeSummary(20.0);
  EXPECT_NEAR(summary.jitter_max_us, 0.0, 1e-6);
  EXPECT_NEAR(summary.rate_hz, 0.5, 1e-12);
}

TEST(NodeOptionsCli, ParsesEveryCommonOption) {
  CLI::App app("test");
  NodeOptions options;
  addNodeOptions(app, options);
  const char* argv[] = {"prog",        "--lcm-url", "memq://",  "--prefix",  "SC1_",
                        "--log-level", "debug",     "--set",    "a.b=1",     "--set",
                        "c=x=y",       "--clock",   "realtime", "--run-dir", "/tmp/run"};
  app.parse(static_cast<int>(std::size(argv)), argv);
  EXPECT_EQ(options.lcm_url, "memq://");
  EXPECT_EQ(options.prefix, "SC1_");
  EXPECT_EQ(options.log_level, "debug");
  EXPECT_EQ(options.sets, (std::vector<std::string>{"a.b=1", "c=x=y"}));  // order kept
  EXPECT_EQ(options.clock, "realtime");
  EXPECT_EQ(parseClockMode(options.clock), ClockMode::Realtime);
  EXPECT_EQ(options.run_dir, "/tmp/run");
  EXPECT_TRUE(options.scenario_file.empty());
}

TEST(NodeOptionsCli, RejectsBadClockLevelAndSet) {
  const std::vector<std::vector<const char*>> bad = {
      {"prog", "--clock", "fast"},
      {"prog", "--log-level", "loud"},
      {"prog", "--set", "novalue"},
      {"prog", "--set", "=1"},
      {"prog", "--scenario", "/nonexistent/scenario.yaml"},
  };
  for (const auto& args : bad) {
    CLI::App app("test");
    NodeOptions options;
    addNodeOptions(app, options);
    EXPECT_THROW(app.parse(static_cast<int>(args.size()), args.data()), CLI::ParseError)
        << args[1] << " " << args[2];
  }
  EXPECT_THROW(parseClockMode("fast"), std::invalid_argument);
  EXPECT_THROW(setupLogging("x", "loud"), std::invalid_argument);
}

}  // namespace
}  // namespace attsim
