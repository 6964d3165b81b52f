"""Tests of the fault-injecting franky-sim fixture (fr3_server.Fr3Server), observed from the
client side with the tests' own pure-Python protocol client (fr3_wire.Fr3Wire).

Run: target/pyvenv/bin/python -m pytest -q -p no:cacheprovider python/tests/test_fr3_server.py
"""

from __future__ import annotations

import socket
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("franky_sim")
pytest.importorskip("mujoco")

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fr3_server import REFLEX_ERROR_INDEX, Fr3Server  # noqa: E402
from fr3_wire import (  # noqa: E402
    MOVE_REFLEX_ABORTED,
    MOVE_SUCCESS,
    ROBOT_MODE_IDLE,
    ROBOT_MODE_MOVE,
    ROBOT_MODE_REFLEX,
    STATE_SIZE,
    Fr3Wire,
    parse_state,
)

Q0 = (0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785)


# -- helpers ---------------------------------------------------------------------------------


def tau_for(message_id: int) -> tuple:
    """A small torque on joint 7 that names the state the command answers (mod 200)."""
    return (0.0,) * 6 + (((message_id % 200) - 100) * 1e-3,)


def answered(state) -> int:
    """The id of the state whose answer (tau_for) is in state.tau_J_d: the latest id below
    state.message_id with that residue mod 200."""
    r = int(round(state.tau_J_d[6] * 1000.0)) + 100
    m = state.message_id - 1
    return m - ((m - r) % 200)


def drain(c: Fr3Wire) -> None:
    c.udp.setblocking(False)
    try:
        while True:
            c.udp.recv(4096)
    except BlockingIOError:
        pass
    finally:
        c.udp.settimeout(c.timeout)


def torque_session(c: Fr3Wire) -> None:
    """Start torque mode on a fresh client, with the queued idle states discarded."""
    assert c.connect() == 10
    c.recv_state()
    c.start_torque()
    drain(c)


def lockstep(c: Fr3Wire, n: int, answer=lambda s: True, tau=tau_for, max_seconds: float = 4.0):
    """Receive n states (n ms of simulated time), answering each one where answer(s) with
    tau(id); returns {id: State}.  Bounded by max_seconds of wall time."""
    states = {}
    deadline = time.monotonic() + max_seconds
    while len(states) < n:
        assert time.monotonic() < deadline, f"only {len(states)} of {n} states in {max_seconds} s"
        s = c.recv_state()
        states[s.message_id] = s
        if answer(s):
            c.send_torque(s.message_id, tau(s.message_id))
    return states


@pytest.fixture
def check_thread():
    servers = []
    yield servers.append
    for srv in servers:
        assert srv.error is None, f"server thread died: {srv.error!r}"


# -- tests -----------------------------------------------------------------------------------


def test_connect_disconnect_reconnect(check_thread):
    q_init = (0.1, -0.3, 0.2, -2.0, 0.1, 1.8, 0.5)
    with Fr3Server(initial_q=q_init) as srv:
        check_thread(srv)
        assert srv.host.startswith("127.")
        np.testing.assert_allclose(srv.q(), q_init, atol=1e-4)
        with Fr3Wire(srv.host) as c:
            assert c.connect() == 10 and c.connect_status == 0
            states = [c.recv_state() for _ in range(20)]
        ids = [s.message_id for s in states]
        assert ids == list(range(ids[0], ids[0] + 20)), ids  # consecutive, none lost
        assert ids[0] <= 2  # franky-sim counts from 0 at Connect
        for s in states:
            assert s.robot_mode == ROBOT_MODE_IDLE
            assert not any(s.errors)
            np.testing.assert_allclose(s.q, q_init, atol=1e-3)
        # Disconnected: the server stops sending (its UDP socket is closed) ...
        time.sleep(0.05)
        n = srv.stats["states_sent"]
        time.sleep(0.05)
        assert srv.stats["states_sent"] == n
        # ... and accepts the next client, ids from 0 again.
        with Fr3Wire(srv.host) as c:
            assert c.connect() == 10
            assert c.recv_state().message_id <= 2


def test_two_servers_at_once(check_thread):
    with Fr3Server() as a, Fr3Server() as b:
        check_thread(a)
        check_thread(b)
        assert a.host != b.host
        with Fr3Wire(a.host) as ca, Fr3Wire(b.host) as cb:
            assert ca.connect() == 10 and cb.connect() == 10
            assert ca.recv_state().robot_mode == cb.recv_state().robot_mode == ROBOT_MODE_IDLE


def test_library_version_9(check_thread):
    with Fr3Server(library_version=9) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        assert c.connect(version=10) == 9
        assert c.connect_status == 0  # franky-sim leaves the version check to the client


