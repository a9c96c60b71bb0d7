// Shared helpers of the libFuzzer targets (fuzz/README.md).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace attsim::fuzz {

// A failed property: print it and abort, which libFuzzer reports as a crash (with the input).
[[noreturn]] inline void fail(const char* what) {
  std::fprintf(stderr, "attsim fuzz property violated: %s\n", what);
  std::abort();
}

// `body` with T's 8-byte big-endian fingerprint in front: lets the fuzzer reach the field decode
// of T instead of spending its time on random fingerprints (those are tried too, unprefixed).
template <class T>
std::vector<std::uint8_t> withFingerprint(const std::uint8_t* body, std::size_t size) {
  std::vector<std::uint8_t> bytes(8 + size);
  const auto hash = static_cast<std::uint64_t>(T::getHash());
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<std::uint8_t>(hash >> (56 - 8 * i));
  if (size > 0) std::memcpy(bytes.data() + 8, body, size);
  return bytes;
}

}  // namespace attsim::fuzz
