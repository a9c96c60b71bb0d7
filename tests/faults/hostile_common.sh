# Shell functions shared by hostile_input_test.sh and hostile_lockstep_test.sh (sourced; both run
# inside scripts/netns-run with set -euo pipefail). The caller defines fail MESSAGE.

# hostile_dump RUN_DIR LAUNCHER_OUT: the tail of every process log and of the launcher's output,
# on stderr (what a failing case shows).
hostile_dump() {
  local f
  for f in "$1"/*.log; do
    [[ -f "$f" ]] || continue
    echo "---- $f" >&2
    tail -8 "$f" >&2
  done
  tail -20 "$2" >&2 || true
}

# hostile_flood FLOODER SECONDS SEED: attsim-test-hostile-flooder sends 600 hostile datagrams per
# second for SECONDS on every channel, then checks that every process counted them; its exit
# status is left in flood_status.
hostile_flood() {
  flood_status=0
  "$1" --flood "$2" --rate 600 --seed "$3" || flood_status=$?
}

# hostile_check_run RUN_DIR FLOOD_STATUS RUN_STATUS: every process counted what it was sent,
# attsim run exited 0 with status complete, no process was restarted, no log shows crash signs.
hostile_check_run() {
  local run=$1 flood=$2 status=$3 restarts f
  [[ $flood -eq 0 ]] || fail "a process did not count the hostile datagrams it was sent"
  [[ $status -eq 0 ]] || fail "attsim run exit $status"
  jq -e '.status == "complete"' "$run/summary.json" >/dev/null || fail "summary status not complete"
  restarts=$(jq '[.. | objects | select(has("restarts")) | .restarts | numbers] | add // 0' \
    "$run/summary.json")
  [[ "$restarts" == "0" ]] || fail "$restarts restarts"
  for f in "$run"/*.log; do
    if grep -qiE "segmentation|core dumped|terminate called|AddressSanitizer|std::bad_alloc" "$f"; then
      fail "crash signs in $f"
    fi
  done
}
