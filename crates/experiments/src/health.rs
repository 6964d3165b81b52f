//! The health of a run, judged after the closed loop from the log and the summary (nothing here
//! runs inside a control or simulation step): the status `limits_violated` and the warnings.
//!
//! The checks and their default thresholds are documented in docs/scenarios.md (`[health]`);
//! [`HealthThresholds::default`] holds the defaults. A scenario may tighten any threshold, or
//! loosen it at the price of a `health_loosened` warning.

use crate::log::RunLog;
use crate::record::joint_units;
use crate::scenario::HealthSpec;
use crate::summary::Summary;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use tdectl_control::{pointing_coordinates, ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::analysis::tde_condition;
use tdectl_model::spatial::{rotation_exp, rotation_log, Placement, Vec3};
use tdectl_model::{crba, forward_kinematics, frame_jacobian, frame_placement, Data, JointKind, Model};
use tdectl_sim::{PayloadAction, PayloadEvent};

/// One finding about a run that is not bad enough to change its status.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Warning {
    /// What was found: `torque_chatter`, `at_velocity_limit`, `at_torque_limit`,
    /// `position_excess`, `velocity_excess`, `null_space_drift`, `qp_softened`, `qp_fallback`,
    /// `tde_unstable`, `task_unreachable`, `health_loosened`.
    pub code: String,
    /// Where: `"joint 2"`, `"task ee"`, `"run"`, or the `[health]` key (`"health.limit_time"`).
    pub subject: String,
    /// The measured value (its unit is in `message`).
    pub value: f64,
    /// The threshold it was compared with (for `health_loosened`: the default).
    pub threshold: f64,
    /// One human-readable line with units.
    pub message: String,
}

/// The thresholds of the health checks (SI units; fractions are of the limit or of the run).
#[derive(Clone, Debug, PartialEq)]
pub struct HealthThresholds {
    /// `limits_violated`: largest excess of a position (of the range's half-width) or velocity
    /// limit, as a fraction of the limit.
    pub limit_excess: f64,
    /// `limits_violated`: time beyond one limit of one joint, in total, s.
    pub limit_time: f64,
    /// `position_excess` / `velocity_excess`: a smaller excess, as a fraction of the limit.
    pub excess_warning: f64,
    /// `torque_chatter`: RMS of τ(k) − τ(k−1) as a fraction of the joint's torque limit.
    pub torque_chatter: f64,
    /// `at_velocity_limit`: fraction of the run within 1 % of the velocity limit.
    pub at_velocity_limit: f64,
    /// `at_torque_limit`: fraction of the run with the command at the torque limit.
    pub at_torque_limit: f64,
    /// `null_space_drift`: RMS joint velocity in the null space of the stacked task Jacobians, rad/s.
    pub null_space_drift: f64,
    /// `qp_softened`: softened steps.
    pub qp_softened: f64,
    /// `qp_fallback`: fallback steps.
    pub qp_fallback: f64,
    /// `tde_unstable`: largest eigenvalue of M(q)⁻¹M̄.
    pub tde_eigenvalue: f64,
    /// `task_unreachable`: smallest position-task error over the second half of the run, m.
    pub task_error_position: f64,
    /// `task_unreachable`: the same for orientation and joint tasks, rad.
    pub task_error_angle: f64,
}

impl Default for HealthThresholds {
    fn default() -> Self {
        Self {
            limit_excess: 0.05,
            limit_time: 0.05,
            excess_warning: 0.0,
            torque_chatter: 0.25,
            at_velocity_limit: 0.05,
            at_torque_limit: 0.05,
            null_space_drift: 0.1,
            qp_softened: 0.0,
            qp_fallback: 0.0,
            tde_eigenvalue: 2.0,
            task_error_position: 0.02,
            task_error_angle: 0.05,
        }
    }
}

