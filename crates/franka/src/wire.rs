//! The byte layouts of research-interface version 10: the TCP command header and the requests
//! and replies a torque controller needs, the UDP robot command. All little-endian and packed
//! (`#pragma pack(1)` in libfranka's headers). Encoders write into caller-owned buffers; nothing
//! here allocates or does I/O.

use crate::error::{FrankaError, FrankaResult};

/// The research-interface version this client implements.
pub const VERSION: u16 = 10;
/// The robot's TCP command port.
pub const COMMAND_PORT: u16 = 1337;
/// Bytes of a TCP command header: command (u32), command id (u32), size including the header (u32).
pub const HEADER_SIZE: usize = 12;
/// Bytes of one UDP robot state (message id u64 + 320 f32 + 84 bytes of modes and flags + f32).
pub const STATE_SIZE: usize = 1377;
/// Bytes of one UDP robot command (message id u64 + motion 306 + control 57).
pub const COMMAND_SIZE: usize = 371;
/// The largest TCP reply accepted (the robot model's URDF is the largest: tens of kB).
pub const MAX_REPLY_SIZE: usize = 4 << 20;

/// TCP commands (`research_interface::robot::Command`, version 10: no model-library download).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Command {
    /// Handshake: library version and the client's UDP port.
    Connect = 0,
    /// Start a motion (here: the external torque controller, no motion generator).
    Move = 1,
    /// Stop the running motion.
    StopMove = 2,
    /// Contact and collision thresholds.
    SetCollisionBehavior = 3,
    /// Clear a reflex.
    AutomaticErrorRecovery = 10,
    /// The robot's URDF.
    GetRobotModel = 11,
}

impl Command {
    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Command::Connect => "Connect",
            Command::Move => "Move",
            Command::StopMove => "StopMove",
            Command::SetCollisionBehavior => "SetCollisionBehavior",
            Command::AutomaticErrorRecovery => "AutomaticErrorRecovery",
            Command::GetRobotModel => "GetRobotModel",
        }
    }
}

/// A TCP message header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Command number.
    pub command: u32,
    /// The id the client gave the request (the reply carries it back).
    pub command_id: u32,
    /// Size of the whole message, header included, bytes.
    pub size: u32,
}

impl Header {
    /// Encode into the first 12 bytes of `out`.
    pub fn encode(&self, out: &mut [u8]) {
        out[0..4].copy_from_slice(&self.command.to_le_bytes());
        out[4..8].copy_from_slice(&self.command_id.to_le_bytes());
        out[8..12].copy_from_slice(&self.size.to_le_bytes());
    }

    /// Decode 12 bytes; a size below the header's own or above [`MAX_REPLY_SIZE`] is malformed.
    pub fn decode(b: &[u8; HEADER_SIZE]) -> FrankaResult<Header> {
        let h = Header { command: u32_at(b, 0), command_id: u32_at(b, 4), size: u32_at(b, 8) };
        if (h.size as usize) < HEADER_SIZE || h.size as usize > MAX_REPLY_SIZE {
            return Err(FrankaError::Malformed {
                what: "TCP reply",
                detail: format!(
                    "header of command {} (id {}) gives a size of {} bytes (must be {HEADER_SIZE} to {MAX_REPLY_SIZE})",
                    h.command, h.command_id, h.size
                ),
            });
        }
        Ok(h)
    }
}

/// Write the request `command` with id `id` and `payload` into `out` (cleared first).
pub fn request(out: &mut Vec<u8>, command: Command, id: u32, payload: &[u8]) {
    out.clear();
    out.resize(HEADER_SIZE + payload.len(), 0);
    Header { command: command as u32, command_id: id, size: (HEADER_SIZE + payload.len()) as u32 }
        .encode(&mut out[..HEADER_SIZE]);
    out[HEADER_SIZE..].copy_from_slice(payload);
}

/// The Connect request's payload: version (u16), the client's UDP port (u16).
pub fn connect_payload(version: u16, udp_port: u16) -> [u8; 4] {
    let mut p = [0u8; 4];
    p[0..2].copy_from_slice(&version.to_le_bytes());
    p[2..4].copy_from_slice(&udp_port.to_le_bytes());
    p
}

