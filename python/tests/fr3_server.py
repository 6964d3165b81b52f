"""A franky-sim FR3 (MuJoCo, headless) serving the libfranka wire protocol on loopback, in this
process, with fault injection: the test fixture for a libfranka-protocol client (`tdectl drive
SCENARIO --franka HOST`).

    with Fr3Server(drop_every=10) as srv:
        run_client(srv.host)            # TCP 1337 on srv.host, UDP as the protocol says
        print(srv.stats, srv.q())

franky-sim (PyPI `franky-sim`, 1.0.4) is used as installed, never edited: the faults are
injected by subclassing its `FrankaRobotServer` (`_handle_udp_command`, `_pre_process_commands`,
`_post_process_commands`, `send_state`, `_get_state_bytes`, `robot_state`, `library_version`,
`_reset_state`) and its `SimulationServer` (`init`, to build the subclass; `run_once`, for the
answer wait below; `_run_loop`, to keep an exception of the server thread for
`Fr3Server.error`).  Private attributes of franky-sim are read through their name-mangled
names, each marked where used: `_FrankaRobotServer__control_mode` (whether the server is in
torque mode), `_FrankaServer__command_class_map` (to put a reflex-clearing
AutomaticErrorRecovery in it) and `_FrankaServer__udp_socket`, `_FrankaServer__tcp_socket`,
`_FrankaServer__udp_receiver` and `_FrankaServer__message_id` (to wait for the client's answer).

Tick: franky-sim's `run_once` processes TCP and then all queued UDP commands, applies the
newest command as torque (plus gravity), steps MuJoCo 1 ms, and sends one state, then sleeps for
the rest of the millisecond.  So a command answering state n is applied in tick n+1 and shows as
`tau_J_d` in state n+1 (if it arrived before tick n+1 began); a later one is overwritten by the
next one when both arrive in the same tick.

Answer wait (`answer_timeout`, default 5 ms): a real FR3 runs its 1 kHz cycle on a real-time
machine, so a client that answers within the cycle always makes the next one. franky-sim's tick
here is a Python thread on a shared machine: a tick that ran long (scheduling, the GIL) leaves
less than the rest of the millisecond before the next one reads the commands, and a 1 kHz
client then misses whole stretches of ticks that it answered in time (measured: 1198 of 9994
HIMPC commands at ~150 us per answer in one full test run, runs of up to 101 ticks). So after
sending a state in torque mode the server waits, besides the rest of its millisecond, until
that state's answer (a command with its message id or a later one) or a TCP message has
arrived, or `answer_timeout` has passed, before the next tick reads them. A command the fixture
drops or delays is still one that arrived; a client slower than `answer_timeout` is still late.
How fast the client answered is the drive's `response_us`, not a count of misses.
`answer_timeout=None` keeps franky-sim's own timing.

Faults (all off by default; "torque mode" = after Move(controller 2 external, motion generator 4
none) was answered kMotionStarted, until the motion ends; ticks are 1 ms of simulated time):

- `stop_sending_after=s`: from s seconds of simulated time after the first torque-mode UDP
  command with a non-zero message id, no more state packets are sent, ever (the simulation and
  the handling of TCP and UDP commands go on; a finishing command is still answered by Move
  kSuccess on TCP).  The message id does not advance while silent.
- `drop_every=k`: the k-th, 2k-th, ... UDP command received in torque mode is discarded (its
  message id is appended to `Fr3Server.dropped_ids`).  It is never applied.
- `delay_every=k`: the k-th, 2k-th, ... UDP command received in torque mode is held back and
  handled at the start of the next tick, before the commands received in that tick (ids in
  `Fr3Server.delayed_ids`).  If the client sends its next command in time, that one overrides
  the late one, as on a real network where the late packet and the next arrive together.
- `bad_packet_at=n`: the n-th state packet (1-based) sent after the first torque-mode command
  is cut to 100 bytes (its 8-byte message id intact, 92 bytes of the 1369-byte state), once.
  It consumes a message id: the next good packet has the next id.
- `reflex_after=s`: once, when the server has been s seconds (cumulative simulated ticks) in
  torque mode: the motion is stopped (franky-sim's position hold at the current q_d), states
  report robot_mode kReflex (4) with error index 3, `joint_velocity_violation` (the 4th of the
  41 flags in libfranka's include/franka/errors.h order: joint_position_limits_violation,
  cartesian_position_limits_violation, self_collision_avoidance_violation,
  joint_velocity_violation, ...) set in both `errors` (libfranka's current_errors) and
  `reflex_reason` (libfranka's last_motion_errors), and at the start of the next tick the Move
  gets status kReflexAborted (8) on TCP (so the first kReflex state is sent before the TCP
  reply).  The reflex stays latched until AutomaticErrorRecovery (command 10, answered 0) or a
  new connection; a Move while it is latched is answered kAborted (11).
- `library_version=v`: the version in the Connect reply (status is kSuccess regardless, as
  franky-sim does not check the client's version; the client must).

`stats` (a copy, taken under a lock): states_sent (good and truncated), commands_received (all
UDP commands, also outside torque mode and with id 0), commands_dropped, commands_delayed,
torque_mode_ticks, bad_packets_sent.

Measured tick rate on this machine (2 cores, Python 3.11, franky-sim 1.0.4, MuJoCo), states per
second of wall time with `realtime=True`, one server, 1 s windows:
  otherwise idle machine:  idle (connected, no motion) ~935/s; torque mode with the Python test
                           client answering every state ~930/s; gaps between states: median
                           1.07 ms, p99 1.2 ms, max 2-4 ms.
  both cores busy (two     idle ~900/s; torque mode ~810/s; gaps median 1.06 ms, p99 4.9 ms,
  spinning processes):     max 6 ms.
A tick's work is ~0.35 ms (no client); `run_once` then sleeps to 1 ms and time.sleep overshoots
by ~70 us, so the server runs at ~935 Hz, not 1 kHz, and a client driven by its states sees
~7 % fewer ticks per wall second than a real FR3.  Simulated time is ticks x 1 ms: "s seconds
of simulated time" above is ~1.07 s (idle) to ~1.25 s (loaded) of wall time per second.
`test_tick_rate` in test_fr3_server.py prints the rates again.

franky-sim behaviour a client should know (1.0.4, read from its sources and checked here):
- State message ids restart at 0 at every Connect and go up by one per state; a command with
  message id 0 is ignored (so the answer to the very first state is ignored).  A command's id
  is not compared with the states' ids otherwise: any id > 0 is applied, stale or not.
- Each tick all queued UDP commands are handled in arrival order and the last one wins.
- `tau_J_d` in the state is the commanded torque (clipped to +-87/+-12 Nm); `tau_J` is what was
  applied: command + gravity (pinocchio's g(q) of franky-sim's URDF with a 0.73 kg hand), i.e.
  the server adds gravity compensation as a real FR3 does.  `tau_ext_hat_filtered` equals
  `tau_J` (not ~0 as on a real arm); control_command_success_rate is always 1.0.
- Its UDP command receiver (franka_server.NonBlockingReceiver) treats the datagrams as a byte
  stream: each recv()'d datagram is appended to a buffer that is cut in 371-byte pieces.  One
  datagram of another size shifts the framing for the rest of the connection and the misparsed
  commands are applied silently (here: a 100-byte datagram, then 0.5 Nm commands were applied
  as 0 Nm).  A client must send exactly 371 bytes per command.
- Move replies: kMotionStarted (1) at once; the end status when a command with
  torque_command_finished or motion_generation_finished (libfranka's finishMotion sets the
  latter, and repeats it on every state until the motion has ended) arrives: kSuccess (0).
  On disconnect the server closes its UDP socket and stops sending; in IDLE it holds q with a
  PD (kp 4500..2000) around the q at connect / at the end of the last motion.
"""

