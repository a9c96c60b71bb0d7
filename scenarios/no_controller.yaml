# Torque-free tumbling with sensors only (DESIGN.md §4: only enabled participants are waited for).
run:
  duration: 120.0          # [s]
spacecraft:
  wheels: []               # no wheels: nothing stores momentum, |H| stays that of the body
disturbances:
  gravity_gradient: false
processes:
  controller: {enabled: false}
