// Property tests of core/quaternion.hpp against the seed document
// (shared/seeds/000_026093793b83bf70.txt, "seed eq N") and DESIGN.md §2.
// Every property runs over kSamples seeded random quaternions and vectors drawn with attsim::Random.
#include "core/quaternion.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "core/random.hpp"

namespace attsim {
namespace {

constexpr int kSamples = 1000;
constexpr std::uint64_t kSeed = 20240611;
// DESIGN.md §2: independent forms of the same rotation agree to 1e-12. Each form is a few dozen
// double operations on O(1) numbers, so the rounding difference is ~1e-15; 1e-12 leaves margin
// for vectors up to |v| ~ 10 used below.
constexpr double kAgree = 1e-12;
// Pure algebraic identities on O(1) inputs (a handful of roundings).
constexpr double kAlgebra = 1e-13;

Quaternion randomUnitQuaternion(Random& rng) {
  // Normalised 4-D Gaussian: uniform on S^3, so every attitude and both signs of q4 occur.
  const Vec4 c(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  return Quaternion(c.normalized());
}

// A quaternion of random norm in [0.2, 5): for the identities that hold without unit norm.
Quaternion randomQuaternion(Random& rng) {
  return randomUnitQuaternion(rng) * rng.uniform(0.2, 5.0);
}

Vec3 randomVector(Random& rng, double scale = 1.0) {
  return scale * Vec3(rng.normal(), rng.normal(), rng.normal());
}

double distance(const Quaternion& a, const Quaternion& b) { return (a.coeffs() - b.coeffs()).norm(); }
// Distance between attitudes, blind to the sign ambiguity of eq 7.
double attitudeDistance(const Quaternion& a, const Quaternion& b) {
  return std::min(distance(a, b), distance(a, -b));
}

// Axis and angle of a unit quaternion read from seed eq 1 (no library log involved).
void axisAngleOf(const Quaternion& q, Vec3* axis, double* angle) {
  const double s = q.vec().norm();
  *axis = q.vec() / s;
  *angle = 2.0 * std::atan2(s, q.scalar());
}

// Measured values are recorded in the test XML (--gtest_output=xml) in scientific notation.
std::string sci(double x) {
  std::ostringstream out;
  out << std::setprecision(4) << std::scientific << x;
  return out.str();
}

const Quaternion kI(1, 0, 0, 0), kJ(0, 1, 0, 0), kK(0, 0, 1, 0), kOne(0, 0, 0, 1);

// ============================ seed eq 1–8: the algebra ============================

TEST(QuaternionAlgebra, FromAxisAngleIsEq1) {
  Random rng(kSeed, "eq1");
  for (int n = 0; n < kSamples; ++n) {
    const Vec3 e = randomVector(rng).normalized();
    const double theta = rng.uniform(0.0, M_PI);
    const Quaternion q = Quaternion::fromAxisAngle(e * rng.uniform(0.1, 3.0), theta);  // axis normalised
    EXPECT_LT((q.vec() - e * std::sin(theta / 2)).norm(), kAlgebra);
    EXPECT_NEAR(q.scalar(), std::cos(theta / 2), kAlgebra);
    EXPECT_NEAR(q.norm(), 1.0, kAlgebra);
    EXPECT_NEAR(q.angle(), theta, 1e-12);
  }
}

TEST(QuaternionAlgebra, ComponentsAreCoefficientsOfIJKAndOneEq2) {
  Random rng(kSeed, "eq2");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomQuaternion(rng);
    const Quaternion built = q.x() * kI + q.y() * kJ + q.z() * kK + q.w() * kOne;
    EXPECT_EQ(built.coeffs(), q.coeffs());
  }
}

TEST(QuaternionAlgebra, BasisProductsFollowHamiltonRulesEq3) {
  // i² = j² = k² = ijk = −1; ij = k, jk = i, ki = j; and anticommutation ji = −k, kj = −i, ik = −j.
  EXPECT_EQ((kI * kI).coeffs(), (-kOne).coeffs());
  EXPECT_EQ((kJ * kJ).coeffs(), (-kOne).coeffs());
  EXPECT_EQ((kK * kK).coeffs(), (-kOne).coeffs());
  EXPECT_EQ((kI * kJ * kK).coeffs(), (-kOne).coeffs());
  EXPECT_EQ((kI * kJ).coeffs(), kK.coeffs());
  EXPECT_EQ((kJ * kK).coeffs(), kI.coeffs());
  EXPECT_EQ((kK * kI).coeffs(), kJ.coeffs());
  EXPECT_EQ((kJ * kI).coeffs(), (-kK).coeffs());
  EXPECT_EQ((kK * kJ).coeffs(), (-kI).coeffs());
  EXPECT_EQ((kI * kK).coeffs(), (-kJ).coeffs());
  EXPECT_EQ((kOne * kI).coeffs(), kI.coeffs());
}

TEST(QuaternionAlgebra, ProductVectorFormEq8EqualsBilinearExpansionOfEq3Table) {
  // Expand p ⊗ q = Σ p_a q_b (e_a e_b) with the basis table of eq 3 written out here by hand,
  // independently of operator*: row a, column b -> (sign, index) of e_a e_b, basis order i j k 1.
  struct Entry { double sign; int index; };
  const Entry table[4][4] = {
      {{-1, 3}, {+1, 2}, {-1, 1}, {+1, 0}},  // i·i = −1, i·j = k, i·k = −j, i·1 = i
      {{-1, 2}, {-1, 3}, {+1, 0}, {+1, 1}},  // j·i = −k, j·j = −1, j·k = i, j·1 = j
      {{+1, 1}, {-1, 0}, {-1, 3}, {+1, 2}},  // k·i = j, k·j = −i, k·k = −1, k·1 = k
      {{+1, 0}, {+1, 1}, {+1, 2}, {+1, 3}},  // 1·e = e
  };
  Random rng(kSeed, "eq8");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomQuaternion(rng), q = randomQuaternion(rng);
    Vec4 expanded = Vec4::Zero();
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        expanded[table[a][b].index] += table[a][b].sign * p.coeffs()[a] * q.coeffs()[b];
    EXPECT_LT(((p * q).coeffs() - expanded).norm(), kAlgebra * 25.0);  // |p||q| up to 25
  }
}

TEST(QuaternionAlgebra, ProductIsAssociativeAndNormMultiplicative) {
  Random rng(kSeed, "assoc");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomUnitQuaternion(rng), q = randomUnitQuaternion(rng),
                     r = randomUnitQuaternion(rng);
    EXPECT_LT(distance((p * q) * r, p * (q * r)), kAlgebra);
    const Quaternion a = randomQuaternion(rng), b = randomQuaternion(rng);
    EXPECT_NEAR((a * b).norm(), a.norm() * b.norm(), kAlgebra * a.norm() * b.norm());
  }
}

