//! `tdectl-control`: the [`Controller`] trait, what a controller sees ([`Measurement`],
//! [`ReferenceSample`]) and the controllers.
//!
//! Done: the interface and a joint-space [`pd::Pd`] controller (a test fixture for the simulator).
//! To come: TDE, IBS/TDC, AISMC and baselines (issue 4), IMPC (issue 6), HIMPC and task-space
//! baselines (issue 7).

#![warn(missing_docs)]

mod error;
mod interface;
pub mod pd;

pub use error::{ControlError, ControlResult};
pub use interface::{Controller, JointTarget, Measurement, ReferenceSample, TaskKind, TaskTarget};
