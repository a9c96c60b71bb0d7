// Rate-integrating gyro model: three orthogonal-ish axes sampled at a fixed rate.
//
// Continuous model per axis (Farrenkopf 1978; Crassidis & Junkins, "Optimal Estimation of Dynamic
// Systems", 2nd ed., §7.2.1; Markley & Crassidis 2014 §6.4):
//   omega_meas = (I + S + M) omega_true + beta + b + eta_v,   beta_dot = eta_u,
//   b_dot = -b / tau_b + eta_b   (first-order Gauss-Markov bias instability),
// eta_v, eta_u, eta_b white with densities sigma_v^2, sigma_u^2, 2 sigma_b^2 / tau_b.
//
// The model is discretised EXACTLY over each sample interval dt for the integrated angle, which
// is what a rate-integrating gyro outputs:
//   beta_{k+1} = beta_k + sigma_u sqrt(dt) N_u
//   dtheta_meas = (I + S + M) dtheta_true + (beta_{k+1} + beta_k) dt / 2
//                 + sqrt(sigma_v^2 dt + sigma_u^2 dt^3 / 12) N_v + (integral of b over dt)
// (the rate form of REFERENCES.md times dt; the dt^3/12 term is the part of the integral of the
// bias random walk not explained by the trapezoid through its end points). dtheta_true is the
// increment of the truth's running integral theta_b, so the measured mean rate is the true mean
// rate whatever the truth did inside the interval. The Gauss-Markov pair (b_{k+1}, integral of b)
// is drawn from its exact joint Gaussian (Van Loan style closed form, see gyro_model.cpp).
//
// Then, per axis: saturation clips the sensed rate at max_rate_rad_s (status flag), and the
// integrated angle is quantised to multiples of quantization_rad with the remainder carried to
// the next sample, so quantisation adds no bias (the summed output never differs from the summed
// sensed angle by more than half a quantum).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/quaternion.hpp"
#include "core/random.hpp"

namespace attsim {

// ---- Data-sheet units -> SI ----
// ARW: deg/sqrt(h) -> rad/sqrt(s) (sqrt(h) = 60 sqrt(s)).
double arwFromDegPerSqrtHour(double arw_deg_per_sqrt_hr);
// RRW: deg/h/sqrt(h) -> rad/s^1.5 (h^1.5 = 216000 s^1.5).
double rrwFromDegPerHourPerSqrtHour(double rrw_deg_per_hr_per_sqrt_hr);
// Bias, bias instability: deg/h -> rad/s.
double rateFromDegPerHour(double rate_deg_per_hr);
double rateFromDegPerSecond(double rate_deg_per_s);
// Scale factor: ppm -> dimensionless.
inline double fromPpm(double ppm) {
  return ppm * 1e-6;
}
// Three small misalignment angles -> the matrix M added to I: a sensor triad rotated by the small
// rotation vector phi relative to the body measures R_sb omega_b ~= (I - [phi x]) omega_b.
Mat3 misalignmentFromSmallAngles(const Vec3& phi_rad);

// Status bits; the same values as gyro_t.STATUS_* (tests/sensors checks that they agree).
struct GyroStatus {
  static constexpr std::int32_t kSaturated = 1;     // at least one axis clipped at max rate
  static constexpr std::int32_t kTruthStale = 2;    // set by the adapter when truth stops arriving
  static constexpr std::int32_t kTruthInvalid = 4;  // truth angle not finite; sample invalid
};

struct GyroParams {
  double rate_hz = 100.0;                // [Hz] sample rate (nominal interval 1 / rate_hz)
  double arw = std::sqrt(10.0) * 1e-7;   // [rad/sqrt(s)] angle random walk sigma_v
  double rrw = std::sqrt(10.0) * 1e-10;  // [rad/s^1.5] rate random walk sigma_u (bias walk)
  double bias_instability = 0.0;         // [rad/s] Gauss-Markov bias sigma (stationary 1-sigma)
  double bias_correlation_time = 300.0;  // [s] Gauss-Markov correlation time tau_b
  Vec3 initial_bias_b = Vec3(4.84813681109536e-7, -4.84813681109536e-7,
                             4.84813681109536e-7);  // [rad/s] beta_0 (+-0.1 deg/h, default.yaml)
  Vec3 scale_factor_ppm = Vec3::Zero();     // [ppm] scale-factor error per axis (diagonal S)
  Vec3 misalignment_rad = Vec3::Zero();     // [rad] small rotation of the triad, M = -[phi x]
  Mat3 misalignment_matrix = Mat3::Zero();  // [-] extra full matrix added to M (non-orthogonality)
  double quantization_rad = 0.0;            // [rad] output angle quantum; 0 = no quantisation
  double max_rate_rad_s = 0.5;              // [rad/s] saturation per axis, sensed (28.6 deg/s)

