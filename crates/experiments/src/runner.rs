//! One run: build everything a scenario names (all input errors surface here, before any
//! output), run the closed loop, compute the metrics, and write summary.json, log.csv and plots
//! into a temporary directory that replaces the output directory only when complete.

use crate::build::{build_reference, initial_configuration, input_files};
use crate::error::{ExperimentError, ExperimentResult};
use crate::health::{HealthInputs, Warning};
use crate::log::{write_atomically, RunLog};
use crate::metrics::{ErrorStats, JointCost, QpStats, StepTimes, TaskCost, Violation};
use crate::plot::{plot_panels, plot_xy, Panel, Series};
use crate::qp_dump::{QpDump, QpWriter};
use crate::scenario::{
    AsmcSpec, ControllerSpec, DisturbanceSpec, FaultSpec, FrictionSpec, HimpcSpec, LoadedScenario,
    ScalarOrVec, Scenario, TaskBaselineSpec,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig, Barrier};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::himpc::{Himpc, HimpcConfig};
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::ibs::{Ibs, IbsConfig, TdcConfig};
use tdectl_control::impc::{Impc, ImpcConfig, SoftConstraints};
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::pd::{Pd, PdConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::{Controller, TaskKind};
use tdectl_files::{check_output_file, OutputDir};
use tdectl_model::spatial::{rotation_exp, rotation_log, Vec3};
use tdectl_model::{forward_kinematics, frame_placement, robots, Data, FrameId, Model, Payload};
use tdectl_sim::{
    ClosedLoop, Differentiation, Disturbance, DisturbanceKind, Disturbances, Fault, FaultKind, Friction,
    LoopSettings, LoopStatus, MeasuredField, PayloadAction, PayloadEvent, Plant, PlantSettings, SafeAction,
    SensorSettings, Sensors, StepRecord, Watchdog,
};

/// Where and what to write.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory: created, or replaced when the run completes if it is a previous run's
    /// output (anything else there is refused before the run starts).
    pub out_dir: PathBuf,
    /// Render PNG plots.
    pub plots: bool,
    /// Write the QPs the controller solved (JSON lines) for replay elsewhere.
    pub dump_qp: Option<QpDump>,
}

impl RunOptions {
    /// Output directory and plots, no QP dump.
    pub fn new(out_dir: impl Into<PathBuf>, plots: bool) -> Self {
        Self { out_dir: out_dir.into(), plots, dump_qp: None }
    }
}

/// Violations per limit kind.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Violations {
    /// Joint position limits (true state).
    pub position: Violation,
    /// Joint velocity limits (true state).
    pub velocity: Violation,
    /// Torque limits (the controller's command).
    pub torque: Violation,
}

/// Average costs.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Costs {
    /// (3.63) for a joint-space reference.
    pub joint: Option<f64>,
    /// Its input term ‖Δτ‖²_R alone (the rest is the tracking term ‖E‖²_Q).
    pub joint_input: Option<f64>,
    /// (4.36) per task, in priority order, for a task-space reference.
    pub tasks: Vec<(String, f64)>,
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Robot name.
    pub robot: String,
    /// `ok`, `limits_violated` (an ok run whose true state left a position or velocity limit
    /// beyond the `[health]` tolerance), `diverged`, or `failed: <why>`.
    pub status: String,
    /// Why it diverged, which limit was violated, or when it failed.
    pub status_detail: Option<String>,
    /// Simulated time reached, s.
    pub simulated_time: f64,
    /// Sampling period, s.
    pub sample_time: f64,
    /// Tracked coordinates (joints `q0…`, or task coordinates `ee.x`…).
    pub coordinates: Vec<String>,
    /// Unit of each coordinate (`rad` or `m`).
    pub units: Vec<String>,
    /// RMS tracking error from the measurements (what the dissertation reports), per coordinate.
    pub rms: Vec<f64>,
    /// Max |error| from the measurements.
    pub max_abs: Vec<f64>,
    /// RMS tracking error of the true state.
    pub rms_true: Vec<f64>,
    /// Max |error| of the true state.
    pub max_abs_true: Vec<f64>,
    /// Average costs.
    pub cost: Costs,
    /// Constraint violations.
    pub violations: Violations,
    /// Smoothness of the command: RMS of τ(k) − τ(k−1) per joint, N·m.
    pub delta_tau_rms: Vec<f64>,
    /// Controller time per step, µs.
    pub step_time_us: StepTimes,
    /// For controllers that solve QPs (diagnostics `qp_mode`, `qp_iterations`): iterations,
    /// softened and fallback steps.
    pub qp: Option<QpStats>,
    /// The injected faults.
    pub faults: Vec<String>,
    /// What the watchdog did (when the scenario has one).
    pub watchdog: Option<WatchdogStats>,
    /// Largest |τ command| / limit over the run (≤ 1 for every controller).
    pub max_torque_ratio: f64,
    /// Every torque command was finite.
    pub torque_finite: bool,
    /// Wall time of the closed loop, s.
    pub wall_time_s: f64,
    /// What the health checks found below a change of status (docs/scenarios.md, `[health]`).
    pub warnings: Vec<Warning>,
}

impl Summary {
    /// The closed loop ran to the end (status `ok` or `limits_violated`), as opposed to having
    /// diverged or failed.
    pub fn ran_to_end(&self) -> bool {
        self.status == "ok" || self.status == "limits_violated"
    }

    /// It diverged or failed.
    pub fn stopped(&self) -> bool {
        !self.ran_to_end()
    }
}

/// The watchdog's periods.
#[derive(Clone, Debug, Default, Serialize)]
pub struct WatchdogStats {
    /// Periods in which the controller failed (error or non-finite torque) and the safe action
    /// was commanded.
    pub failed_periods: usize,
    /// Periods over the deadline.
    pub overrun_periods: usize,
    /// First such period, s.
    pub first_at: Option<f64>,
    /// The controller's first error.
    pub first_error: Option<String>,
    /// Periods in which an injected fault acted.
    pub fault_periods: usize,
}

/// Resolved task coordinate bookkeeping.
struct TaskInfo {
    frame: Option<FrameId>,
    kind: TaskKind,
    coords: Vec<String>,
    units: Vec<&'static str>,
}

fn joint_unit(model: &Model, j: usize) -> &'static str {
    if model.joints()[j].kind == tdectl_model::JointKind::Prismatic {
        "m"
    } else {
        "rad"
    }
}

fn task_infos(model: &Model, sample: &tdectl_control::ReferenceSample) -> ExperimentResult<Vec<TaskInfo>> {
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
                joints.iter().map(|&j| joint_unit(model, j)).collect(),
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
    sample: &tdectl_control::ReferenceSample,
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
                let w = rotation_log(&r);
                values.extend(w.iter());
                errors.extend(e.iter());
            }
            TaskKind::Joint { joints } => {
                for (c, j) in joints.iter().enumerate() {
                    values.push(q[*j]);
                    errors.push(t.x[c] - q[*j]);
                }
            }
        }
    }
    Ok(())
}