TEST(QuaternionAlgebra, ConjugateIsInverseForUnitQuaternionEq5) {
  Random rng(kSeed, "eq5");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    EXPECT_EQ(q.conjugate().vec(), -q.vec());
    EXPECT_EQ(q.conjugate().scalar(), q.scalar());
    EXPECT_LT(distance(q.conjugate(), q.inverse()), kAlgebra);
    EXPECT_LT(distance(q * q.conjugate(), kOne), kAlgebra);
    EXPECT_LT(distance(q.conjugate() * q, kOne), kAlgebra);
    // For a non-unit quaternion the conjugate is no longer the inverse; inverse() still is.
    const Quaternion a = q * 2.5;
    EXPECT_LT(distance(a * a.inverse(), kOne), kAlgebra);
    EXPECT_GT(distance(a.conjugate(), a.inverse()), 0.1);
  }
}

TEST(QuaternionAlgebra, InverseOfProductReversesOrderEq6) {
  Random rng(kSeed, "eq6");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomUnitQuaternion(rng), q = randomUnitQuaternion(rng);
    EXPECT_LT(distance((p * q).inverse(), q.inverse() * p.inverse()), kAlgebra);
    EXPECT_LT(distance((p * q).conjugate(), q.conjugate() * p.conjugate()), kAlgebra);
    const Quaternion a = randomQuaternion(rng), b = randomQuaternion(rng);  // non-unit too
    const double scale = (a.inverse().norm() * b.inverse().norm());
    EXPECT_LT(distance((a * b).inverse(), b.inverse() * a.inverse()), kAlgebra * scale);
  }
}

TEST(QuaternionAlgebra, NegatedQuaternionRotatesIdenticallyEq7AndCanonicalHasNonNegativeScalar) {
  Random rng(kSeed, "eq7");
  int negative_scalars = 0;
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 v = randomVector(rng, 3.0);
    EXPECT_LT((q.rotate(v) - (-q).rotate(v)).norm(), kAgree);
    EXPECT_LT((q.toRotationMatrix() - (-q).toRotationMatrix()).norm(), kAgree);
    const Quaternion c = q.canonical();
    EXPECT_GE(c.scalar(), 0.0);
    EXPECT_EQ(c.coeffs(), (q.scalar() < 0 ? -q : q).coeffs());
    EXPECT_EQ((-q).canonical().coeffs(), c.coeffs());
    negative_scalars += q.scalar() < 0;
  }
  EXPECT_GT(negative_scalars, kSamples / 4);  // the sample really exercised both signs
}

// ============================ seed eq 4, 9, 14, 24–26: one rotation, five forms ==========

TEST(QuaternionRotation, FiveRotationFormsAgree) {
  Random rng(kSeed, "forms");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 v = randomVector(rng, 3.0);
    Vec3 axis;
    double angle;
    axisAngleOf(q, &axis, &angle);  // seed eq 1
    const Vec3 eq4 = q.rotate(v);
    EXPECT_LT((rotateVectorEq9(q, v) - eq4).norm(), kAgree) << "eq 9, sample " << n;
    EXPECT_LT((rotateAxisAngle(axis, angle, v) - eq4).norm(), kAgree) << "eq 14, sample " << n;
    EXPECT_LT((rotateSu2(q, v) - eq4).norm(), kAgree) << "eq 26, sample " << n;
    EXPECT_LT((q.toRotationMatrix() * v - eq4).norm(), kAgree) << "R v, sample " << n;
    EXPECT_NEAR(eq4.norm(), v.norm(), kAgree);  // a rotation does not scale
  }
}

TEST(QuaternionRotation, SandwichOfPureQuaternionIsPureEq4) {
  Random rng(kSeed, "eq4");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 v = randomVector(rng, 3.0);
    const Quaternion sandwich = q * Quaternion::pure(v) * q.inverse();
    EXPECT_NEAR(sandwich.scalar(), 0.0, kAgree);
    EXPECT_LT((sandwich.vec() - q.rotate(v)).norm(), kAgree);
    // q_ib maps body to inertial; its conjugate maps back.
    EXPECT_LT((q.conjugate().rotate(q.rotate(v)) - v).norm(), kAgree);
  }
  // Active sense: 90° about z takes x to y.
  const Quaternion qz = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  EXPECT_LT((qz.rotate(Vec3::UnitX()) - Vec3::UnitY()).norm(), kAgree);
}

TEST(QuaternionRotation, NonUnitQuaternionRotatesLikeItsNormalisedSelf) {
  Random rng(kSeed, "nonunit-rotate");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion a = randomQuaternion(rng);
    const Vec3 v = randomVector(rng, 3.0);
    const Vec3 expected = a.normalized().rotate(v);
    EXPECT_LT((a.rotate(v) - expected).norm(), kAgree);
    EXPECT_LT((a.toRotationMatrix() * v - expected).norm(), kAgree);
    EXPECT_LT((rotateSu2(a, v) - expected).norm(), kAgree);
  }
}

TEST(QuaternionRotation, MatrixOfProductIsProductOfMatricesAndOrthonormal) {
  Random rng(kSeed, "R(pq)");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomUnitQuaternion(rng), q = randomUnitQuaternion(rng);
    const Mat3 r_p = p.toRotationMatrix(), r_q = q.toRotationMatrix();
    EXPECT_LT(((p * q).toRotationMatrix() - r_p * r_q).norm(), kAgree);
    EXPECT_LT((r_p * r_p.transpose() - Mat3::Identity()).norm(), kAgree);
    EXPECT_NEAR(r_p.determinant(), 1.0, kAgree);
    EXPECT_LT((q.conjugate().toRotationMatrix() - r_q.transpose()).norm(), kAgree);
  }
}

