//! The example robots' scenarios (`scenarios/panda/`, `scenarios/ur5/`: joint sinusoids with
//! AISMC and IMPC on robots/panda.urdf and robots/ur5.urdf), run full length: each ends `ok` with
//! no health warning, and every joint's measured tracking RMS stays below a bound set at about
//! 1.5–2 times what was measured (largest joint RMS: Panda AISMC 4.8e-4 rad, IMPC 1.5e-3 rad;
//! UR5 AISMC 2.2e-4 rad, IMPC 7.9e-4 rad).

use crate::common::{root, tdectl};
use serde_json::Value;

fn run(file: &str, rms_bound: f64) {
    let out = std::env::temp_dir().join(format!(
        "tdectl-example-robots-{}-{}",
        std::process::id(),
        file.replace('/', "-")
    ));
    let _ = std::fs::remove_dir_all(&out);
    let scenario = root().join("scenarios").join(file);
    let o =
        tdectl(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap(), "--json", "--no-plots"]);
    assert!(o.status.success(), "{file}: {}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "ok", "{file}: {}", v["status_detail"]);
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0), "{file}: {}", v["warnings"]);
    assert_eq!(v["simulated_time"], 10.0, "{file}");
    let rms: Vec<f64> = v["rms"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let n = if file.starts_with("panda/") { 7 } else { 6 };
    assert_eq!(rms.len(), n, "{file}: {rms:?}");
    let worst = rms.iter().fold(0.0f64, |m, x| m.max(*x));
    assert!(worst.is_finite() && worst < rms_bound, "{file}: tracking RMS {rms:?} (bound {rms_bound:e})");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn panda_aismc_joint_tracks_cleanly() {
    run("panda/aismc-joint.toml", 1e-3);
}

#[test]
fn panda_impc_joint_tracks_cleanly() {
    run("panda/impc-joint.toml", 2.5e-3);
}

#[test]
fn ur5_aismc_joint_tracks_cleanly() {
    run("ur5/aismc-joint.toml", 4e-4);
}

#[test]
fn ur5_impc_joint_tracks_cleanly() {
    run("ur5/impc-joint.toml", 1.2e-3);
}

/// `inspect` on the example robots: no warnings, and the Panda with `--lock
/// panda_finger_joint1=0.04` alone (finger 2 follows it by its mimic) gives Pinocchio's M(q) and
/// RNEA of the arm with both fingers locked (fixture of tools/gen_example_robots.py).
#[test]
fn inspect_the_example_robots() {
    let ur5 = root().join("robots/ur5.urdf");
    let o = tdectl(&["inspect", "--robot", ur5.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("robot ur5: 6 movable joints"));

    let fx: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("crates/model/tests/fixtures/robot_panda.json")).unwrap(),
    )
    .unwrap();
    let case = &fx["cases"][1];
    let state = std::env::temp_dir().join(format!("tdectl-example-robots-{}-state.json", std::process::id()));
    let json = serde_json::json!({"q": case["q"], "v": case["v"], "a": case["a"], "tau": case["tau_in"]});
    std::fs::write(&state, json.to_string()).unwrap();
    let panda = root().join("robots/panda.urdf");
    let o = tdectl(&[
        "inspect",
        "--robot",
        panda.to_str().unwrap(),
        "--frame",
        "panda_hand_tcp",
        "--lock",
        "panda_finger_joint1=0.04",
        "--state",
        state.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_file(&state);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["joint_names"], fx["joint_names"]);
    let flat = |x: &Value| -> Vec<f64> {
        match x {
            Value::Array(a) if a.first().is_some_and(Value::is_array) => {
                a.iter().flat_map(|r| r.as_array().unwrap().iter().map(|y| y.as_f64().unwrap())).collect()
            }
            Value::Array(a) => a.iter().map(|y| y.as_f64().unwrap()).collect(),
            other => panic!("not numbers: {other}"),
        }
    };
    for key in ["M", "tau", "qdd"] {
        let (ours, theirs) = (flat(&v[key]), flat(&case[key]));
        assert_eq!(ours.len(), theirs.len(), "{key}");
        let d = ours.iter().zip(&theirs).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(d < 1e-11, "{key} differs from Pinocchio by {d:e}");
    }
}
