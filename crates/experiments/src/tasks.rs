//! A scenario's `[[tasks]]`: a task hierarchy on any robot, each task with its kind, level,
//! gains (4.3), weight and its own reference as segments (docs/scenarios.md, "Task hierarchies").
//! The entries are expanded (a `pose` is a position and an orientation task on one level),
//! sorted by level (stably) and turned into the reference of
//! [`tdectl_sim::reference::TaskReference`]; their targets are checked before the run against the
//! arm's reach and the joint limits.

use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tdectl_control::task::TaskBound;
use tdectl_control::{ReferenceSample, TaskKind};
use tdectl_model::Model;
use tdectl_sim::reference::{Centre, CsvTrajectory, Goal, Reference, Segment, TaskDefinition, TaskReference};

/// One `[[tasks]]` entry.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskEntry {
    /// Name in logs and messages.
    pub name: String,
    /// `position`, `orientation`, `pose`, `pointing` or `joint`.
    pub kind: String,
    /// The frame of a position, orientation, pose or pointing task.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    /// Position: the world axes tracked (`"x"`, `"y"`, `"z"`; default all three).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axes: Option<Vec<String>>,
    /// Pointing: the pointed axis in the frame's coordinates (default [0, 0, 1]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// Joint: joint names or 0-based indices.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<Vec<JointRef>>,
    /// Priority level, 1 = highest.
    pub level: usize,
    /// K_P of (4.3), 1/s² (default: 200 for the first task, 50 for the others, Tables 4.1 / 4.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<f64>,
    /// K_V of (4.3), 1/s (default: 10, then 5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kv: Option<f64>,
    /// The task's weight within its level's cost, HIMPC and HIQP only (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// The target as one segment (default: hold the start value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<SegmentEntry>,
    /// The target as a sequence of segments (instead of `reference`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentEntry>,
    /// An inequality task: lower bounds per coordinate (omitted: none); with `upper`, in place of
    /// a reference and gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<Vec<f64>>,
    /// An inequality task: upper bounds per coordinate (omitted: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<Vec<f64>>,
    /// An inequality task: τ_b of the bounded look-ahead x + τ_b ẋ, s (default 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<f64>,
}

impl TaskEntry {
    /// A bound (`lower` / `upper`) rather than a target.
    pub fn is_inequality(&self) -> bool {
        self.lower.is_some() || self.upper.is_some()
    }
}

/// A joint by name or 0-based index.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(untagged)]
pub enum JointRef {
    /// 0-based index in q.
    Index(usize),
    /// The URDF joint name.
    Name(String),
}