TEST(QuaternionRotation, FromRotationMatrixInvertsToRotationMatrixUpToSign) {
  Random rng(kSeed, "fromR");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Quaternion back = Quaternion::fromRotationMatrix(q.toRotationMatrix());
    EXPECT_LT(attitudeDistance(back, q), kAgree);
    EXPECT_GE(back.scalar(), 0.0);
  }
  // Near-180° rotations (q4 ~ 0), where a trace-based formula alone would lose precision.
  for (const Vec3& axis : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, -2, 3)}) {
    const Quaternion q = Quaternion::fromAxisAngle(axis, M_PI - 1e-9);
    EXPECT_LT(attitudeDistance(Quaternion::fromRotationMatrix(q.toRotationMatrix()), q), kAgree);
  }
}

// ============================ seed eq 10–16: the axis-angle derivation ====================

TEST(QuaternionAxisAngle, ParallelPartIsKeptAndPerpendicularPartTurnsEq10To13) {
  Random rng(kSeed, "eq10-13");
  for (int n = 0; n < kSamples; ++n) {
    const Vec3 e = randomVector(rng).normalized();
    const double theta = rng.uniform(-M_PI, M_PI);
    const Vec3 v = randomVector(rng, 3.0);
    const Vec3 v_new = Quaternion::fromAxisAngle(e, theta).rotate(v);
    // eq 11: v_par = (v·e) e = e eᵀ v, and the rotation keeps it.
    const Vec3 v_par = v.dot(e) * e;
    EXPECT_LT((v_par - e * e.transpose() * v).norm(), kAlgebra * 10);
    EXPECT_LT((v_new.dot(e) * e - v_par).norm(), kAgree);
    // eq 10: both vectors split into parallel + perpendicular parts.
    const Vec3 v_perp = v - v_par;
    const Vec3 v_new_perp = v_new - v_new.dot(e) * e;
    EXPECT_NEAR(v_perp.dot(e), 0.0, kAlgebra * 10);
    // eq 12: same length, turned by theta in the plane spanned by v_perp and e × v_perp.
    EXPECT_NEAR(v_new_perp.norm(), v_perp.norm(), kAgree);
    const Vec3 eq12 = v_perp.norm() * std::cos(theta) * v_perp / v_perp.norm() +
                      v_perp.norm() * std::sin(theta) * e.cross(v_perp) / e.cross(v_perp).norm();
    // eq 13, both of its forms.
    const Vec3 eq13a = v_perp * std::cos(theta) + e.cross(v_perp) * std::sin(theta);
    const Vec3 eq13b = (v - e * e.transpose() * v) * std::cos(theta) + e.cross(v) * std::sin(theta);
    EXPECT_LT((eq12 - v_new_perp).norm(), kAgree);
    EXPECT_LT((eq13a - v_new_perp).norm(), kAgree);
    EXPECT_LT((eq13b - v_new_perp).norm(), kAgree);
    EXPECT_LT((v_par + eq13b - v_new).norm(), kAgree);  // eq 10 + 13 = eq 14
  }
}

TEST(QuaternionAxisAngle, Eq15ExpansionStepsAllEqualEq9AndEq14) {
  Random rng(kSeed, "eq15");
  for (int n = 0; n < kSamples; ++n) {
    const Vec3 e = randomVector(rng).normalized();
    const double theta = rng.uniform(-M_PI, M_PI);
    const Vec3 v = randomVector(rng, 3.0);
    const double s = std::sin(theta / 2), c = std::cos(theta / 2);
    const Mat3 eet = e * e.transpose();
    // Line 1: eq 9 with q = [e s; c] substituted (eq 1).
    const Vec3 u = c * v + (e * s).cross(v);
    const Vec3 line1 = (e * s).dot(v) * e * s + c * u - u.cross(e * s);
    // Line 2: s² e eᵀv + c² v + 2 c s e×v − s² (eᵀe v − e eᵀ v).
    const Vec3 line2 = s * s * eet * v + c * c * v + 2 * c * s * e.cross(v) - s * s * (e.dot(e) * v - eet * v);
    // Line 3: (1 − cos θ) e eᵀ v + cos θ v + (e × v) sin θ.
    const Vec3 line3 = (1 - std::cos(theta)) * eet * v + std::cos(theta) * v + e.cross(v) * std::sin(theta);
    const Vec3 eq14 = rotateAxisAngle(e, theta, v);
    const Vec3 eq9 = rotateVectorEq9(Quaternion::fromAxisAngle(e, theta), v);
    EXPECT_LT((line1 - eq9).norm(), kAgree);
    EXPECT_LT((line2 - eq9).norm(), kAgree);
    EXPECT_LT((line3 - eq9).norm(), kAgree);
    EXPECT_LT((eq14 - eq9).norm(), kAgree);
  }
}

TEST(QuaternionAxisAngle, HalfAngleTrigIdentitiesEq16) {
  Random rng(kSeed, "eq16");
  for (int n = 0; n < kSamples; ++n) {
    const double theta = rng.uniform(-2 * M_PI, 2 * M_PI);
    const double s = std::sin(theta / 2), c = std::cos(theta / 2);
    EXPECT_NEAR(std::sin(theta), 2 * s * c, kAlgebra);
    EXPECT_NEAR(2 * s * s, 1 - std::cos(theta), kAlgebra);
    EXPECT_NEAR(std::cos(theta), c * c - s * s, kAlgebra);
  }
}

// ============================ seed eq 17–27: complex and SU(2) forms ======================