impl HealthThresholds {
    fn slots(&mut self) -> [(&'static str, &mut f64); 12] {
        [
            ("limit_excess", &mut self.limit_excess),
            ("limit_time", &mut self.limit_time),
            ("excess_warning", &mut self.excess_warning),
            ("torque_chatter", &mut self.torque_chatter),
            ("at_velocity_limit", &mut self.at_velocity_limit),
            ("at_torque_limit", &mut self.at_torque_limit),
            ("null_space_drift", &mut self.null_space_drift),
            ("qp_softened", &mut self.qp_softened),
            ("qp_fallback", &mut self.qp_fallback),
            ("tde_eigenvalue", &mut self.tde_eigenvalue),
            ("task_error_position", &mut self.task_error_position),
            ("task_error_angle", &mut self.task_error_angle),
        ]
    }

    /// The scenario's thresholds (the checked `[health]` section), and a `health_loosened`
    /// warning for every value looser (larger) than its default.
    pub fn from_spec(spec: &HealthSpec) -> (Self, Vec<Warning>) {
        let mut t = Self::default();
        let mut warnings = Vec::new();
        for ((key, slot), (_, value)) in t.slots().into_iter().zip(spec.entries()) {
            let Some(v) = value else { continue };
            if v > *slot {
                warnings.push(Warning {
                    code: "health_loosened".into(),
                    subject: format!("health.{key}"),
                    value: v,
                    threshold: *slot,
                    message: format!(
                        "health.{key} = {v} is looser than the default {}: this run is judged more leniently",
                        *slot
                    ),
                });
            }
            *slot = v;
        }
        (t, warnings)
    }
}

/// What the health checks need beyond the summary and the log.
pub(crate) struct HealthInputs<'a> {
    /// The plant's model without payloads (the schedule is in `payload_events`).
    pub model: &'a Model,
    pub payload_events: &'a [PayloadEvent],
    pub position_limits: &'a [(f64, f64)],
    pub velocity_limits: &'a [f64],
    pub torque_limits: &'a [f64],
    /// M̄ = ḡ⁻¹ of a controller that uses time-delay estimation.
    pub m_bar: Option<&'a [f64]>,
    /// The reference's first sample (its tasks, in order).
    pub template: &'a ReferenceSample,
    pub log: &'a RunLog,
    pub spec: &'a HealthSpec,
}

/// One joint's excess of one limit over the run.
struct Excess {
    joint: usize,
    kind: &'static str,
    /// Largest |value| beyond the limit (signed value kept for the message).
    value: f64,
    excess: f64,
    time: f64,
    /// The limit as written in the message (`±1.745` or `[-1.0, 2.0]`).
    limit_text: String,
    /// The scale the fractions refer to: |limit| or the range's half-width.
    scale: f64,
    unit: &'static str,
}

fn excesses(inp: &HealthInputs, dt: f64) -> Vec<Excess> {
    let mut out = Vec::new();
    let n = inp.model.nv();
    for j in 0..n {
        let (pu, vu, _) = joint_units(inp.model, j);
        let (lo, hi) = inp.position_limits[j];
        let vmax = inp.velocity_limits[j];
        let checks = [
            ("position", format!("q{j}"), lo, hi, (hi - lo) / 2.0, pu),
            ("velocity", format!("v{j}"), -vmax, vmax, vmax, vu),
        ];
        for (kind, col, lo, hi, scale, unit) in checks {
            if !(scale.is_finite() && scale > 0.0) {
                continue;
            }
            let Some(x) = inp.log.column(&col) else { continue };
            let (mut excess, mut value, mut steps) = (0.0f64, 0.0, 0usize);
            for &v in x.iter().filter(|v| v.is_finite()) {
                let e = (v - hi).max(lo - v);
                if e > 0.0 {
                    steps += 1;
                    if e > excess {
                        excess = e;
                        value = v;
                    }
                }
            }
            if steps > 0 {
                let limit_text = if (hi + lo).abs() <= 1e-12 * scale {
                    format!("±{hi:.4} {unit}")
                } else {
                    format!("[{lo:.4}, {hi:.4}] {unit}")
                };
                out.push(Excess {
                    joint: j,
                    kind,
                    value,
                    excess,
                    time: steps as f64 * dt,
                    limit_text,
                    scale,
                    unit,
                });
            }
        }
    }
    out
}