/// One segment of a task's target (module docs of [`tdectl_sim::reference::TaskReference`]).
/// Lengths in m, angles in rad, times in s.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentEntry {
    /// Keep the start value (`duration` omitted: to the end of the run).
    Hold {
        /// s.
        #[serde(default)]
        duration: Option<f64>,
    },
    /// Jump to `to` (or start + `by`) and hold it.
    SetPoint {
        /// Absolute value.
        #[serde(default)]
        to: Option<Vec<f64>>,
        /// Offset from the start.
        #[serde(default)]
        by: Option<Vec<f64>>,
        /// s (omitted: to the end of the run).
        #[serde(default)]
        duration: Option<f64>,
    },
    /// Rest to rest to `to` (or start + `by`) in `duration`, minimum jerk; a straight line for a
    /// position, the geodesic for an orientation, the great circle for a pointing direction.
    Move {
        /// Absolute value.
        #[serde(default)]
        to: Option<Vec<f64>>,
        /// Offset from the start.
        #[serde(default)]
        by: Option<Vec<f64>>,
        /// s.
        duration: f64,
    },
    /// Rest to rest on a circular arc through the start point (position tasks), minimum jerk on
    /// the angle.
    Arc {
        /// The centre, m (world).
        #[serde(default)]
        centre: Option<[f64; 3]>,
        /// The centre as an offset from the start point, m.
        #[serde(default)]
        centre_offset: Option<[f64; 3]>,
        /// With `radius`: the centre lies `radius` from the start towards this point (in the
        /// plane), m.
        #[serde(default)]
        towards: Option<[f64; 3]>,
        /// With `towards`: the radius, m.
        #[serde(default)]
        radius: Option<f64>,
        /// The plane's normal (default [0, 0, 1]).
        #[serde(default)]
        normal: Option<[f64; 3]>,
        /// Turns, signed (positive counter-clockwise about `normal`; default 1).
        #[serde(default)]
        turns: Option<f64>,
        /// s.
        duration: f64,
    },
    /// The same circle at a constant period after a start-up warp, to the end of the run.
    Circle {
        /// As for `arc`.
        #[serde(default)]
        centre: Option<[f64; 3]>,
        /// As for `arc`.
        #[serde(default)]
        centre_offset: Option<[f64; 3]>,
        /// As for `arc`.
        #[serde(default)]
        towards: Option<[f64; 3]>,
        /// As for `arc`.
        #[serde(default)]
        radius: Option<f64>,
        /// As for `arc`.
        #[serde(default)]
        normal: Option<[f64; 3]>,
        /// One turn, s.
        period: f64,
        /// Clockwise about `normal` (default counter-clockwise).
        #[serde(default)]
        clockwise: bool,
        /// Start-up ramp of the warp, s (default 1).
        #[serde(default)]
        ramp: Option<f64>,
    },
    /// x₀ + A sin(2π φ(t)/T) per coordinate, to the end of the run (position and joint tasks).
    Sinusoid {
        /// A per coordinate.
        amplitude: Vec<f64>,
        /// T, s.
        period: f64,
        /// Start-up ramp, s (default 1).
        #[serde(default)]
        ramp: Option<f64>,
        /// The centre (default: the start value).
        #[serde(default)]
        center: Option<Vec<f64>>,
    },
    /// Through `points` at `times` (s after the segment's start).
    Waypoints {
        /// s, increasing, > 0.
        times: Vec<f64>,
        /// One per time.
        points: Vec<Vec<f64>>,
        /// Points are offsets from the start (default false).
        #[serde(default)]
        relative: bool,
        /// `"minimum_jerk"` (stop at every point, default) or `"quintic"` (through them).
        #[serde(default)]
        profile: Option<String>,
    },
    /// A CSV file (header `t,<c1>,…`, one column per task coordinate; times s after the
    /// segment's start), relative to the scenario file.
    Csv {
        /// Path.
        path: PathBuf,
        /// Values are offsets from the start (default false).
        #[serde(default)]
        relative: bool,
    },
}

/// A task after expansion.
struct Expanded {
    def: TaskDefinition,
}

fn bad(key: String, value: impl std::fmt::Debug, reason: impl Into<String>) -> ExperimentError {
    ExperimentError::Scenario { key, value: format!("{value:?}"), reason: reason.into() }
}

fn frame_of(e: &TaskEntry, key: &str, model: &Model) -> ExperimentResult<String> {
    let Some(f) = &e.frame else {
        return Err(bad(format!("{key}.frame"), "(missing)", format!("a {} task names its frame", e.kind)));
    };
    model.frame_id(f).map_err(|err| bad(format!("{key}.frame"), f, err.to_string()))?;
    Ok(f.clone())
}

fn axes_of(e: &TaskEntry, key: &str) -> ExperimentResult<Vec<usize>> {
    let Some(axes) = &e.axes else { return Ok(vec![0, 1, 2]) };
    let mut out = Vec::new();
    for a in axes {
        let i = match a.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Err(bad(format!("{key}.axes"), axes, "axes are \"x\", \"y\", \"z\"")),
        };
        if out.contains(&i) {
            return Err(bad(format!("{key}.axes"), axes, "each axis once"));
        }
        out.push(i);
    }
    if out.is_empty() {
        return Err(bad(format!("{key}.axes"), axes, "at least one axis"));
    }
    Ok(out)
}

