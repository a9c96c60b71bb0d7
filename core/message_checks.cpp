#include "core/message_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>

namespace attsim {
namespace {

std::string formatDouble(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", x);  // round-trip precision, as attsim export
  return text;
}

// Which parts of the structural check a StructureChecker runs.
enum Aspect : unsigned {
  kSizes = 1u,    // variable-array lengths
  kFinite = 2u,   // doubles
  kStrings = 4u,  // UTF-8, no '\0'
  kAllAspects = kSizes | kFinite | kStrings,
};

// Field visitor (see visitFields) that keeps the first structural problem with its field path.
class StructureChecker {
 public:
  explicit StructureChecker(unsigned aspects) : aspects_(aspects) {}

  void beginStruct(const char* name) { prefix_ += std::string(name) + "."; }
  void endStruct() {
    // Drop the last "name." component.
    const std::size_t dot = prefix_.find_last_of('.', prefix_.size() >= 2 ? prefix_.size() - 2 : 0);
    prefix_.erase(dot == std::string::npos ? 0 : dot + 1);
  }

  template <class Integer>
  void value(const char* /*name*/, const Integer& /*x*/) {}  // every integer is representable

  void value(const char* name, const double& x) {
    if ((aspects_ & kFinite) && !std::isfinite(x))
      fail(path(name), "not finite (" + formatDouble(x) + ")");
  }

  void value(const char* name, const std::string& text) {
    if (!(aspects_ & kStrings)) return;
    if (text.find('\0') != std::string::npos) {
      fail(path(name), "contains '\\0' at byte " + std::to_string(text.find('\0')) +
                           " (the generated encode would cut the string there)");
    } else if (!isValidUtf8(text)) {
      fail(path(name), "not valid UTF-8");
    }
  }

  void array(const char* name, const double* x, int n) {
    if (!(aspects_ & kFinite)) return;
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(x[i])) {
        fail(path(name) + "[" + std::to_string(i) + "]", "not finite (" + formatDouble(x[i]) + ")");
        return;
      }
    }
  }

  void vector(const char* name, const std::vector<double>& x, const char* length_name,
              int declared_length) {
    if (aspects_ & kSizes) {
      if (declared_length < 0) {
        fail(path(length_name), "negative length " + std::to_string(declared_length));
        return;
      }
      if (x.size() != static_cast<std::size_t>(declared_length)) {
        fail(path(name), "size " + std::to_string(x.size()) + " != " + length_name + " " +
                             std::to_string(declared_length));
        return;
      }
    }
    // Only the elements that would be encoded count; a short vector was reported above.
    const std::size_t n =
        std::min(x.size(), static_cast<std::size_t>(std::max(declared_length, 0)));
    array(name, x.data(), static_cast<int>(n));
  }

  const std::string& problem() const { return problem_; }

 private:
  std::string path(const char* name) const { return prefix_ + name; }
  void fail(const std::string& where, const std::string& what) {
    if (problem_.empty()) problem_ = where + ": " + what;
  }

  unsigned aspects_;
  std::string prefix_;
  std::string problem_;
};

// The same checks as StructureChecker, without any text: a message that passes (every message of
// a healthy run) costs no string work. StructureChecker runs only to name what failed.
class StructureTest {
 public:
  explicit StructureTest(unsigned aspects) : aspects_(aspects) {}

  void beginStruct(const char*) {}
  void endStruct() {}
  template <class Integer>
  void value(const char*, const Integer&) {}
  void value(const char*, const double& x) {
    if (aspects_ & kFinite) not_finite_ += x * 0.0;
  }
  void value(const char*, const std::string& text) {
    if ((aspects_ & kStrings) && (text.find('\0') != std::string::npos || !isValidUtf8(text)))
      ok_ = false;
  }
  void array(const char*, const double* x, int n) {
    if (!(aspects_ & kFinite)) return;
    for (int i = 0; i < n; ++i) not_finite_ += x[i] * 0.0;
  }
  void vector(const char*, const std::vector<double>& x, const char*, int declared_length) {
    if ((aspects_ & kSizes) &&
        (declared_length < 0 || x.size() != static_cast<std::size_t>(declared_length))) {
      ok_ = false;
      return;
    }
    const std::size_t n =
        std::min(x.size(), static_cast<std::size_t>(std::max(declared_length, 0)));
    array(nullptr, x.data(), static_cast<int>(n));
  }

