//! Tasks and task hierarchies (Sec. 4.2, (4.1)–(4.3)): what the task-space controllers (HIMPC,
//! HIQP, OSF, TDEOSF, HQP) track.
//!
//! A task maps q to coordinates xᵢ = fᵢ(q) with Jacobian Jᵢ = ∂fᵢ/∂q (4.1)–(4.2), from the
//! model's kinematics (exact, Assumption 3), and has target dynamics (4.3)
//! ẍ̃ + K_V ẋ̃ + K_P x̃ = 0 with diagonal gains. Kinds:
//! - **position** of a frame's origin along chosen world axes (rows of the linear Jacobian);
//! - **orientation** of a frame: the error x̃ = log(R R_dᵀ) (world-frame rotation vector, zero at
//!   the target), its rate ω − ω_d with ω = J_ω q̇ (the angular rows of the frame Jacobian). Its
//!   time derivative is ω − ω_d only to first order in x̃, which is what (4.3) needs near the
//!   target;
//! - **joint** positions of chosen joints (rows of the identity).
//!
//! A hierarchy is a list of tasks with levels 1 … r (1 = highest), every level with at least one
//! task. Rows are stacked in task order, tasks sorted by level. [`Tasks::evaluate`] fills a
//! preallocated [`TaskState`] without allocating.
//!
//! The task-space controllers that are not predictive live beside the model: the model-based
//! baselines OSF ([`osf`]) and HQP ([`hqp`]), and the model-free TDEOSF ([`tdeosf`]). They are
//! re-exported at the crate root (`tdectl_control::osf`, …), the path the other crates use; HIMPC
//! is in the predictive family ([`crate::himpc`]).

pub mod hqp;
mod model;
pub mod osf;
pub mod tdeosf;

pub use model::{BoundState, TaskBound, TaskSpec, TaskState, Tasks};
