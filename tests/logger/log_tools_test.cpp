#include "logger/log_tools.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/scenario_t.hpp"
#include "core/random.hpp"
#include "log_test_util.hpp"
#include "logger/log_file.hpp"

namespace attsim::logger {
namespace {

using testing::encodeMessage;
using testing::makeTempDir;

// RFC 4180 reader for the test: a file of records of fields.
std::vector<std::vector<std::string>> readCsv(const std::string& path) {
  std::ifstream file(path);
  std::stringstream buffer;
  buffer << file.rdbuf();
  const std::string text = buffer.str();
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      rows.back().push_back(field);
      field.clear();
    } else if (c == '\n') {
      rows.back().push_back(field);
      field.clear();
      rows.emplace_back();
    } else {
      field += c;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

std::uint64_t bitsOf(double x) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  return bits;
}

template <class T>
void writeEvent(LogFileWriter& writer, const std::string& channel, const T& msg,
                std::int64_t timestamp) {
  const auto bytes = encodeMessage(msg);
  writer.write(channel, bytes.data(), static_cast<std::int64_t>(bytes.size()), timestamp);
}

TEST(LogTools, CsvExportRoundTripsEveryDoubleBitForBit) {
  const std::string dir = makeTempDir();
  const std::string log_path = dir + "/log.lcm";
  Random random(42, "csv-round-trip");
  // Hard cases for printing: extremes, subnormals, signed zero, values needing all 17 digits.
  const std::vector<double> special = {0.1,
                                       -0.0,
                                       std::numeric_limits<double>::min(),
                                       std::numeric_limits<double>::denorm_min(),
                                       std::numeric_limits<double>::max(),
                                       -std::numeric_limits<double>::max(),
                                       1.0 / 3.0,
                                       M_PI,
                                       0.30000000000000004};
  constexpr int kMessages = 200;
  std::vector<attitude_truth_t> sent;
  {
    LogFileWriter writer(log_path, 0);
    for (int k = 0; k < kMessages; ++k) {
      attitude_truth_t msg{};
      msg.header.seq = k;
      msg.header.sim_utime = 10000LL * k;
      msg.header.publisher_id = 1;
      double* fields[] = {msg.q_ib, msg.omega_b, msg.alpha_b, msg.theta_b};
      int index = 0;
      for (double* array : fields) {
        for (int i = 0; i < 3; ++i, ++index) {
          array[i] = index + k < static_cast<int>(special.size()) * 2 && (index + k) % 2 == 0
                         ? special[static_cast<std::size_t>((index + k) / 2)]
                         : random.normal() * std::pow(10.0, random.uniform() * 40.0 - 20.0);
        }
      }
      msg.num_wheels = static_cast<std::int8_t>(k % 2 == 0 ? 3 : 4);  // the column set grows
      for (int w = 0; w < msg.num_wheels; ++w) {
        msg.wheel_speed.push_back(random.normal() * 100.0);
        msg.wheel_torque.push_back(random.normal() * 1e-3);
      }
      msg.kinetic_energy = random.uniform();
      sent.push_back(msg);
      writeEvent(writer, "ATT_TRUTH", msg, 5000 + k);
    }
    scenario_t scenario{};
    scenario.scenario_yaml = "run: {duration: 1.0, note: \"a, \"\"quoted\"\"\nline\"}";
    scenario.attsim_version = "0.1.0";
    writeEvent(writer, "ATTSIM_SCENARIO", scenario, 1);
  }
  const ExportResult result = exportCsv(log_path, dir + "/csv", ExportOptions{});
  EXPECT_EQ(result.rows, kMessages + 1);
  const auto rows = readCsv(dir + "/csv/ATT_TRUTH.csv");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kMessages + 1));
  const auto& header = rows[0];
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    ADD_FAILURE() << "no column " << name;
    return std::size_t{0};
  };
  EXPECT_EQ(header[0], "log_utime");
  EXPECT_EQ(header[1], "header.utime");
  const std::size_t wheel3 = column("wheel_speed[3]");
  for (int k = 0; k < kMessages; ++k) {
    const auto& row = rows[static_cast<std::size_t>(k + 1)];
    const auto& msg = sent[static_cast<std::size_t>(k)];
    EXPECT_EQ(std::stoll(row[column("header.sim_utime")]), msg.header.sim_utime);
    for (int i = 0; i < 3; ++i) {
      const std::string suffix = "[" + std::to_string(i) + "]";
      EXPECT_EQ(bitsOf(std::strtod(row[column("q_ib" + suffix)].c_str(), nullptr)),
                bitsOf(msg.q_ib[i]));
      EXPECT_EQ(bitsOf(std::strtod(row[column("omega_b" + suffix)].c_str(), nullptr)),
                bitsOf(msg.omega_b[i]));
      EXPECT_EQ(bitsOf(std::strtod(row[column("theta_b" + suffix)].c_str(), nullptr)),
                bitsOf(msg.theta_b[i]));
    }
    for (int w = 0; w < msg.num_wheels; ++w) {
      EXPECT_EQ(bitsOf(std::strtod(row[column("wheel_speed[" + std::to_string(w) + "]")].c_str(),
                                   nullptr)),
                bitsOf(msg.wheel_speed[static_cast<std::size_t>(w)]));
    }
    if (msg.num_wheels == 3) {
      EXPECT_EQ(row[wheel3], "");  // absent wheel: empty cell
    }
  }
  const auto scenario_rows = readCsv(dir + "/csv/ATTSIM_SCENARIO.csv");
  ASSERT_EQ(scenario_rows.size(), 2u);
  bool found = false;
  for (std::size_t i = 0; i < scenario_rows[0].size(); ++i) {
    if (scenario_rows[0][i] == "scenario_yaml") {
      EXPECT_EQ(scenario_rows[1][i], "run: {duration: 1.0, note: \"a, \"\"quoted\"\"\nline\"}");
      found = true;
    }
  }
  EXPECT_TRUE(found);
}

