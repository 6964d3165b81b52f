//! From a scenario to its parts: the robot model, the plant, sensors, reference, limits,
//! faults, watchdog and controller (`controllers`), all checked before anything runs. The
//! runner only runs the loop and writes the outputs.

use crate::controllers::{task_hierarchy, tde_inertia_label, tde_inertia_model, BuildContext, Limits};
use crate::error::{ExperimentError, ExperimentResult};
use crate::record::{joint_units, task_infos, TaskInfo};
use crate::scenario::{
    DisturbanceSpec, FaultSpec, FrictionSpec, LoadedScenario, PositionLimitSpec, ReferenceSpec, ScalarOrVec,
    Scenario,
};
use crate::tde_tuning::{has_dissertation_m_bar, LazySuggestion, MBarSuggestion, TuningInputs};
use std::path::{Path, PathBuf};
use tdectl_control::task::Tasks;
use tdectl_control::tde::{InertiaPart, TdeModel};
use tdectl_control::ReferenceSample;
use tdectl_model::spatial::Vec3;
use tdectl_model::{robots, Data, Model, Payload};
use tdectl_sim::reference::{
    check_joint_limits, CartesianWaypoints, CsvTrajectory, JointSinusoid, JointWaypoints, PlanarCircleParams,
    Reference, Rt1, Rt2, Rt3, Rt4, Rt4Params, SetPoint, WaypointProfile,
};
use tdectl_sim::{
    ClosedLoop, Differentiation, Disturbance, DisturbanceKind, Disturbances, Fault, FaultKind, Friction,
    LoopSettings, MeasuredField, PayloadAction, PayloadEvent, Plant, PlantSettings, SafeAction,
    SensorSettings, Sensors, Watchdog,
};

mod hardware;
pub use hardware::hardware_effects;

fn robot_must_be(model: &Model, kind: &str, robot: &str, dof: usize) -> ExperimentResult<()> {
    if model.nv() != dof || model.frames().iter().all(|f| f.name != if dof == 3 { "ee" } else { "tcp" }) {
        return Err(ExperimentError::Scenario {
            key: "reference.kind".into(),
            value: format!("\"{kind}\""),
            reason: format!("defined for the built-in {robot} robot, not '{}'", model.name()),
        });
    }
    Ok(())
}

/// The reference a scenario names; joint references are checked against the joint limits.
pub fn build_reference(
    spec: &ReferenceSpec,
    model: &Model,
    base: &Path,
    duration: f64,
) -> ExperimentResult<Box<dyn Reference>> {
    let n = model.nv();
    let defaults = JointSinusoid::dissertation_default();
    let reference: Box<dyn Reference> = match spec {
        ReferenceSpec::JointSinusoid { center, amplitude, period, ramp } => {
            let center = center.clone().unwrap_or_else(|| defaults.center().to_vec());
            let amplitude = amplitude.clone().unwrap_or_else(|| defaults.amplitude().to_vec());
            for (key, v) in [("reference.center", &center), ("reference.amplitude", &amplitude)] {
                if v.len() != n {
                    return Err(ExperimentError::Scenario {
                        key: key.into(),
                        value: format!("{v:?}"),
                        reason: format!(
                            "needs {n} entries (the docs/ARCHITECTURE.md default is for planar3)"
                        ),
                    });
                }
            }
            Box::new(JointSinusoid::new(
                &center,
                &amplitude,
                period.unwrap_or(defaults.period()),
                ramp.unwrap_or(defaults.ramp()),
            )?)
        }
        ReferenceSpec::SetPoint { q } => {
            dim("reference.q", q, n)?;
            Box::new(SetPoint::new(q)?)
        }
        ReferenceSpec::JointWaypoints { times, positions, profile } => {
            for (i, p) in positions.iter().enumerate() {
                dim(&format!("reference.positions[{i}]"), p, n)?;
            }
            let profile: WaypointProfile = match profile {
                Some(p) => p.parse()?,
                None => WaypointProfile::MinimumJerk,
            };
            Box::new(JointWaypoints::new(times, positions, profile)?)
        }
        ReferenceSpec::CartesianWaypoints { frame, times, positions, axes } => {
            model.frame_id(frame)?;
            let axes = axes.clone().unwrap_or_else(|| vec![0, 1, 2]);
            let points: Vec<nalgebra::Vector3<f64>> =
                positions.iter().map(|p| nalgebra::Vector3::from(*p)).collect();
            Box::new(CartesianWaypoints::new(frame, times, &points, &axes)?)
        }
        ReferenceSpec::Csv { path } => {
            let p = if path.is_absolute() { path.clone() } else { base.join(path) };
            Box::new(CsvTrajectory::from_path(&p, n)?)
        }
        ReferenceSpec::Rt1 => {
            robot_must_be(model, "rt1", "planar3", 3)?;
            Box::new(Rt1::new()?)
        }
        ReferenceSpec::Rt2 => {
            robot_must_be(model, "rt2", "planar3", 3)?;
            Box::new(Rt2::new()?)
        }
        ReferenceSpec::Rt3 => {
            robot_must_be(model, "rt3", "planar3", 3)?;
            Box::new(Rt3::new()?)
        }
        ReferenceSpec::Tasks => {
            return Err(ExperimentError::Scenario {
                key: "reference.kind".into(),
                value: "\"tasks\"".into(),
                reason: "the reference of [[tasks]] starts from initial_q: build it with the scenario".into(),
            })
        }
        ReferenceSpec::Rt4 { levels } => {
            robot_must_be(model, "rt4", "iiwa14", 7)?;
            match levels {
                None => Box::new(Rt4::new()?),
                Some(l) => Box::new(tdectl_sim::reference::UpToLevel::new(Box::new(Rt4::new()?), *l)?),
            }
        }
    };
    if reference.template().joint.is_some() {
        check_joint_limits(reference.as_ref(), model, duration)?;
    }
    Ok(reference)
}