fn load_model(s: &Scenario, base: &Path) -> ExperimentResult<Model> {
    let mut model = if robots::urdf(&s.robot).is_some() {
        robots::load(&s.robot)?
    } else {
        let p = Path::new(&s.robot);
        let path = if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
        if !path.exists() {
            return Err(ExperimentError::Scenario {
                key: "robot".into(),
                value: s.robot.clone(),
                reason: format!(
                    "not a built-in robot ({}) and no file {}",
                    robots::BUILTIN.join(", "),
                    path.display()
                ),
            });
        }
        Model::from_urdf_file(&path)?
    };
    if let Some(g) = s.plant.gravity {
        model.set_gravity(Vec3::from(g))?;
    }
    Ok(model)
}

fn friction(s: &Scenario, model: &Model) -> ExperimentResult<Friction> {
    let n = model.nv();
    let urdf = Friction::from_model(model);
    Ok(match &s.plant.friction {
        FrictionSpec::Named(name) if name == "urdf" => urdf,
        FrictionSpec::Named(name) if name == "none" => Friction::none(n),
        FrictionSpec::Named(name) => {
            return Err(ExperimentError::Scenario {
                key: "plant.friction".into(),
                value: format!("\"{name}\""),
                reason: "expected \"urdf\", \"none\" or a table".into(),
            })
        }
        FrictionSpec::Table(t) => Friction {
            viscous: t.viscous.clone().unwrap_or(urdf.viscous),
            coulomb: t.coulomb.clone().unwrap_or(urdf.coulomb),
            coulomb_velocity: t.coulomb_velocity.unwrap_or(urdf.coulomb_velocity),
            stribeck: t.stribeck.clone().unwrap_or(urdf.stribeck),
            stribeck_velocity: t.stribeck_velocity.unwrap_or(urdf.stribeck_velocity),
        },
    })
}

fn sensors(s: &Scenario, n: usize) -> ExperimentResult<Sensors> {
    let differentiation = match s.sensors.differentiation.as_str() {
        "backward_difference" => Differentiation::BackwardDifference,
        "low_pass" => Differentiation::LowPass {
            cutoff_hz: s.sensors.cutoff_hz.ok_or_else(|| ExperimentError::Scenario {
                key: "sensors.cutoff_hz".into(),
                value: "(missing)".into(),
                reason: "required with differentiation = \"low_pass\"".into(),
            })?,
        },
        other => {
            return Err(ExperimentError::Scenario {
                key: "sensors.differentiation".into(),
                value: format!("\"{other}\""),
                reason: "expected \"backward_difference\" or \"low_pass\"".into(),
            })
        }
    };
    let settings = SensorSettings {
        quantization: s.sensors.quantization.expand("sensors.quantization", n)?,
        noise_std: s.sensors.noise_std.expand("sensors.noise_std", n)?,
        seed: s.seed,
        differentiation,
    };
    Ok(Sensors::new(settings, n)?)
}

fn disturbances(s: &Scenario, n: usize) -> ExperimentResult<Disturbances> {
    let list = s
        .plant
        .disturbance
        .iter()
        .enumerate()
        .map(|(i, d)| match *d {
            DisturbanceSpec::Step { joint, start, magnitude } => {
                Disturbance { joint, kind: DisturbanceKind::Step { start, magnitude } }
            }
            DisturbanceSpec::Impulse { joint, start, magnitude, width } => {
                Disturbance { joint, kind: DisturbanceKind::Impulse { start, magnitude, width } }
            }
            DisturbanceSpec::Sinusoid { joint, start, amplitude, frequency_hz, phase } => Disturbance {
                joint,
                kind: DisturbanceKind::Sinusoid { start, amplitude, frequency_hz, phase },
            },
            DisturbanceSpec::Noise { joint, start, std, bandwidth_hz } => Disturbance {
                joint,
                // Each noise source its own stream, all from the scenario seed.
                kind: DisturbanceKind::BandLimitedNoise {
                    start,
                    std,
                    bandwidth_hz,
                    seed: s.seed ^ (0x9e37 + i as u64),
                },
            },
        })
        .collect();
    Ok(Disturbances::new(list, n)?)
}

fn payload_events(s: &Scenario, model: &Model) -> ExperimentResult<Vec<PayloadEvent>> {
    let mut events = Vec::new();
    for (i, p) in s.plant.payload.iter().enumerate() {
        let frame = model.frame_id(&p.frame).map_err(|e| ExperimentError::Scenario {
            key: format!("plant.payload[{i}].frame"),
            value: format!("\"{}\"", p.frame),
            reason: e.to_string(),
        })?;
        let com = Vec3::from(p.com.unwrap_or([0.0; 3]));
        let inertia = p.inertia.map_or_else(nalgebra::Matrix3::zeros, |r| {
            nalgebra::Matrix3::new(
                r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
            )
        });
        let payload = Payload::new(p.mass, com, inertia).map_err(|e| ExperimentError::Scenario {
            key: format!("plant.payload[{i}]"),
            value: format!("mass {}", p.mass),
            reason: e.to_string(),
        })?;
        let attach = events.len();
        events.push(PayloadEvent { time: p.time, action: PayloadAction::Attach { frame, payload } });
        if let Some(t) = p.drop_at {
            if t.is_nan() || t < p.time {
                return Err(ExperimentError::Scenario {
                    key: format!("plant.payload[{i}].drop_at"),
                    value: format!("{t}"),
                    reason: format!("before the attach time {}", p.time),
                });
            }
            events.push(PayloadEvent { time: t, action: PayloadAction::Drop { event: attach } });
        }
    }
    Ok(events)
}

/// The scenario's faults for the closed loop.
fn faults(s: &Scenario) -> ExperimentResult<Vec<Fault>> {
    let one = s.sample_time;
    let field = |f: &str, i: usize| match f {
        "q" => Ok(MeasuredField::Q),
        "v" => Ok(MeasuredField::V),
        "a" => Ok(MeasuredField::A),
        "tau_prev" => Ok(MeasuredField::TauPrev),
        other => Err(ExperimentError::Scenario {
            key: format!("faults[{i}].field"),
            value: format!("\"{other}\""),
            reason: "expected \"q\", \"v\", \"a\" or \"tau_prev\"".into(),
        }),
    };
    s.faults
        .iter()
        .enumerate()
        .map(|(i, f)| {
            Ok(match f {
                FaultSpec::Nan { field: fl, joint, start, duration }
                | FaultSpec::Inf { field: fl, joint, start, duration } => Fault {
                    kind: FaultKind::NonFinite {
                        field: field(fl, i)?,
                        value: if matches!(f, FaultSpec::Nan { .. }) { f64::NAN } else { f64::INFINITY },
                    },
                    joint: *joint,
                    start: *start,
                    duration: duration.unwrap_or(one),
                },
                FaultSpec::Spike { joint, start, magnitude, duration } => Fault {
                    kind: FaultKind::EncoderBias { magnitude: *magnitude },
                    joint: *joint,
                    start: *start,
                    duration: duration.unwrap_or(one),
                },
                FaultSpec::Offset { joint, start, magnitude } => Fault {
                    kind: FaultKind::EncoderBias { magnitude: *magnitude },
                    joint: *joint,
                    start: *start,
                    duration: f64::INFINITY,
                },
                FaultSpec::Drop { start, duration } => Fault {
                    kind: FaultKind::Stale,
                    joint: 0,
                    start: *start,
                    duration: duration.unwrap_or(one),
                },
                FaultSpec::Jitter { fraction, start, duration } => Fault {
                    kind: FaultKind::Jitter { fraction: *fraction },
                    joint: 0,
                    start: *start,
                    duration: duration.unwrap_or(f64::INFINITY),
                },
            })
        })
        .collect()
}

