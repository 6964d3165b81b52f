//! `tdectl tde`: the TDE condition over a scenario's configurations (RT4's start pose with the
//! dissertation's M̄ against its published 2-norm and spectral radius), the suggested M̄ on iiwa14
//! and planar3 (eigenvalues in (0, 2), margin as stated, within the noise budget), bad `--m-bar`
//! values, and a run on a URDF robot that takes the suggestion.

use crate::common::{assert_bad_input, root, tdectl};
use serde_json::Value;

fn tde(args: &[&str]) -> Value {
    let out = tdectl(args);
    assert!(out.status.success(), "args {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn scenario(rel: &str) -> String {
    root().join(rel).to_str().unwrap().to_string()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// The suggestion holds the condition with the margin it states and keeps every joint's torque
/// noise within the budget.
fn assert_suggestion_sound(v: &Value) {
    let s = &v["suggested"];
    let c = &s["condition"];
    let (lo, hi) = (c["eigenvalue_min"].as_f64().unwrap(), c["eigenvalue_max"].as_f64().unwrap());
    assert!(c["holds"] == true && lo > 0.0 && hi < 2.0, "{c}");
    assert!((c["margin"].as_f64().unwrap() - lo.min(2.0 - hi)).abs() < 1e-12);
    let budget = s["noise_budget"].as_f64().unwrap();
    let limit = floats(&v["torque_limit"]);
    for (i, (m, sigma)) in floats(&s["m_bar"]).iter().zip(floats(&s["qdd_noise"])).enumerate() {
        assert!(*m > 0.0);
        assert!(
            m * sigma <= budget * limit[i] * (1.0 + 1e-9),
            "joint {i}: {} > {}",
            m * sigma,
            budget * limit[i]
        );
    }
}

#[test]
fn rt4_start_pose_with_the_dissertations_m_bar_and_the_suggestion_on_iiwa14() {
    let s = scenario("scenarios/ch4/rt4-himpc.toml");
    let v = tde(&["tde", &s, "--json", "--m-bar", "0.1,0.21,0.033,0.042,0.001,0.001,0.0003"]);
    let start = &v["condition_given"]["at_start"];
    assert!((start["two_norm"].as_f64().unwrap() - 1.090).abs() < 5e-4, "{start}");
    assert!((start["spectral_radius"].as_f64().unwrap() - 0.976).abs() < 5e-4, "{start}");
    assert_eq!(v["samples"]["reference"], "task_reference");
    assert_suggestion_sound(&v);
    // The controller's own M̄ (HIMPC's default on iiwa14) is the dissertation's: the same numbers.
    let own = tde(&["tde", &s, "--json"]);
    assert_eq!(own["m_bar_given_source"], "controller");
    assert_eq!(own["condition_given"]["at_start"], v["condition_given"]["at_start"]);
    // The suggestion has a larger margin than the dissertation's M̄ over the same samples.
    assert!(
        own["suggested"]["condition"]["margin"].as_f64().unwrap()
            > own["condition_given"]["margin"].as_f64().unwrap()
    );
}

#[test]
fn the_suggestion_on_planar3_with_random_samples_and_a_tighter_budget() {
    let s = scenario("scenarios/ch2/table2.1-ibs.toml");
    let v = tde(&["tde", &s, "--json", "--samples", "100"]);
    assert_eq!(v["samples"]["reference"], "joint_reference");
    assert_eq!(v["samples"]["random"], 100);
    assert_suggestion_sound(&v);
    let tight = tde(&["tde", &s, "--json", "--noise-budget", "0.01"]);
    assert_suggestion_sound(&tight);
    assert!(tight["suggested"]["binding"].as_array().unwrap().iter().all(|b| b == "noise_budget"));
    // Repeatable: the random samples are seeded by the scenario's seed.
    assert_eq!(tde(&["tde", &s, "--json", "--samples", "100"])["suggested"], v["suggested"]);
}

#[test]
fn bad_m_bar_values_are_bad_input_naming_the_value() {
    let s = scenario("scenarios/ch4/rt4-himpc.toml");
    assert_bad_input(&["tde", &s, "--m-bar", "0.1,0.2"], &["--m-bar", "2 entries", "7 joints"]);
    assert_bad_input(&["tde", &s, "--m-bar", "0.1,0.2,0.1,0.1,-1,0.1,0.1"], &["--m-bar", "entry 5 = -1"]);
    assert_bad_input(&["tde", &s, "--m-bar", "0.1,0.2,0.1,0.1,0.1,inf,0.1"], &["--m-bar", "entry 6 = inf"]);
    assert_bad_input(&["tde", &s, "--m-bar", "0.1,0.2,0.1,0.1,0.1,0.1,NaN"], &["--m-bar", "entry 7 = NaN"]);
    assert_bad_input(&["tde", &s, "--noise-budget", "0"], &["--noise-budget"]);
}

#[test]
fn a_urdf_robot_takes_the_suggestion_and_check_runs_it_without_writing() {
    let dir = std::env::temp_dir().join(format!("tdectl-tde-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::copy(root().join("robots/iiwa14.urdf"), &urdf).unwrap();
    let file = dir.join("arm.toml");
    std::fs::write(
        &file,
        "robot = \"arm.urdf\"\nduration = 0.5\n[reference]\nkind = \"joint_sinusoid\"\n\
         center = [0.0, 0.8, 0.0, 1.0, 0.0, 0.5, 0.0]\namplitude = [0.2, 0.1, 0.2, 0.1, 0.2, 0.2, 0.2]\n\
         [controller]\nkind = \"aismc\"\nlqr = false\n",
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let out = dir.join("run");
    let run = tdectl(&["run", f, "--out", out.to_str().unwrap(), "--no-plots"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stdout).contains("M̄ suggested"));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    let suggested = &summary["m_bar_suggested"];
    assert_eq!(suggested["m_bar"].as_array().unwrap().len(), 7);
    assert!(suggested["method"].as_str().unwrap().contains("tdectl tde"));
    // The same suggestion as `tdectl tde` prints (one implementation); --check runs it and writes nothing.
    let v = tde(&["tde", f, "--json", "--check"]);
    assert_eq!(v["suggested"]["m_bar"], suggested["m_bar"]);
    assert_eq!(v["check"]["status"], "ok");
    let entries: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(entries.len(), 3, "{entries:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
