# Torque-free tumbling with sensors only (DESIGN.md §4: only enabled participants are waited for).
#   attsim run scenarios/no_controller.yaml
# Look at: ATT_TRUTH.h_total_i and kinetic_energy constant (torque-free: only round-off drift),
# omega_b nutating about the body's axes (Euler's equations); GYRO and STAR_TRACKER still published
# at every sample (STAR_TRACKER valid = false with a status whenever it has no solution).
run:
  duration: 120.0          # [s]
spacecraft:
  wheels: []               # no wheels: nothing stores momentum, |H| stays that of the body
disturbances:
  gravity_gradient: false
processes:
  controller: {enabled: false}