fn dim(key: &str, v: &[f64], n: usize) -> ExperimentResult<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(ExperimentError::Scenario {
            key: key.into(),
            value: format!("{v:?}"),
            reason: format!("needs {n} entries, one per joint"),
        })
    }
}

/// The scenario's reference and start configuration: for `[[tasks]]`, `initial_q` and the tasks'
/// reference from it; else the reference of `[reference]` and where it starts.
pub(crate) fn reference_and_start(
    s: &Scenario,
    model: &Model,
    base: &Path,
) -> ExperimentResult<(Box<dyn Reference>, Vec<f64>)> {
    match (&s.reference, s.tasks.is_empty()) {
        (ReferenceSpec::Tasks, true) => Err(ExperimentError::Scenario {
            key: "reference".into(),
            value: "(missing)".into(),
            reason: "a scenario needs a [reference] or a task hierarchy in [[tasks]]".into(),
        }),
        (ReferenceSpec::Tasks, false) => {
            let Some(q0) = &s.initial_q else {
                return Err(ExperimentError::Scenario {
                    key: "initial_q".into(),
                    value: "(missing)".into(),
                    reason: "required with [[tasks]] (the tasks' start values come from it)".into(),
                });
            };
            check_initial_q(model, q0)?;
            Ok((crate::tasks::task_reference(s, model, base, q0)?, q0.clone()))
        }
        (_, false) => Err(ExperimentError::Scenario {
            key: "reference.kind".into(),
            value: format!("{:?}", s.reference),
            reason: "give the reference either in [reference] or as [[tasks]], not both".into(),
        }),
        (spec, true) => {
            let reference = build_reference(spec, model, base, s.duration)?;
            let q0 = initial_configuration(s, model, reference.as_ref())?;
            Ok((reference, q0))
        }
    }
}

/// `initial_q`, or where the reference starts.
pub fn initial_configuration(
    s: &Scenario,
    model: &Model,
    reference: &dyn Reference,
) -> ExperimentResult<Vec<f64>> {
    let q0 = match (&s.initial_q, &s.reference) {
        (Some(q), _) => q.clone(),
        (None, ReferenceSpec::Rt1) => PlanarCircleParams::rt1().q0.to_vec(),
        (None, ReferenceSpec::Rt2) => PlanarCircleParams::rt2().q0.to_vec(),
        (None, ReferenceSpec::Rt3) => vec![0.0; 3],
        (None, ReferenceSpec::Rt4 { .. }) => Rt4Params::default().q0.to_vec(),
        (None, _) => {
            let mut sample = reference.template();
            reference.sample(0.0, &mut sample);
            match sample.joint {
                Some(j) => j.q.as_slice().to_vec(),
                None => {
                    return Err(ExperimentError::Scenario {
                        key: "initial_q".into(),
                        value: "(missing)".into(),
                        reason: "required with a task-space reference".into(),
                    })
                }
            }
        }
    };
    check_initial_q(model, &q0)?;
    Ok(q0)
}

