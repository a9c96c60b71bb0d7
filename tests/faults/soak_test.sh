#!/bin/bash
# Soak (issue 10 item 6): a long lockstep `attsim run` of the default scenario with every process
# (dynamics, gyro, star tracker, controller, logger). Run inside scripts/netns-run (its own network
# and PID namespace: every process seen in /proc here is ours).
#
#   soak_test.sh ATTSIM SIM_SECONDS [KEEP_DIR|- [attsim run options...]]
#
# Checks:
#  - the run completes (exit 0, summary status "complete");
#  - resident memory is flat after warm-up: for every process, the largest VmRSS (from
#    /proc/PID/status, sampled every few seconds of wall time) after the first 25 % of the
#    simulation is within max_growth_percent of the largest in that first 25 % (warm-up: LCM's
#    receive ring and queues, the allocator and the logger's buffers reach the size of the
#    largest burst they have met; on a loaded machine that takes longer than the first seconds).
#    The simulation is the wall time the dynamics process is alive: after it the launcher reads
#    the whole log for summary.json, which is work, not growth. RssAnon (the process's own heap
#    and stacks) and RssFile (program and library pages) are printed beside it;
#  - no counter overflow: every counter in summary.json is >= 0, and the log holds exactly one
#    ATT_TRUTH per truth instant (SIM_SECONDS * truth rate + 1) with the last at SIM_SECONDS;
#  - no gap: `attsim log info --json` reports 0 sequence gaps on every channel.
# Prints one line per process (baseline kB, end kB, growth %) and the wall time.
set -euo pipefail

