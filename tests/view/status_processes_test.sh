#!/bin/bash
# attsim status against real processes (run inside scripts/netns-run: it sends LCM traffic).
#   status_processes_test.sh ATTSIM GYRO STAR_TRACKER
# 1. attsim-gyro and attsim-star-tracker (they heartbeat without any truth) are both listed by
#    `attsim status --once` with their names, pids and a live state, and it exits 0.
# 2. The live view, after the gyro is killed, shows it STALE once > 3 s (kStatusStaleAfterS) have
#    passed, while the star tracker stays live.
# 3. With no process at all, --once exits 1.
set -uo pipefail
attsim=$1 gyro=$2 star_tracker=$3
[[ "${ATTSIM_NETNS:-}" == 1 ]] || { echo "must run inside scripts/netns-run" >&2; exit 2; }
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; echo "--- last output:" >&2; cat "$work"/*.out >&2 2>/dev/null; exit 1; }

"$attsim" status --once >"$work/none.out" 2>&1
rc=$?
[[ $rc -eq 1 ]] || fail "status --once with no process exited $rc, expected 1"
grep -q "no process seen" "$work/none.out" || fail "no 'no process seen' message"

"$gyro" --clock realtime >"$work/gyro.log" 2>&1 &
gyro_pid=$!; pids+=("$gyro_pid")
"$star_tracker" --clock realtime >"$work/st.log" 2>&1 &
st_pid=$!; pids+=("$st_pid")
sleep 1.5

"$attsim" status --once >"$work/once.out" 2>&1 || fail "status --once exited $? with two processes up"
cat "$work/once.out"
live_states='(STARTING|RUNNING|STALLED|PAUSED)'
grep -Eq "^attsim-gyro +$gyro_pid +$live_states " "$work/once.out" || fail "attsim-gyro (pid $gyro_pid) not listed live"
grep -Eq "^attsim-star-tracker +$st_pid +$live_states " "$work/once.out" || fail "attsim-star-tracker (pid $st_pid) not listed live"
[[ $(grep -c '^attsim-' "$work/once.out") -eq 2 ]] || fail "expected exactly two process rows"

"$attsim" status >"$work/live.out" 2>&1 &
live_pid=$!; pids+=("$live_pid")
sleep 2.5
kill -KILL "$gyro_pid"; wait "$gyro_pid" 2>/dev/null
sleep 5  # > kStatusStaleAfterS after the gyro's last beat, plus one refresh
kill -TERM "$live_pid"; wait "$live_pid"; rc=$?
[[ $rc -eq 0 ]] || fail "live status exited $rc on SIGTERM"
grep -q $'\033\[H\033\[2J' "$work/live.out" || fail "live view does not clear the screen in place"
# The last frame: everything after the last clear-screen sequence.
last=$(awk 'BEGIN{RS="\033\\[H\033\\[2J"} {f=$0} END{printf "%s", f}' "$work/live.out")
echo "$last"
grep -Eq "^attsim-gyro +$gyro_pid +STALE " <<<"$last" || fail "killed gyro not STALE in the last frame"
grep -Eq "^attsim-star-tracker +$st_pid +$live_states " <<<"$last" || fail "star tracker not live in the last frame"
echo "status_processes_test: ok"
