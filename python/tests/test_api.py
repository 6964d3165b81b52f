"""The Python API of tdectl: models against `tdectl inspect`, controllers against the Rust
runner on the same measurements, the sensor model, round trips and errors."""

import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import tdectl

ROOT = Path(__file__).resolve().parents[2]
SCEN = ROOT / "scenarios"


def tdectl_binary():
    """The `tdectl` binary `cargo test --workspace` builds (under $CARGO_TARGET_DIR if set)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for p in (target / "debug/tdectl", target / "release/tdectl"):
        if p.exists():
            return p
    pytest.fail(f"no tdectl binary under {target}: build it with `cargo build -p tdectl` (./test.sh does)")


def inspect(robot, q, v, a, tau, frame, lock=()):
    with tempfile.TemporaryDirectory() as d:
        state = Path(d) / "state.json"
        state.write_text(json.dumps({"q": list(q), "v": list(v), "a": list(a), "tau": list(tau)}))
        cmd = [str(tdectl_binary()), "inspect", "--robot", robot, "--state", str(state), "--frame", frame]
        for k, x in lock:
            cmd += ["--lock", f"{k}={x}"]
        return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


def rel(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    return np.max(np.abs(x - y)) / max(1.0, np.max(np.abs(y)))


@pytest.mark.parametrize(
    "robot,frame,lock",
    [
        ("planar3", "ee", {}),
        ("iiwa14", "tcp", {}),
        (str(ROOT / "robots/panda.urdf"), "panda_hand_tcp", {"panda_finger_joint1": 0.04}),
        (str(ROOT / "robots/ur5.urdf"), "tool0", {}),
    ],
)
def test_model_agrees_with_tdectl_inspect(robot, frame, lock):
    m = tdectl.Model(robot, lock=lock)
    rng = np.random.default_rng(3)
    lim = m.limits()
    for _ in range(3):
        lo, hi = np.maximum(lim["lower"], -3.0), np.minimum(lim["upper"], 3.0)
        q = rng.uniform(lo, hi)
        v, a, tau = rng.normal(size=m.nv), rng.normal(size=m.nv), rng.normal(size=m.nv)
        ref = inspect(robot, q, v, a, tau, frame, lock.items())
        assert rel(m.rnea(q, v, a), ref["tau"]) < 1e-12
        assert rel(m.crba(q), ref["M"]) < 1e-12
        assert rel(m.nonlinear_effects(q, v), ref["h"]) < 1e-12
        assert rel(m.gravity(q), ref["g"]) < 1e-12
        assert rel(m.aba(q, v, tau), ref["qdd"]) < 1e-12
        p, r = m.frame_pose(q, frame)
        assert rel(p, ref["pose"]["translation"]) < 1e-12 and rel(r, ref["pose"]["rotation"]) < 1e-12
        assert rel(m.frame_jacobian(q, frame), ref["jacobian"]) < 1e-12
        assert rel(m.frame_jdot_qdot(q, v, frame), ref["jdot_qdot"]) < 1e-12


def test_model_describes_the_robot():
    m = tdectl.Model(str(ROOT / "robots/panda.urdf"), lock={"panda_finger_joint1": 0.04})
    assert m.nv == 7 and m.joint_names[0] == "panda_joint1" and "panda_hand_tcp" in m.frame_names
    lim = m.limits()
    assert lim["upper"][3] == pytest.approx(-0.0698) and lim["effort"][6] == pytest.approx(12.0)
    assert m.warnings == []


def replay(path, duration, tol=1e-12):
    """Run `path` in tdectl, then feed its logged measurements to the Python controller of the
    same file: the torques must be the runner's commands."""
    summary, log = tdectl.run(path, set={"duration": duration})
    c = tdectl.Controller.from_scenario(str(path))
    n = c.nv
    cols = lambda p: np.stack([log[f"{p}{i}" if "{" not in p else p.format(i)] for i in range(n)], axis=1)
    q, v, a = cols("q{}_meas"), cols("v{}_meas"), cols("a{}_meas")
    cmd, applied = cols("tau{}_cmd"), cols("tau{}")
    tau_prev = np.zeros(n)
    worst = 0.0
    for k, t in enumerate(log["t"]):
        tau = c.step_scenario(float(t), q[k], v[k], a[k], tau_prev)
        worst = max(worst, float(np.max(np.abs(tau - cmd[k]))))
        tau_prev = applied[k]
    assert worst <= tol, f"{path.name}: Python and the runner differ by {worst} N·m"
    return summary, c


@pytest.mark.parametrize(
    "path",
    [SCEN / "ch2/table2.1-aismc.toml", SCEN / "ch2/table2.1-ibs.toml", SCEN / "ch3/s1-impc.toml", SCEN / "ch4/rt1-himpc.toml"],
)
def test_step_equals_the_rust_runner_on_the_same_measurements(path):
    summary, _ = replay(path, 0.5)
    assert summary["status"] == "ok"


