//! `tdectl inspect`: one state in, every kinematic and dynamic quantity out, as JSON; with
//! `--m-bar`, the TDE condition there (tdectl_model::analysis::tde_condition); with `--log`, the
//! TDE condition along a run's true positions instead of one state; with neither, the robot
//! itself: joints, frames, link masses (text, or JSON with `--json`).

use crate::CliError;
use nalgebra::{DMatrix, Dyn, Matrix, Storage, U1};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::PathBuf;
use tdectl_experiments::RunLog;
use tdectl_model::analysis::{tde_condition, TdeCondition};
use tdectl_model::{
    aba, coriolis_matrix, crba, frame_jacobian, frame_jdot_qdot, frame_placement, gravity_torque,
    nonlinear_effects, rnea, robots, Data, Payload,
};

#[derive(clap::Args)]
pub struct Args {
    /// A built-in robot (planar3, planar3_vertical, iiwa14) or a path to a URDF file.
    #[arg(long)]
    robot: String,
    /// Frame (link name) for pose, Jacobian and J̇q̇; defaults to a built-in robot's tool frame.
    #[arg(long)]
    frame: Option<String>,
    /// JSON file {"q": [...], "v": [...], "a": [...], "tau": [...]}; v, a and tau default to zero.
    /// Without --state and --log: the robot's joints, frames and link masses instead.
    #[arg(long, conflicts_with = "log")]
    state: Option<PathBuf>,
    /// Attach a point mass (kg) at the frame's origin before evaluating.
    #[arg(long, allow_negative_numbers = true)]
    payload_mass: Option<f64>,
    /// M̄ (diagonal, comma-separated, kg·m² per joint): add the TDE condition of M(q)⁻¹M̄ —
    /// eigenvalues, both margins, ρ(I − M⁻¹M̄) and the sufficient bound ‖I − M⁻¹M̄‖₂.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    m_bar: Option<Vec<f64>>,
    /// A run's log.csv: the TDE condition (needs --m-bar) at its true positions q1…qn, every
    /// --every seconds, and its range over the run.
    #[arg(long, requires = "m_bar")]
    log: Option<PathBuf>,
    /// Lock a joint at a position (rad or m) before evaluating: NAME=VALUE, repeatable; the
    /// joint's links merge into its parent body and q, v, a, tau drop its entry.
    #[arg(long = "lock", value_name = "NAME=VALUE")]
    lock: Vec<String>,
    /// Without --state and --log: print the robot's description as JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Sampling of --log, s (default 0.01).
    #[arg(long, default_value_t = 0.01, requires = "log")]
    every: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    q: Vec<f64>,
    #[serde(default)]
    v: Option<Vec<f64>>,
    #[serde(default)]
    a: Option<Vec<f64>>,
    #[serde(default)]
    tau: Option<Vec<f64>>,
}

fn vector<S: Storage<f64, Dyn, U1>>(x: &Matrix<f64, Dyn, U1, S>) -> Value {
    json!(x.iter().copied().collect::<Vec<f64>>())
}

fn rows<R: nalgebra::Dim, C: nalgebra::Dim, S: Storage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Value {
    Value::Array(m.row_iter().map(|r| json!(r.iter().copied().collect::<Vec<f64>>())).collect())
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    let out = match (&args.log, &args.state) {
        (Some(log), _) => along_log(args, log)?,
        (None, Some(_)) => evaluate(args)?,
        (None, None) => return describe(args),
    };
    outln!("{}", serde_json::to_string_pretty(&out).expect("JSON of finite numbers"));
    Ok(crate::Outcome::Healthy)
}

/// The `--lock NAME=VALUE` arguments as (name, position).
fn locks(args: &Args) -> Result<Vec<(&str, f64)>, CliError> {
    args.lock
        .iter()
        .map(|l| {
            let (name, value) = l
                .split_once('=')
                .ok_or_else(|| CliError::input(format!("--lock '{l}': expected NAME=VALUE")))?;
            let x: f64 = value.trim().parse().map_err(|_| {
                CliError::input(format!("--lock {name}={value}: the value '{value}' is not a number"))
            })?;
            Ok((name.trim(), x))
        })
        .collect()
}

