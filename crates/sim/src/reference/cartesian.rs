//! Cartesian waypoints of a frame's origin.

use super::profile::QuinticSpline;
use super::{finite, increasing_times, param, task_out, write_task, Reference, ReferenceResult};
use nalgebra::{DVector, Vector3};
use tdectl_control::{ReferenceSample, TaskKind, TaskTarget};

/// Straight-line, rest-to-rest minimum-jerk segments between world-frame positions of a frame's
/// origin (a generic task-space reference, not from the dissertation): one level-1 task
/// `Position { frame, axes }` (e.g. axes `[0, 1]` for planar3). Holds the first waypoint before the
/// first time and the last one after the last time.
#[derive(Clone, Debug)]
pub struct CartesianWaypoints {
    frame: String,
    axes: Vec<usize>,
    /// Over all three coordinates; the task takes `axes`.
    spline: QuinticSpline,
}

impl CartesianWaypoints {
    /// `frame`: a non-empty frame name (checked against a model by the controller); `times` (s):
    /// at least two, finite, non-negative, strictly increasing; `positions`: one world position (m)
    /// per time; `axes`: distinct entries of {0, 1, 2} (x, y, z), non-empty.
    pub fn new<P: Copy + Into<Vector3<f64>>>(
        frame: &str,
        times: &[f64],
        positions: &[P],
        axes: &[usize],
    ) -> ReferenceResult<Self> {
        if frame.trim().is_empty() {
            return Err(param("frame", frame, "must name a frame"));
        }
        if axes.is_empty() || axes.len() > 3 {
            return Err(param("axes", axes, "needs one to three of the axes 0 (x), 1 (y), 2 (z)"));
        }
        for (i, &ax) in axes.iter().enumerate() {
            if ax > 2 {
                return Err(param(format!("axes[{i}]"), ax, "must be 0 (x), 1 (y) or 2 (z)"));
            }
            if axes[..i].contains(&ax) {
                return Err(param(format!("axes[{i}]"), ax, "appears twice"));
            }
        }
        let times = increasing_times("times", times, 2)?;
        if positions.len() != times.len() {
            return Err(param(
                "positions",
                format!("{} positions", positions.len()),
                format!("needs one position per time ({})", times.len()),
            ));
        }
        let mut q = Vec::with_capacity(3 * times.len());
        for (i, p) in positions.iter().enumerate() {
            let p: Vector3<f64> = (*p).into();
            for k in 0..3 {
                q.push(finite(&format!("positions[{i}][{k}]"), p[k])?);
            }
        }
        let zeros = vec![0.0; q.len()];
        let spline = QuinticSpline::from_knots(times, 3, &q, &zeros, &zeros);
        Ok(Self { frame: frame.to_string(), axes: axes.to_vec(), spline })
    }

    /// The frame.
    pub fn frame(&self) -> &str {
        &self.frame
    }

    /// The controlled axes.
    pub fn axes(&self) -> &[usize] {
        &self.axes
    }

    /// Time of the last waypoint, s.
    pub fn duration(&self) -> f64 {
        self.spline.times().last().copied().unwrap_or(0.0)
    }

    /// The waypoint times, s.
    pub fn times(&self) -> &[f64] {
        self.spline.times()
    }

    fn name(&self) -> String {
        let letters: String = self.axes.iter().map(|&a| ['x', 'y', 'z'][a]).collect();
        format!("{}_{letters}", self.frame)
    }
}

impl Reference for CartesianWaypoints {
    fn template(&self) -> ReferenceSample {
        let d = self.axes.len();
        ReferenceSample {
            time: 0.0,
            joint: None,
            tasks: vec![TaskTarget {
                name: self.name(),
                kind: TaskKind::Position { frame: self.frame.clone(), axes: self.axes.clone() },
                level: 1,
                x: DVector::zeros(d),
                v: DVector::zeros(d),
                a: DVector::zeros(d),
            }],
            preview: Vec::new(),
        }
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        task_out(out, &[self.axes.len()], t, || self.template());
        let (mut p, mut v, mut a) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        self.spline.eval(t, &mut p, &mut v, &mut a);
        let (mut x, mut xv, mut xa) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        for (k, &ax) in self.axes.iter().enumerate() {
            x[k] = p[ax];
            xv[k] = v[ax];
            xa[k] = a[ax];
        }
        let d = self.axes.len();
        if let Some(task) = out.tasks.first_mut() {
            write_task(task, &x[..d], &xv[..d], &xa[..d]);
        }
    }

    fn describe(&self) -> String {
        format!(
            "{} Cartesian waypoints of '{}' (axes {:?}), minimum-jerk straight segments over [{}, {}] s",
            self.spline.times().len(),
            self.frame,
            self.axes,
            self.spline.times()[0],
            self.duration()
        )
    }
}
