"""Along a run's log, how much the level-1 position task leaves a second task, from tdectl's own
kinematics (`tdectl inspect` at each logged true q); the analyses of docs/beyond.md, section 7.

    rank:        σ of the second task's Jacobian in the null space of the position task's:
                 `orientation` (J_ω N) or `pointing` of the frame's z axis ([a]ₓ J_ω N). A σ near 0
                 is a direction the second level cannot move without breaking the first.
    self-motion: for a 7-joint arm under a 6-row pose task, the null vector n of the 6×7 Jacobian
                 and the speed of joint `--follower` when joint `--leader` moves at the reference
                 speed of a sinusoid (`--amplitude`, `--period`) along n alone: where it exceeds the
                 follower's velocity limit the hierarchy asks more than the limits allow.

    target/pyvenv/bin/python tools/task_rank.py rank LOG --robot robots/ur5.urdf --frame tool0 --second pointing
    target/pyvenv/bin/python tools/task_rank.py self-motion LOG --robot iiwa14 --limit 2.3562

Needs numpy (the test venv has it) and a release build of tdectl.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def kinematics(tdectl, robot, frame, locks, q, state):
    with open(state, "w") as f:
        json.dump({"q": q}, f)
    args = [tdectl, "inspect", "--robot", robot, "--state", state]
    if frame:
        args += ["--frame", frame]
    for lock in locks:
        args += ["--lock", lock]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(p.stderr.strip())
    d = json.loads(p.stdout)
    return np.array(d["jacobian"]), np.array(d["pose"]["rotation"])


def samples(log, every):
    rows = list(csv.DictReader(open(log)))
    n = sum(1 for k in rows[0] if k.startswith("q") and k[1:].isdigit())
    step = max(1, round(every / (float(rows[1]["t"]) - float(rows[0]["t"]))))
    for r in rows[::step]:
        yield r, [float(r[f"q{i}"]) for i in range(n)]


def rank(a, kin):
    print("t (s)  σ of the second task in the null space of the position task")
    for r, q in samples(a.log, a.every):
        J, R = kin(q)
        Jp, Jw = J[:3], J[3:]
        N = np.eye(J.shape[1]) - np.linalg.pinv(Jp) @ Jp
        if a.second == "pointing":
            x, y, z = R[:, 2]
            Jw = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]]) @ Jw
        s = np.linalg.svd(Jw @ N, compute_uv=False)
        print(f"{float(r['t']):6.2f} " + " ".join(f"{v:.3f}" for v in s[:2 if a.second == 'pointing' else 3]))


def self_motion(a, kin):
    lead, follow = a.leader, a.follower
    ratio, need, logged = [], [], []
    for r, q in samples(a.log, a.every):
        J, _ = kin(q)
        n = np.linalg.svd(J)[2][-1]
        t = float(r["t"])
        speed = abs(a.amplitude * 2 * math.pi / a.period * math.cos(2 * math.pi * t / a.period))
        k = abs(n[follow] / n[lead]) if abs(n[lead]) > 1e-12 else math.inf
        ratio.append(k)
        need.append(k * speed)
        logged.append(abs(float(r[f"v{follow}"])))
    need, logged = np.array(need), np.array(logged)
    print(f"|n_{follow}/n_{lead}| along the run: median {np.median(ratio):.2f}, max {max(ratio):.3g}")
    print(f"joint {follow} needs more than its limit {a.limit} rad/s for {100 * np.mean(need > a.limit):.1f} % of the samples")
    print(f"joint {follow} logged within 1 % of the limit for {100 * np.mean(logged >= 0.99 * a.limit):.1f} % of the samples")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("analysis", choices=["rank", "self-motion"])
    ap.add_argument("log")
    ap.add_argument("--robot", required=True)
    ap.add_argument("--frame", default=None)
    ap.add_argument("--lock", action="append", default=[])
    ap.add_argument("--every", type=float, default=0.1, help="sampling of the log, s")
    ap.add_argument("--tdectl", default=os.path.join(ROOT, "target/release/tdectl"))
    ap.add_argument("--second", choices=["orientation", "pointing"], default="orientation")
    ap.add_argument("--leader", type=int, default=0)
    ap.add_argument("--follower", type=int, default=6)
    ap.add_argument("--amplitude", type=float, default=math.pi / 2)
    ap.add_argument("--period", type=float, default=10.0)
    ap.add_argument("--limit", type=float, default=2.3562)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        state = os.path.join(d, "state.json")
        kin = lambda q: kinematics(a.tdectl, a.robot, a.frame, a.lock, q, state)
        (rank if a.analysis == "rank" else self_motion)(a, kin)


if __name__ == "__main__":
    sys.exit(main())
