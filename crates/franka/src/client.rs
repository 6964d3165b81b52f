//! [`Robot`]: one connection to a Franka robot. TCP for commands (each request carries an id, its
//! reply carries it back, replies may arrive in any order), UDP for the 1 kHz exchange: the robot
//! sends a state, the client answers it with a torque command carrying the state's message id.
//! Nothing in [`Robot::receive_state`] or [`Robot::send_torque`] allocates.

use crate::error::{FrankaError, FrankaResult};
use crate::state::{ControllerMode, RobotState};
use crate::wire::{self, Command, Header, MoveStatus, COMMAND_PORT, COMMAND_SIZE, HEADER_SIZE, VERSION};
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

/// Connection settings, with libfranka's defaults where it has one.
#[derive(Clone, Debug, PartialEq)]
pub struct ClientSettings {
    /// The robot's TCP command port (1337; a `HOST:PORT` address overrides it).
    pub command_port: u16,
    /// How long to wait for the TCP connection and for each command's reply.
    pub tcp_timeout: Duration,
    /// How long to wait for the first state after connecting (the robot starts streaming on
    /// Connect).
    pub first_state_timeout: Duration,
}

impl Default for ClientSettings {
    fn default() -> Self {
        Self {
            command_port: COMMAND_PORT,
            tcp_timeout: Duration::from_secs(3),
            first_state_timeout: Duration::from_secs(1),
        }
    }
}

/// What [`Robot::receive_state`] saw besides the state it returned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Received {
    /// Message ids between the previous state accepted and this one that never came or were
    /// passed over for a newer one (0 when the robot's cycles arrive one by one).
    pub skipped: u64,
    /// How long the call waited for the state, µs.
    pub waited_us: u64,
}

/// A TCP reply not yet claimed by the request it answers.
struct Reply {
    command: u32,
    id: u32,
    payload: Vec<u8>,
}

/// A connection to the robot.
pub struct Robot {
    tcp: TcpStream,
    udp: UdpSocket,
    /// Where the states come from: the commands go there.
    robot_udp: Option<SocketAddr>,
    settings: ClientSettings,
    server_version: u16,
    next_id: u32,
    last_message_id: Option<u64>,
    /// The id of the running Move request.
    motion: Option<u32>,
    rx: [u8; 2048],
    cmd: [u8; COMMAND_SIZE],
    scratch: RobotState,
    tcp_in: Vec<u8>,
    replies: Vec<Reply>,
    request: Vec<u8>,
}

impl Robot {
    /// Connect to `host` (a name or address, optionally `HOST:PORT`): open the TCP connection,
    /// bind a UDP port, and do the handshake at [`VERSION`]. A robot answering with another
    /// version is [`FrankaError::Version`].
    pub fn connect(host: &str, settings: &ClientSettings) -> FrankaResult<Robot> {
        let addr = resolve(host, settings.command_port)?;
        let tcp = TcpStream::connect_timeout(&addr, settings.tcp_timeout)
            .map_err(|e| FrankaError::io(format!("connecting to the robot at {addr}"), e))?;
        tcp.set_nodelay(true).map_err(|e| FrankaError::io("TCP_NODELAY", e))?;
        let udp = UdpSocket::bind(("0.0.0.0", 0)).map_err(|e| FrankaError::io("binding a UDP port", e))?;
        let udp_port = udp.local_addr().map_err(|e| FrankaError::io("UDP port", e))?.port();
        let mut robot = Robot {
            tcp,
            udp,
            robot_udp: None,
            settings: settings.clone(),
            server_version: 0,
            next_id: 0,
            last_message_id: None,
            motion: None,
            rx: [0; 2048],
            cmd: [0; COMMAND_SIZE],
            scratch: RobotState::default(),
            tcp_in: Vec::with_capacity(1 << 16),
            replies: Vec::new(),
            request: Vec::with_capacity(512),
        };
        let id = robot.send_request(Command::Connect, &wire::connect_payload(VERSION, udp_port))?;
        let reply = robot.wait_reply(Command::Connect, id)?;
        let (status, version) = wire::connect_reply(&reply)?;
        robot.server_version = version;
        match status {
            0 if version == VERSION => Ok(robot),
            0 | 1 => Err(FrankaError::Version { server: version }),
            s => Err(FrankaError::Rejected { command: "Connect", status: format!("status {s}") }),
        }
    }

    /// The research-interface version the robot gave in the handshake.
    pub fn server_version(&self) -> u16 {
        self.server_version
    }

    /// Set the contact and collision thresholds (a collision beyond the upper ones is a reflex).
    pub fn set_collision_behavior(&mut self, c: &wire::CollisionBehavior) -> FrankaResult<()> {
        self.simple_command(Command::SetCollisionBehavior, &c.payload())
    }

