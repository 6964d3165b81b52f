#!/usr/bin/env python3
"""Side-by-side timings of tdectl against independent libraries, in one run (see README.md).

Run through tools/sidebyside/run.sh, which installs and builds what this needs and passes the
paths. Two parts:

* QPs: `tdectl run SCENARIO --dump-qp` writes the QPs its controller solved; they are converted
  to a flat text file and replayed by qp_bench (DAQP, qpOASES, proxsuite; hot and cold; for HIMPC
  also DAQP's hierarchical mode, the whole level chain in one call), each solution checked
  against tdectl's; `tdectl bench` times tdectl's whole controller step over the
  same steps.
* Dynamics: random states of iiwa14, Panda and UR5 are written to a file; pin_dynamics
  (Pinocchio, C++) and crates/model/examples/time_dynamics.rs (tdectl) evaluate RNEA, CRBA, ABA
  and the tool frame's Jacobian on them, the results are compared, then both time the same loop.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import random
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# (label, scenario, --set overrides, steps dumped and timed)
QP_CASES = [
    ("s1-impc split", "scenarios/ch3/s1-impc.toml", [], 5000),
    ("s1-impc dense", "scenarios/ch3/s1-impc.toml", ["controller.split_joints=false"], 5000),
    ("s3-impc split", "scenarios/ch3/s3-impc.toml", [], 5000),
    ("s3-impc dense", "scenarios/ch3/s3-impc.toml", ["controller.split_joints=false"], 5000),
    ("rt2-himpc", "scenarios/ch4/rt2-himpc.toml", [], 2000),
    ("rt4-himpc", "scenarios/ch4/rt4-himpc.toml", [], 200),
]

# (label, urdf, tool frame, locks for tdectl, locks for Pinocchio)
ROBOTS = [
    ("iiwa14", "robots/iiwa14.urdf", "tcp", [], []),
    (
        "panda",
        "robots/panda.urdf",
        "panda_hand_tcp",
        # tdectl locks the mimic follower panda_finger_joint2 with its leader
        ["panda_finger_joint1=0.04"],
        ["panda_finger_joint1=0.04", "panda_finger_joint2=0.04"],
    ),
    ("ur5", "robots/ur5.urdf", "tool0", [], []),
]

DUMP_INF = 1e30


def log(msg: str) -> None:
    print(f"[sidebyside {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def run(cmd: list[str], ok=(0,)) -> str:
    log(" ".join(str(c) for c in cmd))
    res = subprocess.run([str(c) for c in cmd], cwd=ROOT, capture_output=True, text=True)
    if res.returncode not in ok:
        sys.stderr.write(res.stdout[-4000:] + res.stderr[-4000:])
        raise RuntimeError(f"{cmd[0]} exited with {res.returncode}")
    return res.stdout


# ------------------------------------------------------------------------------------ QPs


def convert_dump(jsonl: Path, out: Path) -> dict:
    """tdectl's JSON-lines QP dump -> QPSEQ1 text for qp_bench; returns a summary."""
    names: dict[str, int] = {}
    dims: list[tuple[str, int, int, int]] = []
    records: list[str] = []
    statuses: dict[str, int] = {}
    steps = set()

    def num(v, inf):
        return repr(inf) if v is None else repr(float(v))

    with open(jsonl) as f:
        for line in f:
            d = json.loads(line)
            name = d["qp"]
            n, meq, mc = len(d["f"]), len(d["beq"]), len(d["l"])
            if name not in names:
                names[name] = len(dims)
                dims.append((name, n, meq, mc))
            k = names[name]
            if dims[k][1:] != (n, meq, mc):
                raise RuntimeError(f"{jsonl}: {name} changes size at step {d['step']}")
            changed = "H" in d
            statuses[d["status"]] = statuses.get(d["status"], 0) + 1
            steps.add(d["step"])
            parts = [str(d["step"]), str(k), "1" if changed else "0", "1" if d["status"] == "solved" else "0", str(d["iterations"])]
            if changed:
                parts += [repr(float(x)) for row in d["H"] for x in row]
                parts += [repr(float(x)) for row in d.get("Aeq", []) for x in row]
                parts += [repr(float(x)) for row in d.get("C", []) for x in row]
            parts += [repr(float(x)) for x in d["f"]]
            parts += [repr(float(x)) for x in d["beq"]]
            parts += [num(x, -DUMP_INF) for x in d["l"]]
            parts += [num(x, DUMP_INF) for x in d["u"]]
            parts += [num(x, -DUMP_INF) for x in d["lb"]]
            parts += [num(x, DUMP_INF) for x in d["ub"]]
            parts += [repr(float(x)) for x in d["x"]]
            records.append(" ".join(parts))
    with open(out, "w") as f:
        f.write(f"QPSEQ1 {len(dims)}\n")
        for name, n, meq, mc in dims:
            f.write(f"{name} {n} {meq} {mc}\n")
        f.write(f"{len(records)}\n")
        for r in records:
            f.write(r + "\n")
    return {
        "qps": [{"name": nm, "n": n, "meq": meq, "mc": mc} for nm, n, meq, mc in dims],
        "records": len(records),
        "steps": len(steps),
        "tdectl_status": statuses,
    }


