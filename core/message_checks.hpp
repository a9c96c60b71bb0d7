// Checks on attsim LCM messages before publishing and after decoding (DESIGN.md §3).
//
// Why this exists: the C++ code lcm-gen 1.3.1 generates trusts its input.
//  - encode() copies `num_wheels` doubles from `wheel_speed[0]` whatever wheel_speed.size() is:
//    a short vector is read out of bounds, a long one is silently cut.
//  - encode() writes strings with strlen() but getEncodedSize() counts std::string::size(), so a
//    string with an embedded '\0' is cut and lcm::LCM::publish() sends trailing garbage bytes.
//  - decode() calls vector::resize(num_wheels) on a negative count (and string::assign(len - 1) on
//  a
//    zero or negative string length), which throws std::length_error out of the LCM callback.
//  - decode() leaves the vectors alone when num_wheels is 0, so decoding into a reused object
//    keeps the previous message's wheels.
// encodeChecked() and decodeChecked() below close these holes; firstInvalidField() names the field
// at fault for logs ("wheel_speed: size 3 != num_wheels 4", "q_ib[2]: not finite (nan)").
//
// No LCM transport here: only the generated types (target attsim_message_checks).
#pragma once

#include <cstdint>
#include <exception>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "attsim/actuator_command_t.hpp"
#include "attsim/attitude_estimate_t.hpp"
#include "attsim/attitude_reference_t.hpp"
#include "attsim/attitude_truth_t.hpp"
#include "attsim/gyro_t.hpp"
#include "attsim/header_t.hpp"
#include "attsim/heartbeat_t.hpp"
#include "attsim/log_progress_t.hpp"
#include "attsim/resend_request_t.hpp"
#include "attsim/scenario_t.hpp"
#include "attsim/sim_command_t.hpp"
#include "attsim/sim_control_t.hpp"
#include "attsim/star_tracker_t.hpp"

// X-macro over every message type of lcmtypes/ (header_t included): one place to extend when a
// .lcm file is added (tests/lcmtypes checks that this list and the .lcm files agree).
#define ATTSIM_FOR_EACH_MESSAGE_TYPE(X) \
  X(header_t)                           \
  X(attitude_truth_t)                   \
  X(gyro_t)                             \
  X(star_tracker_t)                     \
  X(actuator_command_t)                 \
  X(attitude_estimate_t)                \
  X(attitude_reference_t)               \
  X(sim_command_t)                      \
  X(sim_control_t)                      \
  X(resend_request_t)                   \
  X(log_progress_t)                     \
  X(scenario_t)                         \
  X(heartbeat_t)

