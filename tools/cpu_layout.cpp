#include "tools/cpu_layout.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>
#include <utility>

namespace attsim::tools {

CpuAffinity parseCpuAffinity(const std::string& text) {
  if (text == "auto") return CpuAffinity::Auto;
  if (text == "none") return CpuAffinity::None;
  throw std::invalid_argument("cpu affinity must be auto | none, got '" + text + "'");
}

bool isChainProcess(const std::string& process_name) {
  const auto dot = process_name.rfind('.');
  const std::string name = dot == std::string::npos ? process_name : process_name.substr(dot + 1);
  return name == "dynamics" || name == "gyro" || name == "controller";
}

std::size_t chainCpusWanted(std::size_t cpus, std::size_t spacecraft) {
  if (cpus < 2) return 0;
  return spacecraft < cpus ? spacecraft : cpus;
}

std::string cpuListText(const std::vector<int>& cpus) {
  std::string text;
  for (std::size_t i = 0; i < cpus.size();) {
    std::size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    if (!text.empty()) text += ",";
    text += std::to_string(cpus[i]);
    if (j > i) text += "-" + std::to_string(cpus[j]);
    i = j + 1;
  }
  return text;
}

CpuLayout planCpuLayout(const std::vector<int>& allowed, const std::vector<int>& chain_cpus,
                        const std::vector<std::vector<std::string>>& chains,
                        const std::vector<std::string>& others) {
  CpuLayout layout;
  const bool any_chain = std::any_of(chains.begin(), chains.end(),
                                     [](const std::vector<std::string>& c) { return !c.empty(); });
  if (chain_cpus.empty() || !any_chain) return layout;
  std::map<int, std::vector<std::string>> on_cpu;  // for the description
  std::size_t spacecraft = 0;
  for (const std::vector<std::string>& chain : chains) {
    if (chain.empty()) continue;
    const int cpu = chain_cpus[spacecraft++ % chain_cpus.size()];
    for (const std::string& key : chain) {
      layout.cpus[key] = {cpu};
      on_cpu[cpu].push_back(key);
    }
  }
  std::vector<int> rest;
  for (int cpu : allowed) {
    if (on_cpu.count(cpu) == 0) rest.push_back(cpu);
  }
  if (rest.empty()) rest = allowed;
  for (const std::string& key : others) layout.cpus[key] = rest;
  for (const auto& [cpu, keys] : on_cpu) {
    if (!layout.description.empty()) layout.description += "; ";
    for (std::size_t i = 0; i < keys.size(); ++i) layout.description += (i ? ", " : "") + keys[i];
    layout.description += " on CPU " + std::to_string(cpu);
  }
  if (!others.empty()) {
    layout.description +=
        std::string("; the others on CPU") + (rest.size() > 1 ? "s " : " ") + cpuListText(rest);
  }
  return layout;
}

CpuClaims::CpuClaims(std::string dir) : dir_(std::move(dir)) {}

CpuClaims::~CpuClaims() {
  for (int fd : fds_) ::close(fd);  // releases the lock
}

bool CpuClaims::claim(int cpu) {
  if (std::find(held_.begin(), held_.end(), cpu) != held_.end()) return true;
  const std::string path = dir_ + "/attsim-cpu-" + std::to_string(cpu) + ".lock";
  // Without O_CREAT first: in a sticky world-writable directory (/tmp) the kernel refuses O_CREAT
  // on another user's file (fs.protected_regular), even when it exists.
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 && errno == ENOENT) fd = ::open(path.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd >= 0) {
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      return false;  // another run's chain CPU
    }
    fds_.push_back(fd);
  }
  held_.push_back(cpu);
  return true;
}

void CpuClaims::claimFromEnd(const std::vector<int>& allowed, std::size_t wanted) {
  for (auto it = allowed.rbegin(); it != allowed.rend() && held_.size() < wanted; ++it) {
    claim(*it);
  }
}

std::vector<int> allowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof set, &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  }
  return cpus;
}

}  // namespace attsim::tools
