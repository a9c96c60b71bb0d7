// Rigid spacecraft with reaction wheels and disturbance torques: the truth model of
// attsim-dynamics. No LCM and no logging here (STYLE.md); the adapter maps Truth to
// attitude_truth_t.
//
// Convention (one, used everywhere below):
//   inertia_b = J is the inertia of the WHOLE spacecraft about its centre of mass, wheels included
//   as if their rotors were locked (what a mass-properties report gives). Wheel k has unit spin
//   axis a_k (body frame), rotor inertia Jw_k about a_k, and speed Ω_k RELATIVE TO THE BODY. Then
//     total angular momentum   h_b = J ω + Σ_k a_k Jw_k Ω_k                            (1)
//     rotor axial momentum     g_k = Jw_k (a_k·ω + Ω_k)       (absolute spin of rotor k)
//     kinetic energy           T   = ½ ωᵀ J_s ω + ½ Σ_k Jw_k (a_k·ω + Ω_k)²
//   with J_s = J − Σ_k Jw_k a_k a_kᵀ, the inertia of everything except the rotors' spin
//   (so ω̇ is solved with J_s, and J_s must be positive definite).
// Equations of motion (as in Markley & Crassidis, "Fundamentals of Spacecraft Attitude
// Determination and Control", ch. 3, rigid body with reaction wheels; written out in this
// notation), with u_k = τ_k − c_k Ω_k the net axial torque on rotor k (motor torque τ_k minus
// viscous friction; both are internal, exchanged with the body):
//     ġ_k = u_k                                   rotor axial momentum (axisymmetric rotor)
//     J_s ω̇ = τ_ext − ω × h_b − Σ_k a_k u_k      total momentum, ḣ_b + ω × h_b = τ_ext
//     Ω̇_k = u_k / Jw_k − a_k·ω̇
//     q̇ = ½ q ⊗ [ω_b; 0]                          DESIGN.md §2 (body-frame rate)
//     θ̇_b = ω_b                                    running rate integral for sensors
// Internal torques cancel in ḣ, so wheel torque and friction only move momentum between the
// body and the rotors; only τ_ext (disturbances, ideal actuator) changes h_i.
//
// Integration: fixed-step classical RK4 over (q, ω, Ω, θ_b), inputs held constant over a step
// (zero-order hold), gravity gradient evaluated at each stage's attitude and time. The quaternion
// is normalised after each step; this cannot bias the attitude because the kinematics is linear
// and homogeneous in q (q/|q| follows the same rotation), which the tests demonstrate.
// (With gravity gradient on, the torque uses R(q) computed with 1/|q|², so it is scale-free too.)
// Wheel limits: the motor torque is clipped to ±max_torque, then a speed limiter picks, within
// that range, the torque closest to the command that keeps Ω_k + dt Ω̇_k within ±max_speed.
// Time is an integer number of steps of an integer number of µs: no floating-point drift.
// The orbit's argument of latitude at the step instants is carried by exact angle addition from
// a true sincos every kOrbitAnchorSteps steps (OrbitAngleSteps: within kOrbitAnchorSteps × 3 ulp
// = 3.3e-14 of sincos, a pure function of the step count); position_i in the truth is from its
// own sincos.
// Torque noise at step k is drawn from Random(stream seed + k): a pure function of (seed, k), so
// a checkpoint needs no generator state.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/quaternion.hpp"
#include "dynamics/circular_orbit.hpp"

namespace attsim::dynamics {

// The message carries num_wheels as int8.
inline constexpr int kMaxWheelCount = 127;
// [-] steps between true sincos evaluations of the orbit angle (angle addition in between).
inline constexpr std::int64_t kOrbitAnchorSteps = 100;

struct ReactionWheelParams {
  Vec3 axis_b = Vec3::UnitX();    // [-] spin axis, body frame (unit within 1e-3; normalised)
  double inertia = 0.01;          // [kg m^2] rotor inertia about its spin axis
  double max_torque = 0.1;        // [N m] motor torque limit, magnitude
  double max_speed = 600.0;       // [rad/s] speed limit relative to the body, magnitude; the
                                  //   drive holds it (it may brake against the command)
  double viscous_friction = 0.0;  // [N m s/rad] friction torque on the rotor = −c Ω (0: none)

  // Throws std::invalid_argument naming the field with `prefix` ("wheels[2]").
  void validate(const std::string& prefix) const;
};

struct DisturbanceParams {
  bool gravity_gradient = true;           // [-] 3 μ/r³ (n_b × J n_b) on the circular orbit
  Vec3 constant_torque_b = Vec3::Zero();  // [N m] constant body-frame torque
  double torque_noise_sigma = 0.0;  // [N m/√Hz] white torque noise per axis, σ/√dt per step
};

struct Params {
  double step = 0.001;  // [s] RK4 step; must be a whole number of µs
  Mat3 inertia_b = (Mat3() << 12.0, 0.3, -0.2, 0.3, 14.0, 0.1, -0.2, 0.1, 9.0).finished();
  // ^ [kg m^2] whole spacecraft incl. locked rotors, about the centre of mass, body frame
  std::vector<ReactionWheelParams> wheels;  // [-] empty: ideal body-torque actuator
  OrbitParams orbit;                        // [-] circular orbit (position_i, gravity gradient)
  DisturbanceParams disturbances;           // [-]
  std::uint64_t seed = 1;              // [-] run seed; the noise stream is "dynamics.torque_noise"
  double max_command_magnitude = 1e3;  // [N m] commands beyond this are corrupt, not saturated
  bool normalize_quaternion = true;    // [-] project q to unit norm after each step

