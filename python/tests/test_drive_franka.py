"""`tdectl drive` on franky-sim's FR3 over the Franka network protocol, on loopback: AISMC and
HIMPC for 10 s each, and the faults the loop must handle (the server falls silent, commands
dropped or late, a malformed packet, a reflex), through the Python entry `tdectl.drive` (the
release build; the GIL released, so the simulator in this process keeps its pace). Each test
is bounded: the runs end by themselves, and a stuck server or client fails the test by the
socket timeouts within seconds."""

import os
import sys

import numpy as np
import pytest

pytest.importorskip("franky_sim")

import tdectl  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from fr3_server import Fr3Server  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
AISMC = os.path.join(ROOT, "scenarios", "fr3", "aismc-joint.toml")
HIMPC = os.path.join(ROOT, "scenarios", "fr3", "himpc-tasks.toml")
READY = [0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4]


def drive(server, scenario, out, **kw):
    return tdectl.drive(scenario, server.host, str(out), **kw)


# The runs share two cores with the simulator's Python thread. The fixture waits for each answer
# (Fr3Server's answer_timeout, 5 ms), so a command is missed only when the client answers later
# than that; without the wait a tick of the simulator that ran long made the client miss whole
# stretches it answered in time (468 and 79 of 10 000 HIMPC cycles in two runs at load 2-5,
# against 0 and 0 with it). The whole process also stalls now and then on this VM, up to ~100 ms
# (seen inside MuJoCo's step, with no garbage collection running), which the 20 ms watchdog
# would take for a silent robot: the runs allow 250 ms (STALLS), the watchdog's own test too.
STALLS = {"state_timeout_ms": 250.0}
LOADED = {"max_missed_commands": 100, **STALLS}


def assert_misses_accounted(d):
    """The commands the robot did not apply are counted, a run that finished had no run of them
    longer than it tolerates, and with the fixture's answer wait they are rare: each is an answer
    later than 5 ms (0 in most runs here)."""
    assert 0 <= d["commands_not_applied"] <= d["states"], d
    assert d["max_consecutive_not_applied"] <= LOADED["max_missed_commands"], d
    assert d["max_consecutive_not_applied"] <= d["commands_not_applied"], d
    assert d["commands_not_applied"] <= 0.01 * d["states"], d
    assert d["max_consecutive_not_applied"] <= 5, d


def test_aismc_tracks_a_joint_sinusoid_for_10_s(tmp_path):
    with Fr3Server(initial_q=READY) as srv:
        s = drive(srv, AISMC, tmp_path / "aismc", **LOADED)
        assert srv.error is None
    assert s["status"] == "ok", s["status_detail"]
    assert s["simulated_time"] == pytest.approx(10.0, abs=2e-3)
    d = s["drive"]
    assert d["stop"] == "finished"
    assert d["states"] >= 9990 and d["server_version"] == 10
    # Tracking: 1e-4 rad RMS measured here; a factor 10 of headroom for a loaded machine.
    assert max(s["rms"]) < 1e-3, s["rms"]
    assert max(s["max_abs"]) < 5e-3, s["max_abs"]
    assert s["max_torque_ratio"] <= 1.0 and s["torque_finite"]
    assert_misses_accounted(d)
    assert os.path.exists(tmp_path / "aismc" / "summary.json")
    assert os.path.exists(tmp_path / "aismc" / "log.csv")


def test_himpc_tracks_tcp_position_orientation_and_posture_for_10_s(tmp_path):
    with Fr3Server(initial_q=READY) as srv:
        s = drive(srv, HIMPC, tmp_path / "himpc", **LOADED)
        assert srv.error is None
    assert s["status"] == "ok", s["status_detail"]
    d = s["drive"]
    assert d["stop"] == "finished"
    rms = dict(zip(s["coordinates"], s["rms"]))
    # TCP position ~1e-4 m, orientation ~5e-3 rad, posture ~3e-4 rad RMS measured here.
    assert max(rms[f"tcp.{a}"] for a in "xyz") < 1e-3, rms
    assert max(rms[f"tcp_rot.o{a}"] for a in "xyz") < 3e-2, rms
    assert rms["posture.q0"] < 5e-3, rms
    assert s["qp"]["fallback_steps"] == 0
    # A late HIMPC step (the 1 ms budget on a loaded 2-core machine) leaves the robot on the
    # previous command: counted.
    assert_misses_accounted(d)