TEST(QuaternionComplex, PlaneRotationByUnitComplexNumberEqualsMatrixEq17To21) {
  using C = std::complex<double>;
  Eigen::Matrix2d I_map, U;
  I_map << 0, -1, 1, 0;  // eq 19: i -> I
  U << 1, 0, 0, 1;       // eq 19: 1 -> U
  EXPECT_EQ(Eigen::Matrix2d(I_map * I_map), Eigen::Matrix2d(-U));  // eq 20: I² = −U
  Random rng(kSeed, "eq17-21");
  for (int n = 0; n < kSamples; ++n) {
    const double theta = rng.uniform(-M_PI, M_PI);
    const Eigen::Vector2d xy(rng.normal(), rng.normal());
    Eigen::Matrix2d R;
    R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);  // eq 17
    const C euler = std::exp(C(0.0, theta));                                      // eq 18
    EXPECT_NEAR(std::abs(euler - C(std::cos(theta), std::sin(theta))), 0.0, kAlgebra);
    EXPECT_LT((std::cos(theta) * U + std::sin(theta) * I_map - R).norm(), kAlgebra);  // eq 21
    const C rotated = euler * C(xy.x(), xy.y());  // multiplying by e^{iθ} turns counter-clockwise
    EXPECT_LT((Eigen::Vector2d(rotated.real(), rotated.imag()) - R * xy).norm(), kAlgebra);
  }
}

TEST(QuaternionSu2, BasisMatricesAreEq22AndSatisfyEq23) {
  using C = std::complex<double>;
  const C i(0.0, 1.0);
  Mat2c I, J, K, U;
  I << i, 0.0, 0.0, -i;  // eq 22, written from the seed
  J << 0.0, 1.0, -1.0, 0.0;
  K << 0.0, i, i, 0.0;
  U << 1.0, 0.0, 0.0, 1.0;
  EXPECT_EQ(su2Matrix(kI), I);
  EXPECT_EQ(su2Matrix(kJ), J);
  EXPECT_EQ(su2Matrix(kK), K);
  EXPECT_EQ(su2Matrix(kOne), U);
  const Mat2c minus_U = -U;
  EXPECT_EQ(Mat2c(I * I), minus_U);  // eq 23
  EXPECT_EQ(Mat2c(J * J), minus_U);
  EXPECT_EQ(Mat2c(K * K), minus_U);
  EXPECT_EQ(Mat2c(I * J * K), minus_U);
  EXPECT_EQ(Mat2c(I * J), K);  // and eq 3's products carry over
  EXPECT_EQ(Mat2c(J * K), I);
  EXPECT_EQ(Mat2c(K * I), J);
  // eq 24: the matrix of a general q, entry by entry.
  const Quaternion q(0.1, -0.2, 0.3, 0.9);
  Mat2c Q;
  Q << C(0.9, 0.1), C(-0.2, 0.3), C(0.2, 0.3), C(0.9, -0.1);
  EXPECT_LT((su2Matrix(q) - Q).norm(), kAlgebra);
  EXPECT_LT((su2Matrix(q) - (0.1 * I + -0.2 * J + 0.3 * K + 0.9 * U)).norm(), kAlgebra);
}

TEST(QuaternionSu2, MapIsHomomorphismOfTheProduct) {
  Random rng(kSeed, "su2-hom");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomQuaternion(rng), q = randomQuaternion(rng);
    const double scale = p.norm() * q.norm();
    EXPECT_LT((su2Matrix(p * q) - su2Matrix(p) * su2Matrix(q)).norm(), kAlgebra * scale);
    EXPECT_LT((su2Matrix(p + q) - (su2Matrix(p) + su2Matrix(q))).norm(), kAlgebra * scale);
  }
}

TEST(QuaternionSu2, DaggerIsEq25AndQQDaggerIsNormSquaredIdentity) {
  using C = std::complex<double>;
  Random rng(kSeed, "eq25");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomQuaternion(rng);  // not unit
    Mat2c eq25;
    eq25 << C(q.w(), -q.x()), C(-q.y(), -q.z()), C(q.y(), -q.z()), C(q.w(), q.x());
    EXPECT_LT((su2Dagger(q) - eq25).norm(), kAlgebra * q.norm());
    EXPECT_LT((su2Dagger(q) - su2Matrix(q.conjugate())).norm(), kAlgebra * q.norm());
    const Mat2c product = su2Matrix(q) * su2Dagger(q);
    EXPECT_LT((product - q.squaredNorm() * Mat2c::Identity()).norm(), kAlgebra * q.squaredNorm());
  }
}

TEST(QuaternionSu2, DeterminantIsNormSquaredEvenForNonUnitQuaternionsEq27) {
  Random rng(kSeed, "eq27");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomQuaternion(rng);
    const std::complex<double> det = su2Determinant(q);
    EXPECT_NEAR(det.real(), q.squaredNorm(), kAlgebra * q.squaredNorm());
    EXPECT_NEAR(det.imag(), 0.0, kAlgebra * q.squaredNorm());
    EXPECT_NEAR(su2Determinant(q.normalized()).real(), 1.0, kAlgebra);
  }
}

TEST(QuaternionSu2, PureQuaternionMapRoundTripsAndConjugationIsEq26) {
  Random rng(kSeed, "eq26");
  for (int n = 0; n < kSamples; ++n) {
    const Vec3 v = randomVector(rng, 3.0);
    EXPECT_LT((vectorFromSu2(su2FromVector(v)) - v).norm(), kAlgebra);
    EXPECT_EQ(su2FromVector(v), su2Matrix(Quaternion::pure(v)));
    const Quaternion q = randomUnitQuaternion(rng);
    const Mat2c v_new = su2Matrix(q) * su2FromVector(v) * su2Dagger(q);  // eq 26, literally
    EXPECT_LT((v_new - su2FromVector(q.rotate(v))).norm(), kAgree);  // V_new is the pure image
  }
}

// ============================ exponential and logarithm ==================================

TEST(QuaternionExpLog, ExpOfLogIsIdentityUpToSign) {
  Random rng(kSeed, "explog");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 phi = q.toRotationVector();
    EXPECT_LE(phi.norm(), M_PI + kAgree);  // the short way
    EXPECT_NEAR(phi.norm(), q.angle(), kAgree);
    EXPECT_LT(attitudeDistance(Quaternion::fromRotationVector(phi), q), kAgree);
    EXPECT_LT(distance(Quaternion::fromRotationVector(phi), q.canonical()), kAgree);
  }
}

