//! What a run records each sampling period, into buffers allocated before the first step: the
//! log row (true and measured state, reference and error, torques, the controller's
//! diagnostics) and the accumulators of the metrics (docs/ARCHITECTURE.md, "Metrics").

use crate::controllers::Limits;
use crate::error::{ExperimentError, ExperimentResult};
use crate::log::RunLog;
use crate::metrics::{ErrorStats, JointCost, TaskCost};
use crate::scenario::Scenario;
use crate::summary::{Costs, Violations, WatchdogStats};
use tdectl_control::task::{TaskState, Tasks};
use tdectl_control::{pointing_coordinates, ReferenceSample, TaskKind};
use tdectl_model::spatial::{rotation_exp, rotation_log, Vec3};
use tdectl_model::{forward_kinematics, frame_placement, Data, FrameId, Model};
use tdectl_sim::StepRecord;

/// Resolved task coordinate bookkeeping.
pub(crate) struct TaskInfo {
    frame: Option<FrameId>,
    kind: TaskKind,
    coords: Vec<String>,
    units: Vec<&'static str>,
}

/// Units of joint `j`'s position, velocity and torque.
pub(crate) fn joint_units(model: &Model, j: usize) -> (&'static str, &'static str, &'static str) {
    if model.joints()[j].kind == tdectl_model::JointKind::Prismatic {
        ("m", "m/s", "N")
    } else {
        ("rad", "rad/s", "N·m")
    }
}

pub(crate) fn task_infos(model: &Model, sample: &ReferenceSample) -> ExperimentResult<Vec<TaskInfo>> {
    let mut out = Vec::new();
    for t in &sample.tasks {
        let (frame, coords, units) = match &t.kind {
            TaskKind::Position { frame, axes } => {
                let id = model.frame_id(frame)?;
                let coords = axes.iter().map(|a| format!("{}.{}", t.name, ["x", "y", "z"][*a])).collect();
                (Some(id), coords, vec!["m"; axes.len()])
            }
            TaskKind::Orientation { frame } => {
                let id = model.frame_id(frame)?;
                (
                    Some(id),
                    ["ox", "oy", "oz"].iter().map(|a| format!("{}.{a}", t.name)).collect(),
                    vec!["rad"; 3],
                )
            }
            TaskKind::Joint { joints } => (
                None,
                joints.iter().map(|j| format!("{}.q{j}", t.name)).collect(),
                joints.iter().map(|&j| joint_units(model, j).0).collect(),
            ),
            TaskKind::Pointing { frame, .. } => (
                Some(model.frame_id(frame)?),
                ["b1", "b2"].iter().map(|a| format!("{}.{a}", t.name)).collect(),
                vec!["1"; 2],
            ),
        };
        out.push(TaskInfo { frame, kind: t.kind.clone(), coords, units });
    }
    Ok(out)
}

/// Task coordinates of configuration `q` and their errors against the target, appended to
/// `values` and `errors` (no allocation once they have capacity).
fn task_values(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    infos: &[TaskInfo],
    sample: &ReferenceSample,
    values: &mut Vec<f64>,
    errors: &mut Vec<f64>,
) -> ExperimentResult<()> {
    values.clear();
    errors.clear();
    forward_kinematics(model, data, q)?;
    for (info, t) in infos.iter().zip(&sample.tasks) {
        match &info.kind {
            TaskKind::Position { axes, .. } => {
                let p =
                    frame_placement(model, data, info.frame.expect("position task has a frame"))?.translation;
                for (c, a) in axes.iter().enumerate() {
                    values.push(p[*a]);
                    errors.push(t.x[c] - p[*a]);
                }
            }
            TaskKind::Orientation { .. } => {
                let r =
                    frame_placement(model, data, info.frame.expect("orientation task has a frame"))?.rotation;
                let target = rotation_exp(&Vec3::new(t.x[0], t.x[1], t.x[2]));
                let e = rotation_log(&(target * r.transpose()));
                // The measured orientation in the target's chart, x_d − log(R_d Rᵀ): continuous
                // where log(R) itself jumps (a rotation angle through π, a tool pointing down).
                for c in 0..3 {
                    values.push(t.x[c] - e[c]);
                    errors.push(e[c]);
                }
            }
            TaskKind::Joint { joints } => {
                for (c, j) in joints.iter().enumerate() {
                    values.push(q[*j]);
                    errors.push(t.x[c] - q[*j]);
                }
            }
            TaskKind::Pointing { axis, basis, .. } => {
                let r =
                    frame_placement(model, data, info.frame.expect("pointing task has a frame"))?.rotation;
                for (c, x) in pointing_coordinates(&r, axis, basis).into_iter().enumerate() {
                    values.push(x);
                    errors.push(t.x[c] - x);
                }
            }
        }
    }
    Ok(())
}

