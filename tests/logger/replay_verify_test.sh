#!/bin/bash
# `attsim replay LOG --verify COMPONENT` (tools/log_replay.hpp, driven through attsim_log_cli, the
# same command code as `attsim`) against a real lockstep recording of the five processes.
# usage: replay_verify_test.sh CASE LOG_CLI LOGGER DYNAMICS GYRO STAR_TRACKER CONTROLLER
# Must run inside the private network namespace made by scripts/netns-run (DESIGN.md §6).
set -euo pipefail
case_name=$1 cli=$2 logger=$3 dynamics=$4 gyro=$5 star_tracker=$6 controller=$7
if [[ "${ATTSIM_NETNS:-}" != 1 ]]; then
  echo "replay_verify_test.sh: refusing to send LCM traffic outside scripts/netns-run" >&2
  exit 3
fi
work=$(mktemp -d /tmp/attsim_verify_test.XXXXXX)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -9 "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
url="udpm://239.255.76.67:7667?ttl=0"
scenario=$(cd "$(dirname "$0")/../../scenarios" && pwd)/slew_only.yaml

fail() { echo "FAIL [$case_name]: $*" >&2; exit 1; }
# bc does the arithmetic below; without it a condition such as the freeze case's would be
# silently false (a fresh Debian 12 chroot had no bc before scripts/setup named it).
command -v bc > /dev/null || fail "bc is not installed (scripts/setup installs it)"

# 40 s of the slew-only scenario (hold, then a 90 deg slew from t = 10 s) in lockstep, recorded by
# attsim-logger: what `attsim run` starts, started here directly (instance 1 each).
record() {
  local common=(--lcm-url "$url" --scenario "$scenario" --set run.clock=lockstep --log-level warn)
  "$logger" "${common[@]}" -o "$work/log.lcm" 2>"$work/logger.err" & pids+=($!); local logger_pid=$!
  "$gyro" "${common[@]}" 2>"$work/gyro.err" & pids+=($!); local gyro_pid=$!
  "$star_tracker" "${common[@]}" 2>"$work/st.err" & pids+=($!); local st_pid=$!
  "$controller" "${common[@]}" 2>"$work/ctrl.err" & pids+=($!); local ctrl_pid=$!
  sleep 1
  "$dynamics" "${common[@]}" --duration 40 2>"$work/dyn.err" \
    || { tail -n 20 "$work"/*.err >&2; fail "attsim-dynamics failed"; }
  sleep 0.5
  kill -TERM "$gyro_pid" "$st_pid" "$ctrl_pid" "$logger_pid"
  wait "$gyro_pid" "$st_pid" "$ctrl_pid" "$logger_pid" || true
  "$cli" log info "$work/log.lcm"
}
# verify COMPONENT PROGRAM EXPECTED_EXIT [replay options...]: the report is in $work/verify.out
verify() {
  local component=$1 program=$2 expected=$3; shift 3
  local status=0 start end
  start=$(date +%s.%N)
  "$cli" replay "$work/log.lcm" --lcm-url "$url" --verify "$component" --program "$program" "$@" \
    > "$work/verify.out" 2>&1 || status=$?
  end=$(date +%s.%N)
  cat "$work/verify.out"
  echo "verify $component: exit $status in $(echo "$end - $start" | bc -l | cut -c1-5) s"
  [[ $status -eq $expected ]] || fail "--verify $component: exit $status, want $expected"
}

case "$case_name" in
  LockstepRecordingReproducesIdenticallyForEveryComponent)
    record
    for pair in "gyro $gyro" "star-tracker $star_tracker" "controller $controller"; do
      read -r component program <<< "$pair"
      verify "$component" "$program" 0
      grep -q "^identical: " "$work/verify.out" || fail "$component: not reported identical"
      # Every logged output compared (N of N), and there were some.
      read -r compared logged < <(sed -n 's/^identical: \([0-9]*\) of \([0-9]*\) .*/\1 \2/p' "$work/verify.out")
      [[ $compared -gt 0 && $compared -eq $logged ]] || fail "$component: compared $compared of $logged"
      echo "ok: $component identical over $compared outputs"
    done
    ;;
  ChangedControllerGainReportsTheFirstDivergence)
    record
    verify controller "$controller" 1 --set controller.gains.natural_frequency=0.2
    grep -q "^DIVERGED: first divergent message: \(ACTUATOR_CMD\|ATT_ESTIMATE\) seq [0-9]* at sim t = [0-9.]* s: field [a-z_]" \
      "$work/verify.out" || fail "no divergence naming ACTUATOR_CMD or ATT_ESTIMATE and a field"
    grep -q "difference " "$work/verify.out" || fail "no size of the difference"
    echo "ok: divergence reported"
    ;;
  *)
    fail "unknown case"
    ;;
esac
echo "PASS [$case_name]"
