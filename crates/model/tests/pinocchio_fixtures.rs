//! Every algorithm against Pinocchio 4.1 (fixtures written by `tools/gen_fixtures.py`).
//!
//! Error measure: ‖x − y‖∞ / max(1, ‖y‖∞) per quantity and case, at most 1e-9.

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::Deserialize;
use std::path::PathBuf;
use tdectl_model::*;

const TOL: f64 = 1e-9;

#[derive(Deserialize)]
struct Pose {
    translation: Vec<f64>,
    rotation: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Case {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau_in: Vec<f64>,
    tau: Vec<f64>,
    #[serde(rename = "M")]
    m: Vec<Vec<f64>>,
    h: Vec<f64>,
    g: Vec<f64>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    qdd: Vec<f64>,
    pose: Pose,
    jacobian: Vec<Vec<f64>>,
    jdot_qdot: Vec<f64>,
}

#[derive(Deserialize)]
struct FixturePayload {
    frame: String,
    mass: f64,
    com: Vec<f64>,
    inertia: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    gravity: Vec<f64>,
    frame: String,
    joint_names: Vec<String>,
    armature: Vec<f64>,
    payload: Option<FixturePayload>,
    cases: Vec<Case>,
}

/// The repository root (fixtures name their URDF relative to it). Shared by the model crate's
/// fixture tests.
pub(crate) fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// ‖x − y‖∞ / max(1, ‖y‖∞), y the reference.
pub(crate) fn rel_err(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len());
    let diff = x.iter().zip(y).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let scale = y.iter().fold(1.0f64, |m, b| m.max(b.abs()));
    diff / scale
}

/// A fixture's matrix (rows) as one row-major vector.
pub(crate) fn flat(rows: &[Vec<f64>]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}

/// A matrix as one row-major vector.
pub(crate) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn check(name: &str) {
    let path = repo_root().join(format!("crates/model/tests/fixtures/{name}.json"));
    let fx: Fixture = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut model = Model::from_urdf_file(repo_root().join(&fx.urdf)).unwrap();
    assert_eq!(model.joint_names().collect::<Vec<_>>(), fx.joint_names, "{name}: joint order");
    let arm: Vec<f64> = model.joints().iter().map(|j| j.armature).collect();
    assert_eq!(arm, fx.armature, "{name}: armature");
    model.set_gravity(Vector3::from_column_slice(&fx.gravity)).unwrap();
    if let Some(p) = &fx.payload {
        let frame = model.frame_id(&p.frame).unwrap();
        let inertia = Matrix3::from_row_slice(&flat(&p.inertia));
        let payload = Payload::new(p.mass, Vector3::from_column_slice(&p.com), inertia).unwrap();
        model.attach_payload(frame, payload).unwrap();
    }
    let frame = model.frame_id(&fx.frame).unwrap();
    let mut data = Data::new(&model);
    let mut worst = [0.0f64; 10];
    for case in &fx.cases {
        let errs = [
            rel_err(rnea(&model, &mut data, &case.q, &case.v, &case.a).unwrap().as_slice(), &case.tau),
            rel_err(&row_major(crba(&model, &mut data, &case.q).unwrap()), &flat(&case.m)),
            rel_err(nonlinear_effects(&model, &mut data, &case.q, &case.v).unwrap().as_slice(), &case.h),
            rel_err(gravity_torque(&model, &mut data, &case.q).unwrap().as_slice(), &case.g),
            rel_err(
                &row_major(coriolis_matrix(&model, &mut data, &case.q, &case.v).unwrap()),
                &flat(&case.c),
            ),
            rel_err(aba(&model, &mut data, &case.q, &case.v, &case.tau_in).unwrap().as_slice(), &case.qdd),
            {
                forward_kinematics(&model, &mut data, &case.q).unwrap();
                let p = frame_placement(&model, &data, frame).unwrap();
                rel_err(p.translation.as_slice(), &case.pose.translation)
            },
            {
                let p = frame_placement(&model, &data, frame).unwrap();
                rel_err(p.rotation.transpose().as_slice(), &flat(&case.pose.rotation))
            },
            {
                let j = frame_jacobian(&model, &mut data, &case.q, frame).unwrap();
                rel_err(j.transpose().as_slice(), &flat(&case.jacobian))
            },
            rel_err(
                frame_jdot_qdot(&model, &mut data, &case.q, &case.v, frame).unwrap().as_slice(),
                &case.jdot_qdot,
            ),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    let names = ["tau", "M", "h", "g", "C", "qdd", "translation", "rotation", "jacobian", "jdot_qdot"];
    let report: Vec<String> = names.iter().zip(worst).map(|(n, e)| format!("{n}={e:.1e}")).collect();
    eprintln!("{name} ({} cases): {}", fx.cases.len(), report.join(" "));
    for (n, e) in names.iter().zip(worst) {
        assert!(e <= TOL, "{name}: {n} differs from Pinocchio by {e:e} (tolerance {TOL:e})");
    }
    assert!(fx.cases.len() >= 50);
}

#[test]
fn planar3_matches_pinocchio() {
    check("planar3");
}

#[test]
fn planar3_vertical_matches_pinocchio() {
    check("planar3_vertical");
}

#[test]
fn planar3_with_point_payload_matches_pinocchio() {
    check("planar3_payload");
}

#[test]
fn iiwa14_matches_pinocchio() {
    check("iiwa14");
}

#[test]
fn iiwa14_with_rigid_payload_matches_pinocchio() {
    check("iiwa14_payload");
}

#[test]
fn branching_tree_with_all_joint_kinds_matches_pinocchio() {
    check("tree");
}
