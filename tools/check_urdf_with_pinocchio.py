#!/usr/bin/env python3
"""Compare `tdectl inspect` against Pinocchio for any URDF, on random states.

For each random case a state file {"q", "v", "a", "tau"} is written to a temporary
directory and

    TDECTL inspect --robot URDF --frame FRAME --state STATE.json [--payload-mass KG]

is run. Its stdout must be one JSON object {"tau", "M", "h", "g", "C", "qdd",
"pose": {"translation", "rotation"}, "jacobian", "jdot_qdot"} in tdectl joint order (URDF
document order of the movable joints), with tau = RNEA(q, v, a) and qdd = forward dynamics
under the state's "tau". Every quantity is compared with Pinocchio (tools/pinocchio_oracle.py)
by the relative error max|x - y| / max(1, max|y|) over all entries (y = Pinocchio). A table
of the worst error per quantity is printed; exit status 1 if any exceeds --tol (or tdectl
fails), else 0.

Example:
    python3 tools/check_urdf_with_pinocchio.py --tdectl target/release/tdectl \\
        --urdf robots/iiwa14.urdf --frame tcp --cases 20 --seed 1 --payload-mass 2.0
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pinocchio_oracle import Oracle, Payload, to_jsonable

# (label, path into the JSON object)
QUANTITIES = [
    ("tau", ("tau",)),
    ("M", ("M",)),
    ("h", ("h",)),
    ("g", ("g",)),
    ("C", ("C",)),
    ("qdd", ("qdd",)),
    ("pose.translation", ("pose", "translation")),
    ("pose.rotation", ("pose", "rotation")),
    ("jacobian", ("jacobian",)),
    ("jdot_qdot", ("jdot_qdot",)),
]


def lookup(obj, path):
    for key in path:
        obj = obj[key]
    return obj


def rel_error(x, y) -> float:
    """max|x - y| / max(1, max|y|); inf if shapes differ or x is not numeric."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return float("inf")
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape:
        return float("inf")
    if y.size == 0:
        return 0.0
    return float(np.max(np.abs(x - y)) / max(1.0, float(np.max(np.abs(y)))))


def parse_output(stdout: str) -> dict:
    """The whole stdout as one JSON object; fall back to its last non-empty line."""
    try:
        return json.loads(stdout)
    except json.JSONDecodeError:
        lines = [ln for ln in stdout.splitlines() if ln.strip()]
        if not lines:
            raise
        return json.loads(lines[-1])


def run_inspect(args, state_path: Path) -> dict:
    cmd = [args.tdectl, "inspect", "--robot", str(args.urdf), "--frame", args.frame,
           "--state", str(state_path)]
    if args.payload_mass is not None:
        cmd += ["--payload-mass", repr(float(args.payload_mass))]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    if proc.returncode != 0:
        raise RuntimeError(
            f"{' '.join(cmd)} exited with {proc.returncode}\n{proc.stderr.strip()}")
    return parse_output(proc.stdout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Compare `tdectl inspect` with Pinocchio on random states of a URDF.")
    parser.add_argument("--tdectl", required=True, help="path to the tdectl binary")
    parser.add_argument("--urdf", required=True, type=Path, help="URDF file")
    parser.add_argument("--frame", required=True, help="frame (link) name for pose/Jacobian")
    parser.add_argument("--cases", type=int, default=20, help="number of random cases (20)")
    parser.add_argument("--seed", type=int, default=1, help="numpy default_rng seed (1)")
    parser.add_argument("--payload-mass", type=float, default=None,
                        help="point mass (kg) attached at the frame origin")
    parser.add_argument("--tol", type=float, default=1e-9, help="max relative error (1e-9)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per tdectl run")
    parser.add_argument("--keep", action="store_true", help="keep the state files, print their dir")
    args = parser.parse_args(argv)

    payload = Payload.point_mass(args.frame, args.payload_mass) if args.payload_mass is not None else None
    oracle = Oracle(args.urdf, args.frame, payload)
    rng = np.random.default_rng(args.seed)

    worst = {label: 0.0 for label, _ in QUANTITIES}
    worst_case = {label: None for label, _ in QUANTITIES}
    tmp = tempfile.mkdtemp(prefix="tdectl_check_") if args.keep else None
    with tempfile.TemporaryDirectory(prefix="tdectl_check_") as auto_tmp:
        tmpdir = Path(tmp or auto_tmp)
        for k in range(args.cases):
            q, v, a, tau_in = oracle.random_state(rng)
            ref = oracle.evaluate(q, v, a, tau_in)
            oracle.check_identities(q, v, a, tau_in, ref)
            state_path = tmpdir / f"state_{k:03d}.json"
            state_path.write_text(json.dumps(to_jsonable({"q": q, "v": v, "a": a, "tau": tau_in})))
            try:
                out = run_inspect(args, state_path)
            except (RuntimeError, subprocess.TimeoutExpired, json.JSONDecodeError, OSError) as exc:
                print(f"case {k}: tdectl failed: {exc}", file=sys.stderr)
                return 1
            for label, path in QUANTITIES:
                try:
                    err = rel_error(lookup(out, path), lookup(ref, path))
                except (KeyError, TypeError):
                    err = float("inf")
                if worst_case[label] is None or err > worst[label]:
                    worst[label], worst_case[label] = err, k
    if tmp:
        print(f"state files kept in {tmp}")

    print(f"{args.urdf} frame={args.frame} joints={','.join(oracle.joint_names)} "
          f"cases={args.cases} seed={args.seed} payload_mass={args.payload_mass}")
    print(f"{'quantity':<18} {'worst rel. error':>16}  {'case':>4}  status")
    failed = False
    for label, _ in QUANTITIES:
        ok = worst[label] <= args.tol
        failed |= not ok
        print(f"{label:<18} {worst[label]:>16.3e}  {worst_case[label]!s:>4}  {'ok' if ok else 'FAIL'}")
    print(f"{'FAIL' if failed else 'PASS'} (tol {args.tol:g})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
