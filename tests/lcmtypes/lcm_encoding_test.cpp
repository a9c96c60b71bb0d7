// Encoding of every attsim message type as lcm-gen 1.3.1 generates it: round trips, sizes, and
// what decode() does with bytes it should refuse (truncated, another type, corrupted).
#include <gtest/gtest.h>

#include <set>
#include <stdexcept>
#include <tuple>

#include "all_lcm_types.hpp"
#include "field_dump.hpp"
#include "sample_messages.hpp"

namespace attsim::test {
namespace {

// Every message type, as a std::tuple (for folds) and as gtest's type list.
template <class Ignored, class... Ts>
struct TypeList {
  using tuple = std::tuple<Ts...>;
  using gtest = ::testing::Types<Ts...>;
};
#define ATTSIM_LEADING_COMMA(T) , T
using AllTypes = TypeList<void ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_LEADING_COMMA)>;
#undef ATTSIM_LEADING_COMMA
using AllTypesTuple = AllTypes::tuple;
using MessageTypes = AllTypes::gtest;

struct TypeNames {
  template <class T>
  static std::string GetName(int) {
    return T::getTypeName();
  }
};

template <class T>
std::vector<std::uint8_t> encode(const T& msg) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
  const int written = msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  EXPECT_EQ(written, static_cast<int>(bytes.size())) << T::getTypeName();
  return bytes;
}

// Leaf-by-leaf comparison, so a failure names the field.
void expectSameFields(const std::vector<FieldLeaf>& actual, const std::vector<FieldLeaf>& expected,
                      const std::string& context) {
  ASSERT_EQ(actual.size(), expected.size()) << context;
  for (std::size_t i = 0; i < actual.size(); ++i) {
    EXPECT_EQ(actual[i].path, expected[i].path) << context;
    EXPECT_EQ(actual[i].value, expected[i].value) << context << " field " << expected[i].path;
  }
}

template <class T>
class LcmEncoding : public ::testing::Test {};
TYPED_TEST_SUITE(LcmEncoding, MessageTypes, TypeNames);

TYPED_TEST(LcmEncoding, RoundTripKeepsEveryFieldBitExactAndReencodesSameBytes) {
  for (int variant = 0; variant < kVariantCount; ++variant) {
    const TypeParam original = makeSample<TypeParam>(variant);
    const std::string context =
        std::string(TypeParam::getTypeName()) + " variant " + std::to_string(variant);
    const std::vector<std::uint8_t> bytes = encode(original);

    TypeParam decoded{};
    ASSERT_EQ(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())),
              static_cast<int>(bytes.size()))
        << context;
    expectSameFields(flatten(decoded), flatten(original), context);
    EXPECT_EQ(encode(decoded), bytes) << context;
  }
}

TYPED_TEST(LcmEncoding, EncodedSizeEqualsEncodeLengthAndSumOfFieldSizes) {
  // The second equality also proves visitFields() visits every encoded field exactly once.
  for (int variant = 0; variant < kVariantCount; ++variant) {
    const TypeParam msg = makeSample<TypeParam>(variant);
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()) + 16);
    const int written = msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    EXPECT_EQ(written, msg.getEncodedSize()) << "variant " << variant;
    EXPECT_EQ(encodedSizeFromFields(msg), msg.getEncodedSize()) << "variant " << variant;
  }
}

TYPED_TEST(LcmEncoding, EncodeIntoTooSmallBufferFails) {
  const TypeParam msg = makeSample<TypeParam>(3);
  const int size = msg.getEncodedSize();
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  for (int maxlen = 0; maxlen < size; ++maxlen) {
    ASSERT_LT(msg.encode(bytes.data(), 0, maxlen), 0) << "maxlen " << maxlen;
  }
}

TYPED_TEST(LcmEncoding, EveryTruncationIsRejectedWithoutThrowing) {
  for (int variant = 0; variant < kVariantCount; ++variant) {
    const std::vector<std::uint8_t> bytes = encode(makeSample<TypeParam>(variant));
    for (std::size_t size = 0; size < bytes.size(); ++size) {
      TypeParam decoded{};
      int result = 0;
      EXPECT_NO_THROW(result = decoded.decode(bytes.data(), 0, static_cast<int>(size)));
      ASSERT_LT(result, 0) << "variant " << variant << " truncated to " << size;
      TypeParam checked{};
      const DecodeResult outcome = decodeChecked(bytes.data(), static_cast<int>(size), checked);
      ASSERT_EQ(outcome.status, DecodeStatus::kMalformed) << outcome.detail;
    }
  }
}

