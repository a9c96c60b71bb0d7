#!/usr/bin/env python3
"""CPU time per process of one lockstep `attsim run --isolated` (issue 9 profile figures).

usage: bench/lockstep_cpu_per_process.py ATTSIM [DURATION_S]

Samples /proc every 20 ms for the launcher and all its descendants (utime + stime per pid), and
prints one JSON line: CPU microseconds per control frame (50 ms of sim) per process name. The
launcher's figure is taken at the last sample while attsim-dynamics still ran, so its work after
the simulation (reading the log for summary.json) is left out. Runs with --no-report.
"""
import json, os, subprocess, sys, tempfile, time

attsim = sys.argv[1]
duration = float(sys.argv[2]) if len(sys.argv) > 2 else 600.0
tick = os.sysconf("SC_CLK_TCK")
out_dir = tempfile.mkdtemp(prefix="attsim_cpu_")
proc = subprocess.Popen([attsim, "run", "--isolated", "--duration", str(duration), "--out",
                         out_dir + "/run", "--progress", "none", "--no-report"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

def snapshot():
    stats = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            text = open("/proc/%s/stat" % pid).read()
        except OSError:
            continue
        rpar = text.rindex(")")
        comm = text[text.index("(") + 1:rpar]
        fields = text[rpar + 2:].split()
        stats[int(pid)] = (comm, int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    return stats

cpu = {}  # pid -> (comm, cpu_s)
launcher_cpu = 0.0
while proc.poll() is None:
    snap = snapshot()
    tree = {proc.pid}
    changed = True
    while changed:
        changed = False
        for pid, (comm, ppid, _) in snap.items():
            if ppid in tree and pid not in tree:
                tree.add(pid)
                changed = True
    dynamics_alive = False
    for pid in tree:
        if pid in snap:
            comm, _, c = snap[pid]
            cpu[pid] = (comm, c)
            dynamics_alive |= comm.startswith("attsim-dynamics")
    if dynamics_alive and proc.pid in snap:
        launcher_cpu = snap[proc.pid][2]
    time.sleep(0.02)
frames = duration / 0.05
per = {}
for pid, (comm, c) in cpu.items():
    if pid == proc.pid:
        continue
    per[comm] = per.get(comm, 0.0) + c
per["attsim (launcher)"] = launcher_cpu
summary = json.load(open(out_dir + "/run/summary.json"))
print(json.dumps({"rc": proc.returncode, "rtf": summary.get("real_time_factor"),
                  "load1": float(open("/proc/loadavg").read().split()[0]),
                  "cpu_us_per_frame": {k: round(1e6 * v / frames, 1) for k, v in sorted(per.items())},
                  "total_us_per_frame": round(1e6 * sum(per.values()) / frames, 1)}))
subprocess.call(["rm", "-rf", out_dir])