namespace attsim {

// ---------------------------------------------------------------------------------------------
// Field reflection. visitFields(msg, v) calls, for every field in .lcm declaration order:
//   v.beginStruct(name) ... v.endStruct()          a nested struct (header)
//   v.value(name, x)                               x: int8_t (also LCM boolean), int32_t, int64_t,
//                                                     double or std::string, by const reference
//   v.array(name, const double* x, int n)          a fixed-size double array
//   v.vector(name, const std::vector<double>& x, const char* length_name, int declared_length)
// Names are the .lcm names; constants are not fields. Flattened paths ("header.seq", "q_ib[3]",
// "wheel_speed[2]") are what attsim export uses as CSV columns.

template <class V>
void visitFields(const header_t& m, V& v) {
  v.value("utime", m.utime);
  v.value("sim_utime", m.sim_utime);
  v.value("seq", m.seq);
  v.value("publisher_id", m.publisher_id);
}

template <class V>
void visitHeader(const header_t& m, V& v) {
  v.beginStruct("header");
  visitFields(m, v);
  v.endStruct();
}

template <class V>
void visitFields(const attitude_truth_t& m, V& v) {
  visitHeader(m.header, v);
  v.array("q_ib", m.q_ib, 4);
  v.array("omega_b", m.omega_b, 3);
  v.array("alpha_b", m.alpha_b, 3);
  v.array("torque_control_b", m.torque_control_b, 3);
  v.array("torque_disturbance_b", m.torque_disturbance_b, 3);
  v.value("num_wheels", m.num_wheels);
  v.vector("wheel_speed", m.wheel_speed, "num_wheels", m.num_wheels);
  v.vector("wheel_torque", m.wheel_torque, "num_wheels", m.num_wheels);
  v.array("h_total_i", m.h_total_i, 3);
  v.value("kinetic_energy", m.kinetic_energy);
  v.array("theta_b", m.theta_b, 3);
  v.array("position_i", m.position_i, 3);
}

template <class V>
void visitFields(const gyro_t& m, V& v) {
  visitHeader(m.header, v);
  v.array("omega_b", m.omega_b, 3);
  v.array("delta_theta_b", m.delta_theta_b, 3);
  v.value("interval_s", m.interval_s);
  v.value("valid", m.valid);
  v.value("status", m.status);
}

template <class V>
void visitFields(const star_tracker_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("exposure_sim_utime", m.exposure_sim_utime);
  v.array("q_ib", m.q_ib, 4);
  v.array("q_bs", m.q_bs, 4);
  v.value("sigma_cross_rad", m.sigma_cross_rad);
  v.value("sigma_roll_rad", m.sigma_roll_rad);
  v.value("valid", m.valid);
  v.value("status", m.status);
}

template <class V>
void visitFields(const actuator_command_t& m, V& v) {
  visitHeader(m.header, v);
  v.array("torque_b", m.torque_b, 3);
  v.value("num_wheels", m.num_wheels);
  v.vector("wheel_torque", m.wheel_torque, "num_wheels", m.num_wheels);
  v.value("valid_from_sim_utime", m.valid_from_sim_utime);
}

template <class V>
void visitFields(const attitude_estimate_t& m, V& v) {
  visitHeader(m.header, v);
  v.array("q_ib", m.q_ib, 4);
  v.array("omega_b", m.omega_b, 3);
  v.array("gyro_bias_b", m.gyro_bias_b, 3);
  v.array("sigma_att_rad", m.sigma_att_rad, 3);
  v.array("sigma_bias", m.sigma_bias, 3);
  v.array("covariance", m.covariance, 36);
  v.value("state", m.state);
  v.value("rejected_measurements", m.rejected_measurements);
}

template <class V>
void visitFields(const attitude_reference_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("mode", m.mode);
  v.array("q_ib", m.q_ib, 4);
  v.array("omega_b", m.omega_b, 3);
  v.array("alpha_b", m.alpha_b, 3);
  v.value("att_error_rad", m.att_error_rad);
  v.value("rate_error_rad_s", m.rate_error_rad_s);
}

template <class V>
void visitFields(const sim_command_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("target", m.target);
  v.value("verb", m.verb);
  v.array("q_ib", m.q_ib, 4);
  v.array("axis_i", m.axis_i, 3);
  v.value("rate_rad_s", m.rate_rad_s);
  v.value("reference", m.reference);
  v.value("args", m.args);
}

template <class V>
void visitFields(const sim_control_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("action", m.action);
  v.value("step_sim_utime", m.step_sim_utime);
}

template <class V>
void visitFields(const resend_request_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("channel", m.channel);
  v.value("first_seq", m.first_seq);
  v.value("last_seq", m.last_seq);
  v.value("requester", m.requester);
}

template <class V>
void visitFields(const log_progress_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("complete_sim_utime", m.complete_sim_utime);
  v.value("events_written", m.events_written);
  v.value("bytes_written", m.bytes_written);
}

template <class V>
void visitFields(const scenario_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("attsim_version", m.attsim_version);
  v.value("scenario_yaml", m.scenario_yaml);
  v.value("run_id", m.run_id);
}

template <class V>
void visitFields(const heartbeat_t& m, V& v) {
  visitHeader(m.header, v);
  v.value("process", m.process);
  v.value("pid", m.pid);
  v.value("start_utime", m.start_utime);
  v.value("sim_utime", m.sim_utime);
  v.value("rate_hz", m.rate_hz);
  v.value("configured_rate_hz", m.configured_rate_hz);
  v.value("jitter_p99_us", m.jitter_p99_us);
  v.value("jitter_max_us", m.jitter_max_us);
  v.value("msgs_in", m.msgs_in);
  v.value("msgs_out", m.msgs_out);
  v.value("decode_errors", m.decode_errors);
  v.value("rejected", m.rejected);
  v.value("seq_gaps", m.seq_gaps);
  v.value("state", m.state);
  v.value("note", m.note);
}

// ---------------------------------------------------------------------------------------------
// Checks. Each returns on the first problem; an empty string means "no problem".
//
// Structural ("can this be encoded and decoded faithfully, and does it hold numbers?"):
//   every variable-array length is >= 0 and equals its vector's size, every double is finite,
//   every string is valid UTF-8 without '\0' ('\0' breaks the generated encode, see the top of
//   this file; UTF-8 because summary.json needs it (nlohmann::json::dump throws otherwise). LCM
//   itself moves bytes: its 1.3.1 Java code, hence lcm-spy, shows them as Latin-1 characters).
// Contract (structural plus the conventions of DESIGN.md §2-3): published quaternions have unit
//   norm and q4 >= 0 where the message says they are meaningful, enumerations are in range,
//   sigmas and counters are not negative, sequence numbers and simulation times are >= 0.

// Tolerance on | |q| - 1 | for a published attitude quaternion. A quaternion normalised in double
// precision is within ~1e-15; 1e-6 also admits one single-precision normalisation (~1e-7, from
// flight software or hardware in the loop) while still rejecting unnormalised or zero quaternions.
inline constexpr double kUnitQuaternionTolerance = 1e-6;

#define ATTSIM_DECLARE_MESSAGE_CHECKS(T)       \
  bool arraySizesConsistent(const T& msg);     \
  bool allFinite(const T& msg);                \
  std::string firstInvalidField(const T& msg); \
  std::string firstContractViolation(const T& msg);
ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_DECLARE_MESSAGE_CHECKS)
#undef ATTSIM_DECLARE_MESSAGE_CHECKS

