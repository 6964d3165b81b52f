#!/usr/bin/env bash
# The worst case of a controller step over ≥ 10⁵ closed-loop steps (BENCHMARKS.md, "Worst case"):
# IMPC (planar3, N = 15, Ch. 3 S1 and S3), HIMPC on the iiwa14's RT4 (3 levels, N = 5; the
# extended configuration of docs/beyond.md, which stays on its tasks, and the literal one), each
# with a QP-iteration budget per step and the 500 µs deadline of the summary, and a PD controller
# in the same loop for the scheduling noise of the machine. Prints one line per case:
# p50 / p99 / p99.9 / max (µs), QP iterations p50 / p99 / max, deadline misses, budget fallbacks.
#
#   tools/worst_case.sh [--tdectl PATH]
#
# About 4 min on two cores with nothing else running.
set -euo pipefail
cd "$(dirname "$0")/.."
tdectl=target/release/tdectl
if [[ "${1:-}" == "--tdectl" ]]; then tdectl=$2; fi
[[ -x $tdectl ]] || cargo build --release -p tdectl

rt4_ext=(--set 'plant.payload=[{frame="tcp",mass=0.5}]' --set 'controller.tde_inertia="model"'
  --set 'controller.model="perturbed"' --set controller.model_scale=0.6
  --set controller.joint_damping=10.0 --set controller.joint_damping_from=3 --set controller.tde_margin=2)

case_() {
  local label=$1
  shift
  "$tdectl" bench "$@" --json | python3 -c "$row" "$label"
}

# One markdown row from `tdectl bench --json`.
row='
import json, sys
d = json.load(sys.stdin)
t = d["step_time_us"]
q = d["qp_iterations"] or {"p50": 0, "p99": 0, "max": 0}
fb = d["budget_fallback_steps"]
cells = [sys.argv[1], d["steps"], d["status"].split(" ")[0], "%.2f" % t["p50"], "%.2f" % t["p99"],
         "%.2f" % t["p999"], "%.0f" % t["max"], "%.0f / %.0f / %.0f" % (q["p50"], q["p99"], q["max"]),
         d["deadline_misses"], "—" if fb is None else fb]
print("| " + " | ".join(str(c) for c in cells) + " |")
'

echo "| case | steps | loop | p50 µs | p99 µs | p99.9 µs | max µs | QP iterations p50 / p99 / max | deadline misses (500 µs) | budget fallbacks |"
echo "|---|---|---|---|---|---|---|---|---|---|"
case_ "PD, planar3 (the loop's noise)" scenarios/planar3-pd-sinusoid.toml --repeat 4
for s in s1 s3; do
  case_ "IMPC $s, split, budget 60 iterations" scenarios/ch3/$s-impc.toml --repeat 4 --set controller.budget_iterations=60
  case_ "IMPC $s, dense, budget 60 iterations" scenarios/ch3/$s-impc.toml --repeat 4 \
    --set controller.split_joints=false --set controller.budget_iterations=60
done
case_ "PD, iiwa14 (the loop's noise)" scenarios/iiwa14-pd-waypoints.toml --set duration=10.0 --repeat 10
case_ "HIMPC RT4 extended, budget 150 iterations" scenarios/ch4/rt4-himpc.toml "${rt4_ext[@]}" \
  --set controller.budget_iterations=150 --repeat 10
case_ "HIMPC RT4 literal, budget 150 iterations" scenarios/ch4/rt4-himpc.toml \
  --set controller.budget_iterations=150 --repeat 10