fn joints_of(e: &TaskEntry, key: &str, model: &Model) -> ExperimentResult<Vec<usize>> {
    let Some(joints) = &e.joints else {
        return Err(bad(
            format!("{key}.joints"),
            "(missing)",
            "a joint task lists its joints (names or indices)",
        ));
    };
    let mut out = Vec::new();
    for j in joints {
        let i = match j {
            JointRef::Index(i) if *i < model.nv() => *i,
            JointRef::Index(i) => {
                return Err(bad(format!("{key}.joints"), i, format!("indices are 0 … {}", model.nv() - 1)))
            }
            JointRef::Name(n) => model.joints().iter().position(|j| &j.name == n).ok_or_else(|| {
                bad(
                    format!("{key}.joints"),
                    n,
                    format!(
                        "no such joint; the robot's are {}",
                        model.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                )
            })?,
        };
        if out.contains(&i) {
            return Err(bad(format!("{key}.joints"), joints, "each joint once"));
        }
        out.push(i);
    }
    if out.is_empty() {
        return Err(bad(format!("{key}.joints"), joints, "at least one joint"));
    }
    Ok(out)
}

fn goal(to: &Option<Vec<f64>>, by: &Option<Vec<f64>>, key: &str) -> ExperimentResult<Goal> {
    match (to, by) {
        (Some(t), None) => Ok(Goal::To(t.clone())),
        (None, Some(b)) => Ok(Goal::By(b.clone())),
        _ => Err(bad(
            key.to_string(),
            "(to / by)",
            "give exactly one of `to` (absolute) and `by` (relative to the start)",
        )),
    }
}

fn centre(
    c: &Option<[f64; 3]>,
    o: &Option<[f64; 3]>,
    towards: &Option<[f64; 3]>,
    radius: &Option<f64>,
    key: &str,
) -> ExperimentResult<Centre> {
    match (c, o, towards, radius) {
        (Some(c), None, None, None) => Ok(Centre::At(c.to_vec())),
        (None, Some(o), None, None) => Ok(Centre::Offset(o.to_vec())),
        (None, None, Some(p), Some(r)) => Ok(Centre::Towards { point: *p, radius: *r }),
        _ => Err(bad(
            key.to_string(),
            "(centre / centre_offset / towards + radius)",
            "give exactly one of `centre`, `centre_offset`, or `towards` with `radius`",
        )),
    }
}

/// A segment entry as the reference's segment (a CSV file read here, relative to `base`).
fn segment(s: &SegmentEntry, key: &str, base: &Path, dim: usize) -> ExperimentResult<Segment> {
    const Z: [f64; 3] = [0.0, 0.0, 1.0];
    Ok(match s {
        SegmentEntry::Hold { duration } => Segment::Hold { duration: *duration },
        SegmentEntry::SetPoint { to, by, duration } => {
            Segment::SetPoint { goal: goal(to, by, key)?, duration: *duration }
        }
        SegmentEntry::Move { to, by, duration } => {
            Segment::Move { goal: goal(to, by, key)?, duration: *duration }
        }
        SegmentEntry::Arc { centre: c, centre_offset, towards, radius, normal, turns, duration } => {
            Segment::Arc {
                centre: centre(c, centre_offset, towards, radius, key)?,
                normal: normal.unwrap_or(Z),
                turns: turns.unwrap_or(1.0),
                duration: *duration,
            }
        }
        SegmentEntry::Circle {
            centre: c,
            centre_offset,
            towards,
            radius,
            normal,
            period,
            clockwise,
            ramp,
        } => Segment::Circle {
            centre: centre(c, centre_offset, towards, radius, key)?,
            normal: normal.unwrap_or(Z),
            period: *period,
            direction: if *clockwise { -1.0 } else { 1.0 },
            ramp: ramp.unwrap_or(1.0),
        },
        SegmentEntry::Sinusoid { amplitude, period, ramp, center } => Segment::Sinusoid {
            amplitude: amplitude.clone(),
            period: *period,
            ramp: ramp.unwrap_or(1.0),
            center: center.clone(),
        },
        SegmentEntry::Waypoints { times, points, relative, profile } => {
            let stop = match profile.as_deref() {
                None | Some("minimum_jerk") => true,
                Some("quintic") => false,
                Some(p) => {
                    return Err(bad(format!("{key}.profile"), p, "expected \"minimum_jerk\" or \"quintic\""))
                }
            };
            Segment::Waypoints { times: times.clone(), points: points.clone(), relative: *relative, stop }
        }
        SegmentEntry::Csv { path, relative } => {
            let p = if path.is_absolute() { path.clone() } else { base.join(path) };
            Segment::Csv { trajectory: CsvTrajectory::from_path(&p, dim)?, relative: *relative }
        }
    })
}

/// A pose segment split into its position and orientation parts: `to`/`by` of six values
/// [x, y, z, rx, ry, rz]; a path segment moves the position and holds the orientation as long.
fn split_pose(s: &SegmentEntry, key: &str) -> ExperimentResult<(SegmentEntry, SegmentEntry)> {
    type Halves = (Option<Vec<f64>>, Option<Vec<f64>>);
    let halves = |v: &Option<Vec<f64>>, k: &str| -> ExperimentResult<Halves> {
        match v {
            None => Ok((None, None)),
            Some(v) if v.len() == 6 => Ok((Some(v[..3].to_vec()), Some(v[3..].to_vec()))),
            Some(v) => Err(bad(
                format!("{key}.{k}"),
                v,
                "a pose target has six values [x, y, z, rx, ry, rz] (m, rad)",
            )),
        }
    };
    let hold = |duration: Option<f64>| SegmentEntry::Hold { duration };
    Ok(match s {
        SegmentEntry::Hold { duration } => (s.clone(), hold(*duration)),
        SegmentEntry::SetPoint { to, by, duration } => {
            let ((tp, tr), (bp, br)) = (halves(to, "to")?, halves(by, "by")?);
            (
                SegmentEntry::SetPoint { to: tp, by: bp, duration: *duration },
                SegmentEntry::SetPoint { to: tr, by: br, duration: *duration },
            )
        }
        SegmentEntry::Move { to, by, duration } => {
            let ((tp, tr), (bp, br)) = (halves(to, "to")?, halves(by, "by")?);
            (
                SegmentEntry::Move { to: tp, by: bp, duration: *duration },
                SegmentEntry::Move { to: tr, by: br, duration: *duration },
            )
        }
        SegmentEntry::Arc { duration, .. } => (s.clone(), hold(Some(*duration))),
        SegmentEntry::Waypoints { times, .. } => (s.clone(), hold(times.last().copied())),
        SegmentEntry::Circle { .. } | SegmentEntry::Sinusoid { .. } => (s.clone(), hold(None)),
        SegmentEntry::Csv { .. } => {
            return Err(bad(
                format!("{key}.kind"),
                "csv",
                "a pose task takes no CSV segment: give its position and orientation as two tasks",
            ))
        }
    })
}

fn expand(s: &Scenario, model: &Model, base: &Path) -> ExperimentResult<Vec<Expanded>> {
    let mut out = Vec::new();
    for (i, e) in s.tasks.iter().enumerate().filter(|(_, e)| !e.is_inequality()) {
        let key = format!("tasks[{i}]");
        if e.name.trim().is_empty() {
            return Err(bad(format!("{key}.name"), &e.name, "a task needs a name"));
        }
        if s.tasks.iter().filter(|o| o.name == e.name).count() > 1 {
            return Err(bad(format!("{key}.name"), &e.name, "task names must be unique"));
        }
        if e.level == 0 {
            return Err(bad(format!("{key}.level"), 0, "levels start at 1 (the highest priority)"));
        }
        let entries: Vec<SegmentEntry> = match (&e.reference, e.segments.is_empty()) {
            (Some(r), true) => vec![r.clone()],
            (None, _) => e.segments.clone(),
            (Some(_), false) => {
                return Err(bad(
                    format!("{key}.reference"),
                    "(and segments)",
                    "give `reference` (one segment) or `segments`, not both",
                ))
            }
        };
        let seg_key = |k: usize| format!("{key}.segments[{k}]");
        let only = |what: &str, ok: bool| -> ExperimentResult<()> {
            if ok {
                Ok(())
            } else {
                Err(bad(format!("{key}.{what}"), e.kind.as_str(), format!("not a key of a {} task", e.kind)))
            }
        };
        only("axes", e.axes.is_none() || e.kind == "position")?;
        only("axis", e.axis.is_none() || e.kind == "pointing")?;
        only("joints", e.joints.is_none() || e.kind == "joint")?;
        only("frame", e.frame.is_none() || e.kind != "joint")?;
        let mut push = |name: String, kind: TaskKind, segs: Vec<SegmentEntry>| -> ExperimentResult<()> {
            let dim = kind.dim();
            let segments = segs
                .iter()
                .enumerate()
                .map(|(k, sg)| segment(sg, &seg_key(k), base, dim))
                .collect::<ExperimentResult<Vec<_>>>()?;
            out.push(Expanded { def: TaskDefinition { name, kind, level: e.level, segments } });
            Ok(())
        };
        match e.kind.as_str() {
            "position" => {
                let kind = TaskKind::Position { frame: frame_of(e, &key, model)?, axes: axes_of(e, &key)? };
                push(e.name.clone(), kind, entries)?;
            }
            "orientation" => {
                push(e.name.clone(), TaskKind::Orientation { frame: frame_of(e, &key, model)? }, entries)?
            }
            "pointing" => {
                let kind = TaskKind::Pointing {
                    frame: frame_of(e, &key, model)?,
                    axis: e.axis.unwrap_or([0.0, 0.0, 1.0]),
                    basis: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                };
                push(e.name.clone(), kind, entries)?;
            }
            "joint" => push(e.name.clone(), TaskKind::Joint { joints: joints_of(e, &key, model)? }, entries)?,
            "pose" => {
                let frame = frame_of(e, &key, model)?;
                let (mut pos, mut rot) = (Vec::new(), Vec::new());
                for (k, sg) in entries.iter().enumerate() {
                    let (p, r) = split_pose(sg, &seg_key(k))?;
                    pos.push(p);
                    rot.push(r);
                }
                let [position, orientation] = pose_names(&e.name);
                push(position, TaskKind::Position { frame: frame.clone(), axes: vec![0, 1, 2] }, pos)?;
                push(orientation, TaskKind::Orientation { frame }, rot)?;
            }
            other => {
                return Err(bad(
                    format!("{key}.kind"),
                    other,
                    "expected \"position\", \"orientation\", \"pose\", \"pointing\" or \"joint\"",
                ))
            }
        }
    }
    out.sort_by_key(|t| t.def.level);
    Ok(out)
}

/// The reference of a scenario's `[[tasks]]` from q0, its targets checked over the run.
pub(crate) fn task_reference(
    s: &Scenario,
    model: &Model,
    base: &Path,
    q0: &[f64],
) -> ExperimentResult<Box<dyn Reference>> {
    let tasks = expand(s, model, base)?;
    let defs: Vec<TaskDefinition> = tasks.into_iter().map(|t| t.def).collect();
    if defs.is_empty() {
        let bounds: Vec<&str> = s.tasks.iter().map(|t| t.name.as_str()).collect();
        return Err(bad(
            "tasks".into(),
            bounds,
            "only inequality tasks (lower / upper): a hierarchy needs at least one task with a target",
        ));
    }
    let reference = TaskReference::new(model, q0, &defs)?;
    check_targets(&reference, model, s.duration, s.sample_time)?;
    Ok(Box::new(reference))
}

/// One task's K_P, K_V and weight as the file gives them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaskGains {
    pub(crate) kp: Option<f64>,
    pub(crate) kv: Option<f64>,
    pub(crate) weight: Option<f64>,
}

