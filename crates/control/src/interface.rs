//! The controller interface (docs/ARCHITECTURE.md, "Interfaces to keep stable").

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
    /// Pointing of a frame's axis (2 DoF, rotation about the axis left free): the world direction
    /// a = R·`axis` of the frame's unit axis, by its components along two world directions
    /// `basis`, x = [b₁·a, b₂·a]. With b₁, b₂ orthogonal to a target direction d the target is
    /// x_d = [b₁·d, b₂·d] = 0 and the task is met when a = d (on the hemisphere about d).
    Pointing {
        /// Frame (link) name.
        frame: String,
        /// The pointed axis in the frame's coordinates (unit).
        axis: [f64; 3],
        /// b₁, b₂: world unit vectors, orthogonal to each other.
        basis: [[f64; 3]; 2],
    },
}

impl TaskKind {
    /// Number of task coordinates.
    pub fn dim(&self) -> usize {
        match self {
            Self::Position { axes, .. } => axes.len(),
            Self::Orientation { .. } => 3,
            Self::Joint { joints } => joints.len(),
            Self::Pointing { .. } => 2,
        }
    }

    /// A frame-attached task's frame.
    pub fn frame(&self) -> Option<&str> {
        match self {
            Self::Position { frame, .. } | Self::Orientation { frame } | Self::Pointing { frame, .. } => {
                Some(frame)
            }
            Self::Joint { .. } => None,
        }
    }
}

/// The coordinates [b₁·a, b₂·a] of a pointing task with frame rotation `rotation` (world from frame):
/// a = R·`axis` (see [`TaskKind::Pointing`]).
pub fn pointing_coordinates(
    rotation: &nalgebra::Matrix3<f64>,
    axis: &[f64; 3],
    basis: &[[f64; 3]; 2],
) -> [f64; 2] {
    let a = rotation * nalgebra::Vector3::from(*axis);
    basis.map(|b| nalgebra::Vector3::from(b).dot(&a))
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
    /// Future samples at `time + i·T_s`, i = 1, 2, …, for predictive controllers: the closed
    /// loop fills as many as [`Controller::preview`] asks for (their own `preview` is empty).
    /// Empty for controllers that need none.
    pub preview: Vec<ReferenceSample>,
}

impl ReferenceSample {
    /// A sample with a joint target and nothing else.
    pub fn joint(time: f64, target: JointTarget) -> Self {
        Self { time, joint: Some(target), tasks: Vec::new(), preview: Vec::new() }
    }

    /// A sample with task targets and nothing else.
    pub fn tasks(time: f64, tasks: Vec<TaskTarget>) -> Self {
        Self { time, joint: None, tasks, preview: Vec::new() }
    }
}

/// One QP a controller solved in its last step, borrowed from the controller's buffers: the
/// problem min ½xᵀHx + fᵀx s.t. Aₑx = bₑ, l ≤ Cx ≤ u, lb ≤ x ≤ ub of [`tdectl_qp`], and what came
/// out. Lets a runner dump the QPs for replay in another solver.
#[derive(Debug)]
pub struct QpSnapshot<'a> {
    /// Which QP of the controller, e.g. `impc` or `impc_soft`: H, Aₑ and C are the same for every
    /// snapshot of one name when `constant_matrices` is set.
    pub name: &'a str,
    /// Whether H, Aₑ and C stay the same from step to step (only f and the bounds change).
    pub constant_matrices: bool,
    /// Hessian.
    pub h: &'a nalgebra::DMatrix<f64>,
    /// Linear term.
    pub f: &'a DVector<f64>,
    /// Equality matrix (0 rows when there is none).
    pub a_eq: &'a nalgebra::DMatrix<f64>,
    /// Equality right-hand side.
    pub b_eq: &'a DVector<f64>,
    /// Constraint rows.
    pub c: &'a nalgebra::DMatrix<f64>,
    /// Lower row bounds (−∞ allowed).
    pub l: &'a DVector<f64>,
    /// Upper row bounds (+∞ allowed).
    pub u: &'a DVector<f64>,
    /// Lower variable bounds.
    pub lb: &'a DVector<f64>,
    /// Upper variable bounds.
    pub ub: &'a DVector<f64>,
    /// The solution (or best iterate).
    pub x: &'a DVector<f64>,
    /// Solver status.
    pub status: tdectl_qp::Status,
    /// Active-set iterations.
    pub iterations: usize,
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

    /// How many future reference samples `step` wants in [`ReferenceSample::preview`] (0 for a
    /// controller that does not predict).
    fn preview(&self) -> usize {
        0
    }

    /// Calls `visit` once for every QP solved in the last `step`, in the order solved.
    fn visit_qps(&self, _visit: &mut dyn FnMut(&QpSnapshot<'_>)) {}
}