/// The recorded coordinates: the joints for a joint reference, else every task coordinate.
fn coordinates(model: &Model, infos: &[TaskInfo], joint_ref: bool) -> (Vec<String>, Vec<String>) {
    let n = model.nv();
    if joint_ref {
        (
            (0..n).map(|i| format!("q{i}")).collect(),
            (0..n).map(|i| joint_units(model, i).0.to_string()).collect(),
        )
    } else {
        (
            infos.iter().flat_map(|t| t.coords.clone()).collect(),
            infos.iter().flat_map(|t| t.units.iter().map(|u| u.to_string())).collect(),
        )
    }
}

/// The log's columns (docs/scenarios.md, "Outputs").
fn columns(n: usize, joint_ref: bool, coords: &[String], diagnostics: &[String]) -> Vec<String> {
    let mut columns = vec!["t".to_string()];
    for i in 0..n {
        columns.extend([
            format!("q{i}"),
            format!("v{i}"),
            format!("q{i}_meas"),
            format!("v{i}_meas"),
            format!("a{i}_meas"),
        ]);
    }
    if joint_ref {
        for i in 0..n {
            columns.extend([format!("q{i}_ref"), format!("v{i}_ref"), format!("e{i}")]);
        }
    } else {
        for c in coords {
            columns.extend([c.clone(), format!("{c}_ref"), format!("{c}_err")]);
        }
    }
    for i in 0..n {
        columns.extend([format!("tau{i}_cmd"), format!("tau{i}"), format!("tau{i}_ext")]);
    }
    columns.push("step_time_us".into());
    columns.extend(["fault_active".to_string(), "watchdog".to_string()]);
    columns.extend(diagnostics.iter().cloned());
    columns
}

/// The task-space part of the recorder: task coordinates of the measured and the true state,
/// and the motion-dynamics error (4.28) that the cost (4.36) weighs.
struct TaskRecorder<'a> {
    infos: &'a [TaskInfo],
    cost_tasks: Option<&'a Tasks>,
    cost_state: Option<TaskState>,
    motion_error: Vec<f64>,
    kin: Data,
    values: Vec<f64>,
    errors: Vec<f64>,
    values_true: Vec<f64>,
    errors_true: Vec<f64>,
    costs: Vec<TaskCost>,
}

/// Everything recorded over a run.
pub(crate) struct Recorder<'a> {
    model: &'a Model,
    template: &'a ReferenceSample,
    limits: &'a Limits,
    sample_time: f64,
    pub(crate) coords: Vec<String>,
    pub(crate) units: Vec<String>,
    pub(crate) log: RunLog,
    row: Vec<f64>,
    pub(crate) stats: ErrorStats,
    pub(crate) stats_true: ErrorStats,
    joint_cost: Option<JointCost>,
    tasks: TaskRecorder<'a>,
    pub(crate) violations: Violations,
    pub(crate) times: Vec<u64>,
    e: Vec<f64>,
    de: Vec<f64>,
    e_true: Vec<f64>,
    prev_tau: Vec<f64>,
    dtau_sq_sum: Vec<f64>,
    /// End of the last recorded period, s.
    pub(crate) last_time: f64,
    pub(crate) watchdog: WatchdogStats,
    pub(crate) torque_finite: bool,
    pub(crate) max_torque_ratio: f64,
}

