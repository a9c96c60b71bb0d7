# Detumble only: the body starts tumbling at 5 °/s about every axis and the controller damps the
# rate on the gyro alone (the star tracker gives no solution above sensors.star_tracker.max_rate,
# 2 °/s), until |ω| stays below controller.detumble.threshold for controller.detumble.dwell; the
# guidance then holds the attitude it reached.
#   attsim run scenarios/detumble.yaml
# Look at: ATT_REFERENCE.mode going 1 (detumble) -> 2 (hold); |ATT_TRUTH.omega_b| falling from
# 0.15 rad/s to below 0.002 rad/s in about a minute (the torque limit, 0.1 N m per axis, sets the
# pace: |J ω| ≈ 1.8 N m s to remove); STAR_TRACKER valid again (status 3 "rate too high" before);
# ATT_TRUTH.wheel_speed taking the body's momentum and staying inside max_speed (600 rad/s);
# ATT_TRUTH.h_total_i constant apart from the small gravity-gradient torque.
run:
  duration: 150.0          # [s]
spacecraft:
  initial:
    omega_b: [0.087266462599716474, 0.087266462599716474, 0.087266462599716474]  # [rad/s] 5 °/s per axis
controller:
  schedule:                # replaces the default schedule whole
    - {at: 0, verb: detumble}
