// The models carry no LCM, so they repeat the status values of gyro_t and star_tracker_t; this
// pins the copies to the message definitions (a static_assert, so a mismatch fails the build).
#include <gtest/gtest.h>

#include "attsim/gyro_t.hpp"
#include "attsim/star_tracker_t.hpp"
#include "sensors/gyro_model.hpp"
#include "sensors/star_tracker_model.hpp"

namespace attsim {
namespace {

static_assert(gyro_t::STATUS_SATURATED == GyroStatus::kSaturated);
static_assert(gyro_t::STATUS_TRUTH_STALE == GyroStatus::kTruthStale);
static_assert(gyro_t::STATUS_TRUTH_INVALID == GyroStatus::kTruthInvalid);
static_assert(star_tracker_t::STATUS_OK == StarTrackerStatus::kOk);
static_assert(star_tracker_t::STATUS_DROPOUT == StarTrackerStatus::kDropout);
static_assert(star_tracker_t::STATUS_EXCLUSION == StarTrackerStatus::kExclusion);
static_assert(star_tracker_t::STATUS_RATE_TOO_HIGH == StarTrackerStatus::kRateTooHigh);
static_assert(star_tracker_t::STATUS_TRUTH_INVALID == StarTrackerStatus::kTruthInvalid);

TEST(SensorStatus, ModelConstantsMatchMessageDefinitions) {
  SUCCEED();
}

}  // namespace
}  // namespace attsim
