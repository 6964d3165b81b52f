//! Task hierarchies described in data (a scenario's `[[tasks]]`): each task's target as a
//! sequence of segments, every segment starting where the previous one ended (the first where
//! the task is at the start configuration q0).
//!
//! Segments ([`Segment`]), by the coordinates they move:
//! - any task: `Hold` (keep the segment's start value) and `SetPoint` (jump to a value and hold
//!   it; absolute or relative to the start);
//! - position and joint tasks (coordinate vectors): `Move` (rest to rest to a value, minimum
//!   jerk), `Sinusoid` (c + A sin(2π φ(t)/T) about the start, started at rest by the time warp of
//!   [`super::JointSinusoid`]), `Waypoints` (minimum-jerk stops or a quintic through them) and
//!   `Spline` (a CSV file's samples);
//! - position tasks only: `Arc` (rest to rest about a centre in the plane through the start point
//!   normal to a given axis, minimum jerk on the angle) and `Circle` (the same circle turned at a
//!   constant period after the start-up warp);
//! - orientation tasks: `Move` to a rotation (the rotation vector R_d; minimum jerk on the
//!   geodesic R(s) = exp(s·log(R_d R₀ᵀ)) R₀);
//! - pointing tasks: `Move` to a direction (minimum jerk along the great circle).
//!
//! Position tasks are computed on the frame's full world position and the task's axes then
//! selected, so an arc of an `[x, y]` task lies in a plane through the start point. `Sinusoid`
//! and `Circle` run to the end of the run and must be a task's last segment; after the last
//! segment its end value is held at rest.

