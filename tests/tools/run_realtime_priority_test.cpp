// attsim run --realtime-priority / --timer-slack-ns (owner: rt): the launcher sets them on
// itself before it starts anything, so every process of the run and every thread of each (LCM's
// receive thread included) runs with them; attsim-dynamics raises itself one above. And
// run.cpu_affinity (owner: perf): the CPUs every thread of every process may use. Runs in a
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
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.hpp"
#include "tools/cpu_layout.hpp"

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
  std::string cpus;  // /proc/PID/task/TID/status Cpus_allowed_list, e.g. "0-1"
};

std::string cpusAllowed(const fs::path& status_path) {
  std::istringstream lines(readFile(status_path));
  const std::string key = "Cpus_allowed_list:";
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(key, 0) != 0) continue;
    const auto start = line.find_first_not_of(" \t", key.size());
    return start == std::string::npos ? std::string() : line.substr(start);
  }
  return {};
}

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
      sched.cpus = cpusAllowed(task.path() / "status");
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

// Runs `command` (an attsim run of a few seconds) and samples every thread of every attsim process
// until it ends (the processes are up within ~1 s), keeping each thread's newest state: a thread
// seen in the instant between its exec and its process applying its scheduling (the dynamics
// raises itself by one right after reading the scenario; seen at 3 once on a loaded machine) is
// judged by what it settled at.
std::map<std::string, ThreadSched> runSampling(const std::string& command, std::string* output,
                                               int* status) {
  std::atomic<bool> done{false};
  std::thread run([&] {
    *status = runShell(command, output);
    done = true;
  });
  std::map<std::string, ThreadSched> threads;
  while (!done) {
    for (const auto& [path, sched] : attsimThreads()) threads[path] = sched;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  run.join();
  return threads;
}

const std::set<std::string> kProcessComms{"attsim-dynamics", "attsim-gyro", "attsim-star-tra",
                                          "attsim-controll", "attsim-logger"};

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
  const std::map<std::string, ThreadSched> threads = runSampling(command, &output, &status);
  std::map<std::string, std::set<std::pair<int, int>>> seen;  // comm -> (policy, priority)
  for (const auto& [path, sched] : threads)
    seen[sched.comm].insert({sched.policy, sched.rt_priority});
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("processes start with SCHED_FIFO priority 3, timer slack"),
            std::string::npos)
      << output;
  for (const std::string& name : kProcessComms) {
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

// comm -> every Cpus_allowed_list its threads were seen with.
std::map<std::string, std::set<std::string>> cpusByProcess(
    const std::map<std::string, ThreadSched>& threads) {
  std::map<std::string, std::set<std::string>> seen;
  for (const auto& [path, sched] : threads) seen[sched.comm].insert(sched.cpus);
  return seen;
}

bool isChainComm(const std::string& comm) {
  return comm == "attsim-dynamics" || comm == "attsim-gyro" || comm == "attsim-controll";
}

// A realtime run of 3 s on the first two CPUs of this test (taskset), whatever the machine has,
// with its own TMPDIR so that its CPU claims meet only the ones a test makes there; every thread
// sampled while it runs.
struct AffinityRun {
  int status = -1;
  std::string output;
  std::map<std::string, std::set<std::string>> cpus;  // comm -> Cpus_allowed_list seen
  nlohmann::json summary;
};
AffinityRun runOnTwoCpus(const std::vector<int>& two, const fs::path& dir,
                         const fs::path& claims_dir, const std::string& extra) {
  AffinityRun run;
  const std::string command = "TMPDIR=" + claims_dir.string() + " taskset -c " +
                              attsim::tools::cpuListText(two) + " " + ATTSIM_BINARY +
                              " run --clock realtime --duration 3 --progress plain --no-report " +
                              extra + " --out " + dir.string();
  run.cpus = cpusByProcess(runSampling(command, &run.output, &run.status));
  run.summary = nlohmann::json::parse(readFile(dir / "summary.json"), nullptr, false);
  return run;
}

// Chain processes on `chain`, the others on `rest`, every thread of each, in the processes and in
// summary.json.
void expectLayout(const AffinityRun& run, const std::string& chain, const std::string& rest) {
  for (const std::string& comm : kProcessComms) {
    ASSERT_EQ(run.cpus.count(comm), 1u) << comm << " not seen running";
    EXPECT_EQ(run.cpus.at(comm), (std::set<std::string>{isChainComm(comm) ? chain : rest})) << comm;
  }
  EXPECT_EQ(run.summary["cpu_affinity"]["cpus"], (nlohmann::json{{"dynamics", chain},
                                                                 {"gyro", chain},
                                                                 {"controller", chain},
                                                                 {"star_tracker", rest},
                                                                 {"logger", rest}}));
}

std::vector<int> firstTwoCpus() {
  std::vector<int> cpus = attsim::tools::allowedCpus();
  if (cpus.size() > 2) cpus.resize(2);
  return cpus;
}

TEST(RunCpuAffinity, AutoKeepsEachThreadOfTheChainOnOneCpuAndTheRestOffIt) {
  const std::vector<int> two = firstTwoCpus();
  if (two.size() < 2) GTEST_SKIP() << "one CPU: nothing to place";
  const fs::path dir = freshDir("affinity_auto");
  const AffinityRun run = runOnTwoCpus(two, dir, dir.parent_path(), "");
  EXPECT_EQ(run.status, 0) << run.output;
  const std::string chain = std::to_string(two[1]), rest = std::to_string(two[0]);
  EXPECT_NE(run.output.find("CPUs: dynamics, gyro, controller on CPU " + chain +
                            "; the others on CPU " + rest + "\n"),
            std::string::npos)
      << run.output;
  expectLayout(run, chain, rest);
  EXPECT_EQ(run.summary["cpu_affinity"]["mode"], "auto");
  fs::remove_all(dir.parent_path());
}

TEST(RunCpuAffinity, AChainCpuAnotherRunHoldsIsLeftToIt) {
  const std::vector<int> two = firstTwoCpus();
  if (two.size() < 2) GTEST_SKIP() << "one CPU: nothing to place";
  const fs::path dir = freshDir("affinity_claimed");
  attsim::tools::CpuClaims other_run(dir.parent_path().string());
  ASSERT_TRUE(other_run.claim(two[1]));
  const AffinityRun run = runOnTwoCpus(two, dir, dir.parent_path(), "");
  EXPECT_EQ(run.status, 0) << run.output;
  expectLayout(run, std::to_string(two[0]), std::to_string(two[1]));
  // Both CPUs held: nothing pinned, and the run says why.
  ASSERT_TRUE(other_run.claim(two[0]));
  const fs::path dir2 = dir.parent_path() / "run2";
  const AffinityRun unpinned = runOnTwoCpus(two, dir2, dir.parent_path(), "");
  EXPECT_EQ(unpinned.status, 0) << unpinned.output;
  EXPECT_NE(unpinned.output.find(
                "CPUs: not pinned (other attsim runs hold 1 of the 1 chain CPUs wanted)"),
            std::string::npos)
      << unpinned.output;
  const std::string both = attsim::tools::cpuListText(two);
  for (const auto& [comm, cpus] : unpinned.cpus)
    EXPECT_EQ(cpus, std::set<std::string>{both}) << comm;
  fs::remove_all(dir.parent_path());
}

TEST(RunCpuAffinity, NoneLeavesEveryThreadOnEveryCpuOfTheLauncher) {
  const std::vector<int> two = firstTwoCpus();
  if (two.size() < 2) GTEST_SKIP() << "one CPU: nothing to place";
  const fs::path dir = freshDir("affinity_none");
  const AffinityRun run = runOnTwoCpus(two, dir, dir.parent_path(), "--set run.cpu_affinity=none");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_EQ(run.output.find("CPUs:"), std::string::npos) << run.output;
  const std::string both = attsim::tools::cpuListText(two);
  for (const std::string& comm : kProcessComms) {
    ASSERT_EQ(run.cpus.count(comm), 1u) << comm << " not seen running";
    EXPECT_EQ(run.cpus.at(comm), (std::set<std::string>{both})) << comm;
  }
  EXPECT_EQ(run.summary["cpu_affinity"],
            (nlohmann::json{{"mode", "none"}, {"cpus", nlohmann::json::object()}}));
  fs::remove_all(dir.parent_path());
}

}  // namespace
