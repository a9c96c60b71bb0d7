# Wheel momentum build-up under gravity gradient: an elongated spacecraft (a boom along body z,
# J = diag(60, 60, 8) kg m^2) holds a fixed inertial attitude with its boom 45° from inertial z for
# one orbit (≈ 5677 s). The gravity-gradient torque 3 n^2 (n̂_b × J n̂_b) then has a secular part
# over the orbit, -(3/2) n^2 ĥ × (J ĥ) with ĥ the orbit normal in body axes (about 4e-5 N m here),
# besides its twice-per-orbit oscillation; the controller cancels it with the wheels, so the wheel
# momentum grows steadily while the pointing stays at arcseconds. No momentum dumping is modelled
# (no magnetorquers or thrusters): a longer run drives the wheels towards max_speed, which is when
# the controller's heartbeat says "wheels near saturation".
#   attsim run scenarios/momentum_buildup.yaml    (lockstep: a few minutes of wall time)
# Look at: ATT_TRUTH.wheel_speed drifting away from zero over the orbit; ATT_TRUTH.h_total_i
# (system momentum, inertial) changing by the integral of ATT_TRUTH.torque_disturbance_b;
# ACTUATOR_CMD.torque_b ≈ -torque_disturbance_b; pointing error at arcseconds throughout.
run:
  duration: 5677.0         # [s] one orbit at 500 km (2 pi sqrt(r^3 / mu))
spacecraft:
  inertia: [[60, 0, 0], [0, 60, 0], [0, 0, 8]]   # [kg m^2] boom along body z
  initial:
    q_ib: [0.38268343236508978, 0, 0, 0.92387953251128674]   # [-] 45° about inertial x
    omega_b: [0, 0, 0]     # [rad/s] at rest
controller:
  schedule:                # replaces the default schedule whole: hold the start attitude
    - {at: 0, verb: hold, q_ib: [0.38268343236508978, 0, 0, 0.92387953251128674]}
