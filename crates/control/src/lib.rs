//! `tdectl-control`: the [`Controller`] trait, what a controller sees ([`Measurement`],
//! [`ReferenceSample`]) and the controllers.
//!
//! Done: the interface (with a reference preview for predictive controllers and
//! [`QpSnapshot`]s of the QPs a step solved), TDE ([`tde`]), IBS/TDC ([`ibs`]), AISMC
//! ([`aismc`]), ASMC/TSMC ([`asmc`]), ABS ([`abs`]), computed torque, PD, CARE/DARE
//! ([`riccati`]) and IMPC ([`impc`], Ch. 3). To come: HIMPC and the task-space baselines
//! (issue 7).

#![warn(missing_docs)]

pub mod abs;
pub mod aismc;
pub mod asmc;
mod common;
pub mod computed_torque;
mod error;
pub mod himpc;
pub mod hqp;
pub mod ibs;
pub mod impc;
mod interface;
pub mod osf;
pub mod pd;
pub mod riccati;
pub mod task;
pub mod tde;
pub mod tdeosf;

pub use error::{ControlError, ControlResult};
pub use interface::{
    Controller, JointTarget, Measurement, QpSnapshot, ReferenceSample, TaskKind, TaskTarget,
};