    /// Clear a reflex (the robot returns to idle if it can).
    pub fn automatic_error_recovery(&mut self) -> FrankaResult<()> {
        self.simple_command(Command::AutomaticErrorRecovery, &[])
    }

    /// The robot's URDF, as the robot gives it.
    pub fn robot_model(&mut self) -> FrankaResult<String> {
        let id = self.send_request(Command::GetRobotModel, &[])?;
        let reply = self.wait_reply(Command::GetRobotModel, id)?;
        let (status, urdf) = reply
            .split_first()
            .ok_or(FrankaError::Malformed { what: "GetRobotModel reply", detail: "no status byte".into() })?;
        if *status != 0 {
            return Err(rejected(Command::GetRobotModel, *status));
        }
        String::from_utf8(urdf.to_vec()).map_err(|e| FrankaError::Malformed {
            what: "GetRobotModel reply",
            detail: format!("the URDF is not UTF-8: {e}"),
        })
    }

    /// Start the external torque controller (Move with no motion generator). Returns when the
    /// robot reports the motion started (its reply, or the controller mode in its state); from
    /// then on it expects a torque command for every state.
    pub fn start_torque_control(&mut self) -> FrankaResult<()> {
        if self.motion.is_some() {
            return Err(FrankaError::Usage("a torque motion is already running"));
        }
        let payload = wire::move_payload(
            wire::CONTROLLER_EXTERNAL,
            wire::MOTION_GENERATOR_NONE,
            wire::DEFAULT_DEVIATION,
            wire::DEFAULT_DEVIATION,
        );
        let id = self.send_request(Command::Move, &payload)?;
        self.motion = Some(id);
        // Started: its reply, or the controller mode of a state when that comes first.
        let started = |_: &mut Self, state: &RobotState| {
            Ok(state.controller_mode == ControllerMode::ExternalController)
        };
        match self.until_move_reply(id, "Move", false, started)? {
            None | Some((MoveStatus::MotionStarted, _)) => Ok(()),
            Some((status, _)) => {
                self.motion = None;
                Err(FrankaError::MotionEnded { status, reflex: String::new() })
            }
        }
    }

