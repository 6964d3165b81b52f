"""A minimal pure-Python client of the libfranka wire protocol (version 10), as franky-sim speaks
it, for the tests of fr3_server.py only (struct-based, blocking sockets with timeouts).

TCP (port 1337): header `<III` (command, command_id, total size including the header), then the
payload.  Connect (0): `<HH` (version, udp_port) -> `<HH4x` (status, version).  Move (1):
`<II ddd ddd` (controller_mode, motion_generator_mode, path deviation, goal deviation) -> one
status byte, first kMotionStarted (1), later the motion's end (0 success, 8 reflex aborted, ...).
AutomaticErrorRecovery (10): no payload -> one status byte.

UDP: states (`<Q` message id + 1369 bytes of float32/uint8 fields in franky-sim's
franka_robot_state.pack_state order, 1377 bytes) come to the UDP port named in Connect from an
ephemeral port of the server; commands (371 bytes, `<Q 7d 7d 16d 6d 2d ? ? 7d ?`) go back to the
address the states come from.
"""

from __future__ import annotations

import select
import socket
import struct
import time
from dataclasses import dataclass
from typing import Optional, Sequence

HEADER = struct.Struct("<III")
CONNECT_REQ = struct.Struct("<HH")
CONNECT_REPLY = struct.Struct("<HH4x")
MOVE_REQ = struct.Struct("<II ddd ddd")
COMMAND = struct.Struct("<Q 7d 7d 16d 6d 2d ? ? 7d ?")

K_CONNECT, K_MOVE, K_STOP_MOVE, K_AUTOMATIC_ERROR_RECOVERY = 0, 1, 2, 10
MOVE_SUCCESS, MOVE_MOTION_STARTED, MOVE_REFLEX_ABORTED, MOVE_ABORTED = 0, 1, 8, 11
CONTROLLER_EXTERNAL, MOTION_GENERATOR_NONE = 2, 4
ROBOT_MODE_IDLE, ROBOT_MODE_MOVE, ROBOT_MODE_REFLEX = 1, 2, 4

# (name, count, struct code) in franky_sim/franka_robot_state.py pack_state order.
_LAYOUT = [
    ("O_T_EE", 16, "f"), ("O_T_EE_d", 16, "f"), ("F_T_EE", 16, "f"), ("EE_T_K", 16, "f"),
    ("F_T_NE", 16, "f"), ("NE_T_EE", 16, "f"), ("m_ee", 1, "f"), ("I_ee", 9, "f"),
    ("F_x_Cee", 3, "f"), ("m_load", 1, "f"), ("I_load", 9, "f"), ("F_x_Cload", 3, "f"),
    ("elbow", 2, "f"), ("elbow_d", 2, "f"), ("tau_J", 7, "f"), ("tau_J_d", 7, "f"),
    ("dtau_J", 7, "f"), ("q", 7, "f"), ("q_d", 7, "f"), ("dq", 7, "f"), ("dq_d", 7, "f"),
    ("ddq_d", 7, "f"), ("joint_contact", 7, "f"), ("cartesian_contact", 6, "f"),
    ("joint_collision", 7, "f"), ("cartesian_collision", 6, "f"),
    ("tau_ext_hat_filtered", 7, "f"), ("O_F_ext_hat_K", 6, "f"), ("K_F_ext_hat_K", 6, "f"),
    ("O_dP_EE_d", 6, "f"), ("O_ddP_O", 3, "f"), ("elbow_c", 2, "f"), ("delbow_c", 2, "f"),
    ("ddelbow_c", 2, "f"), ("O_T_EE_c", 16, "f"), ("O_dP_EE_c", 6, "f"),
    ("O_ddP_EE_c", 6, "f"), ("theta", 7, "f"), ("dtheta", 7, "f"),
    ("accelerometer_top", 18, "f"), ("accelerometer_bottom", 18, "f"),
    ("motion_generator_mode", 1, "B"), ("controller_mode", 1, "B"), ("errors", 41, "B"),
    ("reflex_reason", 41, "B"), ("robot_mode", 1, "B"), ("control_command_success_rate", 1, "f"),
]
#: name -> (byte offset in the datagram, i.e. after the 8-byte message id; struct)
OFFSETS: dict[str, tuple[int, struct.Struct]] = {}
_off = 8
for _name, _n, _code in _LAYOUT:
    OFFSETS[_name] = (_off, struct.Struct(f"<{_n}{_code}"))
    _off += OFFSETS[_name][1].size