def test_explicit_references_equal_the_scenario_reference():
    # A joint controller and an MPC fed the scenario's own reference as arrays (with the
    # preview) give the torques of step_scenario.
    for path in [SCEN / "ch2/table2.1-aismc.toml", SCEN / "ch4/rt1-himpc.toml", SCEN / "ch3/s1-impc.toml"]:
        a_ = tdectl.Controller.from_scenario(str(path))
        b_ = tdectl.Controller.from_scenario(str(path))
        n, dt = a_.nv, a_.sample_time
        rng = np.random.default_rng(1)
        q = a_.initial_q
        for k in range(50):
            t = k * dt
            v, acc, tp = rng.normal(size=n) * 0.1, rng.normal(size=n), rng.normal(size=n) * 0.1
            ta = a_.step_scenario(t, q, v, acc, tp)

            def as_args(r):
                if "q" in r:
                    return (r["q"], r["v"], r["a"])
                return [r["tasks"][name] for name in b_.task_names]

            now = b_.reference(t)
            preview = [as_args(b_.reference(t + (i + 1) * dt)) for i in range(b_.preview)]
            if "q" in now:
                tb = b_.step(t, q, v, acc, tp, joint=as_args(now), preview=preview)
            else:
                tb = b_.step(t, q, v, acc, tp, tasks=as_args(now), preview=preview)
            assert np.max(np.abs(ta - tb)) <= 1e-12, f"{path.name} at step {k}"


def test_reset_replays_identically_and_out_is_written_in_place():
    c = tdectl.Controller.from_scenario(str(SCEN / "ch2/table2.1-aismc.toml"))
    rng = np.random.default_rng(2)
    data = [(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)) for _ in range(30)]
    first = [c.step_scenario(k * 1e-3, q, v, a, np.zeros(3)).copy() for k, (q, v, a) in enumerate(data)]
    c.reset()
    out = np.zeros(3)
    for k, (q, v, a) in enumerate(data):
        r = c.step_scenario(k * 1e-3, q, v, a, np.zeros(3), out=out)
        assert r is out and np.array_equal(out, first[k])
    d = c.diagnostics()
    assert set(d) >= {"s0", "rho0", "clamped"} and all(np.isfinite(list(d.values())))


def test_qp_stats_and_task_shapes_of_an_mpc():
    c = tdectl.Controller.from_scenario(str(SCEN / "ch4/rt1-himpc.toml"))
    assert c.task_names == ["ee_xy", "q1"] and c.task_dims == [2, 1] and c.preview == 5
    c.step_scenario(0.0, c.initial_q, np.zeros(3), np.zeros(3), np.zeros(3))
    stats = c.qp_stats()
    assert [s["name"] for s in stats] == ["himpc_level1", "himpc_level2"]
    assert all(s["status"] == "Solved" and s["iterations"] >= 0 for s in stats)
    assert tdectl.Controller.from_scenario(str(SCEN / "ch2/table2.1-ibs.toml")).qp_stats() == []


def test_every_controller_kind_builds_and_steps_from_a_dict():
    joint = ["pd", "ibs", "tdc", "aismc", "asmc", "tsmc", "abs", "impc", "computed_torque"]
    task = ["himpc", "hiqp", "osf", "tdeosf", "hqp"]
    q0 = [0.0, 1.5707963267948966, -1.5707963267948966]
    tasks = [
        {"name": "ee", "kind": "position", "frame": "ee", "axes": ["x", "y"], "level": 1},
        {"name": "q1", "kind": "joint", "joints": ["j1"], "level": 2},
    ]
    for kind in joint + task:
        cfg = {"robot": "planar3", "initial_q": q0, "controller": {"kind": kind}, "limits": {"torque": 4.0}}
        if kind == "pd":
            cfg["controller"].update(kp=100.0, kd=20.0)
        if kind in task:
            cfg["tasks"] = tasks
        c = tdectl.controller(cfg)
        z = np.zeros(3)
        if kind in task:
            ref = c.reference(0.0)["tasks"]
            tau = c.step(0.0, np.array(q0), z, z, z, tasks=[ref["ee"], ref["q1"]])
        else:
            tau = c.step(0.0, np.array(q0), z, z, z, joint=(np.array(q0) + 0.01, z, z))
        assert tau.shape == (3,) and np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= 4.0 + 1e-12), kind


