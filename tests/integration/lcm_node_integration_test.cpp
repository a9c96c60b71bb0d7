// First multi-process test: two real processes (attsim-test-talker, attsim-test-listener) talk
// through LcmNode over udpm inside a private network namespace (registered with
// attsim_add_netns_test; this driver refuses to run anywhere else). The driver itself watches
// HEARTBEAT through its own LcmNode, so the heartbeat contract is checked on the wire.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "attsim/heartbeat_t.hpp"
#include "core/clock.hpp"
#include "core/lcm_node.hpp"
#include "core/network_namespace.hpp"

namespace attsim {
namespace {

// TTL 0: nothing leaves the (private) host even by mistake.
constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";
constexpr double kStartTimeoutS = 10.0;    // [s] a process is up once its first heartbeat is seen
constexpr double kRunTimeoutS = 30.0;      // [s] bound on any one phase on a loaded 2-core machine
constexpr double kHeartbeatPeriodS = 0.2;  // [s] listener's heartbeat: fast, to keep tests short

// A child process with its stdout on a pipe; killed if still running when destroyed.
class ChildProcess {
 public:
  explicit ChildProcess(std::vector<std::string> argv) {
    int out_pipe[2];
    if (pipe(out_pipe) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      dup2(out_pipe[1], STDOUT_FILENO);
      close(out_pipe[0]);
      close(out_pipe[1]);
      std::vector<char*> args;
      for (auto& arg : argv) args.push_back(arg.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    close(out_pipe[1]);
    stdout_fd_ = out_pipe[0];
    fcntl(stdout_fd_, F_SETFL, O_NONBLOCK);
  }
  ~ChildProcess() {
    if (pid_ > 0 && !status_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) close(stdout_fd_);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  void signal(int signo) const { kill(pid_, signo); }

  // Exit status once exited; nullopt while running.
  std::optional<int> poll() {
    if (status_) return status_;
    drainStdout();
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      drainStdout();
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return status_;
  }
  // Waits (serving node meanwhile, so nobody's messages pile up) until the child exits.
  std::optional<int> wait(LcmNode& node, double timeout_s) {
    node.spinUntil([&] { return poll().has_value(); }, timeout_s);
    return poll();
  }
  std::string output() {
    drainStdout();
    return stdout_;
  }

 private:
  void drainStdout() {
    char buffer[4096];
    ssize_t n = 0;
    while ((n = read(stdout_fd_, buffer, sizeof buffer)) > 0) {
      stdout_.append(buffer, static_cast<std::size_t>(n));
    }
  }

  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string stdout_;
  std::optional<int> status_;
};

nlohmann::json lastJsonLine(const std::string& text) {
  const auto end = text.find_last_not_of('\n');
  if (end == std::string::npos) return nlohmann::json();
  const auto begin = text.rfind('\n', end);
  return nlohmann::json::parse(text.substr(begin == std::string::npos ? 0 : begin + 1));
}

// The driver: an LcmNode that records the latest heartbeat of each process (any prefix).
class Observer {
 public:
  Observer() : node_(makeConfig()) {
    node_.subscribe<heartbeat_t>(".*HEARTBEAT", [this](const heartbeat_t& msg, const RxInfo&) {
      latest_[msg.process] = msg;
    });
  }
  LcmNode& node() { return node_; }
  const heartbeat_t* latest(const std::string& process) const {
    auto found = latest_.find(process);
    return found == latest_.end() ? nullptr : &found->second;
  }

 private:
  static NodeConfig makeConfig() {
    NodeConfig config;
    config.process_name = "integration-driver";
    config.lcm_url = kUrl;
    config.heartbeat_period_s = 0.0;
    config.install_signal_handlers = false;
    return config;
  }
  LcmNode node_;
  std::map<std::string, heartbeat_t> latest_;
};

std::vector<std::string> listenerArgs(std::vector<std::string> extra = {}) {
  std::vector<std::string> args{ATTSIM_TEST_LISTENER,
                                "--lcm-url",
                                kUrl,
                                "--heartbeat-period",
                                std::to_string(kHeartbeatPeriodS),
                                "--log-level",
                                "warn"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

std::vector<std::string> talkerArgs(std::vector<std::string> extra) {
  std::vector<std::string> args{ATTSIM_TEST_TALKER, "--lcm-url", kUrl, "--log-level", "warn"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// Starts the listener and waits for its first heartbeat: then it is subscribed.
void awaitRunning(Observer& observer, const std::string& process) {
  ASSERT_TRUE(observer.node().spinUntil(
      [&] {
        const heartbeat_t* hb = observer.latest(process);
        return hb != nullptr && hb->state == heartbeat_t::STATE_RUNNING;
      },
      kStartTimeoutS))
      << process << " sent no RUNNING heartbeat";
}

TEST(LcmNodeIntegration, TwoProcessesExchangeTypedMessagesAndCountMalformedDatagrams) {
  constexpr int kValid = 2000;
  constexpr int kNan = 7;
  constexpr int kRandom = 5;
  constexpr int kTruncated = 4;
  constexpr int kWrongType = 3;
  constexpr int kMalformed = kRandom + kTruncated + kWrongType;
  Observer observer;
  ChildProcess listener(listenerArgs({"--expect", std::to_string(kValid + kNan)}));
  awaitRunning(observer, "attsim-test-listener");

  ChildProcess talker(talkerArgs(
      {"--count", std::to_string(kValid), "--nan", std::to_string(kNan), "--random",
       std::to_string(kRandom), "--truncated", std::to_string(kTruncated), "--wrong-type",
       std::to_string(kWrongType), "--rate-hz", "2000", "--linger", "1.0"}));
  const std::optional<int> talker_status = talker.wait(observer.node(), kRunTimeoutS);
  ASSERT_TRUE(talker_status.has_value()) << "talker did not finish";
  ASSERT_EQ(*talker_status, 0);
  const nlohmann::json sent = lastJsonLine(talker.output());
  EXPECT_EQ(sent["msgs_out"].get<int>(), kValid + kNan);
  EXPECT_EQ(sent["raw_sent"].get<int>(), kMalformed);

  // The listener's heartbeat must come to report exactly what was sent.
  const bool reported = observer.node().spinUntil(
      [&] {
        const heartbeat_t* hb = observer.latest("attsim-test-listener");
        return hb != nullptr && hb->msgs_in == kValid + kNan && hb->decode_errors == kMalformed;
      },
      kRunTimeoutS);
  const heartbeat_t* hb = observer.latest("attsim-test-listener");
  ASSERT_NE(hb, nullptr);
  EXPECT_TRUE(reported) << "heartbeat msgs_in " << hb->msgs_in << " decode_errors "
                        << hb->decode_errors;
  EXPECT_EQ(hb->msgs_in, kValid + kNan);
  EXPECT_EQ(hb->decode_errors, kMalformed);
  EXPECT_EQ(hb->rejected, kNan);
  EXPECT_EQ(hb->pid, listener.pid());
  EXPECT_EQ(hb->state, heartbeat_t::STATE_RUNNING);
  // The sim time of the last accepted (non-NaN) message; sim_utime steps 1000 us per message.
  EXPECT_GT(hb->sim_utime, 0);
  EXPECT_LE(hb->sim_utime, 1000 * (kValid + kNan));
  EXPECT_EQ(hb->sim_utime % 1000, 0);
  const heartbeat_t* talker_hb = observer.latest("attsim-test-talker");
  ASSERT_NE(talker_hb, nullptr);  // the talker heartbeats too (1 Hz, it ran > 1 s)
  EXPECT_EQ(talker_hb->configured_rate_hz, 2000.0);

  // It survived all that: SIGTERM stops it cleanly, and its own account agrees.
  listener.signal(SIGTERM);
  const std::optional<int> listener_status = listener.wait(observer.node(), kRunTimeoutS);
  ASSERT_TRUE(listener_status.has_value());
  EXPECT_EQ(*listener_status, 0);
  const nlohmann::json got = lastJsonLine(listener.output());
  EXPECT_EQ(got["accepted"].get<int>(), kValid);
  EXPECT_EQ(got["rejected"].get<int>(), kNan);
  EXPECT_EQ(got["decode_errors"].get<int>(), kMalformed);
  EXPECT_EQ(got["out_of_order"].get<int>(), 0);
  EXPECT_EQ(got["gaps_given_up"].get<int>(), 0);
  // Its last heartbeat says STOPPING. It was sent before the process exited, but the observer
  // may not have handled it yet when it saw the exit (the bare chroot's .ci/run of 7db6ba7 read
  // RUNNING once): serve the bus until it comes.
  observer.node().spinUntil(
      [&] { return observer.latest("attsim-test-listener")->state == heartbeat_t::STATE_STOPPING; },
      kRunTimeoutS);
  EXPECT_EQ(observer.latest("attsim-test-listener")->state, heartbeat_t::STATE_STOPPING);
  std::cout << "talker: " << sent.dump() << "\nlistener: " << got.dump() << std::endl;
}

TEST(LcmNodeIntegration, InOrderRecoversEveryMessageUnderFivePercentPacketLoss) {
  // Loss injected in this private namespace's input path (the kernel here has no netem).
  ASSERT_EQ(
      std::system(
          "nft add table inet attsim_lossy && "
          "nft add chain inet attsim_lossy in '{ type filter hook input priority 0; }' && "
          "nft add rule inet attsim_lossy in udp dport 7667 numgen random mod 100 '<' 5 drop"),
      0);
  constexpr int kValid = 2000;
  Observer observer;
  ChildProcess listener(listenerArgs({"--expect", std::to_string(kValid)}));
  awaitRunning(observer, "attsim-test-listener");
  ChildProcess talker(
      talkerArgs({"--count", std::to_string(kValid), "--rate-hz", "2000", "--linger", "3.0"}));

  const bool complete = observer.node().spinUntil(
      [&] {
        const heartbeat_t* hb = observer.latest("attsim-test-listener");
        return hb != nullptr && hb->msgs_in == kValid;
      },
      kRunTimeoutS);
  const std::optional<int> talker_status = talker.wait(observer.node(), kRunTimeoutS);
  [[maybe_unused]] const int cleanup = std::system("nft delete table inet attsim_lossy");
  listener.signal(SIGTERM);
  const std::optional<int> listener_status = listener.wait(observer.node(), kRunTimeoutS);
  ASSERT_TRUE(talker_status.has_value() && listener_status.has_value());
  const nlohmann::json sent = lastJsonLine(talker.output());
  const nlohmann::json got = lastJsonLine(listener.output());
  std::cout << "talker: " << sent.dump() << "\nlistener: " << got.dump() << std::endl;
  EXPECT_TRUE(complete);
  EXPECT_EQ(got["accepted"].get<int>(), kValid);
  EXPECT_EQ(got["out_of_order"].get<int>(), 0);  // strictly in seq order despite the loss
  EXPECT_EQ(got["gaps_given_up"].get<int>(), 0);
  // 5 % of 2000 are lost on the way: the gaps were seen and filled by resends.
  EXPECT_GT(got["seq_gaps"].get<int>(), 0);
  EXPECT_GT(sent["resent_msgs"].get<int>(), 0);
}

TEST(LcmNodeIntegration, PrefixesKeepSimulationsApart) {
  constexpr int kValid = 200;
  Observer observer;
  ChildProcess listener(listenerArgs({"--prefix", "SC2_"}));
  awaitRunning(observer, "SC2_attsim-test-listener");
  ChildProcess talker(talkerArgs({"--prefix", "SC1_", "--count", std::to_string(kValid),
                                  "--rate-hz", "2000", "--linger", "0.3"}));
  const std::optional<int> talker_status = talker.wait(observer.node(), kRunTimeoutS);
  ASSERT_TRUE(talker_status.has_value());
  EXPECT_EQ(*talker_status, 0);
  // Two more listener heartbeats, so everything sent has had time to (not) arrive.
  const std::int64_t seq_now = observer.latest("SC2_attsim-test-listener")->header.seq;
  observer.node().spinUntil(
      [&] { return observer.latest("SC2_attsim-test-listener")->header.seq >= seq_now + 2; },
      kRunTimeoutS);
  EXPECT_EQ(observer.latest("SC2_attsim-test-listener")->msgs_in, 0);
  EXPECT_EQ(observer.latest("SC2_attsim-test-listener")->decode_errors, 0);
  listener.signal(SIGTERM);
  EXPECT_EQ(listener.wait(observer.node(), kRunTimeoutS).value_or(-1), 0);
}

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  // Before anything opens a socket: never on the host network.
  attsim::requirePrivateNetworkNamespaceOrExit("lcm_node_integration_tests");
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