/// The names a `[[tasks]]` entry gives the reference's tasks: its own, or for a pose its position
/// and orientation parts.
fn reference_names(e: &TaskEntry) -> Vec<String> {
    if e.kind == "pose" {
        pose_names(&e.name).to_vec()
    } else {
        vec![e.name.clone()]
    }
}

/// A pose task's two reference tasks: its position and its orientation.
fn pose_names(name: &str) -> [String; 2] {
    [format!("{name}_position"), format!("{name}_orientation")]
}

/// The `[[tasks]]` gains and weights by the name of the reference task they belong to (`None`
/// when the scenario has no `[[tasks]]`).
pub(crate) fn file_gains(s: &Scenario) -> Option<std::collections::BTreeMap<String, TaskGains>> {
    if s.tasks.is_empty() {
        return None;
    }
    let mut out = std::collections::BTreeMap::new();
    for e in s.tasks.iter().filter(|e| !e.is_inequality()) {
        for name in reference_names(e) {
            out.insert(name, TaskGains { kp: e.kp, kv: e.kv, weight: e.weight });
        }
    }
    Some(out)
}

/// τ_b of an inequality task's look-ahead x + τ_b ẋ when the file gives none, s: the approach
/// to a bound slows with this time constant.
pub const DEFAULT_LOOKAHEAD: f64 = 0.1;