/// The robot of `--robot` with the `--lock` joints fixed.
fn load(args: &Args) -> Result<tdectl_model::Model, CliError> {
    let locks = locks(args)?;
    let model = robots::load_robot_locked(&args.robot, &locks).map_err(|e| match e {
        tdectl_model::ModelError::Lock { .. } => CliError::input(format!("--lock: {e}")),
        other => other.into(),
    })?;
    for w in model.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(model)
}

fn evaluate(args: &Args) -> Result<Value, CliError> {
    let mut model = load(args)?;
    let frame_name = match (&args.frame, robots::tool_frame(&args.robot)) {
        (Some(f), _) => f.clone(),
        (None, Some(f)) => f.to_string(),
        (None, None) => return Err(CliError::input("--frame is required for a URDF file")),
    };
    let frame = model.frame_id(&frame_name)?;
    let path = args.state.as_ref().expect("clap requires --state without --log");
    let text = tdectl_files::read_to_string(path, tdectl_files::Limit::State)
        .map_err(|e| CliError::input(format!("cannot read --state '{}': {e}", path.display())))?;
    let state: State = serde_json::from_str(&text)
        .map_err(|e| CliError::input(format!("--state '{}': {e}", path.display())))?;
    let n = model.nv();
    let zeros = vec![0.0; n];
    let q = state.q;
    let v = state.v.unwrap_or_else(|| zeros.clone());
    let a = state.a.unwrap_or_else(|| zeros.clone());
    let tau_in = state.tau.unwrap_or_else(|| zeros.clone());
    if let Some(mass) = args.payload_mass {
        let payload =
            Payload::point_mass(mass).map_err(|e| CliError::input(format!("--payload-mass {mass}: {e}")))?;
        model.attach_payload(frame, payload)?;
    }
    let mut data = Data::new(&model);
    let tau = rnea(&model, &mut data, &q, &v, &a)?.clone();
    let m: DMatrix<f64> = crba(&model, &mut data, &q)?.clone();
    let h = nonlinear_effects(&model, &mut data, &q, &v)?.clone();
    let g = gravity_torque(&model, &mut data, &q)?.clone();
    let c = coriolis_matrix(&model, &mut data, &q, &v)?.clone();
    // A singular M(q) (a joint moving no inertia) leaves every other quantity defined: qdd is
    // null and the reason goes to stderr.
    let qdd = match aba(&model, &mut data, &q, &v, &tau_in) {
        Ok(qdd) => Some(qdd.clone()),
        Err(e @ tdectl_model::ModelError::SingularInertia { .. }) => {
            eprintln!("warning: qdd not computed: {e}");
            None
        }
        Err(e) => return Err(e.into()),
    };
    let jac = frame_jacobian(&model, &mut data, &q, frame)?.clone();
    let pose = frame_placement(&model, &data, frame).unwrap();
    let jdot_qdot = frame_jdot_qdot(&model, &mut data, &q, &v, frame)?;
    let tde = match &args.m_bar {
        Some(m_bar) => condition_json(&condition(&m, m_bar)?),
        None => Value::Null,
    };
    let mut out = json!({
        "robot": model.name(),
        "frame": frame_name,
        "joint_names": model.joint_names().collect::<Vec<_>>(),
        "tau": vector(&tau),
        "M": rows(&m),
        "h": vector(&h),
        "g": vector(&g),
        "C": rows(&c),
        "qdd": qdd.as_ref().map(vector),
        "pose": {
            "translation": pose.translation.iter().copied().collect::<Vec<f64>>(),
            "rotation": rows(&pose.rotation),
        },
        "jacobian": rows(&jac),
        "jdot_qdot": jdot_qdot.iter().copied().collect::<Vec<f64>>(),
    });
    if !tde.is_null() {
        out["tde_condition"] = tde;
    }
    Ok(out)
}

/// The TDE condition for M and the `--m-bar` diagonal (the eigenvalue test of the model crate).
fn condition(m: &DMatrix<f64>, m_bar: &[f64]) -> Result<TdeCondition, CliError> {
    check_m_bar(m_bar, m.nrows())?;
    tde_condition(m, m_bar).ok_or_else(|| CliError::input("M(q) is not positive definite at this state"))
}