/// `initial_q`: one finite value per joint, inside the joint's limits.
fn check_initial_q(model: &Model, q0: &[f64]) -> ExperimentResult<()> {
    dim("initial_q", q0, model.nv())?;
    for (i, (q, j)) in q0.iter().zip(model.joints()).enumerate() {
        if !(q.is_finite() && *q >= j.limits.lower && *q <= j.limits.upper) {
            return Err(ExperimentError::Scenario {
                key: format!("initial_q[{i}]"),
                value: format!("{q}"),
                reason: format!(
                    "outside joint '{}' limits [{}, {}] {}",
                    j.name,
                    j.limits.lower,
                    j.limits.upper,
                    joint_units(model, i).0
                ),
            });
        }
    }
    Ok(())
}

/// What a scenario makes its run read (the scenario file's folder, a URDF, a CSV reference): an
/// output directory must not hold any of them.
pub fn input_files(loaded: &LoadedScenario) -> Vec<PathBuf> {
    let s = &loaded.scenario;
    let base = &loaded.base_dir;
    let resolve = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
    // The scenario file is in `base_dir`: a target holds it exactly when it holds that folder.
    let mut files = vec![base.clone()];
    if tdectl_model::robots::urdf(&s.robot).is_none() {
        files.push(resolve(Path::new(&s.robot)));
    }
    if let ReferenceSpec::Csv { path } = &s.reference {
        files.push(resolve(path));
    }
    for task in &s.tasks {
        for seg in task.reference.iter().chain(&task.segments) {
            if let crate::tasks::SegmentEntry::Csv { path, .. } = seg {
                files.push(resolve(path));
            }
        }
    }
    files
}

pub(crate) fn load_model(s: &Scenario, base: &Path) -> ExperimentResult<Model> {
    let locks: Vec<(&str, f64)> = s.lock.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let mut model = if robots::urdf(&s.robot).is_some() {
        robots::load_robot_locked(&s.robot, &locks).map_err(|e| lock_error(e, "lock"))?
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
        Model::from_urdf_file_locked(&path, &locks).map_err(|e| lock_error(e, "lock"))?
    };
    if let Some(g) = s.plant.gravity {
        model.set_gravity(Vec3::from(g))?;
    }
    Ok(model)
}

/// A lock the model refused, as the scenario key `key.<joint>` with its value.
fn lock_error(e: tdectl_model::ModelError, key: &str) -> ExperimentError {
    match e {
        tdectl_model::ModelError::Lock { joint, value, reason } => {
            ExperimentError::Scenario { key: format!("{key}.{joint}"), value: value.to_string(), reason }
        }
        other => other.into(),
    }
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

/// The sensor settings of a scenario (checked when [`Sensors`] are built from them).
fn sensor_settings(s: &Scenario, n: usize, hw: &hardware::Resolved) -> ExperimentResult<SensorSettings> {
    let differentiation = match s.sensors.differentiation.as_str() {
        "backward_difference" => Differentiation::BackwardDifference,
        // A labelled diagnostic (simulation only, not the dissertation's method).
        "exact" => Differentiation::Exact,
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
                reason: "expected \"backward_difference\", \"low_pass\" or \"exact\"".into(),
            })
        }
    };
    let settings = SensorSettings {
        quantization: hw.quantization.clone(),
        noise_std: s.sensors.noise_std.expand("sensors.noise_std", n)?,
        seed: s.seed,
        differentiation,
        latency: hw.latency,
        torque: hw.torque,
    };
    Ok(settings)
}

