// core/message_checks: what is refused before publishing and after decoding, and that the refusal
// names the field.
#include "core/message_checks.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <map>

#include "field_dump.hpp"
#include "sample_messages.hpp"
#include "tests/support/random_pick.hpp"

namespace attsim::test {
namespace {

template <class Ignored, class... Ts>
struct TypeList {
  using gtest = ::testing::Types<Ts...>;
};
#define ATTSIM_LEADING_COMMA(T) , T
using MessageTypes = TypeList<void ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_LEADING_COMMA)>::gtest;
#undef ATTSIM_LEADING_COMMA

struct TypeNames {
  template <class T>
  static std::string GetName(int) {
    return T::getTypeName();
  }
};

// Collects a writable pointer and the flattened path of every double of a message (the message
// object itself is not const, so writing through the visitor's const references is defined).
class DoubleLocator {
 public:
  struct Location {
    std::string path;
    double* value;
  };
  void beginStruct(const char* name) { prefix_ = std::string(name) + "."; }
  void endStruct() { prefix_.clear(); }
  template <class Integer>
  void value(const char*, const Integer&) {}
  void value(const char* name, const double& x) { add(name, x); }
  void array(const char* name, const double* x, int n) {
    for (int i = 0; i < n; ++i) add(std::string(name) + "[" + std::to_string(i) + "]", x[i]);
  }
  void vector(const char* name, const std::vector<double>& x, const char*, int) {
    array(name, x.data(), static_cast<int>(x.size()));
  }
  std::vector<Location> locations;

 private:
  void add(const std::string& name, const double& x) {
    locations.push_back({prefix_ + name, const_cast<double*>(&x)});
  }
  std::string prefix_;
};

template <class T>
class MessageChecksAllTypes : public ::testing::Test {};
TYPED_TEST_SUITE(MessageChecksAllTypes, MessageTypes, TypeNames);

TYPED_TEST(MessageChecksAllTypes, ContractSamplesPassEveryCheck) {
  for (int variant = 0; variant < kContractVariants; ++variant) {
    const TypeParam msg = makeSample<TypeParam>(variant);
    EXPECT_TRUE(arraySizesConsistent(msg)) << variant;
    EXPECT_TRUE(allFinite(msg)) << variant;
    EXPECT_EQ(firstInvalidField(msg), "") << variant;
    EXPECT_EQ(firstContractViolation(msg), "") << variant;
    std::vector<std::uint8_t> bytes;
    std::string why;
    ASSERT_TRUE(encodeChecked(msg, bytes, &why, CheckLevel::kContract)) << why;
    TypeParam decoded{};
    const DecodeResult outcome =
        decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded, CheckLevel::kContract);
    ASSERT_TRUE(outcome.ok()) << outcome.detail;
    EXPECT_EQ(outcome.bytes, static_cast<int>(bytes.size()));
    EXPECT_EQ(dumpText(decoded), dumpText(msg));
  }
}

TYPED_TEST(MessageChecksAllTypes, EveryNonFiniteDoubleIsFoundAndNamed) {
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  TypeParam msg = makeSample<TypeParam>(3);  // 4 wheels, so the vectors are visited too
  DoubleLocator locator;
  visitFields(msg, locator);
  for (const DoubleLocator::Location& location : locator.locations) {
    const double saved = *location.value;
    for (double bad : bad_values) {
      *location.value = bad;
      EXPECT_FALSE(allFinite(msg)) << location.path;
      EXPECT_TRUE(arraySizesConsistent(msg)) << location.path;
      const std::string problem = firstInvalidField(msg);
      EXPECT_EQ(problem.rfind(location.path + ": not finite", 0), 0u)
          << "expected " << location.path << ", got '" << problem << "'";
      std::vector<std::uint8_t> bytes;
      EXPECT_FALSE(encodeChecked(msg, bytes));
      EXPECT_TRUE(bytes.empty());
    }
    *location.value = saved;
  }
  EXPECT_TRUE(allFinite(msg));
}

header_t& headerOf(header_t& m) {
  return m;
}
template <class T>
header_t& headerOf(T& m) {
  return m.header;
}