/// The Connect reply: (status, the server's version). franky-sim sends status and version as
/// two u16 and 4 bytes of padding (8 bytes); libfranka's packed `Connect::Response` of version 8
/// is a u8 status and a u16 version (3 bytes). Both are read, told apart by their size.
pub fn connect_reply(payload: &[u8]) -> FrankaResult<(u16, u16)> {
    match payload.len() {
        3 => Ok((payload[0] as u16, u16::from_le_bytes([payload[1], payload[2]]))),
        n if n >= 4 => {
            Ok((u16::from_le_bytes([payload[0], payload[1]]), u16::from_le_bytes([payload[2], payload[3]])))
        }
        n => Err(FrankaError::Malformed {
            what: "Connect reply",
            detail: format!("{n} payload bytes, expected at least 3 (status and version)"),
        }),
    }
}

/// `Move::ControllerMode::kExternalController`: the client's own torques.
pub const CONTROLLER_EXTERNAL: u32 = 2;
/// `Move::MotionGeneratorMode::kNone`: no motion generator (torque control only).
pub const MOTION_GENERATOR_NONE: u32 = 4;

/// The Move request's payload: controller mode, motion generator mode (u32 each), the maximum
/// path and goal-pose deviations (translation m, rotation rad, elbow rad; f64 each).
pub fn move_payload(controller: u32, generator: u32, path: [f64; 3], goal: [f64; 3]) -> [u8; 56] {
    let mut p = [0u8; 56];
    p[0..4].copy_from_slice(&controller.to_le_bytes());
    p[4..8].copy_from_slice(&generator.to_le_bytes());
    for (i, v) in path.iter().chain(goal.iter()).enumerate() {
        p[8 + 8 * i..16 + 8 * i].copy_from_slice(&v.to_le_bytes());
    }
    p
}

/// libfranka's `kDefaultDeviation` for a Move: 10 m, 3.12 rad, 2π rad.
pub const DEFAULT_DEVIATION: [f64; 3] = [10.0, 3.12, 2.0 * std::f64::consts::PI];

/// The contact and collision thresholds of `SetCollisionBehavior`: joint torques (N·m) and
/// Cartesian forces/torques (N, N·m), lower (contact) and upper (collision, a reflex), each for
/// the acceleration and the nominal phase.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionBehavior {
    /// Lower torque thresholds during acceleration, N·m.
    pub lower_torque_acceleration: [f64; 7],
    /// Upper torque thresholds during acceleration, N·m.
    pub upper_torque_acceleration: [f64; 7],
    /// Lower torque thresholds, nominal, N·m.
    pub lower_torque_nominal: [f64; 7],
    /// Upper torque thresholds, nominal, N·m.
    pub upper_torque_nominal: [f64; 7],
    /// Lower force thresholds during acceleration (x, y, z N; roll, pitch, yaw N·m).
    pub lower_force_acceleration: [f64; 6],
    /// Upper force thresholds during acceleration.
    pub upper_force_acceleration: [f64; 6],
    /// Lower force thresholds, nominal.
    pub lower_force_nominal: [f64; 6],
    /// Upper force thresholds, nominal.
    pub upper_force_nominal: [f64; 6],
}

impl CollisionBehavior {
    /// The same thresholds everywhere: `torque` N·m on every joint, `force` N (and N·m) on every
    /// Cartesian axis, lower and upper alike.
    pub fn uniform(torque: f64, force: f64) -> Self {
        Self {
            lower_torque_acceleration: [torque; 7],
            upper_torque_acceleration: [torque; 7],
            lower_torque_nominal: [torque; 7],
            upper_torque_nominal: [torque; 7],
            lower_force_acceleration: [force; 6],
            upper_force_acceleration: [force; 6],
            lower_force_nominal: [force; 6],
            upper_force_nominal: [force; 6],
        }
    }

