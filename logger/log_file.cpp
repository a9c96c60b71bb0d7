#include "logger/log_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>

namespace attsim::logger {
namespace {
bool fileExists(const std::string& path) {
  struct stat info {};
  return ::stat(path.c_str(), &info) == 0 && S_ISREG(info.st_mode);
}
}  // namespace

std::string logPartPath(const std::string& path, int part) {
  return part == 0 ? path : path + "." + std::to_string(part);
}

std::vector<std::string> logPartPaths(const std::string& path) {
  std::vector<std::string> parts;
  for (int part = 0; fileExists(logPartPath(path, part)); ++part) {
    parts.push_back(logPartPath(path, part));
  }
  return parts;
}

LogFileWriter::LogFileWriter(std::string path, std::int64_t split_bytes, bool new_segment)
    : path_(std::move(path)), split_bytes_(split_bytes) {
  openPart(new_segment ? static_cast<int>(logPartPaths(path_).size()) : 0);
}

LogFileWriter::~LogFileWriter() {
  close();
}

void LogFileWriter::openPart(int part) {
  part_ = part;
  current_path_ = logPartPath(path_, part);
  file_ = std::make_unique<lcm::LogFile>(current_path_, "w");
  if (!file_->good()) {
    file_.reset();
    throw std::runtime_error("cannot create event log " + current_path_);
  }
  part_bytes_ = 0;
}

void LogFileWriter::write(const std::string& channel, const void* data, std::int64_t size,
                          std::int64_t timestamp_utime) {
  if (!file_) throw std::runtime_error("event log " + current_path_ + " is closed");
  const std::int64_t event_bytes =
      kEventOverheadBytes + static_cast<std::int64_t>(channel.size()) + size;
  if (split_bytes_ > 0 && part_bytes_ > 0 && part_bytes_ + event_bytes > split_bytes_) {
    file_.reset();  // closes (and flushes) the finished part
    openPart(part_ + 1);
  }
  lcm::LogEvent event;
  event.eventnum = 0;  // lcm_eventlog_write_event numbers events itself
  event.timestamp = timestamp_utime;
  event.channel = channel;
  event.datalen = static_cast<std::int32_t>(size);
  event.data = const_cast<void*>(data);  // LogFile's API is not const-correct; it only reads
  if (file_->writeEvent(&event) != 0) {
    // errno from the failed fwrite, e.g. "No space left on device" (the logger reports it).
    const int error = errno;
    throw std::runtime_error("write error on event log " + current_path_ + ": " +
                             std::strerror(error));
  }
  part_bytes_ += event_bytes;
  bytes_written_ += event_bytes;
  ++events_written_;
}

void LogFileWriter::flush() {
  if (file_ && std::fflush(file_->getFilePtr()) != 0) {
    const int error = errno;
    throw std::runtime_error("flush error on event log " + current_path_ + ": " +
                             std::strerror(error));
  }
}

void LogFileWriter::close() {
  file_.reset();
}

LogFileReader::LogFileReader(const std::string& path) : parts_(logPartPaths(path)) {
  if (parts_.empty()) throw std::runtime_error("no event log at " + path);
}

LogFileReader::~LogFileReader() = default;

bool LogFileReader::next(LoggedEvent* event) {
  while (index_ < parts_.size()) {
    if (!file_) {
      file_ = std::make_unique<lcm::LogFile>(parts_[index_], "r");
      if (!file_->good()) throw std::runtime_error("cannot read event log " + parts_[index_]);
    }
    const lcm::LogEvent* logged = file_->readNextEvent();
    if (logged != nullptr) {
      event->part = static_cast<int>(index_);
      event->eventnum = logged->eventnum;
      event->timestamp = logged->timestamp;
      event->channel = logged->channel;
      const auto* bytes = static_cast<const std::uint8_t*>(logged->data);
      event->data.assign(bytes, bytes + logged->datalen);
      return true;
    }
    file_.reset();
    ++index_;
  }
  return false;
}

}  // namespace attsim::logger
