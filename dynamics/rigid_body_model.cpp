#include "dynamics/rigid_body_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/random.hpp"

namespace attsim::dynamics {

namespace {

// A wheel axis written with a few decimals (e.g. a pyramid's 0.5774) is accepted and normalised;
// anything further from unit length is a mistake worth reporting.
constexpr double kAxisNormTolerance = 1e-3;
// Inertia read from a file is symmetric only to its printed digits; beyond this it is a typo.
constexpr double kInertiaSymmetryTolerance = 1e-9;
// A step must be a whole number of µs so that time stays an exact integer.
constexpr double kStepWholeUsTolerance = 1e-6;
// Initial attitudes from a file carry ~7 digits; a norm further from 1 than this is an error.
constexpr double kInitialQuatNormTolerance = 1e-3;
// A checkpoint comes from a normalised state; a larger deviation means a corrupted blob.
constexpr double kRestoredQuatNormTolerance = 1e-6;
constexpr std::size_t kMaxWheels = kMaxWheelCount;
// The speed limiter is skipped for a wheel whose predicted speed is this far (relative to the
// magnitudes involved) inside its limit: there its exact check cannot bind, whatever its rounding
// (~1e-16 relative), so the result is bit-identical to running it.
constexpr double kLimiterSkipMargin = 1e-9;
constexpr const char* kBlobMagic = "attsim.dynamics.State";
constexpr const char* kBlobVersion = "v1";

void requireFinite(double value, const std::string& field) {
  if (!std::isfinite(value)) throw std::invalid_argument(field + " must be finite");
}
void requireFinite(const Vec3& value, const std::string& field) {
  if (!value.allFinite()) throw std::invalid_argument(field + " must be finite");
}

bool finiteAndBounded(double value, double bound) {
  return std::isfinite(value) && std::abs(value) <= bound;
}

// Smallest eigenvalue of a symmetric matrix (its positive-definiteness margin).
Vec3 symmetricEigenvalues(const Mat3& m) {
  return Eigen::SelfAdjointEigenSolver<Mat3>(m, Eigen::EigenvaluesOnly).eigenvalues();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Parameters

void ReactionWheelParams::validate(const std::string& prefix) const {
  requireFinite(axis_b, prefix + ".axis_b");
  if (std::abs(axis_b.norm() - 1.0) > kAxisNormTolerance) {
    throw std::invalid_argument(prefix + ".axis_b must be a unit vector");
  }
  requireFinite(inertia, prefix + ".inertia");
  if (!(inertia > 0.0)) throw std::invalid_argument(prefix + ".inertia must be > 0");
  requireFinite(max_torque, prefix + ".max_torque");
  if (!(max_torque >= 0.0)) throw std::invalid_argument(prefix + ".max_torque must be >= 0");
  requireFinite(max_speed, prefix + ".max_speed");
  if (!(max_speed > 0.0)) throw std::invalid_argument(prefix + ".max_speed must be > 0");
  requireFinite(viscous_friction, prefix + ".viscous_friction");
  if (!(viscous_friction >= 0.0)) {
    throw std::invalid_argument(prefix + ".viscous_friction must be >= 0");
  }
}

std::int64_t Params::stepUs() const {
  return std::llround(step * 1e6);
}

void Params::validate() const {
  requireFinite(step, "step");
  if (!(step > 0.0)) throw std::invalid_argument("step must be > 0");
  if (stepUs() < 1 ||
      std::abs(step * 1e6 - static_cast<double>(stepUs())) > kStepWholeUsTolerance) {
    throw std::invalid_argument("step must be a whole number of microseconds");
  }

  if (!inertia_b.allFinite()) throw std::invalid_argument("inertia_b must be finite");
  const double scale = inertia_b.cwiseAbs().maxCoeff();
  if ((inertia_b - inertia_b.transpose()).cwiseAbs().maxCoeff() >
      kInertiaSymmetryTolerance * scale) {
    throw std::invalid_argument("inertia_b must be symmetric");
  }
  const Vec3 principal = symmetricEigenvalues(inertia_b);  // ascending
  if (!(principal[0] > 0.0)) throw std::invalid_argument("inertia_b must be positive definite");
  // A real mass distribution has I_max <= I_min + I_mid (triangle inequality of principal moments).
  if (principal[2] > (principal[0] + principal[1]) * (1.0 + kInertiaSymmetryTolerance)) {
    throw std::invalid_argument("inertia_b violates the triangle inequality of principal moments");
  }

  if (wheels.size() > kMaxWheels) throw std::invalid_argument("wheels: at most 127 wheels");
  Mat3 spin_excluded = inertia_b;
  for (std::size_t k = 0; k < wheels.size(); ++k) {
    const std::string prefix = "wheels[" + std::to_string(k) + "]";
    wheels[k].validate(prefix);
    const Vec3 a = wheels[k].axis_b.normalized();
    spin_excluded -= wheels[k].inertia * a * a.transpose();
  }
  if (!(symmetricEigenvalues(spin_excluded)[0] > 0.0)) {
    throw std::invalid_argument(
        "wheels: rotor inertias exceed inertia_b (inertia_b includes the rotors, see the header)");
  }

  orbit.validate();
  requireFinite(disturbances.constant_torque_b, "disturbances.constant_torque_b");
  requireFinite(disturbances.torque_noise_sigma, "disturbances.torque_noise_sigma");
  if (!(disturbances.torque_noise_sigma >= 0.0)) {
    throw std::invalid_argument("disturbances.torque_noise_sigma must be >= 0");
  }
  requireFinite(max_command_magnitude, "max_command_magnitude");
  if (!(max_command_magnitude > 0.0)) {
    throw std::invalid_argument("max_command_magnitude must be > 0");
  }
}

// ---------------------------------------------------------------------------------------------
// State blob: one "key value..." line per field, doubles as C99 hex floats (exact round trip).

namespace {

std::string hexDouble(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%a", value);
  return buffer;
}

void writeVec3(std::ostringstream& out, const char* key, const Vec3& v) {
  out << key << ' ' << hexDouble(v.x()) << ' ' << hexDouble(v.y()) << ' ' << hexDouble(v.z())
      << '\n';
}

void writeList(std::ostringstream& out, const char* key, const std::vector<double>& values) {
  out << key << ' ' << values.size();
  for (double v : values) out << ' ' << hexDouble(v);
  out << '\n';
}

class BlobReader {
 public:
  explicit BlobReader(const std::string& blob) : in_(blob) {}

  void expectKey(const char* key) {
    const std::string token = next(key);
    if (token != key) fail(std::string("expected '") + key + "', found '" + token + "'");
  }
  double readDouble(const char* key) {
    const std::string token = next(key);
    errno = 0;
    char* end = nullptr;
    const double value = std::strtod(token.c_str(), &end);
    if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE) {
      fail(std::string("bad number '") + token + "' in " + key);
    }
    return value;
  }
  std::int64_t readInt(const char* key) {
    const std::string token = next(key);
    errno = 0;
    char* end = nullptr;
    const long long value = std::strtoll(token.c_str(), &end, 10);
    if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE) {
      fail(std::string("bad integer '") + token + "' in " + key);
    }
    return value;
  }
  Vec3 readVec3(const char* key) {
    expectKey(key);
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = readDouble(key);
    return v;
  }
  std::vector<double> readList(const char* key) {
    expectKey(key);
    const std::int64_t count = readInt(key);
    if (count < 0 || count > static_cast<std::int64_t>(kMaxWheels))
      fail(std::string("bad count in ") + key);
    std::vector<double> values(static_cast<std::size_t>(count));
    for (double& v : values) v = readDouble(key);
    return values;
  }
  void expectEnd() {
    std::string extra;
    if (in_ >> extra) fail("unexpected trailing '" + extra + "'");
  }

 private:
  std::string next(const char* key) {
    std::string token;
    if (!(in_ >> token)) fail(std::string("truncated at ") + key);
    return token;
  }
  [[noreturn]] static void fail(const std::string& why) {
    throw std::invalid_argument("dynamics state blob: " + why);
  }
  std::istringstream in_;
};

}  // namespace

std::string State::serialize() const {
  std::ostringstream out;
  out << kBlobMagic << ' ' << kBlobVersion << '\n';
  out << "step_count " << step_count << '\n';
  out << "q_ib";
  for (int i = 0; i < 4; ++i) out << ' ' << hexDouble(q_ib.coeffs()[i]);
  out << '\n';
  writeVec3(out, "omega_b", omega_b);
  writeList(out, "wheel_speed", wheel_speed);
  writeVec3(out, "theta_b", theta_b);
  writeVec3(out, "command_torque_b", command_torque_b);
  writeList(out, "command_wheel_torque", command_wheel_torque);
  writeVec3(out, "external_torque_b", external_torque_b);
  return out.str();
}

State State::deserialize(const std::string& blob) {
  BlobReader in(blob);
  in.expectKey(kBlobMagic);
  in.expectKey(kBlobVersion);
  State s;
  in.expectKey("step_count");
  s.step_count = in.readInt("step_count");
  in.expectKey("q_ib");
  Vec4 q;
  for (int i = 0; i < 4; ++i) q[i] = in.readDouble("q_ib");
  s.q_ib = Quaternion(q);
  s.omega_b = in.readVec3("omega_b");
  s.wheel_speed = in.readList("wheel_speed");
  s.theta_b = in.readVec3("theta_b");
  s.command_torque_b = in.readVec3("command_torque_b");
  s.command_wheel_torque = in.readList("command_wheel_torque");
  s.external_torque_b = in.readVec3("external_torque_b");
  in.expectEnd();
  return s;
}

// ---------------------------------------------------------------------------------------------
// Model

RigidBodyModel::RigidBodyModel(Params params)
    : params_((params.validate(), std::move(params))),
      orbit_(params_.orbit),
      step_us_(params_.stepUs()),
      dt_(static_cast<double>(step_us_) * 1e-6),
      orbit_angle_(orbit_, step_us_, kOrbitAnchorSteps) {
  // validate() guarantees at most kMaxWheels; the min tells the compiler too (its allocation-size
  // warning cannot see the check).
  const std::size_t n = std::min(params_.wheels.size(), kMaxWheels);
  const auto count = static_cast<Eigen::Index>(n);
  axes_b_.resize(3, count);
  wheel_inertia_.resize(count);
  friction_.resize(count);
  max_torque_.resize(count);
  Mat3 spin_excluded_b = params_.inertia_b;
  for (std::size_t k = 0; k < n; ++k) {
    ReactionWheelParams& wheel = params_.wheels[k];
    const auto i = static_cast<Eigen::Index>(k);
    wheel.axis_b.normalize();
    axes_b_.col(i) = wheel.axis_b;
    wheel_inertia_[i] = wheel.inertia;
    friction_[i] = wheel.viscous_friction;
    max_torque_[i] = wheel.max_torque;
    spin_excluded_b -= wheel.inertia * wheel.axis_b * wheel.axis_b.transpose();
  }
  inertia_spin_excluded_inv_b_ = spin_excluded_b.inverse();
  inv_wheel_inertia_ = wheel_inertia_.cwiseInverse();
  inv_inertia_axes_b_ = inertia_spin_excluded_inv_b_ * axes_b_;
  speed_gain_.resize(count);
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    const Vec3& a = params_.wheels[k].axis_b;
    speed_gain_[i] = 1.0 / wheel_inertia_[i] + a.dot(inertia_spin_excluded_inv_b_ * a);
  }
  // The limiter's skip test, |Ω + dt Ω̇| + m (|Ω| + dt |Ω̇|) <= Ω_max − m (Ω_max + dt M_kk τ_max)
  // with m = kLimiterSkipMargin: the constant side once here.
  limiter_skip_bound_.resize(count);
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    const ReactionWheelParams& wheel = params_.wheels[k];
    limiter_skip_bound_[i] =
        wheel.max_speed -
        kLimiterSkipMargin * (wheel.max_speed + dt_ * (speed_gain_[i] * wheel.max_torque));
  }
  frictionless_ = (friction_.array() == 0.0).all();
  noise_stream_seed_ = Random(params_.seed, "dynamics.torque_noise").nextU64();
  gravity_coefficient_ = orbit_.gravityGradientCoefficient();
  const double half_step_angle = 0.5 * orbit_.meanMotion() * dt_;  // [rad] n h / 2
  cos_half_step_ = std::cos(half_step_angle);
  sin_half_step_ = std::sin(half_step_angle);
  cos_step_ = std::cos(2.0 * half_step_angle);
  sin_step_ = std::sin(2.0 * half_step_angle);

  state_.wheel_speed.assign(n, 0.0);
  state_.command_wheel_torque.assign(n, 0.0);
}