from __future__ import annotations

import select
import threading
import time
from typing import Optional, Sequence

import numpy as np
from franky_sim import DEFAULT_INITIAL_JOINT_POS, FrankaRobotServer, SimulationServer
from franky_sim.franka_robot_protocol import (
    AutomaticErrorRecoveryCommand,
    AutomaticErrorRecoveryStatus,
    BaseCommand,
    MoveStatus,
    RobotCommand,
    RobotMode,
)
from franky_sim.franka_robot_server import ControlMode
from franky_sim.mujoco_simulator import MujocoSimulator

#: Index and libfranka name of the error flag a reflex sets.
REFLEX_ERROR_INDEX = 3
REFLEX_ERROR_NAME = "joint_velocity_violation"
N_ERRORS = 41
BAD_PACKET_SIZE = 100
TICK = 0.001

_STAT_KEYS = (
    "states_sent",
    "commands_received",
    "commands_dropped",
    "commands_delayed",
    "torque_mode_ticks",
    "bad_packets_sent",
)


class _RecoveringAER(AutomaticErrorRecoveryCommand):
    """AutomaticErrorRecovery that also clears the injected reflex."""

    def handle(self, server):
        if isinstance(server, _FaultyRobotServer):
            server._clear_reflex()
        self.reply(AutomaticErrorRecoveryStatus.kSuccess)