/// The health of a finished run: `Some(detail)` when an `ok` run is to end `limits_violated`,
/// and the warnings, in a fixed order (limits, chatter, time at limits, QP, TDE, tasks).
pub(crate) fn assess(summary: &Summary, inp: &HealthInputs) -> (Option<String>, Vec<Warning>) {
    let (th, mut warnings) = HealthThresholds::from_spec(inp.spec);
    let dt = summary.sample_time;
    let n = inp.model.nv();
    let violated = limit_checks(inp, &th, dt, &mut warnings);
    let detail = (summary.status == "ok").then_some(violated).flatten();
    warnings.extend(chatter_checks(summary, inp, &th));
    warnings.extend(time_at_limit_checks(inp, &th, dt));
    warnings.extend(qp_checks(summary, &th));
    let q = Columns::new(inp.log, "q", n);
    let v = Columns::new(inp.log, "v", n);
    let stride = ((0.01 / dt).round() as usize).max(1);
    if let (Some(q), Some(m_bar)) = (&q, inp.m_bar) {
        if let Some(w) = tde_check(inp, q, m_bar, stride, dt, th.tde_eigenvalue) {
            warnings.push(w);
        }
    }
    if let (Some(q), Some(v), false) = (&q, &v, inp.template.tasks.is_empty()) {
        if let Some(w) = null_space_check(inp, q, v, stride, th.null_space_drift) {
            warnings.push(w);
        }
        warnings.extend(task_checks(inp, q, &th));
    }
    (detail, warnings)
}

/// Limits: the worst excess beyond the tolerance is the `limits_violated` detail (with the other
/// violating joints named after it); smaller excesses warn.
fn limit_checks(
    inp: &HealthInputs,
    th: &HealthThresholds,
    dt: f64,
    warnings: &mut Vec<Warning>,
) -> Option<String> {
    let mut violated: Vec<(f64, String)> = Vec::new();
    for e in excesses(inp, dt) {
        let tol = th.limit_excess * e.scale;
        let what = format!("joint {} {}", e.joint, e.kind);
        if e.excess > tol || e.time > th.limit_time {
            let detail = format!(
                "{what} reached {:.4} {}: {:.4} {} beyond its limit {} (tolerance {:.4} {} = {} % of {:.4}), {:.3} s beyond it in total (tolerance {} s)",
                e.value,
                e.unit,
                e.excess,
                e.unit,
                e.limit_text,
                tol,
                e.unit,
                th.limit_excess * 100.0,
                e.scale,
                e.time,
                th.limit_time
            );
            violated.push((e.excess / e.scale, detail));
        } else if e.excess > th.excess_warning * e.scale {
            warnings.push(Warning {
                code: format!("{}_excess", e.kind),
                subject: format!("joint {}", e.joint),
                value: e.excess,
                threshold: th.excess_warning * e.scale,
                message: format!(
                    "{what} reached {:.4} {}, {:.3e} {} beyond its limit {} for {:.3} s in total (below the limits_violated tolerance of {:.4} {} or {} s)",
                    e.value, e.unit, e.excess, e.unit, e.limit_text, e.time, tol, e.unit, th.limit_time
                ),
            });
        }
    }
    violated.sort_by(|a, b| b.0.total_cmp(&a.0));
    (!violated.is_empty()).then(|| {
        let mut d = violated[0].1.clone();
        if violated.len() > 1 {
            let others: Vec<&str> =
                violated[1..].iter().map(|(_, t)| t.split(" reached").next().unwrap_or(t.as_str())).collect();
            d.push_str(&format!("; also {}", others.join(", ")));
        }
        d
    })
}

/// Torque chatter, from the summary's RMS of Δτ per joint.
fn chatter_checks(summary: &Summary, inp: &HealthInputs, th: &HealthThresholds) -> Vec<Warning> {
    let mut warnings = Vec::new();
    for (j, (&rms, &lim)) in summary.delta_tau_rms.iter().zip(inp.torque_limits).enumerate() {
        let ratio = rms / lim;
        if lim.is_finite() && ratio.is_finite() && ratio > th.torque_chatter {
            let tu = joint_units(inp.model, j).2;
            warnings.push(Warning {
                code: "torque_chatter".into(),
                subject: format!("joint {j}"),
                value: ratio,
                threshold: th.torque_chatter,
                message: format!(
                    "joint {j}: the command changes by {rms:.3} {tu} RMS per step, {:.1} % of its {lim} {tu} torque limit (threshold {} %)",
                    ratio * 100.0,
                    th.torque_chatter * 100.0
                ),
            });
        }
    }
    warnings
}