use super::profile::{min_jerk_in_time, warped_sine, QuinticSpline, RampWarp};
use super::tasks::Arc;
use super::{finite, finite_vec, param, positive, write_task, Reference, ReferenceResult};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::TAU;
use tdectl_control::{ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::spatial::{rotation_exp, rotation_log};
use tdectl_model::{forward_kinematics, frame_placement, Data, Model};

/// Where a segment goes: an absolute value, or an offset from the segment's start value.
#[derive(Clone, Debug, PartialEq)]
pub enum Goal {
    /// The value itself (a position in m, joint values, a rotation vector, a direction).
    To(Vec<f64>),
    /// Added to the segment's start (for an orientation: the world-frame rotation vector applied
    /// to the start, R_d = exp(by) R₀).
    By(Vec<f64>),
}

/// Where an arc's or circle's centre is.
#[derive(Clone, Debug, PartialEq)]
pub enum Centre {
    /// This point (world, m).
    At(Vec<f64>),
    /// The start point plus this offset (m).
    Offset(Vec<f64>),
    /// `radius` (m) from the start point towards `point`, in the plane normal to `normal`.
    Towards {
        /// The point the centre lies towards (world, m).
        point: [f64; 3],
        /// The circle's radius, m.
        radius: f64,
    },
}

/// One segment of a task's target, as described (checked by [`TaskReference::new`]).
#[derive(Clone, Debug)]
pub enum Segment {
    /// Keep the start value for `duration` s (`None`: to the end of the run).
    Hold {
        /// s.
        duration: Option<f64>,
    },
    /// Jump to `goal` and hold it for `duration` s (`None`: to the end of the run).
    SetPoint {
        /// The set-point.
        goal: Goal,
        /// s.
        duration: Option<f64>,
    },
    /// Rest to rest to `goal` in `duration` s, minimum jerk.
    Move {
        /// The end value.
        goal: Goal,
        /// s, > 0.
        duration: f64,
    },
    /// Rest to rest on a circular arc about `centre` (a point, or an offset from the start point),
    /// `turns` turns (signed, positive counter-clockwise about `normal`) in `duration` s.
    Arc {
        /// The centre; the radius is its distance from the start point, which must lie in the plane
        /// through the centre normal to `normal`.
        centre: Centre,
        /// The plane's normal (world, any length > 0).
        normal: [f64; 3],
        /// Turns, signed.
        turns: f64,
        /// s, > 0.
        duration: f64,
    },
    /// The circle of [`Segment::Arc`] turned once per `period` s (direction by the sign of
    /// `turns_per_period`, ±1), started at rest by a warp of `ramp` s; runs to the end of the run.
    Circle {
        /// As for `Arc`.
        centre: Centre,
        /// As for `Arc`.
        normal: [f64; 3],
        /// s, > 0.
        period: f64,
        /// +1 counter-clockwise about `normal`, −1 clockwise.
        direction: f64,
        /// s, > 0.
        ramp: f64,
    },
    /// x = x₀ + A sin(2π φ(t)/T) per coordinate (x₀ the start, or `center`), started at rest by a
    /// warp of `ramp` s; runs to the end of the run.
    Sinusoid {
        /// A per coordinate.
        amplitude: Vec<f64>,
        /// T, s.
        period: f64,
        /// s.
        ramp: f64,
        /// The centre, if not the start value.
        center: Option<Vec<f64>>,
    },
    /// Through `points` at `times` (s after the segment's start, increasing, > 0), from the start
    /// value; `relative` points are offsets from it.
    Waypoints {
        /// s.
        times: Vec<f64>,
        /// One per time.
        points: Vec<Vec<f64>>,
        /// Offsets from the start.
        relative: bool,
        /// Stop at every point (`false`: quintic through them).
        stop: bool,
    },
    /// A CSV trajectory (columns: the task's coordinates in order; times s after the segment's
    /// start), interpolated as [`super::CsvTrajectory`] does; offsets from the start when
    /// `relative`.
    Csv {
        /// The trajectory.
        trajectory: super::CsvTrajectory,
        /// Offsets from the start.
        relative: bool,
    },
}

/// One task as described: what it tracks, its level and its segments.
#[derive(Clone, Debug)]
pub struct TaskDefinition {
    /// Name for logs.
    pub name: String,
    /// What the coordinates are (for a pointing task, `basis` is chosen here from its targets).
    pub kind: TaskKind,
    /// Priority level, 1 = highest.
    pub level: usize,
    /// The segments, in time order (none: hold the start).
    pub segments: Vec<Segment>,
}

/// A resolved segment on the task's internal coordinates.
#[derive(Clone, Debug)]
enum Law {
    Hold(Vec<f64>),
    Move {
        from: Vec<f64>,
        to: Vec<f64>,
        duration: f64,
    },
    Arc(Arc),
    Circle {
        centre: Vector3<f64>,
        e1: Vector3<f64>,
        e2: Vector3<f64>,
        radius: f64,
        omega: f64,
        warp: RampWarp,
    },
    Sinusoid {
        center: Vec<f64>,
        amplitude: Vec<f64>,
        omega: f64,
        warp: RampWarp,
    },
    Spline {
        spline: QuinticSpline,
        offset: Vec<f64>,
    },
    Rotate {
        r0: Matrix3<f64>,
        w: Vector3<f64>,
        duration: f64,
    },
    Turn {
        d0: Vector3<f64>,
        axis: Vector3<f64>,
        angle: f64,
        duration: f64,
    },
}

#[derive(Clone, Debug)]
struct Piece {
    start: f64,
    law: Law,
}

/// How a task's internal coordinates map to its target.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Space {
    /// The task's own coordinates (joint tasks).
    Vector,
    /// The frame's full world position (3), the task's `axes` selected from it.
    Position,
    /// A rotation vector (3).
    Rotation,
    /// A unit direction (3), projected on the pointing task's basis.
    Direction,
}

#[derive(Clone, Debug)]
struct Track {
    target: TaskTarget,
    space: Space,
    pieces: Vec<Piece>,
}

/// A task hierarchy's reference from [`TaskDefinition`]s (module docs).
#[derive(Clone, Debug)]
pub struct TaskReference {
    tracks: Vec<Track>,
    description: String,
}

