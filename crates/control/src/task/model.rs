//! The task model: task specifications, hierarchies and their evaluation (the module doc of
//! [`crate::task`] describes them).

use crate::error::{ControlError, ControlResult};
use crate::interface::{ReferenceSample, TaskKind, TaskTarget};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;
use tdectl_model::spatial::{rotation_exp, rotation_log, Vec3};
use tdectl_model::{frame_jacobian, frame_jdot_qdot, frame_placement, Data, FrameId, Model};

/// One task as configured: what it tracks, its level, its gains (4.3).
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    /// Name, matching the reference's task of the same position.
    pub name: String,
    /// What the coordinates are.
    pub kind: TaskKind,
    /// Priority level, 1 = highest.
    pub level: usize,
    /// K_P (stiffness), the same on every coordinate of the task, > 0.
    pub stiffness: f64,
    /// K_V (damping), > 0.
    pub damping: f64,
    /// Weight of the task's rows within its level's cost (1 = the level's Qᵢ alone), > 0; read by
    /// the controllers with a cost per level (HIMPC, HIQP).
    pub weight: f64,
}

#[derive(Clone, Debug)]
enum Resolved {
    Position { frame: FrameId, axes: Vec<usize> },
    Orientation { frame: FrameId },
    Joint { joints: Vec<usize> },
    Pointing { frame: FrameId, axis: Vec3, basis: [Vec3; 2] },
}

#[derive(Clone, Debug)]
struct Task {
    name: String,
    kind: Resolved,
    rows: Range<usize>,
}

/// An inequality task as configured: lower ≤ x(q) ≤ upper on the coordinates of a position,
/// pointing or joint task, a constraint of its level and every level below it (the levels above
/// do not see it). The controllers bound the look-ahead coordinate x + τ_b ẋ of their
/// prediction, a velocity damper: an approach towards a bound slows as exp(−t/τ_b) and stops at
/// it, instead of arriving at full speed where a short horizon can no longer brake.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskBound {
    /// Name for logs and messages.
    pub name: String,
    /// The coordinates bounded (position, pointing or joint; not orientation, whose rotation
    /// vector is no coordinate to bound).
    pub kind: TaskKind,
    /// The highest level it constrains, 1 … r.
    pub level: usize,
    /// Lower bound per coordinate (−∞ for none).
    pub lower: Vec<f64>,
    /// Upper bound per coordinate (+∞ for none).
    pub upper: Vec<f64>,
    /// τ_b of the look-ahead x + τ_b ẋ, s (> 0).
    pub lookahead: f64,
}

#[derive(Clone, Debug)]
struct Bound {
    kind: Resolved,
    level: usize,
    rows: Range<usize>,
}

/// The bounded coordinates at one instant, stacked over every bound (preallocated by
/// [`Tasks::bound_state`]).
#[derive(Clone, Debug)]
pub struct BoundState {
    /// J of the bounded coordinates (rows × n).
    pub jacobian: DMatrix<f64>,
    /// J̇q̇.
    pub jdot_qdot: DVector<f64>,
    /// x(q).
    pub value: DVector<f64>,
    /// ẋ = J q̇.
    pub velocity: DVector<f64>,
    data: Data,
}

/// A checked task hierarchy on one robot model (immutable).
#[derive(Clone, Debug)]
pub struct Tasks {
    model: Model,
    tasks: Vec<Task>,
    bounds: Vec<Bound>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    lookahead: DVector<f64>,
    /// Row range of each level in the stacked task vector.
    levels: Vec<Range<usize>>,
    stiffness: DVector<f64>,
    damping: DVector<f64>,
    weight: DVector<f64>,
}

/// Everything a controller needs of the tasks at one instant, stacked over all rows
/// (preallocated by [`Tasks::state`]).
#[derive(Clone, Debug)]
pub struct TaskState {
    /// J (rows × n).
    pub jacobian: DMatrix<f64>,
    /// J̇q̇ (rows).
    pub jdot_qdot: DVector<f64>,
    /// x̃ = x − x_d.
    pub error: DVector<f64>,
    /// ẋ = J q̇.
    pub velocity: DVector<f64>,
    /// ẋ_d.
    pub target_velocity: DVector<f64>,
    /// ẍ_d.
    pub target_acceleration: DVector<f64>,
    data: Data,
}