  bool ok() const { return ok_ && not_finite_ == 0.0; }

 private:
  unsigned aspects_;
  bool ok_ = true;
  // Sum of x * 0 over the doubles checked: x * 0 is +-0 for a finite x and NaN for +-inf or NaN,
  // so the sum stays 0 unless one of them is not finite (two instructions a double, no branch).
  double not_finite_ = 0.0;
};

template <class T>
std::string structureProblem(const T& msg, unsigned aspects) {
  StructureTest test(aspects);
  visitFields(msg, test);
  if (test.ok()) return {};
  StructureChecker checker(aspects);
  visitFields(msg, checker);
  return checker.problem();
}

// ---- contract helpers: each returns "" when fine ----

std::string unitQuaternionProblem(const char* name, const double q[4],
                                  bool require_q4_non_negative) {
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) {
    return std::string(name) + ": norm " + formatDouble(norm) + " is not 1 (tolerance " +
           formatDouble(kUnitQuaternionTolerance) + ")";
  }
  if (require_q4_non_negative && q[3] < 0.0) {
    // DESIGN.md §2: q and -q are the same attitude (seed eq 7); messages carry q4 >= 0.
    return std::string(name) + "[3]: " + formatDouble(q[3]) + " < 0 (publish the q4 >= 0 sign)";
  }
  return {};
}

std::string nonNegativeProblem(const std::string& name, double x) {
  return x >= 0.0 ? std::string() : name + ": " + formatDouble(x) + " < 0";
}

std::string nonNegativeProblem(const std::string& name, std::int64_t x) {
  return x >= 0 ? std::string() : name + ": " + std::to_string(x) + " < 0";
}

// The same with the name prefix + name, built only when there is a problem.
std::string nonNegativeProblem(const char* prefix, const char* name, std::int64_t x) {
  return x >= 0 ? std::string() : nonNegativeProblem(std::string(prefix) + name, x);
}

std::string nonNegativeArrayProblem(const char* name, const double* x, int n) {
  for (int i = 0; i < n; ++i) {
    std::string problem =
        nonNegativeProblem(std::string(name) + "[" + std::to_string(i) + "]", x[i]);
    if (!problem.empty()) return problem;
  }
  return {};
}

std::string rangeProblem(const char* name, std::int64_t x, std::int64_t low, std::int64_t high) {
  if (x >= low && x <= high) return {};
  return std::string(name) + ": " + std::to_string(x) + " outside [" + std::to_string(low) + ", " +
         std::to_string(high) + "]";
}

// First non-empty string of a list of already evaluated checks.
std::string firstOf(std::initializer_list<std::string> problems) {
  for (const std::string& problem : problems) {
    if (!problem.empty()) return problem;
  }
  return {};
}

std::string headerProblem(const header_t& h, const char* prefix = "header.") {
  if (h.utime >= 0 && h.sim_utime >= 0 && h.seq >= 0) return {};  // no text unless needed
  return firstOf({nonNegativeProblem(prefix, "utime", h.utime),
                  nonNegativeProblem(prefix, "sim_utime", h.sim_utime),
                  nonNegativeProblem(prefix, "seq", h.seq)});
}

std::string contractProblem(const header_t& m) {
  return headerProblem(m, "");
}

// [rad/s] no spacecraft body rate exceeds this per axis (~160 rev/s, far beyond any structure;
// the fastest truth in the project's scenarios and tests is 42 rad/s). A truth beyond it is
// corrupt: the fuzzers found ~1e185 rad/s poisoning the sensors' and controllers' state.
constexpr double kMaxPlausibleBodyRateRadS = 1000.0;

}  // namespace

