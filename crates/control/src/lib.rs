//! `tdectl-control`: the [`Controller`] trait, what a controller sees ([`Measurement`],
//! [`ReferenceSample`]) and the controllers.
//!
//! Done: the interface and a joint-space [`pd::Pd`] controller (a test fixture for the simulator).
//! To come: TDE, IBS/TDC, AISMC and baselines (issue 4), IMPC (issue 6), HIMPC and task-space
//! baselines (issue 7).

#![warn(missing_docs)]

pub mod abs;
pub mod aismc;
pub mod asmc;
mod common;
pub mod computed_torque;
mod error;
pub mod ibs;
pub mod impc;
mod interface;
pub mod pd;
pub mod riccati;
pub mod tde;

pub use error::{ControlError, ControlResult};
pub use interface::{
    Controller, JointTarget, Measurement, QpSnapshot, ReferenceSample, TaskKind, TaskTarget,
};
