# Two spacecraft in one run (README "Several spacecraft", default.yaml "fleet"): each gets its own
# dynamics, gyro, star tracker and controller on its own channel prefix (SC1_ATT_TRUTH,
# SC2_ATT_TRUTH, ...), and one logger records both. sc1 flies the embedded default (detumble,
# 90° slew about z, hold, nadir tracking) with run.seed; sc2 starts tumbling faster about another
# axis, slews about x instead, and has its own noise (run.seed + 1).
# Laid over the embedded default (scenarios/default.yaml): only the keys named here change.
run:
  duration: 300.0          # [s]
fleet:
  - name: sc1              # prefix SC1_, RUN/sc1/ (scenario.yaml, process logs, report)
  - name: sc2              # prefix SC2_, RUN/sc2/
    overrides:             # laid over this scenario for sc2 only
      spacecraft:
        initial:
          omega_b: [0.02, 0.015, -0.01]    # [rad/s]
      controller:
        schedule:          # replaces the schedule whole (for sc2)
          - {at: 0, verb: detumble}
          - {at: 120, verb: slew, q_ib: [0.70710678118654757, 0, 0, 0.70710678118654757]}   # 90° about x
          - {at: 250, verb: hold, q_ib: [0.70710678118654757, 0, 0, 0.70710678118654757]}