TEST(QuaternionExpLog, LogOfExpIsIdentityBelowPiIncludingTinyAndNearPi) {
  Random rng(kSeed, "logexp");
  std::vector<double> magnitudes;
  for (int n = 0; n < kSamples; ++n) magnitudes.push_back(rng.uniform(0.0, M_PI));
  // Tiny angles, both sides of the series switch at 1e-6, and approaching pi.
  for (double m : {0.0, 1e-15, 1e-12, 1e-9, 1e-7, 1e-6 * (1 - 1e-9), 1e-6, 1e-6 * (1 + 1e-9), 1e-5,
                   M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9})
    magnitudes.push_back(m);
  for (double m : magnitudes) {
    const Vec3 phi = randomVector(rng).normalized() * m;
    const Quaternion q = Quaternion::fromRotationVector(phi);
    EXPECT_NEAR(q.norm(), 1.0, kAlgebra);
    // Relative for tiny angles (so 1e-9 really is resolved), absolute 1e-12 otherwise.
    const double tol = (m > 1e-3) ? kAgree : std::max(kAgree * m, 1e-16);
    EXPECT_LT((q.toRotationVector() - phi).norm(), tol) << "|phi| = " << m;
  }
}

TEST(QuaternionExpLog, SeriesBranchMatchesClosedFormAtTheSwitch) {
  // Just below the 1e-6 switch the Taylor series is used; the closed form is still accurate there
  // (sin and cos of 5e-7 are exact to an ulp), so the two must agree to rounding.
  for (double theta : {0.99e-6, 0.999999e-6}) {
    const Vec3 e = Vec3(1, 2, -2) / 3.0;
    const Quaternion q = Quaternion::fromRotationVector(e * theta);
    EXPECT_NEAR(q.scalar(), std::cos(theta / 2), 1e-16);
    EXPECT_LT((q.vec() - e * std::sin(theta / 2)).norm(), 1e-21);  // a few ulp of |ρ| ~ 5e-7
  }
  // The logarithm switches to its series when |ρ| < 1e-6 q4, i.e. below an angle of ~2e-6 rad.
  // There the closed form 2 atan2(|ρ|, q4) ρ/|ρ| is still exact to an ulp; a wrong series term
  // (e.g. r²/2 for r²/3, a relative 1.7e-13 at r = 1e-6) would show.
  constexpr double kUlpRel = 1e-15;
  for (double theta : {1.99e-6, 1.9999e-6, 1e-6}) {
    const Quaternion q(Vec3(0.6, 0.0, -0.8) * std::sin(theta / 2), std::cos(theta / 2));
    const Vec3 closed_form = q.vec() * (2.0 * std::atan2(q.vec().norm(), q.scalar()) / q.vec().norm());
    EXPECT_LT((q.toRotationVector() - closed_form).norm(), kUlpRel * theta) << "theta " << theta;
  }
}

TEST(QuaternionExpLog, EigenBridgeStorageOrderIsPinned) {
  // Eigen::Quaterniond's constructor is (w, x, y, z); its coeffs() and our coeffs() are both [x y z w].
  const Eigen::Quaterniond eigen_q(0.9, 0.1, -0.2, 0.3);
  const Quaternion q = Quaternion::fromEigen(eigen_q);
  EXPECT_EQ(q.x(), 0.1);
  EXPECT_EQ(q.y(), -0.2);
  EXPECT_EQ(q.z(), 0.3);
  EXPECT_EQ(q.w(), 0.9);
  EXPECT_EQ(q.toEigen().w(), 0.9);
  EXPECT_EQ(q.toEigen().x(), 0.1);
  EXPECT_EQ(q.toEigen().coeffs(), q.coeffs());
  // Same Hamilton product and same active rotation as Eigen.
  Random rng(kSeed, "eigen");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomUnitQuaternion(rng), r = randomUnitQuaternion(rng);
    const Vec3 v = randomVector(rng, 3.0);
    EXPECT_LT(distance(Quaternion::fromEigen(p.toEigen() * r.toEigen()), p * r), kAgree);
    EXPECT_LT((p.toEigen() * v - p.rotate(v)).norm(), kAgree);
    EXPECT_LT((p.toEigen().toRotationMatrix() - p.toRotationMatrix()).norm(), kAgree);
  }
}

// ============================ kinematics, seed eq 28–34 and DESIGN.md §2 ==================

// An exactly known trajectory: q(t) = q0 ⊗ exp(e1 θ1(t)) ⊗ exp(e2 θ2(t)) with two fixed, different
// axes and non-polynomial angles. With A = exp(e1 θ1), B = exp(e2 θ2):
//   q̇ = q0 Ȧ B + q0 A Ḃ = ½ q ⊗ [θ̇1 Bᵀe1 + θ̇2 e2; 0], so ω_b = θ̇1 R_Bᵀ e1 + θ̇2 e2, and
//   α_b = θ̈1 R_Bᵀ e1 − θ̇1 θ̇2 e2 × (R_Bᵀ e1) + θ̈2 e2   (d/dt R_Bᵀ = −[θ̇2 e2 ×] R_Bᵀ).
// ω_b and α_b are not parallel and ω_b changes direction, so a wrong frame or order shows up.
struct TwoAxisTrajectory {
  Quaternion q0;
  Vec3 e1, e2;
  double th1(double t) const { return 0.4 + 0.3 * t + 0.2 * t * t; }
  double th1d(double t) const { return 0.3 + 0.4 * t; }
  double th1dd(double) const { return 0.4; }
  double th2(double t) const { return 0.5 + 0.7 * std::sin(1.3 * t); }
  double th2d(double t) const { return 0.7 * 1.3 * std::cos(1.3 * t); }
  double th2dd(double t) const { return -0.7 * 1.69 * std::sin(1.3 * t); }
  Quaternion B(double t) const { return Quaternion::fromRotationVector(e2 * th2(t)); }
  Quaternion q(double t) const { return q0 * Quaternion::fromRotationVector(e1 * th1(t)) * B(t); }
  Vec3 e1InB(double t) const { return B(t).conjugate().rotate(e1); }  // R_Bᵀ e1
  Vec3 omega_b(double t) const { return th1d(t) * e1InB(t) + th2d(t) * e2; }
  Vec3 alpha_b(double t) const {
    return th1dd(t) * e1InB(t) - th1d(t) * th2d(t) * e2.cross(e1InB(t)) + th2dd(t) * e2;
  }
};

