//! `tdectl-model`: robot models from URDF and their rigid-body kinematics and dynamics.
//!
//! Shaped like Pinocchio: an immutable [`Model`] (loaded once) and a preallocated [`Data`]
//! workspace (one per thread); the algorithms are free functions over both, validate their
//! inputs, write their results into `Data` and never allocate.
//!
//! ```
//! use tdectl_model::{robots, Data, crba, rnea};
//! let model = robots::load("planar3").unwrap();
//! let mut data = Data::new(&model);
//! let q = [0.1, 0.5, -0.3];
//! let m = crba(&model, &mut data, &q).unwrap().clone();
//! let tau = rnea(&model, &mut data, &q, &[0.0; 3], &[1.0, 0.0, 0.0]).unwrap();
//! assert!((tau[0] - m[(0, 0)]).abs() < 1e-12); // horizontal arm at rest: τ = M q̈
//! ```
//!
//! Conventions: SI units; spatial vectors stack linear over angular; frame Jacobians and J̇q̇ are
//! LOCAL_WORLD_ALIGNED (at the frame origin, in world axes); joint order = document order of the
//! URDF's movable joints.

#![warn(missing_docs)]

pub mod analysis;
mod data;
mod dynamics;
mod error;
mod kinematics;
mod model;
pub mod regressor;
pub mod robots;
pub mod spatial;
pub mod urdf;

pub use data::Data;
pub use dynamics::{
    aba, coriolis_matrix, crba, gravity_torque, kinetic_energy, nonlinear_effects, potential_energy, rnea,
};
pub use error::{check_vector, ModelError, Result};
pub use kinematics::{forward_kinematics, frame_jacobian, frame_jdot_qdot, frame_placement};
pub use model::{Frame, FrameId, Joint, JointKind, JointLimits, Model, Payload, PayloadId};
