//! Reference trajectories: position, velocity and acceleration given analytically, smooth from
//! rest (or time-scaled so that they start at rest).
//!
//! Joint references ([`JointSinusoid`], [`SetPoint`], [`JointWaypoints`], [`CsvTrajectory`]) fill
//! `ReferenceSample::joint` and leave `tasks` empty; task references ([`CartesianWaypoints`],
//! [`Rt1`]–[`Rt4`]) fill `tasks` and leave `joint` `None`.
//!
//! Time laws used here (all at least C², so q, q̇, q̈ are continuous):
//! - rest-to-rest segments: the quintic minimum-jerk law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ ∈ [0, 1],
//!   with s′ = s″ = 0 at both ends;
//! - periodic signals: a start-up time warp φ(t) with φ̇ rising from 0 to 1 along s over the ramp,
//!   then φ(t) = t − ramp/2 (see [`JointSinusoid`]).
//!
//! Every constructor validates its input and returns a [`ReferenceError`] naming the field and the
//! value; `sample` never allocates and never panics (a `t` before the start gives the start; an
//! `out` not made by `template` is replaced by a fresh template, which allocates once).

mod cartesian;
mod csv;
mod hierarchy;
mod joint;
mod profile;
mod tasks;

pub use cartesian::CartesianWaypoints;
pub use csv::CsvTrajectory;
pub use hierarchy::{Centre, Goal, Segment, TaskDefinition, TaskReference};
pub use joint::{JointSinusoid, JointWaypoints, SetPoint, WaypointProfile};
pub use tasks::{PlanarCircle, PlanarCircleParams, Rt1, Rt2, Rt3, Rt3Params, Rt4, Rt4Params};

use std::fmt::Debug;
use std::path::PathBuf;
use tdectl_control::{JointTarget, ReferenceSample, TaskTarget};
use tdectl_model::{Model, ModelError};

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

/// The tasks of another reference down to a priority level (level 1 … `level`): to study a
/// hierarchy with its lower levels removed. `sample` allocates nothing (a scratch sample of the
/// full reference is kept behind a mutex).
pub struct UpToLevel {
    inner: Box<dyn Reference>,
    level: usize,
    scratch: std::sync::Mutex<ReferenceSample>,
}

impl UpToLevel {
    /// Keep the tasks of `inner` with level ≤ `level` (≥ 1).
    pub fn new(inner: Box<dyn Reference>, level: usize) -> ReferenceResult<Self> {
        let full = inner.template();
        let kept = full.tasks.iter().filter(|t| t.level <= level).count();
        if level == 0 || kept == 0 {
            return Err(param("levels".to_string(), level as f64, "keep at least level 1".to_string()));
        }
        Ok(Self { inner, level, scratch: std::sync::Mutex::new(full) })
    }
}

impl Reference for UpToLevel {
    fn template(&self) -> ReferenceSample {
        let mut t = self.inner.template();
        t.tasks.retain(|k| k.level <= self.level);
        t
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let mut full = match self.scratch.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        };
        self.inner.sample(t, &mut full);
        if out.tasks.len() != full.tasks.iter().filter(|k| k.level <= self.level).count() {
            let preview = std::mem::take(&mut out.preview);
            *out = self.template();
            out.preview = preview;
        }
        out.time = t;
        out.joint = None;
        for (o, f) in out.tasks.iter_mut().zip(full.tasks.iter().filter(|k| k.level <= self.level)) {
            o.x.copy_from(&f.x);
            o.v.copy_from(&f.v);
            o.a.copy_from(&f.a);
        }
    }

    fn describe(&self) -> String {
        format!("{} (levels 1 … {})", self.inner.describe(), self.level)
    }
}

