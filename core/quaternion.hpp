// Quaternion mathematics of the seed document (shared/seeds/000_026093793b83bf70.txt), once.
//
// Storage is scalar-last, q = [q1 q2 q3 q4] = [rho; q4] = [e sin(theta/2); cos(theta/2)] (seed eq 1),
// the product is Hamilton's (eq 3, 8), and an attitude q_ib maps body coordinates to inertial ones:
// [v_i; 0] = q_ib ⊗ [v_b; 0] ⊗ q_ib* (eq 4). q and -q are the same attitude (eq 7).
//
// Kinematics (DESIGN.md §2): with body-frame rates, q̇ = ½ q ⊗ [ω_b; 0] and
// q̈ = ½ q ⊗ [α_b; -½|ω|²]. The seed's eq 32/34 (rate on the left) hold for inertial-frame ω_i, α_i.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <complex>

namespace attsim {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;
using Mat2c = Eigen::Matrix2cd;

class Quaternion {
 public:
  Quaternion() : coeffs_(0.0, 0.0, 0.0, 1.0) {}
  Quaternion(double q1, double q2, double q3, double q4) : coeffs_(q1, q2, q3, q4) {}
  explicit Quaternion(const Vec4& coeffs) : coeffs_(coeffs) {}
  Quaternion(const Vec3& rho, double q4) : coeffs_(rho.x(), rho.y(), rho.z(), q4) {}

  static Quaternion identity() { return {}; }
  // seed eq 1: rotation by angle_rad about the unit axis e (axis need not be normalised).
  static Quaternion fromAxisAngle(const Vec3& axis, double angle_rad);
  // [v; 0], the pure quaternion of a vector (eq 4).
  static Quaternion pure(const Vec3& v) { return {v, 0.0}; }
  // Exponential map: rotation vector phi = e * theta -> [e sin(theta/2); cos(theta/2)], exact.
  static Quaternion fromRotationVector(const Vec3& phi);
  // R maps the same coordinates as the quaternion (R_ib -> q_ib).
  static Quaternion fromRotationMatrix(const Mat3& rotation);
  // Scalar-last array of 4 doubles (the message layout).
  static Quaternion fromArray(const double* q) { return {q[0], q[1], q[2], q[3]}; }
  // Eigen::Quaterniond is Hamilton with the same active meaning; only the storage order differs:
  // its constructor takes (w, x, y, z) while coeffs() is [x y z w]. These two are the only bridge.
  static Quaternion fromEigen(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }
  Eigen::Quaterniond toEigen() const { return Eigen::Quaterniond(w(), x(), y(), z()); }
  void toArray(double* out) const;

  const Vec4& coeffs() const { return coeffs_; }
  Vec3 vec() const { return coeffs_.head<3>(); }  // rho
  double scalar() const { return coeffs_[3]; }     // q4
  double x() const { return coeffs_[0]; }
  double y() const { return coeffs_[1]; }
  double z() const { return coeffs_[2]; }
  double w() const { return coeffs_[3]; }

  double norm() const { return coeffs_.norm(); }
  double squaredNorm() const { return coeffs_.squaredNorm(); }
  Quaternion normalized() const { return Quaternion(coeffs_ / coeffs_.norm()); }
  bool allFinite() const { return coeffs_.allFinite(); }
  // seed eq 5: q* = [-rho; q4].
  Quaternion conjugate() const { return {-vec(), scalar()}; }
  // q^-1 = q* / |q|^2 (equal to the conjugate for a unit quaternion, eq 5).
  Quaternion inverse() const;
  // seed eq 7: the representative of {q, -q} with q4 >= 0.
  Quaternion canonical() const;

  // seed eq 8: p ⊗ q = [p4 q + q4 p + p × q ; p4 q4 - p · q]. Inline: the truth model's RK4
  // evaluates it four times per step (q̇), the MEKF per gyro sample.
  Quaternion operator*(const Quaternion& q) const {
    const Vec3 p_vec = vec();
    const Vec3 q_vec = q.vec();
    const double p4 = scalar();
    const double q4 = q.scalar();
    return {p4 * q_vec + q4 * p_vec + p_vec.cross(q_vec), p4 * q4 - p_vec.dot(q_vec)};  // seed eq 8
  }
  Quaternion operator*(double s) const { return Quaternion(coeffs_ * s); }
  Quaternion operator+(const Quaternion& q) const { return Quaternion(coeffs_ + q.coeffs_); }
  Quaternion operator-(const Quaternion& q) const { return Quaternion(coeffs_ - q.coeffs_); }
  Quaternion operator-() const { return Quaternion(-coeffs_); }

