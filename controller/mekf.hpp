// Multiplicative extended Kalman filter for attitude and gyro bias (Markley 2003, "Attitude error
// representations for Kalman filtering", JGCD 26(2); Crassidis & Junkins, Optimal Estimation of
// Dynamic Systems, ch. 7), written in this project's convention: Hamilton product, q_ib maps body
// to inertial, and the attitude error is a BODY-frame rotation on the right, q = q̂ ⊗ δq(δθ_b) (the
// textbooks write δq ⊗ q̂ because their product order is reversed).
//
// Error state x = [δθ_b; Δβ] (6), Δβ = β - β̂. With the gyro model ω̃ = ω + β + η_v, β̇ = η_u and
// ω̂ = ω̃ - β̂, the error obeys δθ̇ = -ω̂ × δθ - Δβ - η_v, Δβ̇ = η_u, so over one gyro sample with
// Δθ̂ = Δθ̃ - β̂ Δt the exact transition is Φ11 = exp(-[Δθ̂×]) = R(Δθ̂)ᵀ, Φ12 = -J_r(Δθ̂) Δt
// (J_r the right Jacobian of SO(3)), Φ22 = I — the REFERENCES.md formula, checked against a
// numerical Jacobian of the propagation in tests/controller/mekf_test.cpp.
//
// Star-tracker measurements are applied at their exposure time: the filter keeps a short history of
// gyro samples and the state after each, rolls back to the exposure instant, updates, and re-runs
// the later samples (re-applying measurements already accepted in that window).
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "controller/estimator_types.hpp"
#include "core/quaternion.hpp"

namespace attsim {

struct MekfParams {
  double gyro_arw = 3.16e-7;           // [rad/√s] σ_v, angle random walk of the gyro
  double gyro_rrw = 3.16e-10;          // [rad/s^1.5] σ_u, rate random walk (bias drift)
  double initial_bias_sigma = 4.8e-7;  // [rad/s] 1σ of the bias per axis at initialisation
  Vec3 initial_bias_b = Vec3::Zero();  // [rad/s] bias estimate at initialisation, body frame
  Quaternion q_bs;                     // [-] star-tracker sensor frame -> body frame
  double history_s = 2.0;              // [s] oldest exposure age that can still be applied
  // [-] innovation gate on d² = zᵀS⁻¹z; 30.66 is the χ²(3) quantile with tail probability 1e-6.
  double gate_threshold = 30.66;
  int max_consecutive_rejections =
      5;  // [-] this many gated-out measurements in a row re-initialise
  double tracking_sigma_factor =
      3.0;  // [-] tracking needs σ_att < factor × star-tracker σ per axis
  double tracking_bias_fraction =
      0.5;  // [-] ... and σ_bias < fraction × initial_bias_sigma per axis
  // [-] true: roll back to the exposure time; false: apply at arrival as if exposed now (for the
  // latency study; it leaves an error of about ω × latency).
  bool apply_at_exposure_time = true;
  // [-] apply the covariance reset Jacobian G = diag(I - ½[δθ×], I) after folding δθ into q̂.
  bool reset_covariance_jacobian = true;

  // Throws std::invalid_argument naming the bad field.
  void validate() const;
};

enum class MeasurementOutcome {
  kAccepted,       // used in an update
  kInitialised,    // first measurement (or first after a reset request): state initialised from it
  kReinitialised,  // too many consecutive rejections: state re-initialised from this measurement
  kRejectedOutlier,  // failed the innovation gate
  kRejectedInvalid,  // valid flag false or non-positive σ or non-finite quaternion
  kRejectedTooOld,   // exposure older than the history
  kPending,          // exposure later than the latest gyro sample: applied when the gyro gets there
};

struct MekfCounters {
  std::int64_t accepted = 0;              // measurements used in an update
  std::int64_t rejected_outliers = 0;     // gated out
  std::int64_t rejected_invalid = 0;      // flagged invalid or malformed
  std::int64_t rejected_too_old = 0;      // exposure older than the history window
  std::int64_t initialisations = 0;       // first init, requested resets and automatic re-inits
  std::int64_t invalid_gyro_samples = 0;  // propagated on the last valid rate instead
  int consecutive_rejections = 0;         // current run of gated-out measurements
};

class Mekf {
 public:
  explicit Mekf(const MekfParams& params);

  // Propagates to sample.sim_utime on the increment delta_theta_b (samples must come in time order;
  // an older or equal time is ignored). Before initialisation the sample is only stored.
  void propagate(const GyroIncrement& sample);
  // Uses a star-tracker measurement at its exposure time (see MeasurementOutcome).
  MeasurementOutcome update(const StarTrackerMeasurement& measurement);
  // The next valid measurement re-initialises the filter (P0 and the prior bias again).
  void requestReinitialisation();

  // The state at the latest gyro sample (or measurement, if no gyro sample came after it).
  AttitudeEstimate estimate() const;
  // estimate().state != kUninitialised, without forming the estimate.
  bool initialised() const { return current().initialised; }
  const MekfCounters& counters() const { return counters_; }
  // d² of the last gated measurement (accepted or not).
  double lastMahalanobisSquared() const { return last_mahalanobis_sq_; }
  const MekfParams& params() const { return params_; }

