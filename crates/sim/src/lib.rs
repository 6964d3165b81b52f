//! `tdectl-sim`: the simulated robot the controllers run on, and the closed loop.
//!
//! - [`Plant`]: true rigid-body dynamics plus joint friction and actuator saturation, a
//!   zero-order hold and RK4 sub-steps; external torques.
//! - [`Sensors`]: quantized, optionally noisy encoders; q̇, q̈ by backward differences (Sec. 2.4.1).
//! - [`Disturbances`]: step, impulse, sinusoid, band-limited noise.
//! - [`mod@reference`]: trajectories with analytic velocity and acceleration.
//! - [`ClosedLoop`]: measure → controller step (timed) → saturate → plant, with payload events.

#![warn(missing_docs)]

mod closed_loop;
mod disturbance;
mod error;
mod fault;
mod plant;
pub mod reference;
mod sensor;

pub use closed_loop::{ClosedLoop, LoopSettings, LoopStatus, PayloadAction, PayloadEvent, StepRecord};
pub use disturbance::{Disturbance, DisturbanceKind, Disturbances};
pub use error::{SimError, SimResult};
pub use fault::{Fault, FaultKind, MeasuredField, SafeAction, Watchdog};
pub use plant::{Friction, Plant, PlantSettings};
pub use sensor::{Differentiation, SensorSettings, Sensors};