/// The scenario's watchdog, clamping to the controller's torque limits.
fn watchdog(s: &Scenario, torque_limit: &[f64]) -> ExperimentResult<Option<Watchdog>> {
    let Some(w) = &s.watchdog else { return Ok(None) };
    let n = torque_limit.len();
    let action = match w.action.as_str() {
        "hold" => SafeAction::Hold,
        "ramp_to_zero" => SafeAction::RampToZero { time: w.ramp_time.unwrap_or(0.5) },
        "damped_stop" => SafeAction::DampedStop {
            damping: match &w.damping {
                Some(d) => d.expand("watchdog.damping", n)?,
                None => vec![1.0; n],
            },
        },
        other => {
            return Err(ExperimentError::Scenario {
                key: "watchdog.action".into(),
                value: format!("\"{other}\""),
                reason: "expected \"hold\", \"ramp_to_zero\" or \"damped_stop\"".into(),
            })
        }
    };
    Ok(Some(Watchdog { action, deadline_us: w.deadline_us, torque_limit: torque_limit.to_vec() }))
}

/// Position (lower, upper), velocity and torque limits.
type Limits = (Vec<(f64, f64)>, Vec<f64>, Vec<f64>);

fn limits(s: &Scenario, model: &Model) -> ExperimentResult<Limits> {
    let n = model.nv();
    for (key, spec) in [
        ("limits.position", &s.limits.position),
        ("limits.velocity", &s.limits.velocity),
        ("limits.torque", &s.limits.torque),
    ] {
        if let Some(v) = spec {
            if let Some(x) = v.expand(key, n)?.into_iter().find(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(ExperimentError::Scenario {
                    key: key.into(),
                    value: format!("{x}"),
                    reason: "every limit must be positive and finite".into(),
                });
            }
        }
    }
    let position = match &s.limits.position {
        Some(v) => v.expand("limits.position", n)?.into_iter().map(|p| (-p, p)).collect(),
        None => model.position_limits().collect(),
    };
    let velocity = match &s.limits.velocity {
        Some(v) => v.expand("limits.velocity", n)?,
        None => model.velocity_limits().collect(),
    };
    let torque = match &s.limits.torque {
        Some(v) => v.expand("limits.torque", n)?,
        None => model.effort_limits().collect(),
    };
    Ok((position, velocity, torque))
}

/// `g_bar` from the scenario, or the dissertation's for its robots.
fn g_bar(spec: &Option<ScalarOrVec>, s: &Scenario, n: usize) -> ExperimentResult<Vec<f64>> {
    if let Some(g) = spec {
        return g.expand("controller.g_bar", n);
    }
    match (s.robot.as_str(), n) {
        ("planar3" | "planar3_vertical", 3) => Ok(vec![14.0, 32.0, 80.0]),
        ("iiwa14", 7) => {
            Ok([0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003].iter().map(|m| 1.0 / m).collect())
        }
        _ => Err(ExperimentError::Scenario {
            key: "controller.g_bar".into(),
            value: "(missing)".into(),
            reason: format!("no dissertation default for robot '{}': give ḡ = M̄⁻¹ per joint", s.robot),
        }),
    }
}

/// The scenario's value, or `default` (one per joint, or one value for all joints).
fn or_default(
    spec: &Option<ScalarOrVec>,
    key: &str,
    n: usize,
    default: &[f64],
) -> ExperimentResult<Vec<f64>> {
    match spec {
        Some(v) => v.expand(key, n),
        None if default.len() == n => Ok(default.to_vec()),
        None => Ok(vec![default[0]; n]),
    }
}

fn asmc(spec: &AsmcSpec, d: AsmcConfig, s: &Scenario, n: usize) -> ExperimentResult<Box<dyn Controller>> {
    Ok(Box::new(Asmc::new(AsmcConfig {
        g_bar: g_bar(&spec.g_bar, s, n)?,
        kp: or_default(&spec.kp, "controller.kp", n, &d.kp)?,
        kd: or_default(&spec.kd, "controller.kd", n, &d.kd)?,
        alpha: or_default(&spec.alpha, "controller.alpha", n, &d.alpha)?,
        phi: or_default(&spec.phi, "controller.phi", n, &d.phi)?,
        setting_bound: or_default(&spec.setting_bound, "controller.setting_bound", n, &d.setting_bound)?,
        k0: vec![d.k_min; n],
        sample_time: s.sample_time,
        ..d
    })?))
}

/// M̄ of Chapter 4: the scenario's, or the dissertation's for its robots (planar3: 0.033 per
/// joint, Sec. 4.5.1 — not the ḡ of Chapters 2–3; iiwa14: Sec. 4.6.1).
fn m_bar_ch4(spec: &Option<ScalarOrVec>, s: &Scenario, n: usize) -> ExperimentResult<Vec<f64>> {
    if let Some(m) = spec {
        return m.expand("controller.m_bar", n);
    }
    match (s.robot.as_str(), n) {
        ("planar3" | "planar3_vertical", 3) => Ok(vec![0.033; 3]),
        ("iiwa14", 7) => Ok(vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003]),
        _ => Err(ExperimentError::Scenario {
            key: "controller.m_bar".into(),
            value: "(missing)".into(),
            reason: format!("no dissertation default for robot '{}': give M̄ per joint", s.robot),
        }),
    }
}

/// M̄ = ḡ⁻¹ of a controller that uses time-delay estimation (for the TDE stability check), or
/// `None` for the model-based and PD controllers.
fn tde_m_bar(s: &Scenario, n: usize) -> ExperimentResult<Option<Vec<f64>>> {
    let inverse = |g: Vec<f64>| Some(g.iter().map(|g| 1.0 / g).collect());
    Ok(match &s.controller {
        ControllerSpec::Ibs { g_bar: g, .. }
        | ControllerSpec::Tdc { g_bar: g, .. }
        | ControllerSpec::Aismc { g_bar: g, .. }
        | ControllerSpec::Impc { g_bar: g, .. }
        | ControllerSpec::Asmc(AsmcSpec { g_bar: g, .. })
        | ControllerSpec::Tsmc(AsmcSpec { g_bar: g, .. }) => inverse(g_bar(g, s, n)?),
        ControllerSpec::Himpc(h) | ControllerSpec::Hiqp(h) => Some(m_bar_ch4(&h.m_bar, s, n)?),
        ControllerSpec::Tdeosf(b) => Some(m_bar_ch4(&b.m_bar, s, n)?),
        ControllerSpec::Pd { .. }
        | ControllerSpec::Abs { .. }
        | ControllerSpec::ComputedTorque { .. }
        | ControllerSpec::Osf(_)
        | ControllerSpec::Hqp(_) => None,
    })
}