fn sensors(s: &Scenario, n: usize, hw: &hardware::Resolved) -> ExperimentResult<Sensors> {
    Ok(Sensors::new(sensor_settings(s, n, hw)?, n)?)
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

/// `v` formatted as the scenario wrote it and with its unit.
fn with_unit(v: f64, unit: &str) -> String {
    format!("{v} {unit}")
}

/// The key of joint `i`'s entry: `key[i]` when the scenario gave one per joint, else `key`.
fn entry_key(key: &str, i: usize, per_joint: bool) -> String {
    if per_joint {
        format!("{key}[{i}]")
    } else {
        key.to_string()
    }
}

/// One or per-joint values of a `[limits]` key, each positive and finite; errors name the key
/// (with the joint index when given per joint), the value and its unit.
fn limit_values(
    spec: &ScalarOrVec,
    key: &str,
    n: usize,
    unit: impl Fn(usize) -> &'static str,
) -> ExperimentResult<Vec<f64>> {
    let per_joint = matches!(spec, ScalarOrVec::Vec(_));
    let v = spec.expand(key, n).map_err(|_| ExperimentError::Scenario {
        key: key.into(),
        value: match spec {
            ScalarOrVec::Scalar(x) => format!("{x}"),
            ScalarOrVec::Vec(v) => format!("{v:?}"),
        },
        reason: format!("needs {n} entries (one per joint, {}) or a single number", unit(0)),
    })?;
    for (i, x) in v.iter().enumerate() {
        if !(x.is_finite() && *x > 0.0) {
            return Err(ExperimentError::Scenario {
                key: entry_key(key, i, per_joint),
                value: format!("{x}"),
                reason: format!("every limit must be positive and finite, {}", unit(i)),
            });
        }
    }
    Ok(v)
}

/// `limits.position` as (lower, upper) per joint: ±v, ±vᵢ, or [lowerᵢ, upperᵢ] with lower < upper.
fn position_values(
    spec: &PositionLimitSpec,
    n: usize,
    unit: impl Fn(usize) -> &'static str,
) -> ExperimentResult<Vec<(f64, f64)>> {
    const KEY: &str = "limits.position";
    match spec {
        PositionLimitSpec::Scalar(v) => {
            Ok(limit_values(&ScalarOrVec::Scalar(*v), KEY, n, unit)?.into_iter().map(|p| (-p, p)).collect())
        }
        PositionLimitSpec::Vec(v) => Ok(limit_values(&ScalarOrVec::Vec(v.clone()), KEY, n, unit)?
            .into_iter()
            .map(|p| (-p, p))
            .collect()),
        PositionLimitSpec::Pairs(pairs) => {
            if pairs.len() != n {
                return Err(ExperimentError::Scenario {
                    key: KEY.into(),
                    value: format!("{pairs:?}"),
                    reason: format!(
                        "needs {n} pairs [lower, upper] (one per joint, {}), {n} numbers or a single number",
                        unit(0)
                    ),
                });
            }
            pairs
                .iter()
                .enumerate()
                .map(|(i, p)| match p[..] {
                    [lo, hi] if lo.is_finite() && hi.is_finite() && lo < hi => Ok((lo, hi)),
                    [_, _] => Err(ExperimentError::Scenario {
                        key: format!("{KEY}[{i}]"),
                        value: format!("{p:?} {}", unit(i)),
                        reason: "needs finite [lower, upper] with lower < upper".into(),
                    }),
                    _ => Err(ExperimentError::Scenario {
                        key: format!("{KEY}[{i}]"),
                        value: format!("{p:?} {}", unit(i)),
                        reason: format!("needs two numbers [lower, upper], {}, not {}", unit(i), p.len()),
                    }),
                })
                .collect()
        }
    }
}

/// Position (lower, upper), velocity and torque limits (`limits.torque_rate` and
/// `limits.step_time_us` are checked here and read by the controllers' builders and the runner),
/// and, with `limits.allow_beyond_urdf`, one line per limit looser than the URDF's (the summary's
/// `limits_beyond_urdf`); without it such a limit is an error. Tighter limits are accepted.
fn limits(s: &Scenario, model: &Model) -> ExperimentResult<(Limits, Vec<String>)> {
    let n = model.nv();
    let units = |j: usize| joint_units(model, j);
    if let Some(t) = s.limits.step_time_us.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(ExperimentError::Scenario {
            key: "limits.step_time_us".into(),
            value: format!("{t}"),
            reason: "must be positive and finite, µs".into(),
        });
    }
    let rate_unit = |j: usize| if units(j).2 == "N" { "N/s" } else { "N·m/s" };
    if let Some(v) = &s.limits.torque_rate {
        limit_values(v, "limits.torque_rate", n, rate_unit)?;
    }
    let urdf_position: Vec<(f64, f64)> = model.position_limits().collect();
    let urdf_velocity: Vec<f64> = model.velocity_limits().collect();
    let urdf_torque: Vec<f64> = model.effort_limits().collect();
    let position = match &s.limits.position {
        Some(v) => position_values(v, n, |j| units(j).0)?,
        None => urdf_position.clone(),
    };
    let velocity = match &s.limits.velocity {
        Some(v) => limit_values(v, "limits.velocity", n, |j| units(j).1)?,
        None => urdf_velocity.clone(),
    };
    let torque = match &s.limits.torque {
        Some(v) => limit_values(v, "limits.torque", n, |j| units(j).2)?,
        None => urdf_torque.clone(),
    };
    // Looser than the URDF: (key, joint, scenario's value, URDF's value, unit).
    let mut beyond: Vec<(String, usize, String, String)> = Vec::new();
    let per_joint_pos = !matches!(s.limits.position, Some(PositionLimitSpec::Scalar(_)));
    if s.limits.position.is_some() {
        for (j, (&(lo, hi), &(ulo, uhi))) in position.iter().zip(&urdf_position).enumerate() {
            if lo < ulo || hi > uhi {
                let u = units(j).0;
                beyond.push((
                    entry_key("limits.position", j, per_joint_pos),
                    j,
                    format!("[{lo}, {hi}] {u}"),
                    format!("[{ulo}, {uhi}] {u}"),
                ));
            }
        }
    }
    for (key, spec, ours, urdf, unit) in [
        ("limits.velocity", &s.limits.velocity, &velocity, &urdf_velocity, 1),
        ("limits.torque", &s.limits.torque, &torque, &urdf_torque, 2),
    ] {
        let Some(spec) = spec else { continue };
        let per_joint = matches!(spec, ScalarOrVec::Vec(_));
        for (j, (&v, &u)) in ours.iter().zip(urdf).enumerate() {
            if v > u {
                let unit = [units(j).0, units(j).1, units(j).2][unit];
                beyond.push((entry_key(key, j, per_joint), j, with_unit(v, unit), with_unit(u, unit)));
            }
        }
    }
    let joint = |j: usize| format!("joint {j} '{}'", model.joints()[j].name);
    if let Some((key, j, ours, urdf)) = beyond.first().filter(|_| !s.limits.allow_beyond_urdf) {
        let others = beyond.len() - 1;
        return Err(ExperimentError::Scenario {
            key: key.clone(),
            value: ours.clone(),
            reason: format!(
                "{}: looser than its URDF limit {urdf}{}; give a limit within the URDF's, or set \
                 limits.allow_beyond_urdf = true to run beyond it (the summary then says so)",
                joint(*j),
                if others > 0 { format!(" ({others} more limits beyond the URDF's)") } else { String::new() }
            ),
        });
    }
    let notes = beyond
        .iter()
        .map(|(key, j, ours, urdf)| {
            format!(
                "limits.allow_beyond_urdf = true: {key} = {ours} for {} is looser than its URDF limit {urdf}",
                joint(*j)
            )
        })
        .collect();
    Ok(((position, velocity, torque), notes))
}