fn err_at(task: &str, segment: usize, field: &str) -> String {
    format!("tasks.{task}.segments[{segment}].{field}")
}

/// The task's value at q0 in its internal coordinates.
fn start_value(
    model: &Model,
    data: &Data,
    q0: &[f64],
    kind: &TaskKind,
) -> ReferenceResult<(Space, Vec<f64>)> {
    Ok(match kind {
        TaskKind::Position { frame, .. } => {
            let p = frame_placement(model, data, model.frame_id(frame)?)?.translation;
            (Space::Position, p.as_slice().to_vec())
        }
        TaskKind::Orientation { frame } => {
            let r = frame_placement(model, data, model.frame_id(frame)?)?.rotation;
            (Space::Rotation, rotation_log(&r).as_slice().to_vec())
        }
        TaskKind::Pointing { frame, axis, .. } => {
            let r = frame_placement(model, data, model.frame_id(frame)?)?.rotation;
            let a = Vector3::from(*axis);
            if !(a.norm() > 0.0 && a.iter().all(|x| x.is_finite())) {
                return Err(param("axis", axis, "must be a non-zero finite vector"));
            }
            (Space::Direction, (r * a.normalize()).as_slice().to_vec())
        }
        TaskKind::Joint { joints } => {
            for &j in joints {
                if j >= q0.len() {
                    return Err(param("joints", joints, format!("the robot has {} joints", q0.len())));
                }
            }
            (Space::Vector, joints.iter().map(|&j| q0[j]).collect())
        }
    })
}

fn goal_value(space: Space, start: &[f64], goal: &Goal, field: &str) -> ReferenceResult<Vec<f64>> {
    let dim = start.len();
    let (v, relative) = match goal {
        Goal::To(v) => (v, false),
        Goal::By(v) => (v, true),
    };
    let v = finite_vec(field, v, Some(dim))?;
    Ok(match (space, relative) {
        (Space::Rotation, true) => {
            let r = rotation_exp(&Vector3::from_column_slice(&v))
                * rotation_exp(&Vector3::from_column_slice(start));
            rotation_log(&r).as_slice().to_vec()
        }
        (Space::Direction, true) => return Err(param(field, v, "a direction is given absolutely (`to`)")),
        (Space::Direction, false) => {
            let d = Vector3::from_column_slice(&v);
            if d.norm() < 1e-9 {
                return Err(param(field, v, "a direction must be non-zero"));
            }
            d.normalize().as_slice().to_vec()
        }
        (_, true) => start.iter().zip(&v).map(|(s, d)| s + d).collect(),
        (_, false) => v,
    })
}

/// An arc's or circle's centre, in-plane basis (e₁ from the centre towards the start point,
/// e₂ = n × e₁) and radius.
struct CircleFrame {
    centre: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    radius: f64,
}

