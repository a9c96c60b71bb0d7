#include "dynamics/circular_orbit.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace attsim::dynamics {

namespace {
void requireFinite(double value, const char* field) {
  if (!std::isfinite(value)) throw std::invalid_argument(std::string(field) + " must be finite");
}
}  // namespace

void OrbitParams::validate() const {
  requireFinite(altitude, "orbit.altitude");
  requireFinite(inclination_rad, "orbit.inclination_rad");
  requireFinite(raan_rad, "orbit.raan_rad");
  requireFinite(phase_rad, "orbit.phase_rad");
  requireFinite(mu, "orbit.mu");
  requireFinite(central_radius, "orbit.central_radius");
  if (!(mu > 0.0)) throw std::invalid_argument("orbit.mu must be > 0");
  if (!(central_radius >= 0.0)) throw std::invalid_argument("orbit.central_radius must be >= 0");
  if (!(central_radius + altitude > 0.0)) {
    throw std::invalid_argument("orbit.altitude must give a radius > 0");
  }
}

CircularOrbit::CircularOrbit(const OrbitParams& params) {
  params.validate();
  radius_ = params.central_radius + params.altitude;
  mu_ = params.mu;
  mean_motion_ = std::sqrt(mu_ / (radius_ * radius_ * radius_));
  phase_rad_ = params.phase_rad;
  const double c_raan = std::cos(params.raan_rad), s_raan = std::sin(params.raan_rad);
  const double c_inc = std::cos(params.inclination_rad), s_inc = std::sin(params.inclination_rad);
  // Columns 1 and 2 of R3(raan) R1(inclination) (Vallado COE2RV, argument of perigee 0).
  node_i_ = Vec3(c_raan, s_raan, 0.0);
  quadrant_i_ = Vec3(-s_raan * c_inc, c_raan * c_inc, s_inc);
  normal_i_ = node_i_.cross(quadrant_i_);
}

double CircularOrbit::period() const {
  return 2.0 * M_PI / mean_motion_;
}

Vec3 CircularOrbit::position_i(double t) const {
  double cos_u = 1.0, sin_u = 0.0;
  argumentOfLatitude(t, &cos_u, &sin_u);
  return positionFromAngle_i(cos_u, sin_u);
}

Vec3 CircularOrbit::velocity_i(double t) const {
  const double u = phase_rad_ + mean_motion_ * t;
  return radius_ * mean_motion_ * (-std::sin(u) * node_i_ + std::cos(u) * quadrant_i_);
}

void CircularOrbit::argumentOfLatitude(double t, double* cos_u, double* sin_u) const {
  const double u = phase_rad_ + mean_motion_ * t;
  *cos_u = std::cos(u);
  *sin_u = std::sin(u);
}

OrbitAngleSteps::OrbitAngleSteps(const CircularOrbit& orbit, std::int64_t step_us,
                                 std::int64_t anchor_steps)
    : orbit_(orbit), step_us_(step_us), anchor_steps_(anchor_steps) {
  if (step_us <= 0 || anchor_steps <= 0) {
    throw std::invalid_argument("OrbitAngleSteps: step_us and anchor_steps must be > 0");
  }
  const double step_angle = orbit.meanMotion() * (static_cast<double>(step_us) * 1e-6);
  cos_step_ = std::cos(step_angle);
  sin_step_ = std::sin(step_angle);
  anchor();
}

void OrbitAngleSteps::anchor() {
  orbit_.argumentOfLatitude(static_cast<double>(step_ * step_us_) * 1e-6, &cos_u_, &sin_u_);
  until_anchor_ = anchor_steps_;
}

void OrbitAngleSteps::seek(std::int64_t step) {
  if (step < 0) throw std::invalid_argument("OrbitAngleSteps: step must be >= 0");
  step_ = step - step % anchor_steps_;
  anchor();
  while (step_ < step) next();
}

Vec3 gravityGradientTorque_b(double mu, const Vec3& r_i, const Quaternion& q_ib,
                             const Mat3& inertia_b) {
  const double r = r_i.norm();
  return gravityGradientTorqueFromNadir_b(3.0 * mu / (r * r * r), -r_i / r, q_ib, inertia_b);
}

}  // namespace attsim::dynamics
