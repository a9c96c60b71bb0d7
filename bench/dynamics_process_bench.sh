#!/usr/bin/env bash
# Benchmark: attsim-dynamics as a process in --clock lockstep with the trivial command responder
# (tests/dynamics/command_responder_main.cpp) answering every control instant, inside a private
# network namespace (scripts/netns-run). Prints simulation seconds per wall second.
#   bench/dynamics_process_bench.sh [BUILD_DIR] [SIM_SECONDS]
# Cases: default spacecraft (4 wheels, gravity gradient) at the default rates (step 1 ms, truth
# 100 Hz, control 20 Hz); the same with the controller disabled (dynamics alone, publishing truth
# as fast as it can: the ceiling); and control at 100 Hz (one command hop per truth message).
set -euo pipefail
root_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${1:-"$root_dir/build"}
sim_s=${2:-60}
dynamics="$build_dir/dynamics/attsim-dynamics"
responder="$build_dir/tests/dynamics/attsim-test-command-responder"
[[ -x "$dynamics" && -x "$responder" ]] || {
  echo "build attsim-dynamics and attsim-test-command-responder in $build_dir first" >&2
  exit 2
}

if [[ "${ATTSIM_NETNS:-}" != 1 ]]; then
  exec "$root_dir/scripts/netns-run" -- "$0" "$build_dir" "$sim_s"
fi

url='udpm://239.255.76.67:7667?ttl=0'
run_case() {  # name, responder yes|no, --set args...
  local name=$1 with_responder=$2
  shift 2
  local pid=""
  if [[ "$with_responder" == yes ]]; then
    "$responder" --lcm-url "$url" --wheel-torque 0.001 --log-level warn "$@" >/dev/null &
    pid=$!
  fi
  local start end
  start=$(date +%s.%N)
  "$dynamics" --lcm-url "$url" --duration "$sim_s" --log-level warn "$@"
  end=$(date +%s.%N)
  if [[ -n "$pid" ]]; then kill -TERM "$pid"; wait "$pid" || true; fi
  # The dynamics lingers 0.5 s after the end in lockstep to answer late resend requests.
  awk -v s="$start" -v e="$end" -v sim="$sim_s" -v name="$name" \
    'BEGIN { wall = e - s - 0.5; printf "%-48s %8.1f sim s / wall s  (%.0f sim s in %.2f s wall)\n", name, sim / wall, sim, wall }'
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
run_case "lockstep + responder, control 20 Hz" yes
run_case "lockstep + responder, control 100 Hz" yes --set controller.rate_hz=100
run_case "lockstep, controller disabled (no waits)" no --set processes.controller.enabled=false