/// Errors from building or checking a reference: each names the field (or line and column) and
/// the value.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// A constructor argument outside its domain.
    #[error("invalid reference parameter {field} = {value}: {reason}")]
    Parameter {
        /// The argument, e.g. `period` or `times[2]`.
        field: String,
        /// Its value, formatted.
        value: String,
        /// The domain.
        reason: String,
    },
    /// A bad cell or header in a CSV trajectory.
    #[error("{origin}: line {line}, column {column}: '{value}': {reason}")]
    Csv {
        /// The file path, or `<text>`.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column and its header name, e.g. `3 (q1)`.
        column: String,
        /// The cell as written.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A CSV file could not be read.
    #[error("cannot read reference file '{path}': {source}")]
    Io {
        /// The path as given.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The robot model rejected a query (unknown frame, wrong length, …).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A joint reference beyond a joint limit (from [`check_joint_limits`]).
    #[error("joint {joint} {quantity} reference {value} at t = {time} s is beyond its limit {limit}")]
    JointLimit {
        /// Joint name.
        joint: String,
        /// `position` or `velocity`.
        quantity: &'static str,
        /// Time of the first violation, s.
        time: f64,
        /// The reference value there (rad, rad/s, m or m/s).
        value: f64,
        /// The limit crossed (the bound's value, signed for positions).
        limit: f64,
    },
}

/// Result alias of this module.
pub type ReferenceResult<T> = std::result::Result<T, ReferenceError>;

/// Check a joint reference against the model's position and velocity limits, sampling every
/// 1 ms over `[0, duration]` (and at `duration`). The error names the first joint, time and
/// value beyond a limit.
pub fn check_joint_limits(reference: &dyn Reference, model: &Model, duration: f64) -> ReferenceResult<()> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(param("duration", duration, "must be finite and non-negative"));
    }
    let mut out = reference.template();
    let n = match &out.joint {
        Some(j) => j.q.len(),
        None => {
            return Err(param(
                "reference",
                reference.describe(),
                "has no joint target (a task-space reference cannot be checked against joint limits)",
            ))
        }
    };
    if n != model.nv() {
        return Err(param(
            "reference",
            format!("{n} joints"),
            format!("the model '{}' has {} joints", model.name(), model.nv()),
        ));
    }
    let dt = 1e-3;
    let steps = (duration / dt + 1e-9).floor() as usize;
    let times = (0..=steps).map(|k| k as f64 * dt).chain((steps as f64 * dt < duration).then_some(duration));
    for t in times {
        reference.sample(t, &mut out);
        let Some(target) = &out.joint else { continue };
        for (i, joint) in model.joints().iter().enumerate() {
            let (q, v) = (target.q[i], target.v[i]);
            let lim = &joint.limits;
            let bad_position = if q.is_nan() || q < lim.lower {
                Some(lim.lower)
            } else if q > lim.upper {
                Some(lim.upper)
            } else {
                None
            };
            if let Some(limit) = bad_position {
                return Err(ReferenceError::JointLimit {
                    joint: joint.name.clone(),
                    quantity: "position",
                    time: t,
                    value: q,
                    limit,
                });
            }
            if v.is_nan() || v.abs() > lim.velocity {
                return Err(ReferenceError::JointLimit {
                    joint: joint.name.clone(),
                    quantity: "velocity",
                    time: t,
                    value: v,
                    limit: lim.velocity,
                });
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Validation helpers shared by the constructors.

pub(crate) fn param(
    field: impl Into<String>,
    value: impl Debug,
    reason: impl Into<String>,
) -> ReferenceError {
    ReferenceError::Parameter { field: field.into(), value: format!("{value:?}"), reason: reason.into() }
}

/// A finite number.
pub(crate) fn finite(field: &str, x: f64) -> ReferenceResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(param(field, x, "must be finite"))
    }
}

/// A finite, strictly positive number.
pub(crate) fn positive(field: &str, x: f64) -> ReferenceResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(param(field, x, "must be positive and finite"))
    }
}

/// A non-empty vector of finite numbers (of length `len` if given).
pub(crate) fn finite_vec(field: &str, x: &[f64], len: Option<usize>) -> ReferenceResult<Vec<f64>> {
    if x.is_empty() {
        return Err(param(field, x, "must not be empty"));
    }
    if let Some(n) = len {
        if x.len() != n {
            return Err(param(field, x, format!("has {} entries, expected {n}", x.len())));
        }
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(param(format!("{field}[{i}]"), x[i], "must be finite"));
    }
    Ok(x.to_vec())
}

/// Finite, non-negative, strictly increasing times (at least `min_len` of them).
pub(crate) fn increasing_times(field: &str, times: &[f64], min_len: usize) -> ReferenceResult<Vec<f64>> {
    if times.len() < min_len {
        return Err(param(field, times, format!("needs at least {min_len} entries")));
    }
    for (i, &t) in times.iter().enumerate() {
        if !t.is_finite() || t < 0.0 {
            return Err(param(format!("{field}[{i}]"), t, "must be finite and non-negative"));
        }
        if i > 0 && t <= times[i - 1] {
            return Err(param(
                format!("{field}[{i}]"),
                t,
                format!("times must be strictly increasing (previous: {})", times[i - 1]),
            ));
        }
    }
    Ok(times.to_vec())
}

// ---------------------------------------------------------------------------------------------
// Sample shapes.

/// A joint-only sample for `n` joints.
pub(crate) fn joint_template(n: usize) -> ReferenceSample {
    ReferenceSample::joint(0.0, JointTarget::zeros(n))
}

/// The joint target of `out`, first re-made (allocating) if `out` does not have `n` joints.
pub(crate) fn joint_out(out: &mut ReferenceSample, n: usize, t: f64) -> Option<&mut JointTarget> {
    let ok = out.tasks.is_empty()
        && out.joint.as_ref().is_some_and(|j| j.q.len() == n && j.v.len() == n && j.a.len() == n);
    if !ok {
        *out = joint_template(n);
    }
    out.time = t;
    out.joint.as_mut()
}

/// Check that `out` holds task targets of dimensions `dims` and no joint target; re-make it from
/// `template` otherwise.
pub(crate) fn task_out(
    out: &mut ReferenceSample,
    dims: &[usize],
    t: f64,
    template: impl FnOnce() -> ReferenceSample,
) {
    let ok = out.joint.is_none()
        && out.tasks.len() == dims.len()
        && out.tasks.iter().zip(dims).all(|(k, &d)| k.x.len() == d && k.v.len() == d && k.a.len() == d);
    if !ok {
        *out = template();
    }
    out.time = t;
}

/// Write x, v, a into a task target (lengths already checked).
pub(crate) fn write_task(task: &mut TaskTarget, x: &[f64], v: &[f64], a: &[f64]) {
    for (dst, src) in [(&mut task.x, x), (&mut task.v, v), (&mut task.a, a)] {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
    }
}

/// Format a vector for `describe`.
pub(crate) fn fmt_vec(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|v| format!("{v:.4}")).collect();
    format!("[{}]", parts.join(", "))
}
