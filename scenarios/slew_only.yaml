# A 90° slew about body z from rest, then hold: no detumble phase, a short run.
# Laid over the embedded default (scenarios/default.yaml): only the keys named here change.
#   attsim run scenarios/slew_only.yaml
# Look at: summary.json segments[1] (the slew): settle_time_s, a little over the profile's
# duration (~40 s at controller.limits.max_rate 0.05 rad/s); ATT_REFERENCE.omega_b rising, coasting
# and braking about z; the last hold at arcseconds.
run:
  duration: 200.0          # [s]
spacecraft:
  initial:
    omega_b: [0, 0, 0]     # [rad/s] start at rest
controller:
  schedule:                # replaces the default schedule whole
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
    - {at: 10, verb: slew, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}   # 90° about z
    - {at: 150, verb: hold, q_ib: [0, 0, 0.70710678118654757, 0.70710678118654757]}
