"""RT4 (iiwa14, 3 levels, from the singular start) over perturbed nominal models: the study of
docs/beyond.md. Runs `tdectl run scenarios/ch4/rt4-himpc.toml` once per seed (the seed draws
the perturbed model: mass ±20 %, centre of mass ±2 cm, principal moments ±20 %) with a 0.5 kg
payload at the TCP the model does not know, for each configuration given, two at a time, and
prints per configuration: the statuses, the median and worst TCP RMS per axis, the median
orientation RMS, the worst velocity excess and its time, the runs without any health warning.

    python3 tools/beyond_rt4_seeds.py [--seeds 20] [--tdectl target/release/tdectl] [--json OUT]
"""
import argparse
import concurrent.futures as cf
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAYLOAD = 'plant.payload=[{frame="tcp",mass=0.5}]'
QUANT = "sensors.quantization=2.181661564992912e-5"
MODEL = ['controller.tde_inertia="model"', 'controller.model="perturbed"']
EXT = MODEL + ["controller.model_scale=0.6", "controller.joint_damping=0.1", "controller.tde_margin=2"]
NO_VEL = ["limits.velocity=1000.0", "limits.allow_beyond_urdf=true"]
CONFIGS = {
    "literal M̄ (the dissertation's)": [PAYLOAD],
    "M̂(q) perturbed": [PAYLOAD] + MODEL,
    "M̂(q) perturbed + joint damping 0.1 + margin 2": [PAYLOAD] + MODEL + ["controller.joint_damping=0.1", "controller.tde_margin=2"],
    "0.6·M̂(q) perturbed + joint damping 0.1 + margin 2": [PAYLOAD] + EXT,
    "0.6·M̂(q) perturbed + joint damping 1 + margin 2": [PAYLOAD] + EXT + ["controller.joint_damping=1.0"],
    "the same (0.1), 1.25e-3° encoders": [PAYLOAD, QUANT] + EXT,
    "the same (0.1), diagonal of M̂(q)": [PAYLOAD] + EXT + ['controller.tde_inertia="model_diagonal"'],
    "the same (0.1), no velocity limits": [PAYLOAD] + EXT + NO_VEL,
    "the same with joint damping 1, no velocity limits": [PAYLOAD] + EXT + ["controller.joint_damping=1.0"] + NO_VEL,
    "the same (0.1), hardware plant preset": [PAYLOAD, 'plant.preset="hardware"'] + EXT,
    "M̂ = M exact (diagnostic) + joint damping 0.1 + margin 2": [PAYLOAD, 'controller.tde_inertia="model"', 'controller.model="exact"', "controller.joint_damping=0.1", "controller.tde_margin=2"],
}


def run(tdectl, sets, seed, extra):
    with tempfile.TemporaryDirectory() as d:
        args = [tdectl, "run", os.path.join(ROOT, "scenarios/ch4/rt4-himpc.toml"), "--out", os.path.join(d, "o"), "--no-plots", "--json", "--set", f"seed={seed}"]
        for s in sets + extra:
            args += ["--set", s]
        p = subprocess.run(args, capture_output=True, text=True)
        if p.returncode not in (0, 1):
            raise RuntimeError(p.stderr)
        return json.loads(p.stdout)


def summarize(runs):
    rms = [dict(zip(s["coordinates"], s["rms"])) for s in runs]
    tcp = [[r[f"tcp_xyz.{a}"] for r in rms] for a in "xyz"]
    rot = [max(r[f"tcp_rot.o{a}"] for a in "xyz") for r in rms]
    vel = [s["violations"]["velocity"] for s in runs]
    statuses = {}
    for s in runs:
        statuses[s["status"].split(" ")[0]] = statuses.get(s["status"].split(" ")[0], 0) + 1
    return {
        "statuses": statuses,
        "tcp_median": [statistics.median(t) for t in tcp],
        "tcp_worst": [max(t) for t in tcp],
        "orientation_median": statistics.median(rot),
        "velocity_excess_worst": max(v["max_excess"] for v in vel),
        "velocity_time_worst": max(v["time_beyond"] for v in vel),
        "no_warning": sum(1 for s in runs if s["status"] == "ok" and not s["warnings"]),
        "step_p50_us": statistics.median(s["step_time_us"]["p50"] for s in runs),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--tdectl", default=os.path.join(ROOT, "target/release/tdectl"))
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", default=None, help="a substring of the configurations to run")
    ap.add_argument("--set", action="append", default=[], help="an override for every run")
    a = ap.parse_args()
    out = {}
    with cf.ThreadPoolExecutor(2) as ex:
        for name, sets in CONFIGS.items():
            if a.only and a.only not in name:
                continue
            seeds = range(1, a.seeds + 1) if "perturbed" in " ".join(sets) else [1]
            runs = list(ex.map(lambda k: run(a.tdectl, sets, k, a.set), seeds))
            r = summarize(runs)
            out[name] = r
            f = lambda v: ", ".join(f"{x:.2e}" for x in v)
            print(f"{name} ({len(runs)} runs): {r['statuses']}; TCP RMS median [{f(r['tcp_median'])}] m, worst [{f(r['tcp_worst'])}] m; "
                  f"orientation median {r['orientation_median']:.2e} rad; velocity excess worst {r['velocity_excess_worst']:.3g} rad/s "
                  f"for {r['velocity_time_worst']:.3f} s; ok without warnings {r['no_warning']}; step p50 {r['step_p50_us']:.0f} µs", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    sys.exit(main())
