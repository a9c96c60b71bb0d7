// Shared by the tests that start `attsim` as a child process (run_command_test,
// run_multicraft_test): a fresh work directory per test, the child started with its output in
// files, its exit waited for with a timeout (tests/support/child_process.hpp), the run
// directory's summary and log payloads read. Header only: each test binary includes it once.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tests/support/child_process.hpp"

namespace attsim_test {

namespace fs = std::filesystem;

inline nlohmann::json readSummary(const fs::path& run_dir) {
  return nlohmann::json::parse(readFile(run_dir / "summary.json"));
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
class AttsimRunTest : public WorkDirTest {
 protected:
  // work_prefix names the work directory; run_timeout_s bounds runAttsim.
  AttsimRunTest(std::string work_prefix, double run_timeout_s)
      : WorkDirTest(std::move(work_prefix)), run_timeout_s_(run_timeout_s) {}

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
    return startChild(all, work_ / (tag + ".stdout"), work_ / (tag + ".stderr"), env);
  }

  int runAttsim(const std::vector<std::string>& args, const std::string& tag = "attsim",
                const std::vector<std::string>& env = {}) {
    return waitExit(startAttsim(args, tag, env), run_timeout_s_);
  }

  // What the child of that tag wrote, stdout then stderr.
  std::string output(const std::string& tag = "attsim") const {
    return readFile(work_ / (tag + ".stdout")) + readFile(work_ / (tag + ".stderr"));
  }

 private:
  double run_timeout_s_;
};

}  // namespace attsim_test
