#!/bin/bash
# attsim spy against a real simulation (run inside scripts/netns-run: it sends LCM traffic).
#   spy_processes_test.sh ATTSIM BIN_DIR... -- JAVA CLASS_PATH [SCREENSHOT.png]
# Starts Xvfb, a realtime `attsim run` of the default scenario (the real processes, found on
# PATH from BIN_DIRs), then `attsim spy`; checks lcm-spy stays up >= 5 s and prints
# "Found N LCM types" with N >= 13 (every lcmtypes/*.lcm type), and that ChannelDecodeCheck
# (lcm-spy's own type database) decodes at least one message on every attsim channel of the run.
# With SCREENSHOT, a PNG of the Xvfb screen (lcm-spy's channel table) is written there.
set -uo pipefail
attsim=$1; shift
bins=()
while [[ $# -gt 0 && "$1" != "--" ]]; do bins+=("$1"); shift; done
shift
java=$1 check_cp=$2 screenshot=${3:-}
[[ "${ATTSIM_NETNS:-}" == 1 ]] || { echo "must run inside scripts/netns-run" >&2; exit 2; }
readonly kMinTypes=13      # lcmtypes/*.lcm holds 13 message types
readonly kSpyUpS=6         # [s] lcm-spy must stay up at least 5 s
readonly kDecodeTimeoutS=30

work=$(mktemp -d)
pids=()
cleanup() {
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null; done
  sleep 1; for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null; rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; for f in "$work"/*.log; do echo "--- $f" >&2; tail -20 "$f" >&2; done; exit 1; }

for b in "${bins[@]}"; do PATH="$b:$PATH"; done
export PATH

# -displayfd: Xvfb picks a free display itself and writes its number once it accepts clients.
Xvfb -displayfd 3 -screen 0 1280x800x24 -nolisten tcp 3>"$work/display" >"$work/xvfb.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -s "$work/display" ]] && break; sleep 0.1; done
[[ -s "$work/display" ]] || fail "Xvfb did not start"
display=":$(tr -d '[:space:]' <"$work/display")"
export DISPLAY=$display

"$attsim" run --clock realtime --duration 120 --out "$work/run" >"$work/run.log" 2>&1 &
pids+=($!)

"$attsim" spy >"$work/spy.log" 2>&1 &
spy_pid=$!; pids+=("$spy_pid")

"$java" -Xmx128m -Djava.net.preferIPv4Stack=true -cp "$check_cp" ChannelDecodeCheck "" \
    "$kDecodeTimeoutS" ATT_TRUTH GYRO STAR_TRACKER ACTUATOR_CMD ATT_ESTIMATE ATT_REFERENCE \
    HEARTBEAT LOG_PROGRESS >"$work/check.log" 2>&1
check_rc=$?
cat "$work/check.log"
[[ $check_rc -eq 0 ]] || fail "ChannelDecodeCheck failed"

sleep "$kSpyUpS"
kill -0 "$spy_pid" 2>/dev/null || fail "lcm-spy exited early"
n=$(grep -oE 'Found [0-9]+ LCM types' "$work/spy.log" | grep -oE '[0-9]+' | head -1)
[[ -n "$n" ]] || fail "lcm-spy did not print 'Found N LCM types'"
echo "lcm-spy: Found $n LCM types"
((n >= kMinTypes)) || fail "lcm-spy found $n types, expected >= $kMinTypes"
grep -q "Exception" "$work/spy.log" && fail "lcm-spy printed an exception"

if [[ -n "$screenshot" ]]; then
  # lcm-spy opens an 800x600 window at the origin (no window manager under Xvfb): crop to it.
  xwd -root -display "$display" -silent >"$work/screen.xwd" && convert "xwd:$work/screen.xwd" -crop 800x600+0+0 +repage "$screenshot" \
    || fail "screenshot failed"
  echo "screenshot: $screenshot"
fi
echo "spy_processes_test: ok"
