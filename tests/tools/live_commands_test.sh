#!/bin/bash
# attsim cmd reaches a run started --isolated, given its run directory (issue 7 item 6).
# A realtime hold at the identity; 3 s in, `attsim cmd slew --axis 0,0,1 --angle-deg 10`. Physics
# check: the reference ends exactly 10° about z from the start, and the true attitude within
# kTruthToleranceDeg of it (the hold's pointing error is arcseconds; 0.05° leaves room for the
# settling that is still going on 15 s after the command).
# Run inside a private network namespace (scripts/netns-run); the run makes its own nested one.
set -euo pipefail
ATTSIM=$1
kTruthToleranceDeg=0.05
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/hold.yaml" <<'YAML'
run: {duration: 20.0, clock: realtime}
spacecraft:
  initial: {q_ib: [0, 0, 0, 1], omega_b: [0, 0, 0]}
orbit: {phase_deg: 270}
controller:
  schedule:
    - {at: 0, verb: hold, q_ib: [0, 0, 0, 1]}
YAML
"$ATTSIM" run "$work/hold.yaml" --isolated --out "$work/run" --progress none --no-report \
  > "$work/run.out" 2>&1 &
run_pid=$!
# The run directory tells `attsim cmd` how to reach the isolated run; wait until it is there.
for _ in $(seq 1 100); do [ -f "$work/run/scenario.yaml" ] && break; sleep 0.1; done
sleep 3
"$ATTSIM" cmd slew --axis 0,0,1 --angle-deg 10 --run-dir "$work/run"
wait "$run_pid" || { echo "FAIL: attsim run exited $?"; cat "$work/run.out"; exit 1; }
"$ATTSIM" export "$work/run/log.lcm" --csv "$work/csv" --channels '^ATT_TRUTH$|^ATT_REFERENCE$' > /dev/null
# Rotation angle about z of the last row's quaternion: 2 atan2(q3, q4), q_ib columns by name.
angle_deg() {  # CSV, column prefix (q_ib or q_ref_ib ...)
  awk -F, -v prefix="$2" '
    NR == 1 { for (i = 1; i <= NF; ++i) { if ($i == prefix "[2]") c = i; if ($i == prefix "[3]") d = i } next }
    { z = $c; w = $d }
    END { if (!c || !d) { print "nan"; exit } printf "%.6f\n", 2 * atan2(z, w) * 45 / atan2(1, 1) }' "$1"
}
ref_col=$(head -1 "$work/csv/ATT_REFERENCE.csv" | tr , '\n' | grep -m1 -E '^q_[a-z_]*\[2\]$' | sed 's/\[2\]$//')
truth_deg=$(angle_deg "$work/csv/ATT_TRUTH.csv" q_ib)
ref_deg=$(angle_deg "$work/csv/ATT_REFERENCE.csv" "$ref_col")
echo "final reference ${ref_deg}°, final truth ${truth_deg}° about z (commanded 10°)"
awk -v r="$ref_deg" -v t="$truth_deg" -v tol="$kTruthToleranceDeg" 'BEGIN {
  if (r - 10 > 1e-6 || 10 - r > 1e-6) { print "FAIL: reference did not end at 10°"; exit 1 }
  if (t - r > tol || r - t > tol) { print "FAIL: truth not within " tol "° of the reference"; exit 1 }
  print "PASS" }'
