// Any attsim message payload -> flattened (field path, text value) pairs, by fingerprint, using
// the field visitor of core/message_checks.hpp. Paths as DESIGN.md §5: "header.sim_utime",
// "q_ib[0]", "wheel_speed[2]". Doubles are printed with 17 significant digits, which reads back
// as the same double (IEEE 754 binary64 needs at most 17), so an export loses nothing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace attsim::logger {

struct FlatMessage {
  std::string type_name;            // "attsim.gyro_t"
  std::vector<std::string> paths;   // field paths in .lcm order
  std::vector<std::string> values;  // same length; strings unquoted (CSV quoting is the writer's)
};

// False (with *error) when the fingerprint is not an attsim type or the payload does not decode
// exactly (truncated, trailing bytes, impossible lengths). Content is not judged: NaN is "nan".
bool flattenAttsimPayload(const void* data, std::size_t size, FlatMessage* out, std::string* error);

// %.17g of value.
std::string formatDoubleRoundTrip(double value);

}  // namespace attsim::logger