TYPED_TEST(MessageChecksAllTypes, DecodedBadContentIsRejectedNotMalformedAndOutputUntouched) {
  // A NaN where the type has doubles (structural check), else a negative header.seq (contract).
  TypeParam msg = makeSample<TypeParam>(1);
  DoubleLocator locator;
  visitFields(msg, locator);
  std::string expected_field;
  CheckLevel level = CheckLevel::kStructure;
  if (!locator.locations.empty()) {
    *locator.locations.back().value = std::numeric_limits<double>::quiet_NaN();
    expected_field = locator.locations.back().path;
  } else {
    headerOf(msg).seq = -1;
    expected_field = std::is_same_v<TypeParam, header_t> ? "seq" : "header.seq";
    level = CheckLevel::kContract;
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));  // the raw encoder does not care
  TypeParam decoded = makeSample<TypeParam>(2);
  const TypeParam before = decoded;
  const DecodeResult outcome =
      decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded, level);
  EXPECT_EQ(outcome.status, DecodeStatus::kInvalidContent);
  EXPECT_EQ(outcome.detail.rfind(expected_field + ": ", 0), 0u) << outcome.detail;
  EXPECT_EQ(dumpText(decoded), dumpText(before)) << "output written although rejected";
}

// ---- variable arrays (d): refused before publishing ----

TEST(MessageChecks, TruthWithWheelVectorsOfWrongLengthIsRefusedBeforePublishing) {
  const attitude_truth_t good = makeSample<attitude_truth_t>(2);  // 3 wheels
  ASSERT_EQ(good.num_wheels, 3);
  ASSERT_TRUE(arraySizesConsistent(good));

  struct Case {
    const char* what;
    void (*mutate)(attitude_truth_t&);
    const char* expected_prefix;
  };
  const Case cases[] = {
      {"short wheel_speed (encode would read out of bounds)",
       [](attitude_truth_t& m) { m.wheel_speed.pop_back(); },
       "wheel_speed: size 2 != num_wheels 3"},
      {"long wheel_speed (encode would drop the extra)",
       [](attitude_truth_t& m) { m.wheel_speed.push_back(1.0); },
       "wheel_speed: size 4 != num_wheels 3"},
      {"short wheel_torque", [](attitude_truth_t& m) { m.wheel_torque.clear(); },
       "wheel_torque: size 0 != num_wheels 3"},
      {"num_wheels raised alone", [](attitude_truth_t& m) { m.num_wheels = 4; },
       "wheel_speed: size 3 != num_wheels 4"},
      {"negative num_wheels", [](attitude_truth_t& m) { m.num_wheels = -3; },
       "num_wheels: negative length -3"},
  };
  for (const Case& c : cases) {
    attitude_truth_t msg = good;
    c.mutate(msg);
    EXPECT_FALSE(arraySizesConsistent(msg)) << c.what;
    EXPECT_TRUE(allFinite(msg)) << c.what;
    EXPECT_EQ(firstInvalidField(msg), c.expected_prefix) << c.what;
    std::vector<std::uint8_t> bytes{1, 2, 3};
    std::string why;
    EXPECT_FALSE(encodeChecked(msg, bytes, &why)) << c.what;
    EXPECT_TRUE(bytes.empty()) << c.what;
    EXPECT_EQ(why, c.expected_prefix) << c.what;
  }
}

TEST(MessageChecks, ActuatorCommandWithWrongWheelTorqueLengthIsRefusedBeforePublishing) {
  actuator_command_t msg = makeSample<actuator_command_t>(3);  // 4 wheels
  ASSERT_EQ(msg.num_wheels, 4);
  EXPECT_TRUE(arraySizesConsistent(msg));
  msg.wheel_torque.resize(2);
  EXPECT_FALSE(arraySizesConsistent(msg));
  std::vector<std::uint8_t> bytes;
  std::string why;
  EXPECT_FALSE(encodeChecked(msg, bytes, &why));
  EXPECT_EQ(why, "wheel_torque: size 2 != num_wheels 4");

  msg.num_wheels = 0;  // ideal actuator, but a leftover vector
  EXPECT_EQ(firstInvalidField(msg), "wheel_torque: size 2 != num_wheels 0");
  msg.wheel_torque.clear();
  EXPECT_TRUE(encodeChecked(msg, bytes, &why)) << why;
  EXPECT_EQ(bytes.size(), static_cast<std::size_t>(msg.getEncodedSize()));
}

TEST(MessageChecks, NonFiniteWheelSpeedBeyondDeclaredLengthIsNotReportedTwice) {
  attitude_truth_t msg = makeSample<attitude_truth_t>(2);
  msg.wheel_speed.push_back(std::numeric_limits<double>::quiet_NaN());
  // Size is the first problem; allFinite() looks only at what would be encoded.
  EXPECT_EQ(firstInvalidField(msg), "wheel_speed: size 4 != num_wheels 3");
  EXPECT_TRUE(allFinite(msg));
}

// ---- strings ----