namespace detail {

// truthContractText(m).empty() without any std::string (one per truth instant): the same
// conditions (TruthFastCheckAgreesWithTheNamedChecks keeps them equal).
bool truthContractHolds(const attitude_truth_t& m) {
  const header_t& h = m.header;
  if (!(h.utime >= 0 && h.sim_utime >= 0 && h.seq >= 0)) return false;
  const double* q = m.q_ib;
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance) || q[3] < 0.0) return false;
  if (!(m.kinetic_energy >= 0.0)) return false;
  const double max_angle =
      kMaxPlausibleBodyRateRadS * std::max(1.0, static_cast<double>(h.sim_utime) * 1e-6);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(m.omega_b[i]) > kMaxPlausibleBodyRateRadS) return false;
    if (std::abs(m.theta_b[i]) > max_angle) return false;
  }
  return true;
}

std::string truthContractText(const attitude_truth_t& m) {
  // Checked one after the other.
  std::string problem = headerProblem(m.header);
  if (problem.empty()) problem = unitQuaternionProblem("q_ib", m.q_ib, true);
  if (problem.empty() && !(m.kinetic_energy >= 0.0))
    problem = nonNegativeProblem("kinetic_energy", m.kinetic_energy);
  if (!problem.empty()) return problem;
  // theta_b is the running integral of omega_b from 0 at t = 0 (DESIGN.md), so the same rate
  // bound holds for it over the elapsed time (at least 1 s, for the rounding at t ~ 0).
  const double max_angle =
      kMaxPlausibleBodyRateRadS * std::max(1.0, static_cast<double>(m.header.sim_utime) * 1e-6);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(m.omega_b[i]) > kMaxPlausibleBodyRateRadS) {
      return "omega_b[" + std::to_string(i) + "]: |" + formatDouble(m.omega_b[i]) +
             "| rad/s beyond the plausible " + formatDouble(kMaxPlausibleBodyRateRadS);
    }
    if (std::abs(m.theta_b[i]) > max_angle) {
      return "theta_b[" + std::to_string(i) + "]: |" + formatDouble(m.theta_b[i]) +
             "| rad beyond " + formatDouble(kMaxPlausibleBodyRateRadS) +
             " rad/s x the elapsed sim time";
    }
  }
  return {};
}

}  // namespace detail

