// Helpers for the logger tests: temporary directories and encoded messages.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace attsim::logger::testing {

inline std::string makeTempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "attsim_logger_XXXXXX").string();
  const char* dir = ::mkdtemp(pattern.data());
  EXPECT_NE(dir, nullptr);
  return pattern;
}

template <class T>
std::vector<std::uint8_t> encodeMessage(const T& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace attsim::logger::testing
