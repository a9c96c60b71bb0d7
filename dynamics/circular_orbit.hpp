// Circular Keplerian orbit: where the spacecraft is, for the gravity-gradient torque and for anyone
// who needs the nadir direction (nadir tracking, Earth exclusion). No perturbations (J2, drag).
//
// The orbit plane is placed by the classical 3-1-3 sequence: r_i = R3(raan) R1(inclination) r_p,
// with r_p = r [cos u, sin u, 0] in the perifocal frame and u = phase + n t the argument of
// latitude (Vallado, "Fundamentals of Astrodynamics and Applications", COE2RV with argument of
// perigee 0).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/quaternion.hpp"

namespace attsim::dynamics {

// [m^3/s^2] Earth's gravitational parameter (WGS 84 / EGM96).
inline constexpr double kEarthMu = 3.986004418e14;
// [m] Earth's equatorial radius (WGS 84), the reference for altitude.
inline constexpr double kEarthRadius = 6378137.0;

struct OrbitParams {
  double altitude = 500e3;  // [m] height above kEarthRadius
  double inclination_rad =
      97.4 * M_PI / 180.0;               // [rad] orbit normal to inertial z (DESIGN default)
  double raan_rad = 0.0;                 // [rad] right ascension of the ascending node
  double phase_rad = 0.0;                // [rad] argument of latitude at t = 0 (0: ascending node)
  double mu = kEarthMu;                  // [m^3/s^2] gravitational parameter of the central body
  double central_radius = kEarthRadius;  // [m] radius the altitude is measured from

  // Throws std::invalid_argument naming the field ("orbit.altitude", ...).
  void validate() const;
};

class CircularOrbit {
 public:
  explicit CircularOrbit(const OrbitParams& params);  // validates

  double radius() const { return radius_; }           // [m]
  double meanMotion() const { return mean_motion_; }  // [rad/s] n = sqrt(mu / r^3)
  double period() const;                              // [s] 2 pi sqrt(r^3 / mu)
  double mu() const { return mu_; }                   // [m^3/s^2]
  Vec3 orbitNormal_i() const { return normal_i_; }    // [-] unit r × v, inertial frame

  Vec3 position_i(double t) const;  // [m] at t [s] since scenario start
  Vec3 velocity_i(double t) const;  // [m/s]

  // cos u and sin u of the argument of latitude u = phase + n t at t [s] (what position_i uses).
  void argumentOfLatitude(double t, double* cos_u, double* sin_u) const;
  // [-] unit vector from the spacecraft towards the central body, inertial frame, at the argument
  // of latitude given by its cosine and sine: −(cos u · node + sin u · quadrant) = −r_i / r.
  Vec3 nadirFromAngle_i(double cos_u, double sin_u) const {
    return -(cos_u * node_i_ + sin_u * quadrant_i_);
  }
  // [-] the same at u + δ from cos/sin of u and of δ (angle addition: within a few ulp of the
  // direct value, with no error carried from one call to the next). The truth model's RK4 stages
  // at t + h/2 and t + h share the one sincos at t this way.
  Vec3 nadirAhead_i(double cos_u, double sin_u, double cos_delta, double sin_delta) const {
    return nadirFromAngle_i(cos_u * cos_delta - sin_u * sin_delta,
                            sin_u * cos_delta + cos_u * sin_delta);
  }
  // [m] position at the argument of latitude given by its cosine and sine (position_i's formula).
  Vec3 positionFromAngle_i(double cos_u, double sin_u) const {
    return radius_ * (cos_u * node_i_ + sin_u * quadrant_i_);
  }
  // [1/s^2] 3 μ / r³, the gravity-gradient coefficient (constant on a circular orbit).
  double gravityGradientCoefficient() const { return 3.0 * mu_ / (radius_ * radius_ * radius_); }

 private:
  double radius_;
  double mean_motion_;
  double mu_;
  double phase_rad_;
  Vec3 node_i_;      // unit vector to the ascending node (u = 0)
  Vec3 quadrant_i_;  // unit vector at u = 90°, in the orbit plane
  Vec3 normal_i_;
};

// cos u and sin u at the instants k h of a fixed step h = step_us µs (t = k step_us × 1e-6 s, as
// the truth model's time): a true sincos (argumentOfLatitude) at every multiple of anchor_steps,
// exact angle addition with cos/sin of n h from one step to the next in between. The value at step
// k is a pure function of k (seek(k) gives the same bits as stepping there from the anchor), so a
// restored checkpoint continues bit for bit. Error: each addition adds a few ulp (the rounding of
// cos n h and of the products), so within anchor_steps × ~3 × 2⁻⁵³ of the true cos/sin
// (CircularOrbit test OrbitAngleStepsStayWithinTheirBoundOfSincos).
class OrbitAngleSteps {
 public:
  OrbitAngleSteps(const CircularOrbit& orbit, std::int64_t step_us, std::int64_t anchor_steps);

  void seek(std::int64_t step);  // any step >= 0 (at most anchor_steps − 1 additions)
  void next() {                  // step + 1
    ++step_;
    if (--until_anchor_ == 0) {
      anchor();
    } else {
      const double c = cos_u_ * cos_step_ - sin_u_ * sin_step_;
      sin_u_ = sin_u_ * cos_step_ + cos_u_ * sin_step_;
      cos_u_ = c;
    }
  }
  std::int64_t step() const { return step_; }
  double cosU() const { return cos_u_; }
  double sinU() const { return sin_u_; }

 private:
  void anchor();  // true sincos at step_ (a multiple of anchor_steps_)

  CircularOrbit orbit_;
  std::int64_t step_us_;
  std::int64_t anchor_steps_;
  double cos_step_ = 1.0, sin_step_ = 0.0;  // cos/sin of n h
  std::int64_t step_ = 0;
  std::int64_t until_anchor_ = 0;  // steps from step_ to the next anchor, 1..anchor_steps_
  double cos_u_ = 1.0, sin_u_ = 0.0;
};

// Gravity-gradient torque on a rigid body, body frame [N m]:
// τ_b = 3 μ / r³ (n_b × J_b n_b), n_b the unit vector from the centre of mass towards the central
// body expressed in body axes (Wie, "Space Vehicle Dynamics and Control", gravity-gradient torque;
// the sign of n_b does not matter). r_i is the position [m], q_ib the attitude, inertia_b [kg m^2].
Vec3 gravityGradientTorque_b(double mu, const Vec3& r_i, const Quaternion& q_ib,
                             const Mat3& inertia_b);
// The same torque from the coefficient 3 μ / r³ [1/s^2] and the unit nadir direction nadir_i
// (inertial): what the truth model evaluates four times per RK4 step. q_ib need not be unit: the
// nadir is rotated by seed eq 9 with q* and divided by |q|², i.e. by the rotation of q / |q|.
// Inline: the RK4 step evaluates it four times.
inline Vec3 gravityGradientTorqueFromNadir_b(double coefficient, const Vec3& nadir_i,
                                             const Quaternion& q_ib, const Mat3& inertia_b) {
  // n_b = R_ibᵀ n_i = R(q*) n_i. Seed eq 9 is homogeneous of degree 2 in q, so for a non-unit q it
  // gives |q|² R(q/|q|) v: dividing by |q|² keeps the torque independent of the stage
  // quaternion's norm, as the rotation matrix divided by |q|² did (and needs no 3x3 matrix).
  const Vec3 nadir_b = rotateVectorEq9(q_ib.conjugate(), nadir_i) / q_ib.squaredNorm();
  return coefficient * nadir_b.cross(inertia_b * nadir_b);
}

}  // namespace attsim::dynamics