class _FaultyRobotServer(FrankaRobotServer):
    """franky-sim's robot server with the faults of `Fr3Server` injected."""

    def __init__(self, robot, hostname_candidates, owner: "Fr3Server"):
        # Set before super().__init__: franky-sim may call our overrides from there on.
        self._fx = owner
        self._fx_tick = 0
        self._fx_first_cmd_tick: Optional[int] = None
        self._fx_torque_cmds = 0
        self._fx_held: Optional[bytes] = None
        self._fx_sent_after_first = 0
        self._fx_truncate_next = False
        self._fx_bad_sent = False
        self._fx_silent = False
        self._fx_reflex = False
        self._fx_reflex_fired = False
        self._fx_reflex_reply_id = 0
        self._fx_awaiting = False
        super().__init__(robot, hostname_candidates)
        # Name-mangled private of franky_sim.franka_server.FrankaServer: its command table.
        self._FrankaServer__command_class_map[RobotCommand.kAutomaticErrorRecovery] = _RecoveringAER

    # -- helpers -------------------------------------------------------------------------------

    def _in_torque_mode(self) -> bool:
        # Name-mangled private of franky_sim.franka_robot_server.FrankaRobotServer.
        return self._FrankaRobotServer__control_mode is ControlMode.TORQUE

    def _clear_reflex(self):
        self._fx_reflex = False

    # -- franky-sim overrides ------------------------------------------------------------------

    @property
    def library_version(self):
        return self._fx.library_version

    def _reset_state(self):
        super()._reset_state()
        self._fx_held = None
        self._fx_reflex = False
        self._fx_reflex_reply_id = 0

    def start_motion(self, controller_mode, motion_generator_mode, motion_id):
        if self._fx_reflex:
            raise RuntimeError("reflex active: automatic error recovery needed")  # -> kAborted
        super().start_motion(controller_mode, motion_generator_mode, motion_id)

    def _pre_process_commands(self):
        super()._pre_process_commands()
        self._fx_tick += 1
        if self._fx_reflex_reply_id:
            BaseCommand.send_response(
                self._tcp_socket, RobotCommand.kMove, self._fx_reflex_reply_id, MoveStatus.kReflexAborted
            )
            self._fx_reflex_reply_id = 0
        if self._fx_held is not None:
            held, self._fx_held = self._fx_held, None
            super()._handle_udp_command(held)

    def _handle_udp_command(self, command_data: bytes):
        fx = self._fx
        fx._bump("commands_received")
        if self._in_torque_mode():
            message_id = int.from_bytes(command_data[:8], "little")
            if self._fx_first_cmd_tick is None and message_id > 0:
                self._fx_first_cmd_tick = self._fx_tick
            self._fx_torque_cmds += 1
            n = self._fx_torque_cmds
            if fx.drop_every and n % fx.drop_every == 0:
                fx._bump("commands_dropped")
                fx.dropped_ids.append(message_id)
                return
            if fx.delay_every and n % fx.delay_every == 0:
                fx._bump("commands_delayed")
                fx.delayed_ids.append(message_id)
                if self._fx_held is not None:  # only with delay_every=1 and two in one tick
                    super()._handle_udp_command(self._fx_held)
                self._fx_held = command_data
                return
        super()._handle_udp_command(command_data)

    def _post_process_commands(self):
        if self._in_torque_mode():
            ticks = self._fx._bump("torque_mode_ticks")
            ra = self._fx.reflex_after
            if ra is not None and not self._fx_reflex_fired and ticks * TICK >= ra - 1e-9:
                self._fx_reflex_fired = True
                self._fx_reflex = True
                self._fx_reflex_reply_id = self.current_motion_id
                self.stop_motion(send_preemption_signal=False)
                self.reset_current_motion_id()
        super()._post_process_commands()

    @property
    def robot_state(self):
        state = super().robot_state
        if self._fx_reflex:
            flags = tuple(i == REFLEX_ERROR_INDEX for i in range(N_ERRORS))
            state = state.replace(robot_mode=RobotMode.kReflex, errors=flags, reflex_reason=flags)
        return state

    def send_state(self):
        fx = self._fx
        fx._set_q(self.robot.inner_state.q)
        if not self.udp_connected:
            return super().send_state()  # sends nothing but the gripper's
        if self._fx_first_cmd_tick is not None:
            if not self._fx_silent and fx.stop_sending_after is not None:
                if (self._fx_tick - self._fx_first_cmd_tick) * TICK >= fx.stop_sending_after - 1e-9:
                    self._fx_silent = True
            if self._fx_silent:
                if self.gripper_server is not None:
                    self.gripper_server.send_state()
                return
            self._fx_sent_after_first += 1
            if not self._fx_bad_sent and fx.bad_packet_at == self._fx_sent_after_first:
                self._fx_truncate_next = True
        super().send_state()
        fx._bump("states_sent")
        self._fx_awaiting = self._in_torque_mode()

    def wait_for_answer(self, timeout: float) -> None:
        """After a torque-mode state: until its answer (a command with its message id or a
        later one) or a TCP message has arrived, at most `timeout` seconds (see the module
        docstring). The datagrams read meanwhile go into franky-sim's own receive buffer, in
        order, so that the next tick handles them as if they had waited in the socket; an older
        answer among them does not end the wait, or a client one state behind would stay so."""
        if not self._fx_awaiting:
            return
        self._fx_awaiting = False
        # Name-mangled privates of franky_sim.franka_server.FrankaServer: its client sockets,
        # its UDP receive buffer and the id the next state will carry.
        udp, tcp = self._FrankaServer__udp_socket, self._FrankaServer__tcp_socket
        if udp is None:
            return
        receiver = self._FrankaServer__udp_receiver
        state_id = self._FrankaServer__message_id - 1
        socks = [udp] + ([tcp] if tcp is not None else [])
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            readable, _, _ = select.select(socks, [], [], left)
            if not readable or tcp in readable:
                return
            try:
                chunk = udp.recv(65536)
            except BlockingIOError:
                continue
            receiver.buffer.extend(chunk)
            if len(chunk) >= 8 and int.from_bytes(chunk[:8], "little") >= state_id:
                return

    def _get_state_bytes(self):
        data = super()._get_state_bytes()
        if self._fx_truncate_next:
            self._fx_truncate_next = False
            self._fx_bad_sent = True
            self._fx._bump("bad_packets_sent")
            return data[: BAD_PACKET_SIZE - 8]
        return data