def test_zero_torque_holds_the_arm(check_thread):
    with Fr3Server() as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        states = lockstep(c, 500, tau=lambda m: (0.0,) * 7)
        last = states[max(states)]
        assert last.robot_mode == ROBOT_MODE_MOVE and last.controller_mode == 2
        for s in states.values():
            assert np.max(np.abs(np.subtract(s.q, Q0))) < 3e-3, s.q
        # tau_J_d is the command (zero); tau_J is what was applied: command + gravity.
        assert last.tau_J_d == (0.0,) * 7
        assert abs(last.tau_J[1]) > 10.0 and abs(last.tau_J[3]) > 10.0
        assert c.finish(last_id=last.message_id) == MOVE_SUCCESS
        assert c.recv_state().robot_mode in (ROBOT_MODE_MOVE, ROBOT_MODE_IDLE)
        time.sleep(0.01)
        drain(c)
        assert c.recv_state().robot_mode == ROBOT_MODE_IDLE
        np.testing.assert_allclose(srv.q(), Q0, atol=3e-3)
        assert srv.stats["torque_mode_ticks"] >= 400


def test_drop_every_10(check_thread):
    with Fr3Server(drop_every=10) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        states = lockstep(c, 300)
        c.finish(last_id=max(states))
        st = srv.stats
        assert st["commands_dropped"] == len(srv.dropped_ids) >= 25
        assert 0.08 <= st["commands_dropped"] / st["commands_received"] <= 0.11, st
        dropped = set(srv.dropped_ids)
        first = min(states) + 2
        checked = 0
        for d in dropped:
            s = states.get(d + 1)
            if s is not None and d > first:
                # the dropped answer to state d is never applied: state d+1 shows an older one
                assert answered(s) < d, (d, answered(s))
                checked += 1
        assert checked >= 20
        # in lockstep the others are applied in the next tick (lag 1), unless this Python client
        # (sharing the GIL with the server thread) missed the tick: > 95 % idle, ~80 % loaded
        others = [s for m, s in states.items() if m > first and m - 1 not in dropped]
        lag1 = sum(answered(s) == s.message_id - 1 for s in others)
        assert lag1 >= 0.5 * len(others), (lag1, len(others))


def test_delay_every_3(check_thread):
    """The client answers only even states, so nothing else arrives in the tick after a
    delayed command: it shows in the state after next (one tick late), never in the next."""
    with Fr3Server(delay_every=3) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        states = lockstep(c, 400, answer=lambda s: s.message_id % 2 == 0)
        c.finish(last_id=max(states))
        st = srv.stats
        assert st["commands_delayed"] == len(srv.delayed_ids) >= 50
        assert st["commands_dropped"] == 0
        delayed = set(srv.delayed_ids)
        first = min(states) + 4
        late = on_time = checked = 0
        for d in delayed:
            s1, s2 = states.get(d + 1), states.get(d + 2)
            if d <= first or s1 is None or s2 is None:
                continue
            checked += 1
            assert answered(s1) != d  # never applied in the tick it arrived in
            late += answered(s2) == d
        prompt = [m for m in states if m % 2 == 0 and m > first and m not in delayed and m + 1 in states]
        on_time = sum(answered(states[m + 1]) == m for m in prompt)
        assert checked >= 40
        # applied one tick late (a dropped one would never show), and the others on time;
        # both unless this Python client missed a tick (> 95 % idle, less on a loaded machine)
        assert late >= 0.5 * checked, (late, checked)
        assert on_time >= 0.5 * len(prompt), (on_time, len(prompt))


def test_the_answer_wait_gives_a_slow_answer_its_tick(check_thread):
    """A client that answers each state 2 ms after it came (twice franky-sim's tick): with the
    fixture's answer wait its command is applied in the next tick; with franky-sim's own timing
    (answer_timeout=None) the next tick has already read the commands, and it shows late."""
    on_time = {}
    for timeout in (0.005, None):
        with Fr3Server(answer_timeout=timeout) as srv, Fr3Wire(srv.host) as c:
            check_thread(srv)
            torque_session(c)
            states, sent = {}, []
            for _ in range(150):
                s = c.recv_state()
                # The newest state, as a real client answers: one queued behind it would keep
                # this client a state behind for good.
                try:
                    while True:
                        states[s.message_id] = s
                        s = parse_state(*c.recv_datagram(timeout=0.0))
                except BlockingIOError:
                    pass
                states[s.message_id] = s
                time.sleep(0.002)
                c.send_torque(s.message_id, tau_for(s.message_id))
                sent.append(s.message_id)
            c.finish(last_id=max(states))
        ids = [m for m in sent[10:] if m + 1 in states]
        on_time[timeout] = sum(answered(states[m + 1]) == m for m in ids) / len(ids)
    # Loose: a stall of this Python client beyond 5 ms misses a tick even with the wait.
    assert on_time[0.005] >= 0.9, on_time
    assert on_time[None] <= 0.1, on_time


