//! The example robots' scenarios (`scenarios/panda/`, `scenarios/ur5/`: joint sinusoids with
//! AISMC and IMPC on robots/panda.urdf and robots/ur5.urdf), run full length: each ends `ok` with
//! no health warning, and every joint's measured tracking RMS stays below a bound set at about
//! 1.5–2 times what was measured (largest joint RMS: Panda AISMC 4.8e-4 rad, IMPC 1.5e-3 rad;
//! UR5 AISMC 2.2e-4 rad, IMPC 7.9e-4 rad).
//!
//! The task hierarchies on the same robots (`himpc-tasks.toml`, `hqp-tasks.toml`: TCP path,
//! orientation or tool-axis pointing, posture), run full length (10 s; a few seconds each in a
//! debug build): `ok`, no warning, and every task's largest coordinate RMS below a bound of
//! about 2 times the measured one (m for the TCP, rad or direction components below) —
//! Panda HIMPC tcp 4.4e-5, tcp_rot 4.0e-4, posture 4.3e-5; HQP 9.1e-3, 4.4e-2, 5.8e-3;
//! UR5 HIMPC tcp 2.9e-5, tool 2.2e-4, roll 2.1e-5; HQP 8.9e-3, 3.2e-4, 3.0e-3.

use crate::common::{root, tdectl};
use serde_json::Value;

/// Runs a scenario full length: exit 0, status `ok`, no warning, 10 s simulated; its summary.
fn run_clean(file: &str) -> Value {
    let out = std::env::temp_dir().join(format!(
        "tdectl-example-robots-{}-{}",
        std::process::id(),
        file.replace('/', "-")
    ));
    let _ = std::fs::remove_dir_all(&out);
    let scenario = root().join("scenarios").join(file);
    let o =
        tdectl(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap(), "--json", "--no-plots"]);
    let _ = std::fs::remove_dir_all(&out);
    assert!(o.status.success(), "{file}: {}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "ok", "{file}: {}", v["status_detail"]);
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0), "{file}: {}", v["warnings"]);
    assert_eq!(v["simulated_time"], 10.0, "{file}");
    v
}

fn run(file: &str, rms_bound: f64) {
    let v = run_clean(file);
    let rms: Vec<f64> = v["rms"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let n = if file.starts_with("panda/") { 7 } else { 6 };
    assert_eq!(rms.len(), n, "{file}: {rms:?}");
    let worst = rms.iter().fold(0.0f64, |m, x| m.max(*x));
    assert!(worst.is_finite() && worst < rms_bound, "{file}: tracking RMS {rms:?} (bound {rms_bound:e})");
}

/// A task-hierarchy file: `tasks` lists each task's name, its number of coordinates (log columns
/// `<name>.<coordinate>`, in level order) and the bound on its largest coordinate RMS.
fn run_tasks(file: &str, tasks: &[(&str, usize, f64)]) {
    let v = run_clean(file);
    let names: Vec<&str> = v["coordinates"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
    let rms: Vec<f64> = v["rms"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(names.len(), rms.len(), "{file}");
    assert_eq!(names.len(), tasks.iter().map(|t| t.1).sum::<usize>(), "{file}: {names:?}");
    let mut i = 0;
    for &(task, rows, bound) in tasks {
        let (coords, errs) = (&names[i..i + rows], &rms[i..i + rows]);
        assert!(
            coords.iter().all(|c| c.starts_with(&format!("{task}."))),
            "{file}: {coords:?} not task {task}"
        );
        let worst = errs.iter().fold(0.0f64, |m, x| m.max(*x));
        assert!(worst.is_finite() && worst < bound, "{file}: task {task} RMS {errs:?} (bound {bound:e})");
        i += rows;
    }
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

#[test]
fn panda_himpc_tasks_track_cleanly() {
    run_tasks("panda/himpc-tasks.toml", &[("tcp", 3, 1e-4), ("tcp_rot", 3, 8e-4), ("posture", 1, 1e-4)]);
}

#[test]
fn panda_hqp_tasks_track_cleanly() {
    run_tasks("panda/hqp-tasks.toml", &[("tcp", 3, 1.5e-2), ("tcp_rot", 3, 7e-2), ("posture", 1, 1e-2)]);
}

#[test]
fn ur5_himpc_tasks_track_cleanly() {
    run_tasks("ur5/himpc-tasks.toml", &[("tcp", 3, 6e-5), ("tool", 2, 4.5e-4), ("roll", 1, 5e-5)]);
}

#[test]
fn ur5_hqp_tasks_track_cleanly() {
    run_tasks("ur5/hqp-tasks.toml", &[("tcp", 3, 1.5e-2), ("tool", 2, 6e-4), ("roll", 1, 5e-3)]);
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
