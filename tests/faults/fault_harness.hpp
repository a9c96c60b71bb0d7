// Shared helpers of the faults-a cases (process death, lossy bus, across hosts): start `attsim
// run` as a real process tree, watch simulation time on the bus, SIGKILL one component at a
// chosen sim time, read the run's log (every part) back as decoded truth. The child-process and
// work-directory helpers are tests/support/child_process.hpp's. Each case runs in its own private
// network namespace (CTest: scripts/netns-run), so the LCM default URL is private to it.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "attsim/attitude_truth_t.hpp"
#include "logger/log_file.hpp"
#include "tests/support/child_process.hpp"

namespace attsim::faults {

namespace fs = std::filesystem;

using attsim_test::findProcess;
using attsim_test::readFile;
using attsim_test::waitExit;
using attsim_test::WorkDirTest;

// The last max_bytes of the file at path (all of it if shorter).
inline std::string fileTail(const fs::path& path, std::size_t max_bytes) {
  const std::string text = readFile(path);
  return text.size() <= max_bytes ? text : "..." + text.substr(text.size() - max_bytes);
}

// What is in dir (names, sizes), one level deep; "(missing)" when dir does not exist.
inline std::string listDir(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return "  (missing)\n";
  std::string out;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    out += "  " + entry.path().filename().string();
    std::error_code size_ec;
    if (entry.is_regular_file(size_ec)) {
      out += " (" + std::to_string(entry.file_size(size_ec)) + " B)";
    } else if (entry.is_directory(size_ec)) {
      out += "/";
    }
    out += "\n";
  }
  return out.empty() ? "  (empty)\n" : out;
}

// RUN_DIR/summary.json as a JSON object. When it is missing, empty or does not parse, the test
// fails saying what was found (exists, size, the first bytes, the run directory's files, the tail
// of the launcher's stderr at launcher_stderr) and an empty object is returned, so the caller's
// value() checks fail as such instead of throwing on a discarded value.
inline nlohmann::json readSummary(const fs::path& run_dir, const fs::path& launcher_stderr) {
  const fs::path path = run_dir / "summary.json";
  std::ifstream in(path);
  nlohmann::json s = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!s.is_discarded() && s.is_object()) return s;
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  std::string what = path.string() + (exists ? " does not parse as a JSON object" : " is missing");
  if (exists) {
    const std::string text = readFile(path);
    what += " (" + std::to_string(text.size()) + " B; first bytes: \"" + text.substr(0, 200) + "\")";
  }
  ADD_FAILURE() << what << "\nwork directory " << run_dir.parent_path().string() << ":\n"
                << listDir(run_dir.parent_path()) << "run directory " << run_dir.string()
                << ":\n"
                << listDir(run_dir) << "launcher stderr (" << launcher_stderr.string()
                << ") tail:\n"
                << fileTail(launcher_stderr, 2000);
  return nlohmann::json::object();
}

#ifdef ATTSIM_BINARY
// Starts `attsim ARGS...` with stdout/stderr in DIR/attsim.{stdout,stderr}.
inline pid_t startAttsim(const std::vector<std::string>& args, const fs::path& dir) {
  std::vector<std::string> all{ATTSIM_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  return attsim_test::startChild(all, dir / "attsim.stdout", dir / "attsim.stderr");
}
#endif

struct TruthRecord {
  std::int64_t sim_utime = 0;
  std::int64_t publisher_id = 0;
  int part = 0;                       // log segment it was read from
  attitude_truth_t msg;
  std::vector<std::uint8_t> payload;  // with header utime, seq and publisher_id zeroed
};

// Payload with header utime, seq and publisher_id zeroed (the deterministic bytes; layout: 8-byte
// fingerprint, then header_t utime, sim_utime, seq, publisher_id).
inline std::vector<std::uint8_t> deterministicBytes(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> payload(data, data + size);
  if (payload.size() < 40) return payload;
  std::fill(payload.begin() + 8, payload.begin() + 16, std::uint8_t{0});
  std::fill(payload.begin() + 24, payload.begin() + 40, std::uint8_t{0});
  return payload;
}

// Follows ATT_TRUTH on the namespace's bus (LCM's default URL, as `attsim run` uses).
class SimTimeWatch {
 public:
  SimTimeWatch() : thread_([this] { loop(); }) {}
  ~SimTimeWatch() {
    stop_ = true;
    thread_.join();
  }
  std::int64_t simUtime() const { return sim_utime_.load(); }
  // Every truth message heard (a passive listener: a lost datagram is simply absent).
  std::vector<TruthRecord> heard() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return heard_;
  }
  // True once sim time reached t_us (within timeout_s of wall time).
  bool waitFor(std::int64_t t_us, double timeout_s) const {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (simUtime() < t_us) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
  }

 private:
  void loop() {
    lcm::LCM lcm;
    if (!lcm.good()) return;
    lcm.subscribeFunction("ATT_TRUTH", &SimTimeWatch::onTruth, this);
    while (!stop_) lcm.handleTimeout(50);
  }
  static void onTruth(const lcm::ReceiveBuffer* rbuf, const std::string&, SimTimeWatch* self) {
    attitude_truth_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    {
      TruthRecord r;
      r.sim_utime = msg.header.sim_utime;
      r.publisher_id = msg.header.publisher_id;
      r.msg = msg;
      r.payload = deterministicBytes(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
      std::lock_guard<std::mutex> lock(self->mutex_);
      self->heard_.push_back(std::move(r));
    }
    std::int64_t seen = self->sim_utime_.load();
    while (msg.header.sim_utime > seen &&
           !self->sim_utime_.compare_exchange_weak(seen, msg.header.sim_utime)) {
    }
  }
  std::atomic<std::int64_t> sim_utime_{-1};
  mutable std::mutex mutex_;
  std::vector<TruthRecord> heard_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Every ATT_TRUTH event of every part of the log at path, in log order.
inline std::vector<TruthRecord> readTruth(const fs::path& log_path) {
  std::vector<TruthRecord> out;
  logger::LogFileReader reader(log_path.string());
  logger::LoggedEvent event;
  while (reader.next(&event)) {
    if (event.channel != "ATT_TRUTH") continue;
    TruthRecord r;
    if (r.msg.decode(event.data.data(), 0, static_cast<int>(event.data.size())) < 0) continue;
    r.sim_utime = r.msg.header.sim_utime;
    r.publisher_id = r.msg.header.publisher_id;
    r.part = event.part;
    if (event.data.size() < 40) continue;
    r.payload = deterministicBytes(event.data.data(), event.data.size());
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace attsim::faults
