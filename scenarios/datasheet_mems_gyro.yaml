# A consumer-grade MEMS gyro given in data-sheet units (REFERENCES.md: ARW ≈ 0.3 °/√h, bias
# stability ≈ 5 °/h). Each data-sheet key replaces its SI key (arw, bias_instability,
# initial_bias_b); the resolved scenario holds the SI values.
# Look at: the resolved RUN/scenario.yaml, which holds arw, bias_instability and initial_bias_b in
# SI units (e.g. arw = 0.3 π/180 / 60 = 8.73e-5 rad/√s).
sensors:
  gyro:
    arw_deg_per_sqrt_hr: 0.3              # [deg/sqrt(h)] -> arw [rad/sqrt(s)]
    bias_instability_deg_per_hr: 5.0      # [deg/h] -> bias_instability [rad/s]
    bias_correlation_time: 100            # [s]
    initial_bias_deg_per_hr: [20, -15, 10]  # [deg/h] -> initial_bias_b [rad/s]
    quantization_rad: 1.0e-6              # [rad]
    max_rate: 4.36                        # [rad/s] (250 deg/s)
