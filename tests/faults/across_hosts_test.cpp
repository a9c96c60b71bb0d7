// Issue 10 item 5: two "hosts" = two network namespaces joined by a veth pair, each with its own
// loopback; LCM multicast with ttl=1 routed over the veth only. Host A runs the dynamics and the
// sensors, host B the controller and the logger (processes started directly, as on two
// machines). Lockstep: truth byte-identical to the same processes on one host. Realtime: the
// link goes down for 2 s mid-run; the controller coasts and recovers, and the product reports
// the outage: `attsim log info` (and so `attsim run`'s summary.json and end-of-run lines, which
// use the same log library) names each input channel with no message for ~2 s and when.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <set>

#include "core/network_namespace.hpp"
#include "fault_harness.hpp"

namespace attsim::faults {
namespace {

constexpr double kPi = 3.14159265358979323846;
const char* kUrl = "udpm://239.255.76.67:7667?ttl=1";

const char* kLockstepScenario = R"(run: {duration: 30.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
    - {at: 5, verb: slew, q_ib: [0, 0, 0.25881904510252074, 0.96592582628906831]}
)";
const char* kRealtimeScenario = R"(run: {duration: 16.0}
spacecraft: {initial: {omega_b: [0, 0, 0]}}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
)";
constexpr double kOutageS = 2.0;   // [s] link down (issue 10)
constexpr double kOutageAtS = 6.0;  // [s] sim time the link goes down
// [deg] the hold must be regained: final pointing error below this (star tracker σ ≈ 5″ cross).
constexpr double kRecoveredDeg = 0.01;

int sh(const std::string& command) { return std::system(command.c_str()); }

// A suffix for names this run creates in shared places: 8 hex digits from the system's entropy.
std::string uniqueTag() {
  std::random_device entropy;
  char tag[16];
  std::snprintf(tag, sizeof tag, "%08x", static_cast<unsigned>(entropy()));
  return tag;
}

// Two namespaces hostA/hostB with a veth pair 10.77.0.1 <-> 10.77.0.2 and the multicast route.
// Their names are unique to the run: `ip netns` keeps them in /run/netns, which every test shares
// (scripts/netns-run gives each its own network, PID and mount namespace, not its own /run), so
// with fixed names two cases running at once collided ("Cannot create namespace file
// /run/netns/attsimA: File exists", seen in a chroot suite) and the one's destructor deleted the
// other's namespaces. (vethA/vethB are made in the test's own network namespace: no collision.)
class TwoHosts {
 public:
  TwoHosts() : a_("attsimA-" + uniqueTag()), b_("attsimB-" + uniqueTag()) {
    const std::string& a = a_;
    const std::string& b = b_;
    ok_ = sh("ip netns add " + a + " && ip netns add " + b + " && " +
             "ip link add vethA type veth peer name vethB && " +
             "ip link set vethA netns " + a + " && ip link set vethB netns " + b + " && " +
             "ip -n " + a + " addr add 10.77.0.1/24 dev vethA && " +
             "ip -n " + b + " addr add 10.77.0.2/24 dev vethB && " +
             "ip -n " + a + " link set lo up && ip -n " + b + " link set lo up && " +
             "ip -n " + a + " link set vethA up multicast on && " +
             "ip -n " + b + " link set vethB up multicast on && " +
             "ip -n " + a + " route add 224.0.0.0/4 dev vethA && " +
             "ip -n " + b + " route add 224.0.0.0/4 dev vethB") == 0;
  }
  ~TwoHosts() {
    [[maybe_unused]] int r =
        sh("ip netns del " + a_ + " 2>/dev/null; ip netns del " + b_ + " 2>/dev/null");
  }
  bool ok() const { return ok_; }
  const std::string& a() const { return a_; }  // host A's namespace name
  const std::string& b() const { return b_; }  // host B's

 private:
  std::string a_, b_;
  bool ok_ = false;
};