/// Time within 1 % of the velocity limit and at the torque limit.
fn time_at_limit_checks(inp: &HealthInputs, th: &HealthThresholds, dt: f64) -> Vec<Warning> {
    let mut warnings = Vec::new();
    let rows = inp.log.len();
    let n = inp.model.nv();
    if rows > 0 {
        for j in 0..n {
            let (_, vu, tu) = joint_units(inp.model, j);
            let checks = [
                (
                    "at_velocity_limit",
                    format!("v{j}"),
                    inp.velocity_limits[j],
                    0.99,
                    "velocity",
                    vu,
                    th.at_velocity_limit,
                ),
                (
                    "at_torque_limit",
                    format!("tau{j}_cmd"),
                    inp.torque_limits[j],
                    0.999,
                    "torque",
                    tu,
                    th.at_torque_limit,
                ),
            ];
            for (code, col, lim, band, what, unit, threshold) in checks {
                let Some(x) = inp.log.column(&col).filter(|_| lim.is_finite()) else { continue };
                let at = x.iter().filter(|v| v.abs() >= band * lim).count();
                let fraction = at as f64 / rows as f64;
                if fraction > threshold {
                    warnings.push(Warning {
                        code: code.into(),
                        subject: format!("joint {j}"),
                        value: fraction,
                        threshold,
                        message: format!(
                            "joint {j} {} its {what} limit {lim:.4} {unit} for {:.3} s, {:.1} % of the run (threshold {} %)",
                            if band < 0.999 { "within 1 % of" } else { "at" },
                            at as f64 * dt,
                            fraction * 100.0,
                            threshold * 100.0
                        ),
                    });
                }
            }
        }
    }
    warnings
}

/// Softened and fallback QP steps.
fn qp_checks(summary: &Summary, th: &HealthThresholds) -> Vec<Warning> {
    let mut warnings = Vec::new();
    if let Some(qp) = &summary.qp {
        for (code, steps, first, threshold, what) in [
            (
                "qp_softened",
                qp.softened_steps,
                qp.first_softened,
                th.qp_softened,
                "softened its state constraints (the hard QP was infeasible)",
            ),
            (
                "qp_fallback",
                qp.fallback_steps,
                qp.first_fallback,
                th.qp_fallback,
                "solved no QP and used the last plan",
            ),
        ] {
            if steps as f64 > threshold {
                warnings.push(Warning {
                    code: code.into(),
                    subject: "run".into(),
                    value: steps as f64,
                    threshold,
                    message: format!(
                        "the controller {what} in {steps} steps, first at t = {:.3} s (threshold {threshold} steps)",
                        first.unwrap_or(f64::NAN)
                    ),
                });
            }
        }
    }
    warnings
}

/// The columns `<prefix>0 … <prefix>{n−1}` of the log.
struct Columns<'a>(Vec<&'a [f64]>);

impl<'a> Columns<'a> {
    fn new(log: &'a RunLog, prefix: &str, n: usize) -> Option<Self> {
        (0..n).map(|i| log.column(&format!("{prefix}{i}"))).collect::<Option<Vec<_>>>().map(Self)
    }

    fn row(&self, k: usize, out: &mut [f64]) -> bool {
        for (o, c) in out.iter_mut().zip(&self.0) {
            *o = c[k];
        }
        out.iter().all(|x| x.is_finite())
    }
}

/// The plant's model at time `t`: the payload schedule applied as the closed loop does.
struct PayloadModel<'a> {
    model: Model,
    events: &'a [PayloadEvent],
    done: Vec<bool>,
    attached: Vec<Option<tdectl_model::PayloadId>>,
}

impl<'a> PayloadModel<'a> {
    fn new(model: &Model, events: &'a [PayloadEvent]) -> Self {
        Self {
            model: model.clone(),
            events,
            done: vec![false; events.len()],
            attached: vec![None; events.len()],
        }
    }

    /// Apply every event up to `t` (called with increasing `t`).
    fn advance(&mut self, t: f64) {
        for (i, e) in self.events.iter().enumerate() {
            if !self.done[i] && e.time <= t + 1e-12 {
                self.done[i] = true;
                match &e.action {
                    PayloadAction::Attach { frame, payload } => {
                        self.attached[i] = self.model.attach_payload(*frame, *payload).ok();
                    }
                    PayloadAction::Drop { event } => {
                        if let Some(id) = self.attached.get_mut(*event).and_then(Option::take) {
                            let _ = self.model.detach_payload(id);
                        }
                    }
                }
            }
        }
    }
}

