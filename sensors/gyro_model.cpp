#include "sensors/gyro_model.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace attsim {

namespace {
constexpr double kRadPerDeg = 0.017453292519943295;  // pi / 180
constexpr double kSecondsPerHour = 3600.0;
constexpr double kSqrtSecondsPerSqrtHour = 60.0;
// Below this dt / tau the closed forms of the Gauss-Markov moments lose digits to cancellation
// (terms of order x cancel to leave order x^3); their Taylor series are exact to ~x^3 relative.
constexpr double kMarkovSeriesThreshold = 1e-3;

void requireFinite(double value, const char* field) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument(std::string("gyro: ") + field + " must be finite");
  }
}
void requireNonNegative(double value, const char* field) {
  requireFinite(value, field);
  if (value < 0.0) throw std::invalid_argument(std::string("gyro: ") + field + " must be >= 0");
}
void requirePositive(double value, const char* field) {
  requireFinite(value, field);
  if (!(value > 0.0)) throw std::invalid_argument(std::string("gyro: ") + field + " must be > 0");
}

// Exact one-interval moments of a first-order Gauss-Markov process b with stationary sigma and
// correlation time tau, b_dot = -b/tau + w, E[w w] = 2 sigma^2 / tau, over dt, given b_k:
//   b_{k+1} = e^{-x} b_k + n_b,   I = integral of b over dt = tau (1 - e^{-x}) b_k + n_I,
// with x = dt/tau and (n_b, n_I) zero-mean Gaussian with
//   Var n_b    = sigma^2 (1 - e^{-2x})
//   Cov(n_b,I) = 2 sigma^2 tau [(1 - e^{-x}) - (1 - e^{-2x}) / 2]
//   Var n_I    = 2 sigma^2 tau^2 [x - 2 (1 - e^{-x}) + (1 - e^{-2x}) / 2]
// (integrate the impulse responses e^{-u/tau} and tau (1 - e^{-u/tau}) against each other).
struct MarkovStep {
  double decay = 1.0;                      // e^{-x}
  double mean_integral = 0.0;              // tau (1 - e^{-x}): multiplies b_k in I
  double l11 = 0.0, l21 = 0.0, l22 = 0.0;  // Cholesky factor of the (n_b, n_I) covariance
};

MarkovStep markovStep(double sigma, double tau, double dt) {
  MarkovStep step;
  const double x = dt / tau;
  const double one_minus_e1 = -std::expm1(-x);
  const double one_minus_e2 = -std::expm1(-2.0 * x);
  step.decay = std::exp(-x);
  step.mean_integral = tau * one_minus_e1;
  const double var_b = sigma * sigma * one_minus_e2;
  double cov_bracket, var_bracket;
  if (x < kMarkovSeriesThreshold) {
    cov_bracket = x * x / 2.0 - x * x * x / 2.0 + 7.0 * x * x * x * x / 24.0;
    var_bracket = x * x * x / 3.0 - x * x * x * x / 4.0 + 7.0 * x * x * x * x * x / 60.0;
  } else {
    cov_bracket = one_minus_e1 - one_minus_e2 / 2.0;
    var_bracket = x - 2.0 * one_minus_e1 + one_minus_e2 / 2.0;
  }
  const double cov_bi = 2.0 * sigma * sigma * tau * cov_bracket;
  const double var_i = 2.0 * sigma * sigma * tau * tau * var_bracket;
  step.l11 = std::sqrt(var_b);
  step.l21 = step.l11 > 0.0 ? cov_bi / step.l11 : 0.0;
  step.l22 = std::sqrt(std::max(0.0, var_i - step.l21 * step.l21));
  return step;
}
}  // namespace

double arwFromDegPerSqrtHour(double arw_deg_per_sqrt_hr) {
  return arw_deg_per_sqrt_hr * kRadPerDeg / kSqrtSecondsPerSqrtHour;
}
double rrwFromDegPerHourPerSqrtHour(double rrw_deg_per_hr_per_sqrt_hr) {
  return rrw_deg_per_hr_per_sqrt_hr * kRadPerDeg / (kSecondsPerHour * kSqrtSecondsPerSqrtHour);
}
double rateFromDegPerHour(double rate_deg_per_hr) {
  return rate_deg_per_hr * kRadPerDeg / kSecondsPerHour;
}
double rateFromDegPerSecond(double rate_deg_per_s) {
  return rate_deg_per_s * kRadPerDeg;
}

Mat3 misalignmentFromSmallAngles(const Vec3& phi_rad) {
  return -skew(phi_rad);
}

void GyroParams::validate() const {
  requirePositive(rate_hz, "rate_hz");
  requireNonNegative(arw, "arw");
  requireNonNegative(rrw, "rrw");
  requireNonNegative(bias_instability, "bias_instability");
  requirePositive(bias_correlation_time, "bias_correlation_time");
  requireNonNegative(quantization_rad, "quantization_rad");
  requirePositive(max_rate_rad_s, "max_rate_rad_s");
  for (int i = 0; i < 3; ++i) {
    requireFinite(initial_bias_b[i], "initial_bias_b");
    requireFinite(scale_factor_ppm[i], "scale_factor_ppm");
    requireFinite(misalignment_rad[i], "misalignment_rad");
  }
  if (!misalignment_matrix.allFinite()) {
    throw std::invalid_argument("gyro: misalignment_matrix must be finite");
  }
  // The model is linear in small errors; a sensor matrix far from I is a configuration mistake
  // (degrees entered as radians, ppm entered as a fraction).
  constexpr double kMaxSmallError = 0.1;
  if ((sensorMatrix() - Mat3::Identity()).cwiseAbs().maxCoeff() > kMaxSmallError) {
    throw std::invalid_argument(
        "gyro: scale_factor_ppm / misalignment exceed 0.1 (check units: ppm, rad)");
  }
}

