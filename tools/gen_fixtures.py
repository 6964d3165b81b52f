#!/usr/bin/env python3
"""Generate Pinocchio reference fixtures (JSON) for the tdectl model crate.

Writes crates/model/tests/fixtures/<name>.json for planar3, planar3_vertical, iiwa14, tree
and the two payload variants. Each file holds the robot metadata and a list of cases:
case 0 is the zero state (q = 0 clipped into the limits, v = a = tau_in = 0), the rest are
random states from numpy's default_rng with a fixed per-file seed. All vectors and matrices
use tdectl's joint order (URDF document order of the movable joints); see
tools/pinocchio_oracle.py for the conventions and the identities asserted for every case.

Usage:  python3 tools/gen_fixtures.py [--cases N]
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from pinocchio_oracle import Oracle, Payload, to_jsonable

REPO = Path(__file__).resolve().parent.parent
OUT_DIR = REPO / "crates" / "model" / "tests" / "fixtures"

IIWA_PAYLOAD = Payload(
    frame="tcp",
    mass=2.0,
    com=(0.01, -0.02, 0.05),
    inertia=((0.004, 0.0002, -0.0001), (0.0002, 0.005, 0.0003), (-0.0001, 0.0003, 0.003)),
)

# output name, robot name, URDF (relative to the repo root), frame, payload, seed
FIXTURES = [
    ("planar3", "planar3", "robots/planar3.urdf", "ee", None, 1001),
    ("planar3_vertical", "planar3_vertical", "robots/planar3_vertical.urdf", "ee", None, 1002),
    ("iiwa14", "iiwa14", "robots/iiwa14.urdf", "tcp", None, 1003),
    ("tree", "tree", "crates/model/tests/data/tree.urdf", "tool", None, 1004),
    ("planar3_payload", "planar3", "robots/planar3.urdf", "ee", Payload.point_mass("ee", 1.0), 1005),
    ("iiwa14_payload", "iiwa14", "robots/iiwa14.urdf", "tcp", IIWA_PAYLOAD, 1006),
]


def make_fixture(robot, urdf_rel, frame, payload, seed, n_random):
    oracle = Oracle(REPO / urdf_rel, frame, payload)
    rng = np.random.default_rng(seed)
    states = [oracle.zero_state()] + [oracle.random_state(rng) for _ in range(n_random)]
    cases = []
    worst = 0.0
    for q, v, a, tau_in in states:
        res = oracle.evaluate(q, v, a, tau_in)
        oracle.check_identities(q, v, a, tau_in, res)
        worst = max(worst, float(np.max(np.abs(res["tau"] - (res["M"] @ a + res["h"])))))
        case = {"q": q, "v": v, "a": a, "tau_in": tau_in}
        case.update(res)
        cases.append(to_jsonable(case))
    doc = {
        "robot": robot,
        "urdf": urdf_rel,
        "generator": f"pinocchio {pin.__version__}",
        "gravity": oracle.model.gravity.linear.tolist(),
        "frame": frame,
        "joint_names": oracle.joint_names,
        "armature": oracle.armature,
        "payload": payload.to_json() if payload is not None else None,
        "cases": cases,
    }
    return doc, oracle, worst


def write_fixture(path, doc):
    """Pretty header, one line per case (compact, diff-friendly, still valid JSON)."""
    lines = ["{"]
    for key, val in doc.items():
        if key != "cases":
            lines.append(f"  {json.dumps(key)}: {json.dumps(val)},")
    lines.append('  "cases": [')
    cases = [f"    {json.dumps(c)}" for c in doc["cases"]]
    lines.append(",\n".join(cases))
    lines.append("  ]")
    lines.append("}")
    text = "\n".join(lines) + "\n"
    assert json.loads(text) == doc
    path.write_text(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=64, help="random cases per file (default 64)")
    args = parser.parse_args()

    OUT_DIR.mkdir(parents=True, exist_ok=True)
    for name, robot, urdf_rel, frame, payload, seed in FIXTURES:
        doc, oracle, worst = make_fixture(robot, urdf_rel, frame, payload, seed, args.cases)
        path = OUT_DIR / f"{name}.json"
        write_fixture(path, doc)
        order = ",".join(oracle.joint_names)
        pin_order = ",".join(oracle.pinocchio_joint_order)
        note = "" if order == pin_order else f" (pinocchio order: {pin_order})"
        print(
            f"{path.relative_to(REPO)}: {len(doc['cases'])} cases, n={oracle.n}, frame={frame}, "
            f"payload={'yes' if payload else 'no'}, joints={order}{note}, "
            f"max|tau-(Ma+h)|={worst:.1e}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