/// The [`CircleFrame`] of an arc or circle through `start`.
fn circle_frame(
    start: &[f64],
    centre: &Centre,
    normal: &[f64; 3],
    field: &str,
) -> ReferenceResult<CircleFrame> {
    let p0 = Vector3::from_column_slice(start);
    let n = Vector3::from(*normal);
    if !(n.iter().all(|x| x.is_finite()) && n.norm() > 0.0) {
        return Err(param(format!("{field}.normal"), normal, "must be a non-zero finite vector"));
    }
    let n = n.normalize();
    let in_plane = |v: Vector3<f64>| v - n * n.dot(&v);
    // From an offset the radial vector is −offset exactly (not p0 − (p0 + offset) rounded).
    let (c, radial) = match centre {
        Centre::At(c) => {
            let c = Vector3::from_column_slice(&finite_vec(&format!("{field}.centre"), c, Some(3))?);
            (c, p0 - c)
        }
        Centre::Offset(o) => {
            let o = Vector3::from_column_slice(&finite_vec(&format!("{field}.centre_offset"), o, Some(3))?);
            (p0 + o, -o)
        }
        Centre::Towards { point, radius } => {
            let radius = positive(&format!("{field}.radius"), *radius)?;
            let outward = in_plane(p0 - Vector3::from(*point));
            if outward.norm() <= 1e-9 {
                return Err(param(
                    format!("{field}.towards"),
                    point,
                    "must not lie on the normal through the start point",
                ));
            }
            let e1 = outward.normalize();
            return Ok(CircleFrame { centre: p0 - e1 * radius, e1, e2: n.cross(&e1), radius });
        }
    };
    let flat = in_plane(radial);
    if (radial - flat).norm() > 1e-9 {
        return Err(param(
            format!("{field}.centre"),
            c.as_slice(),
            "the centre must lie in the plane through the start point normal to `normal`",
        ));
    }
    let radius = flat.norm();
    if radius <= 1e-6 {
        return Err(param(
            format!("{field}.centre"),
            c.as_slice(),
            "the radius (centre to start) must be positive",
        ));
    }
    let e1 = flat / radius;
    Ok(CircleFrame { centre: c, e1, e2: n.cross(&e1), radius })
}

