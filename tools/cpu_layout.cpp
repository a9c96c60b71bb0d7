#include "tools/cpu_layout.hpp"

#include <sched.h>

#include <algorithm>
#include <set>
#include <stdexcept>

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

CpuLayout planCpuLayout(const std::vector<int>& allowed,
                        const std::vector<std::vector<std::string>>& chains,
                        const std::vector<std::string>& others) {
  CpuLayout layout;
  const std::size_t n = allowed.size();
  const bool any_chain = std::any_of(chains.begin(), chains.end(),
                                     [](const std::vector<std::string>& c) { return !c.empty(); });
  if (n < 2 || !any_chain) return layout;
  const auto spacecraft_count = static_cast<std::size_t>(std::count_if(
      chains.begin(), chains.end(), [](const std::vector<std::string>& c) { return !c.empty(); }));
  // As many chains as CPUs or more: the chains take every CPU in turn, the others run anywhere.
  const std::size_t chain_slots = spacecraft_count >= n ? n : n - 1;
  std::set<int> chain_cpus;
  std::map<int, std::vector<std::string>> on_cpu;  // for the description
  std::size_t spacecraft = 0;
  for (const std::vector<std::string>& chain : chains) {
    if (chain.empty()) continue;
    const int cpu = allowed[n - 1 - spacecraft % chain_slots];
    ++spacecraft;
    chain_cpus.insert(cpu);
    for (const std::string& key : chain) {
      layout.cpus[key] = {cpu};
      on_cpu[cpu].push_back(key);
    }
  }
  std::vector<int> rest;
  for (int cpu : allowed) {
    if (chain_cpus.count(cpu) == 0) rest.push_back(cpu);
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