    /// Until the robot replies to the Move request `id` (its `MotionStarted` passed over with
    /// `past_start`) or `on_state`, given each state received meanwhile (short waits: a reply may
    /// come while no state is due), says it is done: the reply's status and the last state, or
    /// `None`. The TCP timeout is [`FrankaError::Timeout`] naming `what`.
    fn until_move_reply(
        &mut self,
        id: u32,
        what: &'static str,
        past_start: bool,
        mut on_state: impl FnMut(&mut Self, &RobotState) -> FrankaResult<bool>,
    ) -> FrankaResult<Option<(MoveStatus, RobotState)>> {
        let deadline = Instant::now() + self.settings.tcp_timeout;
        let mut state = RobotState::default();
        loop {
            self.poll_tcp()?;
            if let Some(reply) = self.take_reply(Command::Move, id) {
                let status = reply
                    .first()
                    .map(|&b| MoveStatus::from_u8(b))
                    .ok_or(FrankaError::Malformed { what: "Move reply", detail: "no status byte".into() })?;
                if !(past_start && status == MoveStatus::MotionStarted) {
                    return Ok(Some((status, state)));
                }
                continue;
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(FrankaError::Timeout {
                    command: what,
                    timeout_ms: millis(self.settings.tcp_timeout),
                });
            }
            match self.receive_state((deadline - now).min(Duration::from_millis(10)), &mut state) {
                Ok(_) => {
                    if on_state(self, &state)? {
                        return Ok(None);
                    }
                }
                Err(FrankaError::Silent { .. }) => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Whether a torque motion is running (started and not ended by either side).
    pub fn motion_running(&self) -> bool {
        self.motion.is_some()
    }

    /// The newest robot state into `out`, waiting at most `timeout` for one newer than the last.
    /// Older datagrams queued behind it are passed over (counted in [`Received::skipped`]). A
    /// datagram that is not a version-10 state, comes from another address than the robot's, or
    /// carries an id not newer than the last is an error; so is silence beyond `timeout`.
    pub fn receive_state(&mut self, timeout: Duration, out: &mut RobotState) -> FrankaResult<Received> {
        let start = Instant::now();
        let last = self.last_message_id;
        let mut got = false;
        self.udp.set_nonblocking(true).map_err(|e| FrankaError::io("UDP mode", e))?;
        let drained = loop {
            match self.next_datagram() {
                Ok(true) => {
                    out.clone_from(&self.scratch);
                    got = true;
                }
                Ok(false) => break Ok(()),
                Err(e) => break Err(e),
            }
        };
        self.udp.set_nonblocking(false).map_err(|e| FrankaError::io("UDP mode", e))?;
        drained?;
        while !got {
            let waited = start.elapsed();
            if waited >= timeout {
                return Err(FrankaError::Silent {
                    waited_ms: waited.as_secs_f64() * 1e3,
                    allowed_ms: timeout.as_secs_f64() * 1e3,
                });
            }
            self.udp
                .set_read_timeout(Some(timeout - waited))
                .map_err(|e| FrankaError::io("UDP timeout", e))?;
            if self.next_datagram()? {
                out.clone_from(&self.scratch);
                got = true;
            }
        }
        let skipped = match last {
            Some(l) => out.message_id - l - 1,
            None => 0,
        };
        Ok(Received { skipped, waited_us: start.elapsed().as_micros() as u64 })
    }

    /// Read one datagram into `scratch`: Ok(true) a newer state, Ok(false) none ready (or the
    /// timeout passed).
    fn next_datagram(&mut self) -> FrankaResult<bool> {
        let (n, from) = match self.udp.recv_from(&mut self.rx) {
            Ok(x) => x,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => return Ok(false),
            Err(e) => return Err(FrankaError::io("receiving the robot state", e)),
        };
        if let Some(robot) = self.robot_udp.filter(|a| *a != from) {
            return Err(FrankaError::Malformed {
                what: "robot state",
                detail: format!("a datagram from {from}, while the robot's states come from {robot}"),
            });
        }
        // The buffer is larger than a state, so a longer datagram shows its length too.
        self.scratch.decode_into(&self.rx[..n])?;
        let id = self.scratch.message_id;
        if let Some(last) = self.last_message_id.filter(|&l| id <= l) {
            return Err(FrankaError::OutOfOrder { got: id, last });
        }
        self.robot_udp = Some(from);
        self.last_message_id = Some(id);
        Ok(true)
    }

    /// Answer the state `message_id` with the torque `tau` (N·m, without gravity), setting
    /// `torque_command_finished` with `finished`. A non-finite torque is refused, never sent.
    pub fn send_torque(&mut self, message_id: u64, tau: &[f64; 7], finished: bool) -> FrankaResult<()> {
        if self.motion.is_none() {
            return Err(FrankaError::Usage(
                "a torque command needs a running torque motion (start_torque_control)",
            ));
        }
        if tau.iter().any(|t| !t.is_finite()) {
            return Err(FrankaError::Usage("a non-finite torque command was refused"));
        }
        let to = self.robot_udp.ok_or(FrankaError::Usage("no robot state received yet: nowhere to send"))?;
        wire::encode_command(&mut self.cmd, message_id, tau, finished);
        let sent =
            self.udp.send_to(&self.cmd, to).map_err(|e| FrankaError::io("sending the torque command", e))?;
        if sent != COMMAND_SIZE {
            return Err(FrankaError::io(
                "sending the torque command",
                std::io::Error::new(ErrorKind::WriteZero, format!("{sent} of {COMMAND_SIZE} bytes sent")),
            ));
        }
        Ok(())
    }

    /// Without blocking: whether the robot ended the running motion (its Move reply), and how.
    /// `Ok(None)` while it runs.
    pub fn poll_motion(&mut self) -> FrankaResult<Option<MoveStatus>> {
        let Some(id) = self.motion else { return Ok(None) };
        self.poll_tcp()?;
        while let Some(r) = self.take_reply(Command::Move, id) {
            let status = r.first().map_or(MoveStatus::Unknown(255), |&b| MoveStatus::from_u8(b));
            // The start's reply, when the state showed the start first.
            if status != MoveStatus::MotionStarted {
                self.motion = None;
                return Ok(Some(status));
            }
        }
        Ok(None)
    }

    /// End the torque motion cleanly: answer each state with `tau` and `torque_command_finished`
    /// until the robot leaves the external controller, then wait for its Move reply (success, or
    /// the error it gives).
    pub fn finish_torque_control(&mut self, tau: &[f64; 7]) -> FrankaResult<()> {
        let Some(id) = self.motion else { return Ok(()) };
        let answer = |robot: &mut Self, state: &RobotState| {
            if state.controller_mode == ControllerMode::ExternalController {
                robot.send_torque(state.message_id, tau, true)?;
            }
            Ok(false)
        };
        let reply = self.until_move_reply(id, "Move (finish)", true, answer)?;
        self.motion = None;
        match reply {
            // (`answer` never ends the wait: only the reply does.)
            Some((MoveStatus::Success, _)) | None => Ok(()),
            Some((status, state)) => {
                Err(FrankaError::MotionEnded { status, reflex: RobotState::names(&state.reflex_reason) })
            }
        }
    }

    /// Stop the running motion (StopMove) and wait for the robot to confirm.
    pub fn stop(&mut self) -> FrankaResult<()> {
        let motion = self.motion.take();
        self.simple_command(Command::StopMove, &[])?;
        if let Some(id) = motion {
            // The Move reply (preempted or success) follows; wait for it briefly so that the
            // next motion does not receive it.
            let deadline = Instant::now() + Duration::from_millis(200);
            while Instant::now() < deadline {
                self.poll_tcp()?;
                if self.take_reply(Command::Move, id).is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        Ok(())
    }

    fn simple_command(&mut self, command: Command, payload: &[u8]) -> FrankaResult<()> {
        let id = self.send_request(command, payload)?;
        let reply = self.wait_reply(command, id)?;
        match reply.first() {
            Some(0) => Ok(()),
            Some(&s) => Err(rejected(command, s)),
            None => Err(FrankaError::Malformed {
                what: "TCP reply",
                detail: format!("{} reply without a status byte", command.name()),
            }),
        }
    }

    fn send_request(&mut self, command: Command, payload: &[u8]) -> FrankaResult<u32> {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        wire::request(&mut self.request, command, id, payload);
        self.tcp
            .write_all(&self.request)
            .map_err(|e| FrankaError::io(format!("sending {}", command.name()), e))?;
        Ok(id)
    }

    /// Block (up to the TCP timeout) for the reply to request `id`.
    fn wait_reply(&mut self, command: Command, id: u32) -> FrankaResult<Vec<u8>> {
        let deadline = Instant::now() + self.settings.tcp_timeout;
        loop {
            if let Some(r) = self.take_reply(command, id) {
                return Ok(r);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(FrankaError::Timeout {
                    command: command.name(),
                    timeout_ms: millis(self.settings.tcp_timeout),
                });
            }
            self.tcp.set_read_timeout(Some(deadline - now)).map_err(|e| FrankaError::io("TCP timeout", e))?;
            self.read_tcp(command.name())?;
        }
    }

    /// Read what the TCP connection has without waiting.
    fn poll_tcp(&mut self) -> FrankaResult<()> {
        self.tcp.set_nonblocking(true).map_err(|e| FrankaError::io("TCP mode", e))?;
        let r = self.read_tcp("polling the robot's replies");
        self.tcp.set_nonblocking(false).map_err(|e| FrankaError::io("TCP mode", e))?;
        r
    }

    fn read_tcp(&mut self, context: &str) -> FrankaResult<()> {
        let mut chunk = [0u8; 4096];
        loop {
            match self.tcp.read(&mut chunk) {
                Ok(0) => return Err(FrankaError::Closed(format!(" (while {context})"))),
                Ok(n) => {
                    self.tcp_in.extend_from_slice(&chunk[..n]);
                    self.parse_replies()?;
                    if n < chunk.len() {
                        return Ok(());
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(FrankaError::io(format!("reading the robot's reply ({context})"), e)),
            }
        }
    }

    fn parse_replies(&mut self) -> FrankaResult<()> {
        while self.tcp_in.len() >= HEADER_SIZE {
            let h = Header::decode(self.tcp_in[..HEADER_SIZE].try_into().expect("12 bytes"))?;
            let size = h.size as usize;
            if self.tcp_in.len() < size {
                break;
            }
            let payload = self.tcp_in[HEADER_SIZE..size].to_vec();
            self.tcp_in.drain(..size);
            self.replies.push(Reply { command: h.command, id: h.command_id, payload });
        }
        Ok(())
    }

    fn take_reply(&mut self, command: Command, id: u32) -> Option<Vec<u8>> {
        let i = self.replies.iter().position(|r| r.id == id && r.command == command as u32)?;
        Some(self.replies.swap_remove(i).payload)
    }
}

impl Drop for Robot {
    /// A motion left running (an error on the caller's side) is stopped: the robot would
    /// otherwise go on applying the last torque until its own communication check fires.
    fn drop(&mut self) {
        if self.motion.is_some() {
            self.settings.tcp_timeout = Duration::from_millis(200);
            let _ = self.stop();
        }
    }
}

fn rejected(command: Command, status: u8) -> FrankaError {
    FrankaError::Rejected {
        command: command.name(),
        status: format!("{} (status {status})", wire::command_status(command, status)),
    }
}

fn resolve(host: &str, default_port: u16) -> FrankaResult<SocketAddr> {
    let with_port = if host.rsplit_once(':').is_some_and(|(_, p)| p.parse::<u16>().is_ok()) {
        host.to_string()
    } else {
        format!("{host}:{default_port}")
    };
    with_port
        .to_socket_addrs()
        .map_err(|e| FrankaError::io(format!("resolving the robot's address {host:?}"), e))?
        .find(|a| a.is_ipv4())
        .ok_or_else(|| {
            FrankaError::io(
                format!("resolving the robot's address {host:?}"),
                std::io::Error::new(ErrorKind::NotFound, "no IPv4 address"),
            )
        })
}

fn millis(d: Duration) -> u64 {
    d.as_millis() as u64
}
