# Slew sequence: from rest, three rest-to-rest eigenaxis slews with holds between them: 90° about
# body z, then 60° about inertial x, then back to the start attitude (≈ 105°, the short way).
# Each slew's profile is limited by controller.limits.max_rate (0.05 rad/s) and by the wheels'
# torque about the slew axis.
#   attsim run scenarios/slew_sequence.yaml     (summary.json: one segment per command)
# Look at: summary.json segments[]: each slew settles below 0.1° (settle_time_s a little longer
# than the profile, ~40-55 s) and each hold's pointing error stays at arcseconds; ATT_REFERENCE
# (q_ib, omega_b, alpha_b) moving smoothly; wheel speeds returning towards zero after each slew
# (rest to rest: the momentum taken during the acceleration is given back while braking).
run:
  duration: 360.0          # [s]
spacecraft:
  initial:
    omega_b: [0, 0, 0]     # [rad/s] start at rest
controller:
  schedule:                # replaces the default schedule whole
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
    - {at: 10, verb: slew, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}          # 90° about z
    - {at: 100, verb: hold, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}
    - {at: 120, verb: slew, q_ib: [0.35355339059327379, -0.35355339059327379, 0.61237243569579447, 0.61237243569579447]}  # then 60° about inertial x
    - {at: 210, verb: hold, q_ib: [0.35355339059327379, -0.35355339059327379, 0.61237243569579447, 0.61237243569579447]}
    - {at: 230, verb: slew, q_ib: [0, 0, 0, 1]}                                             # back to the start
    - {at: 330, verb: hold, q_ib: [0, 0, 0, 1]}
