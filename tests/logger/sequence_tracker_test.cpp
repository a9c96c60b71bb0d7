#include "logger/sequence_tracker.hpp"

#include <gtest/gtest.h>

namespace attsim::logger {
namespace {

constexpr std::int64_t kPeriodUs = 10000;  // 100 Hz stream

TEST(SequenceTracker, HoleIsCountedFilledByALateCopyAndDuplicatesAreRecognised) {
  SequenceTracker tracker(/*owed_from_seq0=*/true);
  const std::string channel = "GYRO";
  for (std::int64_t seq : {0, 1, 2, 5, 6}) {
    EXPECT_EQ(tracker.observe(channel, 7, seq, seq * kPeriodUs, true),
              SequenceTracker::Verdict::kNew);
  }
  const StreamStats& stream = tracker.streams().at({channel, 7});
  EXPECT_EQ(stream.gaps_detected, 2);
  EXPECT_EQ(stream.missingNow(), 2);
  EXPECT_EQ(stream.complete_sim_utime, 2 * kPeriodUs);  // 3 and 4 are missing
  EXPECT_EQ(tracker.observe(channel, 7, 4, 4 * kPeriodUs, true), SequenceTracker::Verdict::kNew);
  EXPECT_EQ(tracker.observe(channel, 7, 3, 3 * kPeriodUs, true), SequenceTracker::Verdict::kNew);
  EXPECT_EQ(stream.missingNow(), 0);
  EXPECT_EQ(stream.complete_sim_utime, 6 * kPeriodUs);
  EXPECT_EQ(tracker.observe(channel, 7, 4, 4 * kPeriodUs, true),
            SequenceTracker::Verdict::kDuplicate);
  EXPECT_EQ(stream.duplicates, 1);
  EXPECT_EQ(stream.received, 7);
}

TEST(SequenceTracker, OwedFromZeroCountsAMissingStartOtherwiseStartsAtFirstSeen) {
  SequenceTracker owed(true), late(false);
  owed.observe("ATT_TRUTH", 1, 3, 3 * kPeriodUs, true);
  late.observe("ATT_TRUTH", 1, 3, 3 * kPeriodUs, true);
  EXPECT_EQ(owed.totalMissingNow(), 3);
  EXPECT_EQ(owed.totalGapsDetected(), 3);
  EXPECT_EQ(owed.completeSimUtime(), -1);
  EXPECT_EQ(late.totalGapsDetected(), 0);
  EXPECT_EQ(late.completeSimUtime(), 3 * kPeriodUs);
}

TEST(SequenceTracker, GivingUpCountsTheHoleLostAndTheStreamMovesOn) {
  SequenceTracker tracker(true);
  for (std::int64_t seq : {0, 1, 4, 5}) tracker.observe("GYRO", 1, seq, seq * kPeriodUs, true);
  tracker.giveUpFront({"GYRO", 1});
  EXPECT_EQ(tracker.totalLost(), 2);
  EXPECT_EQ(tracker.totalMissingNow(), 0);
  EXPECT_EQ(tracker.completeSimUtime(), 5 * kPeriodUs);
}

TEST(SequenceTracker, CompleteTimeIsTheSlowestScheduledStreamOfTheNewestPublishers) {
  SequenceTracker tracker(false);
  for (std::int64_t k = 0; k < 10; ++k) tracker.observe("ATT_TRUTH", 1, k, k * kPeriodUs, true);
  for (std::int64_t k = 0; k < 4; ++k) tracker.observe("GYRO", 1, k, k * kPeriodUs, true);
  tracker.observe("HEARTBEAT", 9, 0, 0, false);  // unscheduled: does not hold the mark back
  EXPECT_EQ(tracker.completeSimUtime(), 3 * kPeriodUs);
  // The gyro restarts (larger publisher id): its old stream no longer holds the mark back.
  for (std::int64_t k = 0; k < 8; ++k) tracker.observe("GYRO", 2, k, (k + 2) * kPeriodUs, true);
  EXPECT_EQ(tracker.completeSimUtime(), 9 * kPeriodUs);
}

}  // namespace
}  // namespace attsim::logger