TEST(LogTools, ExportSelectsChannelsAndSimTimeWindow) {
  const std::string dir = makeTempDir();
  const std::string log_path = dir + "/log.lcm";
  {
    LogFileWriter writer(log_path, 0);
    for (int k = 0; k < 100; ++k) {
      gyro_t gyro{};
      gyro.header.seq = k;
      gyro.header.sim_utime = 10000LL * k;  // 0 .. 0.99 s
      writeEvent(writer, "GYRO", gyro, k);
      attitude_truth_t truth{};
      truth.header.seq = k;
      truth.header.sim_utime = 10000LL * k;
      writeEvent(writer, "ATT_TRUTH", truth, k);
    }
    const std::vector<std::uint8_t> foreign(32, 0x5A);
    writer.write("OTHER", foreign.data(), 32, 100);
  }
  ExportOptions options;
  options.channel_regex = "GY.*";
  options.from_sim_s = 0.25;
  options.to_sim_s = 0.5;
  const ExportResult result = exportCsv(log_path, dir + "/csv", options);
  ASSERT_EQ(result.files.size(), 1u);
  EXPECT_EQ(result.rows, 26);  // 0.25, 0.26, ..., 0.50 inclusive
  EXPECT_FALSE(std::filesystem::exists(dir + "/csv/ATT_TRUTH.csv"));
  const ExportResult all = exportCsv(log_path, dir + "/all", ExportOptions{});
  EXPECT_EQ(all.rows, 200);
  EXPECT_EQ(all.skipped_unknown, 1);
}