/// Resolve segment `k` starting at `start` (value) and `t0`: its law, duration (None: open) and
/// end value.
fn resolve(
    task: &str,
    k: usize,
    space: Space,
    start: &[f64],
    t0: f64,
    seg: &Segment,
) -> ReferenceResult<(Law, Option<f64>, Vec<f64>)> {
    let field = |f: &str| err_at(task, k, f);
    let vector_only = |what: &str| -> ReferenceResult<()> {
        match space {
            Space::Vector | Space::Position => Ok(()),
            _ => Err(param(field("kind"), what, "only for position and joint tasks")),
        }
    };
    let position_only = |what: &str| -> ReferenceResult<()> {
        match space {
            Space::Position => Ok(()),
            _ => Err(param(field("kind"), what, "only for position tasks")),
        }
    };
    let open_duration = |d: &Option<f64>| -> ReferenceResult<Option<f64>> {
        d.map(|d| positive(&field("duration"), d)).transpose()
    };
    Ok(match seg {
        Segment::Hold { duration } => (Law::Hold(start.to_vec()), open_duration(duration)?, start.to_vec()),
        Segment::SetPoint { goal, duration } => {
            let end = goal_value(space, start, goal, &field("to"))?;
            (Law::Hold(end.clone()), open_duration(duration)?, end)
        }
        Segment::Move { goal, duration } => {
            let d = positive(&field("duration"), *duration)?;
            let end = goal_value(space, start, goal, &field("to"))?;
            let law = match space {
                Space::Rotation => {
                    let r0 = rotation_exp(&Vector3::from_column_slice(start));
                    let r1 = rotation_exp(&Vector3::from_column_slice(&end));
                    Law::Rotate { r0, w: rotation_log(&(r1 * r0.transpose())), duration: d }
                }
                Space::Direction => {
                    let (d0, d1) = (Vector3::from_column_slice(start), Vector3::from_column_slice(&end));
                    let cross = d0.cross(&d1);
                    let angle = cross.norm().atan2(d0.dot(&d1));
                    if angle > 179f64.to_radians() {
                        return Err(param(
                            field("to"),
                            &end,
                            "the direction reverses: the turn's axis is undefined",
                        ));
                    }
                    let axis = if cross.norm() > 1e-12 { cross.normalize() } else { Vector3::zeros() };
                    Law::Turn { d0, axis, angle, duration: d }
                }
                _ => Law::Move { from: start.to_vec(), to: end.clone(), duration: d },
            };
            (law, Some(d), end)
        }
        Segment::Arc { centre, normal, turns, duration } => {
            position_only("arc")?;
            let d = positive(&field("duration"), *duration)?;
            let turns = finite(&field("turns"), *turns)?;
            let CircleFrame { centre, e1, e2, radius } =
                circle_frame(start, centre, normal, &err_at(task, k, "arc"))?;
            let arc = Arc { t0, duration: d, centre, e1, e2, radius, theta0: 0.0, sweep: turns * TAU };
            let (end, _, _) = arc.eval(t0 + d);
            (Law::Arc(arc), Some(d), end.as_slice().to_vec())
        }
        Segment::Circle { centre, normal, period, direction, ramp } => {
            position_only("circle")?;
            let period = positive(&field("period"), *period)?;
            let ramp = positive(&field("ramp"), *ramp)?;
            let CircleFrame { centre, e1, e2, radius } =
                circle_frame(start, centre, normal, &err_at(task, k, "circle"))?;
            let omega = direction.signum() * TAU / period;
            (Law::Circle { centre, e1, e2, radius, omega, warp: RampWarp { ramp } }, None, start.to_vec())
        }
        Segment::Sinusoid { amplitude, period, ramp, center } => {
            vector_only("sinusoid")?;
            let amplitude = finite_vec(&field("amplitude"), amplitude, Some(start.len()))?;
            let period = positive(&field("period"), *period)?;
            let ramp = positive(&field("ramp"), *ramp)?;
            let center = match center {
                Some(c) => finite_vec(&field("center"), c, Some(start.len()))?,
                None => start.to_vec(),
            };
            let law = Law::Sinusoid { center, amplitude, omega: TAU / period, warp: RampWarp { ramp } };
            (law, None, start.to_vec())
        }
        Segment::Waypoints { times, points, relative, stop } => {
            vector_only("waypoints")?;
            let dim = start.len();
            if times.is_empty() || times.len() != points.len() {
                return Err(param(
                    field("points"),
                    points.len(),
                    format!("needs one point per time ({})", times.len()),
                ));
            }
            let mut knots = vec![0.0];
            let mut q = start.to_vec();
            for (i, (t, p)) in times.iter().zip(points).enumerate() {
                let t = finite(&field(&format!("times[{i}]")), *t)?;
                if t <= *knots.last().unwrap_or(&0.0) {
                    return Err(param(
                        field(&format!("times[{i}]")),
                        t,
                        "times must increase from > 0 (s after the segment's start)",
                    ));
                }
                knots.push(t);
                let p = finite_vec(&field(&format!("points[{i}]")), p, Some(dim))?;
                q.extend(p.iter().zip(start).map(|(p, s)| if *relative { p + s } else { *p }));
            }
            let m = knots.len();
            let mut v = vec![0.0; dim * m];
            if !*stop {
                for i in 1..m - 1 {
                    let dt = knots[i + 1] - knots[i - 1];
                    for j in 0..dim {
                        v[i * dim + j] = (q[(i + 1) * dim + j] - q[(i - 1) * dim + j]) / dt;
                    }
                }
            }
            let end = q[(m - 1) * dim..].to_vec();
            let duration = knots[m - 1];
            let spline = QuinticSpline::from_knots(knots, dim, &q, &v, &vec![0.0; dim * m]);
            (Law::Spline { spline, offset: vec![0.0; dim] }, Some(duration), end)
        }
        Segment::Csv { trajectory, relative } => {
            vector_only("csv")?;
            let dim = start.len();
            let spline = trajectory.spline().clone();
            if spline.dim() != dim {
                return Err(param(
                    field("path"),
                    trajectory.origin(),
                    format!("has {} columns, the task {dim} coordinates", spline.dim()),
                ));
            }
            let offset = if *relative { start.to_vec() } else { vec![0.0; dim] };
            let duration = trajectory.duration();
            let (mut x, mut v, mut a) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
            spline.eval(duration, &mut x, &mut v, &mut a);
            let end = x.iter().zip(&offset).map(|(q, o)| q + o).collect();
            (Law::Spline { spline, offset }, Some(duration), end)
        }
    })
}