namespace {

std::string contractProblem(const attitude_truth_t& m) {
  if (detail::truthContractHolds(m)) return {};
  return detail::truthContractText(m);
}

std::string contractProblem(const gyro_t& m) {
  return firstOf({headerProblem(m.header), nonNegativeProblem("interval_s", m.interval_s),
                  rangeProblem("valid", m.valid, 0, 1)});
}

std::string contractProblem(const star_tracker_t& m) {
  std::string problem = firstOf({headerProblem(m.header), rangeProblem("valid", m.valid, 0, 1),
                                 rangeProblem("status", m.status, star_tracker_t::STATUS_OK,
                                              star_tracker_t::STATUS_TRUTH_INVALID),
                                 unitQuaternionProblem("q_bs", m.q_bs, true),
                                 nonNegativeProblem("sigma_cross_rad", m.sigma_cross_rad),
                                 nonNegativeProblem("sigma_roll_rad", m.sigma_roll_rad),
                                 nonNegativeProblem("exposure_sim_utime", m.exposure_sim_utime)});
  if (!problem.empty()) return problem;
  // valid and status say the same thing twice; they must agree.
  if ((m.valid != 0) != (m.status == star_tracker_t::STATUS_OK)) {
    return "status: " + std::to_string(m.status) +
           " disagrees with valid = " + std::to_string(m.valid);
  }
  if (m.exposure_sim_utime > m.header.sim_utime) {
    return "exposure_sim_utime: " + std::to_string(m.exposure_sim_utime) +
           " after header.sim_utime " + std::to_string(m.header.sim_utime) +
           " (a measurement is published at exposure + latency)";
  }
  return m.valid ? unitQuaternionProblem("q_ib", m.q_ib, true) : std::string();
}

std::string contractProblem(const actuator_command_t& m) {
  return firstOf({headerProblem(m.header),
                  nonNegativeProblem("valid_from_sim_utime", m.valid_from_sim_utime)});
}

std::string contractProblem(const attitude_estimate_t& m) {
  std::string problem =
      firstOf({headerProblem(m.header),
               rangeProblem("state", m.state, attitude_estimate_t::STATE_UNINITIALISED,
                            attitude_estimate_t::STATE_TRACKING),
               nonNegativeArrayProblem("sigma_att_rad", m.sigma_att_rad, 3),
               nonNegativeArrayProblem("sigma_bias", m.sigma_bias, 3),
               nonNegativeProblem("rejected_measurements", std::int64_t{m.rejected_measurements})});
  if (!problem.empty()) return problem;
  // Variances on the diagonal of the 6x6 row-major covariance: indices 0, 7, ..., 35.
  for (std::size_t k = 0; k < 36; k += 7) {
    problem = nonNegativeProblem("covariance[" + std::to_string(k) + "]", m.covariance[k]);
    if (!problem.empty()) return problem;
  }
  return m.state == attitude_estimate_t::STATE_UNINITIALISED
             ? std::string()
             : unitQuaternionProblem("q_ib", m.q_ib, true);
}

std::string contractProblem(const attitude_reference_t& m) {
  std::string problem = firstOf({headerProblem(m.header),
                                 rangeProblem("mode", m.mode, attitude_reference_t::MODE_IDLE,
                                              attitude_reference_t::MODE_TRACK),
                                 nonNegativeProblem("att_error_rad", m.att_error_rad),
                                 nonNegativeProblem("rate_error_rad_s", m.rate_error_rad_s)});
  if (!problem.empty()) return problem;
  if (m.att_error_rad > M_PI) {
    return "att_error_rad: " + formatDouble(m.att_error_rad) + " > pi (an angle between attitudes)";
  }
  // Idle and detumble have no reference attitude.
  const bool has_attitude = m.mode == attitude_reference_t::MODE_HOLD ||
                            m.mode == attitude_reference_t::MODE_SLEW ||
                            m.mode == attitude_reference_t::MODE_TRACK;
  return has_attitude ? unitQuaternionProblem("q_ib", m.q_ib, true) : std::string();
}

std::string contractProblem(const sim_command_t& m) {
  std::string problem = headerProblem(m.header);
  if (!problem.empty()) return problem;
  if (m.verb.empty()) return "verb: empty";
  // A command is user input, either sign of q names the same attitude: only the norm matters.
  if (m.verb == "slew" || m.verb == "hold") {
    // hold without a target attitude (all zero) means "hold the current attitude".
    const bool all_zero = m.q_ib[0] == 0 && m.q_ib[1] == 0 && m.q_ib[2] == 0 && m.q_ib[3] == 0;
    if (m.verb == "slew" || !all_zero) return unitQuaternionProblem("q_ib", m.q_ib, false);
  }
  return {};
}

std::string contractProblem(const sim_control_t& m) {
  std::string problem = firstOf(
      {headerProblem(m.header),
       rangeProblem("action", m.action, sim_control_t::ACTION_PAUSE, sim_control_t::ACTION_STEP)});
  if (!problem.empty()) return problem;
  if (m.action == sim_control_t::ACTION_STEP && m.step_sim_utime <= 0) {
    return "step_sim_utime: " + std::to_string(m.step_sim_utime) + " <= 0 for ACTION_STEP";
  }
  return {};
}

std::string contractProblem(const resend_request_t& m) {
  std::string problem =
      firstOf({headerProblem(m.header), nonNegativeProblem("first_seq", m.first_seq)});
  if (!problem.empty()) return problem;
  if (m.channel.empty()) return "channel: empty";
  if (m.last_seq != -1 && m.last_seq < m.first_seq) {
    return "last_seq: " + std::to_string(m.last_seq) + " < first_seq " +
           std::to_string(m.first_seq) + " (and not -1)";
  }
  return {};
}

std::string contractProblem(const log_progress_t& m) {
  return firstOf({headerProblem(m.header),
                  nonNegativeProblem("complete_sim_utime", m.complete_sim_utime),
                  nonNegativeProblem("events_written", m.events_written),
                  nonNegativeProblem("bytes_written", m.bytes_written)});
}

std::string contractProblem(const scenario_t& m) {
  std::string problem = headerProblem(m.header);
  if (!problem.empty()) return problem;
  return m.attsim_version.empty() ? std::string("attsim_version: empty") : std::string();
}

std::string contractProblem(const heartbeat_t& m) {
  std::string problem = firstOf(
      {headerProblem(m.header),
       rangeProblem("state", m.state, heartbeat_t::STATE_STARTING, heartbeat_t::STATE_ERROR),
       nonNegativeProblem("rate_hz", m.rate_hz),
       nonNegativeProblem("configured_rate_hz", m.configured_rate_hz),
       nonNegativeProblem("jitter_p99_us", m.jitter_p99_us),
       nonNegativeProblem("jitter_max_us", m.jitter_max_us),
       nonNegativeProblem("msgs_in", m.msgs_in), nonNegativeProblem("msgs_out", m.msgs_out),
       nonNegativeProblem("decode_errors", m.decode_errors),
       nonNegativeProblem("rejected", m.rejected), nonNegativeProblem("seq_gaps", m.seq_gaps)});
  if (!problem.empty()) return problem;
  if (m.process.empty()) return "process: empty";
  return m.pid > 0 ? std::string() : "pid: " + std::to_string(m.pid) + " <= 0";
}

}  // namespace

