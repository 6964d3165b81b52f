//! `tdectl-control`: the [`Controller`] trait, what a controller sees ([`Measurement`],
//! [`ReferenceSample`]) and the controllers of the dissertation and their baselines.
//!
//! The source is grouped by family, one folder each:
//! - `joint/` — joint-space control: time-delay estimation ([`tde`]; the TDE inertia from a model,
//!   a diagnostic for every TDE controller, [`tde_inertia`]), IBS/TDC ([`ibs`]), AISMC
//!   ([`aismc`]), ASMC/TSMC ([`asmc`]), ABS ([`abs`]), computed torque ([`computed_torque`]), PD
//!   ([`pd`]);
//! - `predictive/` — MPC on the TDE model: IMPC ([`impc`], Ch. 3) and HIMPC/HIQP ([`himpc`], Ch. 4);
//! - `task/` — the task model ([`task`]: task specifications, hierarchies, their evaluation) and
//!   the non-predictive task-space controllers OSF ([`osf`]), TDEOSF ([`tdeosf`]), HQP ([`hqp`]);
//! - `linalg/` — the algebraic Riccati equations CARE/DARE ([`riccati`]).
//!
//! Every controller module is re-exported at the crate root, so a path names the controller and
//! not the folder (`tdectl_control::aismc::Aismc`, `tdectl_control::impc::ImpcConfig`); the
//! family modules are private, which leaves one public path per item. `task` is the exception:
//! it is both the public task-model module and the folder of its controllers, so
//! `task::osf` is the same module as [`osf`].
//!
//! Four files stay at the root because every family uses them and none owns them: the interface
//! (`interface.rs`: [`Controller`], [`Measurement`], [`ReferenceSample`], [`QpSnapshot`], the
//! targets), the error type (`error.rs`: [`ControlError`]), the crate-private parameter checks,
//! torque clamping and torque-rate window (`common.rs`), and the torque-rate limit for any
//! controller ([`rate_limit`]: a wrapper clamping the rate after the law; IMPC and HIMPC take the
//! same limit as bounds of their QPs instead). The design — which crate owns what and the interfaces to
//! keep stable — is described in docs/ARCHITECTURE.md.

#![warn(missing_docs)]

mod common;
mod error;
mod interface;
mod joint;
mod linalg;
mod predictive;
pub mod rate_limit;
pub mod task;

pub use joint::{abs, aismc, asmc, computed_torque, ibs, pd, tde, tde_adaptive, tde_inertia};
pub use linalg::riccati;
pub use predictive::{himpc, impc, margin};
pub use task::{hqp, osf, tdeosf};

pub use error::{ControlError, ControlResult};
pub use interface::{
    pointing_coordinates, Controller, JointTarget, Measurement, QpSnapshot, ReferenceSample, TaskKind,
    TaskTarget,
};