TEST(LogTools, SummaryCountsRatesSimSpanAndGapsPerChannel) {
  const std::string dir = makeTempDir();
  const std::string log_path = dir + "/log.lcm";
  constexpr std::int64_t kGyroPeriodUs = 10000;  // 100 Hz
  constexpr int kGyroMessages = 500;
  {
    LogFileWriter writer(log_path, 2000);  // split: the summary reads every part
    scenario_t scenario{};
    scenario.attsim_version = "9.9.9";
    writeEvent(writer, "ATTSIM_SCENARIO", scenario, 1'000'000);
    for (int k = 0; k < kGyroMessages; ++k) {
      if (k == 100 || k == 101 || k == 300) continue;  // 3 lost
      if (k == 200) continue;                          // logged last (a late resend)
      gyro_t gyro{};
      gyro.header.seq = k;
      gyro.header.publisher_id = 1;
      gyro.header.sim_utime = kGyroPeriodUs * k;
      // logged in real time at half speed: log rate 50 Hz, sim rate 100 Hz
      writeEvent(writer, "GYRO", gyro, 1'000'000 + 2 * kGyroPeriodUs * k);
    }
    gyro_t late{};
    late.header.seq = 200;
    late.header.publisher_id = 1;
    late.header.sim_utime = kGyroPeriodUs * 200;
    writeEvent(writer, "GYRO", late, 1'000'000 + 2 * kGyroPeriodUs * kGyroMessages);
  }
  const LogSummary summary = summarizeLog(log_path);
  EXPECT_GT(summary.parts.size(), 1u);
  EXPECT_EQ(summary.first_channel, "ATTSIM_SCENARIO");
  EXPECT_EQ(summary.attsim_version, "9.9.9");
  EXPECT_EQ(summary.events, kGyroMessages - 3 + 1);
  EXPECT_EQ(summary.seq_gaps, 3);
  ASSERT_EQ(summary.channels.size(), 2u);
  const ChannelSummary& gyro = summary.channels[1];
  EXPECT_EQ(gyro.channel, "GYRO");
  EXPECT_EQ(gyro.type_name, "attsim.gyro_t");
  EXPECT_EQ(gyro.count, kGyroMessages - 3);
  EXPECT_EQ(gyro.seq_gaps, 3);
  EXPECT_EQ(gyro.first_sim_utime, 0);
  EXPECT_EQ(gyro.last_sim_utime, kGyroPeriodUs * (kGyroMessages - 1));
  // (count - 1) / span: 496 intervals over 4.99 s of sim time, 10 s of log time (late copy).
  constexpr double kRateTolerance = 1e-9;  // exact arithmetic on these integers
  EXPECT_NEAR(gyro.sim_rate_hz, 496.0 / 4.99, kRateTolerance);
  EXPECT_NEAR(gyro.rate_hz, 496.0 / 10.0, kRateTolerance);
  EXPECT_NE(formatLogSummary(summary).find("attsim.gyro_t"), std::string::npos);
  EXPECT_NE(logSummaryJson(summary).find("\"seq_gaps\": 3"), std::string::npos);
}

TEST(LogTools, LockstepHeartbeatsSharingAPublisherIdAreNotMistakenForDuplicates) {
  // In lockstep every process publishes with publisher_id = --instance (1): heartbeats of
  // different processes carry the same (channel, publisher_id, seq).
  const std::string log_path = makeTempDir() + "/log.lcm";
  {
    LogFileWriter writer(log_path, 0);
    for (int k = 0; k < 10; ++k) {
      for (const char* process : {"attsim-gyro", "attsim-dynamics"}) {
        heartbeat_t heartbeat{};
        heartbeat.header.seq = k;
        heartbeat.header.publisher_id = 1;
        heartbeat.process = process;
        writeEvent(writer, "HEARTBEAT", heartbeat, k);
      }
    }
  }
  const LogSummary summary = summarizeLog(log_path);
  ASSERT_EQ(summary.channels.size(), 1u);
  EXPECT_EQ(summary.channels[0].count, 20);
  EXPECT_EQ(summary.channels[0].duplicates, 0);
  EXPECT_EQ(summary.channels[0].seq_gaps, 0);
}

}  // namespace
}  // namespace attsim::logger