/// The reference's tasks with K_P, K_V per task (Tables 4.1 / 4.5 by default: 200 / 10 for the
/// first task, 50 / 5 for the others).
pub(crate) fn task_hierarchy(
    model: &Model,
    template: &tdectl_control::ReferenceSample,
    stiffness: &Option<ScalarOrVec>,
    damping: &Option<ScalarOrVec>,
) -> ExperimentResult<Tasks> {
    let k = template.tasks.len();
    if k == 0 {
        return Err(ExperimentError::Scenario {
            key: "reference.kind".into(),
            value: "(joint reference)".into(),
            reason: "a task-space controller needs a task reference (rt1 … rt4, cartesian_waypoints)".into(),
        });
    }
    let default =
        |first: f64, rest: f64| (0..k).map(|i| if i == 0 { first } else { rest }).collect::<Vec<_>>();
    let kp = match stiffness {
        Some(v) => v.expand("controller.stiffness", k)?,
        None => default(200.0, 50.0),
    };
    let kd = match damping {
        Some(v) => v.expand("controller.damping", k)?,
        None => default(10.0, 5.0),
    };
    Ok(Tasks::from_reference(model, template, &kp, &kd)?)
}

fn himpc(
    spec: &HimpcSpec,
    s: &Scenario,
    model: &Model,
    limits: &Limits,
    template: &tdectl_control::ReferenceSample,
    hiqp: bool,
) -> ExperimentResult<Box<dyn Controller>> {
    let n = model.nv();
    let tasks = task_hierarchy(model, template, &spec.stiffness, &spec.damping)?;
    let r = tasks.levels();
    let mut d = HimpcConfig::dissertation(
        tasks,
        m_bar_ch4(&spec.m_bar, s, n)?,
        s.sample_time,
        limits.2.clone(),
        limits.0.clone(),
        limits.1.clone(),
    );
    if hiqp {
        d = d.hiqp();
    }
    let per_level = |v: &Option<ScalarOrVec>, key: &str, default: f64| match v {
        Some(v) => v.expand(key, r),
        None => Ok(vec![default; r]),
    };
    let cfg = HimpcConfig {
        horizon: spec.horizon.unwrap_or(d.horizon),
        task_weight: per_level(&spec.task_weight, "controller.task_weight", 200.0)?,
        input_weight: per_level(&spec.input_weight, "controller.input_weight", 10.0)?,
        soft: SoftConstraints {
            penalty: spec.soft_penalty.unwrap_or(d.soft.penalty),
            weight: spec.soft_weight.unwrap_or(d.soft.weight),
        },
        qp: tdectl_qp::Settings { max_iterations: spec.max_iterations.unwrap_or(500), ..d.qp },
        null_damping: spec.null_damping,
        ..d
    };
    Ok(Box::new(Himpc::new(cfg)?))
}

/// The model a model-based baseline is given: the nominal one (default) or the plant's.
fn baseline_model(which: &Option<String>, model: &Model) -> ExperimentResult<Model> {
    match which.as_deref() {
        None | Some("nominal") => Ok(nominal_model(model)?),
        Some("exact") => Ok(model.clone()),
        Some(other) => Err(ExperimentError::Scenario {
            key: "controller.model".into(),
            value: format!("\"{other}\""),
            reason: "expected \"nominal\" or \"exact\"".into(),
        }),
    }
}

fn task_baseline(
    kind: &str,
    spec: &TaskBaselineSpec,
    s: &Scenario,
    model: &Model,
    limits: &Limits,
    template: &tdectl_control::ReferenceSample,
) -> ExperimentResult<Box<dyn Controller>> {
    let n = model.nv();
    let tasks = task_hierarchy(model, template, &spec.stiffness, &spec.damping)?;
    let torque = limits.2.clone();
    Ok(match kind {
        "osf" => {
            let d = OsfConfig::new(tasks, torque);
            let cfg = OsfConfig {
                singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
                null_damping: spec.null_damping.unwrap_or(d.null_damping),
                ..d
            };
            Box::new(Osf::new(baseline_model(&spec.model, model)?, cfg)?)
        }
        "tdeosf" => {
            let d = TdeosfConfig::new(tasks, m_bar_ch4(&spec.m_bar, s, n)?, torque);
            let cfg = TdeosfConfig {
                singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
                null_damping: spec.null_damping.unwrap_or(d.null_damping),
                ..d
            };
            Box::new(Tdeosf::new(cfg)?)
        }
        _ => {
            let d = HqpConfig::new(tasks, torque);
            let cfg = HqpConfig {
                singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
                regularization: spec.regularization.unwrap_or(d.regularization),
                ..d
            };
            Box::new(Hqp::new(baseline_model(&spec.model, model)?, cfg)?)
        }
    })
}