    /// The request payload: the eight arrays in order, f64 each (416 bytes).
    pub fn payload(&self) -> [u8; 416] {
        let mut p = [0u8; 416];
        let values = self
            .lower_torque_acceleration
            .iter()
            .chain(&self.upper_torque_acceleration)
            .chain(&self.lower_torque_nominal)
            .chain(&self.upper_torque_nominal)
            .chain(&self.lower_force_acceleration)
            .chain(&self.upper_force_acceleration)
            .chain(&self.lower_force_nominal)
            .chain(&self.upper_force_nominal);
        for (i, v) in values.enumerate() {
            p[8 * i..8 * i + 8].copy_from_slice(&v.to_le_bytes());
        }
        p
    }
}

/// The statuses of a Move reply (`Move::Status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MoveStatus {
    /// The motion ended as asked.
    Success,
    /// The motion started (the first reply).
    MotionStarted,
    /// Preempted by another command.
    Preempted,
    /// Preempted by a safety function.
    PreemptedDueToActivatedSafetyFunctions,
    /// Rejected by a safety function.
    CommandRejectedDueToActivatedSafetyFunctions,
    /// Not possible in the robot's current mode.
    CommandNotPossibleRejected,
    /// Start at a singular pose.
    StartAtSingularPoseRejected,
    /// Invalid argument.
    InvalidArgumentRejected,
    /// A reflex aborted it.
    ReflexAborted,
    /// The emergency stop aborted it.
    EmergencyAborted,
    /// Bad input aborted it.
    InputErrorAborted,
    /// Aborted.
    Aborted,
    /// A status this version does not define.
    Unknown(u8),
}

impl MoveStatus {
    /// From the wire byte.
    pub fn from_u8(b: u8) -> Self {
        use MoveStatus::*;
        match b {
            0 => Success,
            1 => MotionStarted,
            2 => Preempted,
            3 => PreemptedDueToActivatedSafetyFunctions,
            4 => CommandRejectedDueToActivatedSafetyFunctions,
            5 => CommandNotPossibleRejected,
            6 => StartAtSingularPoseRejected,
            7 => InvalidArgumentRejected,
            8 => ReflexAborted,
            9 => EmergencyAborted,
            10 => InputErrorAborted,
            11 => Aborted,
            b => Unknown(b),
        }
    }
}

impl std::fmt::Display for MoveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MoveStatus::Unknown(b) => write!(f, "status {b} (not defined in version {VERSION})"),
            s => write!(f, "{s:?}"),
        }
    }
}

/// The name of a generic command status byte (success, or why the robot refused).
pub fn command_status(command: Command, b: u8) -> &'static str {
    match (command, b) {
        (_, 0) => "success",
        (_, 1) => "command not possible (rejected in the robot's current mode)",
        (Command::SetCollisionBehavior, 2) => "invalid argument (rejected)",
        (Command::SetCollisionBehavior, 3) | (_, 2) => "rejected by an activated safety function",
        (Command::AutomaticErrorRecovery, 3) => "manual error recovery required (rejected)",
        (Command::AutomaticErrorRecovery, 4) | (Command::StopMove, 4) => "aborted by a reflex",
        (Command::AutomaticErrorRecovery, 5) | (Command::StopMove, 3) => "aborted by the emergency stop",
        (Command::AutomaticErrorRecovery, 6) | (Command::StopMove, 5) => "aborted",
        _ => "a status this version does not define",
    }
}

/// Encode a torque command answering the state `message_id` into `out`: no motion generator
/// (its fields zero, `motion_generation_finished` set with `finished`), `tau_J_d` in N·m (without
/// gravity: the robot adds it), `torque_command_finished`.
pub fn encode_command(out: &mut [u8; COMMAND_SIZE], message_id: u64, tau: &[f64; 7], finished: bool) {
    out.fill(0);
    out[0..8].copy_from_slice(&message_id.to_le_bytes());
    // Motion: q_c 7, dq_c 7, O_T_EE_c 16, O_dP_EE_c 6, elbow_c 2 (f64, 304 bytes), then
    // valid_elbow and motion_generation_finished.
    let motion_flags = 8 + 8 * (7 + 7 + 16 + 6 + 2);
    out[motion_flags + 1] = finished as u8;
    let tau_at = motion_flags + 2;
    for (i, t) in tau.iter().enumerate() {
        out[tau_at + 8 * i..tau_at + 8 * i + 8].copy_from_slice(&t.to_le_bytes());
    }
    out[tau_at + 56] = finished as u8;
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
