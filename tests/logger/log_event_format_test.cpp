// The logger reads header_t straight from raw payloads; these tests pin that layout against the
// code lcm-gen generates.
#include "logger/log_event_format.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "core/message_checks.hpp"

namespace attsim::logger {
namespace {

template <class T>
std::vector<std::uint8_t> encode(const T& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return bytes;
}

TEST(LogEventFormat, HeaderFieldsAreReadFromTheGeneratedEncodingOfEveryType) {
  // Values with every byte different, so a swapped or shifted field cannot pass.
  header_t header;
  header.utime = 0x0102030405060708LL;
  header.sim_utime = 0x1112131415161718LL;
  header.seq = 0x2122232425262728LL;
  header.publisher_id = 0x3132333435363738LL;
  auto check = [&](auto msg) {
    msg.header = header;
    const auto bytes = encode(msg);
    PayloadHeader peek;
    ASSERT_TRUE(peekAttsimHeader(bytes.data(), bytes.size(), &peek)) << msg.getTypeName();
    EXPECT_EQ(peek.fingerprint, decltype(msg)::getHash());
    EXPECT_EQ(peek.utime, header.utime);
    EXPECT_EQ(peek.sim_utime, header.sim_utime);
    EXPECT_EQ(peek.seq, header.seq);
    EXPECT_EQ(peek.publisher_id, header.publisher_id);
    EXPECT_EQ(attsimTypeName(peek.fingerprint), std::string("attsim.") + msg.getTypeName());
  };
  check(gyro_t{});
  check(attitude_truth_t{});
  check(star_tracker_t{});
  check(actuator_command_t{});
  check(attitude_estimate_t{});
  check(attitude_reference_t{});
  check(sim_command_t{});
  check(sim_control_t{});
  check(resend_request_t{});
  check(log_progress_t{});
  check(scenario_t{});
  check(heartbeat_t{});
}

TEST(LogEventFormat, ForeignAndShortPayloadsHaveNoAttsimHeader) {
  std::vector<std::uint8_t> foreign(64, 0xAB);  // some other LCM type's fingerprint
  PayloadHeader peek;
  EXPECT_FALSE(peekAttsimHeader(foreign.data(), foreign.size(), &peek));
  const auto gyro = encode(gyro_t{});
  EXPECT_FALSE(peekAttsimHeader(gyro.data(), kAttsimHeaderPrefixBytes - 1, &peek));
  std::int64_t fingerprint = 0;
  EXPECT_TRUE(peekFingerprint(foreign.data(), foreign.size(), &fingerprint));
  EXPECT_TRUE(attsimTypeName(fingerprint).empty());
}

TEST(LogEventFormat, OnlyPeriodicSimulationOutputsAreScheduled) {
  EXPECT_TRUE(isScheduledType(gyro_t::getHash()));
  EXPECT_TRUE(isScheduledType(attitude_truth_t::getHash()));
  EXPECT_TRUE(isScheduledType(actuator_command_t::getHash()));
  EXPECT_FALSE(isScheduledType(heartbeat_t::getHash()));
  EXPECT_FALSE(isScheduledType(resend_request_t::getHash()));
  EXPECT_FALSE(isScheduledType(log_progress_t::getHash()));
  EXPECT_FALSE(isScheduledType(sim_command_t::getHash()));
}

}  // namespace
}  // namespace attsim::logger