STATE_SIZE = _off
assert STATE_SIZE == 1377, STATE_SIZE


@dataclass
class State:
    message_id: int
    q: tuple
    dq: tuple
    tau_J: tuple
    tau_J_d: tuple
    robot_mode: int
    controller_mode: int
    motion_generator_mode: int
    errors: tuple
    reflex_reason: tuple
    t: float  # time.monotonic() at reception


def field(data: bytes, name: str):
    off, st = OFFSETS[name]
    v = st.unpack_from(data, off)
    return v[0] if len(v) == 1 else v


def parse_state(data: bytes, t: float = 0.0) -> State:
    if len(data) != STATE_SIZE:
        raise ValueError(f"state datagram of {len(data)} bytes, expected {STATE_SIZE}")
    return State(
        message_id=struct.unpack_from("<Q", data)[0],
        q=field(data, "q"),
        dq=field(data, "dq"),
        tau_J=field(data, "tau_J"),
        tau_J_d=field(data, "tau_J_d"),
        robot_mode=field(data, "robot_mode"),
        controller_mode=field(data, "controller_mode"),
        motion_generator_mode=field(data, "motion_generator_mode"),
        errors=tuple(bool(b) for b in field(data, "errors")),
        reflex_reason=tuple(bool(b) for b in field(data, "reflex_reason")),
        t=t,
    )


