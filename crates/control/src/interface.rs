//! The controller interface (DESIGN.md, "Interfaces to keep stable").

use crate::error::{ControlError, ControlResult};
use nalgebra::DVector;

/// What a controller sees each sampling period, as it would on hardware.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// Time of the sample, s.
    pub time: f64,
    /// Joint positions (quantized, possibly noisy), rad or m.
    pub q: DVector<f64>,
    /// Joint velocity estimate (backward difference, Sec. 2.4.1), rad/s.
    pub v: DVector<f64>,
    /// Joint acceleration estimate (second backward difference, Sec. 2.4.1), rad/s².
    pub a: DVector<f64>,
    /// Torque applied during the previous period τ₀ (what the drives reported), N·m.
    pub tau_prev: DVector<f64>,
}

impl Measurement {
    /// All zeros for `n` joints.
    pub fn zeros(n: usize) -> Self {
        Self {
            time: 0.0,
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            a: DVector::zeros(n),
            tau_prev: DVector::zeros(n),
        }
    }

    /// Check sizes and finiteness (a controller calls this first in `step`).
    pub fn check(&self, n: usize) -> ControlResult<()> {
        for (field, x) in [
            ("measurement.q", &self.q),
            ("measurement.v", &self.v),
            ("measurement.a", &self.a),
            ("measurement.tau_prev", &self.tau_prev),
        ] {
            if x.len() != n {
                return Err(ControlError::Input {
                    field,
                    reason: format!("length {}, expected {n}", x.len()),
                });
            }
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(ControlError::Input {
                    field,
                    reason: format!("entry {i} = {} is not finite", x[i]),
                });
            }
        }
        if !self.time.is_finite() {
            return Err(ControlError::Input {
                field: "measurement.time",
                reason: format!("{} is not finite", self.time),
            });
        }
        Ok(())
    }
}

/// Desired joint motion.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTarget {
    /// Position, rad or m.
    pub q: DVector<f64>,
    /// Velocity.
    pub v: DVector<f64>,
    /// Acceleration.
    pub a: DVector<f64>,
}

impl JointTarget {
    /// At rest at zero, `n` joints.
    pub fn zeros(n: usize) -> Self {
        Self { q: DVector::zeros(n), v: DVector::zeros(n), a: DVector::zeros(n) }
    }
}

/// What a task coordinate vector means.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskKind {
    /// World-frame position of a frame's origin along the listed axes (0 = x, 1 = y, 2 = z).
    Position {
        /// Frame (link) name.
        frame: String,
        /// Axes, in the order of the task coordinates.
        axes: Vec<usize>,
    },
    /// World-frame orientation of a frame: `x` is the target as a rotation vector (axis·angle,
    /// world frame), `v` and `a` the target angular velocity and acceleration (world frame).
    Orientation {
        /// Frame (link) name.
        frame: String,
    },
    /// Joint positions of the listed joints.
    Joint {
        /// Joint indices (q order).
        joints: Vec<usize>,
    },
}

/// Desired motion of one task at one priority level.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskTarget {
    /// Short name for logs, e.g. `ee_xy`.
    pub name: String,
    /// Meaning of the coordinates.
    pub kind: TaskKind,
    /// Priority level, 1 = highest.
    pub level: usize,
    /// Target coordinates.
    pub x: DVector<f64>,
    /// Target velocity.
    pub v: DVector<f64>,
    /// Target acceleration.
    pub a: DVector<f64>,
}

/// The reference at one sampling instant: a joint-space target, task-space targets, or both.
/// Shapes are fixed for a run: a reference generator allocates one sample and refills it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSample {
    /// Time of the sample, s.
    pub time: f64,
    /// Joint-space target, if the reference has one.
    pub joint: Option<JointTarget>,
    /// Task-space targets in priority order (level 1 first).
    pub tasks: Vec<TaskTarget>,
}

/// A controller: one call of [`Controller::step`] per sampling period. Parameters come from a
/// config struct with the dissertation's defaults and are checked at construction; `step`
/// allocates nothing, and never returns a non-finite torque or one beyond the limits it was
/// given.
pub trait Controller: Send {
    /// Short name for logs and reports, e.g. `pd`, `aismc`.
    fn name(&self) -> &str;

    /// Number of joints the controller was built for.
    fn nv(&self) -> usize;

    /// Back to the state after construction.
    fn reset(&mut self);

    /// The torque command for this period.
    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>>;

    /// Names of the internal signals worth logging (sliding variables, gains, QP iterations…).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// Current values of those signals, written into `out` (length = `diagnostic_names().len()`).
    fn diagnostics(&self, _out: &mut [f64]) {}
}