/// Eigenvalues of M(q)⁻¹M̄ (those of the symmetric M̄^{1/2}M⁻¹M̄^{1/2}) on the true q every
/// `stride` rows, with the true model (payloads included).
fn tde_check(
    inp: &HealthInputs,
    q: &Columns,
    m_bar: &[f64],
    stride: usize,
    dt: f64,
    threshold: f64,
) -> Option<Warning> {
    let n = inp.model.nv();
    let t = inp.log.column("t")?;
    let mut plant = PayloadModel::new(inp.model, inp.payload_events);
    let mut data = Data::new(inp.model);
    let mut qk = vec![0.0; n];
    let (mut samples, mut outside, mut max, mut min) = (0usize, 0usize, f64::NEG_INFINITY, f64::INFINITY);
    let mut first: Option<f64> = None;
    for k in (0..inp.log.len()).step_by(stride) {
        if !q.row(k, &mut qk) {
            continue;
        }
        plant.advance(t[k]);
        let Ok(m) = crba(&plant.model, &mut data, &qk) else { continue };
        let Some(c) = tde_condition(m, m_bar) else { continue };
        let (lo, hi) = (c.eigenvalue_min, c.eigenvalue_max);
        samples += 1;
        max = max.max(hi);
        min = min.min(lo);
        if hi > threshold || lo <= 0.0 {
            outside += 1;
            first.get_or_insert(t[k]);
        }
    }
    (outside > 0).then(|| Warning {
        code: "tde_unstable".into(),
        subject: "run".into(),
        value: max,
        threshold,
        message: format!(
            "eigenvalues of M(q)⁻¹M̄ in [{min:.3}, {max:.3}]: outside (0, {threshold}) in {outside} of {samples} configurations sampled every {:.0} ms ({:.1} %), first at t = {:.3} s — the time-delay estimate is unstable there",
            stride as f64 * dt * 1e3,
            100.0 * outside as f64 / samples.max(1) as f64,
            first.unwrap_or(f64::NAN)
        ),
    })
}

/// The stacked task Jacobian at `q` (rows in the reference's task order).
fn stacked_jacobian(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    tasks: &ReferenceSample,
) -> Option<DMatrix<f64>> {
    let n = model.nv();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for t in &tasks.tasks {
        match &t.kind {
            TaskKind::Position { frame, axes } => {
                let jac = frame_jacobian(model, data, q, model.frame_id(frame).ok()?).ok()?;
                rows.extend(axes.iter().map(|&a| jac.row(a).iter().copied().collect()));
            }
            TaskKind::Orientation { frame } => {
                let jac = frame_jacobian(model, data, q, model.frame_id(frame).ok()?).ok()?;
                rows.extend((3..6).map(|a| jac.row(a).iter().copied().collect()));
            }
            TaskKind::Joint { joints } => {
                rows.extend(joints.iter().map(|&j| (0..n).map(|c| f64::from(u8::from(c == j))).collect()));
            }
            TaskKind::Pointing { frame, axis, basis } => {
                // d(b·a)/dt = (a × b)·ω with a = R·axis.
                let id = model.frame_id(frame).ok()?;
                let jac = frame_jacobian(model, data, q, id).ok()?.clone_owned();
                let a = frame_placement(model, data, id).ok()?.rotation * Vec3::from(*axis);
                for b in basis {
                    let axb = a.cross(&Vec3::from(*b));
                    rows.push((0..n).map(|c| (0..3).map(|k| axb[k] * jac[(3 + k, c)]).sum()).collect());
                }
            }
        }
    }
    Some(DMatrix::from_fn(rows.len(), n, |r, c| rows[r][c]))
}

/// Singular values of the stacked task Jacobian below this fraction of the largest count as zero
/// (its numerical rank): the null space is exact; a near-singular direction still counts as
/// explained by the tasks.
const RANK_TOLERANCE: f64 = 1e-6;