double RigidBodyModel::time() const {
  return static_cast<double>(timeUs()) * 1e-6;
}

void RigidBodyModel::setInitialConditions(const Quaternion& q_ib, const Vec3& omega_b,
                                          const std::vector<double>& wheel_speed) {
  if (!q_ib.allFinite() || std::abs(q_ib.norm() - 1.0) > kInitialQuatNormTolerance) {
    throw std::invalid_argument("initial q_ib must be a finite unit quaternion");
  }
  requireFinite(omega_b, "initial omega_b");
  if (!wheel_speed.empty() && wheel_speed.size() != numWheels()) {
    throw std::invalid_argument("initial wheel_speed must have one entry per wheel");
  }
  for (double w : wheel_speed) requireFinite(w, "initial wheel_speed");
  State s;
  s.q_ib = q_ib.normalized();
  s.omega_b = omega_b;
  s.wheel_speed = wheel_speed.empty() ? std::vector<double>(numWheels(), 0.0) : wheel_speed;
  s.command_wheel_torque.assign(numWheels(), 0.0);
  state_ = std::move(s);
  orbit_angle_.seek(0);
  first_stage_step_ = -1;
}

void RigidBodyModel::checkSizes(const State& state) const {
  if (state.wheel_speed.size() != numWheels() || state.command_wheel_torque.size() != numWheels()) {
    throw std::invalid_argument(
        "state: wheel_speed / command_wheel_torque size != number of wheels");
  }
}