TYPED_TEST(LcmEncoding, BufferOfAnotherTypeFailsOnFingerprint) {
  const std::vector<std::uint8_t> bytes = encode(makeSample<TypeParam>(2));
  int others = 0;
  std::apply(
      [&](auto... other) {
        (
            [&](auto other_msg) {
              using Other = decltype(other_msg);
              if constexpr (!std::is_same_v<Other, TypeParam>) {
                ++others;
                Other decoded{};
                EXPECT_LT(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), 0)
                    << TypeParam::getTypeName() << " decoded as " << Other::getTypeName();
                const DecodeResult outcome =
                    decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded);
                EXPECT_EQ(outcome.status, DecodeStatus::kFingerprintMismatch) << outcome.detail;
              }
            }(other),
            ...);
      },
      AllTypesTuple{});
  EXPECT_EQ(others, static_cast<int>(std::tuple_size_v<AllTypesTuple>) - 1);
}

TYPED_TEST(LcmEncoding, CorruptedBytesNeverThrowFromDecodeChecked) {
  // Seeded random byte flips (not the fingerprint) of every variant: whatever the bytes say
  // (negative lengths, huge string lengths), decodeChecked reports a status and never throws.
  constexpr int kMutationsPerVariant = 2000;
  Random rng(kSampleSeed, std::string("corrupt-") + TypeParam::getTypeName());
  int decoded_ok = 0, rejected = 0;
  for (int variant = 0; variant < kVariantCount; ++variant) {
    const std::vector<std::uint8_t> clean = encode(makeSample<TypeParam>(variant));
    if (clean.size() <= 8) continue;
    for (int k = 0; k < kMutationsPerVariant; ++k) {
      std::vector<std::uint8_t> bytes = clean;
      const int flips = 1 + static_cast<int>(rng.nextU64() % 4);
      for (int j = 0; j < flips; ++j) {
        const std::size_t at = 8 + rng.nextU64() % (bytes.size() - 8);
        bytes[at] = static_cast<std::uint8_t>(rng.nextU64());
      }
      TypeParam decoded{};
      DecodeResult outcome;
      ASSERT_NO_THROW(outcome =
                          decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded));
      (outcome.ok() ? decoded_ok : rejected)++;
    }
  }
  EXPECT_EQ(decoded_ok + rejected, kVariantCount * kMutationsPerVariant);
}

TEST(LcmEncoding, TypeListOfMessageChecksMatchesLcmFiles) {
  // all_lcm_types.hpp is generated from lcmtypes/*.lcm; message_checks.hpp lists its types by hand.
  std::set<std::string> from_lcm_files, from_checks;
#define ATTSIM_ADD_NAME(T) from_lcm_files.insert(T::getTypeName());
  ATTSIM_FOR_EACH_LCM_FILE_TYPE(ATTSIM_ADD_NAME)
#undef ATTSIM_ADD_NAME
#define ATTSIM_ADD_NAME(T) from_checks.insert(T::getTypeName());
  ATTSIM_FOR_EACH_MESSAGE_TYPE(ATTSIM_ADD_NAME)
#undef ATTSIM_ADD_NAME
  EXPECT_EQ(from_checks, from_lcm_files);
}

TEST(LcmEncoding, FingerprintsAreDistinct) {
  // lcm-spy's type database is keyed by fingerprint: two equal ones would hide a type.
  std::set<std::int64_t> hashes;
#define ATTSIM_ADD_HASH(T) hashes.insert(T::getHash());
  ATTSIM_FOR_EACH_LCM_FILE_TYPE(ATTSIM_ADD_HASH)
#undef ATTSIM_ADD_HASH
  EXPECT_EQ(hashes.size(), std::tuple_size_v<AllTypesTuple>);
}