TwoAxisTrajectory randomTrajectory(Random& rng) {
  return {randomUnitQuaternion(rng), randomVector(rng).normalized(), randomVector(rng).normalized()};
}

// Central differences: truncation error h²/6 |q⃛| for q̇ and h²/12 |q⁗| for q̈ (O(h²)), rounding
// eps/h and 4 eps/h² respectively. |q⃛|, |q⁗| are O(10) here (rates ~1 rad/s, t ≤ 2 s).
constexpr double kHRate = 1e-5;     // truncation ~2e-10, rounding ~1e-11
constexpr double kTolRate = 1e-8;   // 50x the truncation estimate
constexpr double kHAccel = 2e-4;    // truncation ~3e-8, rounding ~1e-8
constexpr double kTolAccel = 1e-6;  // ~30x the estimate

TEST(QuaternionKinematics, AnalyticRateMatchesCentralDifferenceOfKnownTrajectory) {
  Random rng(kSeed, "qdot-fd");
  double worst = 0.0;
  for (int n = 0; n < kSamples; ++n) {
    const TwoAxisTrajectory traj = randomTrajectory(rng);
    const double t = rng.uniform(0.0, 2.0);
    const Vec4 fd = (traj.q(t + kHRate).coeffs() - traj.q(t - kHRate).coeffs()) / (2 * kHRate);
    const Quaternion q_dot = quatRateFromBodyRate(traj.q(t), traj.omega_b(t));
    EXPECT_LT((q_dot.coeffs() - fd).norm(), kTolRate) << "sample " << n;
    worst = std::max(worst, (q_dot.coeffs() - fd).norm());
  }
  RecordProperty("max_error", sci(worst));
}

TEST(QuaternionKinematics, CentralDifferenceErrorShrinksAsHSquared) {
  // The tolerance above rests on the O(h²) truncation; show it: halving h quarters the error.
  Random rng(kSeed, "fd-order");
  const TwoAxisTrajectory traj = randomTrajectory(rng);
  const double t = 0.7;
  const Vec4 exact = quatRateFromBodyRate(traj.q(t), traj.omega_b(t)).coeffs();
  auto error = [&](double h) {
    return ((traj.q(t + h).coeffs() - traj.q(t - h).coeffs()) / (2 * h) - exact).norm();
  };
  const double ratio = error(2e-2) / error(1e-2);
  EXPECT_NEAR(ratio, 4.0, 0.2);
}

TEST(QuaternionKinematics, AnalyticAccelMatchesCentralSecondDifferenceOfKnownTrajectory) {
  Random rng(kSeed, "qddot-fd");
  double worst = 0.0;
  for (int n = 0; n < kSamples; ++n) {
    const TwoAxisTrajectory traj = randomTrajectory(rng);
    const double t = rng.uniform(0.0, 2.0);
    const Vec4 fd = (traj.q(t + kHAccel).coeffs() - 2.0 * traj.q(t).coeffs() +
                     traj.q(t - kHAccel).coeffs()) / (kHAccel * kHAccel);
    const Quaternion q_ddot = quatAccelFromBody(traj.q(t), traj.omega_b(t), traj.alpha_b(t));
    EXPECT_LT((q_ddot.coeffs() - fd).norm(), kTolAccel) << "sample " << n;
    worst = std::max(worst, (q_ddot.coeffs() - fd).norm());
    // The derivative of the analytic q̇ along the trajectory is q̈ as well.
    const Vec4 fd_of_rate =
        (quatRateFromBodyRate(traj.q(t + kHRate), traj.omega_b(t + kHRate)).coeffs() -
         quatRateFromBodyRate(traj.q(t - kHRate), traj.omega_b(t - kHRate)).coeffs()) / (2 * kHRate);
    EXPECT_LT((q_ddot.coeffs() - fd_of_rate).norm(), kTolRate);
  }
  RecordProperty("max_error", sci(worst));
}

TEST(QuaternionKinematics, InertialFormsEq32Eq34AgreeWithBodyForms) {
  Random rng(kSeed, "eq32-34");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 omega_b = randomVector(rng), alpha_b = randomVector(rng);
    const Mat3 R_ib = q.toRotationMatrix();
    const Vec3 omega_i = R_ib * omega_b, alpha_i = R_ib * alpha_b;
    EXPECT_LT(distance(quatRateFromInertialRate(q, omega_i), quatRateFromBodyRate(q, omega_b)), kAgree);
    EXPECT_LT(distance(quatAccelFromInertial(q, omega_i, alpha_i), quatAccelFromBody(q, omega_b, alpha_b)),
              kAgree);
    // eq 33, both lines: ½(α⊗q + ω⊗q̇) and ½(α⊗q − ½ ω·ω [0;1]⊗q), inertial vectors.
    const Quaternion q_dot = quatRateFromInertialRate(q, omega_i);
    const Quaternion line1 = (Quaternion::pure(alpha_i) * q + Quaternion::pure(omega_i) * q_dot) * 0.5;
    const Quaternion line2 = (Quaternion::pure(alpha_i) * q - kOne * q * (0.5 * omega_i.dot(omega_i))) * 0.5;
    EXPECT_LT(distance(line1, quatAccelFromInertial(q, omega_i, alpha_i)), kAgree);
    EXPECT_LT(distance(line2, quatAccelFromInertial(q, omega_i, alpha_i)), kAgree);
    // q̇ is tangent to the unit sphere (d|q|²/dt = 2 q·q̇ = 0).
    EXPECT_NEAR(q.coeffs().dot(q_dot.coeffs()), 0.0, kAgree);
  }
}

TEST(QuaternionKinematics, InverseMapsRecoverBodyRateAndAccel) {
  Random rng(kSeed, "inverse-kin");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q = randomUnitQuaternion(rng);
    const Vec3 omega_b = randomVector(rng), alpha_b = randomVector(rng);
    EXPECT_LT((bodyRateFromQuatRate(q, quatRateFromBodyRate(q, omega_b)) - omega_b).norm(), kAgree);
    EXPECT_LT((bodyAccelFromQuatAccel(q, quatAccelFromBody(q, omega_b, alpha_b)) - alpha_b).norm(), kAgree);
    // The scalar part of 2 q*⊗q̈ is −½|ω|² (seed eq 34), which the inverse map discards.
    EXPECT_NEAR(2.0 * (q.conjugate() * quatAccelFromBody(q, omega_b, alpha_b)).scalar(),
                -0.5 * omega_b.squaredNorm(), kAgree);
  }
}