  // seed eq 4: vector part of q ⊗ [v; 0] ⊗ q^-1 (two Hamilton products).
  Vec3 rotate(const Vec3& v) const;
  // R such that R v = rotate(v); for q_ib this is R_ib.
  Mat3 toRotationMatrix() const;
  // Rotation angle in [0, pi] (the short way) and the matching rotation vector (logarithm map).
  double angle() const;
  Vec3 toRotationVector() const;

 private:
  Vec4 coeffs_;  // [q1 q2 q3 q4], scalar last
};

inline Quaternion operator*(double s, const Quaternion& q) { return q * s; }

// [v×], so that skew(a) * b = a × b.
Mat3 skew(const Vec3& v);

// ---- Independent forms of the same rotation (tests demand agreement to 1e-12) ----
// seed eq 9: v_new = (ρ·v)ρ + q4(q4 v + ρ×v) − (q4 v + ρ×v)×ρ. Inline (gravity gradient, 4 per step).
inline Vec3 rotateVectorEq9(const Quaternion& q, const Vec3& v) {
  const Vec3 rho = q.vec();
  const double q4 = q.scalar();
  const Vec3 u = q4 * v + rho.cross(v);
  return rho.dot(v) * rho + q4 * u - u.cross(rho);  // seed eq 9
}
// seed eq 14 (Rodrigues): v_new = e eᵀv + (e×v) sinθ + (I − e eᵀ) v cosθ, e a unit vector.
Vec3 rotateAxisAngle(const Vec3& axis, double angle_rad, const Vec3& v);
// seed eq 22/24: the SU(2) matrix Q of a quaternion; eq 25: its Hermitian transpose.
Mat2c su2Matrix(const Quaternion& q);
Mat2c su2Dagger(const Quaternion& q);
// eq 22 applied to a pure quaternion [v; 0], and its inverse map.
Mat2c su2FromVector(const Vec3& v);
Vec3 vectorFromSu2(const Mat2c& m);
// seed eq 26: V_new = Q V Q†.
Vec3 rotateSu2(const Quaternion& q, const Vec3& v);
// seed eq 27: det Q = |q|² (real for any q).
std::complex<double> su2Determinant(const Quaternion& q);

// ---- Kinematics (DESIGN.md §2) ----
// q̇ = ½ q ⊗ [ω_b; 0]: body-frame rate, as a gyro measures it. Inline (4 per RK4 step).
inline Quaternion quatRateFromBodyRate(const Quaternion& q, const Vec3& omega_b) {
  return (q * Quaternion::pure(omega_b)) * 0.5;
}
// seed eq 32, valid for the inertial-frame rate: q̇ = ½ [ω_i; 0] ⊗ q.
Quaternion quatRateFromInertialRate(const Quaternion& q, const Vec3& omega_i);
// q̈ = ½ q ⊗ [α_b; −½|ω|²].
Quaternion quatAccelFromBody(const Quaternion& q, const Vec3& omega_b, const Vec3& alpha_b);
// seed eq 34, valid for inertial-frame ω_i, α_i: q̈ = ½ [α_i; −½|ω|²] ⊗ q.
Quaternion quatAccelFromInertial(const Quaternion& q, const Vec3& omega_i, const Vec3& alpha_i);
// Inverses of eq 32/34 in body form: ω_b = 2 vec(q* ⊗ q̇), α_b = 2 vec(q* ⊗ q̈) (|q| = 1).
Vec3 bodyRateFromQuatRate(const Quaternion& q, const Quaternion& q_dot);
Vec3 bodyAccelFromQuatAccel(const Quaternion& q, const Quaternion& q_ddot);
// Exact propagation over dt at constant body rate: q(t+dt) = q ⊗ exp(ω_b dt).
Quaternion propagateWithBodyRate(const Quaternion& q, const Vec3& omega_b, double dt);

// ---- Errors and interpolation ----
// Body-frame small-angle error δθ with q = q_ref ⊗ δq(δθ): δθ = 2 vec(q_ref* ⊗ q), sign-canonical.
Vec3 attitudeErrorVector(const Quaternion& q_ref, const Quaternion& q);
// The error rotation δq(δθ) for a body-frame rotation vector (exact exponential).
inline Quaternion errorQuaternion(const Vec3& dtheta_b) {
  return Quaternion::fromRotationVector(dtheta_b);
}
// Angle in [0, pi] between two attitudes.
double angleBetween(const Quaternion& p, const Quaternion& q);
// Spherical linear interpolation the short way, t in [0, 1].
Quaternion slerp(const Quaternion& p, const Quaternion& q, double t);

}  // namespace attsim