// A child process in a namespace (empty: this one), output to log_path.
pid_t spawnIn(const std::string& netns, const std::vector<std::string>& args,
              const fs::path& log_path) {
  std::vector<std::string> all;
  if (!netns.empty()) all = {"/usr/sbin/ip", "netns", "exec", netns};
  all.insert(all.end(), args.begin(), args.end());
  return attsim_test::startChild(all, log_path, log_path);
}

class AcrossHosts : public WorkDirTest {
 protected:
  AcrossHosts() : WorkDirTest("attsim_hosts_") {}

  // Starts logger, controller, sensors, then the dynamics (the owner of time) last; waits for the
  // dynamics to end, gives the logger a moment, stops the rest. host_a / host_b: namespaces ("" =
  // this namespace, the single-host reference). during(): called while the dynamics runs.
  fs::path runProcesses(const std::string& name, const char* scenario_text,
                        const std::string& clock, const std::string& host_a,
                        const std::string& host_b, const std::string& url,
                        const std::function<void()>& during = {}) {
    const fs::path dir = work_ / name;
    fs::create_directories(dir);
    std::ofstream(dir / "scenario.yaml") << scenario_text;
    auto args = [&](const std::string& program) {
      return std::vector<std::string>{std::string(ATTSIM_BIN_DIR) + "/" + program,
                                      "--scenario",
                                      (dir / "scenario.yaml").string(),
                                      "--clock",
                                      clock,
                                      "--run-dir",
                                      dir.string(),
                                      "--lcm-url",
                                      url};
    };
    std::vector<pid_t> others;
    others.push_back(spawnIn(host_b, args("logger/attsim-logger"), dir / "logger.log"));
    others.push_back(spawnIn(host_b, args("controller/attsim-controller"), dir / "controller.log"));
    others.push_back(spawnIn(host_a, args("sensors/attsim-gyro"), dir / "gyro.log"));
    others.push_back(spawnIn(host_a, args("sensors/attsim-star-tracker"), dir / "star_tracker.log"));
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // everyone subscribed
    const pid_t dynamics = spawnIn(host_a, args("dynamics/attsim-dynamics"), dir / "dynamics.log");
    if (during) during();
    EXPECT_EQ(waitExit(dynamics, 50.0), 0) << readFile(dir / "dynamics.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // logger catches up
    for (pid_t pid : others) ::kill(pid, SIGTERM);
    for (pid_t pid : others) EXPECT_EQ(waitExit(pid, 10.0), 0);
    return dir;
  }
};

TEST_F(AcrossHosts, LockstepRunOnTwoHostsGivesTheSingleHostTruth) {
  const fs::path single = runProcesses("single", kLockstepScenario, "lockstep", "", "",
                                       "udpm://239.255.76.67:7667?ttl=0");
  TwoHosts hosts;
  ASSERT_TRUE(hosts.ok());
  const fs::path split = runProcesses("split", kLockstepScenario, "lockstep", hosts.a(), hosts.b(), kUrl);
  std::map<std::int64_t, std::vector<std::uint8_t>> reference;
  for (const auto& r : readTruth(single / "log.lcm")) reference[r.sim_utime] = r.payload;
  ASSERT_EQ(reference.size(), 3001U);
  std::set<std::int64_t> seen;
  std::size_t differing = 0;
  for (const auto& r : readTruth(split / "log.lcm")) {
    seen.insert(r.sim_utime);
    const auto it = reference.find(r.sim_utime);
    if (it == reference.end() || it->second != r.payload) ++differing;
  }
  EXPECT_EQ(differing, 0U);
  EXPECT_EQ(seen.size(), reference.size());
}

TEST_F(AcrossHosts, RealtimeLinkDownForTwoSecondsControllerCoastsAndRecovers) {
  TwoHosts hosts;
  ASSERT_TRUE(hosts.ok());
  const fs::path dir = runProcesses(
      "split", kRealtimeScenario, "realtime", hosts.a(), hosts.b(), kUrl, [&] {
        std::this_thread::sleep_for(std::chrono::duration<double>(kOutageAtS));
        EXPECT_EQ(sh("ip -n " + hosts.a() + " link set vethA down"), 0);
        std::this_thread::sleep_for(std::chrono::duration<double>(kOutageS));
        EXPECT_EQ(sh("ip -n " + hosts.a() + " link set vethA up && ip -n " + hosts.a() +
                     " route replace 224.0.0.0/4 dev vethA"),
                  0);
      });
  // The outage as host B saw it: the longest hole in the logged truth.
  const auto truth = readTruth(dir / "log.lcm");
  ASSERT_GT(truth.size(), 500U);
  std::vector<std::int64_t> times;
  for (const auto& r : truth) times.push_back(r.sim_utime);
  std::sort(times.begin(), times.end());
  std::int64_t longest_gap = 0, gap_end = 0;
  for (std::size_t i = 1; i < times.size(); ++i) {
    if (times[i] - times[i - 1] > longest_gap) {
      longest_gap = times[i] - times[i - 1];
      gap_end = times[i];
    }
  }
  std::printf("[ measured ] outage seen by host B: %.3f s of truth missing, ending at sim %.3f s\n",
              longest_gap * 1e-6, gap_end * 1e-6);
  EXPECT_GT(longest_gap * 1e-6, 0.8 * kOutageS);
  EXPECT_LT(longest_gap * 1e-6, 2.0 * kOutageS);
  // The product reports it: `attsim log info --json` lists an outage of every host-A channel
  // (truth and both sensors) matching the hole found above; none of host B's own channels.
  const fs::path info = work_ / "info.json";
  ASSERT_EQ(sh(std::string(ATTSIM_BIN_DIR) + "/tools/attsim log info --json " +
               (dir / "log.lcm").string() + " > " + info.string()),
            0);
  const nlohmann::json j = nlohmann::json::parse(readFile(info), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << readFile(info);
  std::map<std::string, nlohmann::json> outages;
  for (const auto& c : j["channels"]) {
    for (const auto& o : c["outages"]) {
      std::printf("[ measured ] attsim log info: %s\n", o.value("text", "").c_str());
      outages[c.value("channel", "")] = o;
    }
  }
  for (const char* channel : {"ATT_TRUTH", "GYRO", "STAR_TRACKER"}) {
    ASSERT_EQ(outages.count(channel), 1U) << channel << " outage not reported: " << j.dump(1);
    const nlohmann::json& o = outages[channel];
    EXPECT_GT(o.value("duration_s", 0.0), 0.8 * kOutageS) << channel;
    EXPECT_LT(o.value("duration_s", 0.0), 2.0 * kOutageS) << channel;
  }
  // The truth outage is exactly the hole found in the log above.
  EXPECT_EQ(outages["ATT_TRUTH"].value("to_sim_utime", std::int64_t{-1}), gap_end);
  EXPECT_EQ(outages["ATT_TRUTH"].value("from_sim_utime", std::int64_t{-1}), gap_end - longest_gap);
  for (const char* channel : {"ACTUATOR_CMD", "ATT_ESTIMATE", "ATT_REFERENCE"}) {
    EXPECT_EQ(outages.count(channel), 0U) << channel << " is host B's own: " << j.dump(1);
  }
  // The controller said it coasted (stale inputs), and the hold was regained by the end.
  const std::string controller_log = readFile(dir / "controller.log");
  EXPECT_TRUE(controller_log.find("stale") != std::string::npos) << controller_log;
  const attitude_truth_t& last = truth.back().msg;
  const double error_deg = 2.0 * std::acos(std::min(1.0, std::fabs(last.q_ib[3]))) * 180.0 / kPi;
  std::printf("[ measured ] final pointing error %.4f deg (last logged truth at %.2f s)\n",
              error_deg, last.header.sim_utime * 1e-6);
  EXPECT_LT(error_deg, kRecoveredDeg);
  EXPECT_GT(last.header.sim_utime, static_cast<std::int64_t>((kOutageAtS + kOutageS + 4.0) * 1e6));
}

}  // namespace
}  // namespace attsim::faults

int main(int argc, char** argv) {
  attsim::requirePrivateNetworkNamespaceOrExit("attsim_fault_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
