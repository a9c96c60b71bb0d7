// attsim spy (lcm-spy with the project's types) and attsim status (the HEARTBEAT table).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "attsim/heartbeat_t.hpp"
#include "core/channels.hpp"
#include "core/scenario.hpp"
#include "tools/commands.hpp"
#include "tools/run_isolation.hpp"
#include "tools/supervisor.hpp"
#include "tools/view_status.hpp"

namespace attsim::tools {
namespace {

namespace fs = std::filesystem;

#ifndef ATTSIM_TYPES_JAR_PATH
#define ATTSIM_TYPES_JAR_PATH ""
#endif
#ifndef ATTSIM_LCM_JAR_PATH
#define ATTSIM_LCM_JAR_PATH "/usr/share/java/lcm.jar"
#endif
#ifndef ATTSIM_JCHART2D_JAR_PATH
#define ATTSIM_JCHART2D_JAR_PATH "/usr/share/java/jchart2d.jar"
#endif

// [s] how long `attsim status --once` listens: heartbeats are 1 Hz, so 2.5 s sees every live
// process at least twice even when one beat is lost.
constexpr double kStatusOnceListenS = 2.5;
// [s] refresh period of the live table (the heartbeat period).
constexpr double kStatusRefreshS = 1.0;

std::atomic<bool> g_stop{false};
void onStopSignal(int) {
  g_stop = true;
}

std::int64_t monotonicMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct ViewOptions {
  std::string lcm_url;
  std::string prefix;
  std::string run_dir;  // a run directory of `attsim run`: its URL, prefix and (isolated) netns
  std::string types_jar;
  bool once = false;
};

bool applyRunDir(ViewOptions& o, std::string* error) {
  return attachToRunDir(o.run_dir, &o.lcm_url, &o.prefix, error);
}

// The types jar: --types-jar, $ATTSIM_TYPES_JAR, next to the build tree of this binary
// (build/tools/attsim -> build/attsim_types.jar), then the path compiled in at configure time.
std::string findTypesJar(const std::string& explicit_jar) {
  std::vector<std::string> candidates;
  if (!explicit_jar.empty()) return explicit_jar;
  if (const char* env = std::getenv("ATTSIM_TYPES_JAR"); env != nullptr && *env != '\0') {
    candidates.emplace_back(env);
  }
  const std::string self = selfDirectory();
  if (!self.empty()) {
    candidates.push_back((fs::path(self) / "attsim_types.jar").string());
    candidates.push_back((fs::path(self).parent_path() / "attsim_types.jar").string());
  }
  candidates.emplace_back(ATTSIM_TYPES_JAR_PATH);
  for (const std::string& c : candidates) {
    std::error_code ec;
    if (!c.empty() && fs::is_regular_file(c, ec)) return c;
  }
  return "";
}

int runSpy(ViewOptions o) {
  std::string error;
  if (!applyRunDir(o, &error)) {
    std::cerr << "attsim spy: " << error << std::endl;
    return 1;
  }
  const std::string jar = findTypesJar(o.types_jar);
  if (jar.empty() || !fs::is_regular_file(jar)) {
    std::cerr << "attsim spy: no attsim_types.jar found (build target attsim_types_jar, or pass "
                 "--types-jar / set ATTSIM_TYPES_JAR)"
              << std::endl;
    return 1;
  }
  for (const char* needed : {ATTSIM_LCM_JAR_PATH, ATTSIM_JCHART2D_JAR_PATH}) {
    if (!fs::is_regular_file(needed)) {
      std::cerr << "attsim spy: " << needed
                << " is missing (Debian packages liblcm-java, libjchart2d-java)" << std::endl;
      return 1;
    }
  }
  // Debian's /usr/bin/lcm-spy passes -Xincgc, which Java 17 refuses, and leaves jchart2d off the
  // class path (REFERENCES.md); lcm-spy's type database scans $CLASSPATH's jars for the types.
  ::setenv("CLASSPATH", jar.c_str(), 1);
  const std::string class_path =
      std::string(ATTSIM_LCM_JAR_PATH) + ":" + std::string(ATTSIM_JCHART2D_JAR_PATH);
  std::vector<std::string> args = {
      "java", "-Djava.net.preferIPv4Stack=true", "-Xmx128m", "-cp", class_path, "lcm.spy.Spy"};
  // lcm.spy.Spy's main (LCM 1.3.1) takes `-l URL`, `--lcm-url URL` or `--lcm-url=URL`.
  if (!o.lcm_url.empty()) {
    args.emplace_back("-l");
    args.push_back(o.lcm_url);
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::cerr << "attsim spy: CLASSPATH=" << jar << " java ... lcm.spy.Spy"
            << (o.lcm_url.empty() ? "" : " -l " + o.lcm_url) << std::endl;
  ::execvp("java", argv.data());
  std::cerr << "attsim spy: cannot run java: " << std::strerror(errno) << std::endl;
  return 1;
}

class HeartbeatListener {
 public:
  explicit HeartbeatListener(StatusTable* table) : table_(table) {}
  void handle(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    heartbeat_t hb;
    if (hb.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    table_->onHeartbeat(hb, monotonicMicros());
  }

 private:
  StatusTable* table_;
};

int runStatus(ViewOptions o) {
  std::string error;
  if (!applyRunDir(o, &error)) {
    std::cerr << "attsim status: " << error << std::endl;
    return 1;
  }
  lcm::LCM lcm(o.lcm_url);
  if (!lcm.good()) {
    std::cerr << "attsim status: cannot open LCM" << (o.lcm_url.empty() ? "" : " at " + o.lcm_url)
              << std::endl;
    return 1;
  }
  StatusTable table;
  HeartbeatListener listener(&table);
  // Raw subscription, one decode per datagram: HEARTBEAT streams of different processes can share
  // a publisher id in lockstep, so LcmNode's per-(channel, id) sequencing would see false gaps.
  lcm.subscribe(o.prefix + channels::kHeartbeat, &HeartbeatListener::handle, &listener);

  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  const std::int64_t start_us = monotonicMicros();
  auto spinFor = [&](double seconds) {
    const std::int64_t until = monotonicMicros() + static_cast<std::int64_t>(seconds * 1e6);
    while (!g_stop) {
      const std::int64_t left_us = until - monotonicMicros();
      if (left_us <= 0) break;
      lcm.handleTimeout(static_cast<int>(std::min<std::int64_t>(left_us / 1000 + 1, 100)));
    }
  };
  if (o.once) {
    spinFor(kStatusOnceListenS);
    if (table.rows().empty()) {
      std::cout << "attsim status: no process seen on " << o.prefix << "HEARTBEAT in "
                << kStatusOnceListenS << " s" << std::endl;
      return 1;
    }
    std::cout << table.render(monotonicMicros()) << std::flush;
    return 0;
  }
  while (!g_stop) {
    spinFor(kStatusRefreshS);
    const std::int64_t now = monotonicMicros();
    // Home + clear screen, then the table: refreshes in place like top.
    std::cout << "\033[H\033[2J"
              << "attsim status  (" << o.prefix << "HEARTBEAT, "
              << static_cast<int>(1e-6 * static_cast<double>(now - start_us))
              << " s; Ctrl-C quits)\n"
              << table.render(now) << std::flush;
  }
  return 0;
}

}  // namespace

void addViewCommands(CLI::App& app, int* exit_code) {
  auto spy_options = std::make_shared<ViewOptions>();
  CLI::App* spy = app.add_subcommand(
      "spy", "lcm-spy with the attsim message types (decoded channels, rates, field charts)");
  spy->add_option("--lcm-url", spy_options->lcm_url, "LCM URL (default: LCM's default)");
  spy->add_option("--isolated", spy_options->run_dir,
                  "run directory of a running `attsim run` (its URL; joins an isolated run's "
                  "network namespace)");
  spy->add_option("--types-jar", spy_options->types_jar, "attsim_types.jar to use");
  spy->callback([spy_options, exit_code] { *exit_code = runSpy(*spy_options); });

  auto status_options = std::make_shared<ViewOptions>();
  CLI::App* status = app.add_subcommand(
      "status", "live table of every process from HEARTBEAT (refreshes every second)");
  status->add_flag("--once", status_options->once,
                   "listen 2.5 s, print one table and exit (1 if no process was seen)");
  status->add_option("--lcm-url", status_options->lcm_url, "LCM URL (default: LCM's default)");
  status->add_option("--prefix", status_options->prefix, "channel prefix of the simulation");
  status->add_option("--run-dir", status_options->run_dir,
                     "run directory of a running `attsim run` (its URL, prefix and, when "
                     "isolated, its network namespace)");
  status->callback([status_options, exit_code] { *exit_code = runStatus(*status_options); });
}

}  // namespace attsim::tools
