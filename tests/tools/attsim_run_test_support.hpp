// Shared by the tests that start `attsim` as a child process (run_command_test,
// run_multicraft_test): a fresh work directory per test, the child started with its output in
// files, its exit waited for with a timeout, the run directory's summary and log payloads read.
// Header only: each test binary includes it once.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace attsim_test {

namespace fs = std::filesystem;

inline std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline nlohmann::json readSummary(const fs::path& run_dir) {
  return nlohmann::json::parse(readFile(run_dir / "summary.json"));
}

// Exit code, 128 + signal, or -1 after the timeout (the child is then killed and reaped).
inline int waitExit(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return -1;
}

// Live processes (not zombies) whose /proc/PID/stat and raw cmdline (arguments separated by NUL)
// satisfy match; this process is never listed.
inline std::vector<pid_t> findProcesses(
    const std::function<bool(const std::string& stat, const std::string& cmdline)>& match) {
  std::vector<pid_t> found;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    const pid_t pid = static_cast<pid_t>(std::stoi(name));
    if (pid == ::getpid()) continue;
    const std::string stat = readFile(entry.path() / "stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos || close + 2 >= stat.size()) continue;  // gone meanwhile
    if (stat[close + 2] == 'Z') continue;  // zombie awaiting its reaper
    if (match(stat, readFile(entry.path() / "cmdline"))) found.push_back(pid);
  }
  return found;
}

// Parent pid from a /proc/PID/stat line.
inline pid_t parentOf(const std::string& stat) {
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  char state = '?';
  pid_t ppid = 0;
  fields >> state >> ppid;
  return ppid;
}

// Payloads of the channels by (publisher_id, seq), header.utime (bytes 8..15: after the 8-byte
// fingerprint, the first header field) zeroed: everything else must be deterministic in
// lockstep.
using PayloadsByStream = std::map<std::pair<std::int64_t, std::int64_t>, std::vector<std::uint8_t>>;
inline std::map<std::string, PayloadsByStream> deterministicPayloads(
    const fs::path& log_path, const std::vector<std::string>& channels) {
  std::map<std::string, PayloadsByStream> out;
  lcm::LogFile log(log_path.string(), "r");
  EXPECT_TRUE(log.good()) << log_path;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (std::find(channels.begin(), channels.end(), e->channel) == channels.end()) continue;
    const auto* bytes = static_cast<const std::uint8_t*>(e->data);
    std::vector<std::uint8_t> payload(bytes, bytes + e->datalen);
    if (payload.size() < 40) continue;
    auto be64 = [&](std::size_t at) {
      std::uint64_t v = 0;
      for (std::size_t i = 0; i < 8; ++i) v = (v << 8) | payload[at + i];
      return static_cast<std::int64_t>(v);
    };
    const std::int64_t seq = be64(24);
    const std::int64_t publisher_id = be64(32);
    std::fill(payload.begin() + 8, payload.begin() + 16, std::uint8_t{0});
    out[e->channel][{publisher_id, seq}] = payload;
  }
  return out;
}

// How many payloads of a are missing from b or differ there.
inline std::size_t differingPayloads(const PayloadsByStream& a, const PayloadsByStream& b) {
  std::size_t differing = 0;
  for (const auto& [key, payload] : a) {
    const auto other = b.find(key);
    if (other == b.end() || other->second != payload) ++differing;
  }
  return differing;
}

// A test with its own work directory (removed after a passing test, kept after a failure) that
// runs ATTSIM_BINARY with its stdout / stderr in WORK/TAG.stdout and WORK/TAG.stderr.
class AttsimRunTest : public ::testing::Test {
 protected:
  // work_prefix names the work directory; run_timeout_s bounds runAttsim.
  AttsimRunTest(std::string work_prefix, double run_timeout_s)
      : work_prefix_(std::move(work_prefix)), run_timeout_s_(run_timeout_s) {}

  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    work_ = fs::temp_directory_path() /
            (work_prefix_ + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(work_);
    fs::create_directories(work_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }

  fs::path writeScenario(const std::string& name, const std::string& body) {
    const fs::path path = work_ / name;
    std::ofstream(path) << body;
    return path;
  }

  // env: NAME=VALUE settings for the child only.
  pid_t startAttsim(const std::vector<std::string>& args, const std::string& tag = "attsim",
                    const std::vector<std::string>& env = {}) {
    std::vector<std::string> all{ATTSIM_BINARY};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& arg : all) argv.push_back(arg.data());
    argv.push_back(nullptr);
    const std::string out = (work_ / (tag + ".stdout")).string();
    const std::string err = (work_ / (tag + ".stderr")).string();
    const pid_t pid = ::fork();
    if (pid == 0) {
      if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) {
        ::_exit(126);
      }
      for (const std::string& setting : env) {
        const auto eq = setting.find('=');
        ::setenv(setting.substr(0, eq).c_str(), setting.substr(eq + 1).c_str(), 1);
      }
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    return pid;
  }

  int runAttsim(const std::vector<std::string>& args, const std::string& tag = "attsim",
                const std::vector<std::string>& env = {}) {
    return waitExit(startAttsim(args, tag, env), run_timeout_s_);
  }

  // What the child of that tag wrote, stdout then stderr.
  std::string output(const std::string& tag = "attsim") const {
    return readFile(work_ / (tag + ".stdout")) + readFile(work_ / (tag + ".stderr"));
  }

  fs::path work_;

 private:
  std::string work_prefix_;
  double run_timeout_s_;
};

}  // namespace attsim_test