/// RMS of the true joint velocity's component in the null space of the stacked task Jacobians.
fn null_space_check(
    inp: &HealthInputs,
    q: &Columns,
    v: &Columns,
    stride: usize,
    threshold: f64,
) -> Option<Warning> {
    let model = inp.model;
    let n = model.nv();
    let mut data = Data::new(model);
    let (mut qk, mut vk) = (vec![0.0; n], vec![0.0; n]);
    let (mut sum_sq, mut per_joint, mut samples) = (0.0, vec![0.0; n], 0usize);
    for k in (0..inp.log.len()).step_by(stride) {
        if !(q.row(k, &mut qk) && v.row(k, &mut vk)) {
            continue;
        }
        let j = stacked_jacobian(model, &mut data, &qk, inp.template)?;
        let svd = j.svd(false, true);
        let vt = svd.v_t.as_ref()?;
        // v minus its projection on the row space of J (singular values above the rank tolerance).
        let tol = RANK_TOLERANCE * svd.singular_values.max();
        let v_vec = DVector::from_column_slice(&vk);
        let mut null = v_vec.clone();
        for (i, _) in svd.singular_values.iter().enumerate().filter(|(_, &sigma)| sigma > tol) {
            let row = vt.row(i).transpose();
            null -= row.dot(&v_vec) * row;
        }
        sum_sq += null.norm_squared();
        for (p, x) in per_joint.iter_mut().zip(null.iter()) {
            *p += x * x;
        }
        samples += 1;
    }
    let rms = (sum_sq / samples.max(1) as f64).sqrt();
    (rms > threshold).then(|| {
        let (worst, w) = per_joint
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, s)| (i, (s / samples.max(1) as f64).sqrt()))
            .unwrap_or((0, 0.0));
        Warning {
            code: "null_space_drift".into(),
            subject: "run".into(),
            value: rms,
            threshold,
            message: format!(
                "joint motion no task explains: RMS {rms:.3} rad/s in the null space of the stacked task Jacobians (most in joint {worst}: {w:.3} rad/s RMS; threshold {threshold} rad/s)"
            ),
        }
    })
}

/// A bound on how far a frame can get from the origin of the first joint of its chain: the sum
/// of the distances between consecutive joint origins and to the frame, plus prismatic travel.
fn reach(model: &Model, frame: &str) -> Option<(Vec3, f64)> {
    tdectl_model::analysis::frame_reach(model, model.frame_id(frame).ok()?)
}

/// `task_unreachable`: a position target beyond the arm's reach, or a task error that stays above
/// its threshold over the whole second half of the run (true state).
fn task_checks(inp: &HealthInputs, q: &Columns, th: &HealthThresholds) -> Vec<Warning> {
    let mut out = Vec::new();
    let Some(t) = inp.log.column("t") else { return out };
    let Some(&t_end) = t.last() else { return out };
    let mut data = Data::new(inp.model);
    for task in &inp.template.tasks {
        let Some(refs) = task_coordinates(task)
            .iter()
            .map(|c| inp.log.column(&format!("{c}_ref")))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        if let Some(w) = unreachable_target(inp, task, &refs, t) {
            out.push(w);
            continue;
        }
        out.extend(unsettled_error(inp, task, &refs, q, t, t_end / 2.0, th, &mut data));
    }
    out
}

/// A task's logged coordinates (`ee.x`, `ee.ox`, `q1.q0`, …).
fn task_coordinates(task: &TaskTarget) -> Vec<String> {
    match &task.kind {
        TaskKind::Position { axes, .. } => {
            axes.iter().map(|a| format!("{}.{}", task.name, ["x", "y", "z"][*a])).collect()
        }
        TaskKind::Orientation { .. } => {
            ["ox", "oy", "oz"].iter().map(|a| format!("{}.{a}", task.name)).collect()
        }
        TaskKind::Joint { joints } => joints.iter().map(|j| format!("{}.q{j}", task.name)).collect(),
        TaskKind::Pointing { .. } => ["b1", "b2"].iter().map(|a| format!("{}.{a}", task.name)).collect(),
    }
}