/// `--m-bar` for `n` joints: `n` entries, each finite and > 0 (`inspect` and `tde`).
pub(crate) fn check_m_bar(m_bar: &[f64], n: usize) -> Result<(), CliError> {
    if m_bar.len() != n {
        return Err(CliError::input(format!("--m-bar: {} entries, the robot has {n} joints", m_bar.len())));
    }
    if let Some(i) = m_bar.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(CliError::input(format!(
            "--m-bar: entry {} = {} must be finite and > 0",
            i + 1,
            m_bar[i]
        )));
    }
    Ok(())
}

fn condition_json(c: &TdeCondition) -> Value {
    json!({
        "holds": c.holds(),
        "eigenvalue_min": c.eigenvalue_min,
        "eigenvalue_max": c.eigenvalue_max,
        "margin_low": c.margin_low(),
        "margin_high": c.margin_high(),
        "spectral_radius": c.spectral_radius,
        "two_norm": c.two_norm,
    })
}

/// The TDE condition at the true positions of a run's log every `--every` s, and its range.
fn along_log(args: &Args, path: &std::path::Path) -> Result<Value, CliError> {
    let mut model = load(args)?;
    if let Some(mass) = args.payload_mass {
        let frame = match (&args.frame, robots::tool_frame(&args.robot)) {
            (Some(f), _) => model.frame_id(f)?,
            (None, Some(f)) => model.frame_id(f)?,
            (None, None) => return Err(CliError::input("--frame is required for a URDF file")),
        };
        let payload =
            Payload::point_mass(mass).map_err(|e| CliError::input(format!("--payload-mass {mass}: {e}")))?;
        model.attach_payload(frame, payload)?;
    }
    if !(args.every.is_finite() && args.every > 0.0) {
        return Err(CliError::input(format!("--every {}: must be finite and > 0", args.every)));
    }
    let m_bar = args.m_bar.as_deref().expect("clap requires --m-bar with --log");
    let log =
        RunLog::read_csv(path).map_err(|e| CliError::input(format!("--log '{}': {e}", path.display())))?;
    let n = model.nv();
    let column = |name: String| {
        log.column(&name)
            .ok_or_else(|| CliError::input(format!("--log '{}': no column '{name}'", path.display())))
    };
    let t = column("t".into())?;
    let q: Vec<&[f64]> = (0..n).map(|i| column(format!("q{i}"))).collect::<Result<_, _>>()?;
    let mut data = Data::new(&model);
    let (mut samples, mut next) = (Vec::new(), f64::NEG_INFINITY);
    let mut qk = vec![0.0; n];
    for k in 0..t.len() {
        if t[k] + 1e-9 < next {
            continue;
        }
        next = t[k] + args.every;
        for (i, x) in qk.iter_mut().enumerate() {
            *x = q[i][k];
        }
        let c = condition(crba(&model, &mut data, &qk)?, m_bar)?;
        samples.push((t[k], c));
    }
    if samples.is_empty() {
        return Err(CliError::input(format!("--log '{}': no rows", path.display())));
    }
    let range = |f: fn(&TdeCondition) -> f64| {
        let v = samples.iter().map(|(_, c)| f(c));
        json!([v.clone().fold(f64::INFINITY, f64::min), v.fold(f64::NEG_INFINITY, f64::max)])
    };
    let failing: Vec<f64> = samples.iter().filter(|(_, c)| !c.holds()).map(|(t, _)| *t).collect();
    let rho_above: usize = samples.iter().filter(|(_, c)| c.spectral_radius >= 1.0).count();
    Ok(json!({
        "robot": model.name(),
        "log": path.display().to_string(),
        "every": args.every,
        "samples": samples.len(),
        "eigenvalue_range": [range(|c| c.eigenvalue_min)[0], range(|c| c.eigenvalue_max)[1]],
        "spectral_radius_range": range(|c| c.spectral_radius),
        "two_norm_range": range(|c| c.two_norm),
        "condition_fails": failing.len(),
        "first_failure": failing.first(),
        "spectral_radius_at_least_1": rho_above,
        "two_norm_at_least_1": samples.iter().filter(|(_, c)| c.two_norm >= 1.0).count(),
        "first": samples.first().map(|(t, c)| json!({"t": t, "condition": condition_json(c)})),
        "series": samples.iter().map(|(t, c)| json!([t, c.eigenvalue_min, c.eigenvalue_max, c.spectral_radius, c.two_norm])).collect::<Vec<_>>(),
        "series_columns": ["t", "eigenvalue_min", "eigenvalue_max", "spectral_radius", "two_norm"],
    }))
}

