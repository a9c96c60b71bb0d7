// libFuzzer target: the scenario parser (core/scenario: YAML text laid over the embedded default,
// --set assignments, validation), which every process runs on --scenario and --set.
//
// Input: the scenario text; when it contains a line "--set k=v" after a "\n---set\n" marker, the
// lines after the marker are --set assignments. Property: the only failure is a ScenarioError
// (which the processes turn into one line and exit 2); no other exception, crash or UB. A loaded
// scenario's toYaml() (what the logger records) loads again to the same text.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::string text = input;
  std::vector<std::string> sets;
  const std::string marker = "\n---set\n";
  if (const auto at = input.find(marker); at != std::string::npos) {
    text = input.substr(0, at);
    std::istringstream lines(input.substr(at + marker.size()));
    for (std::string line; std::getline(lines, line) && sets.size() < 8;) sets.push_back(line);
  }
  try {
    const attsim::Scenario scenario = attsim::Scenario::loadText(text, "fuzz.yaml", sets);
    const std::string yaml = scenario.toYaml();
    const attsim::Scenario again = attsim::Scenario::loadText(yaml, "fuzz-again.yaml");
    if (again.toYaml() != yaml) attsim::fuzz::fail("toYaml() does not load back to itself");
  } catch (const attsim::ScenarioError&) {
    // The documented failure: one line naming the file and key, exit 2.
  }
  return 0;
}