fn controller(
    s: &Scenario,
    model: &Model,
    limits: &Limits,
    template: &tdectl_control::ReferenceSample,
) -> ExperimentResult<Box<dyn Controller>> {
    let n = model.nv();
    let torque_limit = &limits.2;
    Ok(match &s.controller {
        ControllerSpec::Himpc(spec) => himpc(spec, s, model, limits, template, false)?,
        ControllerSpec::Hiqp(spec) => himpc(spec, s, model, limits, template, true)?,
        ControllerSpec::Osf(spec) => task_baseline("osf", spec, s, model, limits, template)?,
        ControllerSpec::Tdeosf(spec) => task_baseline("tdeosf", spec, s, model, limits, template)?,
        ControllerSpec::Hqp(spec) => task_baseline("hqp", spec, s, model, limits, template)?,
        ControllerSpec::Asmc(spec) => asmc(spec, AsmcConfig::chapter2(torque_limit.to_vec()), s, n)?,
        ControllerSpec::Tsmc(spec) => asmc(spec, AsmcConfig::chapter3(torque_limit.to_vec()), s, n)?,
        ControllerSpec::Abs { k1, k2, gamma } => {
            let d = AbsConfig::dissertation(torque_limit.to_vec());
            let gamma = match gamma {
                Some(ScalarOrVec::Scalar(g)) => vec![*g; 3 * n],
                Some(ScalarOrVec::Vec(v)) if v.len() == 3 * n => v.clone(),
                Some(ScalarOrVec::Vec(v)) => {
                    return Err(ExperimentError::Scenario {
                        key: "controller.gamma".into(),
                        value: format!("{v:?}"),
                        reason: format!("needs {} entries (3 per joint) or a single number", 3 * n),
                    })
                }
                None => d.gamma.clone(),
            };
            let cfg = AbsConfig {
                k1: or_default(k1, "controller.k1", n, &[8.0])?,
                k2: or_default(k2, "controller.k2", n, &[8.0])?,
                gamma,
                sample_time: s.sample_time,
                ..d
            };
            Box::new(Abs::new(nominal_model(model)?, cfg)?)
        }
        ControllerSpec::ComputedTorque { kp, kd, model: which } => {
            let m = match which.as_deref() {
                None | Some("nominal") => nominal_model(model)?,
                Some("exact") => model.clone(),
                Some(other) => {
                    return Err(ExperimentError::Scenario {
                        key: "controller.model".into(),
                        value: format!("\"{other}\""),
                        reason: "expected \"nominal\" or \"exact\"".into(),
                    })
                }
            };
            Box::new(ComputedTorque::new(
                m,
                ComputedTorqueConfig {
                    kp: or_default(kp, "controller.kp", n, &[64.0])?,
                    kd: or_default(kd, "controller.kd", n, &[16.0])?,
                    torque_limit: torque_limit.to_vec(),
                },
            )?)
        }
        ControllerSpec::Ibs { g_bar: g, k1, k2 } => Box::new(Ibs::new(IbsConfig {
            g_bar: g_bar(g, s, n)?,
            k1: or_default(k1, "controller.k1", n, &[8.0])?,
            k2: or_default(k2, "controller.k2", n, &[8.0])?,
            torque_limit: torque_limit.to_vec(),
        })?),
        ControllerSpec::Tdc { g_bar: g, kp, kd } => Box::new(Ibs::tdc(TdcConfig {
            g_bar: g_bar(g, s, n)?,
            kp: or_default(kp, "controller.kp", n, &[64.0])?,
            kd: or_default(kd, "controller.kd", n, &[16.0])?,
            torque_limit: torque_limit.to_vec(),
        })?),
        ControllerSpec::Aismc {
            g_bar: g,
            k1,
            k2,
            q_weight,
            r_weight,
            lqr,
            b,
            setting_bound,
            phi,
            varsigma,
            iota,
            r0,
            barrier,
        } => {
            let d = AismcConfig::dissertation(s.sample_time, torque_limit.to_vec());
            let barrier = match barrier.as_deref() {
                None | Some("proposed") => Barrier::Proposed,
                Some("psdbf88") => Barrier::Obeng,
                Some(other) => {
                    return Err(ExperimentError::Scenario {
                        key: "controller.barrier".into(),
                        value: format!("\"{other}\""),
                        reason: "expected \"proposed\" or \"psdbf88\"".into(),
                    })
                }
            };
            let setting_bound = match setting_bound {
                Some(v) => v.expand("controller.setting_bound", n)?,
                None if n == 3 => d.setting_bound.clone(),
                None => vec![0.001; n],
            };
            Box::new(Aismc::new(AismcConfig {
                g_bar: g_bar(g, s, n)?,
                k1: or_default(k1, "controller.k1", n, &[8.0])?,
                k2: or_default(k2, "controller.k2", n, &[8.0])?,
                q_weight: q_weight.unwrap_or(d.q_weight),
                r_weight: r_weight.unwrap_or(d.r_weight),
                lqr: lqr.unwrap_or(true),
                b: b.unwrap_or(d.b),
                setting_bound,
                phi: phi.unwrap_or(d.phi),
                varsigma: varsigma.unwrap_or(d.varsigma),
                iota: iota.unwrap_or(d.iota),
                r0: r0.unwrap_or(d.r0),
                barrier,
                sample_time: s.sample_time,
                torque_limit: torque_limit.to_vec(),
            })?)
        }
        ControllerSpec::Impc {
            g_bar: g,
            horizon,
            state_weight,
            input_weight,
            soft_penalty,
            soft_weight,
            max_iterations,
            split_joints,
        } => {
            let d = ImpcConfig::dissertation(
                s.sample_time,
                torque_limit.to_vec(),
                limits.0.clone(),
                limits.1.clone(),
            );
            let state_weight = match state_weight {
                None => ImpcConfig::block_weights(&[500.0, 10.0, 50.0, 1.0], n),
                Some(w) if w.len() == 4 => ImpcConfig::block_weights(&[w[0], w[1], w[2], w[3]], n),
                Some(w) if w.len() == 4 * n => w.clone(),
                Some(w) => {
                    return Err(ExperimentError::Scenario {
                        key: "controller.state_weight".into(),
                        value: format!("{w:?}"),
                        reason: format!("needs 4 block weights or {} entries (4 per joint)", 4 * n),
                    })
                }
            };
            let qp = tdectl_qp::Settings { max_iterations: max_iterations.unwrap_or(500), ..d.qp };
            Box::new(Impc::new(ImpcConfig {
                g_bar: g_bar(g, s, n)?,
                horizon: horizon.unwrap_or(d.horizon),
                state_weight,
                input_weight: or_default(input_weight, "controller.input_weight", n, &[5.0])?,
                soft: SoftConstraints {
                    penalty: soft_penalty.unwrap_or(d.soft.penalty),
                    weight: soft_weight.unwrap_or(d.soft.weight),
                },
                qp,
                split_joints: split_joints.unwrap_or(d.split_joints),
                ..d
            })?)
        }
        ControllerSpec::Pd { kp, kd } => Box::new(Pd::new(
            PdConfig {
                kp: kp.expand("controller.kp", n)?,
                kd: kd.expand("controller.kd", n)?,
                torque_limit: torque_limit.to_vec(),
            },
            n,
        )?),
    })
}

/// Everything a run needs, built and checked.
pub(crate) struct Prepared {
    pub(crate) model: Model,
    pub(crate) cl: ClosedLoop<'static>,
    pub(crate) controller_name: String,
    pub(crate) diag_names: Vec<String>,
    template: tdectl_control::ReferenceSample,
    infos: Vec<TaskInfo>,
    limits: Limits,
    /// For task references: the tasks with the gains of (4.3) that the cost (4.36) uses.
    cost_tasks: Option<Tasks>,
}