bool isValidUtf8(const std::string& text) {
  // RFC 3629 table 3.7 of Unicode: the well-formed byte sequences.
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned c = s[i];
    std::size_t extra = 0;
    unsigned low = 0x80, high = 0xBF;  // allowed range of the second byte
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      extra = 1;
    } else if (c >= 0xE0 && c <= 0xEF) {
      extra = 2;
      if (c == 0xE0) low = 0xA0;   // no overlong 3-byte forms
      if (c == 0xED) high = 0x9F;  // no UTF-16 surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      extra = 3;
      if (c == 0xF0) low = 0x90;   // no overlong 4-byte forms
      if (c == 0xF4) high = 0x8F;  // nothing above U+10FFFF
    } else {
      return false;
    }
    if (i + extra >= n) return false;  // sequence cut short by the end of the string
    if (s[i + 1] < low || s[i + 1] > high) return false;
    for (std::size_t k = 2; k <= extra; ++k) {
      if (s[i + k] < 0x80 || s[i + k] > 0xBF) return false;
    }
    i += extra + 1;
  }
  return true;
}

const char* toString(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kFingerprintMismatch:
      return "fingerprint mismatch";
    case DecodeStatus::kMalformed:
      return "malformed";
    case DecodeStatus::kInvalidContent:
      return "invalid content";
  }
  return "unknown";
}

bool readFingerprint(const void* data, int size, std::int64_t* fingerprint) {
  if (data == nullptr || size < 8) return false;
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];  // LCM encodes big-endian
  *fingerprint = static_cast<std::int64_t>(value);
  return true;
}

#define ATTSIM_DEFINE_MESSAGE_CHECKS(T)                       \
  bool arraySizesConsistent(const T& msg) {                   \
    return structureProblem(msg, kSizes).empty();             \
  }                                                           \
  bool allFinite(const T& msg) {                              \
    return structureProblem(msg, kFinite).empty();            \
  }                                                           \
  std::string firstInvalidField(const T& msg) {               \
    return structureProblem(msg, kAllAspects);                \
  }                                                           \
  std::string firstContractViolation(const T& msg) {          \
    std::string problem = structureProblem(msg, kAllAspects); \
    return problem.empty() ? contractProblem(msg) : problem;  \
  }
ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_DEFINE_MESSAGE_CHECKS)
#undef ATTSIM_DEFINE_MESSAGE_CHECKS

}  // namespace attsim
