//! `tdectl-sim`: the simulated robot the controllers run on.
//!
//! Done: the [`Plant`] — true rigid-body dynamics plus joint friction, actuator saturation and a
//! zero-order hold with RK4 sub-steps. Still to come (issue 3): disturbances, payload schedules,
//! sensors (quantization, finite differences), references and the closed loop.

#![warn(missing_docs)]

mod error;
mod plant;
pub mod reference;

pub use error::{SimError, SimResult};
pub use plant::{Friction, Plant, PlantSettings};