TEST(MessageChecks, Utf8ValidatorFollowsRfc3629) {
  EXPECT_TRUE(isValidUtf8(""));
  EXPECT_TRUE(isValidUtf8("attsim"));
  EXPECT_TRUE(isValidUtf8("ω ⊗ 角速度 🚀"));
  EXPECT_TRUE(isValidUtf8("\xF4\x8F\xBF\xBF"));   // U+10FFFF, the last code point
  EXPECT_FALSE(isValidUtf8("\x80"));              // lone continuation byte
  EXPECT_FALSE(isValidUtf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(isValidUtf8("\xE0\x80\xAF"));      // overlong, 3 bytes
  EXPECT_FALSE(isValidUtf8("\xED\xA0\x80"));      // UTF-16 surrogate U+D800
  EXPECT_FALSE(isValidUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(isValidUtf8("\xE2\x82"));          // cut short
  EXPECT_FALSE(isValidUtf8("abc\xFF"));
}

TEST(MessageChecks, BadStringsAreNamed) {
  heartbeat_t msg = makeSample<heartbeat_t>(1);
  msg.note =
      "temperature 20\xB0"
      "C";  // Latin-1 degree sign
  EXPECT_EQ(firstInvalidField(msg), "note: not valid UTF-8");
  msg.note.clear();
  msg.process = std::string("gyro\0x", 6);
  EXPECT_EQ(firstInvalidField(msg).rfind("process: contains '\\0' at byte 4", 0), 0u)
      << firstInvalidField(msg);
}

// ---- contract ----

TEST(MessageChecks, ContractRequiresPublishedQuaternionsUnitWithNonNegativeScalar) {
  attitude_truth_t truth = makeSample<attitude_truth_t>(0);
  for (double& q : truth.q_ib) q = -q;  // same attitude (seed eq 7), wrong representative
  EXPECT_EQ(firstInvalidField(truth), "");
  EXPECT_EQ(firstContractViolation(truth).rfind("q_ib[3]: ", 0), 0u)
      << firstContractViolation(truth);
  for (double& q : truth.q_ib) q = -2.0 * q;  // norm 2
  EXPECT_EQ(firstContractViolation(truth).rfind("q_ib: norm ", 0), 0u)
      << firstContractViolation(truth);
  // Just inside the tolerance: a single-precision normalisation passes.
  truth = makeSample<attitude_truth_t>(0);
  for (double& q : truth.q_ib) q *= 1.0 + 0.5 * kUnitQuaternionTolerance;
  EXPECT_EQ(firstContractViolation(truth), "");
}

TEST(MessageChecks, QuaternionsWithoutMeaningAreNotChecked) {
  star_tracker_t dropout = makeSample<star_tracker_t>(1);
  ASSERT_FALSE(dropout.valid);
  for (double& q : dropout.q_ib) q = 0.0;
  EXPECT_EQ(firstContractViolation(dropout), "");

  attitude_estimate_t estimate = makeSample<attitude_estimate_t>(0);
  estimate.state = attitude_estimate_t::STATE_UNINITIALISED;
  for (double& q : estimate.q_ib) q = 0.0;
  EXPECT_EQ(firstContractViolation(estimate), "");
  estimate.state = attitude_estimate_t::STATE_CONVERGING;
  EXPECT_EQ(firstContractViolation(estimate).rfind("q_ib: norm 0", 0), 0u);

  attitude_reference_t reference = makeSample<attitude_reference_t>(0);
  reference.mode = attitude_reference_t::MODE_DETUMBLE;
  for (double& q : reference.q_ib) q = 0.0;
  EXPECT_EQ(firstContractViolation(reference), "");
  reference.mode = attitude_reference_t::MODE_HOLD;
  EXPECT_NE(firstContractViolation(reference), "");
}

TEST(MessageChecks, ContractCatchesRangesAndDisagreements) {
  star_tracker_t tracker = makeSample<star_tracker_t>(0);
  ASSERT_TRUE(tracker.valid);
  tracker.status = star_tracker_t::STATUS_DROPOUT;
  EXPECT_EQ(firstContractViolation(tracker), "status: 1 disagrees with valid = 1");
  tracker = makeSample<star_tracker_t>(0);
  tracker.exposure_sim_utime = tracker.header.sim_utime + 1;
  EXPECT_EQ(firstContractViolation(tracker).rfind("exposure_sim_utime:", 0), 0u);
  tracker = makeSample<star_tracker_t>(0);
  tracker.sigma_roll_rad = -1e-5;
  EXPECT_EQ(firstContractViolation(tracker).rfind("sigma_roll_rad: ", 0), 0u);

  attitude_reference_t reference = makeSample<attitude_reference_t>(0);
  reference.mode = 5;
  EXPECT_EQ(firstContractViolation(reference), "mode: 5 outside [0, 4]");

  heartbeat_t heartbeat = makeSample<heartbeat_t>(0);
  heartbeat.header.seq = -1;
  EXPECT_EQ(firstContractViolation(heartbeat), "header.seq: -1 < 0");

  sim_control_t control = makeSample<sim_control_t>(3);
  ASSERT_EQ(control.action, sim_control_t::ACTION_STEP);
  control.step_sim_utime = 0;
  EXPECT_EQ(firstContractViolation(control), "step_sim_utime: 0 <= 0 for ACTION_STEP");

  resend_request_t resend = makeSample<resend_request_t>(0);
  resend.last_seq = resend.first_seq - 1;
  EXPECT_EQ(firstContractViolation(resend).rfind("last_seq: ", 0), 0u);

  attitude_estimate_t estimate = makeSample<attitude_estimate_t>(0);
  estimate.covariance[14] = -1e-12;  // third variance
  EXPECT_EQ(firstContractViolation(estimate).rfind("covariance[14]: ", 0), 0u);
}

// firstContractViolation(attitude_truth_t) runs a check without text on every truth and names
// the failure only when it fails: the two must agree on every message, or a truth the named
// checks refuse would be taken (or one they accept refused). Each field is drawn from values on
// both sides of every bound the checks apply (and NaN); 200,000 messages, seeded.
TEST(MessageChecks, TruthFastCheckAgreesWithTheNamedChecks) {
  attsim_test::RandomPick pick(20261221);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  int accepted = 0;
  std::map<std::string, int> reasons;  // refusals by the field named first
  for (int i = 0; i < 200'000; ++i) {
    attitude_truth_t m{};
    m.header.utime = static_cast<std::int64_t>(pick({0, 1, -1, 1.7e15}));
    m.header.sim_utime = static_cast<std::int64_t>(pick({0, 1, -1, 5e5, 1e6, 2e6, 3.6e9}));
    m.header.seq = static_cast<std::int64_t>(pick({0, 7, -1}));
    // A unit quaternion, then maybe its norm or scalar sign spoiled.
    double q[4] = {pick.random().normal(), pick.random().normal(), pick.random().normal(),
                   pick.random().normal()};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double scale =
        pick({1.0, 1.0, 1.0 + 0.9e-6, 1.0 - 0.9e-6, 1.0 + 1.1e-6, 1.0 - 1.1e-6, 0.0, nan, inf});
    for (int k = 0; k < 4; ++k) m.q_ib[k] = q[k] / norm * scale;
    if (pick({0, 0, 1}) == 1) m.q_ib[3] = -std::abs(m.q_ib[3]);
    if (pick({0, 0, 1}) == 0) m.q_ib[3] = std::abs(m.q_ib[3]);
    m.kinetic_energy = pick({0.0, -0.0, 1.5, -1e-300, nan, inf});
    const double elapsed_s = std::max(1.0, static_cast<double>(m.header.sim_utime) * 1e-6);
    for (int k = 0; k < 3; ++k) {
      // Mostly within the bounds (six checks on three axes), else across or on them.
      m.omega_b[k] = pick({0.0, 0.5, -2.0, 999.0, -1000.0, 1000.0, 1000.0000001, -1e185, nan, inf});
      m.theta_b[k] = elapsed_s * pick({0.0, 0.5, -3.0, -999.0, 1000.0, 1000.0000001, -1e185, nan});
    }
    const bool fast = detail::truthContractHolds(m);
    const std::string text = detail::truthContractText(m);
    ASSERT_EQ(fast, text.empty()) << "message " << i << ": named checks say '" << text << "'";
    if (fast) ++accepted;
    if (!fast) ++reasons[text.substr(0, text.find_first_of(":["))];
  }
  // Acceptance and every one of the named checks drawn often enough to mean something.
  EXPECT_GT(accepted, 1'000);
  for (const char* field : {"header.utime", "header.sim_utime", "header.seq", "q_ib",
                            "kinetic_energy", "omega_b", "theta_b"}) {
    EXPECT_GT(reasons[field], 100) << field;
  }
}

TEST(MessageChecks, ReadFingerprintIsBigEndian) {
  const std::uint8_t bytes[8] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF};
  std::int64_t fingerprint = 0;
  ASSERT_TRUE(readFingerprint(bytes, 8, &fingerprint));
  EXPECT_EQ(static_cast<std::uint64_t>(fingerprint), 0x0123456789ABCDEFull);
  EXPECT_FALSE(readFingerprint(bytes, 7, &fingerprint));
  EXPECT_FALSE(readFingerprint(nullptr, 8, &fingerprint));
}

}  // namespace
}  // namespace attsim::test