void RigidBodyModel::setState(const State& state) {
  checkSizes(state);
  if (state.step_count < 0) throw std::invalid_argument("state.step_count must be >= 0");
  if (!state.q_ib.allFinite() || std::abs(state.q_ib.norm() - 1.0) > kRestoredQuatNormTolerance) {
    throw std::invalid_argument("state.q_ib must be a finite unit quaternion");
  }
  requireFinite(state.omega_b, "state.omega_b");
  requireFinite(state.theta_b, "state.theta_b");
  requireFinite(state.command_torque_b, "state.command_torque_b");
  requireFinite(state.external_torque_b, "state.external_torque_b");
  for (double w : state.wheel_speed) requireFinite(w, "state.wheel_speed");
  for (double t : state.command_wheel_torque) requireFinite(t, "state.command_wheel_torque");
  state_ = state;
  orbit_angle_.seek(state_.step_count);
  first_stage_step_ = -1;
}

bool RigidBodyModel::setCommand(const ActuatorCommand& command) {
  const double bound = params_.max_command_magnitude;
  for (int i = 0; i < 3; ++i) {
    if (!finiteAndBounded(command.torque_b[i], bound)) return false;
  }
  if (command.wheel_torque.size() != numWheels()) return false;
  for (double t : command.wheel_torque) {
    if (!finiteAndBounded(t, bound)) return false;
  }
  state_.command_torque_b = command.torque_b;
  state_.command_wheel_torque = command.wheel_torque;
  first_stage_step_ = -1;
  return true;
}

bool RigidBodyModel::setExternalTorque(const Vec3& torque_b) {
  for (int i = 0; i < 3; ++i) {
    if (!finiteAndBounded(torque_b[i], params_.max_command_magnitude)) return false;
  }
  state_.external_torque_b = torque_b;
  first_stage_step_ = -1;
  return true;
}

