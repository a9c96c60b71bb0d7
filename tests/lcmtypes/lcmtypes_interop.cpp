// C++ side of the Java interop tests (tests/lcmtypes/CMakeLists.txt registers them).
//   lcmtypes_interop write DIR    DIR/fingerprints.txt: "attsim.<type> <16 hex digits>" for every
//                                 type generated from lcmtypes/*.lcm (what the Java type-database
//                                 check compares with); DIR/<sample>.bin + DIR/<sample>.txt:
//                                 encoded samples and their field dumps (field_dump.hpp format)
//   lcmtypes_interop verify DIR   decodes DIR/<sample>_java.bin (written by CppJavaRoundTrip.java)
//                                 with decodeChecked and compares every field with the sample
// Exit code 0 when everything matched, 1 otherwise (the reason on stderr).
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "all_lcm_types.hpp"
#include "field_dump.hpp"
#include "sample_messages.hpp"

namespace {

using attsim::test::dumpText;
using attsim::test::makeSample;

bool writeFile(const std::string& path, const void* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) std::fprintf(stderr, "cannot write %s\n", path.c_str());
  return static_cast<bool>(out);
}

bool readFile(const std::string& path, std::vector<std::uint8_t>& bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    return false;
  }
  bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}

// The samples the Java side decodes: attitude_truth_t with 3 and with 0 wheels (variable arrays),
// heartbeat_t with a multi-byte UTF-8 note.
template <class Fn>
bool forEachSample(Fn&& fn) {
  return fn("truth_3_wheels", makeSample<attsim::attitude_truth_t>(2)) &&
         fn("truth_0_wheels", makeSample<attsim::attitude_truth_t>(0)) &&
         fn("heartbeat_utf8", makeSample<attsim::heartbeat_t>(0));
}

bool writeAll(const std::string& dir) {
  std::string fingerprints;
  char line[160];
#define ATTSIM_PRINT_FINGERPRINT(T)                                                        \
  std::snprintf(line, sizeof line, "attsim.%s %016" PRIx64 "\n", attsim::T::getTypeName(), \
                static_cast<std::uint64_t>(attsim::T::getHash()));                         \
  fingerprints += line;
  ATTSIM_FOR_EACH_LCM_FILE_TYPE(ATTSIM_PRINT_FINGERPRINT)
#undef ATTSIM_PRINT_FINGERPRINT
  if (!writeFile(dir + "/fingerprints.txt", fingerprints.data(), fingerprints.size())) return false;

  return forEachSample([&](const char* name, const auto& msg) {
    std::vector<std::uint8_t> bytes;
    std::string why;
    if (!attsim::encodeChecked(msg, bytes, &why, attsim::CheckLevel::kContract)) {
      std::fprintf(stderr, "%s: %s\n", name, why.c_str());
      return false;
    }
    const std::string dump = dumpText(msg);
    return writeFile(dir + "/" + name + ".bin", bytes.data(), bytes.size()) &&
           writeFile(dir + "/" + name + ".txt", dump.data(), dump.size());
  });
}

bool verifyAll(const std::string& dir) {
  return forEachSample([&](const char* name, const auto& expected) {
    using Message = std::decay_t<decltype(expected)>;
    std::vector<std::uint8_t> bytes;
    if (!readFile(dir + "/" + name + "_java.bin", bytes)) return false;
    Message decoded{};
    const attsim::DecodeResult result = attsim::decodeChecked(
        bytes.data(), static_cast<int>(bytes.size()), decoded, attsim::CheckLevel::kContract);
    if (!result.ok()) {
      std::fprintf(stderr, "%s_java.bin: %s: %s\n", name, attsim::toString(result.status),
                   result.detail.c_str());
      return false;
    }
    if (dumpText(decoded) != dumpText(expected)) {
      std::fprintf(stderr, "%s_java.bin: fields differ from the C++ sample\n", name);
      return false;
    }
    std::printf("%s: C++ decoded Java's encoding, %zu bytes, all fields equal\n", name,
                bytes.size());
    return true;
  });
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s write|verify DIR\n", argv[0]);
    return 2;
  }
  const std::string mode = argv[1], dir = argv[2];
  if (mode == "write") return writeAll(dir) ? 0 : 1;
  if (mode == "verify") return verifyAll(dir) ? 0 : 1;
  std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
  return 2;
}