// ---- LCM 1.3.1 quirks the checks exist for (if one of these starts failing, LCM changed) ----

TEST(LcmQuirks, GeneratedDecodeThrowsOnNegativeWheelCount) {
  attitude_truth_t truth = makeSample<attitude_truth_t>(0);  // 0 wheels
  std::vector<std::uint8_t> bytes = encode(truth);
  // num_wheels sits after the fingerprint, the header and 16 doubles.
  const std::size_t at = 8 + 4 * 8 + 16 * 8;
  ASSERT_EQ(bytes[at], 0);
  bytes[at] = 0xFF;  // num_wheels = -1
  attitude_truth_t decoded{};
  EXPECT_THROW(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), std::length_error);

  const DecodeResult outcome = decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded);
  EXPECT_EQ(outcome.status, DecodeStatus::kMalformed);
  // decodeChecked's wire-layout check refuses it before the generated decode runs.
  EXPECT_NE(outcome.detail.find("num_wheels = -1"), std::string::npos) << outcome.detail;
}

TEST(LcmQuirks, GeneratedDecodeThrowsOnZeroStringLength) {
  heartbeat_t heartbeat = makeSample<heartbeat_t>(0);
  std::vector<std::uint8_t> bytes = encode(heartbeat);
  const std::size_t at = 8 + 4 * 8;  // int32 length of `process`
  for (int i = 0; i < 4; ++i) bytes[at + i] = 0;
  heartbeat_t decoded{};
  EXPECT_THROW(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), std::length_error);
  EXPECT_EQ(decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded).status,
            DecodeStatus::kMalformed);
}

TEST(LcmQuirks, DecodeIntoReusedObjectKeepsStaleWheelsButDecodeCheckedDoesNot) {
  const attitude_truth_t four_wheels = makeSample<attitude_truth_t>(3);
  const attitude_truth_t no_wheels = makeSample<attitude_truth_t>(0);
  ASSERT_EQ(four_wheels.num_wheels, 4);
  ASSERT_EQ(no_wheels.num_wheels, 0);
  const std::vector<std::uint8_t> first = encode(four_wheels), second = encode(no_wheels);

  attitude_truth_t reused{};
  ASSERT_GT(reused.decode(first.data(), 0, static_cast<int>(first.size())), 0);
  ASSERT_GT(reused.decode(second.data(), 0, static_cast<int>(second.size())), 0);
  EXPECT_EQ(reused.num_wheels, 0);
  EXPECT_EQ(reused.wheel_speed.size(), 4u);  // stale: LCM skips resize() for a zero length
  EXPECT_FALSE(arraySizesConsistent(reused));

  attitude_truth_t checked = four_wheels;
  ASSERT_TRUE(decodeChecked(second.data(), static_cast<int>(second.size()), checked).ok());
  EXPECT_TRUE(checked.wheel_speed.empty());
  EXPECT_TRUE(checked.wheel_torque.empty());
}

TEST(LcmQuirks, EmbeddedNulCutsStringAndEncodeWritesLessThanEncodedSize) {
  heartbeat_t heartbeat = makeSample<heartbeat_t>(0);
  heartbeat.note = std::string("before\0after", 12);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(heartbeat.getEncodedSize()));
  const int written = heartbeat.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  EXPECT_EQ(written, heartbeat.getEncodedSize() - 6);  // "after" and its '\0' are lost
  EXPECT_NE(firstInvalidField(heartbeat).find("note"), std::string::npos);
}

TEST(LcmQuirks, TrailingBytesAreIgnoredByDecodeButRejectedByDecodeChecked) {
  std::vector<std::uint8_t> bytes = encode(makeSample<gyro_t>(0));
  const int exact = static_cast<int>(bytes.size());
  bytes.push_back(0xAB);
  gyro_t decoded{};
  EXPECT_EQ(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), exact);
  const DecodeResult outcome = decodeChecked(bytes.data(), static_cast<int>(bytes.size()), decoded);
  EXPECT_EQ(outcome.status, DecodeStatus::kMalformed);
  EXPECT_NE(outcome.detail.find("1 trailing"), std::string::npos) << outcome.detail;
}

}  // namespace
}  // namespace attsim::test
