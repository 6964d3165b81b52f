//! Robots of example-robot-data that earlier versions refused for their inertias (Go1's 1e-6
//! placeholder on `base`, the Allegro hand's tensors that miss the triangle inequality): they load
//! with a warning naming each link and the check, the strict reader still refuses them, and
//! M(q), RNEA, h, g and forward dynamics agree with Pinocchio
//! (tools/gen_example_robot_data_fixtures.py, crates/model/tests/fixtures/erd_*.json).

use serde::Deserialize;
use tdectl_model::*;

use crate::pinocchio_fixtures::{rel_err, repo_root, row_major};

const TOL: f64 = 1e-12;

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
}

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    gravity: Vec<f64>,
    joint_names: Vec<String>,
    cases: Vec<Case>,
}

/// Loads the fixture's robot, checks the warnings name `warned` (link, check) and nothing else,
/// and compares every case with Pinocchio.
fn check(name: &str, warned: &[(&str, &str)]) {
    let path = repo_root().join(format!("crates/model/tests/fixtures/erd_{name}.json"));
    let fx: Fixture = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let text = std::fs::read_to_string(repo_root().join(&fx.urdf)).unwrap();
    let mut model = Model::from_urdf_str(&text).unwrap();
    let got: Vec<String> = model.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(got.len(), warned.len(), "{name}: {got:#?}");
    for ((link, what), w) in warned.iter().zip(&got) {
        assert!(w.contains(&format!("link '{link}'")) && w.contains(what), "{name}: {w}");
    }
    let e = Model::from_urdf_str_strict(&text).unwrap_err();
    assert!(e.to_string().contains(warned[0].0), "{e}");
    assert_eq!(model.joint_names().collect::<Vec<_>>(), fx.joint_names);
    model.set_gravity(nalgebra::Vector3::from_column_slice(&fx.gravity)).unwrap();
    let mut data = Data::new(&model);
    let names = ["tau", "M", "h", "g", "qdd"];
    let mut worst = [0.0f64; 5];
    for c in &fx.cases {
        let m_ref: Vec<f64> = c.m.iter().flatten().copied().collect();
        let errs = [
            rel_err(rnea(&model, &mut data, &c.q, &c.v, &c.a).unwrap().as_slice(), &c.tau),
            rel_err(&row_major(crba(&model, &mut data, &c.q).unwrap()), &m_ref),
            rel_err(nonlinear_effects(&model, &mut data, &c.q, &c.v).unwrap().as_slice(), &c.h),
            rel_err(gravity_torque(&model, &mut data, &c.q).unwrap().as_slice(), &c.g),
            rel_err(aba(&model, &mut data, &c.q, &c.v, &c.tau_in).unwrap().as_slice(), &c.qdd),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    let report: Vec<String> = names.iter().zip(worst).map(|(n, e)| format!("{n}={e:.1e}")).collect();
    eprintln!("erd_{name} ({} cases): {}", fx.cases.len(), report.join(" "));
    for (n, e) in names.iter().zip(worst) {
        assert!(e <= TOL, "erd_{name}: {n} differs from Pinocchio by {e:e} (tolerance {TOL:e})");
    }
    assert!(fx.cases.len() >= 20);
}

#[test]
fn go1_with_its_placeholder_base_inertia_matches_pinocchio() {
    check("go1", &[("base", "not positive definite")]);
}

#[test]
fn allegro_hand_missing_the_triangle_inequality_matches_pinocchio() {
    let t = "triangle inequality";
    check("allegro_right", &[("link_3.0", t), ("link_7.0", t), ("link_11.0", t), ("link_15.0", t)]);
}
