// Child-process and work-directory helpers shared by the tests that start real programs
// (tests/tools run_command / run_multicraft via attsim_run_test_support.hpp, tests/faults via
// fault_harness.hpp, tests/report): start a program with its output in files, wait for its exit
// with a timeout, find live processes in /proc, read a text file, and a fresh work directory per
// test (removed after a passing test, kept after a failure for a look).
// Header only (inline): each test binary includes it once or more.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.hpp"

namespace attsim_test {

namespace fs = std::filesystem;

// The whole file ("" when it cannot be read).
inline std::string readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Starts argv[0] (a path, or a name looked up in PATH) with stdout in stdout_path and stderr in
// stderr_path (the same path: both in one file, stdout first). env: NAME=VALUE settings for the
// child only. Returns the child's pid.
inline pid_t startChild(std::vector<std::string> args, const fs::path& stdout_path,
                        const fs::path& stderr_path, const std::vector<std::string>& env = {}) {
  std::vector<char*> argv;
  for (auto& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const std::string out = stdout_path.string();
  const std::string err = stderr_path.string();
  const bool one_file = out == err;
  std::fflush(nullptr);  // the child's freopen would write our unflushed output a second time
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) ||
        !std::freopen(err.c_str(), one_file ? "a" : "w", stderr)) {
      ::_exit(126);
    }
    for (const std::string& setting : env) {
      const auto eq = setting.find('=');
      ::setenv(setting.substr(0, eq).c_str(), setting.substr(eq + 1).c_str(), 1);
    }
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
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

// Runs argv to its end with stdout and stderr in log_path: waitExit's result.
inline int runChild(const std::vector<std::string>& args, const fs::path& log_path,
                    double timeout_s) {
  return waitExit(startChild(args, log_path, log_path), timeout_s);
}

// Live processes (not zombies) whose /proc/PID/stat and raw cmdline (arguments separated by NUL)
// satisfy match; this process is never listed.
inline std::vector<pid_t> findProcesses(
    const std::function<bool(const std::string& stat, const std::string& cmdline)>& match) {
  std::vector<pid_t> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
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

// The pid of a live process whose argv[0] ends in "/" + program and whose command line holds
// text (e.g. the run directory: the launcher passes --run-dir RUN), or -1.
inline pid_t findProcess(const std::string& program, const std::string& text) {
  const std::string suffix = "/" + program;
  const std::vector<pid_t> found =
      findProcesses([&](const std::string&, const std::string& cmdline) {
        const std::string argv0 = cmdline.substr(0, cmdline.find('\0'));
        return argv0.size() >= suffix.size() &&
               argv0.compare(argv0.size() - suffix.size(), suffix.size(), suffix) == 0 &&
               cmdline.find(text) != std::string::npos;
      });
  return found.empty() ? -1 : found.front();
}

// Parent pid from a /proc/PID/stat line.
inline pid_t parentOf(const std::string& stat) {
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  char state = '?';
  pid_t ppid = 0;
  fields >> state >> ppid;
  return ppid;
}

// A test with its own fresh work directory, TMP/<prefix><test name>_XXXXXX (mkdtemp): removed
// after a passing test, kept after a failure. Not named by the pid: under scripts/netns-run every
// test is the same pid of its own PID namespace while /tmp is the host's, so two suites running
// the same case at once (two build trees on one machine) shared one directory, and one's
// remove_all deleted the other's run (a launcher that exited 0 left no summary.json).
class WorkDirTest : public ::testing::Test {
 protected:
  explicit WorkDirTest(std::string work_prefix) : work_prefix_(std::move(work_prefix)) {}

  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    work_ = freshTempDir(work_prefix_ + std::string(info->name()) + "_");
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }

  fs::path work_;

 private:
  std::string work_prefix_;
};

}  // namespace attsim_test