namespace detail {
// ATT_TRUTH's contract in two parts (firstContractViolation uses both): the check without text
// that runs on every truth instant, and the checks one after the other that name what failed
// (run only when the first fails). Declared for the test that keeps them equal.
bool truthContractHolds(const attitude_truth_t& m);
std::string truthContractText(const attitude_truth_t& m);
}  // namespace detail

// True when `text` is well-formed UTF-8 (RFC 3629: no overlongs, no surrogates, <= U+10FFFF).
bool isValidUtf8(const std::string& text);

// How strict decodeChecked() is about the content of a message that decoded.
enum class CheckLevel {
  kStructure,  // firstInvalidField(): sizes, finite doubles, strings
  kContract,   // firstContractViolation(): also conventions and ranges
};

enum class DecodeStatus {
  kOk,
  kFingerprintMismatch,  // another type (or another version of this type): count as decode error
  kMalformed,            // truncated, impossible lengths or trailing bytes: count as decode error
  kInvalidContent,       // decoded, but failed the checks: count as rejected (heartbeat_t.rejected)
};

struct DecodeResult {
  DecodeStatus status = DecodeStatus::kMalformed;
  int bytes = -1;      // bytes consumed by decode(), < 0 when decode() failed
  std::string detail;  // empty when kOk, else a one-line reason naming the field

  bool ok() const { return status == DecodeStatus::kOk; }
};

const char* toString(DecodeStatus status);

// ---------------------------------------------------------------------------------------------
// Wire layout check, before the generated decode() runs. LCM 1.3.1's generated decode computes
// `length - 1` in int for every string it reads: a length of INT32_MIN on the wire overflows
// (undefined behaviour; in practice INT32_MAX, a 2 GiB copy from past the end of the datagram,
// a crash). Found by fuzz/fuzz_decode. This walks T's wire layout (the field order of
// visitFields, which is the .lcm order LCM encodes in, after the 8-byte fingerprint) and says
// what is wrong: a string length outside [1, bytes left], a negative or too large array length,
// or a payload too short for the fixed fields. "" when decode() may be called.
namespace detail {
struct WireWalker {
  const unsigned char* data = nullptr;
  int size = 0;
  int pos = 8;  // after the fingerprint
  std::string problem;
  std::vector<std::pair<std::string, std::int64_t>> lengths;  // int8/int32 fields seen, by name

  bool need(std::int64_t bytes, const char* name) {
    if (!problem.empty()) return false;
    if (bytes < 0 || bytes > size - pos) {
      problem = std::string(name) + ": payload too short (truncated or inconsistent lengths)";
      return false;
    }
    return true;
  }
  std::int64_t readBig(int bytes) const {
    std::uint64_t value = 0;
    for (int i = 0; i < bytes; ++i) value = (value << 8) | data[pos + i];
    if (bytes == 4) return static_cast<std::int32_t>(static_cast<std::uint32_t>(value));
    if (bytes == 1) return static_cast<std::int8_t>(static_cast<std::uint8_t>(value));
    return static_cast<std::int64_t>(value);
  }
  void beginStruct(const char*) {}
  void endStruct() {}
  template <class X>
  void value(const char* name, const X&) {
    if constexpr (std::is_same_v<X, std::string>) {
      if (!need(4, name)) return;
      const std::int64_t length = readBig(4);
      pos += 4;
      if (length < 1 || length > size - pos) {
        problem = std::string(name) + ": string length " + std::to_string(length) +
                  " on the wire (" + std::to_string(size - pos) + " bytes left)";
        return;
      }
      pos += static_cast<int>(length);
    } else {
      constexpr int kBytes = static_cast<int>(sizeof(X));
      if (!need(kBytes, name)) return;
      if constexpr (std::is_integral_v<X> && sizeof(X) <= 4) {
        lengths.emplace_back(name, readBig(kBytes));
      }
      pos += kBytes;
    }
  }
  void array(const char* name, const double*, int n) {
    if (need(std::int64_t{8} * n, name)) pos += 8 * n;
  }
  void vector(const char* name, const std::vector<double>&, const char* length_name, int) {
    std::int64_t n = -1;
    for (const auto& [field, value] : lengths) {
      if (field == length_name) n = value;
    }
    if (problem.empty() && n < 0) {
      problem = std::string(name) + ": length " + length_name + " = " + std::to_string(n);
      return;
    }
    if (need(8 * n, name)) pos += static_cast<int>(8 * n);
  }
};
}  // namespace detail