/// The reach: a position target farther from the chain's first joint than the chain is long.
fn unreachable_target(inp: &HealthInputs, task: &TaskTarget, refs: &[&[f64]], t: &[f64]) -> Option<Warning> {
    let TaskKind::Position { frame, axes } = &task.kind else { return None };
    let (center, r) = reach(inp.model, frame)?;
    let (mut far, mut at) = (0.0f64, 0.0);
    for k in 0..inp.log.len() {
        let d: f64 = axes.iter().zip(refs).map(|(&a, c)| (c[k] - center[a]).powi(2)).sum::<f64>().sqrt();
        if d > far {
            far = d;
            at = t[k];
        }
    }
    (far > r * (1.0 + 1e-9)).then(|| Warning {
        code: "task_unreachable".into(),
        subject: format!("task {}", task.name),
        value: far,
        threshold: r,
        message: format!(
            "the target of task {} is {far:.4} m from the first joint of its chain at t = {at:.3} s; the arm reaches at most {r:.4} m",
            task.name
        ),
    })
}

/// The smallest error of a task over the second half of the run (from `half` on), if it never
/// comes below its threshold.
#[allow(clippy::too_many_arguments)]
fn unsettled_error(
    inp: &HealthInputs,
    task: &TaskTarget,
    refs: &[&[f64]],
    q: &Columns,
    t: &[f64],
    half: f64,
    th: &HealthThresholds,
    data: &mut Data,
) -> Option<Warning> {
    let model = inp.model;
    let (threshold, unit) = match &task.kind {
        TaskKind::Position { .. } => (th.task_error_position, "m"),
        TaskKind::Joint { joints }
            if joints.iter().any(|&j| model.joints()[j].kind == JointKind::Prismatic) =>
        {
            (th.task_error_position, "m")
        }
        _ => (th.task_error_angle, "rad"),
    };
    let mut qk = vec![0.0; model.nv()];
    let mut min = f64::INFINITY;
    for k in (0..inp.log.len()).filter(|&k| t[k] >= half) {
        if !q.row(k, &mut qk) {
            continue;
        }
        match task_error(model, data, task, refs, k, &qk) {
            Err(()) => break,
            Ok(Some(e)) if e.is_finite() => min = min.min(e),
            Ok(_) => {}
        }
    }
    (min.is_finite() && min > threshold).then(|| Warning {
        code: "task_unreachable".into(),
        subject: format!("task {}", task.name),
        value: min,
        threshold,
        message: format!(
            "the error of task {} never came below {min:.4} {unit} after t = {half:.3} s (threshold {threshold} {unit})",
            task.name
        ),
    })
}

/// A task's error at sample `k` of configuration `qk`: `Err` when the task's frame does not
/// exist (no sample can be evaluated), `Ok(None)` when the kinematics fail at this sample.
fn task_error(
    model: &Model,
    data: &mut Data,
    task: &TaskTarget,
    refs: &[&[f64]],
    k: usize,
    qk: &[f64],
) -> Result<Option<f64>, ()> {
    let placement = |data: &mut Data, frame: &str| -> Result<Option<Placement>, ()> {
        let id = model.frame_id(frame).map_err(|_| ())?;
        if forward_kinematics(model, data, qk).is_err() {
            return Ok(None);
        }
        frame_placement(model, data, id).map(Some).map_err(|_| ())
    };
    Ok(Some(match &task.kind {
        TaskKind::Position { frame, axes } => {
            let Some(p) = placement(data, frame)? else { return Ok(None) };
            axes.iter().zip(refs).map(|(&a, c)| (c[k] - p.translation[a]).powi(2)).sum::<f64>().sqrt()
        }
        TaskKind::Orientation { frame } => {
            let Some(p) = placement(data, frame)? else { return Ok(None) };
            let target = rotation_exp(&Vec3::new(refs[0][k], refs[1][k], refs[2][k]));
            rotation_log(&(target * p.rotation.transpose())).norm()
        }
        TaskKind::Joint { joints } => {
            joints.iter().zip(refs).map(|(&j, c)| (c[k] - qk[j]).powi(2)).sum::<f64>().sqrt()
        }
        TaskKind::Pointing { frame, axis, basis } => {
            let Some(p) = placement(data, frame)? else { return Ok(None) };
            let x = pointing_coordinates(&p.rotation, axis, basis);
            x.iter().zip(refs).map(|(x, c)| (c[k] - x).powi(2)).sum::<f64>().sqrt()
        }
    }))
}