/// The scenario's inequality tasks (`[[tasks]]` entries with `lower` / `upper`).
pub(crate) fn task_bounds(s: &Scenario, model: &Model) -> ExperimentResult<Vec<TaskBound>> {
    let mut out = Vec::new();
    for (i, e) in s.tasks.iter().enumerate().filter(|(_, e)| e.is_inequality()) {
        let key = format!("tasks[{i}]");
        for (k, given) in [
            ("reference", e.reference.is_some() || !e.segments.is_empty()),
            ("kp", e.kp.is_some()),
            ("kv", e.kv.is_some()),
            ("weight", e.weight.is_some()),
        ] {
            if given {
                return Err(bad(
                    format!("{key}.{k}"),
                    &e.name,
                    "an inequality task (lower / upper) has no target or gains",
                ));
            }
        }
        let kind = match e.kind.as_str() {
            "position" => TaskKind::Position { frame: frame_of(e, &key, model)?, axes: axes_of(e, &key)? },
            "joint" => TaskKind::Joint { joints: joints_of(e, &key, model)? },
            "pointing" => TaskKind::Pointing {
                frame: frame_of(e, &key, model)?,
                axis: e.axis.unwrap_or([0.0, 0.0, 1.0]),
                basis: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            },
            other => {
                return Err(bad(
                    format!("{key}.kind"),
                    other,
                    "an inequality task bounds a position, pointing or joint task",
                ))
            }
        };
        let m = kind.dim();
        let side = |v: &Option<Vec<f64>>, inf: f64, k: &str| -> ExperimentResult<Vec<f64>> {
            match v {
                None => Ok(vec![inf; m]),
                Some(v) if v.len() == m => Ok(v.clone()),
                Some(v) => Err(bad(format!("{key}.{k}"), v, format!("needs one value per coordinate ({m})"))),
            }
        };
        out.push(TaskBound {
            name: e.name.clone(),
            kind,
            level: e.level,
            lower: side(&e.lower, f64::NEG_INFINITY, "lower")?,
            upper: side(&e.upper, f64::INFINITY, "upper")?,
            lookahead: e.lookahead.unwrap_or(DEFAULT_LOOKAHEAD),
        });
    }
    Ok(out)
}