def test_stop_sending_after_0_2(check_thread):
    with Fr3Server(stop_sending_after=0.2) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        s = c.recv_state()
        t_first = time.monotonic()
        c.send_torque(s.message_id, tau_for(s.message_id))
        n_after, last = 0, s
        with pytest.raises(socket.timeout):
            deadline = t_first + 2.0
            while time.monotonic() < deadline:
                last = c.recv_state(timeout=0.15)
                n_after += 1
                c.send_torque(last.message_id, tau_for(last.message_id))
        t_gap = time.monotonic()
        # 0.2 s of simulated time = 200 ticks = 200 states after the first command
        assert 195 <= n_after <= 201, n_after
        assert 0.15 <= last.t - t_first <= 0.6
        assert t_gap - last.t >= 0.15
        ticks = srv.stats["torque_mode_ticks"]
        with pytest.raises(socket.timeout):  # still silent, still simulating
            c.recv_datagram(timeout=0.1)
        assert srv.stats["torque_mode_ticks"] > ticks + 50
        # commands are still handled: finishing is answered on TCP
        assert c.finish(last_id=last.message_id + 1) == MOVE_SUCCESS
        with pytest.raises(socket.timeout):
            c.recv_datagram(timeout=0.05)


def test_bad_packet_at_50(check_thread):
    with Fr3Server(bad_packet_at=50) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        s = c.recv_state()
        c.send_torque(s.message_id, tau_for(s.message_id))
        got = []  # (index after the first command, length, message id)
        for i in range(1, 151):
            data, _ = c.recv_datagram()
            mid = int.from_bytes(data[:8], "little")
            got.append((i, len(data), mid))
            if len(data) == STATE_SIZE:
                parse_state(data)
                c.send_torque(mid, tau_for(mid))
        c.finish(last_id=got[-1][2])
        bad = [g for g in got if g[1] != STATE_SIZE]
        assert len(bad) == 1, bad
        i, n, mid = bad[0]
        assert n == 100
        assert 48 <= i <= 52, i
        ids = [g[2] for g in got]
        assert ids == list(range(ids[0], ids[0] + len(ids)))  # it took a message id, in order
        assert srv.stats["bad_packets_sent"] == 1


def test_reflex_after_0_1(check_thread):
    with Fr3Server(reflex_after=0.1) as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        torque_session(c)
        t0 = time.monotonic()
        reflex = None
        while time.monotonic() - t0 < 2.0:
            s = c.recv_state()
            if s.robot_mode == ROBOT_MODE_REFLEX:
                reflex = s
                break
            assert s.robot_mode == ROBOT_MODE_MOVE
            c.send_torque(s.message_id, (0.0,) * 7)
        assert reflex is not None, "no kReflex state"
        assert 0.05 <= reflex.t - t0 <= 0.5
        flagged = [i for i, e in enumerate(reflex.errors) if e]
        assert flagged == [REFLEX_ERROR_INDEX]  # joint_velocity_violation
        assert [i for i, e in enumerate(reflex.reflex_reason) if e] == [REFLEX_ERROR_INDEX]
        assert 95 <= srv.stats["torque_mode_ticks"] <= 105
        assert c.move_status(timeout=1.0) == MOVE_REFLEX_ABORTED
        # the arm holds still and the reflex stays until automatic error recovery
        q1 = np.array(c.recv_state().q)
        time.sleep(0.1)
        drain(c)
        s = c.recv_state()
        assert s.robot_mode == ROBOT_MODE_REFLEX
        assert np.max(np.abs(np.array(s.q) - q1)) < 1e-3
        assert c.automatic_error_recovery() == 0
        time.sleep(0.01)
        drain(c)
        s = c.recv_state()
        assert s.robot_mode == ROBOT_MODE_IDLE and not any(s.errors)
        # one reflex only: a new torque motion runs and finishes
        c.start_torque()
        drain(c)
        states = lockstep(c, 150, tau=lambda m: (0.0,) * 7)
        assert all(s.robot_mode == ROBOT_MODE_MOVE for s in states.values())
        assert c.finish(last_id=max(states)) == MOVE_SUCCESS


def test_exit_is_quick_and_closes_the_connection(check_thread):
    srv = Fr3Server()
    with srv:
        check_thread(srv)
        c = Fr3Wire(srv.host)
        torque_session(c)
        lockstep(c, 50)
        t = time.monotonic()
    took = time.monotonic() - t
    try:
        assert took < 2.0
        assert not srv._server.async_thread.is_alive()
        c.tcp.settimeout(1.0)
        assert c.tcp.recv(1) == b""  # the server closed the client's TCP connection
    finally:
        c.close()


def test_tick_rate(check_thread):
    """The server's states per second of wall time, idle and in torque mode (printed; see the
    module docstring of fr3_server.py for the numbers on this machine)."""
    with Fr3Server() as srv, Fr3Wire(srv.host) as c:
        check_thread(srv)
        assert c.connect() == 10
        c.recv_state()
        n0, t0 = srv.stats["states_sent"], time.monotonic()
        time.sleep(0.5)
        idle = (srv.stats["states_sent"] - n0) / (time.monotonic() - t0)
        c.start_torque()
        drain(c)
        n0, t0 = srv.stats["states_sent"], time.monotonic()
        lockstep(c, 500, tau=lambda m: (0.0,) * 7)
        torque = (srv.stats["states_sent"] - n0) / (time.monotonic() - t0)
        print(f"\nfranky-sim tick rate: idle {idle:.0f} states/s, torque mode {torque:.0f} states/s")
        c.finish()
        # loose: a busy machine (the other core compiling) slows it to ~750/s
        assert 300 <= idle <= 1050 and 300 <= torque <= 1050, (idle, torque)
