#include "logger/log_event_format.hpp"

#include "core/message_checks.hpp"

namespace attsim::logger {
namespace {

std::int64_t readBigEndian64(const std::uint8_t* bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];
  return static_cast<std::int64_t>(value);
}

}  // namespace

bool peekFingerprint(const void* data, std::size_t size, std::int64_t* fingerprint) {
  if (data == nullptr || size < 8) return false;
  *fingerprint = readBigEndian64(static_cast<const std::uint8_t*>(data));
  return true;
}

std::string attsimTypeName(std::int64_t fingerprint) {
#define ATTSIM_TYPE_NAME_CASE(T) \
  if (fingerprint == T::getHash()) return std::string("attsim.") + #T;
  ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_TYPE_NAME_CASE)
#undef ATTSIM_TYPE_NAME_CASE
  return std::string();
}

bool isScheduledType(std::int64_t fingerprint) {
  return fingerprint == attitude_truth_t::getHash() || fingerprint == gyro_t::getHash() ||
         fingerprint == star_tracker_t::getHash() || fingerprint == actuator_command_t::getHash() ||
         fingerprint == attitude_estimate_t::getHash() ||
         fingerprint == attitude_reference_t::getHash();
}

bool peekAttsimHeader(const void* data, std::size_t size, PayloadHeader* out) {
  std::int64_t fingerprint = 0;
  if (size < kAttsimHeaderPrefixBytes || !peekFingerprint(data, size, &fingerprint)) return false;
  // header_t alone has no header field: its bytes 8.. are its own utime etc., but it is never
  // published on its own, so it is not treated as a message with a header.
  if (fingerprint == header_t::getHash() || attsimTypeName(fingerprint).empty()) return false;
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  out->fingerprint = fingerprint;
  out->utime = readBigEndian64(bytes + 8);
  out->sim_utime = readBigEndian64(bytes + 16);
  out->seq = readBigEndian64(bytes + 24);
  out->publisher_id = readBigEndian64(bytes + 32);
  return true;
}

}  // namespace attsim::logger
