//! `tdectl-franka`: the Franka robot's network protocol, spoken directly (no libfranka).
//!
//! A Franka Research 3 (and a Panda) runs torque controllers through two channels: a TCP
//! connection to port 1337 for commands (connect, set collision behaviour, move, stop, error
//! recovery, robot model) and a 1 kHz UDP exchange, the robot sending its state and the client
//! answering each state with a torque command that carries the state's message id.
//!
//! This crate implements **research-interface version 10** as the public libfranka sources
//! describe the protocol (the message layouts of `research_interface/robot/{service_types,
//! rbk_types}.h`, the client behaviour of `network.h`, `robot_impl.cpp` and `control_loop.cpp`)
//! and as the simulator `franky-sim` 1.0.4 serves it — the endpoint the tests run against. In
//! version 10 every state value is a 32-bit float (1377 bytes a state), every command value a
//! 64-bit float (371 bytes), and the torque command ends with a `torque_command_finished` flag.
//! Which Franka system images serve version 10 is Franka's compatibility table to say; a robot
//! that answers with another version is refused with both versions named ([`FrankaError::Version`]).
//!
//! - [`wire`]: the byte layouts, encoders and decoders (no I/O, no allocation);
//! - [`state`]: [`RobotState`], decoded into a caller-owned value;
//! - [`client`]: [`Robot`], the connection: commands on TCP, states and torques on UDP;
//! - [`error`]: [`FrankaError`]: every protocol, network or robot failure as a value, never a panic.

#![warn(missing_docs)]

pub mod client;
pub mod error;
pub mod state;
pub mod wire;

pub use client::{ClientSettings, Received, Robot};
pub use error::{FrankaError, FrankaResult};
pub use state::{ControllerMode, MotionGeneratorMode, RobotMode, RobotState, ERROR_NAMES};
pub use wire::{CollisionBehavior, MoveStatus, COMMAND_PORT, COMMAND_SIZE, STATE_SIZE, VERSION};