// seed eq 28: q̇ is the limit of the forward difference quotient; its error is O(Δt).
TEST(QuaternionKinematics, ForwardDifferenceConvergesToRateEq28) {
  Random rng(kSeed, "eq28");
  const TwoAxisTrajectory traj = randomTrajectory(rng);
  const double t = 1.1;
  const Vec4 exact = quatRateFromBodyRate(traj.q(t), traj.omega_b(t)).coeffs();
  double previous = INFINITY;
  for (double dt : {1e-1, 1e-2, 1e-3, 1e-4}) {
    const double err = ((traj.q(t + dt).coeffs() - traj.q(t).coeffs()) / dt - exact).norm();
    if (std::isfinite(previous)) {
      EXPECT_LT(err, previous / 5.0) << "dt = " << dt;  // first order: ~10x per decade
      EXPECT_GT(err, previous / 20.0) << "dt = " << dt;
    }
    previous = err;
  }
  EXPECT_LT(previous, 1e-3);
}

// seed eq 29–31: the increment over Δt written as a rotation that LEFT-multiplies q(t). With our
// q_ib (body -> inertial) a left factor is a rotation about an INERTIAL axis, so n Δθ / Δt (eq 31)
// converges to ω_i = R_ib ω_b; the increment that right-multiplies converges to ω_b (DESIGN.md §2).
TEST(QuaternionKinematics, LeftIncrementDefinitionEq29To31ConvergesWithInertialRate) {
  Random rng(kSeed, "eq29-31");
  for (int n = 0; n < 20; ++n) {
    const TwoAxisTrajectory traj = randomTrajectory(rng);
    const double t = rng.uniform(0.0, 2.0);
    const Quaternion q = traj.q(t);
    const Vec3 omega_b = traj.omega_b(t);
    const Vec3 omega_i = q.toRotationMatrix() * omega_b;
    const Vec4 q_dot = quatRateFromBodyRate(q, omega_b).coeffs();
    double prev_eq29 = INFINITY, prev_eq31_i = INFINITY, prev_eq31_b = INFINITY;
    for (double dt : {1e-2, 1e-3, 1e-4}) {
      // eq 29 with n Δθ = ω_i Δt: ([n sin(Δθ/2); cos(Δθ/2)] ⊗ q − [0;0;0;1] ⊗ q) / Δt.
      const double dtheta = omega_i.norm() * dt;
      const Vec3 axis = omega_i.normalized();
      const Quaternion eq29 =
          (Quaternion(axis * std::sin(dtheta / 2), std::cos(dtheta / 2)) * q - kOne * q) * (1.0 / dt);
      // eq 30: the small-angle form equals ½ [n Δθ/Δt; 0] ⊗ q exactly (algebra, any Δt).
      const Quaternion eq30 = (Quaternion(axis * dtheta / 2, 1.0) * q - kOne * q) * (1.0 / dt);
      EXPECT_LT(distance(eq30, quatRateFromInertialRate(q, axis * dtheta / dt)), 1e-9);  // 1/Δt cancellation
      const double err29 = (eq29.coeffs() - q_dot).norm();
      EXPECT_LT(err29, prev_eq29 / 5.0);
      prev_eq29 = err29;
      // eq 31 along the true trajectory: ω ≈ n Δθ / Δt of the left (inertial) and right (body) increments.
      const Quaternion q_next = traj.q(t + dt);
      const Vec3 w_left = (q_next * q.conjugate()).toRotationVector() / dt;
      const Vec3 w_right = (q.conjugate() * q_next).toRotationVector() / dt;
      const double err_i = (w_left - omega_i).norm(), err_b = (w_right - omega_b).norm();
      EXPECT_LT(err_i, prev_eq31_i / 5.0);
      EXPECT_LT(err_b, prev_eq31_b / 5.0);
      prev_eq31_i = err_i;
      prev_eq31_b = err_b;
    }
    EXPECT_LT(prev_eq29, 1e-3);
    EXPECT_LT(prev_eq31_i, 1e-3);
    EXPECT_LT(prev_eq31_b, 1e-3);
    // The literal reading — eq 29 fed with the body rate a gyro measures — does not converge to q̇.
    const double dt = 1e-6;
    const Quaternion literal = (Quaternion::fromRotationVector(omega_b * dt) * q - q) * (1.0 / dt);
    // It converges to ½ [ω_b; 0] ⊗ q instead, off by ½ |ω_b − ω_i| (|a ⊗ q| = |a| for unit q); the
    // tolerance covers the O(Δt) remainder (~|ω|² Δt) and rounding eps/Δt ~ 1e-10.
    EXPECT_NEAR((literal.coeffs() - q_dot).norm(), 0.5 * (omega_b - omega_i).norm(), 1e-5);
    EXPECT_GT((omega_b - omega_i).norm(), 1e-3);  // the sample distinguishes the frames
  }
}

// q̇ = ½ q ⊗ [ω_b; 0], classical RK4 written here (renormalised at the end only).
Quaternion integrateRk4(Quaternion q, const Vec3& omega, double duration, int steps, bool body_form) {
  auto f = [&](const Quaternion& x) {
    return body_form ? quatRateFromBodyRate(x, omega) : quatRateFromInertialRate(x, omega);
  };
  const double h = duration / steps;
  for (int k = 0; k < steps; ++k) {
    const Quaternion k1 = f(q);
    const Quaternion k2 = f(q + k1 * (h / 2));
    const Quaternion k3 = f(q + k2 * (h / 2));
    const Quaternion k4 = f(q + k3 * h);
    q = q + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6);
  }
  return q.normalized();
}