/// The URDF text of `--robot`: a built-in robot's, or the file's.
fn urdf_text(spec: &str) -> Result<String, CliError> {
    if let Some(text) = robots::urdf(spec) {
        return Ok(text.to_string());
    }
    tdectl_files::read_to_string(std::path::Path::new(spec), tdectl_files::Limit::Urdf)
        .map_err(|e| CliError::input(format!("cannot read --robot '{spec}': {e}")))
}

/// A limit as JSON: `null` when the URDF gives none (infinite).
fn limit(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// `inspect` without a state: the (reduced) robot's joints, frames, link masses and total mass.
fn describe(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.m_bar.is_some() || args.payload_mass.is_some() || args.frame.is_some() {
        return Err(CliError::input(
            "--m-bar, --payload-mass and --frame need --state or --log (without them inspect lists the robot)",
        ));
    }
    let model = load(args)?;
    let robot = tdectl_model::urdf::parse(&urdf_text(&args.robot)?)?;
    let body_name = |b: Option<usize>| b.map_or("base".to_string(), |b| model.joints()[b].name.clone());
    let joints: Vec<Value> = model
        .joints()
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "type": match j.kind {
                    tdectl_model::JointKind::Revolute => "revolute",
                    tdectl_model::JointKind::Continuous => "continuous",
                    tdectl_model::JointKind::Prismatic => "prismatic",
                },
                "axis": [j.axis.x, j.axis.y, j.axis.z],
                "lower": limit(j.limits.lower),
                "upper": limit(j.limits.upper),
                "velocity": limit(j.limits.velocity),
                "effort": limit(j.limits.effort),
                "damping": j.damping,
                "friction": j.friction,
                "armature": j.armature,
            })
        })
        .collect();
    let frames: Vec<Value> =
        model.frames().iter().map(|f| json!({"name": f.name, "moved_by": body_name(f.body)})).collect();
    let links: Vec<Value> = robot
        .links
        .iter()
        .map(|l| json!({"name": l.name, "mass": l.inertial.as_ref().map_or(0.0, |i| i.mass)}))
        .collect();
    let total: f64 = robot.links.iter().filter_map(|l| l.inertial.as_ref()).map(|i| i.mass).sum();
    let moving: f64 = (0..model.nv()).map(|b| model.joints()[b].urdf_inertia.mass).sum();
    let locked: Vec<Value> = locks(args)?.iter().map(|(n, v)| json!({"name": n, "position": v})).collect();
    if args.json {
        let out = json!({
            "robot": model.name(),
            "nv": model.nv(),
            "joints": joints,
            "locked": locked,
            "frames": frames,
            "links": links,
            "total_mass": total,
            "moving_mass": moving,
        });
        outln!("{}", serde_json::to_string_pretty(&out).expect("JSON of finite numbers"));
        return Ok(crate::Outcome::Healthy);
    }
    let num = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x}"));
    outln!("robot {}: {} movable joints", model.name(), model.nv());
    outln!("joints (type, axis, lower, upper, velocity, effort, damping, friction, armature):");
    for j in &joints {
        let axis: Vec<String> = j["axis"].as_array().unwrap().iter().map(num).collect();
        outln!(
            "  {:<24} {:<10} [{}]  {} {}  {} {}  {} {} {}",
            j["name"].as_str().unwrap(),
            j["type"].as_str().unwrap(),
            axis.join(" "),
            num(&j["lower"]),
            num(&j["upper"]),
            num(&j["velocity"]),
            num(&j["effort"]),
            num(&j["damping"]),
            num(&j["friction"]),
            num(&j["armature"]),
        );
    }
    for l in &locked {
        outln!("  locked: {} at {}", l["name"].as_str().unwrap(), num(&l["position"]));
    }
    outln!("frames (moved by):");
    for f in &frames {
        outln!("  {:<24} {}", f["name"].as_str().unwrap(), f["moved_by"].as_str().unwrap());
    }
    outln!("links (mass, kg):");
    for l in &links {
        outln!("  {:<24} {}", l["name"].as_str().unwrap(), num(&l["mass"]));
    }
    outln!("total mass {total:.6} kg ({moving:.6} kg moving)");
    Ok(crate::Outcome::Healthy)
}