/// Everything a run needs, built and checked: the scenario turned into its parts.
pub(crate) struct Parts {
    /// The robot (the plant's model).
    pub(crate) model: Model,
    /// Plant, sensors, controller, reference, disturbances, payload events, faults, watchdog.
    pub(crate) cl: ClosedLoop<'static>,
    pub(crate) controller_name: String,
    pub(crate) diag_names: Vec<String>,
    /// The reference's first sample (its tasks, in priority order).
    pub(crate) template: ReferenceSample,
    /// The logged task coordinates.
    pub(crate) infos: Vec<TaskInfo>,
    pub(crate) limits: Limits,
    /// For task references: the tasks with the gains of (4.3) that the cost (4.36) uses.
    pub(crate) cost_tasks: Option<Tasks>,
    /// M̄ of a controller that uses time-delay estimation (the TDE stability check); none
    /// when M̂(q) replaces it.
    pub(crate) tde_m_bar: Option<Vec<f64>>,
    /// The suggested M̄ the controller took because the scenario gives none and the robot has no
    /// dissertation default (the summary's `m_bar_suggested`).
    pub(crate) m_bar_suggested: Option<MBarSuggestion>,
    /// The labelled diagnostic options in use (the summary's `diagnostic_options`).
    pub(crate) diagnostic_options: Vec<String>,
    /// The limits looser than the URDF's that the scenario allows (the summary's
    /// `limits_beyond_urdf`).
    pub(crate) limits_beyond_urdf: Vec<String>,
    /// The URDF's accepted-with-a-warning findings (the summary's `model_warnings`).
    pub(crate) model_warnings: Vec<String>,
}

