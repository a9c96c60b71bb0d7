// A fresh, uniquely named directory TMP/<prefix>XXXXXX for a test's files (mkdtemp). Not named by
// the pid: under scripts/netns-run every test is the same pid of its own PID namespace while /tmp
// is the host's, so two suites running the same case at once (two build trees on one machine)
// shared one pid-named path, and one's clean-up deleted the other's files.
#pragma once

#include <stdlib.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace attsim_test {

// Throws std::runtime_error (naming the path and the error) if it cannot be created.
inline std::filesystem::path freshTempDir(const std::string& prefix) {
  std::string templ = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
  if (::mkdtemp(templ.data()) == nullptr) {
    throw std::runtime_error("mkdtemp " + templ + ": " + std::strerror(errno));
  }
  return templ;
}

}  // namespace attsim_test
