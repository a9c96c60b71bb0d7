#include "sensors/star_tracker_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace attsim {

namespace {
constexpr double kRadPerDeg = 0.017453292519943295;  // pi / 180
constexpr double kRadPerArcsec = kRadPerDeg / 3600.0;
constexpr double kPi = 3.141592653589793;
constexpr double kMicrosecondsPerSecond = 1e6;
// A unit vector read from a file is unit to about this many digits.
constexpr double kUnitNormTolerance = 1e-6;

void requireRange(double value, double low, double high, const char* field) {
  if (!std::isfinite(value) || value < low || value > high) {
    throw std::invalid_argument(std::string("star_tracker: ") + field + " must be in [" +
                                std::to_string(low) + ", " + std::to_string(high) + "]");
  }
}

// Angle between two non-zero vectors in [0, pi], robust near 0 and pi (atan2 of |a x b|, a.b).
double angleBetweenVectors(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
}  // namespace

double radFromArcsec(double angle_arcsec) {
  return angle_arcsec * kRadPerArcsec;
}
double radFromDeg(double angle_deg) {
  return angle_deg * kRadPerDeg;
}

void StarTrackerParams::validate() const {
  if (!std::isfinite(rate_hz) || !(rate_hz > 0.0)) {
    throw std::invalid_argument("star_tracker: rate_hz must be finite and > 0");
  }
  requireRange(sigma_cross_rad, 0.0, 0.1, "sigma_cross_rad");
  requireRange(sigma_roll_rad, 0.0, 0.1, "sigma_roll_rad");
  requireRange(latency_s, 0.0, 1e3, "latency_s");
  requireRange(dropout_probability, 0.0, 1.0, "dropout_probability");
  requireRange(sun_exclusion_rad, 0.0, kPi, "sun_exclusion_rad");
  requireRange(earth_exclusion_margin_rad, 0.0, kPi, "earth_exclusion_margin_rad");
  requireRange(earth_radius_m, 0.0, 1e9, "earth_radius_m");
  if (!std::isfinite(max_rate_rad_s) || !(max_rate_rad_s > 0.0)) {
    throw std::invalid_argument("star_tracker: max_rate_rad_s must be finite and > 0");
  }
  if (!q_bs.allFinite() || std::abs(q_bs.norm() - 1.0) > kUnitNormTolerance) {
    throw std::invalid_argument("star_tracker: q_bs must be a unit quaternion");
  }
  // star_tracker_t defines sigma_roll about sensor z; a boresight elsewhere would make the noise
  // axes disagree with the published sigmas. Point the sensor with q_bs instead.
  if (!boresight_s.allFinite() || (boresight_s - Vec3::UnitZ()).norm() > kUnitNormTolerance) {
    throw std::invalid_argument(
        "star_tracker: boresight_s must be [0, 0, 1] (roll is about sensor z); rotate q_bs "
        "instead");
  }
}

std::int64_t StarTrackerParams::exposureSimUtime(std::int64_t index) const {
  return std::llround(static_cast<double>(index) * kMicrosecondsPerSecond / rate_hz);
}

std::int64_t StarTrackerParams::latencyUtime() const {
  return std::llround(latency_s * kMicrosecondsPerSecond);
}

StarTrackerModel::StarTrackerModel(const StarTrackerParams& params, std::uint64_t seed)
    : params_(params), random_(seed, "star_tracker") {
  params_.validate();
  q_bs_ = params_.q_bs.normalized().canonical();  // published with q4 >= 0
  latency_utime_ = params_.latencyUtime();
}

Vec3 StarTrackerModel::boresight_i(const Quaternion& q_ib) const {
  // R_ib R_bs boresight_s
  return (q_ib * q_bs_).rotate(params_.boresight_s);
}

double StarTrackerModel::sunAngle(const Quaternion& q_ib, const Vec3& sun_direction_i) const {
  return angleBetweenVectors(boresight_i(q_ib), sun_direction_i);
}

double StarTrackerModel::nadirAngle(const Quaternion& q_ib, const Vec3& position_i) const {
  return angleBetweenVectors(boresight_i(q_ib), -position_i);
}

double StarTrackerModel::earthAngularRadius(const Vec3& position_i) const {
  const double distance = position_i.norm();
  // Inside the sphere the Earth fills half the sky and more; the limb formula stops at pi/2.
  return distance <= params_.earth_radius_m ? kPi / 2.0
                                            : std::asin(params_.earth_radius_m / distance);
}

bool StarTrackerModel::sunExcluded(const Quaternion& q_ib, const Vec3& sun_direction_i) const {
  if (sun_direction_i.squaredNorm() == 0.0) return false;  // no Sun given
  return sunAngle(q_ib, sun_direction_i) < params_.sun_exclusion_rad;
}

bool StarTrackerModel::earthExcluded(const Quaternion& q_ib, const Vec3& position_i) const {
  if (!params_.earth_exclusion_enabled || position_i.squaredNorm() == 0.0) return false;
  return nadirAngle(q_ib, position_i) <
         earthAngularRadius(position_i) + params_.earth_exclusion_margin_rad;
}

StarTrackerSample StarTrackerModel::measure(const StarTrackerTruth& truth,
                                            std::int64_t exposure_sim_utime) {
  // Draw first, whatever the outcome (see header).
  const Vec3 delta_theta_s(params_.sigma_cross_rad * random_.normal(),
                           params_.sigma_cross_rad * random_.normal(),
                           params_.sigma_roll_rad * random_.normal());
  const bool dropped = random_.bernoulli(params_.dropout_probability);

  StarTrackerSample out;
  out.exposure_sim_utime = exposure_sim_utime;
  out.available_sim_utime = availableSimUtime(exposure_sim_utime);
  out.q_bs = q_bs_;
  out.sigma_cross_rad = params_.sigma_cross_rad;
  out.sigma_roll_rad = params_.sigma_roll_rad;

  const bool truth_finite = truth.q_ib.allFinite() && truth.q_ib.norm() > 0.0 &&
                            truth.omega_b.allFinite() && truth.sun_direction_i.allFinite() &&
                            truth.position_i.allFinite();
  if (!truth_finite) {
    out.status = StarTrackerStatus::kTruthInvalid;
    return out;
  }
  const Quaternion q_ib = truth.q_ib.normalized();
  // Priority: a blinded sensor reports exclusion even when also rotating too fast or dropping.
  if (sunExcluded(q_ib, truth.sun_direction_i) || earthExcluded(q_ib, truth.position_i)) {
    out.status = StarTrackerStatus::kExclusion;
    return out;
  }
  if (truth.omega_b.norm() > params_.max_rate_rad_s) {
    out.status = StarTrackerStatus::kRateTooHigh;
    return out;
  }
  if (dropped) {
    out.status = StarTrackerStatus::kDropout;
    return out;
  }
  // q_m = q_ib ⊗ q_bs ⊗ δq(δθ_s) ⊗ q_bs*  (= q_ib ⊗ δq(R_bs δθ_s))
  out.q_ib =
      (q_ib * q_bs_ * errorQuaternion(delta_theta_s) * q_bs_.conjugate()).normalized().canonical();
  out.valid = true;
  out.status = StarTrackerStatus::kOk;
  return out;
}

}  // namespace attsim
