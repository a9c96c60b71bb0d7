#!/bin/bash
# Hostile input (issue 10 item 3). Run inside scripts/netns-run.
#
#   hostile_input_test.sh ATTSIM FLOODER
#
# A realtime `attsim run` of the default scenario with every process (dynamics, gyro, star
# tracker, controller, logger) while attsim-test-hostile-flooder sends 600 hostile datagrams per
# second for 12 s on every channel (random bytes, truncated, trailing bytes, wrong array and
# string lengths, NaN/Inf, huge values, resend storms). Checks:
#  - every process counted what it was sent in its heartbeat (decode_errors / rejected; the
#    flooder checks this and prints one line per process);
#  - no process crashed or was restarted, and the run completed;
#  - the state stayed finite: every ATT_TRUTH and ATT_ESTIMATE of the real publishers in the log
#    has only finite numbers (the log also holds the hostile datagrams, recorded raw).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/hostile_common.sh"

attsim=$1
flooder=$2
duration=25

# No plots (older attsim builds have no --no-report).
no_report=()
if "$attsim" run --help | grep -q -- --no-report; then no_report=(--no-report); fi
work=$(mktemp -d /tmp/attsim-hostile.XXXXXX)
trap 'rm -rf "$work"' EXIT
run="$work/run"
fail() {
  echo "hostile input: FAIL: $*" >&2
  hostile_dump "$run" "$work/launcher.out"
  exit 1
}

"$attsim" run --clock realtime --duration "$duration" --out "$run" "${no_report[@]}" \
  >"$work/launcher.out" 2>&1 &
launcher=$!
hostile_flood "$flooder" 12 11
status=0
wait "$launcher" || status=$?
echo "hostile input: attsim run exit $status, flooder exit $flood_status"
tail -3 "$work/launcher.out"
hostile_check_run "$run" "$flood_status" "$status"

"$attsim" log info "$run/log.lcm" >"$work/info.txt" || fail "attsim log info failed on the log"
"$attsim" export "$run/log.lcm" --csv "$work/csv" --channels 'ATT_TRUTH|ATT_ESTIMATE' \
  >"$work/export.txt" 2>&1 || fail "attsim export failed on the log"
for channel in ATT_TRUTH ATT_ESTIMATE; do
  csv="$work/csv/$channel.csv"
  [[ -f "$csv" ]] || fail "no $channel in the log"
  # The real publisher is the one with the most rows; hostile rows come from many random ids.
  awk -F, -v channel="$channel" '
    NR == 1 { for (i = 1; i <= NF; i++) if ($i == "header.publisher_id") col = i; next }
    { rows[$col]++; line[NR] = $0; pub[NR] = $col }
    END {
      best = ""; for (p in rows) if (best == "" || rows[p] > rows[best]) best = p
      bad = 0; n = 0
      for (r in line) {
        if (pub[r] != best) continue
        n++
        if (tolower(line[r]) ~ /nan|inf/) bad++
      }
      printf "hostile input: %s: %d rows from publisher %s (%d other rows), %d not finite\n", channel, n, best, NR - 1 - n, bad
      exit !(bad == 0 && n > 0)
    }' "$csv" || fail "non-finite $channel from the real publisher"
done
echo "hostile input: PASS"
