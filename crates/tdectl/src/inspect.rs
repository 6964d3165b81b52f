//! `tdectl inspect`: one state in, every kinematic and dynamic quantity out, as JSON.

use crate::CliError;
use nalgebra::{DMatrix, Dyn, Matrix, Storage, U1};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::PathBuf;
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
    #[arg(long)]
    state: PathBuf,
    /// Attach a point mass (kg) at the frame's origin before evaluating.
    #[arg(long, allow_negative_numbers = true)]
    payload_mass: Option<f64>,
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
    let out = evaluate(args)?;
    outln!("{}", serde_json::to_string_pretty(&out).expect("JSON of finite numbers"));
    Ok(crate::Outcome::Healthy)
}

fn evaluate(args: &Args) -> Result<Value, CliError> {
    let mut model = robots::load_robot(&args.robot)?;
    let frame_name = match (&args.frame, robots::tool_frame(&args.robot)) {
        (Some(f), _) => f.clone(),
        (None, Some(f)) => f.to_string(),
        (None, None) => return Err(CliError::input("--frame is required for a URDF file")),
    };
    let frame = model.frame_id(&frame_name)?;
    let text = tdectl_files::read_to_string(&args.state, tdectl_files::Limit::State)
        .map_err(|e| CliError::input(format!("cannot read --state '{}': {e}", args.state.display())))?;
    let state: State = serde_json::from_str(&text)
        .map_err(|e| CliError::input(format!("--state '{}': {e}", args.state.display())))?;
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
    let qdd = aba(&model, &mut data, &q, &v, &tau_in)?.clone();
    let jac = frame_jacobian(&model, &mut data, &q, frame)?.clone();
    let pose = frame_placement(&model, &data, frame).unwrap();
    let jdot_qdot = frame_jdot_qdot(&model, &mut data, &q, &v, frame)?;
    Ok(json!({
        "robot": model.name(),
        "frame": frame_name,
        "joint_names": model.joint_names().collect::<Vec<_>>(),
        "tau": vector(&tau),
        "M": rows(&m),
        "h": vector(&h),
        "g": vector(&g),
        "C": rows(&c),
        "qdd": vector(&qdd),
        "pose": {
            "translation": pose.translation.iter().copied().collect::<Vec<f64>>(),
            "rotation": rows(&pose.rotation),
        },
        "jacobian": rows(&jac),
        "jdot_qdot": jdot_qdot.iter().copied().collect::<Vec<f64>>(),
    }))
}
