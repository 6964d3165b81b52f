"""What a controller step costs from Python, against the same step timed inside Rust.

For each scenario: `tdectl bench` times the controller inside the Rust closed loop (p50 of the
per-step wall time); here the same controller steps from Python on the logged measurements of
a tdectl run of the scenario (`step_scenario` with `out=`, the cheapest call; and `step` with the
reference passed as arrays), timed per call with perf_counter_ns. The overhead is the difference
of the medians. Usage (from the repository root, the package installed, e.g. by
python/run_tests.sh into target/pyvenv):

    target/pyvenv/bin/python python/bench/step_overhead.py [--tdectl target/release/tdectl]
"""

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np

import tdectl

ROOT = Path(__file__).resolve().parents[2]
CASES = ["scenarios/ch2/table2.1-aismc.toml", "scenarios/ch2/table2.1-ibs.toml", "scenarios/ch3/s1-impc.toml"]


def rust_p50(binary, path):
    out = subprocess.run([binary, "bench", "--json", "--repeat", "3", str(path)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["step_time_us"]["p50"]


def python_p50(path, explicit):
    summary, log = tdectl.run(str(path))
    c = tdectl.Controller.from_scenario(str(path))
    n = c.nv
    cols = lambda p: np.ascontiguousarray(np.stack([log[p.format(i)] for i in range(n)], axis=1))
    q, v, a, tau = cols("q{}_meas"), cols("v{}_meas"), cols("a{}_meas"), cols("tau{}")
    refs = [c.reference(float(t)) for t in log["t"]] if explicit else None
    out = np.zeros(n)
    times = np.empty(len(log["t"]))
    prev = np.zeros(n)
    for k, t in enumerate(log["t"]):
        t = float(t)
        if explicit:
            r = refs[k]
            t0 = time.perf_counter_ns()
            c.step(t, q[k], v[k], a[k], prev, joint=(r["q"], r["v"], r["a"]), out=out)
            t1 = time.perf_counter_ns()
        else:
            t0 = time.perf_counter_ns()
            c.step_scenario(t, q[k], v[k], a[k], prev, out=out)
            t1 = time.perf_counter_ns()
        times[k] = (t1 - t0) / 1e3
        prev = tau[k]
    return float(np.median(times)), float(np.percentile(times, 99))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tdectl", default=str(ROOT / "target/release/tdectl"))
    args = ap.parse_args()
    print("| scenario | Rust step p50 (µs) | Python step_scenario p50 / p99 (µs) | overhead (µs) | Python step with arrays p50 (µs) | overhead (µs) |")
    print("|---|---|---|---|---|---|")
    for case in CASES:
        path = ROOT / case
        r = rust_p50(args.tdectl, path)
        s50, s99 = python_p50(path, False)
        e50, _ = python_p50(path, True)
        print(f"| {case} | {r:.2f} | {s50:.2f} / {s99:.2f} | {s50 - r:.2f} | {e50:.2f} | {e50 - r:.2f} |")


if __name__ == "__main__":
    main()
