# Nadir tracking for 600 s: body +z towards the Earth's centre, body -y along the orbit normal,
# body x along the velocity (the LVLH frame, controller/guidance.hpp nadirAttitude), so the body
# turns at the orbital rate n = sqrt(mu / r^3) ≈ 1.1e-3 rad/s about body -y. The star tracker
# (boresight body -z, scenarios/default.yaml q_bs) looks at the zenith the whole time. The body
# starts at rest at the identity attitude; the rate-limited control law brings it onto the moving
# reference in the first minute.
#   attsim run scenarios/nadir_tracking.yaml
# Look at: ATT_TRUTH.omega_b settling at [0, -n, 0] (n = 1.1e-3 rad/s); summary.json
# pointing_error_deg at arcseconds after the acquisition; ATT_REFERENCE.omega_b constant
# [0, -n, 0]; STAR_TRACKER valid throughout; wheel speeds following the gravity-gradient torque.
run:
  duration: 600.0          # [s]
spacecraft:
  initial:
    omega_b: [0, 0, 0]     # [rad/s] start at rest
controller:
  schedule:                # replaces the default schedule whole
    - {at: 0, verb: track, reference: nadir}
