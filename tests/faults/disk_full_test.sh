#!/bin/bash
# Disk full while logging (issue 10 item 4). Run inside scripts/netns-run: its private mount
# namespace lets this script mount a small tmpfs that nobody else sees.
#
#   disk_full_test.sh ATTSIM CLOCK
#
# A `attsim run` of the default scenario (every process) whose logger writes to a 512 KiB tmpfs,
# 60 s (lockstep) or 25 s (realtime) of simulated time (a full log is ~70 kB per simulated
# second, so the tmpfs fills after ~7 s). Checks:
#  - the logger says so: an error line naming the cause ("No space left on device") in its log,
#    and its heartbeat (from summary.json) in STATE_ERROR with a note saying the log write failed;
#  - the simulation keeps running: the dynamics reaches the end (summary sim time = duration),
#    no process is restarted;
#  - what was written is a valid log: `attsim log info` reads it (exit 0), it starts with the
#    ATTSIM_SCENARIO event, holds ATT_TRUTH up to some time > 0, and has no sequence gaps.
set -euo pipefail

attsim=$1
clock=$2
# Realtime runs in wall time: shorter, to keep the test under a minute.
duration=$([[ "$clock" == realtime ]] && echo 25 || echo 60)
tmpfs_bytes=$((512 * 1024))

# No plots (older attsim builds have no --no-report).
no_report=()
if "$attsim" run --help | grep -q -- --no-report; then no_report=(--no-report); fi
work=$(mktemp -d /tmp/attsim-diskfull.XXXXXX)
small="$work/small"
mkdir -p "$small"
cleanup() {
  umount "$small" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
mount -t tmpfs -o size=$tmpfs_bytes tmpfs "$small"
echo "disk full: $(df -k "$small" | tail -1)"

fail() {
  echo "disk full: FAIL: $*" >&2
  for f in "$work"/run/*.log; do
    echo "---- $f" >&2
    tail -15 "$f" >&2
  done
  exit 1
}

run="$work/run"
status=0
"$attsim" run --clock "$clock" --duration "$duration" --out "$run" "${no_report[@]}" \
  --set "processes.logger.command=[attsim-logger, -o, $small/log.lcm]" \
  >"$work/launcher.out" 2>&1 || status=$?
echo "disk full: attsim run exit $status; tmpfs: $(df -k "$small" | tail -1)"
cat "$work/launcher.out" | tail -5

logger_log=$(ls "$run"/*logger*.log | head -1)
grep -q "No space left on device" "$logger_log" || fail "the logger did not name the cause"
grep -m1 "cannot write the log any more" "$logger_log" || fail "no error line from the logger"

summary="$run/summary.json"
[[ -f "$summary" ]] || fail "no summary.json"
echo "disk full: summary status $(jq -r .status "$summary") $(jq -r '.reason // ""' "$summary")"
jq -c '.processes.logger | {last_state, last_note, heartbeat_states, exits, restarts}' "$summary"
jq -e '.processes.logger.last_note | test("LOG WRITE FAILED")' "$summary" >/dev/null ||
  fail "the logger's heartbeat note does not say the log write failed"
jq -e '(.processes.logger.heartbeat_states.error // 0) > 0' "$summary" >/dev/null ||
  fail "the logger's heartbeat never said STATE_ERROR"
restarts=$(jq '[.processes[].restarts] | add' "$summary")
[[ "$restarts" == "0" ]] || fail "$restarts restarts"
# The simulation went on to the end: the launcher says complete, the dynamics says where it stopped.
jq -e '.status == "complete"' "$summary" >/dev/null || fail "the run did not complete"
grep -m1 "stopped at sim time" "$run/dynamics.log"
grep -q "stopped at sim time ${duration}.000000 s" "$run/dynamics.log" || fail "the dynamics did not reach $duration s"
[[ $status -eq 0 || $status -eq 1 ]] || fail "attsim run exit $status"

"$attsim" log info "$small/log.lcm" --json >"$work/info.json" || fail "attsim log info cannot read the log"
"$attsim" log info "$small/log.lcm" | head -20
first=$(jq -r .first_channel "$work/info.json")
[[ "$first" == "ATTSIM_SCENARIO" ]] || fail "first event is $first"
truth_last=$(jq '.channels[] | select(.channel == "ATT_TRUTH") | .last_sim_utime / 1e6' "$work/info.json")
gaps=$(jq .seq_gaps "$work/info.json")
echo "disk full: log holds ATT_TRUTH to sim $truth_last s, $(jq .events "$work/info.json") events, gaps $gaps"
awk -v t="$truth_last" -v d="$duration" 'BEGIN {exit !(t > 0 && t < d)}' ||
  fail "the log should end inside the run (last truth $truth_last s)"
[[ "$gaps" == "0" ]] || fail "$gaps sequence gaps in what was written"
echo "disk full: PASS"