impl TaskState {
    /// ẋ̃ = ẋ − ẋ_d of row `r`.
    pub fn error_rate(&self, r: usize) -> f64 {
        self.velocity[r] - self.target_velocity[r]
    }
}

fn bad(field: String, value: String, reason: &str) -> ControlError {
    ControlError::Parameter { field, value, reason: reason.into() }
}

/// At least one task, levels from 1 with a task on every level up to the lowest, gains positive
/// and finite; the number of levels r.
fn check_levels_and_gains(specs: &[TaskSpec]) -> ControlResult<usize> {
    if specs.is_empty() {
        return Err(bad("tasks".into(), "[]".into(), "a task-space controller needs at least one task"));
    }
    let r = specs.iter().map(|s| s.level).max().unwrap_or(0);
    for (i, s) in specs.iter().enumerate() {
        let f = |k: &str| format!("tasks[{i}].{k}");
        if s.level == 0 {
            return Err(bad(f("level"), "0".into(), "levels start at 1 (the highest priority)"));
        }
        for (k, v) in [("stiffness", s.stiffness), ("damping", s.damping), ("weight", s.weight)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(f(k), v.to_string(), "must be finite and > 0"));
            }
        }
    }
    for level in 1..=r {
        if !specs.iter().any(|s| s.level == level) {
            return Err(bad("tasks.level".into(), level.to_string(), "no task on this level (levels 1 … r)"));
        }
    }
    Ok(r)
}

/// Task `i` (`s`) on `model`: its frame or joints resolved, axes and joints checked, and its
/// number of coordinates (at least one).
fn resolve(model: &Model, i: usize, s: &TaskSpec) -> ControlResult<(Resolved, usize)> {
    let n = model.nv();
    let f = |k: &str| format!("tasks[{i}].{k}");
    let frame =
        |name: &str| model.frame_id(name).map_err(|e| bad(f("frame"), format!("\"{name}\""), &e.to_string()));
    let (kind, m) = match &s.kind {
        TaskKind::Position { frame: name, axes } => {
            let id = frame(name)?;
            let mut seen = [false; 3];
            for &a in axes {
                if a > 2 || seen[a] {
                    return Err(bad(f("axes"), format!("{axes:?}"), "axes are 0, 1, 2 (x, y, z), each once"));
                }
                seen[a] = true;
            }
            (Resolved::Position { frame: id, axes: axes.clone() }, axes.len())
        }
        TaskKind::Orientation { frame: name } => (Resolved::Orientation { frame: frame(name)? }, 3),
        TaskKind::Joint { joints } => {
            let mut seen = vec![false; n];
            for &j in joints {
                if j >= n || seen[j] {
                    return Err(bad(
                        f("joints"),
                        format!("{joints:?}"),
                        &format!("joint indices are 0 … {}, each once", n - 1),
                    ));
                }
                seen[j] = true;
            }
            (Resolved::Joint { joints: joints.clone() }, joints.len())
        }
        TaskKind::Pointing { frame: name, axis, basis } => {
            let unit = |k: &str, v: &[f64; 3]| {
                let u = Vec3::from(*v);
                if u.iter().all(|x| x.is_finite()) && (u.norm() - 1.0).abs() < 1e-9 {
                    Ok(u)
                } else {
                    Err(bad(f(k), format!("{v:?}"), "must be a unit vector"))
                }
            };
            let axis = unit("axis", axis)?;
            let basis = [unit("basis[0]", &basis[0])?, unit("basis[1]", &basis[1])?];
            if basis[0].dot(&basis[1]).abs() > 1e-9 {
                return Err(bad(f("basis"), format!("{:?}", s.kind), "b₁ and b₂ must be orthogonal"));
            }
            (Resolved::Pointing { frame: frame(name)?, axis, basis }, 2)
        }
    };
    if m == 0 {
        return Err(bad(f("kind"), format!("{:?}", s.kind), "a task needs at least one coordinate"));
    }
    Ok((kind, m))
}