def test_sensors_measure_as_the_runner_does():
    summary, log = tdectl.run(SCEN / "ch2/table2.1-aismc.toml", set={"duration": 0.3})
    s = tdectl.Sensors.from_scenario(str(SCEN / "ch2/table2.1-aismc.toml"))
    own = tdectl.Sensors(3, 1e-3, quantization=2.181661564992912e-5)
    for k, t in enumerate(log["t"]):
        q_true = np.array([log[f"q{i}"][k] for i in range(3)])
        for sensors in (s, own):
            q, v, a = sensors.measure(float(t), q_true, np.zeros(3))
            for i in range(3):
                assert q[i] == log[f"q{i}_meas"][k] and v[i] == log[f"v{i}_meas"][k] and a[i] == log[f"a{i}_meas"][k]


def test_run_returns_the_summary_and_the_log():
    summary, log = tdectl.run(str(SCEN / "ch2/table2.1-aismc.toml"), set={"duration": 0.2, "plant.substeps": 5})
    assert summary["status"] == "ok" and summary["controller"] == "aismc"
    assert len(log["t"]) == 200 and log["q0"].dtype == np.float64
    # Overrides as Python values: numpy scalars and arrays, strings as strings.
    s2, _ = tdectl.run(
        SCEN / "ch2/table2.1-ibs.toml",
        set={"duration": np.float64(0.1), "controller.g_bar": np.array([14.0, 32.0, 80.0]), "sensors.differentiation": "backward_difference"},
    )
    assert s2["status"] == "ok" and s2["simulated_time"] == pytest.approx(0.1)


def test_errors_are_value_errors_naming_the_field_and_value():
    c = tdectl.Controller.from_scenario(str(SCEN / "ch2/table2.1-aismc.toml"))
    z = np.zeros(3)
    with pytest.raises(ValueError, match="q: length 2, expected 3"):
        c.step(0.0, np.zeros(2), z, z, z, joint=(z, z, z))
    with pytest.raises(ValueError, match="joint target"):
        c.step(0.0, z, z, z, z)
    with pytest.raises(ValueError, match="k1"):
        tdectl.controller({"robot": "planar3", "controller": {"kind": "aismc", "k1": -1.0}})
    with pytest.raises(ValueError, match="unknown field `kk`"):
        tdectl.controller({"robot": "planar3", "controller": {"kind": "aismc", "kk": 1.0}})
    with pytest.raises(ValueError, match="controller.kind|unknown variant"):
        tdectl.controller({"robot": "planar3", "controller": {"kind": "nope"}})
    with pytest.raises(ValueError, match="no_such_joint"):
        tdectl.Model("planar3", lock={"no_such_joint": 0.0})
    with pytest.raises(ValueError, match="nope"):
        tdectl.Model("planar3").frame_pose(np.zeros(3), "nope")
    with pytest.raises(ValueError, match="duration"):
        tdectl.run(str(SCEN / "ch2/table2.1-aismc.toml"), set={"duration": -1.0})
    with pytest.raises(ValueError):
        tdectl.Sensors(3, 0.0)


def test_a_controller_starts_bumplessly_on_a_moving_arm():
    # Table 2.1's AISMC on MuJoCo's planar3: at t = 2 s, the arm moving at up to 1.5 rad/s, the
    # controller and its sensors are replaced by fresh ones — started on the moving arm
    # (Sensors.reset(q, v), the measured torque as the first tau_prev), or naively (sensors
    # that take the arm to be at rest). Over the next 0.5 s the moving start's largest error is
    # of the uninterrupted controller's order (measured 3.5e-4 against 1.1e-4 rad: AISMC's
    # adaptive gains start again), the naive one's 5× larger still (1.9e-3 rad).
    pytest.importorskip("mujoco")
    from tdectl.mujoco import plant_from_urdf

    path = str(SCEN / "ch2/table2.1-aismc.toml")

    def run(swap):
        ctrl, sensors = tdectl.Controller.from_scenario(path), tdectl.Sensors.from_scenario(path)
        plant = plant_from_urdf(str(ROOT / "robots/planar3.urdf"), friction="smooth")
        plant.reset(ctrl.initial_q)
        dt, applied, err = ctrl.sample_time, np.zeros(3), []
        for k in range(2500):
            t = k * dt
            if k == 2000 and swap is not None:
                ctrl, sensors = tdectl.Controller.from_scenario(path), tdectl.Sensors.from_scenario(path)
                if swap == "moving":
                    sensors.reset(plant.q.copy(), plant.v.copy())
            q, v, a = sensors.measure(t, plant.q, applied)
            tau = ctrl.step_scenario(t, q, v, a, applied)
            if k >= 2000:
                err.append(np.abs(ctrl.reference(t)["q"] - plant.q))
            plant.step(tau, substeps=10)
            applied = plant.applied_torque.copy()
        return np.max(err)

    through, moving, naive = run(None), run("moving"), run("naive")
    assert moving < 5.0 * through, (through, moving, naive)
    assert naive > 3.0 * moving, (through, moving, naive)
    with pytest.raises(ValueError, match="both q and v"):
        tdectl.Sensors(3, 1e-3).reset(np.zeros(3))