def qp_part(args, out: Path) -> list[dict]:
    results = []
    for label, scenario, sets, steps in QP_CASES:
        if args.quick:
            steps = min(steps, 500 if "impc" in label and "himpc" not in label else 100)
        tag = label.replace(" ", "-")
        setargs = [a for s in sets for a in ("--set", s)]
        dump = out / f"{tag}.jsonl"
        # exit 1: the run completed but its health checks flagged it (a limit exceeded, ...);
        # the dump is written all the same, and the run's status goes into the report
        run_out = run(
            [args.tdectl, "run", scenario, *setargs, "--dump-qp", dump, "--dump-steps", f"0..{steps}", "--out", out / f"{tag}-run", "--no-plots"],
            ok=(0, 1),
        )
        run_status = run_out.splitlines()[0] if run_out else ""
        seq = out / f"{tag}.qpseq"
        summary = convert_dump(dump, seq)
        dump.unlink()  # large; the converted file holds the same numbers
        sample_time = scenario_sample_time(ROOT / scenario)
        bench = json.loads(
            run([args.tdectl, "bench", scenario, *setargs, "--set", f"duration={steps * sample_time:.6f}", "--repeat", str(args.tdectl_repeat), "--json"])
        )
        # HIMPC: also DAQP's hierarchical mode, the whole level chain in one call (README.md)
        hierarchy = ["--hierarchy", "1"] if "himpc" in label else []
        solvers = [json.loads(line) for line in run([args.qp_bench, seq, "--reps", str(args.reps), *hierarchy]).splitlines() if line.strip()]
        seq.unlink()
        results.append({"case": label, "scenario": scenario, "set": sets, "run_status": run_status, "dumped_steps": steps, "dump": summary, "tdectl_bench": bench, "solvers": solvers})
    return results


def scenario_sample_time(path: Path) -> float:
    for line in path.read_text().splitlines():
        s = line.split("#")[0].strip()
        if s.startswith("sample_time"):
            return float(s.split("=")[1])
    return 0.001


# ------------------------------------------------------------------------------- dynamics


def movable_joints(urdf: Path, locked: list[str]):
    """(name, lower, upper, velocity, effort) of the unlocked, non-mimic movable joints in
    document order (tdectl's order; for these serial arms also Pinocchio's)."""
    root = ET.parse(urdf).getroot()
    out = []
    for j in root.findall("joint"):
        if j.get("type") not in ("revolute", "prismatic", "continuous") or j.get("name") in locked or j.find("mimic") is not None:
            continue
        lim = j.find("limit")
        g = (lambda a, d: float(lim.get(a)) if lim is not None and lim.get(a) is not None else d)
        out.append((j.get("name"), g("lower", -math.pi), g("upper", math.pi), g("velocity", 1.0) or 1.0, g("effort", 10.0) or 10.0))
    return out


def write_states(path: Path, joints, count: int, seed: int) -> None:
    rng = random.Random(seed)
    n = len(joints)
    with open(path, "w") as f:
        f.write(f"{n} {count}\n")
        for _ in range(count):
            q = [rng.uniform(lo, hi) for _, lo, hi, _, _ in joints]
            v = [rng.uniform(-vel, vel) for _, _, _, vel, _ in joints]
            a = [rng.uniform(-5.0, 5.0) for _ in joints]
            tau = [rng.uniform(-eff, eff) for *_, eff in joints]
            for vec in (q, v, a, tau):
                f.write(" ".join(repr(x) for x in vec) + "\n")