/// J rows, coordinates x and J̇q̇ of a position, pointing or joint task from row `r0` (an
/// orientation's error needs its target: [`Tasks::evaluate`] computes it).
#[allow(clippy::too_many_arguments)]
fn coordinate_rows(
    model: &Model,
    kind: &Resolved,
    q: &[f64],
    v: &[f64],
    r0: usize,
    data: &mut Data,
    jacobian: &mut DMatrix<f64>,
    value: &mut DVector<f64>,
    jdot_qdot: &mut DVector<f64>,
) -> ControlResult<()> {
    match kind {
        Resolved::Position { frame, axes } => {
            let jac = frame_jacobian(model, data, q, *frame)?;
            for (c, &a) in axes.iter().enumerate() {
                jacobian.row_mut(r0 + c).copy_from(&jac.row(a));
            }
            let p = frame_placement(model, data, *frame)?.translation;
            let acc = frame_jdot_qdot(model, data, q, v, *frame)?;
            for (c, &a) in axes.iter().enumerate() {
                value[r0 + c] = p[a];
                jdot_qdot[r0 + c] = acc[a];
            }
        }
        Resolved::Pointing { frame, axis, basis } => {
            tdectl_model::forward_kinematics(model, data, q)?;
            let a = frame_placement(model, data, *frame)?.rotation * axis;
            let acc = frame_jdot_qdot(model, data, q, v, *frame)?;
            let alpha = Vec3::new(acc[3], acc[4], acc[5]);
            let jac = frame_jacobian(model, data, q, *frame)?;
            let mut omega = Vec3::zeros();
            for (col, &vc) in v.iter().enumerate() {
                omega += Vec3::new(jac[(3, col)], jac[(4, col)], jac[(5, col)]) * vc;
            }
            // d(b·a)/dt = b·(ω × a) = (a × b)·ω; the drift adds b·(ω × (ω × a)).
            for (c, b) in basis.iter().enumerate() {
                let axb = a.cross(b);
                let mut row = jacobian.row_mut(r0 + c);
                for col in 0..row.len() {
                    row[col] = axb.x * jac[(3, col)] + axb.y * jac[(4, col)] + axb.z * jac[(5, col)];
                }
                value[r0 + c] = b.dot(&a);
                jdot_qdot[r0 + c] = axb.dot(&alpha) + b.dot(&omega.cross(&omega.cross(&a)));
            }
        }
        Resolved::Joint { joints } => {
            for (c, &j) in joints.iter().enumerate() {
                let mut row = jacobian.row_mut(r0 + c);
                row.fill(0.0);
                row[j] = 1.0;
                value[r0 + c] = q[j];
                jdot_qdot[r0 + c] = 0.0;
            }
        }
        Resolved::Orientation { .. } => {
            return Err(bad("kind".into(), "orientation".into(), "has no coordinates of its own"))
        }
    }
    Ok(())
}