Vec3 RigidBodyModel::noiseTorque_b(std::int64_t step_count) const {
  const double density = params_.disturbances.torque_noise_sigma;
  if (density == 0.0) return Vec3::Zero();
  // One generator per step, seeded from (stream, step): the noise is a pure function of the step
  // index, so a restored checkpoint draws exactly what the original run drew, with no RNG state
  // to save. White noise of density σ held over dt has standard deviation σ/√dt.
  Random rng(noise_stream_seed_ + static_cast<std::uint64_t>(step_count));
  const double sigma = density / std::sqrt(dt_);
  const double x = rng.normal(), y = rng.normal(), z = rng.normal();
  return sigma * Vec3(x, y, z);
}

template <int N>
struct RigidBodyModel::StageRates {
  Vec4 q_dot;
  Vec3 omega_dot;
  WheelVector<N> wheel_accel;
};

template <int N>
struct RigidBodyModel::RotorTerms {  // fixed N only (a placeholder for Eigen::Dynamic)
  static constexpr int kSize = N == Eigen::Dynamic ? 1 : N;
  double torque[kSize];  // [N m] u_k
  double torque_b[3];    // [N m] Σ a_k u_k
  double accel[kSize];   // [rad/s^2] u_k / Jw_k
};

RigidBodyModel::HeldTorques RigidBodyModel::heldTorques() const {
  HeldTorques held;
  held.control_b = numWheels() == 0 ? state_.command_torque_b : Vec3::Zero();
  held.noise_b = noiseTorque_b(state_.step_count);
  held.external_b = held.control_b + params_.disturbances.constant_torque_b +
                    state_.external_torque_b + held.noise_b;
  return held;
}

template <int N>
RigidBodyModel::WheelVector<N> RigidBodyModel::heldMotorTorque() const {
  const auto n = static_cast<Eigen::Index>(numWheels());
  WheelVector<N> torque(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double limit = max_torque_[k];
    torque[k] = std::clamp(state_.command_wheel_torque[static_cast<std::size_t>(k)], -limit, limit);
  }
  return torque;
}

template <int N>
bool RigidBodyModel::applySpeedLimits(const WheelVector<N>& wheel_speed,
                                      WheelVector<N>& motor_torque, StageRates<N>& rates) const {
  // The drive's speed limiter: choose each motor torque (within ±max_torque) so that the speed
  // predicted one step ahead, Ω_k + dt Ω̇_k, stays within ±max_speed. Ω̇ is linear in the motor
  // torques, ∂Ω̇_j/∂τ_k = M_jk = δ_jk / Jw_k + a_j·J_s⁻¹a_k, so the rates evaluated with the clipped
  // commands are corrected exactly for every change. The limiter may brake a wheel that the
  // body's own acceleration (other wheels, external torque) would carry past its limit.
  const auto n = static_cast<Eigen::Index>(numWheels());
  const auto far_inside = [&](Eigen::Index k) {
    // Far inside the limit the clamp below cannot bind: skip it when |Ω + dt Ω̇| is within
    // Ω_max by kLimiterSkipMargin times the magnitudes involved (Ω_max, |Ω|, dt |Ω̇|,
    // dt M_kk τ_max; the constant part in limiter_skip_bound_). NaN or infinite values fail this
    // test and take the exact path.
    const double speed = wheel_speed[k];
    const double accel = rates.wheel_accel[k];
    return std::abs(speed + dt_ * accel) +
               kLimiterSkipMargin * (std::abs(speed) + dt_ * std::abs(accel)) <=
           limiter_skip_bound_[k];
  };
  if constexpr (N != Eigen::Dynamic) {  // the usual case, every wheel far inside: one pass
    bool all_far_inside = true;
    for (int k = 0; k < N; ++k) all_far_inside &= far_inside(k);
    if (all_far_inside) return false;
  }
  const Eigen::Map<const Eigen::Matrix<double, 3, N>> axes(axes_b_.data(), 3, n);
  bool changed = false;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (far_inside(k)) continue;
    const double speed = wheel_speed[k];
    const double accel = rates.wheel_accel[k];
    const ReactionWheelParams& wheel = params_.wheels[static_cast<std::size_t>(k)];
    const double gain = speed_gain_[k];  // M_kk
    const double free_accel = accel - gain * motor_torque[k];
    const double highest = ((wheel.max_speed - speed) / dt_ - free_accel) / gain;
    const double lowest = ((-wheel.max_speed - speed) / dt_ - free_accel) / gain;
    const double torque = std::clamp(std::clamp(motor_torque[k], lowest, highest),
                                     -wheel.max_torque, wheel.max_torque);
    const double change = torque - motor_torque[k];
    if (change == 0.0) continue;
    changed = true;
    motor_torque[k] = torque;
    const auto inv_inertia_axis = inv_inertia_axes_b_.col(k);
    rates.omega_dot -= inv_inertia_axis * change;
    for (Eigen::Index j = 0; j < n; ++j) {
      rates.wheel_accel[j] += axes.col(j).dot(inv_inertia_axis) * change;
    }
    rates.wheel_accel[k] += change / wheel_inertia_[k];
  }
  return changed;
}

