# Overlay: replace the spacecraft-grade gyro of the default scenario by a consumer-grade MEMS gyro
# (REFERENCES.md "Attitude models": ARW ~ 0.3 deg/sqrt(h), bias stability ~ 5 deg/h). Only
# sensors.gyro changes; every other key keeps its default. Usage:
#   attsim run scenarios/mems_gyro.yaml
# Data-sheet keys are converted to SI on load (arw, bias_instability, initial_bias_b); see
# sensors/README.md for the sources and for how bias_instability is modelled.
# Look at: ATT_ESTIMATE.sigma_att_rad and the estimation error (attsim report: estimation error
# with ±3σ), both many times the default gyro's, because between star-tracker samples the attitude
# drifts by the MEMS ARW (8.7e-5 rad/√s · √0.2 s ≈ 8"), and while the tracker is blind in the slew
# (120-157 s) the estimate coasts on this gyro alone. The MEKF's bias model is a random walk; it
# gets the Gauss-Markov wander below as σ_u² = 2σ_b²/τ (controller/controller_config.cpp), so it
# stays consistent (in-process 50-200 s: mean NEES 5.6, χ²(6)). The held attitude is ~6.5"/6.5"/
# 17" RMS per axis, the filter's own σ (6.6"/6.6"/18"): above the tracker's 5" cross-axis σ
# because of the ARW drift between samples; the blind slew coasts to ~50"/45"/95" (tests/tools/
# scenario_examples_test.cpp; before the MEKF was told the Gauss-Markov term: 97" on x, 81" total).
sensors:
  gyro:
    arw_deg_per_sqrt_hr: 0.3            # [deg/sqrt(h)] angle random walk -> arw = 8.73e-5 rad/sqrt(s)
    bias_instability_deg_per_hr: 5.0    # [deg/h] Gauss-Markov bias sigma -> 2.42e-5 rad/s
    bias_correlation_time: 300          # [s] Gauss-Markov correlation time (assumed; see README)
    rrw: 0                              # [rad/s^1.5] MEMS data sheets give no RRW; the Gauss-Markov
                                        #   term carries the bias wander instead (the MEKF is told it)
    initial_bias_deg_per_hr: [5.0, -5.0, 5.0]  # [deg/h] turn-on bias, one bias stability per axis
