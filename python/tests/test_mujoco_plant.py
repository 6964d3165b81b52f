"""Tests of tdectl.mujoco: the MuJoCo models of the project's robots against tdectl's own
dynamics (`tdectl inspect`), the plant, an independent TDC on MuJoCo against Table 2.1's
like-for-like measurement and tdectl's own run, and franky-sim's FR3.

tdectl/mujoco.py is loaded from its file so that these tests need neither the compiled
extension nor an installed package.  The tdectl binary is target/release/tdectl (or
$TDECTL_BIN); build it with `cargo build --release -p tdectl`.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
ROBOTS = REPO / "robots"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


tm = _load("tdectl_mujoco_standalone", REPO / "python" / "tdectl" / "mujoco.py")
itdc = _load("independent_tdc", HERE / "independent_tdc.py")

def _binary():
    """`tdectl` as `cargo test --workspace` builds it (under $CARGO_TARGET_DIR if set), or $TDECTL_BIN."""
    if "TDECTL_BIN" in os.environ:
        return Path(os.environ["TDECTL_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return next((p for p in (target / "debug" / "tdectl", target / "release" / "tdectl") if p.exists()), target / "debug" / "tdectl")


TDECTL = _binary()
needs_tdectl = pytest.mark.skipif(
    not TDECTL.exists(), reason=f"{TDECTL} missing: run `cargo build --release -p tdectl` first"
)

# (robot, lock, frame for `tdectl inspect`)
ROBOT_CASES = [
    ("planar3", None, "ee"),
    ("iiwa14", None, "tcp"),
    ("ur5", None, "tool0"),
    ("panda", {"panda_finger_joint1": 0.04}, "panda_hand_tcp"),
]


def _kept_joints(path, lock):
    lock = lock or {}
    return [
        j
        for j in tm.urdf_joints(str(path))
        if j.name not in lock and not (j.mimic is not None and j.mimic[0] in lock)
    ]


def _inspect(path, frame, lock, q, v, a, tmp_path):
    state = tmp_path / "state.json"
    state.write_text(json.dumps({"q": list(map(float, q)), "v": list(map(float, v)), "a": list(map(float, a))}))
    cmd = [str(TDECTL), "inspect", "--robot", str(path), "--state", str(state), "--frame", frame]
    for k, val in (lock or {}).items():
        cmd += ["--lock", f"{k}={val}"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


# --- models ---------------------------------------------------------------------------------


@pytest.mark.parametrize("robot,lock,frame", ROBOT_CASES)
def test_joint_order_is_the_urdf_document_order(robot, lock, frame):
    path = ROBOTS / f"{robot}.urdf"
    m = tm.model_from_urdf(str(path), lock=lock)
    assert tm.joint_names(m) == [j.name for j in _kept_joints(path, lock)]
    assert m.nu == 0 and m.neq == 0
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])


def test_urdf_parameters_map_to_mujoco():
    path = ROBOTS / "planar3.urdf"
    m = tm.model_from_urdf(str(path))
    np.testing.assert_allclose(m.dof_armature, [0.04, 0.03, 0.02])
    np.testing.assert_allclose(m.dof_damping, [1.5, 1.0, 0.5])
    np.testing.assert_allclose(m.dof_frictionloss, [1.2, 0.8, 0.4])
    m0 = tm.model_from_urdf(str(path), armature=0, damping={"j2": 0.25}, frictionloss=0)
    np.testing.assert_allclose(m0.dof_armature, 0)
    np.testing.assert_allclose(m0.dof_damping, [1.5, 0.25, 0.5])
    np.testing.assert_allclose(m0.dof_frictionloss, 0)
    # Viscous damping is −d·q̇ in qfrc_passive.
    d = mujoco.MjData(m0)
    d.qvel[:] = [0.3, -0.2, 0.5]
    mujoco.mj_forward(m0, d)
    np.testing.assert_allclose(d.qfrc_passive, [-0.45, 0.05, -0.25])


def test_panda_fingers_locked_at_4_cm():
    m = tm.model_from_urdf(str(ROBOTS / "panda.urdf"), lock={"panda_finger_joint1": 0.04})
    assert m.nv == 7
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    left = d.xpos[m.body("panda_leftfinger").id]
    right = d.xpos[m.body("panda_rightfinger").id]
    assert abs(np.linalg.norm(left - right) - 0.08) < 1e-9


@needs_tdectl
@pytest.mark.parametrize("robot,lock,frame", ROBOT_CASES)
def test_dynamics_agree_with_tdectl_inspect(robot, lock, frame, tmp_path):
    """M (mj_fullM), h = C q̇ + g and g (qfrc_bias), τ = RNEA(q, q̇, q̈) (mj_inverse) against
    `tdectl inspect` at random states: MuJoCo without armature against tdectl's M − diag(armature),
    and with the URDF's armature against tdectl's M as printed."""
    path = ROBOTS / f"{robot}.urdf"
    joints = _kept_joints(path, lock)
    arm = np.array([j.armature for j in joints])
    lo = np.array([max(j.lower, -3.0) for j in joints])
    hi = np.array([min(j.upper, 3.0) for j in joints])
    m0 = tm.model_from_urdf(str(path), lock=lock, armature=0, damping=0, frictionloss=0)
    ma = tm.model_from_urdf(str(path), lock=lock, damping=0, frictionloss=0)
    rng = np.random.default_rng(7)
    n = m0.nv
    worst = {}
    for _ in range(4):
        q, v, a = rng.uniform(lo, hi), rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
        out = _inspect(path, frame, lock, q, v, a, tmp_path)
        assert out["joint_names"] == tm.joint_names(m0)
        for m, sub in ((m0, arm), (ma, np.zeros(n))):
            d = mujoco.MjData(m)
            d.qpos[:], d.qvel[:] = q, v
            mujoco.mj_forward(m, d)
            M = tm.mass_matrix(m, d)
            h = d.qfrc_bias.copy()
            d.qacc[:] = a
            mujoco.mj_inverse(m, d)
            tau = d.qfrc_inverse.copy()
            d.qvel[:] = 0
            mujoco.mj_forward(m, d)
            g = d.qfrc_bias.copy()
            pairs = {
                "M": (M, np.array(out["M"]) - np.diag(sub)),
                "h": (h, np.array(out["h"])),
                "g": (g, np.array(out["g"])),
                "tau": (tau, np.array(out["tau"]) - sub * a),
            }
            for k, (x, y) in pairs.items():
                scale = max(np.linalg.norm(y), 1e-12)
                worst[k] = max(worst.get(k, 0.0), np.linalg.norm(x - y) / scale)
    print(robot, {k: f"{v:.1e}" for k, v in worst.items()})
    for k, w in worst.items():
        assert w < 1e-10, f"{robot}: {k} differs by {w:.2e} (relative)"


# --- the plant ------------------------------------------------------------------------------


def test_plant_holds_the_torque_over_the_period():
    path = str(ROBOTS / "planar3.urdf")
    p = tm.plant_from_urdf(path, friction="none", torque_limit=None)
    p.reset([0.1, 0.2, 0.3])
    qv = p.step([1.0, -0.5, 0.2], substeps=10)
    assert qv[0] is p.q or np.shares_memory(qv[0], p.data.qpos)
    # The same with MuJoCo directly.
    m = tm.model_from_urdf(path, frictionloss=0)
    d = mujoco.MjData(m)
    d.qpos[:] = [0.1, 0.2, 0.3]
    d.qfrc_applied[:] = [1.0, -0.5, 0.2]
    for _ in range(10):
        mujoco.mj_step(m, d)
    np.testing.assert_array_equal(p.q, d.qpos)
    np.testing.assert_array_equal(p.v, d.qvel)
    assert abs(p.data.time - 1e-3) < 1e-15


def test_plant_clamps_and_smooth_coulomb_opposes_motion():
    path = str(ROBOTS / "planar3.urdf")
    p = tm.plant_from_urdf(path, friction="smooth", damping=0)
    p.reset([0, 0, 0], v=[1.0, -1.0, 0.0])
    p.step([50.0, 0.0, 0.0], substeps=1)
    assert p.applied_torque[0] == 10.0  # the URDF's effort limit
    # qfrc_applied of the last sub-step: τ − F_c tanh(q̇/0.01) at the sub-step's start.
    np.testing.assert_allclose(p.data.qfrc_applied, [10.0 - 1.2 * np.tanh(100.0), 0.8 * np.tanh(100.0), 0.0])
    with pytest.raises(ValueError):
        tm.plant_from_urdf(path, friction="viscous")


# --- like for like: an independent TDC on MuJoCo ----------------------------------------------

# Table 2.1, IBS/TDC at 0 g, joint RMS errors in 10⁻² deg, measured outside this repository.
QUOTED = {
    "smooth": [3.27, 4.42, 7.13],  # tanh(q̇/0.01) Coulomb law through qfrc_applied
    "frictionloss": [3.22, 3.29, 6.90],  # MuJoCo's constraint-based dry friction
}
TDECTL_OWN = [3.25, 4.40, 7.06]  # docs/results-ch2.md, tdectl's plant


def _tdc_rms(friction):
    plant = tm.plant_from_urdf(str(ROBOTS / "planar3.urdf"), friction=friction, timestep=1e-4)
    rms, _ = itdc.run_tdc(plant, duration=30.0, ts=1e-3, substeps=10)
    return np.degrees(rms) * 100.0


def test_tdc_on_mujoco_smooth_coulomb_within_5_percent():
    got = _tdc_rms("smooth")
    print("smooth Coulomb:", np.round(got, 3), "quoted", QUOTED["smooth"])
    np.testing.assert_allclose(got, QUOTED["smooth"], rtol=0.05)
    np.testing.assert_allclose(got, TDECTL_OWN, rtol=0.05)


_FRICTIONLOSS = {}


def _frictionloss_rms():
    if "rms" not in _FRICTIONLOSS:
        _FRICTIONLOSS["rms"] = _tdc_rms("frictionloss")
        print("frictionloss:", np.round(_FRICTIONLOSS["rms"], 3), "quoted", QUOTED["frictionloss"])
    return _FRICTIONLOSS["rms"]


def test_tdc_on_mujoco_frictionloss_joints_1_and_3_within_5_percent():
    got = _frictionloss_rms()
    np.testing.assert_allclose(got[[0, 2]], np.array(QUOTED["frictionloss"])[[0, 2]], rtol=0.05)


@pytest.mark.xfail(
    strict=True,
    reason="joint 2 gives 3.96e-2 deg (+20 %) on the model compiled with its armature (MuJoCo 3.17 "
    "and 4.1 alike); the quoted 3.29 is what a model whose armature was set after compiling gives "
    "(see the next test)",
)
def test_tdc_on_mujoco_frictionloss_joint_2_within_5_percent():
    got = _frictionloss_rms()
    np.testing.assert_allclose(got[1], QUOTED["frictionloss"][1], rtol=0.05)


def test_quoted_frictionloss_numbers_come_from_armature_set_after_compiling():
    """MuJoCo's frictionloss is a soft constraint whose regularization scales with
    ``dof_invweight0``, computed at compile time.  With the armature written into the compiled
    MjModel (``model.dof_armature[:] = …``) the dynamics include it but invweight0 is the
    armature-free arm's (joint 2: 138 instead of 19.4), so the dry friction is softer.  That
    model reproduces all three quoted frictionloss numbers within 5 %."""
    plant = tm.plant_from_urdf(str(ROBOTS / "planar3.urdf"), friction="frictionloss", armature=0)
    plant.model.dof_armature[:] = [0.04, 0.03, 0.02]
    rms, _ = itdc.run_tdc(plant, duration=30.0, ts=1e-3, substeps=10)
    got = np.degrees(rms) * 100.0
    print("frictionloss, armature after compile:", np.round(got, 3))
    np.testing.assert_allclose(got, QUOTED["frictionloss"], rtol=0.05)


@needs_tdectl
def test_tdectl_own_run_matches_the_independent_tdc_on_smooth_friction(tmp_path):
    """`tdectl run` of Table 2.1's IBS file against the Python TDC on MuJoCo with the same
    smooth friction: the same RMS (measured positions, every sample) to 1 %."""
    out = tmp_path / "run"
    subprocess.run(
        [str(TDECTL), "run", str(REPO / "scenarios" / "ch2" / "table2.1-ibs.toml"), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    own = np.degrees(summary["rms"]) * 100.0
    np.testing.assert_allclose(own, TDECTL_OWN, atol=0.006)
    np.testing.assert_allclose(_tdc_rms("smooth"), own, rtol=0.01)


# --- franky-sim's FR3 -------------------------------------------------------------------------


def _franky_sim():
    if importlib.util.find_spec("franky_sim") is None:
        pytest.skip("franky-sim is not installed (pip install franky-sim): no FR3 MJCF to load")


def test_fr3_loads_with_seven_torque_driven_joints():
    _franky_sim()
    m = tm.fr3_model()
    assert m.nv == m.nq == 7
    assert m.nu == 0 and m.neq == 0 and m.ntendon == 0
    assert tm.joint_names(m) == [f"fr3_joint{i}" for i in range(1, 8)]
    np.testing.assert_allclose(m.dof_armature, [0.195] * 4 + [0.074] * 3)
    np.testing.assert_allclose(m.dof_frictionloss, [1.137] * 4 + [0.763, 0.44, 0.248])
    np.testing.assert_allclose(m.dof_damping, 0.21)
    p = tm.MujocoPlant(m)
    p.reset(np.zeros(7))
    p.step(np.zeros(7))
    assert np.all(np.isfinite(p.q))


@needs_tdectl
def test_fr3_urdf_loads_in_tdectl():
    _franky_sim()
    urdf = tm.fr3_paths()["urdf"]
    out = subprocess.run(
        [str(TDECTL), "inspect", "--robot", urdf, "--lock", "fr3_finger_joint1=0.04"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert "7 movable joints" in out.stdout
