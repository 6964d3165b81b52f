"""The seed studies of docs/beyond.md: a task hierarchy with HIMPC over perturbed nominal models.
Each study runs one scenario once per seed (the seed draws the perturbed model: mass ±20 %,
centre of mass ±2 cm, principal moments ±20 %) with a 0.5 kg payload at the TCP the model does
not know, for each configuration given, two at a time, and prints per configuration: the
statuses, the median and worst level-1 position RMS per axis, the median orientation (or
pointing) RMS, the worst velocity excess and its time, the runs without any health warning.

    python3 tools/beyond_seeds.py [--study rt4|panda|ur5] [--seeds 20] [--only TEXT] [--json OUT]

rt4: the iiwa14's RT4 from its singular start (scenarios/ch4/rt4-himpc.toml, ideal encoders).
panda: the Panda from a singular start (scenarios/panda/himpc-tasks.toml from the elbow 0.08 rad
from its stretched limit and axes 5 and 7 within 0.05 rad of aligned; the file's 1.25e-3° encoders).
ur5: the UR5 crossing its wrist singularity (scenarios/ur5/himpc-tasks.toml from wrist 2 at
0.3 rad, which its tasks take through 0 at 3.05 s; the file's 1.25e-3° encoders).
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
# The joint damping below level 1 only (level 1 keeps the dissertation's cost).
FROM2 = ["controller.joint_damping_from=2"]
# The lowest level of three alone, ρ = 10.
FROM3 = ["controller.joint_damping_from=3", "controller.joint_damping=10.0"]
NO_VEL = ["limits.velocity=1000.0", "limits.allow_beyond_urdf=true"]
RT4 = {
    "literal M̄ (the dissertation's)": [PAYLOAD],
    "M̂(q) perturbed": [PAYLOAD] + MODEL,
    "M̂(q) perturbed + joint damping 0.1 + margin 2": [PAYLOAD] + MODEL + ["controller.joint_damping=0.1", "controller.tde_margin=2"],
    "0.6·M̂(q) perturbed + joint damping 0.1 + margin 2": [PAYLOAD] + EXT,
    "the same, joint damping from level 2": [PAYLOAD] + EXT + ["controller.joint_damping_from=2"],
    "the same, joint damping from level 3": [PAYLOAD] + EXT + ["controller.joint_damping_from=3"],
    "the same from level 2, no velocity limits": [PAYLOAD] + EXT + ["controller.joint_damping_from=2"] + NO_VEL,
    "the same from level 2 with joint damping 1, no velocity limits": [PAYLOAD] + EXT + ["controller.joint_damping_from=2", "controller.joint_damping=1.0"] + NO_VEL,
    "the same from level 2, rotor inertia 0.1 kg·m² in the plant and in M̂ (model_armature)": [PAYLOAD, "plant.armature=0.1", "controller.model_armature=0.1"] + EXT + ["controller.joint_damping_from=2"],
    "the same from level 2, rotor inertia 0.1 kg·m² in the plant only": [PAYLOAD, "plant.armature=0.1"] + EXT + ["controller.joint_damping_from=2"],
    "0.6·M̂(q) perturbed + joint damping 10 in level 3 + margin 2": [PAYLOAD] + EXT + FROM3,
    "the same (10 in level 3), 1.25e-3° encoders": [PAYLOAD, QUANT] + EXT + FROM3,
    "the same (10 in level 3), no velocity limits": [PAYLOAD] + EXT + FROM3 + NO_VEL,
    "0.6·M̂(q) perturbed + joint damping 1 + margin 2": [PAYLOAD] + EXT + ["controller.joint_damping=1.0"],
    "the same (0.1), 1.25e-3° encoders": [PAYLOAD, QUANT] + EXT,
    "the same (0.1), diagonal of M̂(q)": [PAYLOAD] + EXT + ['controller.tde_inertia="model_diagonal"'],
    "the same (0.1), no velocity limits": [PAYLOAD] + EXT + NO_VEL,
    "the same with joint damping 1, no velocity limits": [PAYLOAD] + EXT + ["controller.joint_damping=1.0"] + NO_VEL,
    "the same (0.1), hardware plant preset": [PAYLOAD, 'plant.preset="hardware"'] + EXT,
    "M̂ = M exact (diagnostic) + joint damping 0.1 + margin 2": [PAYLOAD, 'controller.tde_inertia="model"', 'controller.model="exact"', "controller.joint_damping=0.1", "controller.tde_margin=2"],
}

UR5_START = "initial_q=[0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 0.3, 0.0]"
IDEAL = "sensors.quantization=0.0"
UR5 = {
    "literal M̄ (the file's)": [],
    "joint damping 0.1 from level 2 + margin 2": ["controller.joint_damping=0.1", "controller.tde_margin=2"] + FROM2,
    "0.6·M̂(q) perturbed + joint damping 0.1 from level 2 + margin 2": EXT + FROM2,
    "the same, ideal encoders": [IDEAL] + EXT + FROM2,
    "the same, ideal encoders, no velocity limits": [IDEAL] + EXT + FROM2 + NO_VEL,
    "adaptive M̄ + joint damping 0.1 from level 2 + margin 2": ['controller.tde_inertia="adaptive"', "controller.joint_damping=0.1", "controller.tde_margin=2"] + FROM2,
}

PANDA_START = "initial_q=[0.0, 0.3, 0.0, -0.15, 0.0, 0.05, 0.785]"
PANDA = {
    "literal M̄ (the file's)": [],
    "0.6·M̂(q) perturbed + joint damping 0.1 + margin 2": EXT,
    "0.6·M̂(q) perturbed + joint damping 10 from level 2 + margin 2": EXT + FROM2 + ["controller.joint_damping=10.0"],
    "the same (10 from level 2), ideal encoders": [IDEAL] + EXT + FROM2 + ["controller.joint_damping=10.0"],
    "the same (10 from level 2), no velocity limits": EXT + FROM2 + ["controller.joint_damping=10.0"] + NO_VEL,
}

# study: (scenario, overrides of every run, level-1 position task, orientation coordinates)
STUDIES = {
    "rt4": ("scenarios/ch4/rt4-himpc.toml", [], "tcp_xyz", ["tcp_rot.ox", "tcp_rot.oy", "tcp_rot.oz"], RT4),
    "panda": ("scenarios/panda/himpc-tasks.toml", [PANDA_START, 'plant.payload=[{frame="panda_hand_tcp",mass=0.5}]'], "tcp", ["tcp_rot.ox", "tcp_rot.oy", "tcp_rot.oz"], PANDA),
    "ur5": ("scenarios/ur5/himpc-tasks.toml", [UR5_START, 'plant.payload=[{frame="tool0",mass=0.5}]'], "tcp", ["tool.b1", "tool.b2"], UR5),
}


def run(tdectl, scenario, sets, seed, extra):
    with tempfile.TemporaryDirectory() as d:
        args = [tdectl, "run", os.path.join(ROOT, scenario), "--out", os.path.join(d, "o"), "--no-plots", "--json", "--set", f"seed={seed}"]
        for s in sets + extra:
            args += ["--set", s]
        p = subprocess.run(args, capture_output=True, text=True)
        if p.returncode not in (0, 1):
            raise RuntimeError(p.stderr)
        return json.loads(p.stdout)


def summarize(runs, position, orientation):
    rms = [dict(zip(s["coordinates"], s["rms"])) for s in runs]
    tcp = [[r[f"{position}.{a}"] for r in rms] for a in "xyz"]
    rot = [max(r[c] for c in orientation) for r in rms]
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
    ap.add_argument("--study", choices=sorted(STUDIES), default="rt4")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--tdectl", default=os.path.join(ROOT, "target/release/tdectl"))
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", default=None, help="a substring of the configurations to run")
    ap.add_argument("--set", action="append", default=[], help="an override for every run")
    a = ap.parse_args()
    scenario, common, position, orientation, configs = STUDIES[a.study]
    out = {}
    with cf.ThreadPoolExecutor(2) as ex:
        for name, sets in configs.items():
            if a.only and a.only not in name:
                continue
            seeds = range(1, a.seeds + 1) if "perturbed" in " ".join(sets) else [1]
            runs = list(ex.map(lambda k: run(a.tdectl, scenario, common + sets, k, a.set), seeds))
            r = summarize(runs, position, orientation)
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