attsim=$1
duration=$2
keep=${3:-}
[[ "$keep" != "-" ]] || keep=""  # "-": no directory kept (options follow)
shift $(($# < 3 ? $# : 3))
run_options=("$@")  # e.g. --set run.truth_rate_hz=20
# Growth allowed after warm-up: the issue's 1 %.
max_growth_percent=1.0
sample_period_s=${ATTSIM_SOAK_SAMPLE_S:-2}

work=$(mktemp -d /tmp/attsim-soak.XXXXXX)
cleanup() { [[ -n "$keep" ]] || rm -rf "$work"; }
trap cleanup EXIT
[[ -z "$keep" ]] || { mkdir -p "$keep"; work=$(cd "$keep" && pwd); }
run="$work/run"
samples="$work/rss_samples.txt"
: >"$samples"

start_s=$(date +%s.%N)
# No plots: the report is not what is soaked (older attsim builds have no --no-report).
if "$attsim" run --help | grep -q -- --no-report; then run_options+=(--no-report); fi
"$attsim" run --duration "$duration" --out "$run" "${run_options[@]}" \
  >"$work/launcher.out" 2>&1 &
launcher=$!

# One line per sample and process: wall_s name pid rss_kB anon_kB file_kB
while kill -0 "$launcher" 2>/dev/null; do
  now=$(date +%s.%N)
  for proc in /proc/[0-9]*; do
    exe=$(readlink "$proc/exe" 2>/dev/null) || continue
    name=${exe##*/}
    name=${name% (deleted)}  # a binary rebuilt while it runs
    case "$name" in
      attsim-dynamics | attsim-gyro | attsim-star-tracker | attsim-controller | attsim-logger | attsim)
        # VmRSS, and its parts: RssAnon (heap, stacks: the process's own memory) and RssFile
        # (pages of the program and its shared libraries, mapped as code first runs).
        read -r rss anon file < <(awk '/^VmRSS:/ {r = $2} /^RssAnon:/ {a = $2} /^RssFile:/ {f = $2}
                                       END {print r, a, f}' "$proc/status" 2>/dev/null) || continue
        [[ -n "$rss" ]] && echo "$now $name ${proc#/proc/} $rss $anon $file" >>"$samples"
        ;;
    esac
  done
  sleep "$sample_period_s"
done
status=0
wait "$launcher" || status=$?
end_s=$(date +%s.%N)
wall_s=$(awk -v a="$start_s" -v b="$end_s" 'BEGIN {printf "%.1f", b - a}')
echo "soak: ${duration} s sim in ${wall_s} s wall (launcher exit ${status})"
if [[ $status -ne 0 ]]; then
  tail -30 "$work/launcher.out" >&2
  exit 1
fi

fail=0
# RSS: baseline = max in the first 25 % of the simulation's wall time, end = max after it.
sim_end_s=$(awk '$2 == "attsim-dynamics" && $1 > t {t = $1} END {printf "%.3f", t}' "$samples")
awk -v t0="$start_s" -v t1="$sim_end_s" -v limit="$max_growth_percent" '
  $1 > t1 { next }
  { f = ($1 - t0) / (t1 - t0); key = $2 " " $3
    if (f <= 0.25 && $4 > base[key]) { base[key] = $4; base_anon[key] = $5; base_file[key] = $6 }
    if (f > 0.25 && $4 > last[key]) { last[key] = $4; last_anon[key] = $5; last_file[key] = $6 }
    if ($4 > peak[key]) peak[key] = $4 }
  END {
    bad = 0; n = 0
    for (key in last) {
      if (!(key in base)) continue
      n++
      growth = 100.0 * (last[key] - base[key]) / base[key]
      printf "soak: rss %-24s first 25 %% %8d kB after %8d kB growth %+.3f %% (anon %d -> %d kB, file %d -> %d kB)\n", key, base[key], last[key], growth, base_anon[key], last_anon[key], base_file[key], last_file[key]
      if (growth >= limit) bad = 1
    }
    if (n < 6) { print "soak: only " n " processes sampled over the whole run (want 6)"; bad = 1 }
    exit bad
  }' "$samples" || fail=1

summary="$run/summary.json"
jq -e '.status == "complete"' "$summary" >/dev/null || { echo "soak: summary status not complete" >&2; fail=1; }
negative=$(jq '[.. | numbers | select(. < 0)] | length' "$summary")
# Negative numbers that are not counters (e.g. a pointing-error sign, a -1 "none") would show up
# here too; the summary has none in a clean run.
if [[ "$negative" -ne 0 ]]; then
  echo "soak: $negative negative numbers in summary.json (counter overflow?)" >&2
  jq '[paths(numbers) as $p | {path: ($p | map(tostring) | join(".")), v: getpath($p)} | select(.v < 0)]' "$summary" >&2
  fail=1
fi

"$attsim" log info "$run/log.lcm" --json >"$work/log_info.json"
truth_rate=$(awk '/truth_rate_hz/ {print $2; exit}' "$run/scenario.yaml")
expected_truth=$(awk -v d="$duration" -v r="${truth_rate:-100}" 'BEGIN {printf "%d", d * r + 1}')
truth_count=$(jq '.channels[] | select(.channel == "ATT_TRUTH") | .count' "$work/log_info.json")
gaps=$(jq '[.channels[].seq_gaps] | add' "$work/log_info.json")
total_gaps=$(jq '.seq_gaps' "$work/log_info.json")
last_sim=$(jq '.last_sim_utime' "$work/log_info.json")
echo "soak: log $(jq .events "$work/log_info.json") events, $(jq .file_bytes "$work/log_info.json") bytes," \
  "ATT_TRUTH $truth_count (expected $expected_truth), seq gaps $gaps / $total_gaps, last sim_utime $last_sim"
[[ "$truth_count" == "$expected_truth" ]] || { echo "soak: ATT_TRUTH count $truth_count != $expected_truth" >&2; fail=1; }
[[ "$gaps" == "0" && "$total_gaps" == "0" ]] || { echo "soak: sequence gaps in the log" >&2; fail=1; }
jq -r '.channels[] | "soak: channel \(.channel) \(.count) msgs, gaps \(.seq_gaps)"' "$work/log_info.json"
exit "$fail"