def test_a_silent_server_ends_the_run_by_the_watchdog(tmp_path):
    with Fr3Server(initial_q=READY, stop_sending_after=0.5) as srv:
        s = drive(srv, AISMC, tmp_path / "silent", set={"duration": 3.0}, **STALLS)
    assert s["status"].startswith("failed"), s["status"]
    assert "watchdog" in s["drive"]["stop"] and "stopped sending" in s["drive"]["stop"]
    assert "StopMove sent" in s["drive"]["stop"]
    assert s["simulated_time"] == pytest.approx(0.5, abs=0.05)


def test_dropped_and_late_commands_are_counted_and_bounded(tmp_path):
    with Fr3Server(initial_q=READY, drop_every=50, delay_every=73) as srv:
        s = drive(srv, AISMC, tmp_path / "drops", set={"duration": 2.0}, **STALLS)
        dropped, delayed = srv.stats["commands_dropped"], srv.stats["commands_delayed"]
    assert s["status"] == "ok", s["status_detail"]
    d = s["drive"]
    assert dropped >= 35 and delayed >= 25
    # Every injected drop or delay shows as a state whose tau_J_d is not the command sent.
    assert d["commands_not_applied"] >= dropped + delayed - 5, (d, dropped, delayed)
    assert d["max_consecutive_not_applied"] <= 3
    assert max(s["rms"]) < 1e-3


def test_too_many_missed_commands_end_the_run(tmp_path):
    with Fr3Server(initial_q=READY, drop_every=1) as srv:
        s = drive(srv, AISMC, tmp_path / "alldrop", set={"duration": 2.0}, max_missed_commands=5)
    assert s["status"].startswith("failed")
    assert "6 consecutive commands did not reach the robot" in s["drive"]["stop"]


def test_a_malformed_packet_is_an_error_not_a_panic(tmp_path):
    with Fr3Server(initial_q=READY, bad_packet_at=300) as srv:
        s = drive(srv, AISMC, tmp_path / "bad", set={"duration": 2.0}, **STALLS)
    assert s["status"].startswith("failed")
    assert "100 bytes" in s["drive"]["stop"] and "1377" in s["drive"]["stop"]
    assert s["simulated_time"] == pytest.approx(0.3, abs=0.05)


def test_a_reflex_ends_the_run_naming_its_reason(tmp_path):
    with Fr3Server(initial_q=READY, reflex_after=0.4) as srv:
        s = drive(srv, AISMC, tmp_path / "reflex", set={"duration": 2.0}, **STALLS)
    assert s["status"].startswith("failed")
    assert "joint_velocity_violation" in s["drive"]["stop"], s["drive"]["stop"]


def test_the_start_is_refused_away_from_the_scenarios_start_or_at_another_version(tmp_path):
    with Fr3Server() as srv:  # franky-sim's own start, q2 = 0: 0.785 rad from the scenario's
        with pytest.raises(RuntimeError, match=r"refused to start: joint 1 is at .*apart \(more than --start-tolerance"):
            drive(srv, AISMC, tmp_path / "away")
    assert not os.path.exists(tmp_path / "away" / "summary.json")
    with Fr3Server(initial_q=READY, library_version=9) as srv:
        with pytest.raises(RuntimeError, match="version 9; tdectl implements version 10"):
            drive(srv, AISMC, tmp_path / "v9")


def test_bad_drive_settings_are_value_errors_naming_the_option(tmp_path):
    with pytest.raises(ValueError, match="--ramp-time"):
        tdectl.drive(AISMC, "127.0.0.1", str(tmp_path / "x"), ramp_time=0.0)
    with pytest.raises(ValueError, match="velocity"):
        tdectl.drive(AISMC, "127.0.0.1", str(tmp_path / "x"), velocity="fast")


def test_probe_connects_reports_and_disconnects():
    import subprocess

    exe = os.path.join(ROOT, "target", "debug", "tdectl")
    with Fr3Server(initial_q=READY) as srv:
        p = subprocess.run([exe, "drive", "--probe", "--franka", srv.host], capture_output=True, text=True, timeout=30)
        assert p.returncode == 0, p.stderr
        assert "research-interface version 10" in p.stdout and "mode Idle" in p.stdout, p.stdout
        line = next(ln for ln in p.stdout.splitlines() if ln.strip().startswith("q = ["))
        q = [float(x) for x in line.split("[")[1].split("]")[0].split(",")]
        assert np.allclose(q, READY, atol=1e-3), line
        # Disconnected: a second client is served at once.
        p = subprocess.run([exe, "drive", "--probe", "--franka", srv.host], capture_output=True, text=True, timeout=30)
        assert p.returncode == 0, p.stderr
        assert srv.error is None
