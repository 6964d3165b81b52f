"""tdectl controllers closing the loop on MuJoCo (tdectl.mujoco.closed_loop) instead of tdectl's
plant. Bounds from the runs of docs/python-mujoco.md, with a margin. ~30 s."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import tdectl
import tdectl.mujoco as tm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def path(p):
    return os.path.join(ROOT, p)


def test_table21_aismc_on_mujoco_tracks_as_on_tdectl_plant():
    sc = path("scenarios/ch2/table2.1-aismc.toml")
    s, log = tdectl.run(sc, set={"duration": 10.0})
    smooth = tm.closed_loop(sc, duration=10.0, friction="smooth")
    dry = tm.closed_loop(sc, duration=10.0, friction="frictionloss", record=False)
    assert s["status"] == smooth["status"] == dry["status"] == "ok"
    ref = np.array(s["rms"])
    # The same friction law: the same RMS within 3 % (measured ≤ 1 %, 30 s: 0.1 %).
    np.testing.assert_allclose(smooth["rms"], ref, rtol=0.03)
    # MuJoCo's constraint friction: joint 2 lower (measured 0.00163 vs 0.00212 deg over 30 s).
    assert np.all(np.array(dry["rms"]) < 1.2 * ref) and np.all(np.array(dry["rms"]) > 0.5 * ref)
    np.testing.assert_allclose(smooth["torque_rms"], tm.tdectl_torque_rms(log, 3), rtol=0.01)
    assert all(v["max_excess"] == 0.0 for v in smooth["violations"].values())
    # The log: true q and the measured error, as many rows as periods.
    assert smooth["q"].shape == (10000, 3) and smooth["error"].shape == (10000, 3)
    assert np.degrees(np.abs(smooth["error"][1000:]).max()) < 0.02


def test_iiwa14_himpc_hierarchy_tracks_its_tcp_on_mujoco():
    sc = path("scenarios/mujoco/iiwa14-himpc-tasks.toml")
    s, _ = tdectl.run(sc)
    r = tm.closed_loop(sc, friction="frictionloss", record=False)
    assert s["status"] == r["status"] == "ok"
    assert r["coordinates"] == s["coordinates"]
    rms = np.array(r["rms"])
    # TCP x, y, z, m: measured 3.2e-4, 2.5e-3, 3.1e-4 (tdectl's plant the same to 3 digits).
    assert np.all(rms[:3] < [1e-3, 5e-3, 1e-3]), rms[:3]
    np.testing.assert_allclose(rms[:3], s["rms"][:3], rtol=0.1)
    # Orientation, rad: measured 8.4e-3, 3.9e-3, 5.3e-3.
    assert np.all(rms[3:6] < 2e-2), rms[3:6]


def test_task_errors_equal_tdectl_summary_with_the_same_friction_law():
    # The smooth law on MuJoCo is tdectl's plant's: the task RMS computed here from MuJoCo's state
    # equals the summary's (task errors as record.rs: target − position, log(R_d Rᵀ), target − q).
    sc = path("scenarios/mujoco/iiwa14-himpc-tasks.toml")
    s, _ = tdectl.run(sc, set={"duration": 1.0})
    r = tm.closed_loop(sc, duration=1.0, friction="smooth", record=False)
    np.testing.assert_allclose(r["rms"], s["rms"], rtol=2e-3, atol=1e-9)
    np.testing.assert_allclose(r["rms_true"], s["rms_true"], rtol=2e-3, atol=1e-9)


@pytest.fixture(scope="module")
def fr3_dir(tmp_path_factory):
    try:
        tm.fr3_paths()
    except ImportError:
        pytest.skip("franky-sim is not installed")
    return str(tmp_path_factory.mktemp("fr3"))


def test_fr3_aismc_tracks_on_franky_sims_mjcf(fr3_dir):
    # M̄ covering the MJCF's armature (0.195/0.074 kg·m², absent from the URDF): tracks.
    sc = tm.fr3_scenario("aismc-joint-mjcf", fr3_dir, duration=3.0)
    r = tm.closed_loop(sc, plant=tm.fr3_plant(), record=False)
    assert r["status"] == "ok", r["status_detail"]
    rms = np.degrees(r["rms"])
    # Measured over 10 s: 0.0024–0.019 deg.
    assert np.all(rms < 0.06), rms
    assert all(v["max_excess"] == 0.0 for v in r["violations"].values()), r["violations"]


def test_fr3_aismc_with_the_urdfs_inertia_alone_leaves_the_mjcf_unstable(fr3_dir):
    # M̄ suggested from the URDF (M̄₇ = 5.4e-4 kg·m² against the MJCF's 0.074 of armature on joint 7):
    # ok on tdectl's plant of the URDF, on MuJoCo joint 7 runs away (measured: diverged at 7.34 s).
    sc = tm.fr3_scenario("aismc-joint", fr3_dir, duration=8.0)
    r = tm.closed_loop(sc, plant=tm.fr3_plant(), record=False)
    assert r["status"] in ("diverged", "limits_violated"), r["status"]
    assert r["rms"][6] > 10 * r["rms"][0]


def test_fr3_himpc_hierarchy_tracks_its_tcp_on_franky_sims_mjcf(fr3_dir):
    sc = tm.fr3_scenario("himpc-tasks", fr3_dir, duration=3.0)
    r = tm.closed_loop(sc, plant=tm.fr3_plant(), record=False)
    assert r["status"] == "ok", r["status_detail"]
    rms = np.array(r["rms"])
    # TCP x, y, z, m: measured 4.8e-5, 7.8e-5, 4.9e-5; orientation ≤ 3.3e-3 rad; posture 2e-4 rad.
    assert np.all(rms[:3] < 3e-4), rms[:3]
    assert np.all(rms[3:6] < 1e-2), rms[3:6]
    assert rms[6] < 1e-3


def test_example_runs():
    out = subprocess.run(
        [sys.executable, path("python/examples/mujoco_loop.py")], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    vals = [float(x) for x in out.stdout.split("[")[1].split("]")[0].split()]
    assert len(vals) == 3 and all(v < 0.01 for v in vals), out.stdout