  // Throws std::invalid_argument naming the offending field.
  void validate() const;
  std::int64_t stepUs() const;  // [µs] step as an integer (validate() guarantees it is exact)
};

// What the actuators are told to do, held until the next command (zero-order hold).
struct ActuatorCommand {
  Vec3 torque_b = Vec3::Zero();      // [N m] body torque; applied only when there are no wheels
  std::vector<double> wheel_torque;  // [N m] motor torque per wheel (reaction on body = −a_k τ_k)
};

// Everything needed to continue a run exactly: the integrated state and the held inputs.
struct State {
  std::int64_t step_count = 0;           // [-] steps since scenario start (time = steps × step)
  Quaternion q_ib;                       // [-] body -> inertial, scalar-last (not canonicalised)
  Vec3 omega_b = Vec3::Zero();           // [rad/s] body rate w.r.t. inertial, body frame
  std::vector<double> wheel_speed;       // [rad/s] rotor speed relative to the body
  Vec3 theta_b = Vec3::Zero();           // [rad] ∫ ω_b dt since scenario start
  Vec3 command_torque_b = Vec3::Zero();  // [N m] held ideal-actuator torque
  std::vector<double> command_wheel_torque;  // [N m] held motor torque commands (before limits)
  Vec3 external_torque_b = Vec3::Zero();     // [N m] held extra external torque (setExternalTorque)

  // Text blob with every double as a C99 hex float: restores bit for bit.
  std::string serialize() const;
  // Throws std::invalid_argument on anything that is not a blob written by serialize().
  static State deserialize(const std::string& blob);
};

// The truth at the current instant: all attitude_truth_t carries, plus a few extras for tests.
struct Truth {
  std::int64_t step_count = 0;           // [-]
  std::int64_t time_us = 0;              // [µs] since scenario start
  Quaternion q_ib;                       // [-] canonical, q4 >= 0
  Vec3 omega_b = Vec3::Zero();           // [rad/s]
  Vec3 alpha_b = Vec3::Zero();           // [rad/s^2] ω̇_b under the inputs held for the next step
  Vec3 torque_control_b = Vec3::Zero();  // [N m] ideal actuator torque, or −Σ a_k τ_k (motors)
  Vec3 torque_disturbance_b = Vec3::Zero();  // [N m] gravity gradient + constant + noise + external
  Vec3 torque_friction_b =
      Vec3::Zero();  // [N m] reaction of wheel friction on the body, +Σ a_k c_k Ω_k
  std::vector<double> wheel_speed;   // [rad/s] relative to the body
  std::vector<double> wheel_torque;  // [N m] motor torque applied (after torque/speed limits)
  Vec3 h_total_b = Vec3::Zero();     // [N m s] eq (1), body frame
  Vec3 h_total_i = Vec3::Zero();     // [N m s] eq (1), inertial frame
  Vec3 h_wheels_b = Vec3::Zero();    // [N m s] Σ a_k g_k, rotors' absolute axial momentum
  double kinetic_energy = 0.0;       // [J] body and rotors
  Vec3 theta_b = Vec3::Zero();       // [rad]
  Vec3 position_i = Vec3::Zero();    // [m] on the circular orbit
};

class RigidBodyModel {
 public:
  // Validates params; starts at t = 0, identity attitude, at rest, wheels stopped, no commands.
  explicit RigidBodyModel(Params params);

  const Params& params() const { return params_; }
  std::size_t numWheels() const { return params_.wheels.size(); }
  const CircularOrbit& orbit() const { return orbit_; }

  // Back to t = 0 with this attitude (normalised), rate and wheel speeds (empty = all stopped);
  // clears the held commands. Throws std::invalid_argument on non-finite or wrong-sized values.
  void setInitialConditions(const Quaternion& q_ib, const Vec3& omega_b,
                            const std::vector<double>& wheel_speed = {});
  // Checkpoint restore, exact (no renormalisation). Throws std::invalid_argument if the state is
  // non-finite, has a non-unit q (beyond 1e-6), a negative step count or the wrong wheel count.
  void setState(const State& state);
  const State& state() const { return state_; }

  // Held inputs. Return false (and keep the previous input) for a non-finite value, a magnitude
  // beyond params.max_command_magnitude, or a wheel_torque size different from numWheels().
  bool setCommand(const ActuatorCommand& command);
  bool setExternalTorque(const Vec3& torque_b);

  void step();                       // one RK4 step of params.step
  void advance(std::int64_t steps);  // `steps` steps

  std::int64_t stepCount() const { return state_.step_count; }
  std::int64_t timeUs() const { return state_.step_count * step_us_; }
  double time() const;  // [s], from the integer step count