impl Law {
    /// Internal coordinates at time `t` (absolute) of a piece started at `t0`, into x, v, a.
    fn eval(&self, t0: f64, t: f64, x: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        match self {
            Law::Hold(value) => {
                x.copy_from_slice(value);
                v.fill(0.0);
                a.fill(0.0);
            }
            Law::Move { from, to, duration } => {
                let (s, ds, dds) = min_jerk_in_time(t, t0, *duration);
                for j in 0..x.len() {
                    let d = to[j] - from[j];
                    x[j] = from[j] + d * s;
                    v[j] = d * ds;
                    a[j] = d * dds;
                }
            }
            Law::Arc(arc) => {
                let (p, pv, pa) = arc.eval(t);
                x.copy_from_slice(p.as_slice());
                v.copy_from_slice(pv.as_slice());
                a.copy_from_slice(pa.as_slice());
            }
            Law::Circle { centre, e1, e2, radius, omega, warp } => {
                let (phi, dphi, ddphi) = warp.eval(t - t0);
                let (theta, w, alpha) = (omega * phi, omega * dphi, omega * ddphi);
                let (sn, cs) = theta.sin_cos();
                let radial = e1 * cs + e2 * sn;
                let tangent = e2 * cs - e1 * sn;
                let p = centre + radial * *radius;
                let pv = tangent * (radius * w);
                let pa = tangent * (radius * alpha) - radial * (radius * w * w);
                x.copy_from_slice(p.as_slice());
                v.copy_from_slice(pv.as_slice());
                a.copy_from_slice(pa.as_slice());
            }
            Law::Sinusoid { center, amplitude, omega, warp } => {
                let w = warp.eval(t - t0);
                for j in 0..x.len() {
                    (x[j], v[j], a[j]) = warped_sine(center[j], amplitude[j], *omega, w);
                }
            }
            Law::Spline { spline, offset } => {
                spline.eval(t - t0, x, v, a);
                for (x, o) in x.iter_mut().zip(offset) {
                    *x += o;
                }
            }
            Law::Rotate { r0, w, duration } => {
                let (s, ds, dds) = min_jerk_in_time(t, t0, *duration);
                let r = rotation_exp(&(w * s)) * r0;
                x.copy_from_slice(rotation_log(&r).as_slice());
                v.copy_from_slice((w * ds).as_slice());
                a.copy_from_slice((w * dds).as_slice());
            }
            Law::Turn { d0, axis, angle, duration } => {
                let (s, ds, dds) = min_jerk_in_time(t, t0, *duration);
                let d = rotation_exp(&(axis * (angle * s))) * d0;
                let k_d = axis.cross(&d);
                let w = angle * ds;
                x.copy_from_slice(d.as_slice());
                v.copy_from_slice((k_d * w).as_slice());
                a.copy_from_slice((k_d * (angle * dds) + axis.cross(&k_d) * (w * w)).as_slice());
            }
        }
    }
}

/// Two world unit vectors orthogonal to `r` and to each other.
fn basis_orthogonal_to(r: &Vector3<f64>) -> [[f64; 3]; 2] {
    let e = [Vector3::x(), Vector3::y(), Vector3::z()]
        .into_iter()
        .min_by(|a, b| a.dot(r).abs().total_cmp(&b.dot(r).abs()))
        .unwrap_or_else(Vector3::x);
    let b1 = r.cross(&e).normalize();
    let b2 = r.cross(&b1);
    [[b1.x, b1.y, b1.z], [b2.x, b2.y, b2.z]]
}

/// Smallest cosine between a pointing task's targets and the direction its basis is built about.
const POINTING_COS_MIN: f64 = 0.2;

