#!/bin/bash
# Hostile input in LOCKSTEP (issue 10 item 3). Run inside scripts/netns-run.
#
#   hostile_lockstep_test.sh ATTSIM FLOODER
#
# A lockstep `attsim run` of the default scenario with every process (dynamics, gyro, star
# tracker, controller, logger) while attsim-test-hostile-flooder sends 600 hostile datagrams per
# second for 4 s on every channel (random bytes, truncated, trailing bytes, wrong array and string
# lengths, NaN/Inf from foreign publisher ids, huge values, well-formed messages ~31 years in the
# future from publisher ids above the real ones, then resend storms). The run is then ended with
# `attsim cmd stop`, and the same scenario is run again without the flood up to the same
# simulation time. Checks:
#  - every process counted what it was sent in its heartbeat (decode_errors / rejected; the
#    flooder checks this and prints one line per process); none crashed or was restarted;
#  - the flooded run's truth (ATT_TRUTH of the dynamics, publisher_id 1) is every truth instant
#    from 0 to where it stopped, each byte-identical (all fields but header.utime; the CSV export
#    prints doubles with 17 significant digits, so equal text is equal bits) to the unflooded
#    run's: in lockstep nothing of the flood may reach the simulation.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/hostile_common.sh"

attsim=$1
flooder=$2
long_duration=100000  # [s] the flooded run is stopped long before
truth_period_us=10000  # the default scenario's 100 Hz truth

work=$(mktemp -d /tmp/attsim-hostile-lockstep.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() {
  echo "hostile lockstep: FAIL: $*" >&2
  hostile_dump "$work/flooded" "$work/flooded.out"
  exit 1
}

"$attsim" run --clock lockstep --duration "$long_duration" --out "$work/flooded" --no-report \
  >"$work/flooded.out" 2>&1 &
launcher=$!
hostile_flood "$flooder" 4 13
"$attsim" cmd stop >/dev/null
status=0
wait "$launcher" || status=$?
echo "hostile lockstep: flooded run exit $status, flooder exit $flood_status (${SECONDS} s)"
tail -2 "$work/flooded.out"
hostile_check_run "$work/flooded" "$flood_status" "$status"

# The dynamics' truth rows (publisher_id 1: --instance 1), one line each, sim_utime first; the
# wall-clock columns (log_utime: when the logger received it; header.utime) left out.
truth_rows() {  # LOG OUT_DIR
  "$attsim" export "$1" --csv "$2" --channels 'ATT_TRUTH' >"$2.export.txt" 2>&1 ||
    fail "attsim export failed on $1"
  awk -F, '
    NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "header.publisher_id") p = i
                                          if ($i == "header.utime") u = i
                                          if ($i == "log_utime") l = i
                                          if ($i == "header.sim_utime") s = i }
              next }
    $p == 1 { line = $s; for (i = 1; i <= NF; i++) if (i != u && i != s && i != l) line = line "," $i
              print line }' "$2/ATT_TRUTH.csv" | sort -t, -k1,1n -u
}
truth_rows "$work/flooded/log.lcm" "$work/flooded_csv" >"$work/flooded_truth.txt"
rows=$(wc -l <"$work/flooded_truth.txt")
last_us=$(tail -1 "$work/flooded_truth.txt" | cut -d, -f1)
instants=$(cut -d, -f1 "$work/flooded_truth.txt" | sort -n -u | wc -l)
echo "hostile lockstep: flooded run logged $rows truth rows of publisher 1, last at $last_us us"
[[ "$rows" -gt 1000 ]] || fail "only $rows truth rows: the flood did not meet a running simulation"
[[ "$instants" -eq "$rows" ]] || fail "two different truth messages for one instant"
[[ "$rows" -eq $((last_us / truth_period_us + 1)) ]] ||
  fail "$rows truth rows for instants 0..$last_us us: some instant is missing"

# The same run without the flood, up to the same instant.
duration_s=$(awk -v t="$last_us" 'BEGIN {printf "%.6f", t / 1e6}')
"$attsim" run --clock lockstep --duration "$duration_s" --out "$work/reference" --no-report \
  >"$work/reference.out" 2>&1 || fail "reference run failed: $(tail -3 "$work/reference.out")"
truth_rows "$work/reference/log.lcm" "$work/reference_csv" >"$work/reference_truth.txt"
reference_rows=$(wc -l <"$work/reference_truth.txt")
echo "hostile lockstep: reference run logged $reference_rows truth rows (${SECONDS} s)"
# Every flooded instant must be in the reference with the same bytes.
LC_ALL=C sort "$work/flooded_truth.txt" >"$work/flooded_sorted.txt"
LC_ALL=C sort "$work/reference_truth.txt" >"$work/reference_sorted.txt"
differ=$(LC_ALL=C comm -23 "$work/flooded_sorted.txt" "$work/reference_sorted.txt" | wc -l)
if [[ "$differ" -ne 0 ]]; then
  LC_ALL=C comm -23 "$work/flooded_sorted.txt" "$work/reference_sorted.txt" | head -3 >&2
  fail "$differ of $rows truth rows of the flooded run differ from the run without the flood"
fi
echo "hostile lockstep: $rows of $rows truth instants byte-identical to the unflooded run"
echo "hostile lockstep: PASS"