/// The plant of a scenario at its initial configuration, with its initial torque and its hardware
/// effects (`hw`); the RK4 sub-step must resolve the elastic joints' spring modes.
fn plant(s: &Scenario, model: &Model, q0: &[f64], hw: &hardware::Resolved) -> ExperimentResult<Plant> {
    let plant_settings = PlantSettings {
        substeps: s.plant.substeps,
        friction: friction(s, model)?,
        saturate: s.plant.saturate,
        actuator: hw.actuator.clone(),
        armature: hw.armature.clone(),
        elasticity: hw.elasticity.clone(),
    };
    let mut plant = Plant::new(model.clone(), plant_settings, q0)?;
    if let Some((joint, rate)) = plant.fastest_spring_rate()? {
        let h = s.sample_time / s.plant.substeps as f64;
        if rate * h > SPRING_STEP {
            let needed = (rate * s.sample_time / SPRING_STEP).ceil();
            return Err(ExperimentError::Scenario {
                key: "plant.substeps".into(),
                value: format!("{}", s.plant.substeps),
                reason: format!(
                    "too few for the elastic joints: joint {joint}'s spring mode at q0 is {rate:.0} 1/s, and the RK4 \
                     sub-step T_s/substeps = {h:.2e} s must keep rate·h ≤ {SPRING_STEP}: use at least {needed} \
                     (or a softer plant.elasticity.stiffness / damping)"
                ),
            });
        }
    }
    match s.plant.initial_torque.as_deref() {
        None | Some("zero") => {}
        Some("gravity") => {
            let mut data = Data::new(model);
            let g = tdectl_model::gravity_torque(model, &mut data, q0)?.clone_owned();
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
    Ok(plant)
}

/// The largest rate × RK4 sub-step of an elastic joint's spring mode (RK4 is stable to 2.8; at 0.5 its
/// phase error is 3·10⁻⁴ per step).
const SPRING_STEP: f64 = 0.5;

/// The plant's model as a rigid robot, for the run's checks of the true M(q) (the TDE condition):
/// the URDF's with the plant's rotor inertia, in its place an elastic joint's motor inertia as the
/// slow motion sees it (B/(1 + K_T) under the drive's torque loop).
fn rigid_equivalent(model: &Model, plant: &Plant) -> ExperimentResult<Model> {
    let mut m = model.clone();
    let rotor: Vec<f64> = match (plant.motor_inertia(), &plant.settings().elasticity) {
        (Some(b), Some(e)) => b
            .iter()
            .enumerate()
            .map(|(i, b)| b / (1.0 + e.torque_gain.get(i).copied().unwrap_or(0.0)))
            .collect(),
        _ => plant.model().joints().iter().map(|j| j.armature).collect(),
    };
    for (i, a) in rotor.iter().enumerate() {
        m.set_armature(i, *a)?;
    }
    Ok(m)
}

/// Turn a scenario into its parts; every input error surfaces here, before any output.
pub(crate) fn build(loaded: &LoadedScenario) -> ExperimentResult<Parts> {
    let s = &loaded.scenario;
    let model = load_model(s, &loaded.base_dir)?;
    let n = model.nv();
    let (reference, q0) = reference_and_start(s, &model, &loaded.base_dir)?;
    let hw = hardware::resolve(s, &model)?;
    let plant = plant(s, &model, &q0, &hw)?;
    let true_model = rigid_equivalent(&model, &plant)?;
    let (limits, beyond_urdf) = limits(s, &model)?;
    let template = reference.template();
    let section = s.controller.section();
    let settings = sensor_settings(s, n, &hw)?;
    let tde_model =
        with_noise_budget(tde_inertia_model(section, &model, s.seed)?, &settings, &limits.2, s.sample_time)?;
    let inputs = tuning_inputs(s, &model, reference.as_ref(), &q0, &limits, &settings);
    let tde_default = tde_default(s, section, &inputs);
    let context = BuildContext {
        scenario: s,
        model: &model,
        limits: &limits,
        template: &template,
        tde_model: tde_model.as_ref().map(|(m, _)| m),
        tde_default: &tde_default,
    };
    let ctrl = section.build(&context)?;
    let mut diagnostic_options = diagnostic_options(s, &hw);
    diagnostic_options.extend(section.extensions());
    let mut controller_name = ctrl.name().to_string();
    // With M̂(q) in place of M̄ the TDE condition on M̄ does not apply.
    let tde_m_bar = match &tde_model {
        None => section.tde_m_bar(&context)?,
        Some((_, which)) => {
            controller_name = format!("{controller_name}+mhat_{which}");
            diagnostic_options.push(tde_inertia_label(which));
            None
        }
    };
    let m_bar_suggested = tde_default.taken();
    let diag_names = ctrl.diagnostic_names();
    let infos = task_infos(&model, &template)?;
    let cl = ClosedLoop {
        plant,
        sensors: sensors(s, n, &hw)?,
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
            jitter: hw.jitter,
        },
    };
    cl.check()?;
    let cost_tasks = if template.tasks.is_empty() {
        None
    } else {
        // The controller's gains if it tracks the tasks through (4.3), else Tables 4.1 / 4.5.
        let (kp, kd) = section.task_gains();
        Some(task_hierarchy(
            &model,
            &template,
            s,
            &kp,
            &kd,
            crate::controllers::TaskOptions { weight: true, bounds: true },
        )?)
    };
    Ok(Parts {
        model: true_model,
        cl,
        controller_name,
        diag_names,
        template,
        infos,
        limits,
        cost_tasks,
        tde_m_bar,
        m_bar_suggested,
        diagnostic_options,
        limits_beyond_urdf: beyond_urdf,
        model_warnings: model.warnings().iter().map(|w| w.to_string()).collect(),
    })
}

/// The tuning inputs of a scenario's parts.
fn tuning_inputs<'a>(
    s: &Scenario,
    model: &'a Model,
    reference: &'a dyn Reference,
    q0: &'a [f64],
    limits: &'a Limits,
    sensors: &'a SensorSettings,
) -> TuningInputs<'a> {
    TuningInputs {
        model,
        reference,
        q0,
        duration: s.duration,
        seed: s.seed,
        position_limits: &limits.0,
        torque_limit: &limits.2,
        sensors,
        sample_time: s.sample_time,
    }
}