impl TaskReference {
    /// Resolve `tasks` on `model` from q0: every segment checked (its field named as
    /// `tasks.<name>.segments[k].<key>`), start values from forward kinematics, open segments
    /// (`Sinusoid`, `Circle`, an open `Hold` or `SetPoint`) last. Tasks must be listed by level.
    pub fn new(model: &Model, q0: &[f64], tasks: &[TaskDefinition]) -> ReferenceResult<Self> {
        if tasks.is_empty() {
            return Err(param("tasks", "[]", "a task reference needs at least one task"));
        }
        if tasks.windows(2).any(|w| w[0].level > w[1].level) {
            return Err(param(
                "tasks",
                tasks.iter().map(|t| t.level).collect::<Vec<_>>(),
                "list the tasks by level (1 first)",
            ));
        }
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, q0)?;
        let mut tracks = Vec::with_capacity(tasks.len());
        let mut lines = Vec::new();
        for def in tasks {
            let (space, start) = start_value(model, &data, q0, &def.kind)?;
            let mut pieces = Vec::with_capacity(def.segments.len().max(1));
            let (mut value, mut t) = (start.clone(), 0.0);
            let mut open = false;
            for (k, seg) in def.segments.iter().enumerate() {
                if open {
                    return Err(param(
                        err_at(&def.name, k, "kind"),
                        seg_name(seg),
                        "follows a segment that runs to the end of the run",
                    ));
                }
                let (law, duration, end) = resolve(&def.name, k, space, &value, t, seg)?;
                pieces.push(Piece { start: t, law });
                match duration {
                    Some(d) => t += d,
                    None => open = true,
                }
                value = end;
            }
            if !open {
                pieces.push(Piece { start: t, law: Law::Hold(value.clone()) });
            }
            let mut kind = def.kind.clone();
            if let TaskKind::Pointing { axis, basis, .. } = &mut kind {
                let n = Vector3::from(*axis).norm();
                *axis = axis.map(|x| x / n);
                *basis = pointing_basis(&def.name, &pieces)?;
            }
            let dim = kind.dim();
            let target = TaskTarget {
                name: def.name.clone(),
                kind,
                level: def.level,
                x: nalgebra::DVector::zeros(dim),
                v: nalgebra::DVector::zeros(dim),
                a: nalgebra::DVector::zeros(dim),
            };
            lines.push(format!(
                "L{} {} ({}): {}",
                def.level,
                def.name,
                kind_name(&target.kind),
                if def.segments.is_empty() {
                    "hold".to_string()
                } else {
                    def.segments.iter().map(seg_name).collect::<Vec<_>>().join(", ")
                }
            ));
            tracks.push(Track { target, space, pieces });
        }
        Ok(Self { tracks, description: format!("tasks: {}", lines.join("; ")) })
    }

    /// The time after which every task holds its end value (`None` when one runs to the end).
    pub fn settled_after(&self) -> Option<f64> {
        let mut t: f64 = 0.0;
        for track in &self.tracks {
            let last = track.pieces.last()?;
            if !matches!(last.law, Law::Hold(_)) {
                return None;
            }
            t = t.max(last.start);
        }
        Some(t)
    }
}

/// The basis of a pointing task: about the mean of its segments' end directions (and the start),
/// which every one must stay within acos(0.2) ≈ 78° of.
fn pointing_basis(task: &str, pieces: &[Piece]) -> ReferenceResult<[[f64; 3]; 2]> {
    let mut dirs = Vec::new();
    for p in pieces {
        match &p.law {
            Law::Hold(d) => dirs.push(Vector3::from_column_slice(d)),
            Law::Turn { d0, axis, angle, .. } => {
                dirs.push(*d0);
                dirs.push(rotation_exp(&(axis * *angle)) * d0);
            }
            _ => {}
        }
    }
    let sum: Vector3<f64> = dirs.iter().sum();
    if sum.norm() < 1e-9 {
        return Err(param(
            format!("tasks.{task}"),
            "(directions)",
            "the pointing targets cancel out: keep them within 78° of a common direction",
        ));
    }
    let r = sum.normalize();
    if let Some(d) = dirs.iter().find(|d| d.dot(&r) < POINTING_COS_MIN) {
        return Err(param(
            format!("tasks.{task}"),
            d.as_slice(),
            "a pointing target is more than 78° from the task's mean direction",
        ));
    }
    Ok(basis_orthogonal_to(&r))
}

