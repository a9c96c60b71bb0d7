// Writing and reading LCM event logs (the standard format lcm-logger and lcm-logplayer use,
// through lcm::LogFile), with size-based splitting: parts are named LOG, LOG.1, LOG.2, ...
// Each part is a complete event log of its own (lcm-logplayer plays any part); the readers here
// read all parts in order. No LCM transport.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lcm {
class LogFile;
}

namespace attsim::logger {

// Bytes an event takes in the file besides channel and payload: sync word (4), event number (8),
// timestamp (8), channel length (4), data length (4).
inline constexpr std::int64_t kEventOverheadBytes = 28;

// LOG, LOG.1, ... that exist, in order (LOG.k is looked for only while LOG.(k-1) exists).
std::vector<std::string> logPartPaths(const std::string& path);
// Name of part k (0 = path itself).
std::string logPartPath(const std::string& path, int part);

class LogFileWriter {
 public:
  // split_bytes <= 0: one file. Throws std::runtime_error if the file cannot be created.
  // new_segment: keep the parts already there (a restarted logger) and start at the first free
  // part index, so the earlier recording survives and readers see both, with the gap between.
  LogFileWriter(std::string path, std::int64_t split_bytes, bool new_segment = false);
  ~LogFileWriter();
  LogFileWriter(const LogFileWriter&) = delete;
  LogFileWriter& operator=(const LogFileWriter&) = delete;

  // Appends one event; starts a new part first when this one would exceed split_bytes (a part
  // always holds at least one event). Throws std::runtime_error on a write error.
  void write(const std::string& channel, const void* data, std::int64_t size,
             std::int64_t timestamp_utime);
  // Hands buffered events to the kernel (fflush): they survive a kill -9 of this process.
  void flush();
  void close();

  std::int64_t eventsWritten() const { return events_written_; }
  std::int64_t bytesWritten() const { return bytes_written_; }  // all parts
  int partCount() const { return part_ + 1; }
  const std::string& currentPartPath() const { return current_path_; }

 private:
  void openPart(int part);
  std::string path_;
  std::int64_t split_bytes_;
  std::unique_ptr<lcm::LogFile> file_;
  int part_ = 0;
  std::string current_path_;
  std::int64_t part_bytes_ = 0;
  std::int64_t events_written_ = 0;
  std::int64_t bytes_written_ = 0;
};

struct LoggedEvent {
  int part = 0;                // [-] part index the event came from
  std::int64_t eventnum = 0;   // [-] as stored
  std::int64_t timestamp = 0;  // [us since Unix epoch] receive time stored by the logger
  std::string channel;
  std::vector<std::uint8_t> data;  // payload, unchanged
};

// Reads every part of a (possibly split) log in order. A truncated last event (kill -9 during a
// write) ends the part, as in lcm-logplayer.
class LogFileReader {
 public:
  // Throws std::runtime_error if path cannot be opened.
  explicit LogFileReader(const std::string& path);
  ~LogFileReader();
  LogFileReader(const LogFileReader&) = delete;
  LogFileReader& operator=(const LogFileReader&) = delete;

  // False at the end of the last part.
  bool next(LoggedEvent* event);
  const std::vector<std::string>& parts() const { return parts_; }

 private:
  std::vector<std::string> parts_;
  std::size_t index_ = 0;
  std::unique_ptr<lcm::LogFile> file_;
};

}  // namespace attsim::logger
