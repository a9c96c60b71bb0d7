#include "core/quaternion.hpp"

#include <cmath>

namespace attsim {

namespace {
// Below this angle the exponential and logarithm use their Taylor series (error ~ angle^4 / 3840).
constexpr double kSmallAngle = 1e-6;
}  // namespace

Quaternion Quaternion::fromAxisAngle(const Vec3& axis, double angle_rad) {
  const Vec3 e = axis.normalized();
  return {e * std::sin(0.5 * angle_rad), std::cos(0.5 * angle_rad)};  // seed eq 1
}

Quaternion Quaternion::fromRotationVector(const Vec3& phi) {
  const double theta = phi.norm();
  if (theta < kSmallAngle) {
    const double t2 = theta * theta;
    return Quaternion(phi * (0.5 - t2 / 48.0), 1.0 - t2 / 8.0).normalized();
  }
  return {phi * (std::sin(0.5 * theta) / theta), std::cos(0.5 * theta)};
}

Quaternion Quaternion::fromRotationMatrix(const Mat3& rotation) {
  // Eigen uses Shepperd's branch-free-of-catastrophe method; same Hamilton/active meaning as ours.
  return fromEigen(Eigen::Quaterniond(rotation)).normalized().canonical();
}

void Quaternion::toArray(double* out) const {
  for (int i = 0; i < 4; ++i) out[i] = coeffs_[i];
}

Quaternion Quaternion::inverse() const { return conjugate() * (1.0 / squaredNorm()); }

Quaternion Quaternion::canonical() const { return scalar() < 0.0 ? -*this : *this; }

Vec3 Quaternion::rotate(const Vec3& v) const { return ((*this) * pure(v) * inverse()).vec(); }

Mat3 Quaternion::toRotationMatrix() const {
  const Vec3 rho = vec();
  const double q4 = scalar();
  // Expanding eq 9 in v: (q4² − ρᵀρ) I + 2 ρρᵀ + 2 q4 [ρ×], divided by |q|² for non-unit q.
  return ((q4 * q4 - rho.squaredNorm()) * Mat3::Identity() + 2.0 * rho * rho.transpose() +
          2.0 * q4 * skew(rho)) /
         squaredNorm();
}

double Quaternion::angle() const {
  const Quaternion c = canonical();
  return 2.0 * std::atan2(c.vec().norm(), c.scalar());
}

Vec3 Quaternion::toRotationVector() const {
  const Quaternion c = canonical();
  const Vec3 rho = c.vec();
  const double n = rho.norm();
  if (n < kSmallAngle * c.scalar()) {
    // 2 atan(n / q4) / n = (2 / q4)(1 - n²/(3 q4²) + ...)
    const double r2 = (n * n) / (c.scalar() * c.scalar());
    return rho * (2.0 / c.scalar()) * (1.0 - r2 / 3.0);
  }
  return rho * (2.0 * std::atan2(n, c.scalar()) / n);
}

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

Vec3 rotateAxisAngle(const Vec3& axis, double angle_rad, const Vec3& v) {
  const Vec3 e = axis.normalized();
  const Mat3 eet = e * e.transpose();
  return eet * v + e.cross(v) * std::sin(angle_rad) +
         (Mat3::Identity() - eet) * v * std::cos(angle_rad);  // seed eq 14
}

namespace {
using C = std::complex<double>;
// seed eq 22: i -> diag(i, -i), j -> [[0, 1], [-1, 0]], k -> [[0, i], [i, 0]], 1 -> U.
Mat2c su2Of(double q1, double q2, double q3, double q4) {
  Mat2c m;
  m << C(q4, q1), C(q2, q3), C(-q2, q3), C(q4, -q1);  // seed eq 24
  return m;
}
}  // namespace

Mat2c su2Matrix(const Quaternion& q) { return su2Of(q.x(), q.y(), q.z(), q.w()); }

Mat2c su2Dagger(const Quaternion& q) { return su2Matrix(q).adjoint(); }  // seed eq 25

Mat2c su2FromVector(const Vec3& v) { return su2Of(v.x(), v.y(), v.z(), 0.0); }

Vec3 vectorFromSu2(const Mat2c& m) { return {m(0, 0).imag(), m(0, 1).real(), m(0, 1).imag()}; }

Vec3 rotateSu2(const Quaternion& q, const Vec3& v) {
  // seed eq 26 with Q† = Q^-1 for a unit quaternion; divide by det Q = |q|² otherwise.
  const Mat2c v_new = su2Matrix(q) * su2FromVector(v) * su2Dagger(q) / q.squaredNorm();
  return vectorFromSu2(v_new);
}

std::complex<double> su2Determinant(const Quaternion& q) { return su2Matrix(q).determinant(); }

Quaternion quatRateFromInertialRate(const Quaternion& q, const Vec3& omega_i) {
  return (Quaternion::pure(omega_i) * q) * 0.5;  // seed eq 32
}

Quaternion quatAccelFromBody(const Quaternion& q, const Vec3& omega_b, const Vec3& alpha_b) {
  return (q * Quaternion(alpha_b, -0.5 * omega_b.squaredNorm())) * 0.5;
}

Quaternion quatAccelFromInertial(const Quaternion& q, const Vec3& omega_i, const Vec3& alpha_i) {
  return (Quaternion(alpha_i, -0.5 * omega_i.squaredNorm()) * q) * 0.5;  // seed eq 34
}

Vec3 bodyRateFromQuatRate(const Quaternion& q, const Quaternion& q_dot) {
  return 2.0 * (q.conjugate() * q_dot).vec();
}

Vec3 bodyAccelFromQuatAccel(const Quaternion& q, const Quaternion& q_ddot) {
  return 2.0 * (q.conjugate() * q_ddot).vec();
}

Quaternion propagateWithBodyRate(const Quaternion& q, const Vec3& omega_b, double dt) {
  return q * Quaternion::fromRotationVector(omega_b * dt);
}

Vec3 attitudeErrorVector(const Quaternion& q_ref, const Quaternion& q) {
  const Quaternion dq = (q_ref.conjugate() * q).canonical();
  return 2.0 * dq.vec();
}

double angleBetween(const Quaternion& p, const Quaternion& q) {
  return (p.conjugate() * q).angle();
}

Quaternion slerp(const Quaternion& p, const Quaternion& q, double t) {
  const Quaternion delta = (p.conjugate() * q).canonical();  // short way
  return p * Quaternion::fromRotationVector(delta.toRotationVector() * t);
}

}  // namespace attsim
