#include "logger/log_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <lcm/lcm-cpp.hpp>

#include "attsim/gyro_t.hpp"
#include "log_test_util.hpp"

namespace attsim::logger {
namespace {

using testing::encodeMessage;
using testing::makeTempDir;

gyro_t gyroSample(std::int64_t seq) {
  gyro_t msg{};
  msg.header.seq = seq;
  msg.header.sim_utime = seq * 10000;
  msg.omega_b[0] = 1e-3 * static_cast<double>(seq);
  msg.valid = 1;
  return msg;
}

TEST(LogFile, EventsReadBackUnchangedAndLcmsOwnReaderAgrees) {
  const std::string path = makeTempDir() + "/log.lcm";
  constexpr int kEvents = 100;
  {
    LogFileWriter writer(path, 0);
    for (int k = 0; k < kEvents; ++k) {
      const auto bytes = encodeMessage(gyroSample(k));
      writer.write("GYRO", bytes.data(), static_cast<std::int64_t>(bytes.size()), 1000 + k);
    }
    EXPECT_EQ(writer.eventsWritten(), kEvents);
    EXPECT_EQ(writer.partCount(), 1);
    writer.flush();
    EXPECT_EQ(static_cast<std::uintmax_t>(writer.bytesWritten()),
              std::filesystem::file_size(path));  // the byte count is the file format's
  }
  LogFileReader reader(path);
  LoggedEvent event;
  int k = 0;
  while (reader.next(&event)) {
    EXPECT_EQ(event.channel, "GYRO");
    EXPECT_EQ(event.timestamp, 1000 + k);
    EXPECT_EQ(event.data, encodeMessage(gyroSample(k)));
    ++k;
  }
  EXPECT_EQ(k, kEvents);
  lcm::LogFile lcm_reader(path, "r");  // LCM's own reader: the file is a standard event log
  int lcm_count = 0;
  while (lcm_reader.readNextEvent() != nullptr) ++lcm_count;
  EXPECT_EQ(lcm_count, kEvents);
}

TEST(LogFile, SplittingKeepsEveryPartUnderTheLimitAndReadsBackInOrder) {
  const std::string path = makeTempDir() + "/log.lcm";
  constexpr std::int64_t kSplitBytes = 4096;
  constexpr int kEvents = 500;
  {
    LogFileWriter writer(path, kSplitBytes);
    for (int k = 0; k < kEvents; ++k) {
      const auto bytes = encodeMessage(gyroSample(k));
      writer.write("GYRO", bytes.data(), static_cast<std::int64_t>(bytes.size()), k);
    }
    EXPECT_GT(writer.partCount(), 5);
  }
  const auto parts = logPartPaths(path);
  ASSERT_GT(parts.size(), 5u);
  EXPECT_EQ(parts[1], path + ".1");
  for (const auto& part : parts) {
    EXPECT_LE(static_cast<std::int64_t>(std::filesystem::file_size(part)), kSplitBytes) << part;
    lcm::LogFile lcm_reader(part, "r");  // each part stands alone
    EXPECT_NE(lcm_reader.readNextEvent(), nullptr) << part;
  }
  LogFileReader reader(path);
  LoggedEvent event;
  int k = 0;
  while (reader.next(&event)) {
    EXPECT_EQ(event.data, encodeMessage(gyroSample(k)));
    ++k;
  }
  EXPECT_EQ(k, kEvents);
}

TEST(LogFile, ATruncatedLastEventEndsTheLogWithoutLosingEarlierOnes) {
  // What a kill -9 in the middle of a write leaves behind.
  const std::string path = makeTempDir() + "/log.lcm";
  constexpr int kEvents = 20;
  {
    LogFileWriter writer(path, 0);
    for (int k = 0; k < kEvents; ++k) {
      const auto bytes = encodeMessage(gyroSample(k));
      writer.write("GYRO", bytes.data(), static_cast<std::int64_t>(bytes.size()), k);
    }
  }
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 7);
  LogFileReader reader(path);
  LoggedEvent event;
  int k = 0;
  while (reader.next(&event)) {
    EXPECT_EQ(event.data, encodeMessage(gyroSample(k)));
    ++k;
  }
  EXPECT_EQ(k, kEvents - 1);
}

TEST(LogFile, FlushedEventsAreInTheFileBeforeClose) {
  const std::string path = makeTempDir() + "/log.lcm";
  LogFileWriter writer(path, 0);
  const auto bytes = encodeMessage(gyroSample(0));
  writer.write("GYRO", bytes.data(), static_cast<std::int64_t>(bytes.size()), 0);
  writer.flush();
  EXPECT_EQ(static_cast<std::int64_t>(std::filesystem::file_size(path)), writer.bytesWritten());
}

}  // namespace
}  // namespace attsim::logger