def read_values(path: Path) -> list[list[float]]:
    return [[float(x) for x in line.split()] for line in path.read_text().splitlines()]


def dyn_part(args, out: Path) -> list[dict]:
    results = []
    quantities = ["rnea", "crba", "aba", "frame_jacobian"]
    for label, urdf, frame, tdectl_locks, pin_locks in ROBOTS:
        locked = [lk.split("=")[0] for lk in pin_locks]
        joints = movable_joints(ROOT / urdf, locked)
        states = out / f"states-{label}.txt"
        write_states(states, joints, args.states, seed=1)
        lock_t = [a for lk in tdectl_locks for a in ("--lock", lk)]
        lock_p = [a for lk in pin_locks for a in ("--lock", lk)]
        common = ["--urdf", ROOT / urdf, "--frame", frame, "--states", states, "--reps", str(args.dyn_reps)]
        # values first (the agreement check), then the timings: `rounds` rounds, each running
        # tdectl and every Pinocchio build once in turn; per function the least of the rounds'
        # medians (so that a round slowed by another job on the machine does not count)
        vt = out / f"values-{label}-tdectl.txt"
        td = json.loads(run([args.time_dynamics, *common, *lock_t, "--values", vt]))
        a = read_values(vt)
        entry = {"robot": label, "urdf": urdf, "frame": frame, "nv": td["nv"], "joints": td["joints"], "states": args.states, "rounds": args.dyn_rounds}
        variants = [("tdectl", args.time_dynamics, lock_t), ("pinocchio", args.pin_dynamics, lock_p)]
        if args.pin_dynamics_header_only:
            variants.append(("pinocchio_header_only", args.pin_dynamics_header_only, lock_p))
        for key, binary, locks in variants[1:]:
            vp = out / f"values-{label}-{key}.txt"
            pn = json.loads(run([binary, *common, *locks, "--values", vp]))
            if td["joints"] != pn["joints"]:
                raise RuntimeError(f"{label}: joint order differs: tdectl {td['joints']}, Pinocchio {pn['joints']}")
            b = read_values(vp)
            if len(a) != len(b):
                raise RuntimeError(f"{label}: {len(a)} value lines from tdectl, {len(b)} from {key}")
            diff = {q: 0.0 for q in quantities}
            for i, (la, lb) in enumerate(zip(a, b)):
                q = quantities[i % 4]
                diff[q] = max(diff[q], max(abs(x - y) for x, y in zip(la, lb)))
            entry[f"{key}_max_abs_diff"] = diff
            entry[f"{key}_world_vs_local_max_abs_diff"] = pn["world_vs_local_max_abs_diff"]
            vp.unlink()
        for key, *_ in variants:
            entry[f"{key}_ns"] = {}
        for _ in range(args.dyn_rounds):
            for key, binary, locks in variants:
                t = json.loads(run([binary, *common, *locks]))["ns_per_call"]
                for fn, v in t.items():
                    best = entry[f"{key}_ns"].get(fn)
                    if best is None or v["median"] < best["median"]:
                        entry[f"{key}_ns"][fn] = v
        for p in (states, vt):
            p.unlink()
        results.append(entry)
    return results


# ------------------------------------------------------------------------------- report


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return {"cpu": cpu, "logical_cores": os.cpu_count(), "load_average_at_end": os.getloadavg()}


def busy() -> dict:
    """The load average and the processes using the most CPU, other than this run's."""
    ps = subprocess.run(["ps", "-eo", "pcpu,comm", "--sort=-pcpu", "--no-headers"], capture_output=True, text=True).stdout
    top = [" ".join(line.split()) for line in ps.splitlines()[:6] if not line.split()[1].startswith(("ps", "python"))]
    return {"load_average": os.getloadavg(), "top": top[:4]}