impl<'a> Recorder<'a> {
    /// Buffers for a run of `s` on `model` (every one sized before the first step).
    pub(crate) fn new(
        s: &Scenario,
        model: &'a Model,
        limits: &'a Limits,
        template: &'a ReferenceSample,
        infos: &'a [TaskInfo],
        cost_tasks: Option<&'a Tasks>,
        diagnostics: &[String],
    ) -> Self {
        let n = model.nv();
        let joint_ref = template.joint.is_some();
        let (coords, units) = coordinates(model, infos, joint_ref);
        let columns = columns(n, joint_ref, &coords, diagnostics);
        let steps = (s.duration / s.sample_time).round() as usize;
        let log = RunLog::new(columns.clone(), steps);
        let tasks = TaskRecorder {
            infos,
            cost_tasks,
            cost_state: cost_tasks.map(Tasks::state),
            motion_error: vec![0.0; cost_tasks.map_or(0, Tasks::rows)],
            kin: Data::new(model),
            values: Vec::with_capacity(coords.len()),
            errors: Vec::with_capacity(coords.len()),
            values_true: Vec::new(),
            errors_true: Vec::with_capacity(coords.len()),
            costs: infos.iter().map(|_| TaskCost::new(s.metrics.task_q, s.metrics.task_r)).collect(),
        };
        Self {
            model,
            template,
            limits,
            sample_time: s.sample_time,
            stats: ErrorStats::new(coords.clone()),
            stats_true: ErrorStats::new(coords.clone()),
            coords,
            units,
            log,
            row: Vec::with_capacity(columns.len()),
            joint_cost: joint_ref.then(|| JointCost::new(s.metrics.cost_q, s.metrics.cost_r, n)),
            tasks,
            violations: Violations::default(),
            times: Vec::with_capacity(steps),
            e: vec![0.0; n],
            de: vec![0.0; n],
            e_true: vec![0.0; n],
            prev_tau: vec![0.0; n],
            dtau_sq_sum: vec![0.0; n],
            last_time: 0.0,
            watchdog: WatchdogStats::default(),
            torque_finite: true,
            max_torque_ratio: 0.0,
        }
    }

    /// One sampling period.
    pub(crate) fn record(&mut self, r: &StepRecord) -> ExperimentResult<()> {
        let n = self.model.nv();
        self.last_time = r.time + self.sample_time;
        let m = r.measurement;
        self.row.clear();
        self.row.push(r.time);
        for i in 0..n {
            self.row.extend([r.q_true[i], r.v_true[i], m.q[i], m.v[i], m.a[i]]);
        }
        if r.reference.joint.is_some() {
            self.joint_errors(r);
        } else {
            self.task_errors(r)?;
        }
        self.torques_and_limits(r);
        self.row.extend_from_slice(r.diagnostics);
        self.times.push(r.step_time_ns);
        self.log.push_row(&self.row).map_err(|err| ExperimentError::Output(err.to_string()))
    }

    /// Joint reference: the errors of the measured and the true state, the cost (3.63).
    fn joint_errors(&mut self, r: &StepRecord) {
        let (m, Some(j)) = (r.measurement, &r.reference.joint) else { return };
        for i in 0..self.e.len() {
            self.e[i] = j.q[i] - m.q[i];
            self.de[i] = j.v[i] - m.v[i];
            self.e_true[i] = j.q[i] - r.q_true[i];
            self.row.extend([j.q[i], j.v[i], self.e[i]]);
        }
        // A corrupted measurement (an injected NaN) is not an error sample; the true state is.
        if self.e.iter().chain(&self.de).all(|x| x.is_finite()) {
            self.stats.add(&self.e);
            if let Some(c) = self.joint_cost.as_mut() {
                c.add(&self.e, &self.de, r.tau_command);
            }
        }
        self.stats_true.add(&self.e_true);
    }

    /// Task reference: task coordinates, their errors, the cost (4.36).
    fn task_errors(&mut self, r: &StepRecord) -> ExperimentResult<()> {
        let m = r.measurement;
        let t = &mut self.tasks;
        // A corrupted measurement (an injected fault) has no task coordinates: NaN in the log,
        // left out of the statistics; the true state is always evaluated.
        let measured_ok = m.q.iter().chain(m.v.iter()).chain(m.a.iter()).all(|x| x.is_finite());
        if measured_ok {
            task_values(
                self.model,
                &mut t.kin,
                m.q.as_slice(),
                t.infos,
                r.reference,
                &mut t.values,
                &mut t.errors,
            )?;
        } else {
            t.values.clear();
            t.errors.clear();
            t.values.resize(self.coords.len(), f64::NAN);
            t.errors.resize(self.coords.len(), f64::NAN);
        }
        task_values(
            self.model,
            &mut t.kin,
            r.q_true,
            t.infos,
            r.reference,
            &mut t.values_true,
            &mut t.errors_true,
        )?;
        let mut c = 0;
        for target in r.reference.tasks.iter() {
            for k in 0..target.x.len() {
                self.row.extend([t.values[c], target.x[k], t.errors[c]]);
                c += 1;
            }
        }
        if t.errors.iter().all(|x| x.is_finite()) {
            self.stats.add(&t.errors);
        }
        self.stats_true.add(&t.errors_true);
        let dtau_sq: f64 = if r.k == 0 {
            0.0
        } else {
            r.tau_command.iter().zip(&self.prev_tau).map(|(a, b)| (a - b) * (a - b)).sum()
        };
        if measured_ok {
            t.motion_error(r)?;
        }
        let mut start = 0;
        for (cost, target) in t.costs.iter_mut().zip(&r.reference.tasks) {
            if measured_ok {
                cost.add(&t.motion_error[start..start + target.x.len()], dtau_sq);
            }
            start += target.x.len();
        }
        Ok(())
    }