/// Every target inside the arm's reach (position tasks) and the joint limits (joint tasks), at every
/// sample: an error naming the task, coordinate and time.
fn check_targets(reference: &dyn Reference, model: &Model, duration: f64, dt: f64) -> ExperimentResult<()> {
    let mut sample: ReferenceSample = reference.template();
    let reaches: Vec<Option<(tdectl_model::spatial::Vec3, f64)>> = sample
        .tasks
        .iter()
        .map(|t| match &t.kind {
            TaskKind::Position { frame, .. } => {
                model.frame_id(frame).ok().and_then(|id| tdectl_model::analysis::frame_reach(model, id))
            }
            _ => None,
        })
        .collect();
    let steps = (duration / dt).ceil() as usize;
    for k in 0..=steps {
        let t = (k as f64 * dt).min(duration);
        reference.sample(t, &mut sample);
        for (task, reach) in sample.tasks.iter().zip(&reaches) {
            match (&task.kind, reach) {
                (TaskKind::Position { axes, .. }, Some((centre, r))) => {
                    let d2: f64 =
                        axes.iter().enumerate().map(|(c, &a)| (task.x[c] - centre[a]).powi(2)).sum();
                    if d2.sqrt() > r * (1.0 + 1e-9) {
                        return Err(bad(
                            format!("tasks.{}", task.name),
                            task.x.as_slice(),
                            format!(
                                "the target at t = {t:.3} s is {:.3} m from the chain's first joint, beyond the arm's reach {r:.3} m",
                                d2.sqrt()
                            ),
                        ));
                    }
                }
                (TaskKind::Joint { joints }, _) => {
                    for (c, &j) in joints.iter().enumerate() {
                        let joint = &model.joints()[j];
                        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
                        if task.x[c] < lo || task.x[c] > hi {
                            return Err(bad(
                                format!("tasks.{}", task.name),
                                task.x[c],
                                format!("the target of joint '{}' at t = {t:.3} s is beyond its limits [{lo}, {hi}]", joint.name),
                            ));
                        }
                    }
                }
                _ => {}
            }
        }
    }
    Ok(())
}
