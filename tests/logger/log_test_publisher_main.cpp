// attsim_log_test_publisher: a lockstep-like stream for the logger tests. Publishes --count
// gyro_t messages on --channel at --rate msgs/s of wall time (header.sim_utime advancing
// 10 ms per message, seq from 0) through LcmNode, so it answers RESEND requests from its
// history, then keeps serving resends for --linger seconds.
#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <thread>

#include "attsim/gyro_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"

int main(int argc, char** argv) {
  CLI::App app{"logger test publisher"};
  std::string lcm_url;
  std::string channel = "GYRO";
  int count = 1000;
  double rate = 1000.0;
  double linger_s = 1.0;
  int history = 4096;
  app.add_option("--lcm-url", lcm_url);
  app.add_option("--channel", channel);
  app.add_option("--count", count);
  app.add_option("--rate", rate, "messages per second of wall time");
  app.add_option("--linger", linger_s, "seconds to keep answering resend requests");
  app.add_option("--history", history, "payloads kept for resends");
  CLI11_PARSE(app, argc, argv);
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_log_test_publisher");

  attsim::NodeConfig config;
  config.process_name = "attsim-log-test-publisher";
  config.lcm_url = lcm_url;
  config.history_depth = static_cast<std::size_t>(history);
  attsim::LcmNode node(config);
  const double start_s = attsim::monotonicNow();
  for (int k = 0; k < count && !node.stopRequested(); ++k) {
    // Absolute deadlines: message k is due at start + k / rate.
    const double due_s = start_s + static_cast<double>(k) / rate;
    while (attsim::monotonicNow() < due_s) node.spinOnce(due_s - attsim::monotonicNow());
    attsim::gyro_t msg{};
    msg.header.sim_utime = 10000LL * k;
    msg.omega_b[0] = 1e-3 * k;
    msg.omega_b[1] = -2e-3 * k;
    msg.omega_b[2] = 0.5;
    msg.interval_s = 0.01;
    msg.valid = 1;
    node.publish(channel, msg);
    node.spinOnce(0.0);
  }
  node.spinUntil([] { return false; }, linger_s);
  std::cout << "published " << count << " served_requests "
            << node.counters().resend_requests_served << " resent " << node.counters().resent_msgs
            << std::endl;
  return 0;
}