    /// Torques in the log; limit excesses, Δτ, finiteness and the largest |τ|/limit.
    fn torques_and_limits(&mut self, r: &StepRecord) {
        let (pos_lim, vel_lim, tau_lim) = self.limits;
        let dt = self.sample_time;
        for i in 0..self.prev_tau.len() {
            if r.k > 0 {
                self.dtau_sq_sum[i] += (r.tau_command[i] - self.prev_tau[i]).powi(2);
            }
            self.row.extend([r.tau_command[i], r.tau_applied[i], r.tau_external[i]]);
            self.violations.position.add(r.q_true[i], pos_lim[i].0, pos_lim[i].1, dt);
            self.violations.velocity.add(r.v_true[i], -vel_lim[i], vel_lim[i], dt);
            self.violations.torque.add(r.tau_command[i], -tau_lim[i], tau_lim[i], dt);
            self.prev_tau[i] = r.tau_command[i];
        }
        self.row.push(r.step_time_ns as f64 / 1000.0);
        self.row.extend([r.fault_active as u8 as f64, r.watchdog as f64]);
        let wd = &mut self.watchdog;
        wd.fault_periods += r.fault_active as usize;
        match r.watchdog {
            1 => wd.failed_periods += 1,
            2 => wd.overrun_periods += 1,
            _ => {}
        }
        if r.watchdog != 0 && wd.first_at.is_none() {
            wd.first_at = Some(r.time);
            wd.first_error = r.controller_error.map(str::to_string);
        }
        for (c, lim) in r.tau_command.iter().zip(tau_lim) {
            self.torque_finite &= c.is_finite();
            self.max_torque_ratio = self.max_torque_ratio.max(c.abs() / lim);
        }
    }

    /// RMS of τ(k) − τ(k−1) per joint, N·m.
    pub(crate) fn delta_tau_rms(&self) -> Vec<f64> {
        self.dtau_sq_sum.iter().map(|s| (s / (self.times.len().max(2) - 1) as f64).sqrt()).collect()
    }

    /// The average costs, per the reference's kind.
    pub(crate) fn costs(&self) -> Costs {
        Costs {
            joint: self.joint_cost.as_ref().map(JointCost::value),
            joint_input: self.joint_cost.as_ref().map(JointCost::input_part),
            tasks: self
                .tasks
                .infos
                .iter()
                .zip(&self.template.tasks)
                .zip(&self.tasks.costs)
                .map(|((_, t), c)| (t.name.clone(), c.value()))
                .collect(),
        }
    }
}

impl TaskRecorder<'_> {
    /// (4.36) weighs the motion-dynamics error (4.28) e = ẍ̃ + K_V ẋ̃ + K_P x̃ from the
    /// measurements (ẍ = J q̈ + J̇q̇ with the measured q̈).
    fn motion_error(&mut self, r: &StepRecord) -> ExperimentResult<()> {
        let m = r.measurement;
        let (Some(tasks), Some(st)) = (self.cost_tasks, self.cost_state.as_mut()) else { return Ok(()) };
        tasks.evaluate(m.q.as_slice(), m.v.as_slice(), r.reference, st)?;
        let (kp, kv) = (tasks.stiffness(), tasks.damping());
        for (row, e) in self.motion_error.iter_mut().enumerate() {
            let acc: f64 = st.jacobian.row(row).iter().zip(m.a.iter()).map(|(j, a)| j * a).sum::<f64>()
                + st.jdot_qdot[row];
            *e = acc - st.target_acceleration[row] + kv[row] * st.error_rate(row) + kp[row] * st.error[row];
        }
        Ok(())
    }
}