pub(crate) fn prepare(loaded: &LoadedScenario) -> ExperimentResult<Prepared> {
    let s = &loaded.scenario;
    let model = load_model(s, &loaded.base_dir)?;
    let n = model.nv();
    let reference = build_reference(&s.reference, &model, &loaded.base_dir, s.duration)?;
    let q0 = initial_configuration(s, &model, reference.as_ref())?;
    let plant_settings = PlantSettings {
        substeps: s.plant.substeps,
        friction: friction(s, &model)?,
        saturate: s.plant.saturate,
    };
    let mut plant = Plant::new(model.clone(), plant_settings, &q0)?;
    match s.plant.initial_torque.as_deref() {
        None | Some("zero") => {}
        Some("gravity") => {
            let mut data = Data::new(&model);
            let g = tdectl_model::gravity_torque(&model, &mut data, &q0)?.clone_owned();
            plant.set_initial_torque(g.as_slice())?;
        }
        Some(other) => {
            return Err(ExperimentError::Scenario {
                key: "plant.initial_torque".into(),
                value: format!("\"{other}\""),
                reason: "expected \"zero\" or \"gravity\"".into(),
            })
        }
    }
    let limits = limits(s, &model)?;
    let template = reference.template();
    let ctrl = controller(s, &model, &limits, &template)?;
    let controller_name = ctrl.name().to_string();
    let diag_names = ctrl.diagnostic_names();
    let infos = task_infos(&model, &template)?;
    let cl = ClosedLoop {
        plant,
        sensors: sensors(s, n)?,
        controller: ctrl,
        reference,
        disturbances: disturbances(s, n)?,
        payload_events: payload_events(s, &model)?,
        settings: LoopSettings {
            dt: s.sample_time,
            duration: s.duration,
            position_margin: s.divergence.position_margin,
            velocity_factor: s.divergence.velocity_factor,
            faults: faults(s)?,
            watchdog: watchdog(s, &limits.2)?,
            seed: s.seed,
        },
    };
    cl.check()?;
    let cost_tasks = if template.tasks.is_empty() {
        None
    } else {
        // The controller's gains if it tracks the tasks through (4.3), else Tables 4.1 / 4.5.
        let (kp, kd) = match &s.controller {
            ControllerSpec::Himpc(h) | ControllerSpec::Hiqp(h) => (h.stiffness.clone(), h.damping.clone()),
            ControllerSpec::Osf(b) | ControllerSpec::Tdeosf(b) | ControllerSpec::Hqp(b) => {
                (b.stiffness.clone(), b.damping.clone())
            }
            _ => (None, None),
        };
        Some(task_hierarchy(&model, &template, &kp, &kd)?)
    };
    Ok(Prepared { model, cl, controller_name, diag_names, template, infos, limits, cost_tasks })
}

/// Build and check everything a scenario names without running it: the errors `run_scenario`
/// would give before its first step.
pub fn check_scenario(loaded: &LoadedScenario) -> ExperimentResult<()> {
    prepare(loaded).map(|_| ())
}