  Truth truth() const;

 private:
  // The step's kernels are instantiated per wheel count (N = 3 and 4 fixed, Eigen::Dynamic for any
  // other count): fixed-size Eigen vectors on the stack, so a step never touches the heap, and
  // the 3 x N products unroll and vectorise for the common wheel sets.
  template <int N>
  using WheelVector = Eigen::Matrix<double, N, 1, 0, (N == Eigen::Dynamic ? kMaxWheelCount : N), 1>;
  template <int N>
  struct StageRates;  // time derivative of (q, ω, Ω) at one RK4 stage (θ̇_b = ω_b)
  template <int N>
  struct RotorTerms;  // the rotor torques' terms, constant over a step without friction
  struct HeldTorques {                      // constant over one step (zero-order hold)
    Vec3 external_b = Vec3::Zero();         // [N m] all external except gravity gradient
    Vec3 control_b = Vec3::Zero();          // [N m] the ideal-actuator part of it
    Vec3 noise_b = Vec3::Zero();            // [N m]
  };

  HeldTorques heldTorques() const;
  Vec3 noiseTorque_b(std::int64_t step_count) const;
  template <int N>
  WheelVector<N> heldMotorTorque() const;  // [N m] commands clipped to ±max_torque
  template <int N>
  void evaluate(const Vec3* nadir_i, const Vec4& q, const Vec3& omega_b,
                const WheelVector<N>& wheel_speed, const WheelVector<N>& motor_torque,
                const Vec3& torque_external_b, StageRates<N>& rates,
                Vec3* torque_gravity_b = nullptr, const RotorTerms<N>* rotor = nullptr) const;
  template <int N>
  void evaluateFixed(const Vec3* nadir_i, const Vec4& q, const Vec3& omega_b,
                     const WheelVector<N>& wheel_speed, const WheelVector<N>& motor_torque,
                     const Vec3& torque_external_b, StageRates<N>& rates,
                     Vec3* torque_gravity_b, const RotorTerms<N>* rotor) const;
  template <int N>
  bool rotorTerms(const WheelVector<N>& motor_torque, RotorTerms<N>& terms) const;
  template <int N>
  bool applySpeedLimits(const WheelVector<N>& wheel_speed, WheelVector<N>& motor_torque,
                        StageRates<N>& rates) const;  // true if it changed a motor torque
  template <int N>
  void stepWith();
  template <int N>
  Truth truthWith() const;
  void checkSizes(const State& state) const;

  Params params_;
  CircularOrbit orbit_;
  std::int64_t step_us_;
  double dt_;                                        // [s] step_us_ × 1e-6
  Eigen::Matrix<double, 3, Eigen::Dynamic> axes_b_;  // columns a_k
  Eigen::VectorXd wheel_inertia_;                    // Jw_k
  Eigen::VectorXd inv_wheel_inertia_;                // 1 / Jw_k
  Eigen::VectorXd friction_;                         // c_k
  Eigen::VectorXd max_torque_;                       // [N m] per wheel
  Eigen::VectorXd speed_gain_;  // ∂Ω̇_k/∂τ_k = 1/Jw_k + a_kᵀ J_s⁻¹ a_k, for the speed limit
  Eigen::VectorXd limiter_skip_bound_;  // [rad/s] the limiter's skip test, constant side
  bool frictionless_ = false;           // every c_k == 0
  Mat3 inertia_spin_excluded_inv_b_;                             // J_s⁻¹
  Eigen::Matrix<double, 3, Eigen::Dynamic> inv_inertia_axes_b_;  // columns J_s⁻¹ a_k
  std::uint64_t noise_stream_seed_;
  // Orbit at the RK4 stage times t, t + h/2, t + h: one sincos at t, then exact angle additions
  // with these constants (cos/sin of n h/2 and n h).
  double gravity_coefficient_ = 0.0;  // [1/s^2] 3 μ / r³
  double cos_half_step_ = 1.0, sin_half_step_ = 0.0, cos_step_ = 1.0, sin_step_ = 0.0;
  State state_;
  // cos/sin of the argument of latitude at state_.step_count (kept there by every state change):
  // a true sincos every kOrbitAnchorSteps steps, angle addition in between (OrbitAngleSteps).
  OrbitAngleSteps orbit_angle_;
  // truth() evaluates the next step's first RK4 stage (rates after the speed limiter, and the
  // limited motor torques); step() reuses them while nothing has changed in between (3 or 4
  // wheels): the same bits. Every state or input change clears it. (truth() writes it: a model
  // is used by one thread at a time.)
  struct FirstStage {
    static constexpr int kMaxFixedWheels = 4;
    Vec4 q_dot = Vec4::Zero();
    Vec3 omega_dot = Vec3::Zero();
    double wheel_accel[kMaxFixedWheels] = {};
    double motor_torque[kMaxFixedWheels] = {};
  };
  mutable FirstStage first_stage_;
  mutable std::int64_t first_stage_step_ = -1;  // the step_count it belongs to; -1: none
};

}  // namespace attsim::dynamics