class _SimulationServer(SimulationServer):
    def __init__(self, sim, owner: "Fr3Server"):
        super().__init__(sim)
        self._owner = owner

    def init(self) -> None:
        # As SimulationServer.init, with the faulty robot server.
        for robot in self.sim.robots:
            rs = _FaultyRobotServer(robot, self._remaining_hostname_candidates, self._owner)
            rs.init()
            self.robot_servers.append(rs)
        self.sim.start()

    def run_once(self, realtime=True):
        # As SimulationServer.run_once, with the answer wait between the state and the sleep.
        start_time = time.time()
        for rs in self.robot_servers:
            rs.process_commands()
        self.sim.step()
        for rs in self.robot_servers:
            rs.send_state()
        timeout = self._owner.answer_timeout
        if timeout is not None:
            for rs in self.robot_servers:
                rs.wait_for_answer(timeout)
        time.sleep(max(0.0, 0.001 * float(realtime) - (time.time() - start_time)))

    def _run_loop(self, realtime):
        try:
            super()._run_loop(realtime)
        except BaseException as e:  # keep it for the test; the loop is over
            self._owner.error = e
            self.running = False


class Fr3Server:
    """franky-sim's MuJoCo FR3, served on a free 127.x.y.z (port 1337) from a background thread,
    with fault injection.  Use as a context manager; see the module docstring."""

    def __init__(
        self,
        *,
        initial_q: Sequence[float] = DEFAULT_INITIAL_JOINT_POS,
        stop_sending_after: Optional[float] = None,
        drop_every: Optional[int] = None,
        delay_every: Optional[int] = None,
        bad_packet_at: Optional[int] = None,
        reflex_after: Optional[float] = None,
        library_version: int = 10,
        realtime: float = True,
        answer_timeout: Optional[float] = 0.005,
    ):
        if len(initial_q) != 7:
            raise ValueError("initial_q needs 7 joint positions")
        for name, k in (("drop_every", drop_every), ("delay_every", delay_every), ("bad_packet_at", bad_packet_at)):
            if k is not None and k < 1:
                raise ValueError(f"{name} must be >= 1 or None")
        self.initial_q = tuple(float(x) for x in initial_q)
        self.stop_sending_after = stop_sending_after
        self.drop_every = drop_every
        self.delay_every = delay_every
        self.bad_packet_at = bad_packet_at
        self.reflex_after = reflex_after
        self.library_version = int(library_version)
        self.realtime = realtime
        if answer_timeout is not None and not answer_timeout > 0:
            raise ValueError("answer_timeout must be > 0 or None")
        self.answer_timeout = answer_timeout
        #: message ids of the commands dropped / delayed (appended by the server thread).
        self.dropped_ids: list[int] = []
        self.delayed_ids: list[int] = []
        #: an exception that ended the server thread, if any.
        self.error: Optional[BaseException] = None
        self._lock = threading.Lock()
        self._stats = {k: 0 for k in _STAT_KEYS}
        self._q = np.array(self.initial_q)
        self._sim: Optional[MujocoSimulator] = None
        self._server: Optional[_SimulationServer] = None

    # -- called from the server thread ---------------------------------------------------------

    def _bump(self, key: str) -> int:
        with self._lock:
            self._stats[key] += 1
            return self._stats[key]

    def _set_q(self, q):
        q = np.array(q, dtype=float)
        with self._lock:
            self._q = q

    # -- public --------------------------------------------------------------------------------

    @property
    def host(self) -> str:
        return self._server.robot_servers[0].hostname

    @property
    def stats(self) -> dict:
        with self._lock:
            return dict(self._stats)

    def q(self) -> np.ndarray:
        """The joint positions after the last simulated tick."""
        with self._lock:
            return self._q.copy()

    @property
    def robot_server(self) -> _FaultyRobotServer:
        return self._server.robot_servers[0]

    def __enter__(self) -> "Fr3Server":
        sim = MujocoSimulator()
        sim.init()
        self._sim = sim
        try:
            sim.add_robot(initial_q=self.initial_q)
            server = _SimulationServer(sim, self)
            self._server = server
            server.init()
            self._set_q(sim.robots[0].inner_state.q)
            server.run_async(realtime=self.realtime)
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()

    def close(self, timeout: float = 1.5) -> None:
        """Stop the thread and close every socket (listening, client TCP, UDP; robot and gripper)."""
        server = self._server
        if server is not None:
            server.running = False
            t = server.async_thread
            if t is not None and t.is_alive() and t is not threading.current_thread():
                t.join(timeout)
            for rs in server.robot_servers:
                servers = [rs] + ([rs.gripper_server] if rs.gripper_server is not None else [])
                for s in servers:
                    try:
                        s.reset_state()  # closes the client's TCP and the UDP socket
                    except Exception:
                        pass
                    try:
                        s.cleanup()  # closes the listening socket
                    except Exception:
                        pass
        sim, self._sim = self._sim, None
        if sim is not None and sim.is_initialized and not sim.is_cleaned_up:
            if server is None or server.async_thread is None or not server.async_thread.is_alive():
                sim.cleanup()
