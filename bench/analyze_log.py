#!/usr/bin/env python3
"""Timing figures from the CSVs of `attsim export` (bench/run). Prints one JSON object.

  analyze_log.py lockstep CSV_DIR              wall time per control frame, message counts
  analyze_log.py realtime CSV_DIR[,CSV_DIR...] RATES_JSON
                                               period jitter per channel, sensor -> command latency
                                               (several runs: the figures over all of them; periods
                                               and latencies are taken within each run)

Times are header.utime (the publisher's clock at publish; one machine, one clock). A message
resent for a resend request is logged again with the same (publisher_id, seq): only the first
copy counts.
"""
import csv
import json
import os
import sys


def read(csv_dir, channel):
    path = os.path.join(csv_dir, channel + ".csv")
    if not os.path.exists(path):
        return []
    seen = set()
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            key = (r["header.publisher_id"], r["header.seq"])
            if key in seen:
                continue
            seen.add(key)
            rows.append((int(r["header.utime"]), int(r["header.sim_utime"])))
    rows.sort(key=lambda x: x[1])
    return rows


def pct(values, p):
    if not values:
        return None
    v = sorted(values)
    return v[min(len(v) - 1, int(round(p * (len(v) - 1))))]


def lockstep(csv_dir):
    cmd = read(csv_dir, "ACTUATOR_CMD")
    out = {"control_frames": max(0, len(cmd) - 1)}
    if len(cmd) >= 2:
        # Steady state: first to last command (start-up and shutdown excluded).
        wall_us = cmd[-1][0] - cmd[0][0]
        sim_us = cmd[-1][1] - cmd[0][1]
        frames = len(cmd) - 1
        out["frame_wall_us_mean"] = wall_us / frames
        out["frame_sim_us"] = sim_us / frames
        out["steady_rtf"] = sim_us / wall_us if wall_us > 0 else None
        d = [b[0] - a[0] for a, b in zip(cmd, cmd[1:])]
        out["frame_wall_us_p50"] = pct(d, 0.5)
        out["frame_wall_us_p99"] = pct(d, 0.99)
    return out


def run_end(csv_dir):
    """Simulation time of the dynamics' last ATT_TRUTH: the end of the run."""
    truth = read(csv_dir, "ATT_TRUTH")
    return truth[-1][1] if truth else float("inf")


def realtime(csv_dirs, rates):
    out = {"runs": len(csv_dirs), "period_jitter_us": {}, "sensor_to_command_latency_us": {}}
    for channel, hz in rates.items():
        period_us = 1e6 / hz
        jitter, mean_periods = [], []
        for csv_dir in csv_dirs:
            rows = read(csv_dir, channel)
            if len(rows) < 3:
                continue
            # Skip the first second: start-up (processes joining) is not the steady period; and
            # what comes after the dynamics' last truth: shut-down (the sensors then publish the
            # stale samples due, late by design: a 24 ms "jitter" of GYRO in every run).
            t0 = rows[0][1]
            end = run_end(csv_dir)
            rows = [r for r in rows if r[1] - t0 >= 1_000_000 and r[1] <= end]
            if len(rows) < 2:
                continue
            jitter += [abs((b[0] - a[0]) - period_us) for a, b in zip(rows, rows[1:])]
            mean_periods.append((rows[-1][0] - rows[0][0]) / (len(rows) - 1))
        if not jitter:
            continue
        out["period_jitter_us"][channel] = {
            "configured_hz": hz, "samples": len(jitter), "p50": pct(jitter, 0.5),
            "p99": pct(jitter, 0.99), "max": max(jitter),
            "mean_period_us": sum(mean_periods) / len(mean_periods),
        }
    for sensor in ("GYRO", "STAR_TRACKER"):
        lat = []
        for csv_dir in csv_dirs:
            cmds = read(csv_dir, "ACTUATOR_CMD")
            end = run_end(csv_dir)
            samples = sorted(u for u, t in read(csv_dir, sensor) if t <= end)
            if not samples or not cmds:
                continue
            j = 0
            for cu, ct in sorted(cmds):
                if ct > end:
                    continue
                # The newest sensor sample published before this command.
                while j + 1 < len(samples) and samples[j + 1] <= cu:
                    j += 1
                if samples[j] <= cu:
                    lat.append(cu - samples[j])
        if lat:
            out["sensor_to_command_latency_us"][sensor] = {
                "samples": len(lat), "p50": pct(lat, 0.5), "p99": pct(lat, 0.99),
                "max": max(lat)}
    return out


def main():
    mode, csv_dir = sys.argv[1], sys.argv[2]
    if mode == "lockstep":
        print(json.dumps(lockstep(csv_dir)))
    else:
        print(json.dumps(realtime(csv_dir.split(","), json.loads(sys.argv[3]))))


if __name__ == "__main__":
    main()