fn seg_name(s: &Segment) -> &'static str {
    match s {
        Segment::Hold { .. } => "hold",
        Segment::SetPoint { .. } => "set_point",
        Segment::Move { .. } => "move",
        Segment::Arc { .. } => "arc",
        Segment::Circle { .. } => "circle",
        Segment::Sinusoid { .. } => "sinusoid",
        Segment::Waypoints { .. } => "waypoints",
        Segment::Csv { .. } => "csv",
    }
}

fn kind_name(k: &TaskKind) -> String {
    match k {
        TaskKind::Position { frame, axes } => {
            format!("{frame} position {}", axes.iter().map(|a| ["x", "y", "z"][*a]).collect::<String>())
        }
        TaskKind::Orientation { frame } => format!("{frame} orientation"),
        TaskKind::Pointing { frame, axis, .. } => format!("{frame} axis {axis:?} pointing"),
        TaskKind::Joint { joints } => format!("joints {joints:?}"),
    }
}

impl Track {
    /// The target at `t` into `out` (lengths checked by the caller).
    fn sample(&self, t: f64, out: &mut TaskTarget) {
        let idx = self.pieces.partition_point(|p| p.start <= t).max(1) - 1;
        let piece = &self.pieces[idx];
        let (mut x, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        match self.space {
            Space::Vector => {
                piece.law.eval(
                    piece.start,
                    t,
                    out.x.as_mut_slice(),
                    out.v.as_mut_slice(),
                    out.a.as_mut_slice(),
                );
            }
            Space::Position => {
                piece.law.eval(piece.start, t, &mut x, &mut v, &mut a);
                let TaskKind::Position { axes, .. } = &out.kind else { return };
                for (c, &ax) in axes.iter().enumerate() {
                    (out.x[c], out.v[c], out.a[c]) = (x[ax], v[ax], a[ax]);
                }
            }
            Space::Rotation => {
                piece.law.eval(piece.start, t, &mut x, &mut v, &mut a);
                write_task(out, &x, &v, &a);
            }
            Space::Direction => {
                piece.law.eval(piece.start, t, &mut x, &mut v, &mut a);
                let TaskKind::Pointing { basis, .. } = &out.kind else { return };
                for (c, b) in basis.iter().enumerate() {
                    let b = Vector3::from(*b);
                    out.x[c] = b.dot(&Vector3::from(x));
                    out.v[c] = b.dot(&Vector3::from(v));
                    out.a[c] = b.dot(&Vector3::from(a));
                }
            }
        }
    }
}

impl Reference for TaskReference {
    fn template(&self) -> ReferenceSample {
        ReferenceSample {
            time: 0.0,
            joint: None,
            tasks: self.tracks.iter().map(|t| t.target.clone()).collect(),
            preview: Vec::new(),
        }
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let ok = out.tasks.len() == self.tracks.len()
            && out
                .tasks
                .iter()
                .zip(&self.tracks)
                .all(|(o, k)| o.kind == k.target.kind && o.x.len() == k.target.x.len());
        if !(ok && out.joint.is_none()) {
            let preview = std::mem::take(&mut out.preview);
            *out = self.template();
            out.preview = preview;
        }
        out.time = t;
        let t = if t.is_nan() || t < 0.0 { 0.0 } else { t };
        for (track, target) in self.tracks.iter().zip(out.tasks.iter_mut()) {
            track.sample(t, target);
        }
    }

    fn describe(&self) -> String {
        self.description.clone()
    }
}
