//! The example robots `robots/panda.urdf` (both fingers locked at 0.04 m) and `robots/ur5.urdf`
//! against Pinocchio: tau = RNEA, M = CRBA, h, g, qdd = ABA and the pose and Jacobian of two
//! frames each, fixtures written by `tools/gen_example_robots.py` from the same files.
//!
//! Error measure: ‖x − y‖∞ / max(1, ‖y‖∞) per quantity and case, at most 1e-12. The comparison
//! serves the stock Panda's fixture too (`panda.rs`).

use serde::Deserialize;
use std::collections::BTreeMap;
use tdectl_model::*;

use crate::pinocchio_fixtures::{flat, rel_err, repo_root, row_major};

const TOL: f64 = 1e-12;

#[derive(Deserialize)]
struct Pose {
    translation: Vec<f64>,
    rotation: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct FrameCase {
    pose: Pose,
    jacobian: Vec<Vec<f64>>,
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
    qdd: Vec<f64>,
    frames: BTreeMap<String, FrameCase>,
}

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    gravity: Vec<f64>,
    lock: BTreeMap<String, f64>,
    joint_names: Vec<String>,
    frames: Vec<String>,
    cases: Vec<Case>,
}

/// The worst error of each quantity over the fixture's cases, with its name.
pub(crate) fn compare(fixture: &str, urdf: &str) -> Vec<(&'static str, f64)> {
    let path = repo_root().join("crates/model/tests/fixtures").join(fixture);
    let fx: Fixture = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(fx.urdf, urdf, "{fixture} is not from {urdf}");
    let robot = urdf::parse(&std::fs::read_to_string(repo_root().join(&fx.urdf)).unwrap()).unwrap();
    assert!(robot.warnings.is_empty(), "{urdf}: {:?}", robot.warnings);
    let locks: Vec<(&str, f64)> = fx.lock.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let mut model = Model::from_urdf_locked(&robot, &locks).unwrap();
    assert_eq!(model.joint_names().collect::<Vec<_>>(), fx.joint_names);
    model.set_gravity(nalgebra::Vector3::from_column_slice(&fx.gravity)).unwrap();
    let frames: Vec<FrameId> = fx.frames.iter().map(|f| model.frame_id(f).unwrap()).collect();
    let mut data = Data::new(&model);
    let names = ["tau", "M", "h", "g", "qdd", "translation", "rotation", "jacobian"];
    let mut worst = [0.0f64; 8];
    for case in &fx.cases {
        let mut errs = vec![
            rel_err(rnea(&model, &mut data, &case.q, &case.v, &case.a).unwrap().as_slice(), &case.tau),
            rel_err(&row_major(crba(&model, &mut data, &case.q).unwrap()), &flat(&case.m)),
            rel_err(nonlinear_effects(&model, &mut data, &case.q, &case.v).unwrap().as_slice(), &case.h),
            rel_err(gravity_torque(&model, &mut data, &case.q).unwrap().as_slice(), &case.g),
            rel_err(aba(&model, &mut data, &case.q, &case.v, &case.tau_in).unwrap().as_slice(), &case.qdd),
        ];
        let (mut t, mut r, mut j) = (0.0f64, 0.0f64, 0.0f64);
        for (name, &frame) in fx.frames.iter().zip(&frames) {
            let want = &case.frames[name];
            forward_kinematics(&model, &mut data, &case.q).unwrap();
            let p = frame_placement(&model, &data, frame).unwrap();
            t = t.max(rel_err(p.translation.as_slice(), &want.pose.translation));
            r = r.max(rel_err(p.rotation.transpose().as_slice(), &flat(&want.pose.rotation)));
            let jac = frame_jacobian(&model, &mut data, &case.q, frame).unwrap();
            j = j.max(rel_err(jac.transpose().as_slice(), &flat(&want.jacobian)));
        }
        errs.extend([t, r, j]);
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    assert!(fx.cases.len() >= 20);
    let out: Vec<(&str, f64)> = names.into_iter().zip(worst).collect();
    let report: Vec<String> = out.iter().map(|(n, e)| format!("{n}={e:.1e}")).collect();
    eprintln!("{fixture} ({} cases): {}", fx.cases.len(), report.join(" "));
    out
}

/// Every quantity of the Pinocchio fixture `fixture` (written from `urdf`) within the tolerance.
pub(crate) fn assert_agrees(fixture: &str, urdf: &str) {
    for (n, e) in compare(fixture, urdf) {
        assert!(e <= TOL, "{fixture}: {n} differs from Pinocchio by {e:e} (tolerance {TOL:e})");
    }
}

#[test]
fn example_panda_with_locked_fingers_matches_pinocchio() {
    assert_agrees("robot_panda.json", "robots/panda.urdf");
}

#[test]
fn example_ur5_matches_pinocchio() {
    assert_agrees("robot_ur5.json", "robots/ur5.urdf");
}

#[test]
fn example_panda_is_the_stock_file_with_a_header() {
    // robots/panda.urdf is the test data's stock Panda with one comment after the XML
    // declaration: the same model, so the older fixture (panda_locked.json) applies to both.
    let ours = std::fs::read_to_string(repo_root().join("robots/panda.urdf")).unwrap();
    let stock =
        std::fs::read_to_string(repo_root().join("crates/model/tests/data/panda/panda.urdf")).unwrap();
    let (decl, rest) = ours.split_once("?>").unwrap();
    let (_header, body) = rest.split_once("-->").unwrap();
    assert!(format!("{decl}?>{body}") == stock, "robots/panda.urdf is not the stock Panda plus a header");
}
