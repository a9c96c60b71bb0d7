// Flattens an attsim message into (path, value, encoded bytes) leaves with attsim::visitFields.
// Doubles are written as their raw 64-bit pattern in hex and strings as their bytes in hex, so two
// dumps are equal exactly when the fields are bit-identical (NaN payloads and -0.0 included); the
// Java side of the interop tests writes the same format by hand.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/message_checks.hpp"

namespace attsim::test {

struct FieldLeaf {
  std::string path;
  std::string value;
  int encoded_bytes = 0;  // bytes this leaf takes in the LCM encoding
};

inline std::string hexBits(double x) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(bits));
  return text;
}

inline std::string hexBytes(const std::string& s) {
  std::string out;
  char byte[3];
  for (unsigned char c : s) {
    std::snprintf(byte, sizeof byte, "%02x", c);
    out += byte;
  }
  return out;
}

class FieldFlattener {
 public:
  void beginStruct(const char* name) { prefixes_.push_back(prefix() + name + "."); }
  void endStruct() { prefixes_.pop_back(); }

  void value(const char* name, const std::int8_t& x) { add(name, std::to_string(x), 1); }
  void value(const char* name, const std::int32_t& x) { add(name, std::to_string(x), 4); }
  void value(const char* name, const std::int64_t& x) { add(name, std::to_string(x), 8); }
  void value(const char* name, const double& x) { add(name, hexBits(x), 8); }
  // LCM strings: int32 length including the '\0', then the bytes and the '\0'.
  void value(const char* name, const std::string& x) {
    add(name, hexBytes(x), 4 + static_cast<int>(x.size()) + 1);
  }
  void array(const char* name, const double* x, int n) {
    for (int i = 0; i < n; ++i) add(indexed(name, i), hexBits(x[i]), 8);
  }
  void vector(const char* name, const std::vector<double>& x, const char* /*length_name*/,
              int /*declared_length*/) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      add(indexed(name, static_cast<int>(i)), hexBits(x[i]), 8);
    }
  }

  const std::vector<FieldLeaf>& leaves() const { return leaves_; }

 private:
  std::string prefix() const { return prefixes_.empty() ? std::string() : prefixes_.back(); }
  static std::string indexed(const char* name, int i) {
    return std::string(name) + "[" + std::to_string(i) + "]";
  }
  void add(const std::string& name, std::string value, int bytes) {
    leaves_.push_back({prefix() + name, std::move(value), bytes});
  }

  std::vector<std::string> prefixes_;
  std::vector<FieldLeaf> leaves_;
};

template <class T>
std::vector<FieldLeaf> flatten(const T& msg) {
  FieldFlattener flattener;
  visitFields(msg, flattener);
  return flattener.leaves();
}

// "path=value\n" per leaf: the format the Java interop check writes too.
template <class T>
std::string dumpText(const T& msg) {
  std::string text;
  for (const FieldLeaf& leaf : flatten(msg)) text += leaf.path + "=" + leaf.value + "\n";
  return text;
}

// LCM encoding size implied by the visited fields: the 8-byte fingerprint plus every leaf.
template <class T>
int encodedSizeFromFields(const T& msg) {
  int size = 8;
  for (const FieldLeaf& leaf : flatten(msg)) size += leaf.encoded_bytes;
  return size;
}

}  // namespace attsim::test
