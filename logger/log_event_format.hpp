// What the logger and the log tools read from a raw LCM payload without decoding it.
//
// Every attsim message is encoded by lcm-gen as: 8-byte big-endian fingerprint of the outer type,
// then its fields in .lcm order. header_t is the first field of every attsim message and a nested
// struct is encoded without its own fingerprint, so bytes 8..39 are header.utime, sim_utime, seq,
// publisher_id as big-endian int64 (pinned against the generated code in
// tests/logger/log_event_format_test.cpp). header_t itself is never published alone.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace attsim::logger {

// Bytes of the fingerprint plus the four int64 header fields.
inline constexpr std::size_t kAttsimHeaderPrefixBytes = 8 + 4 * 8;

struct PayloadHeader {
  std::int64_t fingerprint = 0;   // [-] lcm-gen type hash (getHash())
  std::int64_t utime = 0;         // [us since Unix epoch] header.utime
  std::int64_t sim_utime = 0;     // [us since scenario start] header.sim_utime
  std::int64_t seq = 0;           // [-] header.seq
  std::int64_t publisher_id = 0;  // [-] header.publisher_id
};

// Reads the fingerprint and, when it is a known attsim message type, the header fields.
// False when the payload is too short or its fingerprint is not an attsim message type.
bool peekAttsimHeader(const void* data, std::size_t size, PayloadHeader* out);

// "attsim.gyro_t" for a known attsim fingerprint, "" otherwise.
std::string attsimTypeName(std::int64_t fingerprint);

// True for the types published on a fixed simulation-time schedule (truth, sensors, controller
// outputs): the ones that say how far in simulation time a log is complete. Heartbeats, resend
// requests, commands, run control, progress and scenario events are not.
bool isScheduledType(std::int64_t fingerprint);

// The 8-byte fingerprint (any LCM type), false if the payload is shorter.
bool peekFingerprint(const void* data, std::size_t size, std::int64_t* fingerprint);

}  // namespace attsim::logger