impl Tasks {
    /// Check and resolve `specs` on `model`: frames and joints exist, axes are 0–2 without
    /// repeats, gains are positive and finite, levels run 1 … r with a task on every level, a task
    /// has at least one row, and no level asks for more rows than the robot has joints (such a
    /// level could never be met).
    pub fn new(model: &Model, specs: &[TaskSpec]) -> ControlResult<Self> {
        let n = model.nv();
        let r = check_levels_and_gains(specs)?;
        let mut order: Vec<usize> = (0..specs.len()).collect();
        order.sort_by_key(|&i| specs[i].level); // stable: task order kept within a level
        let mut tasks = Vec::with_capacity(specs.len());
        let mut levels: Vec<Option<Range<usize>>> = vec![None; r];
        let (mut stiffness, mut damping, mut weight) = (Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        for &i in &order {
            let s = &specs[i];
            let (kind, m) = resolve(model, i, s)?;
            let lv = levels[s.level - 1].get_or_insert(row..row);
            lv.end = row + m;
            tasks.push(Task { name: s.name.clone(), kind, rows: row..row + m });
            stiffness.extend(std::iter::repeat(s.stiffness).take(m));
            damping.extend(std::iter::repeat(s.damping).take(m));
            weight.extend(std::iter::repeat(s.weight).take(m));
            row += m;
        }
        let levels: Vec<Range<usize>> = levels.into_iter().map(|l| l.unwrap_or(0..0)).collect();
        for (l, rows) in levels.iter().enumerate() {
            if rows.len() > n {
                return Err(bad(
                    format!("level {}", l + 1),
                    format!("{} task rows", rows.len()),
                    &format!("more rows than the robot's {n} joints: the level can never be met"),
                ));
            }
        }
        Ok(Self {
            model: model.clone(),
            tasks,
            levels,
            stiffness: DVector::from_vec(stiffness),
            damping: DVector::from_vec(damping),
            weight: DVector::from_vec(weight),
            bounds: Vec::new(),
            lower: DVector::zeros(0),
            upper: DVector::zeros(0),
            lookahead: DVector::zeros(0),
        })
    }

    /// The hierarchy with inequality tasks added: each bound's kind resolved as a task's (not an
    /// orientation), its level in 1 … r, one lower and upper value per coordinate with
    /// lower ≤ upper (±∞ allowed, NaN not) and at least one side finite.
    pub fn with_bounds(mut self, bounds: &[TaskBound]) -> ControlResult<Self> {
        let r = self.levels();
        let (mut lower, mut upper, mut lookahead) = (Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        for (i, b) in bounds.iter().enumerate() {
            let f = |k: &str| format!("bounds[{i}].{k}");
            if matches!(b.kind, TaskKind::Orientation { .. }) {
                return Err(bad(
                    f("kind"),
                    format!("{:?}", b.kind),
                    "an orientation has no coordinates to bound",
                ));
            }
            if b.level == 0 || b.level > r {
                return Err(bad(
                    f("level"),
                    b.level.to_string(),
                    &format!("must be a level of the hierarchy, 1 … {r}"),
                ));
            }
            let spec = TaskSpec {
                name: b.name.clone(),
                kind: b.kind.clone(),
                level: b.level,
                stiffness: 1.0,
                damping: 1.0,
                weight: 1.0,
            };
            let (kind, m) = resolve(&self.model, i, &spec)?;
            for (k, v) in [("lower", &b.lower), ("upper", &b.upper)] {
                if v.len() != m {
                    return Err(bad(
                        f(k),
                        format!("{v:?}"),
                        &format!("needs one value per coordinate ({m})"),
                    ));
                }
            }
            for c in 0..m {
                let (lo, hi) = (b.lower[c], b.upper[c]);
                if lo.is_nan() || hi.is_nan() || lo > hi || (lo.is_infinite() && hi.is_infinite()) {
                    return Err(bad(
                        f("lower"),
                        format!("[{lo}, {hi}]"),
                        "needs lower ≤ upper, no NaN, and at least one finite side",
                    ));
                }
            }
            if !(b.lookahead.is_finite() && b.lookahead > 0.0) {
                return Err(bad(f("lookahead"), b.lookahead.to_string(), "must be finite and > 0 (s)"));
            }
            lower.extend_from_slice(&b.lower);
            upper.extend_from_slice(&b.upper);
            lookahead.extend(std::iter::repeat(b.lookahead).take(m));
            self.bounds.push(Bound { kind, level: b.level, rows: row..row + m });
            row += m;
        }
        self.lower = DVector::from_vec(lower);
        self.upper = DVector::from_vec(upper);
        self.lookahead = DVector::from_vec(lookahead);
        Ok(self)
    }

    /// Rows of all bounds.
    pub fn bound_rows(&self) -> usize {
        self.lower.len()
    }

    /// Lower and upper bound per bound row.
    pub fn bound_limits(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.lower, &self.upper)
    }

    /// τ_b per bound row, s.
    pub fn bound_lookahead(&self) -> &DVector<f64> {
        &self.lookahead
    }

    /// The highest level (1-based) each bound row constrains.
    pub fn bound_level(&self, row: usize) -> usize {
        self.bounds.iter().find(|b| b.rows.contains(&row)).map_or(usize::MAX, |b| b.level)
    }

    /// A state buffer for [`Tasks::evaluate_bounds`].
    pub fn bound_state(&self) -> BoundState {
        let (m, n) = (self.bound_rows(), self.model.nv());
        BoundState {
            jacobian: DMatrix::zeros(m, n),
            jdot_qdot: DVector::zeros(m),
            value: DVector::zeros(m),
            velocity: DVector::zeros(m),
            data: Data::new(&self.model),
        }
    }

    /// J, J̇q̇, x and ẋ of the bounded coordinates at (q, q̇), into `out` (no allocation).
    pub fn evaluate_bounds(&self, q: &[f64], v: &[f64], out: &mut BoundState) -> ControlResult<()> {
        for b in &self.bounds {
            coordinate_rows(
                &self.model,
                &b.kind,
                q,
                v,
                b.rows.start,
                &mut out.data,
                &mut out.jacobian,
                &mut out.value,
                &mut out.jdot_qdot,
            )?;
        }
        for r in 0..self.bound_rows() {
            out.velocity[r] = out.jacobian.row(r).iter().zip(v).map(|(a, b)| a * b).sum();
        }
        Ok(())
    }

    /// The tasks of a reference sample (its order, kinds and levels) with one K_P and K_V per
    /// task.
    pub fn from_reference(
        model: &Model,
        template: &ReferenceSample,
        stiffness: &[f64],
        damping: &[f64],
    ) -> ControlResult<Self> {
        let k = template.tasks.len();
        for (name, g) in [("stiffness", stiffness), ("damping", damping)] {
            if g.len() != k {
                return Err(bad(name.into(), format!("{g:?}"), &format!("needs one value per task ({k})")));
            }
        }
        let specs: Vec<TaskSpec> = template
            .tasks
            .iter()
            .enumerate()
            .map(|(i, t)| TaskSpec {
                name: t.name.clone(),
                kind: t.kind.clone(),
                level: t.level,
                stiffness: stiffness[i],
                damping: damping[i],
                weight: 1.0,
            })
            .collect();
        let tasks = Self::new(model, &specs)?;
        // The controller sorts by level; the reference must already be in that order.
        if template.tasks.windows(2).any(|w| w[0].level > w[1].level) {
            return Err(bad("reference.tasks".into(), "(order)".into(), "tasks must be listed by level"));
        }
        Ok(tasks)
    }

    /// The robot model the tasks are evaluated on.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of levels r.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Rows of level `l` (0-based) in the stacked task vector.
    pub fn level_rows(&self, l: usize) -> Range<usize> {
        self.levels[l].clone()
    }

    /// Total task rows.
    pub fn rows(&self) -> usize {
        self.levels.last().map_or(0, |r| r.end)
    }

    /// K_P per row.
    pub fn stiffness(&self) -> &DVector<f64> {
        &self.stiffness
    }

    /// K_V per row.
    pub fn damping(&self) -> &DVector<f64> {
        &self.damping
    }

    /// Cost weight per row (1 unless the task says otherwise).
    pub fn weight(&self) -> &DVector<f64> {
        &self.weight
    }

    /// Replace the tasks' cost weights, one per task in the order they were given (> 0).
    pub fn with_weights(mut self, weights: &[f64]) -> ControlResult<Self> {
        if weights.len() != self.tasks.len() {
            return Err(bad(
                "weight".into(),
                format!("{weights:?}"),
                &format!("needs one value per task ({})", self.tasks.len()),
            ));
        }
        for (i, (t, &w)) in self.tasks.iter().zip(weights).enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(bad(format!("tasks[{i}].weight"), w.to_string(), "must be finite and > 0"));
            }
            for r in t.rows.clone() {
                self.weight[r] = w;
            }
        }
        Ok(self)
    }

    /// Task names in row order of their first row.
    pub fn names(&self) -> Vec<&str> {
        self.tasks.iter().map(|t| t.name.as_str()).collect()
    }

    /// A state buffer for [`Tasks::evaluate`].
    pub fn state(&self) -> TaskState {
        let (m, n) = (self.rows(), self.model.nv());
        TaskState {
            jacobian: DMatrix::zeros(m, n),
            jdot_qdot: DVector::zeros(m),
            error: DVector::zeros(m),
            velocity: DVector::zeros(m),
            target_velocity: DVector::zeros(m),
            target_acceleration: DVector::zeros(m),
            data: Data::new(&self.model),
        }
    }

    fn targets<'a>(&self, reference: &'a ReferenceSample) -> ControlResult<&'a [TaskTarget]> {
        if reference.tasks.len() != self.tasks.len() {
            return Err(ControlError::Input {
                field: "reference.tasks",
                reason: format!(
                    "{} tasks, the controller was built for {}",
                    reference.tasks.len(),
                    self.tasks.len()
                ),
            });
        }
        for (t, r) in self.tasks.iter().zip(&reference.tasks) {
            let m = t.rows.len();
            for (name, x) in [("x", &r.x), ("v", &r.v), ("a", &r.a)] {
                if x.len() != m {
                    return Err(ControlError::Input {
                        field: "reference.tasks",
                        reason: format!("task {}: {name} has length {}, expected {m}", t.name, x.len()),
                    });
                }
                if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                    return Err(ControlError::Input {
                        field: "reference.tasks",
                        reason: format!("task {}: {name}[{i}] = {} is not finite", t.name, x[i]),
                    });
                }
            }
        }
        Ok(&reference.tasks)
    }

    /// J, J̇q̇, x̃, ẋ and the targets' ẋ_d, ẍ_d at (q, q̇), into `out` (no allocation).
    pub fn evaluate(
        &self,
        q: &[f64],
        v: &[f64],
        reference: &ReferenceSample,
        out: &mut TaskState,
    ) -> ControlResult<()> {
        let targets = self.targets(reference)?;
        let model = &self.model;
        for (t, target) in self.tasks.iter().zip(targets) {
            let r0 = t.rows.start;
            match &t.kind {
                Resolved::Orientation { frame } => {
                    let jac = frame_jacobian(model, &mut out.data, q, *frame)?;
                    for c in 0..3 {
                        out.jacobian.row_mut(r0 + c).copy_from(&jac.row(3 + c));
                    }
                    let r = frame_placement(model, &out.data, *frame)?.rotation;
                    let rd = rotation_exp(&Vec3::new(target.x[0], target.x[1], target.x[2]));
                    let e = rotation_log(&(r * rd.transpose()));
                    let acc = frame_jdot_qdot(model, &mut out.data, q, v, *frame)?;
                    for c in 0..3 {
                        out.error[r0 + c] = e[c];
                        out.jdot_qdot[r0 + c] = acc[3 + c];
                    }
                }
                kind => {
                    coordinate_rows(
                        model,
                        kind,
                        q,
                        v,
                        r0,
                        &mut out.data,
                        &mut out.jacobian,
                        &mut out.error,
                        &mut out.jdot_qdot,
                    )?;
                    for c in 0..t.rows.len() {
                        out.error[r0 + c] -= target.x[c];
                    }
                }
            }
            for c in 0..t.rows.len() {
                out.target_velocity[r0 + c] = target.v[c];
                out.target_acceleration[r0 + c] = target.a[c];
            }
        }
        for r in 0..self.rows() {
            out.velocity[r] = out.jacobian.row(r).iter().zip(v).map(|(a, b)| a * b).sum();
        }
        Ok(())
    }

    /// The displacement of the targets from `now` to `later` in the error chart of
    /// [`Tasks::evaluate`] (x_d(later) − x_d(now); for an orientation log(R_d,later R_d,nowᵀ)),
    /// and the targets' velocity and acceleration at `later`, per row into `dx`, `dv`, `da`.
    pub fn target_step(
        &self,
        now: &ReferenceSample,
        later: &ReferenceSample,
        dx: &mut [f64],
        dv: &mut [f64],
        da: &mut [f64],
    ) -> ControlResult<()> {
        let a = self.targets(now)?;
        let b = self.targets(later)?;
        for ((t, ta), tb) in self.tasks.iter().zip(a).zip(b) {
            let r0 = t.rows.start;
            match t.kind {
                Resolved::Orientation { .. } => {
                    let ra = rotation_exp(&Vec3::new(ta.x[0], ta.x[1], ta.x[2]));
                    let rb = rotation_exp(&Vec3::new(tb.x[0], tb.x[1], tb.x[2]));
                    let w = rotation_log(&(rb * ra.transpose()));
                    dx[r0..r0 + 3].copy_from_slice(w.as_slice());
                }
                _ => {
                    for c in 0..t.rows.len() {
                        dx[r0 + c] = tb.x[c] - ta.x[c];
                    }
                }
            }
            for c in 0..t.rows.len() {
                dv[r0 + c] = tb.v[c];
                da[r0 + c] = tb.a[c];
            }
        }
        Ok(())
    }
}