namespace {

// Sums in the order Eigen 3.4 (SSE2, no FMA) evaluates the expressions that evaluate<N> was first
// written with, so that the straight-line kernel below gives the same sums: a strided row of a
// small fixed-size product is reduced by halves (x0 + (x1 + x2), (x0 + x1) + (x2 + x3)), rows 0
// and 1 of a column-major product accumulate column by column, a contiguous 3-vector dot product
// is (x0 + x1) + x2.
template <int L>
inline double sumByHalves(const double* x) {
  if constexpr (L == 1) {
    return x[0];
  } else {
    return sumByHalves<L / 2>(x) + sumByHalves<L - L / 2>(x + L / 2);
  }
}
inline double dot3(const double* a, const double* b) {
  return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
}
// y = M x for column-major M (3 x C), in Eigen's order (rows 0, 1 by columns, row 2 by halves).
template <int C>
inline void mulColMajor3(const double* m, const double* x, double* y) {
  double y0 = m[0] * x[0], y1 = m[1] * x[0];
  for (int c = 1; c < C; ++c) {
    y0 = y0 + m[3 * c] * x[c];
    y1 = y1 + m[3 * c + 1] * x[c];
  }
  double row2[C];
  for (int c = 0; c < C; ++c) row2[c] = m[3 * c + 2] * x[c];
  y[0] = y0;
  y[1] = y1;
  y[2] = sumByHalves<C>(row2);
}
inline void cross3(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

}  // namespace

// Without friction u_k = τ_k − 0 · Ω_k is τ_k, the same at every stage of a step: its terms once
// per step, the same bits as evaluateFixed computes them, provided no τ_k is −0 (−0 − (−0) is +0,
// which the once-per-step value would not reproduce; then this returns false and evaluateFixed
// computes them per stage). Finite wheel speeds assumed (0 · ∞ is NaN).
template <int N>
bool RigidBodyModel::rotorTerms(const WheelVector<N>& motor_torque, RotorTerms<N>& terms) const {
  for (int k = 0; k < N; ++k) {
    if (motor_torque[k] == 0.0 && std::signbit(motor_torque[k])) return false;
    terms.torque[k] = motor_torque[k];
    terms.accel[k] = terms.torque[k] * inv_wheel_inertia_[k];
  }
  mulColMajor3<N>(axes_b_.data(), terms.torque, terms.torque_b);
  return true;
}

// evaluate<N> for a fixed wheel count, written out on plain doubles (no temporaries, the gravity
// gradient inline): the sums in the order of the Eigen form kept for other counts, but the
// divisions by |q|² and Jw_k as products with reciprocals (a division's latency and throughput
// cost far more than a product's; equal to rounding).
template <int N>
void RigidBodyModel::evaluateFixed(const Vec3* nadir_i, const Vec4& q_in, const Vec3& omega_in,
                                   const WheelVector<N>& wheel_speed,
                                   const WheelVector<N>& motor_torque,
                                   const Vec3& torque_external_b, StageRates<N>& rates,
                                   Vec3* torque_gravity_b, const RotorTerms<N>* rotor) const {
  const double* axes = axes_b_.data();  // column k = a_k
  const double* wheel_inertia = wheel_inertia_.data();
  const double* friction = friction_.data();
  const double* inertia_b = params_.inertia_b.data();  // column-major
  const double q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  const double w[3] = {omega_in[0], omega_in[1], omega_in[2]};
  // u_k = τ_k − c_k Ω_k, Σ a_k u_k (from `rotor` if given); Jw_k Ω_k
  RotorTerms<N> stage_rotor;
  if (rotor == nullptr) {
    for (int k = 0; k < N; ++k) {
      stage_rotor.torque[k] = motor_torque[k] - friction[k] * wheel_speed[k];
    }
    mulColMajor3<N>(axes, stage_rotor.torque, stage_rotor.torque_b);
  }
  const double* rotor_torque = rotor != nullptr ? rotor->torque : stage_rotor.torque;
  const double* rotor_torque_b = rotor != nullptr ? rotor->torque_b : stage_rotor.torque_b;
  double wheel_momentum[N];
  for (int k = 0; k < N; ++k) wheel_momentum[k] = wheel_inertia[k] * wheel_speed[k];
  // h_b = J ω + Σ a_k Jw_k Ω_k   (eq 1)
  double j_omega[3], axes_momentum[3], h[3];
  mulColMajor3<3>(inertia_b, w, j_omega);
  mulColMajor3<N>(axes, wheel_momentum, axes_momentum);
  for (int i = 0; i < 3; ++i) h[i] = j_omega[i] + axes_momentum[i];
  double torque[3] = {torque_external_b[0], torque_external_b[1], torque_external_b[2]};
  if (nadir_i != nullptr) {
    // gravityGradientTorqueFromNadir_b(gravity_coefficient_, *nadir_i, q, J), written out
    // (with · 1/|q|² for its / |q|²).
    const double v[3] = {(*nadir_i)[0], (*nadir_i)[1], (*nadir_i)[2]};
    const double norm2 = (q[0] * q[0] + q[2] * q[2]) + (q[1] * q[1] + q[3] * q[3]);
    const double rho[3] = {-q[0], -q[1], -q[2]};  // q* = [−ρ; q4], seed eq 9 with q*
    const double q4 = q[3];
    double rho_x_v[3], u[3], u_x_rho[3], nadir_b[3];
    cross3(rho, v, rho_x_v);
    for (int i = 0; i < 3; ++i) u[i] = q4 * v[i] + rho_x_v[i];
    const double rho_dot_v = dot3(rho, v);
    cross3(u, rho, u_x_rho);
    const double inv_norm2 = 1.0 / norm2;
    for (int i = 0; i < 3; ++i) {
      nadir_b[i] = (rho_dot_v * rho[i] + q4 * u[i] - u_x_rho[i]) * inv_norm2;
    }
    double j_nadir[3], gg[3];
    mulColMajor3<3>(inertia_b, nadir_b, j_nadir);
    cross3(nadir_b, j_nadir, gg);
    for (int i = 0; i < 3; ++i) {
      gg[i] = gravity_coefficient_ * gg[i];
      torque[i] = torque[i] + gg[i];
    }
    if (torque_gravity_b != nullptr) *torque_gravity_b = Vec3(gg[0], gg[1], gg[2]);
  } else if (torque_gravity_b != nullptr) {
    *torque_gravity_b = Vec3::Zero();
  }
  // J_s ω̇ = τ_ext − ω × h − Σ a_k u_k
  double w_x_h[3], net[3], omega_dot[3];
  cross3(w, h, w_x_h);
  for (int i = 0; i < 3; ++i) net[i] = (torque[i] - w_x_h[i]) - rotor_torque_b[i];
  mulColMajor3<3>(inertia_spin_excluded_inv_b_.data(), net, omega_dot);
  // Ω̇_k = u_k / Jw_k − a_k·ω̇
  double wheel_accel[N];
  for (int k = 0; k < N; ++k) {
    const double rotor_accel =
        rotor != nullptr ? rotor->accel[k] : rotor_torque[k] * inv_wheel_inertia_[k];
    wheel_accel[k] = rotor_accel - dot3(axes + 3 * k, omega_dot);
  }
  // q̇ = ½ q ⊗ [ω_b; 0] (seed eq 8 with the pure quaternion's scalar 0, as quatRateFromBodyRate)
  double q_x_w[3], q_dot[4];
  cross3(q, w, q_x_w);
  const double zero = 0.0;
  for (int i = 0; i < 3; ++i) q_dot[i] = ((q[3] * w[i] + zero * q[i]) + q_x_w[i]) * 0.5;
  q_dot[3] = (q[3] * zero - dot3(q, w)) * 0.5;
  // Stored last: nothing read above can alias the output.
  for (int i = 0; i < 3; ++i) rates.omega_dot[i] = omega_dot[i];
  for (int k = 0; k < N; ++k) rates.wheel_accel[k] = wheel_accel[k];
  for (int i = 0; i < 4; ++i) rates.q_dot[i] = q_dot[i];
}

template <int N>
void RigidBodyModel::evaluate(const Vec3* nadir_i, const Vec4& q, const Vec3& omega_b,
                              const WheelVector<N>& wheel_speed,
                              const WheelVector<N>& motor_torque, const Vec3& torque_external_b,
                              StageRates<N>& rates, Vec3* torque_gravity_b,
                              [[maybe_unused]] const RotorTerms<N>* rotor) const {
  if constexpr (N != Eigen::Dynamic) {
    evaluateFixed<N>(nadir_i, q, omega_b, wheel_speed, motor_torque, torque_external_b, rates,
                     torque_gravity_b, rotor);
    return;
  }
  const auto n = static_cast<Eigen::Index>(numWheels());
  const Eigen::Map<const Eigen::Matrix<double, 3, N>> axes(axes_b_.data(), 3, n);
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> wheel_inertia(wheel_inertia_.data(), n);
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> friction(friction_.data(), n);
  const Mat3& inertia_b = params_.inertia_b;
  // u_k = τ_k − c_k Ω_k, the net axial torque on each rotor.
  const WheelVector<N> rotor_torque = motor_torque - friction.cwiseProduct(wheel_speed);
  const Vec3 h_b = inertia_b * omega_b +
                   axes.lazyProduct(wheel_inertia.cwiseProduct(wheel_speed));  // eq (1)
  const Vec3 rotor_torque_b = axes.lazyProduct(rotor_torque);                  // Σ a_k u_k
  Vec3 torque_b = torque_external_b;
  if (nadir_i != nullptr) {
    const Vec3 gg_b =
        gravityGradientTorqueFromNadir_b(gravity_coefficient_, *nadir_i, Quaternion(q), inertia_b);
    torque_b += gg_b;
    if (torque_gravity_b != nullptr) *torque_gravity_b = gg_b;
  } else if (torque_gravity_b != nullptr) {
    *torque_gravity_b = Vec3::Zero();
  }
  // J_s ω̇ = τ_ext − ω × h − Σ a_k u_k
  rates.omega_dot = inertia_spin_excluded_inv_b_ * (torque_b - omega_b.cross(h_b) - rotor_torque_b);
  // Ω̇_k = u_k / Jw_k − a_k·ω̇
  rates.wheel_accel =
      rotor_torque.cwiseQuotient(wheel_inertia) - axes.transpose().lazyProduct(rates.omega_dot);
  rates.q_dot = quatRateFromBodyRate(Quaternion(q), omega_b).coeffs();  // q̇ = ½ q ⊗ [ω_b; 0]
}

template <int N>
void RigidBodyModel::stepWith() {
  const auto n = static_cast<Eigen::Index>(numWheels());
  const HeldTorques held = heldTorques();
  WheelVector<N> motor_torque = heldMotorTorque<N>();
  const double h = dt_;
  const Vec4 q0 = state_.q_ib.coeffs();
  const Vec3 w0 = state_.omega_b;
  const WheelVector<N> speed0 =
      Eigen::Map<const Eigen::Matrix<double, N, 1>>(state_.wheel_speed.data(), n);

  // Orbit nadir at the stage times t0, t0 + h/2 (stages 2 and 3) and t0 + h: cos/sin at t0
  // (orbit_angle_) and the angle-addition formulas with the constant n h/2 and n h (a few ulp
  // more).
  Vec3 nadir_i[3];
  const Vec3* nadir[3] = {nullptr, nullptr, nullptr};
  if (params_.disturbances.gravity_gradient) {
    const double c0 = orbit_angle_.cosU(), s0 = orbit_angle_.sinU();
    nadir_i[0] = orbit_.nadirFromAngle_i(c0, s0);
    nadir_i[1] = orbit_.nadirAhead_i(c0, s0, cos_half_step_, sin_half_step_);
    nadir_i[2] = orbit_.nadirAhead_i(c0, s0, cos_step_, sin_step_);
    for (int i = 0; i < 3; ++i) nadir[i] = &nadir_i[i];
  }

  // Without friction the rotor torques are the same at every stage (rotorTerms).
  RotorTerms<N> rotor_terms;
  const RotorTerms<N>* rotor = nullptr;
  if constexpr (N != Eigen::Dynamic) {
    if (frictionless_ && rotorTerms<N>(motor_torque, rotor_terms)) rotor = &rotor_terms;
  }

  // Classical RK4 (stage weights 1/6, 1/3, 1/3, 1/6).
  StageRates<N> k1, k2, k3, k4;
  bool first_stage_known = false;
  if constexpr (N != Eigen::Dynamic) {
    if (first_stage_step_ == state_.step_count) {  // truth() evaluated it (first_stage_)
      first_stage_known = true;
      k1.q_dot = first_stage_.q_dot;
      k1.omega_dot = first_stage_.omega_dot;
      bool limited = false;
      for (int k = 0; k < N; ++k) {
        k1.wheel_accel[k] = first_stage_.wheel_accel[k];
        limited = limited || first_stage_.motor_torque[k] != motor_torque[k];
        motor_torque[k] = first_stage_.motor_torque[k];
      }
      if (limited && rotor != nullptr && !rotorTerms<N>(motor_torque, rotor_terms)) {
        rotor = nullptr;
      }
    }
  }
  if (!first_stage_known) {
    evaluate<N>(nadir[0], q0, w0, speed0, motor_torque, held.external_b, k1, nullptr, rotor);
    if (n > 0 && applySpeedLimits<N>(speed0, motor_torque, k1) && rotor != nullptr) {
      if constexpr (N != Eigen::Dynamic) {
        if (!rotorTerms<N>(motor_torque, rotor_terms)) rotor = nullptr;
      }
    }
  }
  // The stage states and the combination element by element (the same operations, in the
  // same order, as the vector expressions they replace; fixed counts unroll).
  const Eigen::Index nw = N == Eigen::Dynamic ? n : Eigen::Index{N};
  Vec4 q_stage;
  WheelVector<N> speed_stage(nw);
  const auto stage_state = [&](double c, const StageRates<N>& k, Vec3& w_stage) {
    for (int i = 0; i < 4; ++i) q_stage[i] = q0[i] + c * k.q_dot[i];
    for (int i = 0; i < 3; ++i) w_stage[i] = w0[i] + c * k.omega_dot[i];
    for (Eigen::Index j = 0; j < nw; ++j) speed_stage[j] = speed0[j] + c * k.wheel_accel[j];
  };
  const double c2 = 0.5 * h;
  Vec3 w2, w3, w4;
  stage_state(c2, k1, w2);
  evaluate<N>(nadir[1], q_stage, w2, speed_stage, motor_torque, held.external_b, k2, nullptr,
              rotor);
  stage_state(c2, k2, w3);
  evaluate<N>(nadir[1], q_stage, w3, speed_stage, motor_torque, held.external_b, k3, nullptr,
              rotor);
  stage_state(h, k3, w4);
  evaluate<N>(nadir[2], q_stage, w4, speed_stage, motor_torque, held.external_b, k4, nullptr,
              rotor);

  // x1 = x0 + h/6 (((k1 + 2 k2) + 2 k3) + k4)
  const double w6 = h / 6.0;
  const auto combine = [w6](double x0, double r1, double r2, double r3, double r4) {
    return x0 + w6 * (((r1 + 2.0 * r2) + 2.0 * r3) + r4);
  };
  double q1[4];
  for (int i = 0; i < 4; ++i) {
    q1[i] = combine(q0[i], k1.q_dot[i], k2.q_dot[i], k3.q_dot[i], k4.q_dot[i]);
  }
  if (params_.normalize_quaternion) {  // x · (1 / sqrt(|x|²)) if |x|² > 0 (one division)
    const double norm2 = (q1[0] * q1[0] + q1[2] * q1[2]) + (q1[1] * q1[1] + q1[3] * q1[3]);
    if (norm2 > 0.0) {
      const double inv_norm = 1.0 / std::sqrt(norm2);
      for (double& c : q1) c = c * inv_norm;
    }
  }
  state_.q_ib = Quaternion(q1[0], q1[1], q1[2], q1[3]);
  for (int i = 0; i < 3; ++i) {
    state_.omega_b[i] =
        combine(w0[i], k1.omega_dot[i], k2.omega_dot[i], k3.omega_dot[i], k4.omega_dot[i]);
    state_.theta_b[i] = combine(state_.theta_b[i], w0[i], w2[i], w3[i], w4[i]);  // θ̇_b = ω_b
  }
  double* speed = state_.wheel_speed.data();
  for (Eigen::Index j = 0; j < nw; ++j) {
    speed[j] = combine(speed0[j], k1.wheel_accel[j], k2.wheel_accel[j], k3.wheel_accel[j],
                       k4.wheel_accel[j]);
  }
  ++state_.step_count;
  orbit_angle_.next();
}

void RigidBodyModel::step() {
  switch (numWheels()) {
    case 3:
      stepWith<3>();
      break;
    case 4:
      stepWith<4>();
      break;
    default:
      stepWith<Eigen::Dynamic>();
      break;
  }
}

void RigidBodyModel::advance(std::int64_t steps) {
  for (std::int64_t i = 0; i < steps; ++i) step();
}

template <int N>
Truth RigidBodyModel::truthWith() const {
  const std::size_t n = numWheels();
  const auto count = static_cast<Eigen::Index>(n);
  const HeldTorques held = heldTorques();
  WheelVector<N> motor_torque = heldMotorTorque<N>();
  const WheelVector<N> speed =
      Eigen::Map<const Eigen::Matrix<double, N, 1>>(state_.wheel_speed.data(), count);
  StageRates<N> rates;
  Vec3 gravity_b;
  const double t = time();
  // The same nadir as the next step's first stage (so alpha_b is that stage's ω̇); the position
  // from a true sincos, bit-identical to orbit_.position_i(t).
  double cos_u = 1.0, sin_u = 0.0;
  orbit_.argumentOfLatitude(t, &cos_u, &sin_u);
  const Vec3 nadir_i = orbit_.nadirFromAngle_i(orbit_angle_.cosU(), orbit_angle_.sinU());
  const Vec3* nadir = params_.disturbances.gravity_gradient ? &nadir_i : nullptr;
  evaluate<N>(nadir, state_.q_ib.coeffs(), state_.omega_b, speed, motor_torque, held.external_b,
              rates, &gravity_b);
  if (n > 0) applySpeedLimits<N>(speed, motor_torque, rates);
  if constexpr (N != Eigen::Dynamic) {
    static_assert(N <= FirstStage::kMaxFixedWheels, "FirstStage holds the fixed wheel counts");
    first_stage_.q_dot = rates.q_dot;
    first_stage_.omega_dot = rates.omega_dot;
    for (int k = 0; k < N; ++k) {
      first_stage_.wheel_accel[k] = rates.wheel_accel[k];
      first_stage_.motor_torque[k] = motor_torque[k];
    }
    first_stage_step_ = state_.step_count;
  }

  Truth out;
  out.step_count = state_.step_count;
  out.time_us = timeUs();
  out.q_ib = state_.q_ib.canonical();
  out.omega_b = state_.omega_b;
  out.alpha_b = rates.omega_dot;
  out.torque_control_b = held.control_b;
  out.torque_disturbance_b = gravity_b + params_.disturbances.constant_torque_b +
                             state_.external_torque_b + held.noise_b;
  out.wheel_speed = state_.wheel_speed;
  out.wheel_torque.assign(motor_torque.data(), motor_torque.data() + n);
  out.h_total_b = params_.inertia_b * state_.omega_b;
  double rotor_energy = 0.0;
  for (Eigen::Index k = 0; k < count; ++k) {
    const Vec3 a = axes_b_.col(k);
    const double wheel_speed = speed[k];
    out.torque_control_b -= a * motor_torque[k];
    out.torque_friction_b += a * (friction_[k] * wheel_speed);
    out.h_total_b += a * (wheel_inertia_[k] * wheel_speed);
    const double rotor_momentum = wheel_inertia_[k] * (a.dot(state_.omega_b) + wheel_speed);  // g_k
    out.h_wheels_b += a * rotor_momentum;
    rotor_energy += 0.5 * rotor_momentum * rotor_momentum / wheel_inertia_[k];
  }
  // T = ½ ωᵀ J_s ω + ½ Σ g_k² / Jw_k, with J_s ω = J ω − Σ a_k Jw_k (a_k·ω).
  const Vec3 body_momentum_b = out.h_total_b - out.h_wheels_b;  // = J_s ω
  out.kinetic_energy = 0.5 * state_.omega_b.dot(body_momentum_b) + rotor_energy;
  out.h_total_i = state_.q_ib.rotate(out.h_total_b);
  out.theta_b = state_.theta_b;
  out.position_i = orbit_.positionFromAngle_i(cos_u, sin_u);
  return out;
}

Truth RigidBodyModel::truth() const {
  switch (numWheels()) {
    case 3:
      return truthWith<3>();
    case 4:
      return truthWith<4>();
    default:
      return truthWith<Eigen::Dynamic>();
  }
}

}  // namespace attsim::dynamics