template <class T>
std::string wireLayoutProblem(const void* data, int size) {
  detail::WireWalker walker;
  walker.data = static_cast<const unsigned char*>(data);
  walker.size = size;
  if (data == nullptr || size < 8) return "buffer shorter than the 8-byte fingerprint";
  const T layout{};  // only the field order and names are used
  visitFields(layout, walker);
  return walker.problem;
}

// Big-endian 64-bit fingerprint at the start of an encoded LCM message; false if too short.
bool readFingerprint(const void* data, int size, std::int64_t* fingerprint);

// Decodes a whole LCM payload (as handed to a raw subscriber, lcm::ReceiveBuffer data/data_size)
// into a fresh T, never throws, and writes `out` only when the result is kOk.
template <class T>
DecodeResult decodeChecked(const void* data, int size, T& out,
                           CheckLevel level = CheckLevel::kStructure) {
  DecodeResult result;
  std::int64_t fingerprint = 0;
  if (data == nullptr || !readFingerprint(data, size, &fingerprint)) {
    result.detail = "buffer shorter than the 8-byte fingerprint";
    return result;
  }
  if (fingerprint != T::getHash()) {
    result.status = DecodeStatus::kFingerprintMismatch;
    result.detail = std::string("fingerprint does not match ") + T::getTypeName();
    return result;
  }
  if (std::string problem = wireLayoutProblem<T>(data, size); !problem.empty()) {
    result.detail = std::move(problem);
    return result;
  }
  T fresh{};  // value-initialised: decode() does not clear vectors for a zero length
  try {
    result.bytes = fresh.decode(data, 0, size);
  } catch (const std::exception& error) {
    // The generated decode throws std::length_error on a negative array or string length.
    result.bytes = -1;
    result.detail = std::string("decode threw: ") + error.what();
    return result;
  }
  if (result.bytes < 0) {
    result.detail = std::string("truncated or inconsistent ") + T::getTypeName();
    return result;
  }
  if (result.bytes != size) {
    result.detail =
        std::to_string(size - result.bytes) + " trailing bytes after " + T::getTypeName();
    return result;
  }
  result.detail =
      level == CheckLevel::kContract ? firstContractViolation(fresh) : firstInvalidField(fresh);
  if (!result.detail.empty()) {
    result.status = DecodeStatus::kInvalidContent;
    return result;
  }
  result.status = DecodeStatus::kOk;
  out = std::move(fresh);
  return result;
}

// Encodes `msg` into `bytes` (resized to fit) after the checks of `level`; on failure leaves
// `bytes` empty, returns false and puts the reason in *why. Publish the bytes with
// lcm::LCM::publish(channel, bytes.data(), bytes.size()); keep them for a resend (DESIGN.md §4).
template <class T>
bool encodeChecked(const T& msg, std::vector<std::uint8_t>& bytes, std::string* why = nullptr,
                   CheckLevel level = CheckLevel::kStructure) {
  bytes.clear();
  std::string problem =
      level == CheckLevel::kContract ? firstContractViolation(msg) : firstInvalidField(msg);
  if (problem.empty()) {
    const int size = msg.getEncodedSize();
    bytes.resize(static_cast<std::size_t>(size));
    const int written = msg.encode(bytes.data(), 0, size);
    if (written != size) {
      problem = std::string("encode wrote ") + std::to_string(written) + " of " +
                std::to_string(size) + " bytes of " + T::getTypeName();
    }
  }
  if (!problem.empty()) {
    bytes.clear();
    if (why != nullptr) *why = std::move(problem);
    return false;
  }
  return true;
}

}  // namespace attsim
