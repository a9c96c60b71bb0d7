#!/usr/bin/env bash
# bench/lockstep_side_by_side.sh — two sets of binaries measured alternately on the same machine at
# the same time (issue 9): the default lockstep scenario through `attsim run --isolated`, A then B,
# RUNS times each, so both see the same load. Per run: real-time factor (summary.json), steady
# frame wall time and real-time factor from the log (bench/analyze_log.py lockstep: first to last
# ACTUATOR_CMD), RESEND requests (all, and those sent before the first truth instant), CPU time of
# the launcher and every process (user + system, getrusage of the waited children), load average.
# Then the LCM floor (bench/lcm_floor_bench ping-pong, in a private namespace) and medians.
#
# usage: bench/lockstep_side_by_side.sh A_DIR B_DIR [RUNS] [DURATION_S] [OUT_JSONL]
#   A_DIR, B_DIR  folders holding attsim and the process binaries next to it (a build tree's
#                 tools/ works too: attsim looks next to itself and in ../dynamics etc.)
#   RUNS          runs of each (default 5); DURATION_S simulated seconds (default: the scenario's)
#   OUT_JSONL     one JSON line per run (default /tmp/attsim_side_by_side.jsonl)
# A_DIR may name a copy of the binaries before a change, e.g. /work/perf-old/bin.
# Floor: needs bench/lcm_floor_bench of B's build tree (B_DIR/../bench) or $FLOOR_BENCH.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
a_dir=$1
b_dir=$2
runs=${3:-5}
duration=${4:-}
out=${5:-/tmp/attsim_side_by_side.jsonl}
work=$(mktemp -d /tmp/attsim_sbs.XXXXXX)
trap 'rm -rf "$work"' EXIT
: >"$out"

one_run() {  # one_run LABEL DIR I
  local label=$1 dir=$2 i=$3
  local run_dir="$work/${label}_$i"
  local args=(run --isolated --out "$run_dir" --progress none --no-report)
  [[ -n "$duration" ]] && args+=(--duration "$duration")
  local load
  load=$(cut -d' ' -f1 /proc/loadavg)
  python3 - "$work/cpu.json" "$dir/attsim" "${args[@]}" <<'PY'
import json, resource, subprocess, sys
rc = subprocess.call(sys.argv[2:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
u = resource.getrusage(resource.RUSAGE_CHILDREN)
json.dump({"rc": rc, "cpu_s": u.ru_utime + u.ru_stime}, open(sys.argv[1], "w"))
PY
  "$dir/attsim" export "$run_dir/log.lcm" --csv "$run_dir/csv" \
    --channels 'ACTUATOR_CMD|ATT_TRUTH|RESEND' >/dev/null
  python3 "$root/bench/analyze_log.py" lockstep "$run_dir/csv" >"$work/frames.json"
  python3 - "$label" "$i" "$load" "$run_dir" "$work/cpu.json" "$work/frames.json" >>"$out" <<'PY'
import csv, json, os, sys
label, i, load, run_dir, cpu_path, frames_path = sys.argv[1:7]
s = json.load(open(os.path.join(run_dir, "summary.json")))
cpu = json.load(open(cpu_path))
frames = json.load(open(frames_path))
def rows(ch):
    p = os.path.join(run_dir, "csv", ch + ".csv")
    return list(csv.DictReader(open(p))) if os.path.exists(p) else []
truth = rows("ATT_TRUTH")
t0 = min(int(r["header.utime"]) for r in truth) if truth else 0
resend = rows("RESEND")
n = frames.get("control_frames") or 0
print(json.dumps({
    "set": label, "run": int(i), "load1": float(load), "status": s.get("status"), "rc": cpu["rc"],
    "sim_s": s.get("sim_time_reached_s"), "rtf": s.get("real_time_factor"),
    "steady_rtf": frames.get("steady_rtf"), "frame_wall_us_mean": frames.get("frame_wall_us_mean"),
    "frame_wall_us_p50": frames.get("frame_wall_us_p50"), "control_frames": n,
    "resend": len(resend), "resend_before_first_truth": sum(int(r["header.utime"]) < t0 for r in resend),
    "cpu_s": cpu["cpu_s"], "cpu_us_per_frame": 1e6 * cpu["cpu_s"] / n if n else None}))
PY
  rm -rf "$run_dir"
  tail -n 1 "$out" >&2
}

for i in $(seq 1 "$runs"); do
  one_run A "$a_dir" "$i"
  one_run B "$b_dir" "$i"
done

floor_bench=${FLOOR_BENCH:-$b_dir/../bench/lcm_floor_bench}
floor_json=null
if [[ -x "$floor_bench" ]]; then
  floor_json=$("$root/scripts/netns-run" -- bash -c \
    "'$floor_bench' echo --url 'udpm://239.255.76.67:7667?ttl=0' & e=\$!; sleep 0.2;
     '$floor_bench' ping --url 'udpm://239.255.76.67:7667?ttl=0' --count 5000; kill \$e" |
    tail -n 1)
fi

python3 - "$out" "$floor_json" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
floor = json.loads(sys.argv[2])
hops = 3  # ATT_TRUTH dynamics->gyro, GYRO gyro->controller, ACTUATOR_CMD controller->dynamics
floor_frame = hops * floor["one_way_us_p50"] if floor else None
print("load average (1 min) over the runs: %.1f-%.1f" % (min(r["load1"] for r in rows), max(r["load1"] for r in rows)))
if floor:
    print("LCM floor one-way p50 %.1f us (x %d hops = %.1f us)" % (floor["one_way_us_p50"], hops, floor_frame))
for key in ("rtf", "steady_rtf", "frame_wall_us_mean", "frame_wall_us_p50", "resend",
            "resend_before_first_truth", "cpu_us_per_frame"):
    line = "%-26s" % key
    for label in ("A", "B"):
        v = [r[key] for r in rows if r["set"] == label and r[key] is not None]
        line += "  %s median %9.1f (%s)" % (label, statistics.median(v) if v else float("nan"),
                                           " ".join("%.1f" % x for x in v))
    print(line)
if floor_frame:
    for label in ("A", "B"):
        v = [r["frame_wall_us_mean"] for r in rows if r["set"] == label and r["frame_wall_us_mean"]]
        if v: print("frame / (floor x hops) %s: median %.1fx" % (label, statistics.median(v) / floor_frame))
bad = [r for r in rows if r["status"] != "complete" or r["rc"] != 0]
print("runs not complete:", len(bad))
PY
