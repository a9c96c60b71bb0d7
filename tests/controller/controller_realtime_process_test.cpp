// attsim-controller in realtime, the real process over udpm in the test's private network
// namespace (scripts/netns-run); the test is the gyro and the star tracker. When the command of
// a control instant goes out (RealtimePacing, controller_config.hpp):
//  - a STAR_TRACKER sample of instant t_c arriving before the GYRO sample of t_c does not make the
//    controller act on the previous gyro sample: the ACTUATOR_CMD of t_c is published after the
//    GYRO of t_c (before the fix 1 % of commands went out on a 10 ms old gyro sample, the p99
//    of bench/run's GYRO -> ACTUATOR_CMD latency);
//  - a gyro sample that never comes holds the instant for the grace (half a gyro period), no
//    longer: the command goes out without it.
#include <gtest/gtest.h>
#include <signal.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"
#include "core/sim_time.hpp"
#include "tests/support/child_process.hpp"
#include "tests/support/temp_dir.hpp"

namespace attsim {
namespace {

constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";  // TTL 0, private namespace
constexpr double kStartTimeoutS = 10.0;         // [s] first heartbeat (loaded machine)
constexpr double kAnswerTimeoutS = 10.0;        // [s] for the last command (loaded machine)
constexpr SimMicros kGyroPeriodUs = 10'000;     // default sensors.gyro.rate_hz = 100
constexpr SimMicros kControlPeriodUs = 50'000;  // default controller.rate_hz = 20
constexpr SimMicros kStarPeriodUs = 200'000;    // default sensors.star_tracker.rate_hz = 5
constexpr double kGraceS = 0.005;               // half a gyro period (RealtimePacing)
constexpr double kStarFirstLeadS = 0.001;       // [s] STAR_TRACKER of t_c published this early
constexpr SimMicros kWithheldUs = 1'000'000;    // the GYRO of this control instant never comes
constexpr double kWithheldForS = 0.5;           // [s] before the next GYRO is published
constexpr SimMicros kEndUs = 2'000'000;         // [us] 2 s of simulated inputs

gyro_t gyroAt(SimMicros t) {
  gyro_t msg{};
  msg.header.sim_utime = t;
  msg.interval_s = microsToSeconds(kGyroPeriodUs);  // at rest: zero rate and increment
  msg.valid = true;
  return msg;
}

star_tracker_t starAt(SimMicros t) {
  star_tracker_t msg{};
  msg.header.sim_utime = t;
  msg.exposure_sim_utime = t;  // no latency
  msg.q_ib[3] = 1.0;           // inertial attitude
  msg.q_bs[3] = 1.0;
  msg.sigma_cross_rad = 2.4e-5;  // 5 arcsec
  msg.sigma_roll_rad = 1.9e-4;   // 40 arcsec
  msg.valid = true;
  msg.status = star_tracker_t::STATUS_OK;
  return msg;
}

TEST(ControllerRealtime, CommandWaitsForTheGyroSampleOfItsInstantAndNoLongerThanTheGrace) {
  requirePrivateNetworkNamespaceOrExit("controller_realtime_process_tests");
  NodeConfig config;
  config.process_name = "controller-realtime-test";
  config.lcm_url = kUrl;
  config.heartbeat_period_s = 0.0;
  config.install_signal_handlers = false;
  LcmNode node(config);
  std::map<SimMicros, std::vector<std::int64_t>> commands;  // sim_utime -> header.utime of each
  node.subscribe<actuator_command_t>(
      "ACTUATOR_CMD",
      [&](const actuator_command_t& msg, const RxInfo&) {
        commands[msg.header.sim_utime].push_back(msg.header.utime);
      },
      SubscribeOptions{});
  bool heard = false;
  node.subscribe<heartbeat_t>(
      "HEARTBEAT",
      [&](const heartbeat_t& msg, const RxInfo&) {
        heard = heard || msg.process == "attsim-controller";
      },
      SubscribeOptions{});
  const std::filesystem::path dir = attsim_test::freshTempDir("attsim_controller_realtime_");
  const std::filesystem::path log = dir / "controller.log";
  const pid_t controller = attsim_test::startChild(
      {ATTSIM_CONTROLLER_PROGRAM, "--lcm-url", kUrl, "--clock", "realtime", "--log-level", "warn"},
      log, log);
  if (!node.spinUntil([&] { return heard; }, kStartTimeoutS)) {
    ::kill(controller, SIGKILL);
    attsim_test::waitExit(controller, kAnswerTimeoutS);
    FAIL() << "no heartbeat from attsim-controller: " << attsim_test::readFile(log);
  }

  // Wall time (header.utime clock) just before each GYRO / STAR_TRACKER publication.
  std::map<SimMicros, std::int64_t> gyro_sent, star_sent;
  auto serve = [&](double seconds) { node.spinUntil([] { return false; }, seconds); };
  for (SimMicros t = 0; t <= kEndUs; t += kGyroPeriodUs) {
    if (t % kStarPeriodUs == 0) {
      star_sent[t] = wallUtimeNow();
      node.publish("STAR_TRACKER", starAt(t));
      serve(t == kWithheldUs ? kWithheldForS : kStarFirstLeadS);
    }
    if (t != kWithheldUs) {
      gyro_sent[t] = wallUtimeNow();
      node.publish("GYRO", gyroAt(t));
    }
    serve(0.002);
  }
  const SimMicros last = (kEndUs / kControlPeriodUs) * kControlPeriodUs;
  EXPECT_TRUE(node.spinUntil([&] { return commands.count(last) > 0; }, kAnswerTimeoutS))
      << "no ACTUATOR_CMD of t = " << last << " us";
  ::kill(controller, SIGTERM);
  EXPECT_EQ(attsim_test::waitExit(controller, kAnswerTimeoutS), 0) << attsim_test::readFile(log);

  int star_first_instants = 0;
  for (SimMicros t_c = 0; t_c <= last; t_c += kControlPeriodUs) {
    ASSERT_EQ(commands[t_c].size(), 1u) << "t_c = " << t_c << " us: one command per instant";
    const std::int64_t sent = commands[t_c][0];
    if (t_c == kWithheldUs) {
      // Held for the grace after its STAR_TRACKER, then sent without its gyro sample, well
      // before the next one (published kWithheldForS later).
      EXPECT_GE(sent - star_sent[t_c], static_cast<std::int64_t>(kGraceS * 1e6)) << t_c;
      EXPECT_LT(sent, gyro_sent[t_c + kGyroPeriodUs]) << "waited for a later gyro sample";
      continue;
    }
    EXPECT_GE(sent, gyro_sent[t_c]) << "t_c = " << t_c << " us: command before its gyro sample";
    if (star_sent.count(t_c)) ++star_first_instants;
  }
  EXPECT_EQ(star_first_instants, static_cast<int>(kEndUs / kStarPeriodUs));  // 0.2 .. 2 s but 1 s
  std::printf(
      "%zu instants commanded; the command of %lld us went out %.1f ms after its "
      "STAR_TRACKER without a gyro sample\n",
      commands.size(), static_cast<long long>(kWithheldUs),
      1e-3 * static_cast<double>(commands[kWithheldUs][0] - star_sent[kWithheldUs]));
}

}  // namespace
}  // namespace attsim
