// attsim-test-listener: subscribes to gyro_t through LcmNode (InOrder, owed from seq 0), rejects
// content-invalid ones (NaN), heartbeats, and on SIGTERM/SIGINT prints its counters as one JSON
// line on stdout and exits 0. With --expect N it asks for the rest (requestMissing) when fewer
// than N have arrived and the channel has been quiet, as a lockstep consumer does for what it is
// owed. Test-only program: refuses to run outside a private network namespace.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "attsim/gyro_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "core/cli.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim-test-listener");
  CLI::App app("integration-test listener");
  attsim::NodeOptions options;
  attsim::addNodeOptions(app, options);
  double heartbeat_period_s = 1.0;
  std::int64_t expect = -1;
  double quiet_s = 0.05;
  app.add_option("--heartbeat-period", heartbeat_period_s, "seconds between heartbeats");
  app.add_option("--expect", expect, "messages owed in total (-1: unknown)");
  app.add_option("--quiet", quiet_s, "seconds of silence before asking for the rest");
  CLI11_PARSE(app, argc, argv);
  attsim::setupLogging("attsim-test-listener", options.log_level);

  attsim::NodeConfig config = attsim::nodeConfigFrom(options, "attsim-test-listener");
  config.heartbeat_period_s = heartbeat_period_s;
  attsim::LcmNode node(config);

  std::int64_t accepted = 0;
  std::int64_t previous_seq = -1;
  std::int64_t out_of_order = 0;
  double last_rx_s = attsim::monotonicNow();
  attsim::SubscribeOptions subscribe_options;
  subscribe_options.delivery = attsim::Delivery::InOrder;
  subscribe_options.owed_from_seq0 = true;
  node.subscribe<attsim::gyro_t>(
      "GYRO",
      [&](const attsim::gyro_t& gyro, const attsim::RxInfo& info) {
        last_rx_s = attsim::monotonicNow();
        if (info.seq != previous_seq + 1) ++out_of_order;
        previous_seq = info.seq;
        for (double w : gyro.omega_b) {
          if (!std::isfinite(w)) {
            node.countRejected(info.channel, "omega_b is not finite");
            return;
          }
        }
        ++accepted;
        node.setSimUtime(gyro.header.sim_utime);
      },
      subscribe_options);
  if (expect >= 0) {
    node.addTimer(quiet_s, [&] {
      const std::int64_t delivered = node.counters().msgs_in;
      if (delivered > 0 && delivered < expect && attsim::monotonicNow() - last_rx_s > quiet_s) {
        node.requestMissing("GYRO");
      }
    });
  }
  node.setState(attsim::heartbeat_t::STATE_RUNNING, "listening");
  node.spin();

  const attsim::NodeCounters& c = node.counters();
  nlohmann::json out = {{"accepted", accepted},
                        {"msgs_in", c.msgs_in},
                        {"rejected", c.rejected},
                        {"decode_errors", c.decode_errors},
                        {"seq_gaps", c.seq_gaps},
                        {"duplicates", c.duplicates},
                        {"resend_requests_sent", c.resend_requests_sent},
                        {"gaps_given_up", c.gaps_given_up},
                        {"msgs_lost", c.msgs_lost},
                        {"out_of_order", out_of_order},
                        {"pid", static_cast<int>(getpid())}};
  std::cout << out.dump() << std::endl;
  return 0;
}