// DESIGN.md §2: the case that tells body-rate kinematics from the literal reading of seed eq 32.
TEST(QuaternionKinematics, BodyRateConventionCase) {
  const Quaternion q0 = Quaternion::fromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  const Vec3 omega_b(0.1, 0.0, 0.0);
  const double duration = 10.0;
  // Exact answer: q0 ⊗ [x sin(0.5); cos(0.5)], multiplied out by hand with eq 8
  // (p = [0,0,s2; c2], r = [s1,0,0; c1]: vec = c2 r + c1 p + p × r = [c2 s1, s2 s1, c1 s2]).
  const double s1 = std::sin(0.5), c1 = std::cos(0.5), s2 = std::sin(M_PI / 4), c2 = std::cos(M_PI / 4);
  const Quaternion exact(c2 * s1, s2 * s1, c1 * s2, c1 * c2);
  EXPECT_NEAR(exact.x(), 0.339005, 1e-6);  // DESIGN.md's printed values
  EXPECT_NEAR(exact.y(), 0.339005, 1e-6);
  EXPECT_NEAR(exact.z(), 0.620545, 1e-6);
  EXPECT_NEAR(exact.w(), 0.620545, 1e-6);
  EXPECT_LT(distance(propagateWithBodyRate(q0, omega_b, duration), exact), kAgree);
  // Propagating in many short steps composes to the same exact answer.
  Quaternion stepped = q0;
  for (int k = 0; k < 1000; ++k) stepped = propagateWithBodyRate(stepped, omega_b, duration / 1000);
  EXPECT_LT(distance(stepped, exact), 1e-12);
  // RK4 at 1 ms: local error ~(ω h)^5 / 120 per step, far below the 1e-9 asked for.
  constexpr double kRk4Tol = 1e-9;
  EXPECT_LT(distance(integrateRk4(q0, omega_b, duration, 10000, true), exact), kRk4Tol);
  // In body frame, x_b points along inertial y after the 90° z rotation: the physical motion is a
  // rotation about inertial y. The body x axis stays where q0 put it.
  EXPECT_LT((exact.rotate(Vec3::UnitX()) - q0.rotate(Vec3::UnitX())).norm(), kAgree);

  // The literal reading of eq 32 with a body rate: q̇ = ½ [ω_b; 0] ⊗ q -> q = exp(ω t) ⊗ q0.
  const Quaternion literal(c2 * s1, -s2 * s1, c1 * s2, c1 * c2);  // p × r flips sign
  EXPECT_NEAR(literal.y(), -0.339005, 1e-6);
  EXPECT_LT(distance(Quaternion::fromRotationVector(omega_b * duration) * q0, literal), kAgree);
  EXPECT_LT(distance(integrateRk4(q0, omega_b, duration, 10000, false), literal), kRk4Tol);
  EXPECT_GT(attitudeDistance(literal, exact), 0.6);  // a different attitude, not a sign flip
}

// ============================ errors and interpolation =================================

TEST(QuaternionError, ErrorVectorRecoversSmallBodyRotationToSecondOrder) {
  Random rng(kSeed, "att-error");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion q_ref = randomUnitQuaternion(rng);
    const double magnitude = std::pow(10.0, rng.uniform(-6.0, -1.0));
    const Vec3 dtheta = randomVector(rng).normalized() * magnitude;
    const Quaternion q = q_ref * errorQuaternion(dtheta);
    // 2 vec(δq) = 2 sin(|δθ|/2) ê = δθ (1 − |δθ|²/24 + ...): the error is third order in |δθ|.
    const double bound = magnitude * magnitude * magnitude / 24.0 * 1.01 + kAgree;
    EXPECT_LT((attitudeErrorVector(q_ref, q) - dtheta).norm(), bound);
    // Sign-canonical: either sign of either quaternion gives the same error.
    EXPECT_LT((attitudeErrorVector(q_ref, -q) - dtheta).norm(), bound);
    EXPECT_LT((attitudeErrorVector(-q_ref, q) - dtheta).norm(), bound);
    // The error is in the body frame: a rotation on the right, not on the left.
    EXPECT_NEAR(angleBetween(q_ref, q), magnitude, kAgree);
  }
  EXPECT_EQ(attitudeErrorVector(Quaternion(), Quaternion()), Vec3(Vec3::Zero()));
}

TEST(QuaternionSlerp, EndpointsConstantAngularSpeedAndShortWay) {
  Random rng(kSeed, "slerp");
  for (int n = 0; n < kSamples; ++n) {
    const Quaternion p = randomUnitQuaternion(rng), q = randomUnitQuaternion(rng);
    const double total = angleBetween(p, q);
    EXPECT_LE(total, M_PI + kAgree);
    EXPECT_LT(distance(slerp(p, q, 0.0), p), kAgree);
    EXPECT_LT(attitudeDistance(slerp(p, q, 1.0), q), kAgree);
    // Constant angular speed about one fixed axis: angle from p grows linearly in t ...
    const double t1 = rng.uniform(0.0, 1.0), t2 = rng.uniform(0.0, 1.0);
    EXPECT_NEAR(angleBetween(p, slerp(p, q, t1)), t1 * total, 1e-11);
    EXPECT_NEAR(angleBetween(slerp(p, q, t1), slerp(p, q, t2)), std::fabs(t2 - t1) * total, 1e-11);
    // ... and the path is continuous through t = 0.5 (no jump to the long way).
    EXPECT_NEAR(angleBetween(slerp(p, q, 0.5 - 1e-6), slerp(p, q, 0.5 + 1e-6)), 2e-6 * total, 1e-9);
    // Either sign of the target gives the same attitudes (short way regardless of representative).
    EXPECT_LT(attitudeDistance(slerp(p, q, t1), slerp(p, -q, t1)), kAgree);
  }
  // The short way explicitly: from 0° to 270° about z the short way is −90°, so the midpoint is
  // −45° about z (the long way would give +135°).
  const Quaternion start = Quaternion::identity();
  const Quaternion end = Quaternion::fromAxisAngle(Vec3::UnitZ(), 1.5 * M_PI);
  const Quaternion mid = slerp(start, end, 0.5);
  EXPECT_LT(attitudeDistance(mid, Quaternion::fromAxisAngle(Vec3::UnitZ(), -M_PI / 4)), kAgree);
}

}  // namespace
}  // namespace attsim
