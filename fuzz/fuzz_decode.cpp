// libFuzzer target: the decodeChecked() path of every attsim message type (core/message_checks),
// which every process and tool runs on each datagram before using it, plus the logger's header
// peek and the export's flattening of any payload.
//
// Input: byte 0 selects the type (and whether its fingerprint is put in front), the rest is the
// payload. Properties (a violation aborts):
//  - nothing throws, nothing reads out of bounds (AddressSanitizer), no undefined behaviour;
//  - a payload accepted at kStructure re-encodes (encodeChecked succeeds) to bytes that decode
//    to a message that encodes to the same bytes again (a decode/encode fixed point);
//  - kContract never accepts what kStructure rejects;
//  - firstInvalidField() of an accepted message is empty, and a rejection names a reason.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/message_checks.hpp"
#include "fuzz/fuzz_common.hpp"
#include "logger/log_event_format.hpp"
#include "logger/message_flattening.hpp"

namespace {
using namespace attsim;

template <class T>
void exercise(const std::vector<std::uint8_t>& bytes) {
  const int size = static_cast<int>(bytes.size());
  T structural{};
  const DecodeResult s = decodeChecked(bytes.data(), size, structural, CheckLevel::kStructure);
  T contract{};
  const DecodeResult c = decodeChecked(bytes.data(), size, contract, CheckLevel::kContract);
  if (!s.ok() && c.ok()) fuzz::fail("kContract accepted what kStructure rejected");
  if (!s.ok() && s.detail.empty()) fuzz::fail("a rejection without a reason");
  if (s.ok()) {
    if (!firstInvalidField(structural).empty()) fuzz::fail("accepted message has invalid field");
    std::vector<std::uint8_t> once;
    std::string why;
    if (!encodeChecked(structural, once, &why)) fuzz::fail("accepted message does not re-encode");
    T again{};
    if (!decodeChecked(once.data(), static_cast<int>(once.size()), again).ok()) {
      fuzz::fail("re-encoded message does not decode");
    }
    std::vector<std::uint8_t> twice;
    if (!encodeChecked(again, twice) || twice != once) fuzz::fail("decode/encode not a fixed point");
  }
  logger::PayloadHeader header;
  (void)logger::peekAttsimHeader(bytes.data(), bytes.size(), &header);
  logger::FlatMessage flat;
  std::string error;
  const bool flattened = logger::flattenAttsimPayload(bytes.data(), bytes.size(), &flat, &error);
  if (flattened && flat.paths.size() != flat.values.size()) fuzz::fail("flattening: paths != values");
  if (s.ok() && !flattened) fuzz::fail("a valid message the export cannot flatten");
}

template <class T>
void dispatch(bool prefix, const std::uint8_t* data, std::size_t size) {
  if (prefix) {
    exercise<T>(fuzz::withFingerprint<T>(data, size));
  } else {
    exercise<T>(std::vector<std::uint8_t>(data, data + size));
  }
}

using Dispatch = void (*)(bool, const std::uint8_t*, std::size_t);
#define ATTSIM_FUZZ_ENTRY(T) &dispatch<T>,
constexpr Dispatch kTypes[] = {ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_FUZZ_ENTRY)};
#undef ATTSIM_FUZZ_ENTRY
constexpr std::size_t kTypeCount = sizeof(kTypes) / sizeof(kTypes[0]);
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t selector = data[0];
  // Low bits: the type; top bit: put its fingerprint in front (most inputs) or not.
  kTypes[(selector & 0x7f) % kTypeCount]((selector & 0x80) == 0, data + 1, size - 1);
  return 0;
}
