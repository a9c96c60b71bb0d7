// StatusTable: the attsim status table from HEARTBEAT messages (no LCM).
#include "tools/view_status.hpp"

#include <gtest/gtest.h>

namespace attsim::tools {
namespace {

constexpr std::int64_t kSecondUs = 1'000'000;

heartbeat_t beat(const std::string& process, int pid, std::int64_t start_utime, std::int8_t state) {
  heartbeat_t hb{};
  hb.process = process;
  hb.pid = pid;
  hb.start_utime = start_utime;
  hb.state = state;
  hb.rate_hz = 99.5;
  hb.configured_rate_hz = 100.0;
  hb.sim_utime = 12'345'678;
  return hb;
}

TEST(StatusTable, ProcessesSharingAPublisherIdAreSeparateRows) {
  StatusTable table;
  heartbeat_t a = beat("attsim-gyro", 10, 1, heartbeat_t::STATE_RUNNING);
  heartbeat_t b = beat("attsim-star-tracker", 11, 1, heartbeat_t::STATE_STALLED);
  a.header.publisher_id = b.header.publisher_id = 1;  // lockstep --instance 1 for both
  table.onHeartbeat(a, 0);
  table.onHeartbeat(b, 0);
  ASSERT_EQ(table.rows().size(), 2u);
  EXPECT_EQ(StatusTable::stateName(table.rows().at("attsim-gyro"), 0), "RUNNING");
  EXPECT_EQ(StatusTable::stateName(table.rows().at("attsim-star-tracker"), 0), "STALLED");
}

TEST(StatusTable, SilentLongerThanThreeSecondsIsStale) {
  StatusTable table;
  table.onHeartbeat(beat("attsim-gyro", 10, 1, heartbeat_t::STATE_RUNNING), 0);
  const auto& row = table.rows().at("attsim-gyro");
  const auto stale_after_us = static_cast<std::int64_t>(kStatusStaleAfterS * kSecondUs);
  EXPECT_EQ(StatusTable::stateName(row, stale_after_us), "RUNNING");
  EXPECT_EQ(StatusTable::stateName(row, stale_after_us + 1), "STALE");
  // A new beat makes it live again.
  table.onHeartbeat(beat("attsim-gyro", 10, 1, heartbeat_t::STATE_RUNNING), 5 * kSecondUs);
  EXPECT_EQ(StatusTable::stateName(table.rows().at("attsim-gyro"), 5 * kSecondUs), "RUNNING");
}

TEST(StatusTable, RestartReplacesTheRowAndLateBeatsOfTheOldPidAreIgnored) {
  StatusTable table;
  table.onHeartbeat(beat("attsim-controller", 10, 100, heartbeat_t::STATE_RUNNING), 0);
  table.onHeartbeat(beat("attsim-controller", 20, 200, heartbeat_t::STATE_STARTING), 1);
  EXPECT_EQ(table.rows().at("attsim-controller").last.pid, 20);
  table.onHeartbeat(beat("attsim-controller", 10, 100, heartbeat_t::STATE_RUNNING), 2);
  EXPECT_EQ(table.rows().at("attsim-controller").last.pid, 20);
  EXPECT_EQ(table.rows().size(), 1u);
}

TEST(StatusTable, RenderShowsEveryColumnOfTheHeartbeat) {
  StatusTable table;
  heartbeat_t hb = beat("attsim-dynamics", 4242, 1, heartbeat_t::STATE_RUNNING);
  hb.jitter_p99_us = 12.5;
  hb.jitter_max_us = 80.0;
  hb.msgs_in = 7;
  hb.msgs_out = 900;
  hb.decode_errors = 3;
  hb.seq_gaps = 2;
  hb.note = "lockstep";
  table.onHeartbeat(hb, 0);
  const std::string text = table.render(kSecondUs / 2);
  for (const char* column : {"PROCESS", "PID", "STATE", "RATE_HZ", "CFG_HZ", "JIT99_US",
                             "JITMAX_US", "MSGS_IN", "MSGS_OUT", "DECERR", "GAPS", "SIM_S"}) {
    EXPECT_NE(text.find(column), std::string::npos) << column;
  }
  for (const char* value : {"attsim-dynamics", "4242", "RUNNING", "99.50", "100.00", "12.5", "80.0",
                            " 900 ", "12.346", "lockstep"}) {
    EXPECT_NE(text.find(value), std::string::npos) << value << " in\n" << text;
  }
}

}  // namespace
}  // namespace attsim::tools
