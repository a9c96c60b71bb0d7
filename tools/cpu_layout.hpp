// Where `attsim run` lets each process run: run.cpu_affinity (issue 9).
//
// A lockstep frame is a chain of hand-offs (dynamics → gyro → controller → dynamics), one process
// at a time, while the logger and the star tracker take the same datagrams beside it. Woken on
// another CPU, each hop costs an inter-processor interrupt and a migration, dear on a virtual
// machine. `auto` keeps each spacecraft's control chain (its dynamics, gyro and controller) on one
// CPU and every other process off it, so the chain's hand-offs stay on one CPU and the logger never
// competes with the chain for it. Measured side by side on the 2-core VM of README "Speed":
// lockstep 106–115× → 130–138× with less CPU per frame, realtime sensor-to-command latency p50
// halved, and SCHED_FIFO period jitter p99 down several-fold; see the README for the figures.
// `none` leaves placement to the OS.
#pragma once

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

struct CpuLayout {
  std::map<std::string, std::vector<int>> cpus;  // process key -> CPUs it may run on
  std::string description;  // for the run's progress line, e.g. "dynamics, gyro, controller on
                            // CPU 1; the others on CPU 0"; empty when nothing is pinned
};

// allowed: the CPUs the launcher may use, ascending. chains: per spacecraft, the keys of its
// enabled chain processes; others: every other process key. With fewer than 2 CPUs, or no chain,
// nothing is pinned (an empty layout). With k spacecraft on n CPUs, spacecraft i's chain runs on
// allowed[n − 1 − (i mod m)], m = n − 1 if k < n (the last CPUs first: CPU 0 usually takes more
// interrupts), and the others on every allowed CPU that holds no chain; if k ≥ n (m = n) the
// chains take every CPU in turn and the others may run on all of them (two spacecraft on 2
// CPUs: 66.8× against 64.3× unpinned, medians of 6 alternated pairs; both chains on one CPU
// made that CPU the bottleneck, −3 %).
CpuLayout planCpuLayout(const std::vector<int>& allowed,
                        const std::vector<std::vector<std::string>>& chains,
                        const std::vector<std::string>& others);

// The calling thread's allowed CPUs (sched_getaffinity), ascending; empty if it cannot be read.
std::vector<int> allowedCpus();

// "0-3,6"-style text of a CPU list (ascending), as /proc/PID/status Cpus_allowed_list writes it.
std::string cpuListText(const std::vector<int>& cpus);

}  // namespace attsim::tools
