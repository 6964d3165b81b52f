//! Errors of scenarios and runs: each names the key or file and the value.

use std::path::PathBuf;

/// Errors from loading a scenario or running it.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The TOML is malformed, has an unknown key or a wrong type (the message names the key).
    #[error("scenario {file}: {message}")]
    Parse {
        /// The scenario file.
        file: String,
        /// The parser's message (key, line, column).
        message: String,
    },
    /// A key with a value outside its domain.
    #[error("scenario key {key} = {value}: {reason}")]
    Scenario {
        /// The key path, e.g. `reference.period`.
        key: String,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A command-line option with a value outside its domain.
    #[error("option {key} = {value}: {reason}")]
    Option {
        /// The option, e.g. `--ramp-time`.
        key: String,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The robot model rejected something.
    #[error(transparent)]
    Model(#[from] tdectl_model::ModelError),
    /// The simulator rejected something.
    #[error(transparent)]
    Sim(#[from] tdectl_sim::SimError),
    /// A controller parameter was rejected.
    #[error(transparent)]
    Control(#[from] tdectl_control::ControlError),
    /// A reference parameter was rejected.
    #[error(transparent)]
    Reference(#[from] tdectl_sim::reference::ReferenceError),
    /// Writing the log or plots failed.
    #[error("output: {0}")]
    Output(String),
    /// An input file that is missing, not a regular file, too large or unreadable.
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The output directory or file is refused (it holds what tdectl did not write, or is
    /// protected) or cannot be written.
    #[error(transparent)]
    Destination(#[from] tdectl_files::OutputError),
    /// The robot: the connection, the protocol, or a command it refused.
    #[error("robot: {0}")]
    Robot(#[from] tdectl_franka::FrankaError),
    /// `drive` refused to start (the robot not at rest, not at the scenario's start, in a reflex).
    #[error("refused to start: {0}")]
    Refused(String),
}

impl ExperimentError {
    /// Whether the user's input caused this (exit code 2) rather than the machine (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            ExperimentError::Output(_) | ExperimentError::Robot(_) | ExperimentError::Refused(_) => false,
            ExperimentError::Io { message, .. } => message.contains("No such file"),
            ExperimentError::Destination(e) => e.is_bad_input(),
            _ => true,
        }
    }
}

/// Result alias of this crate.
pub type ExperimentResult<T> = std::result::Result<T, ExperimentError>;