/// For a TDE controller on a robot without the dissertation's M̄: the suggestion of
/// [`crate::tde_tuning`], offered to an omitted M̄ (ḡ) and computed only if one is omitted; the
/// error, said when it is needed, if there is none.
fn tde_default<'a>(
    s: &Scenario,
    section: &dyn crate::controllers::ControllerSection,
    inputs: &'a TuningInputs<'a>,
) -> LazySuggestion<'a> {
    let applies =
        section.tde_inertia_keys().is_some() && !has_dissertation_m_bar(&s.robot, inputs.model.nv());
    LazySuggestion::new(applies.then_some(inputs))
}

/// The adaptive TDE inertia's noise budget from the sensors: M̄ᵢ ≤ β·τ_max,i/σ_q̈,i, β the
/// suggestion's default budget (5 % RMS of the torque limit), σ_q̈ at least its floor.
fn with_noise_budget(
    tde_model: Option<(TdeModel, String)>,
    sensors: &tdectl_sim::SensorSettings,
    torque_limit: &[f64],
    dt: f64,
) -> ExperimentResult<Option<(TdeModel, String)>> {
    let Some((mut m, name)) = tde_model else { return Ok(None) };
    if let InertiaPart::Adaptive(a) = &mut m.part {
        let sigma = crate::tde_tuning::qdd_noise_std(sensors, dt)?;
        a.noise_limit = torque_limit
            .iter()
            .zip(&sigma)
            .map(|(t, s)| {
                crate::tde_tuning::DEFAULT_NOISE_BUDGET * t / s.max(crate::tde_tuning::QDD_NOISE_FLOOR)
            })
            .collect();
    }
    Ok(Some((m, name)))
}

