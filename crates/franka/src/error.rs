//! Every way talking to the robot can fail, as a value.

use crate::wire::{MoveStatus, VERSION};

/// A failure of the connection, the protocol or the robot.
#[derive(Debug, thiserror::Error)]
pub enum FrankaError {
    /// A socket operation failed.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The robot speaks another research-interface version.
    #[error("the robot speaks research-interface version {server}; tdectl implements version {VERSION} only (see docs/hardware.md)")]
    Version {
        /// The robot's version.
        server: u16,
    },
    /// A packet or reply that does not parse.
    #[error("malformed {what}: {detail}")]
    Malformed {
        /// Which message.
        what: &'static str,
        /// What is wrong with it.
        detail: String,
    },
    /// A state whose message id is not newer than the last one accepted.
    #[error("robot state with message id {got} after {last}: out of order (a second sender on the port, or the robot restarted its stream)")]
    OutOfOrder {
        /// The id received.
        got: u64,
        /// The newest id accepted before.
        last: u64,
    },
    /// No state within the time allowed.
    #[error("no robot state for {waited_ms:.1} ms (allowed {allowed_ms:.1} ms): the robot stopped sending")]
    Silent {
        /// How long was waited, ms.
        waited_ms: f64,
        /// The limit, ms.
        allowed_ms: f64,
    },
    /// No reply to a TCP command within the time allowed.
    #[error("no reply to {command} within {timeout_ms} ms")]
    Timeout {
        /// Which command.
        command: &'static str,
        /// The limit, ms.
        timeout_ms: u64,
    },
    /// The robot refused a command.
    #[error("{command} refused by the robot: {status}")]
    Rejected {
        /// Which command.
        command: &'static str,
        /// Why (the status the robot gave).
        status: String,
    },
    /// The robot ended the motion (a reflex, the user stop, a safety function).
    #[error("the robot ended the torque motion: {status}{}", if reflex.is_empty() { String::new() } else { format!(" (reflex reason: {reflex})") })]
    MotionEnded {
        /// The Move reply.
        status: MoveStatus,
        /// The state's reflex reasons, by name.
        reflex: String,
    },
    /// The robot closed the connection.
    #[error("the robot closed the TCP connection{0}")]
    Closed(String),
    /// A call the protocol does not allow now (e.g. a torque before the motion started).
    #[error("{0}")]
    Usage(&'static str),
}

impl FrankaError {
    pub(crate) fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        FrankaError::Io { context: context.into(), source }
    }
}

/// Results of this crate.
pub type FrankaResult<T> = Result<T, FrankaError>;