class Fr3Wire:
    """One connection to a robot (TCP 1337 on `host`, a UDP socket of our own)."""

    def __init__(self, host: str, timeout: float = 2.0):
        self.timeout = timeout
        self.tcp = socket.create_connection((host, 1337), timeout=timeout)
        self.tcp.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # The server sends to our TCP peer address (its view of it), so bind UDP there.
        self.udp.bind((self.tcp.getsockname()[0], 0))
        self.udp.settimeout(timeout)
        self.robot_udp: Optional[tuple] = None  # where states come from; commands go there
        self._next_id = 1
        self.responses: list[tuple[int, int, bytes]] = []  # TCP messages read but not yet asked for

    # -- TCP -----------------------------------------------------------------------------------

    def _recv_exact(self, n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            chunk = self.tcp.recv(n - len(buf))
            if not chunk:
                raise ConnectionError("robot closed the TCP connection")
            buf += chunk
        return buf

    def send_tcp(self, command: int, payload: bytes = b"") -> int:
        cid = self._next_id
        self._next_id += 1
        self.tcp.sendall(HEADER.pack(command, cid, HEADER.size + len(payload)) + payload)
        return cid

    def recv_tcp(self) -> tuple[int, int, bytes]:
        command, cid, size = HEADER.unpack(self._recv_exact(HEADER.size))
        return command, cid, self._recv_exact(size - HEADER.size)

    def poll_tcp(self, timeout: float = 0.0) -> Optional[tuple[int, int, bytes]]:
        """One TCP message if one arrives within `timeout`, else None."""
        if self.responses:
            return self.responses.pop(0)
        r, _, _ = select.select([self.tcp], [], [], timeout)
        return self.recv_tcp() if r else None

    def wait_response(self, command: int, cid: int, timeout: Optional[float] = None) -> bytes:
        """The payload of the response to (command, cid); other messages are kept."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        for i, (c, k, p) in enumerate(self.responses):
            if (c, k) == (command, cid):
                del self.responses[i]
                return p
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no response to command {command} id {cid}")
            self.tcp.settimeout(left)
            try:
                c, k, p = self.recv_tcp()
            except socket.timeout:
                raise TimeoutError(f"no response to command {command} id {cid}") from None
            finally:
                self.tcp.settimeout(self.timeout)
            if (c, k) == (command, cid):
                return p
            self.responses.append((c, k, p))

    def connect(self, version: int = 10) -> int:
        """Connect; returns the server's library version (the status is in `connect_status`)."""
        cid = self.send_tcp(K_CONNECT, CONNECT_REQ.pack(version, self.udp.getsockname()[1]))
        self.connect_status, server_version = CONNECT_REPLY.unpack(self.wait_response(K_CONNECT, cid))
        return server_version

    def start_torque(self) -> int:
        """Move (external torque controller, no motion generator); waits for kMotionStarted and
        returns the motion id (the Move's command id)."""
        cid = self.send_tcp(K_MOVE, MOVE_REQ.pack(CONTROLLER_EXTERNAL, MOTION_GENERATOR_NONE, 0, 0, 0, 0, 0, 0))
        status = self.wait_response(K_MOVE, cid)[0]
        if status != MOVE_MOTION_STARTED:
            raise RuntimeError(f"Move answered {status}, not kMotionStarted")
        self.motion_id = cid
        return cid

    def move_status(self, timeout: Optional[float] = None) -> int:
        """Wait for the end status of the current motion."""
        return self.wait_response(K_MOVE, self.motion_id, timeout)[0]

    def automatic_error_recovery(self) -> int:
        cid = self.send_tcp(K_AUTOMATIC_ERROR_RECOVERY)
        return self.wait_response(K_AUTOMATIC_ERROR_RECOVERY, cid)[0]

    # -- UDP -----------------------------------------------------------------------------------

    def recv_datagram(self, timeout: Optional[float] = None) -> tuple[bytes, float]:
        """The next datagram and its reception time; socket.timeout if none comes."""
        self.udp.settimeout(self.timeout if timeout is None else timeout)
        data, addr = self.udp.recvfrom(4096)
        self.robot_udp = addr
        return data, time.monotonic()

    def recv_state(self, timeout: Optional[float] = None) -> State:
        data, t = self.recv_datagram(timeout)
        return parse_state(data, t)

    def send_torque(self, message_id: int, tau: Sequence[float] = (0.0,) * 7, finished: bool = False) -> None:
        z7 = (0.0,) * 7
        pkt = COMMAND.pack(
            message_id, *z7, *z7, *((0.0,) * 16), *((0.0,) * 6), 0.0, 0.0, False, False, *tau, finished
        )
        assert len(pkt) == 371
        self.udp.sendto(pkt, self.robot_udp)

    def finish(self, tau: Sequence[float] = (0.0,) * 7, last_id: int = 1, timeout: Optional[float] = None) -> int:
        """Send torque_command_finished (again on every state, or every 5 ms without states,
        as libfranka repeats it) until the Move's end status arrives; returns that status."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        mid = max(1, last_id)
        self.send_torque(mid, tau, finished=True)
        while time.monotonic() < deadline:
            for i, (c, k, p) in enumerate(self.responses):
                if (c, k) == (K_MOVE, self.motion_id):
                    del self.responses[i]
                    return p[0]
            r, _, _ = select.select([self.tcp, self.udp], [], [], 0.005)
            if self.tcp in r:
                self.responses.append(self.recv_tcp())
                continue
            if self.udp in r:
                data, _ = self.recv_datagram()
                if len(data) >= 8:
                    mid = max(mid, struct.unpack_from("<Q", data)[0])
            self.send_torque(mid, tau, finished=True)
        raise TimeoutError("no Move response to torque_command_finished")

    def close(self) -> None:
        for s in (self.tcp, self.udp):
            try:
                s.close()
            except OSError:
                pass

    def __enter__(self) -> "Fr3Wire":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
