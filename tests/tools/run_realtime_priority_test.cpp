// attsim run --realtime-priority / --timer-slack-ns (owner: rt): the launcher sets them on
// itself before it starts anything, so every process of the run and every thread of each (LCM's
// receive thread included) runs with them; attsim-dynamics raises itself one above. Runs in a
// private network and PID namespace (attsim_add_netns_test), so /proc shows only this test's
// processes.
#include <dirent.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

// Runs a shell command, returns its exit status and (merged) output.
int runShell(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[512];
  while (fgets(buffer, sizeof buffer, pipe) != nullptr) *output += buffer;
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

fs::path freshDir(const std::string& name) {
  return attsim_test::freshTempDir("attsim_rtprio_" + name + "_") / "run";  // not there yet
}

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// /proc/PID/task/TID/stat: field 41 is the policy (0 SCHED_OTHER, 1 SCHED_FIFO), field 40 the
// rt_priority; the command name is field 2 in parentheses.
struct ThreadSched {
  std::string comm;
  int policy = -1;
  int rt_priority = -1;
};

bool readThreadSched(const fs::path& stat_path, ThreadSched* out) {
  const std::string text = readFile(stat_path);
  const auto open = text.find('(');
  const auto close = text.rfind(')');
  if (open == std::string::npos || close == std::string::npos) return false;
  out->comm = text.substr(open + 1, close - open - 1);
  std::istringstream rest(text.substr(close + 2));
  std::vector<std::string> fields;
  std::string field;
  while (rest >> field) fields.push_back(field);
  // rest starts at field 3 (state): field N is fields[N - 3].
  if (fields.size() < 39) return false;
  out->rt_priority = std::stoi(fields[40 - 3]);
  out->policy = std::stoi(fields[41 - 3]);
  return true;
}

// Every thread of every attsim process now: its /proc path -> its scheduling.
std::map<std::string, ThreadSched> attsimThreads() {
  std::map<std::string, ThreadSched> found;
  for (const auto& proc : fs::directory_iterator("/proc")) {
    const std::string pid = proc.path().filename();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code error;
    for (const auto& task : fs::directory_iterator(proc.path() / "task", error)) {
      ThreadSched sched;
      if (!readThreadSched(task.path() / "stat", &sched)) continue;
      // The launcher's own name is "attsim"; LCM's thread keeps its process's comm.
      if (sched.comm.rfind("attsim", 0) == 0) found[task.path().string()] = sched;
    }
  }
  return found;
}

bool fifoPermitted() {
  bool ok = false;
  std::thread([&] {
    sched_param param{};
    param.sched_priority = 1;
    ok = sched_setscheduler(0, SCHED_FIFO, &param) == 0;
  }).join();
  return ok;
}

TEST(RunRealtimePriority, RefusedForLockstepAndOutOfRangeBeforeAnythingStarts) {
  const fs::path dir = freshDir("refused");
  std::string output;
  EXPECT_EQ(runShell(std::string(ATTSIM_BINARY) + " run --clock lockstep --duration 1 --out " +
                         dir.string() + " --realtime-priority 10",
                     &output),
            2)
      << output;
  EXPECT_NE(output.find("are for --clock realtime (this run is lockstep)"), std::string::npos)
      << output;
  output.clear();
  EXPECT_EQ(runShell(std::string(ATTSIM_BINARY) + " run --clock realtime --duration 1 --out " +
                         dir.string() + " --realtime-priority 100",
                     &output),
            2)
      << output;
  EXPECT_NE(output.find("got 100"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir)) << "nothing may be created for a refused option";
  fs::remove_all(dir.parent_path());
}

TEST(RunRealtimePriority, EveryThreadOfEveryProcessRunsAtSchedFifo) {
  if (!fifoPermitted()) GTEST_SKIP() << "SCHED_FIFO not permitted for this user";
  const fs::path dir = freshDir("fifo");
  const std::string command = std::string(ATTSIM_BINARY) +
                              " run --clock realtime --duration 4 --progress none --no-report "
                              "--realtime-priority 3 --timer-slack-ns 1000 --out " +
                              dir.string();
  std::string output;
  int status = -1;
  std::atomic<bool> done{false};
  std::thread run([&] {
    status = runShell(command, &output);
    done = true;
  });
  // Sample every thread until the run ends (the processes are up within ~1 s; it lasts 4 s),
  // keeping each thread's newest state: a thread seen in the instant between its exec and its
  // process applying its scheduling (the dynamics raises itself by one right after reading the
  // scenario; seen at 3 once on a loaded machine) is judged by what it settled at.
  std::map<std::string, ThreadSched> threads;
  while (!done) {
    for (const auto& [path, sched] : attsimThreads()) threads[path] = sched;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  run.join();
  std::map<std::string, std::set<std::pair<int, int>>> seen;  // comm -> (policy, priority)
  for (const auto& [path, sched] : threads)
    seen[sched.comm].insert({sched.policy, sched.rt_priority});
  const std::set<std::string> wanted{"attsim-dynamics", "attsim-gyro", "attsim-star-tra",
                                     "attsim-controll", "attsim-logger"};
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("processes start with SCHED_FIFO priority 3, timer slack"),
            std::string::npos)
      << output;
  for (const std::string& name : wanted) {
    ASSERT_EQ(seen.count(name), 1u) << name << " not seen running";
    // Every thread seen: SCHED_FIFO (policy 1) at priority 3, nothing else; the dynamics (the
    // run's pacer) one above the rest, the logger (off the control chain) one below.
    const int priority = name == "attsim-dynamics" ? 4 : (name == "attsim-logger" ? 2 : 3);
    EXPECT_EQ(seen[name], (std::set<std::pair<int, int>>{{1, priority}})) << name;
  }
  EXPECT_NE(readFile(dir / "dynamics.log").find("SCHED_FIFO priority 4"), std::string::npos)
      << readFile(dir / "dynamics.log");
  fs::remove_all(dir.parent_path());
}

}  // namespace