/// Build, run, and write one scenario.
pub fn run_scenario(loaded: &LoadedScenario, opts: &RunOptions) -> ExperimentResult<Summary> {
    let s = &loaded.scenario;
    let Prepared { model, mut cl, controller_name, diag_names, template, infos, limits, cost_tasks } =
        prepare(loaded)?;
    let mut cost_state = cost_tasks.as_ref().map(Tasks::state);
    let mut motion_error: Vec<f64> = vec![0.0; cost_tasks.as_ref().map_or(0, Tasks::rows)];
    let mut dtau_sq_sum = vec![0.0; model.nv()];
    let (pos_lim, vel_lim, tau_lim) = limits;
    let n = model.nv();

    // Columns and accumulators.
    let joint_ref = template.joint.is_some();
    let coords: Vec<String> = if joint_ref {
        (0..n).map(|i| format!("q{i}")).collect()
    } else {
        infos.iter().flat_map(|t| t.coords.clone()).collect()
    };
    let units: Vec<String> = if joint_ref {
        (0..n).map(|i| joint_unit(&model, i).to_string()).collect()
    } else {
        infos.iter().flat_map(|t| t.units.iter().map(|u| u.to_string())).collect()
    };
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
        for c in &coords {
            columns.extend([c.clone(), format!("{c}_ref"), format!("{c}_err")]);
        }
    }
    for i in 0..n {
        columns.extend([format!("tau{i}_cmd"), format!("tau{i}"), format!("tau{i}_ext")]);
    }
    columns.push("step_time_us".into());
    columns.extend(["fault_active".to_string(), "watchdog".to_string()]);
    columns.extend(diag_names.iter().cloned());
    let steps = (s.duration / s.sample_time).round() as usize;
    let mut log = RunLog::new(columns.clone(), steps);
    let mut row = Vec::with_capacity(columns.len());
    let mut stats = ErrorStats::new(coords.clone());
    let mut stats_true = ErrorStats::new(coords.clone());
    let mut joint_cost = JointCost::new(s.metrics.cost_q, s.metrics.cost_r, n);
    let mut task_costs: Vec<TaskCost> =
        infos.iter().map(|_| TaskCost::new(s.metrics.task_q, s.metrics.task_r)).collect();
    let mut violations = Violations::default();
    let mut times: Vec<u64> = Vec::with_capacity(steps);
    let mut kin = Data::new(&model);
    let (mut values, mut errors, mut values_true, mut errors_true) = (
        Vec::with_capacity(coords.len()),
        Vec::with_capacity(coords.len()),
        Vec::new(),
        Vec::with_capacity(coords.len()),
    );
    let (mut e, mut de, mut e_true, mut prev_tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut failure: Option<ExperimentError> = None;
    let mut last_time = 0.0;
    let mut wd = WatchdogStats::default();
    let (mut torque_finite, mut max_torque_ratio) = (true, 0.0f64);

    // Refuse an output that would replace what tdectl did not write before anything runs.
    let inputs = input_files(loaded);
    let out = OutputDir::create(&opts.out_dir, "run", &inputs)?;
    let mut dump = match &opts.dump_qp {
        Some(d) => {
            check_output_file(&d.path, QpWriter::is_dump, &inputs)?;
            if tdectl_files::output::absolute(&d.path).is_ok_and(|p| p.starts_with(out.target_absolute())) {
                return Err(ExperimentError::Scenario {
                    key: "--dump-qp".into(),
                    value: d.path.display().to_string(),
                    reason: "inside the run's output directory, which the run replaces; put it beside".into(),
                });
            }
            if let Some(dir) = d.path.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|e| ExperimentError::Io { path: dir.to_path_buf(), message: e.to_string() })?;
            }
            Some(QpWriter::create(d)?)
        }
        None => None,
    };

    let wall = Instant::now();
    let status = cl.run(|r: &StepRecord| {
        if failure.is_some() {
            return;
        }
        if let Some(w) = dump.as_mut().filter(|w| w.wants(r.k)) {
            r.controller.visit_qps(&mut |qp| {
                if failure.is_none() {
                    failure = w.write(r.k, r.time, qp).err();
                }
            });
        }
        last_time = r.time + s.sample_time;
        let m = r.measurement;
        row.clear();
        row.push(r.time);
        for i in 0..n {
            row.extend([r.q_true[i], r.v_true[i], m.q[i], m.v[i], m.a[i]]);
        }
        if let Some(j) = &r.reference.joint {
            for i in 0..n {
                e[i] = j.q[i] - m.q[i];
                de[i] = j.v[i] - m.v[i];
                e_true[i] = j.q[i] - r.q_true[i];
                row.extend([j.q[i], j.v[i], e[i]]);
            }
            // A corrupted measurement (an injected NaN) is not an error sample; the true state is.
            if e.iter().chain(&de).all(|x| x.is_finite()) {
                stats.add(&e);
                joint_cost.add(&e, &de, r.tau_command);
            }
            stats_true.add(&e_true);
        } else {
            // A corrupted measurement (an injected fault) has no task coordinates: NaN in the log,
            // left out of the statistics; the true state is always evaluated.
            let measured_ok = m.q.iter().chain(m.v.iter()).chain(m.a.iter()).all(|x| x.is_finite());
            let res = if measured_ok {
                task_values(&model, &mut kin, m.q.as_slice(), &infos, r.reference, &mut values, &mut errors)
            } else {
                values.clear();
                errors.clear();
                values.resize(coords.len(), f64::NAN);
                errors.resize(coords.len(), f64::NAN);
                Ok(())
            };
            let res = res.and_then(|()| {
                task_values(
                    &model,
                    &mut kin,
                    r.q_true,
                    &infos,
                    r.reference,
                    &mut values_true,
                    &mut errors_true,
                )
            });
            if let Err(err) = res {
                failure = Some(err);
                return;
            }
            let mut c = 0;
            for t in r.reference.tasks.iter() {
                for k in 0..t.x.len() {
                    row.extend([values[c], t.x[k], errors[c]]);
                    c += 1;
                }
            }
            if errors.iter().all(|x| x.is_finite()) {
                stats.add(&errors);
            }
            stats_true.add(&errors_true);
            let dtau_sq: f64 = if r.k == 0 {
                0.0
            } else {
                r.tau_command.iter().zip(&prev_tau).map(|(a, b)| (a - b) * (a - b)).sum()
            };
            // (4.36) weighs the motion-dynamics error (4.28) e = ẍ̃ + K_V ẋ̃ + K_P x̃ from the
            // measurements (ẍ = J q̈ + J̇q̇ with the measured q̈).
            if let (Some(tasks), Some(st), true) = (&cost_tasks, cost_state.as_mut(), measured_ok) {
                if let Err(err) = tasks.evaluate(m.q.as_slice(), m.v.as_slice(), r.reference, st) {
                    failure = Some(err.into());
                    return;
                }
                let (kp, kv) = (tasks.stiffness(), tasks.damping());
                for (row, e) in motion_error.iter_mut().enumerate() {
                    let acc: f64 =
                        st.jacobian.row(row).iter().zip(m.a.iter()).map(|(j, a)| j * a).sum::<f64>()
                            + st.jdot_qdot[row];
                    *e = acc - st.target_acceleration[row]
                        + kv[row] * st.error_rate(row)
                        + kp[row] * st.error[row];
                }
            }
            let mut start = 0;
            for (cost, t) in task_costs.iter_mut().zip(&r.reference.tasks) {
                if measured_ok {
                    cost.add(&motion_error[start..start + t.x.len()], dtau_sq);
                }
                start += t.x.len();
            }
        }
        for i in 0..n {
            if r.k > 0 {
                dtau_sq_sum[i] += (r.tau_command[i] - prev_tau[i]).powi(2);
            }
            row.extend([r.tau_command[i], r.tau_applied[i], r.tau_external[i]]);
            violations.position.add(r.q_true[i], pos_lim[i].0, pos_lim[i].1, s.sample_time);
            violations.velocity.add(r.v_true[i], -vel_lim[i], vel_lim[i], s.sample_time);
            violations.torque.add(r.tau_command[i], -tau_lim[i], tau_lim[i], s.sample_time);
            prev_tau[i] = r.tau_command[i];
        }
        row.push(r.step_time_ns as f64 / 1000.0);
        row.extend([r.fault_active as u8 as f64, r.watchdog as f64]);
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
        for (c, lim) in r.tau_command.iter().zip(&tau_lim) {
            torque_finite &= c.is_finite();
            max_torque_ratio = max_torque_ratio.max(c.abs() / lim);
        }
        row.extend_from_slice(r.diagnostics);
        times.push(r.step_time_ns);
        if let Err(err) = log.push_row(&row) {
            failure = Some(ExperimentError::Output(err.to_string()));
        }
    });
    let wall_time_s = wall.elapsed().as_secs_f64();
    let status = match (status, failure) {
        (Ok(status), None) => status,
        (Err(e), _) => {
            if let Some(w) = dump {
                w.abandon();
            }
            return Err(e.into());
        }
        (_, Some(err)) => {
            if let Some(w) = dump {
                w.abandon();
            }
            return Err(err);
        }
    };
    if let Some(w) = dump.as_ref().filter(|w| w.lines() == 0) {
        let range = w.range();
        let name = controller_name.clone();
        if let Some(w) = dump {
            w.abandon();
        }
        return Err(ExperimentError::Scenario {
            key: "--dump-qp".into(),
            value: format!("steps {range}"),
            reason: format!(
                "controller {name} solved no QP in those steps (only QP-based controllers have QPs to dump)"
            ),
        });
    }
    let (status, status_detail) = match status {
        LoopStatus::Ok => ("ok".to_string(), None),
        LoopStatus::Diverged { time, reason } => {
            ("diverged".to_string(), Some(format!("t = {time:.3} s: {reason}")))
        }
        LoopStatus::Failed { time, reason } => {
            (format!("failed: {reason}"), Some(format!("t = {time:.3} s")))
        }
    };
    let mut summary = Summary {
        scenario: loaded.name.clone(),
        controller: controller_name,
        robot: s.robot.clone(),
        status,
        status_detail,
        simulated_time: last_time,
        sample_time: s.sample_time,
        coordinates: coords,
        units,
        rms: stats.rms(),
        max_abs: stats.max_abs().to_vec(),
        rms_true: stats_true.rms(),
        max_abs_true: stats_true.max_abs().to_vec(),
        cost: Costs {
            joint: joint_ref.then(|| joint_cost.value()),
            joint_input: joint_ref.then(|| joint_cost.input_part()),
            tasks: infos
                .iter()
                .zip(&template.tasks)
                .zip(&task_costs)
                .map(|((_, t), c)| (t.name.clone(), c.value()))
                .collect(),
        },
        violations,
        delta_tau_rms: dtau_sq_sum.iter().map(|s| (s / (times.len().max(2) - 1) as f64).sqrt()).collect(),
        step_time_us: StepTimes::from_ns(&mut times),
        qp: qp_stats(&log, &diag_names),
        faults: cl.settings.faults.iter().map(|f| f.describe()).collect(),
        watchdog: cl.settings.watchdog.is_some().then_some(wd),
        max_torque_ratio,
        torque_finite,
        wall_time_s,
        warnings: Vec::new(),
    };
    // Health, from the log and the summary: limits_violated ends an ok run; the rest warns.
    // (It cannot fail here: the controller was built from the same ḡ.)
    let m_bar = tde_m_bar(s, n).ok().flatten();
    let (violated, warnings) = crate::health::assess(
        &summary,
        &HealthInputs {
            model: &model,
            payload_events: &cl.payload_events,
            position_limits: &pos_lim,
            velocity_limits: &vel_lim,
            torque_limits: &tau_lim,
            m_bar: m_bar.as_deref(),
            template: &template,
            log: &log,
            spec: &s.health,
        },
    );
    if let Some(detail) = violated {
        summary.status = "limits_violated".into();
        summary.status_detail = Some(detail);
    }
    summary.warnings = warnings;
    match write_outputs(&summary, &log, &template, &diag_names, opts.plots, out) {
        Ok(()) => {}
        Err(e) => {
            if let Some(w) = dump {
                w.abandon();
            }
            return Err(e);
        }
    }
    if let Some(w) = dump {
        w.finish()?;
    }
    Ok(summary)
}

