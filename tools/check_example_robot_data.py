#!/usr/bin/env python3
"""Load every URDF of example-robot-data (PyPI `example-robot-data`) as a fixed-base model with
`tdectl inspect` and with Pinocchio, compare M(q) and RNEA(q, v, a) at one random state, print a
table (one row per URDF) and the tally.

Mimic followers are locked as tdectl locks them (leader free: the follower at its offset), with
pin.buildReducedModel. Continuous joints: Pinocchio's (cos, sin) coordinates are converted.
Joint order: tdectl's document order of the movable joints, matched to Pinocchio by name.

    python3 tools/check_example_robot_data.py --tdectl target/debug/tdectl [--seed 1] [--tol 1e-12]

Status column: `agree` (M and RNEA within --tol, relative to max(1, max|y|)), `differ`,
`refused` (tdectl exits non-zero; its message is shown), `pin-fail` (Pinocchio cannot load it).
Warnings tdectl printed on stderr are counted in the last column.
"""

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

MOVABLE = ("revolute", "continuous", "prismatic")


def share_dir():
    import site
    for base in site.getsitepackages():
        d = os.path.join(base, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(d):
            return d
    raise SystemExit("example-robot-data not found (pip install example-robot-data)")


def urdf_joints(path):
    root = ET.parse(path).getroot()
    joints = []
    for j in root.findall("joint"):  # top-level <joint>s only (not <transmission><joint>)
        if j.get("type") in MOVABLE:
            m = j.find("mimic")
            lim = j.find("limit")
            lo = float(lim.get("lower", "-3.14")) if lim is not None else -math.pi
            hi = float(lim.get("upper", "3.14")) if lim is not None else math.pi
            vel = float(lim.get("velocity", "1")) if lim is not None else 1.0
            if j.get("type") == "continuous" or hi <= lo:
                lo, hi = -math.pi, math.pi
            joints.append(dict(name=j.get("name"), type=j.get("type"), lo=lo, hi=hi,
                               vel=vel if vel > 0 else 1.0,
                               mimic=None if m is None else float(m.get("offset", "0")),
                               leader=None if m is None else m.get("joint")))
    # A mimic that cannot be followed (no such movable joint, itself, another follower) leaves an
    # independent joint, as tdectl reads it (and Pinocchio, which ignores <mimic>).
    leaders = {j["name"] for j in joints if j["mimic"] is None}
    for j in joints:
        if j["mimic"] is not None and (j["leader"] not in leaders or j["leader"] == j["name"]):
            j["mimic"] = None
    return joints


def pin_model(path, joints):
    full = pin.buildModelFromUrdf(path)
    q0 = pin.neutral(full)
    locked = []
    for j in joints:
        if j.get("mimic") is not None:
            jid = full.getJointId(j["name"])
            k = full.idx_qs[jid]
            if full.nqs[jid] == 2:
                q0[k], q0[k + 1] = math.cos(j["mimic"]), math.sin(j["mimic"])
            else:
                q0[k] = j["mimic"]
            locked.append(jid)
    return pin.buildReducedModel(full, locked, q0) if locked else full


def compare(tdectl, path, rng, tol, tmp):
    joints = urdf_joints(path)
    free = [j for j in joints if j["mimic"] is None]
    try:
        model = pin_model(path, joints)
    except Exception as e:  # noqa: BLE001
        return "pin-fail", len(free), float("nan"), float("nan"), str(e).splitlines()[0], 0
    data = model.createData()
    n = len(free)
    q = np.array([rng.uniform(j["lo"], j["hi"]) for j in free])
    v = np.array([rng.uniform(-j["vel"], j["vel"]) for j in free])
    a = rng.uniform(-1, 1, n)
    qp = pin.neutral(model)
    vp = np.zeros(model.nv)
    ap = np.zeros(model.nv)
    iv = []
    for k, j in enumerate(free):
        jid = model.getJointId(j["name"])
        iq, ivv = model.idx_qs[jid], model.idx_vs[jid]
        if model.nqs[jid] == 2:
            qp[iq], qp[iq + 1] = math.cos(q[k]), math.sin(q[k])
        else:
            qp[iq] = q[k]
        vp[ivv], ap[ivv] = v[k], a[k]
        iv.append(ivv)
    if model.nv != n:
        return "differ", n, float("nan"), float("nan"), f"Pinocchio nv {model.nv} != {n}", 0
    m_ref = pin.crba(model, data, qp)
    m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T
    m_ref = m_ref[np.ix_(iv, iv)]
    tau_ref = pin.rnea(model, data, qp, vp, ap)[iv]
    state = os.path.join(tmp, "state.json")
    with open(state, "w") as f:
        json.dump({"q": q.tolist(), "v": v.tolist(), "a": a.tolist(), "tau": [0.0] * n}, f)
    root_link = ET.parse(path).getroot().find("link").get("name")
    cmd = [tdectl, "inspect", "--robot", path, "--frame", root_link, "--state", state]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    nwarn = sum(1 for ln in p.stderr.splitlines() if ln.startswith("warning"))
    if p.returncode != 0:
        msg = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else f"exit {p.returncode}"
        msg = msg.replace(os.path.dirname(path) + "/", "")
        return "refused", n, float("nan"), float("nan"), msg, nwarn
    out = json.loads(p.stdout)
    m = np.array(out["M"], dtype=float).reshape(n, n) if n else np.zeros((0, 0))
    tau = np.array(out["tau"], dtype=float)

    def rel(x, y):
        return 0.0 if y.size == 0 else float(np.max(np.abs(x - y)) / max(1.0, np.max(np.abs(y))))
    em, et = rel(m, m_ref), rel(tau, tau_ref)
    note = "" if out.get("qdd") is not None else "forward dynamics refused (qdd null)"
    return ("agree" if max(em, et) <= tol else "differ"), n, em, et, note, nwarn


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tdectl", default="target/debug/tdectl")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tol", type=float, default=1e-12)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    files = sorted(glob.glob(os.path.join(share_dir(), "**", "*.urdf"), recursive=True))
    tally = {}
    print(f"{'urdf':58} {'nv':>3} {'status':8} {'err M':>9} {'err rnea':>9} {'warn':>4}  note")
    with tempfile.TemporaryDirectory() as tmp:
        for path in files:
            name = os.path.relpath(path, share_dir())
            st, n, em, et, note, nw = compare(args.tdectl, path, rng, args.tol, tmp)
            tally[st] = tally.get(st, 0) + 1
            print(f"{name:58} {n:3} {st:8} {em:9.1e} {et:9.1e} {nw:4}  {note[:110]}")
    print(f"\n{len(files)} URDFs: " + ", ".join(f"{v} {k}" for k, v in sorted(tally.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