Mat3 GyroParams::sensorMatrix() const {
  Mat3 scale = Mat3::Zero();
  for (int i = 0; i < 3; ++i) scale(i, i) = fromPpm(scale_factor_ppm[i]);
  return Mat3::Identity() + scale + misalignmentFromSmallAngles(misalignment_rad) +
         misalignment_matrix;
}

GyroModel::GyroModel(const GyroParams& params, std::uint64_t seed)
    : params_(params), random_(seed, "gyro") {
  params_.validate();
  sensor_matrix_ = params_.sensorMatrix();
  state_.rate_walk_bias_b = params_.initial_bias_b;
  // The Gauss-Markov bias starts from its stationary distribution: it has been running since
  // power-on. The draws happen whatever the parameters so the noise streams line up across
  // configurations of the same seed.
  for (int i = 0; i < 3; ++i) state_.markov_bias_b[i] = params_.bias_instability * random_.normal();
}

void GyroModel::initialize(const Vec3& theta_b) {
  state_.theta_previous_b = theta_b;
  reference_valid_ = theta_b.allFinite();
}

const GyroModel::IntervalConstants& GyroModel::intervalConstants(double dt_s) {
  if (dt_s == interval_.dt_s) return interval_;
  const double sigma_v = params_.arw, sigma_u = params_.rrw;
  IntervalConstants c;
  c.dt_s = dt_s;
  // Per-interval noise scales (Farrenkopf): the white angle noise over dt and the
  // part of the bias walk's integral not captured by the trapezoid, variance sigma_u^2 dt^3 / 12.
  c.angle_noise_sigma =
      std::sqrt(sigma_v * sigma_v * dt_s + sigma_u * sigma_u * dt_s * dt_s * dt_s / 12.0);
  c.walk_step_sigma = sigma_u * std::sqrt(dt_s);
  const MarkovStep markov =
      markovStep(params_.bias_instability, params_.bias_correlation_time, dt_s);
  c.decay = markov.decay;
  c.mean_integral = markov.mean_integral;
  c.l11 = markov.l11;
  c.l21 = markov.l21;
  c.l22 = markov.l22;
  interval_ = c;
  return interval_;
}

GyroSample GyroModel::sample(const Vec3& theta_b_now, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    throw std::invalid_argument("gyro: sample interval must be finite and > 0");
  }
  const IntervalConstants& markov = intervalConstants(dt_s);
  const double angle_noise_sigma = markov.angle_noise_sigma;
  const double walk_step_sigma = markov.walk_step_sigma;

  Vec3 bias_angle_b, noise_angle_b;
  for (int i = 0; i < 3; ++i) {
    // Fixed draw order per axis (N_u, N_v, N_b1, N_b2) for reproducibility.
    const double n_u = random_.normal(), n_v = random_.normal();
    const double n_b1 = random_.normal(), n_b2 = random_.normal();
    const double beta_k = state_.rate_walk_bias_b[i];
    const double beta_next = beta_k + walk_step_sigma * n_u;
    const double b_k = state_.markov_bias_b[i];
    const double b_next = markov.decay * b_k + markov.l11 * n_b1;
    const double markov_integral =
        markov.mean_integral * b_k + markov.l21 * n_b1 + markov.l22 * n_b2;
    bias_angle_b[i] = 0.5 * (beta_k + beta_next) * dt_s + markov_integral;
    noise_angle_b[i] = angle_noise_sigma * n_v;
    state_.rate_walk_bias_b[i] = beta_next;
    state_.markov_bias_b[i] = b_next;
  }
  ++state_.samples;

  GyroSample out;
  out.interval_s = dt_s;
  if (!theta_b_now.allFinite() || !reference_valid_) {
    // No truth increment can be formed: report invalid and resynchronise on the next finite angle.
    out.valid = false;
    out.status = GyroStatus::kTruthInvalid;
    if (theta_b_now.allFinite()) {
      state_.theta_previous_b = theta_b_now;
      reference_valid_ = true;
    } else {
      reference_valid_ = false;
    }
    return out;
  }

  const Vec3 delta_theta_true_b = theta_b_now - state_.theta_previous_b;
  state_.theta_previous_b = theta_b_now;
  Vec3 sensed_b = sensor_matrix_ * delta_theta_true_b + bias_angle_b + noise_angle_b;

  const double max_angle = params_.max_rate_rad_s * dt_s;
  const double quantum = params_.quantization_rad;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(sensed_b[i]) > max_angle) {
      sensed_b[i] = std::copysign(max_angle, sensed_b[i]);
      out.status |= GyroStatus::kSaturated;
    }
    if (quantum > 0.0) {
      // Quantise the integrated angle; the remainder stays in the sensor for the next sample.
      const double accumulated = sensed_b[i] + state_.quantisation_residual_b[i];
      const double output = quantum * std::round(accumulated / quantum);
      state_.quantisation_residual_b[i] = accumulated - output;
      sensed_b[i] = output;
    }
  }
  out.delta_theta_b = sensed_b;
  out.omega_b = sensed_b / dt_s;
  out.valid = true;
  return out;
}

}  // namespace attsim