/// QP statistics from the `qp_iterations` and `qp_mode` diagnostics columns, if there are any.
fn qp_stats(log: &RunLog, names: &[String]) -> Option<QpStats> {
    let col = |name: &str| names.iter().any(|n| n == name).then(|| log.column(name)).flatten();
    let mut iterations = col("qp_iterations")?.to_vec();
    let t = log.column("t")?;
    let modes: Vec<(f64, f64)> =
        col("qp_mode").map(|m| t.iter().copied().zip(m.iter().copied()).collect()).unwrap_or_default();
    Some(QpStats::new(&mut iterations, &modes))
}

/// Write everything into the output's temporary directory, then swap it in (an error leaves the
/// previous output as it was).
fn write_outputs(
    summary: &Summary,
    log: &RunLog,
    template: &tdectl_control::ReferenceSample,
    diagnostics: &[String],
    plots: bool,
    out: OutputDir,
) -> ExperimentResult<()> {
    let dir = out.path();
    let json = serde_json::to_string_pretty(summary).map_err(|e| ExperimentError::Output(e.to_string()))?;
    write_atomically(&dir.join("summary.json"), json.as_bytes())
        .map_err(|e| ExperimentError::Output(e.to_string()))?;
    log.write_csv(&dir.join("log.csv")).map_err(|e| ExperimentError::Output(e.to_string()))?;
    if plots {
        write_plots(summary, log, template, dir)?;
        write_diagnostics_plot(summary, log, diagnostics, dir)?;
    }
    out.commit()?;
    Ok(())
}

/// The controller's diagnostics, one panel per name stem (`s0, s1, s2` → one panel `s`).
fn write_diagnostics_plot(
    summary: &Summary,
    log: &RunLog,
    names: &[String],
    dir: &Path,
) -> ExperimentResult<()> {
    if names.is_empty() {
        return Ok(());
    }
    let mut stems: Vec<&str> = Vec::new();
    for n in names {
        let stem = n.trim_end_matches(|c: char| c.is_ascii_digit());
        if !stems.contains(&stem) {
            stems.push(stem);
        }
    }
    let panels: Vec<Panel> = stems
        .iter()
        .map(|stem| Panel {
            y_label: stem,
            series: names
                .iter()
                .filter(|n| n.trim_end_matches(|c: char| c.is_ascii_digit()) == *stem)
                .filter_map(|n| log.column(n).map(|v| Series { name: n, values: v }))
                .collect(),
        })
        .collect();
    let t = log.column("t").unwrap_or(&[]);
    let title = format!("{} — {}: controller diagnostics", summary.scenario, summary.controller);
    plot_panels(&dir.join("diagnostics.png"), &title, t, &panels)
        .map_err(|e| ExperimentError::Output(e.to_string()))
}

fn write_plots(
    summary: &Summary,
    log: &RunLog,
    template: &tdectl_control::ReferenceSample,
    dir: &Path,
) -> ExperimentResult<()> {
    let out = |e: crate::plot::PlotError| ExperimentError::Output(e.to_string());
    let t = log.column("t").unwrap_or(&[]);
    let n = (0..).take_while(|i| log.column(&format!("tau{i}")).is_some()).count();
    let joint_ref = template.joint.is_some();
    // Tracking errors, one panel per coordinate.
    let err_cols: Vec<String> = if joint_ref {
        (0..n).map(|i| format!("e{i}")).collect()
    } else {
        summary.coordinates.iter().map(|c| format!("{c}_err")).collect()
    };
    let labels: Vec<String> =
        summary.coordinates.iter().zip(&summary.units).map(|(c, u)| format!("{c} error [{u}]")).collect();
    let panels: Vec<Panel> = err_cols
        .iter()
        .zip(&labels)
        .filter_map(|(c, l)| {
            log.column(c)
                .map(|v| Panel { y_label: l, series: vec![Series { name: "error (measured)", values: v }] })
        })
        .collect();
    let title = format!("{} — {}: tracking errors", summary.scenario, summary.controller);
    plot_panels(&dir.join("tracking_errors.png"), &title, t, &panels).map_err(out)?;
    // Torques.
    let names: Vec<(String, String, String)> =
        (0..n).map(|i| (format!("tau{i}_cmd"), format!("tau{i}"), format!("τ{i} [N·m]"))).collect();
    let panels: Vec<Panel> = names
        .iter()
        .filter_map(|(c, a, l)| {
            Some(Panel {
                y_label: l,
                series: vec![
                    Series { name: "command", values: log.column(c)? },
                    Series { name: "applied", values: log.column(a)? },
                ],
            })
        })
        .collect();
    let title = format!("{} — {}: torques", summary.scenario, summary.controller);
    plot_panels(&dir.join("torques.png"), &title, t, &panels).map_err(out)?;
    if !joint_ref {
        let refs: Vec<(String, String, String)> = summary
            .coordinates
            .iter()
            .zip(&summary.units)
            .map(|(c, u)| (c.clone(), format!("{c}_ref"), format!("{c} [{u}]")))
            .collect();
        let panels: Vec<Panel> = refs
            .iter()
            .filter_map(|(c, r, label)| {
                Some(Panel {
                    y_label: label,
                    series: vec![
                        Series { name: "measured", values: log.column(c)? },
                        Series { name: "reference", values: log.column(r)? },
                    ],
                })
            })
            .collect();
        let title = format!("{} — {}: task coordinates", summary.scenario, summary.controller);
        plot_panels(&dir.join("tasks.png"), &title, t, &panels).map_err(out)?;
        // The path of a planar position task.
        if let Some(task) = template
            .tasks
            .iter()
            .find(|t| matches!(&t.kind, TaskKind::Position { axes, .. } if axes.len() >= 2))
        {
            let (x, y) = (format!("{}.x", task.name), format!("{}.y", task.name));
            if let (Some(xm), Some(ym), Some(xr), Some(yr)) = (
                log.column(&x),
                log.column(&y),
                log.column(&format!("{x}_ref")),
                log.column(&format!("{y}_ref")),
            ) {
                let title = format!("{} — {}: {} path", summary.scenario, summary.controller, task.name);
                plot_xy(&dir.join("path.png"), &title, &[("measured", xm, ym), ("reference", xr, yr)])
                    .map_err(out)?;
            }
        }
    }
    Ok(())
}