def tree_state() -> dict:
    """The commit tdectl was built from and the files changed in the work tree beside it (the
    release build compiles those changes too)."""

    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    dirty = [line[3:] for line in git("status", "--porcelain", "--untracked-files=no").splitlines() if line[3:].startswith("crates/")]
    return {"commit": git("rev-parse", "--short", "HEAD"), "uncommitted_crate_files": dirty}


def fmt(x: float) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else (f"{x:.1f}" if x >= 10 else f"{x:.2f}")


def markdown(report: dict) -> str:
    lines = []
    m = report["machine"]
    lines.append(f"Machine: {m['cpu']}, {m['logical_cores']} logical cores; {report['date']}; load average (1 min) {report['busy_at_start']['load_average'][0]:.2f} at the start, {m['load_average_at_end'][0]:.2f} at the end.")
    t = report["tree"]
    if t["uncommitted_crate_files"]:
        lines.append(f"tdectl built from {t['commit']} plus uncommitted changes to {len(t['uncommitted_crate_files'])} files under crates/ ({', '.join(t['uncommitted_crate_files'])}).")
    else:
        lines.append(f"tdectl built from {t['commit']} (no uncommitted changes under crates/).")
    lines.append("")
    if report.get("qp"):
        lines.append("### QPs: time per controller step, µs (all of a step's QPs)")
        lines.append("")
        lines.append("| case | QPs per step (n, eq, ineq) | steps | solver | mode | p50 | p99 | p99.9 | max | max \\|Δx\\| vs tdectl | failed |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for c in report["qp"]:
            qps = c["dump"]["qps"]
            shape = f"{len(qps)} × ({qps[0]['n']}, {qps[0]['meq']}, {qps[0]['mc']})" if len({(q['n'], q['meq'], q['mc']) for q in qps}) == 1 else ", ".join(f"({q['n']}, {q['meq']}, {q['mc']})" for q in qps)
            b = c["tdectl_bench"]
            t = b["step_time_us"]
            lines.append(f"| {c['case']} | {shape} | {b['steps']} | **tdectl** (whole controller step) | warm | {fmt(t['p50'])} | {fmt(t['p99'])} | {fmt(t['p999'])} | {fmt(t['max'])} | — | {b['status']} |")
            for s in c["solvers"]:
                if "skipped" in s:
                    lines.append(f"| | | | {s['solver']} | — | skipped: {s['skipped']} | | | | | |")
                    continue
                st = s["step_time_us"]
                dx = f"{s['max_abs_dx']:.1e}"
                if "himpc" in c["case"] and "per_qp" in s:  # per level: 1 / 2 / ...
                    dx += " (" + " / ".join(f"{s['per_qp'][q['name']]['max_abs_dx']:.1e}" for q in qps) + ")"
                failed = f"{s['failed']}/{s['qps']}"
                if s.get("mismatched"):
                    failed += f"; {s['mismatched']} off by > {s['mismatch_tol']:.0e}"
                lines.append(f"| | | {s['steps']}×{s['reps']} | {s['solver']} | {s['mode']} | {fmt(st['p50'])} | {fmt(st['p99'])} | {fmt(st['p999'])} | {fmt(st['max'])} | {dx} | {failed} |")
        lines.append("")
        lines.append(
            "max |Δx|: the largest entry of |x − x_tdectl| over the QPs that both solved; for HIMPC over all levels, then per level in brackets (level 1 / 2 / …). "
            "failed: QPs the solver did not report solved; \"off by\": solved QPs with an entry of |Δx| above that."
        )
        for c in report["qp"]:
            for s in c["solvers"]:
                if s["solver"] == "daqp-hiqp" and s.get("mode") == "hot":
                    ru = s["rows_us"]
                    lines.append(
                        f"daqp-hiqp on {c['case']}: one hierarchical QP of {s['variables']} variables ({s['levels']} copies of a level's) and {s['rows']} rows per step; "
                        f"forming its least-squares rows (the Cholesky factors of each level's H/2, the SVDs of the levels' Aeq and a QR per level) took p50 {fmt(ru['p50'])} µs (p99 {fmt(ru['p99'])}) per step, not included in its times."
                    )
        lines.append("")
        lines.append("What `tdectl run` said of each dumped run (the whole scenario; the dump and the timings cover its first steps):")
        lines.append("")
        for c in report["qp"]:
            lines.append(f"- {c['case']}: {c['run_status']}")
        lines.append("")
    if report.get("dynamics"):
        hdr = any("pinocchio_header_only_ns" in r for r in report["dynamics"])
        lines.append("### Dynamics: ns per call (median of the passes over all states; least of the rounds)")
        lines.append("")
        lines.append(
            "Pinocchio = the wheel's prebuilt libpinocchio_default (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)"
            + ("; header-only = the same algorithms compiled here at -O3" if hdr else "")
            + "; ratio = tdectl / Pinocchio. `crba`, `aba`: Pinocchio's default Convention::LOCAL; "
            "`crba (WORLD)`, `aba (WORLD)`: Pinocchio with Convention::WORLD against the same tdectl time."
        )
        lines.append("")
        if hdr:
            lines.append("| robot (nv, frame) | function | tdectl | Pinocchio | ratio | Pinocchio header-only | ratio | max abs diff vs Pinocchio |")
            lines.append("|---|---|---|---|---|---|---|---|")
        else:
            lines.append("| robot (nv, frame) | function | tdectl | Pinocchio | ratio | max abs diff vs Pinocchio |")
            lines.append("|---|---|---|---|---|---|")
        rows = [("rnea", "rnea", "rnea"), ("crba", "crba", "crba"), ("aba", "aba", "aba"), ("frame_jacobian", "frame_jacobian", "frame_jacobian"), ("crba (WORLD)", "crba", "crba_world"), ("aba (WORLD)", "aba", "aba_world")]
        for r in report["dynamics"]:
            for k, (title, tq, pq) in enumerate(rows):
                td = r["tdectl_ns"][tq]["median"]
                pn = r["pinocchio_ns"][pq]["median"]
                head = f"{r['robot']} ({r['nv']}, `{r['frame']}`)" if k == 0 else ""
                d = r["pinocchio_max_abs_diff"].get(pq)
                dtxt = f"{d:.1e}" if d is not None else f"(WORLD vs LOCAL {r['pinocchio_world_vs_local_max_abs_diff']:.1e})"
                cells = [head, title, f"{td:.0f}", f"{pn:.0f}", f"{td / pn:.2f}"]
                if hdr:
                    ph = r["pinocchio_header_only_ns"][pq]["median"]
                    cells += [f"{ph:.0f}", f"{td / ph:.2f}"]
                cells.append(dtxt)
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print the report as JSON instead of markdown")
    ap.add_argument("--quick", action="store_true", help="few steps and states (a smoke test; numbers mean little)")
    ap.add_argument("--only", choices=["qp", "dynamics"], help="run one part")
    ap.add_argument("--reps", type=int, default=5, help="repetitions of each QP sequence per solver")
    ap.add_argument("--tdectl-repeat", type=int, default=3, help="tdectl bench --repeat")
    ap.add_argument("--states", type=int, default=1000, help="random states per robot")
    ap.add_argument("--dyn-reps", type=int, default=50, help="timed passes over all states")
    ap.add_argument("--dyn-rounds", type=int, default=3, help="rounds of timing runs, each library in turn")
    ap.add_argument("--tdectl", required=True)
    ap.add_argument("--qp-bench", required=True)
    ap.add_argument("--pin-dynamics", required=True)
    ap.add_argument("--pin-dynamics-header-only", help="pin_dynamics built without PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION")
    ap.add_argument("--time-dynamics", required=True)
    ap.add_argument("--out", required=True, help="a directory to create (scratch; removed files are the large ones)")
    args = ap.parse_args()
    if args.quick:
        args.reps, args.tdectl_repeat, args.states, args.dyn_reps, args.dyn_rounds = 1, 1, 50, 5, 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=False)
    report = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "tree": tree_state(), "busy_at_start": busy()}
    if args.only in (None, "qp"):
        report["qp"] = qp_part(args, out)
    if args.only in (None, "dynamics"):
        report["dynamics"] = dyn_part(args, out)
    report["machine"] = machine()
    report["busy_at_end"] = busy()
    (out / "report.json").write_text(json.dumps(report, indent=2))
    (out / "report.md").write_text(markdown(report))
    print(json.dumps(report, indent=2) if args.json else markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