/// Build a scenario's model, reference, initial configuration, limits and sensors as a run does,
/// and call `f` with them and the controller's own M̄ (if it uses TDE; on a robot without the
/// dissertation's, and none given, the suggestion).
pub(crate) fn with_tuning_inputs<T>(
    loaded: &LoadedScenario,
    f: impl FnOnce(&TuningInputs, Option<Vec<f64>>) -> ExperimentResult<T>,
) -> ExperimentResult<T> {
    let s = &loaded.scenario;
    let model = load_model(s, &loaded.base_dir)?;
    let n = model.nv();
    let (reference, q0) = reference_and_start(s, &model, &loaded.base_dir)?;
    let hw = hardware::resolve(s, &model)?;
    let (limits, _) = limits(s, &model)?;
    let settings = sensor_settings(s, n, &hw)?;
    Sensors::new(settings.clone(), n)?;
    let inputs = tuning_inputs(s, &model, reference.as_ref(), &q0, &limits, &settings);
    let template = reference.template();
    let section = s.controller.section();
    let tde_model =
        with_noise_budget(tde_inertia_model(section, &model, s.seed)?, &settings, &limits.2, s.sample_time)?;
    let tde_default = tde_default(s, section, &inputs);
    let context = BuildContext {
        scenario: s,
        model: &model,
        limits: &limits,
        template: &template,
        tde_model: tde_model.as_ref().map(|(m, _)| m),
        tde_default: &tde_default,
    };
    let own = section.tde_m_bar(&context)?;
    f(&inputs, own)
}

/// The labelled diagnostics a scenario turns on, besides the TDE inertia (said in the summary), and
/// the plant's hardware effects when any is on (not the dissertation's ideal plant).
fn diagnostic_options(s: &Scenario, hw: &hardware::Resolved) -> Vec<String> {
    let mut v = Vec::new();
    if !hw.effects.is_empty() {
        let preset = s.plant.preset.as_deref().filter(|p| *p != "none");
        v.push(format!(
            "plant{}: {} — not the dissertation's ideal plant (docs/plant.md)",
            preset.map_or(String::new(), |p| format!(".preset = \"{p}\"")),
            hw.effects.join(", ")
        ));
    }
    if s.sensors.differentiation == "exact" {
        v.push(
            "sensors.differentiation = \"exact\": the plant's own velocity and acceleration, a diagnostic, not the dissertation's method"
                .to_string(),
        );
    }
    v
}

/// Build and check everything a scenario names without running it: the errors `run_scenario`
/// would give before its first step.
pub fn check_scenario(loaded: &LoadedScenario) -> ExperimentResult<()> {
    build(loaded).map(|_| ())
}

/// A scenario's controller, reference and sensors outside the closed loop: what a caller's own
/// loop (another simulator, a robot) needs to run the controller the scenario describes, built
/// and checked exactly as a run builds them.
pub struct Embedded {
    /// The controller (with the scenario's rate limit and TDE-inertia options).
    pub controller: Box<dyn tdectl_control::Controller>,
    /// Its name in summaries (`himpc`, `aismc+mhat_nominal`, …).
    pub controller_name: String,
    /// Its diagnostics' names.
    pub diag_names: Vec<String>,
    /// The scenario's reference.
    pub reference: Box<dyn Reference>,
    /// The reference's first sample (its shape: joint target or tasks in priority order).
    pub template: ReferenceSample,
    /// The sensor chain of the scenario (encoders, differentiation, noise).
    pub sensors: Sensors,
    /// The robot (the plant's model).
    pub model: Model,
    /// The start configuration.
    pub initial_q: Vec<f64>,
    /// Position (lower, upper), velocity and torque limits per joint.
    pub limits: Limits,
    /// T_s, s.
    pub sample_time: f64,
    /// The M̄ a TDE controller took from the suggestion (none given, no dissertation default).
    pub m_bar_suggested: Option<crate::tde_tuning::MBarSuggestion>,
}

/// Build a scenario's controller, reference and sensors for a loop of the caller's own; every
/// input error surfaces here, as `run` would give it.
pub fn embed(loaded: &LoadedScenario) -> ExperimentResult<Embedded> {
    let parts = build(loaded)?;
    let s = &loaded.scenario;
    let initial_q = parts.cl.plant.q().to_vec();
    Ok(Embedded {
        controller: parts.cl.controller,
        controller_name: parts.controller_name,
        diag_names: parts.diag_names,
        reference: parts.cl.reference,
        template: parts.template,
        sensors: parts.cl.sensors,
        model: load_model(s, &loaded.base_dir)?,
        initial_q,
        limits: parts.limits,
        sample_time: s.sample_time,
        m_bar_suggested: parts.m_bar_suggested,
    })
}