  // Throws std::invalid_argument naming the field when a value is out of range or not finite.
  void validate() const;
  double samplePeriod() const { return 1.0 / rate_hz; }  // [s]
  // I + S + M: maps the true angle increment to the sensed one (before noise and bias).
  Mat3 sensorMatrix() const;
};

struct GyroState {
  Vec3 theta_previous_b = Vec3::Zero();  // [rad] truth theta_b at the previous sample instant
  Vec3 rate_walk_bias_b = Vec3::Zero();  // [rad/s] beta, the rate-random-walk bias
  Vec3 markov_bias_b = Vec3::Zero();     // [rad/s] b, the Gauss-Markov bias
  Vec3 quantisation_residual_b = Vec3::Zero();  // [rad] sensed angle not yet output
  std::int64_t samples = 0;                     // [-] samples produced
};

struct GyroSample {
  Vec3 omega_b = Vec3::Zero();        // [rad/s] measured mean rate over the interval
  Vec3 delta_theta_b = Vec3::Zero();  // [rad] measured angle increment (a multiple of the quantum)
  double interval_s = 0.0;            // [s] interval length
  bool valid = false;
  std::int32_t status = 0;  // GyroStatus bits
};

class GyroModel {
 public:
  // The random stream is Random(seed, "gyro"): one run seed fixes every component.
  GyroModel(const GyroParams& params, std::uint64_t seed);

  // Reference angle for the first increment (theta_b at the start; 0 at scenario start by the
  // definition of theta_b). Call when the model starts mid-run.
  void initialize(const Vec3& theta_b);

  // One sample at the end of an interval of dt_s seconds, from the truth's running integral
  // theta_b at that instant. Advances the noise state. A non-finite theta_b gives an invalid
  // sample (status kTruthInvalid); so does the next finite one, which only re-establishes the
  // angle reference (the increment across the gap is unknown). The bias processes advance by
  // dt_s regardless, so the noise history does not depend on the truth's health.
  // Throws std::invalid_argument if dt_s is not finite and > 0.
  GyroSample sample(const Vec3& theta_b_now, double dt_s);
  // The same over the nominal interval 1 / rate_hz.
  GyroSample sample(const Vec3& theta_b_now) { return sample(theta_b_now, params_.samplePeriod()); }

  // Total bias beta + b at the last sample instant [rad/s] (for tests and truth logging).
  Vec3 currentBias_b() const { return state_.rate_walk_bias_b + state_.markov_bias_b; }
  const GyroState& state() const { return state_; }
  const GyroParams& params() const { return params_; }

 private:
  // Per-interval noise scales and Gauss-Markov moments: a pure function of dt_s (and params_),
  // recomputed only when dt_s changes (they cost two exp, two expm1 and three sqrt).
  struct IntervalConstants {
    double dt_s = 0.0;  // [s] the interval they are for; 0: not computed yet
    double angle_noise_sigma = 0.0;  // [rad] sqrt(σ_v² dt + σ_u² dt³ / 12)
    double walk_step_sigma = 0.0;    // [rad/s] σ_u sqrt(dt)
    double decay = 1.0;              // [-] e^{-dt/τ}
    double mean_integral = 0.0;      // [s] τ (1 - e^{-dt/τ})
    double l11 = 0.0, l21 = 0.0, l22 = 0.0;  // Cholesky factor of the (n_b, n_I) covariance
  };
  const IntervalConstants& intervalConstants(double dt_s);

  GyroParams params_;
  IntervalConstants interval_;
  Mat3 sensor_matrix_;
  Random random_;
  GyroState state_;
  bool reference_valid_ = true;  // theta_previous_b holds a finite truth angle
};

}  // namespace attsim