  // Φ over one gyro sample with bias-corrected increment Δθ̂ = ω̂ Δt (see header comment).
  static Mat6 transitionMatrix(const Vec3& delta_theta_hat_b, double dt_s);
  // Discrete process noise of [δθ; Δβ] over dt (Crassidis & Junkins eq 7.43 re-derived for our
  // sign):
  // [(σ_v²Δt + σ_u²Δt³/3) I, -½σ_u²Δt² I; -½σ_u²Δt² I, σ_u²Δt I].
  static Mat6 processNoise(double dt_s, double sigma_v, double sigma_u);
  // Star-tracker noise in the body frame: R_b = R_bs diag(σc², σc², σr²) R_bsᵀ.
  static Mat3 measurementNoiseBody(const Quaternion& q_bs, double sigma_cross_rad,
                                   double sigma_roll_rad);

 private:
  struct FilterState {
    std::int64_t sim_utime = 0;
    bool initialised = false;
    Quaternion q_ib;
    Vec3 bias_b = Vec3::Zero();
    Mat6 covariance = Mat6::Zero();
    Vec3 omega_measured_b = Vec3::Zero();  // last valid gyro rate, for ω̂
  };
  struct HistoryEntry {
    GyroIncrement sample;  // as used (the first one after an initialisation may be a partial interval)
    FilterState after;  // state after this sample
  };
  enum class ApplyResult { kAccepted, kRejected };

  // A FIFO of entries in one buffer that only grows: push_back/pop_front allocate nothing once it
  // holds a history window (std::deque allocates a node per HistoryEntry, ~460 B, and frees it on
  // pop: one malloc/free per gyro sample).
  class HistoryRing {
   public:
    std::size_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    HistoryEntry& operator[](std::size_t i) { return buffer_[(head_ + i) & (buffer_.size() - 1)]; }
    const HistoryEntry& operator[](std::size_t i) const {
      return buffer_[(head_ + i) & (buffer_.size() - 1)];
    }
    HistoryEntry& front() { return (*this)[0]; }
    const HistoryEntry& front() const { return (*this)[0]; }
    HistoryEntry& back() { return (*this)[size_ - 1]; }
    const HistoryEntry& back() const { return (*this)[size_ - 1]; }
    void push_back(const HistoryEntry& entry) {
      if (size_ == buffer_.size()) {
        const HistoryEntry copy = entry;  // `entry` may be one of ours: growing moves it
        grow();
        (*this)[size_++] = copy;
      } else {
        (*this)[size_++] = entry;
      }
    }
    // Appends a slot (its old contents, or default-constructed) and returns it: filled in place,
    // no HistoryEntry temporary to copy. References into the ring are invalid afterwards.
    HistoryEntry& push_back_slot() {
      if (size_ == buffer_.size()) grow();
      return (*this)[size_++];
    }
    void pop_front() {
      head_ = (head_ + 1) & (buffer_.size() - 1);
      --size_;
    }

   private:
    // Capacity a power of two (index by mask), doubled; the entries moved to the front.
    void grow() {
      std::vector<HistoryEntry> bigger(buffer_.empty() ? 16 : 2 * buffer_.size());
      for (std::size_t i = 0; i < size_; ++i) bigger[i] = (*this)[i];
      buffer_.swap(bigger);
      head_ = 0;
    }
    std::vector<HistoryEntry> buffer_;
    std::size_t head_ = 0;
    std::size_t size_ = 0;
  };

  const FilterState& current() const { return history_.empty() ? base_ : history_.back().after; }
  void propagateState(FilterState& state, const Vec3& delta_theta_b, double dt_s,
                      std::int64_t end_utime) const;
  // Propagates across `fraction` of a sample's interval (constant-rate split).
  void propagatePartial(FilterState& state, const GyroIncrement& sample, std::int64_t to_utime) const;
  ApplyResult applyMeasurement(FilterState& state, const StarTrackerMeasurement& m, bool gate);
  FilterState initialState(const StarTrackerMeasurement& m) const;
  MeasurementOutcome initialiseAt(const StarTrackerMeasurement& m, MeasurementOutcome outcome);
  MeasurementOutcome rollBackAndUpdate(const StarTrackerMeasurement& m);
  void trimHistory();
  void processPending();
  bool measurementWellFormed(const StarTrackerMeasurement& m) const;

  MekfParams params_;
  FilterState base_;  // checkpoint before the oldest retained sample
  bool has_time_ = false;
  std::int64_t history_window_us_ = 0;  // toMicroseconds(params_.history_s), set on construction
  HistoryRing history_;
  // processNoise(noise_dt_s_, params_.gyro_arw, params_.gyro_rrw): the same dt every gyro sample.
  mutable double noise_dt_s_ = -1.0;
  mutable Mat6 noise_ = Mat6::Zero();
  std::deque<StarTrackerMeasurement> accepted_in_window_;  // for re-application after a rollback
  std::deque<StarTrackerMeasurement> pending_;             // exposed after the latest gyro sample
  bool reinitialise_requested_ = false;
  Vec3 last_sensor_sigma_b_ = Vec3::Constant(1.0);  // [rad] √diag(R_b) of the last measurement
  double last_mahalanobis_sq_ = 0.0;
  MekfCounters counters_;
};

}  // namespace attsim
