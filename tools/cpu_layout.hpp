// Where `attsim run` lets each process run: run.cpu_affinity (issue 9).
//
// A lockstep frame is a chain of hand-offs (dynamics → gyro → controller → dynamics), one process
// at a time, while the logger and the star tracker take the same datagrams beside it. Woken on
// another CPU, each hop costs an inter-processor interrupt and a migration, dear on a virtual
// machine. `auto` keeps each spacecraft's control chain (its dynamics, gyro and controller) on one
// CPU and every other process off it, so the chain's hand-offs stay on one CPU and the logger never
// competes with the chain for it. Concurrent runs on one machine claim their chain CPUs (CpuClaims)
// so that they take different ones. Measured side by side on the 2-core VM of README "Speed":
// lockstep 600 s, 3 alternated pairs, 101.7 / 131.3 / 112.1× unpinned → 136.5 / 131.7 / 137.6×,
// with less CPU per run; realtime GYRO → command latency p50 lower, period jitter maxima lower,
// p99 jitter better for some channels and worse for others (README "Speed"). `none` leaves
// placement to the OS.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace attsim::tools {

enum class CpuAffinity { Auto, None };

// "auto" | "none"; throws std::invalid_argument otherwise.
CpuAffinity parseCpuAffinity(const std::string& text);

// The process keys (scenario names under processes; "NAME.dynamics" in a fleet) that form one
// spacecraft's control chain: dynamics, gyro, controller.
bool isChainProcess(const std::string& process_name);

// How many CPUs the chains of `spacecraft` spacecraft take on `cpus` CPUs: none on fewer than 2,
// one each while one CPU is left for the other processes (spacecraft < cpus), else every CPU.
std::size_t chainCpusWanted(std::size_t cpus, std::size_t spacecraft);

struct CpuLayout {
  std::map<std::string, std::vector<int>> cpus;  // process key -> CPUs it may run on
  std::string description;  // for the run's progress line, e.g. "dynamics, gyro, controller on
                            // CPU 1; the others on CPU 0"; empty when nothing is pinned
};

// allowed: the CPUs the launcher may use, ascending. chain_cpus: the CPUs the chains may take, in
// order (from CpuClaims); spacecraft i's chain (chains[i], the keys of its enabled chain
// processes; spacecraft without one skipped) runs on chain_cpus[i mod size]; the others on every
// allowed CPU that holds no chain, or on all of them if every one does. No chain CPU, no chain:
// nothing pinned (an empty layout).
CpuLayout planCpuLayout(const std::vector<int>& allowed, const std::vector<int>& chain_cpus,
                        const std::vector<std::vector<std::string>>& chains,
                        const std::vector<std::string>& others);

// A run's claims on chain CPUs, so that concurrent `attsim run`s on one machine put their chains
// on different CPUs: an exclusive flock(2) on DIR/attsim-cpu-N.lock, held while this object (the
// launcher) lives; the kernel drops it with the process however it ends, and children never
// inherit it (close-on-exec, and the supervisor closes every descriptor before exec). A lock file
// that cannot be opened at all (a read-only DIR) gives the claim without coordination.
class CpuClaims {
 public:
  explicit CpuClaims(std::string dir);
  ~CpuClaims();
  CpuClaims(const CpuClaims&) = delete;
  CpuClaims& operator=(const CpuClaims&) = delete;

  // Claims `wanted` CPUs from the end of `allowed` backwards, skipping those another run holds.
  void claimFromEnd(const std::vector<int>& allowed, std::size_t wanted);
  bool claim(int cpu);                                    // true if this run now holds it
  const std::vector<int>& held() const { return held_; }  // in the order claimed

 private:
  std::string dir_;
  std::vector<int> held_;
  std::vector<int> fds_;
};

// The calling thread's allowed CPUs (sched_getaffinity), ascending; empty if it cannot be read.
std::vector<int> allowedCpus();

// "0-3,6"-style text of a CPU list (ascending), as /proc/PID/status Cpus_allowed_list writes it.
std::string cpuListText(const std::vector<int>& cpus);

}  // namespace attsim::tools
