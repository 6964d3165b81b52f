//! Reference trajectories: position, velocity and acceleration given analytically, smooth from
//! rest (or time-scaled so that they start at rest).

use tdectl_control::ReferenceSample;

/// A reference trajectory. `template` allocates the sample once; `sample` refills it without
/// allocating.
pub trait Reference: Send + Sync {
    /// A sample with this reference's shapes (joint target and/or task targets).
    fn template(&self) -> ReferenceSample;
    /// The reference at time `t` (s) into `out` (made by `template`).
    fn sample(&self, t: f64, out: &mut ReferenceSample);
    /// One line for logs and reports.
    fn describe(&self) -> String;
}
