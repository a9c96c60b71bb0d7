# Fault suite (issue 10): every case an automated test in the namespace harness, label `faults`.
# Two engineers add cases here: faults-a (process death, lossy bus, across hosts) and faults-b
# (hostile input, fuzzing, disk full, soak). Append your own block below; keep each test < 60 s.

# ---- faults-a: process death, lossy bus, across hosts
