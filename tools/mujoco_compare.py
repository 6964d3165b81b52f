#!/usr/bin/env python3
"""Scenarios on tdectl's own plant and on MuJoCo, side by side (docs/python-mujoco.md).

    PYTHONPATH=python target/pyvenv/bin/python tools/mujoco_compare.py [--out target/mujoco-compare.json]

Prints a Markdown table (tracking RMS, torque RMS, limit excess, status per run and plant) and
writes every number as JSON. ~3 min on 2 cores.
"""
import argparse
import json
import math
import os
import tempfile
import time

import numpy as np

import tdectl
import tdectl.mujoco as tm

RUNS = [
    # (label, scenario, MuJoCo variants)
    ("Table 2.1 AISMC (planar3)", "scenarios/ch2/table2.1-aismc.toml", ["smooth", "frictionloss"]),
    ("Table 2.1 IBS (planar3)", "scenarios/ch2/table2.1-ibs.toml", ["smooth", "frictionloss"]),
    ("Ch. 3 S1 IMPC (planar3)", "scenarios/ch3/s1-impc.toml", ["smooth", "frictionloss"]),
    ("Ch. 3 S1 TDC (planar3)", "scenarios/ch3/s1-tdc.toml", ["smooth", "frictionloss"]),
    ("RT4 HIMPC (iiwa14, singular start)", "scenarios/ch4/rt4-himpc.toml", ["smooth", "frictionloss"]),
    ("HIMPC hierarchy (iiwa14)", "scenarios/mujoco/iiwa14-himpc-tasks.toml", ["smooth", "frictionloss"]),
    ("AISMC joint (Panda)", "scenarios/panda/aismc-joint.toml", ["smooth", "frictionloss"]),
    ("HIMPC tasks (Panda)", "scenarios/panda/himpc-tasks.toml", ["smooth", "frictionloss"]),
    ("AISMC joint (FR3)", "fr3:aismc-joint", ["fr3_mjcf"]),
    ("AISMC joint (FR3), M̄ + MJCF armature", "fr3:aismc-joint-mjcf", ["fr3_mjcf"]),
    ("HIMPC tasks (FR3)", "fr3:himpc-tasks", ["fr3_mjcf"]),
]


def fmt(x):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


def group(coords, rms, units):
    """RMS per coordinate, tasks grouped: 'name: a, b, c unit'."""
    out, cur, vals = [], None, []
    for c, r, u in zip(coords, rms, units):
        head = c.split(".")[0] if "." in c else "q"
        if head != cur and vals:
            out.append((cur, vals))
            vals = []
        cur = head
        vals.append((r, u))
    if vals:
        out.append((cur, vals))
    parts = []
    for head, vs in out:
        u = vs[0][1]
        scale, unit = (180 / math.pi, "deg") if u == "rad" else ((1e3, "mm") if u == "m" else (1.0, u))
        parts.append(f"{head}: " + ", ".join(fmt(r * scale) for r, _ in vs) + f" {unit}")
    return "; ".join(parts)


def excess(v):
    return "/".join(fmt(v[k]["max_excess"]) for k in ("position", "velocity", "torque"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="target/mujoco-compare.json")
    ap.add_argument("--only", default=None, help="substring of a label")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="tdectl-fr3-")
    results = []
    print("| run | plant | status | tracking RMS | torque RMS per joint, N·m | max excess pos (rad) / vel (rad/s) / torque (N·m) | wall s |")
    print("|---|---|---|---|---|---|---|")
    for label, path, variants in RUNS:
        if args.only and args.only not in label:
            continue
        if path.startswith("fr3:"):
            path = tm.fr3_scenario(path[4:], tmp, duration=10.0)
        t0 = time.time()
        s, log = tdectl.run(path)
        wall = time.time() - t0
        n = sum(1 for c in log if c.endswith("_cmd"))
        row = {
            "label": label, "scenario": path, "plant": "tdectl", "status": s["status"],
            "status_detail": s.get("status_detail"), "coordinates": s["coordinates"], "units": s["units"],
            "rms": s["rms"], "rms_true": s["rms_true"], "torque_rms": tm.tdectl_torque_rms(log, n),
            "violations": s["violations"], "warnings": [w["code"] for w in s.get("warnings", [])], "wall_s": wall,
        }
        results.append(row)
        print(f"| {label} | tdectl | {s['status']}{' ' + s['status_detail'] if s.get('status_detail') else ''} | "
              f"{group(s['coordinates'], s['rms'], s['units'])} | {', '.join(fmt(x) for x in row['torque_rms'])} | "
              f"{excess(s['violations'])} | {wall:.1f} |", flush=True)
        for v in variants:
            t0 = time.time()
            if v == "fr3_mjcf":
                r = tm.closed_loop(path, plant=tm.fr3_plant(), record=False)
            else:
                r = tm.closed_loop(path, friction=v, record=False)
            wall = time.time() - t0
            row = {
                "label": label, "scenario": path, "plant": f"mujoco:{v}", "status": r["status"],
                "status_detail": r["status_detail"], "coordinates": r["coordinates"], "units": s["units"],
                "rms": [float(x) for x in r["rms"]], "rms_true": [float(x) for x in r["rms_true"]],
                "torque_rms": [float(x) for x in r["torque_rms"]], "violations": r["violations"],
                "simulated_time": r["simulated_time"], "wall_s": wall,
            }
            results.append(row)
            print(f"| | MuJoCo {v} | {r['status']}{' ' + r['status_detail'] if r['status_detail'] else ''} | "
                  f"{group(r['coordinates'], r['rms'], s['units'])} | {', '.join(fmt(x) for x in row['torque_rms'])} | "
                  f"{excess(r['violations'])} | {wall:.1f} |", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
