//! Scenario parsing (every bad input names its key) and the runner (outputs, statuses,
//! determinism, no partial output).

use std::path::{Path, PathBuf};
use tdectl_experiments::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-runner-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SETPOINT: &str = r#"
robot = "planar3"
duration = 1.0
initial_q = [0.0, 0.0, 0.0]
[plant]
friction = "none"
[sensors]
quantization = 0.0
[reference]
kind = "set_point"
q = [0.2, -0.1, 0.3]
[controller]
kind = "pd"
kp = 100.0
kd = 20.0
"#;

fn err(text: &str, overrides: &[&str]) -> String {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match parse_scenario(text, &o, "test.toml") {
        Ok(s) => {
            // Errors that need the robot surface when the run is built.
            let loaded = LoadedScenario { scenario: s, name: "t".into(), base_dir: PathBuf::from(".") };
            let out = scratch("never");
            let e = run_scenario(&loaded, &RunOptions::new(out.join("run"), false))
                .expect_err("expected an error");
            assert!(!out.join("run").exists(), "output written for bad input: {e}");
            e.to_string()
        }
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_example_scenario_builds() {
    let mut seen = 0;
    for dir in ["scenarios", "scenarios/ch2", "scenarios/ch3", "scenarios/ch4", "scenarios/faults"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                let loaded = load_scenario(&p, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                check_scenario(&loaded).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                seen += 1;
            }
        }
    }
    assert!(seen >= 11, "{seen} scenarios");
}

#[test]
fn every_controller_kind_runs_from_a_scenario() {
    let dir = scratch("kinds");
    for (kind, extra) in [
        ("ibs", ""),
        ("tdc", ""),
        ("aismc", ""),
        ("aismc", ", lqr = false"),
        ("aismc", ", barrier = \"psdbf88\", setting_bound = 0.02"),
        ("asmc", ""),
        ("tsmc", ""),
        ("abs", ""),
        ("computed_torque", ""),
        ("computed_torque", ", model = \"exact\""),
    ] {
        let over = format!("controller={{kind = \"{kind}\"{extra}}}");
        let s = run_text(SETPOINT, &[over.as_str(), "duration=0.5"], &dir.join(kind), false);
        assert_eq!(s.status, "ok", "{kind}{extra}");
        assert!(s.rms.iter().all(|r| r.is_finite()));
    }
    for (over, needles) in [
        ("controller={kind = \"aismc\", barrier = \"magic\"}", vec!["controller.barrier", "magic"]),
        ("controller={kind = \"aismc\", b = 1.5}", vec!["b", "1.5"]),
        ("controller={kind = \"ibs\", g_bar = [1.0, 2.0]}", vec!["controller.g_bar"]),
        ("controller={kind = \"abs\", gamma = [1.0, 2.0]}", vec!["controller.gamma", "9"]),
        ("controller={kind = \"computed_torque\", model = \"true\"}", vec!["controller.model"]),
        ("controller={kind = \"asmc\", phi = -1.0}", vec!["phi", "-1"]),
        ("controller={kind = \"ibs\", k1 = 0.0}", vec!["k1[0]", "0"]),
    ] {
        let e = err(SETPOINT, &[over]);
        for n in needles {
            assert!(e.contains(n), "--set {over}: '{n}' not in: {e}");
        }
    }
    // A URDF robot has no dissertation ḡ: it must be given.
    let tree = root().join("crates/model/tests/data/tree.urdf");
    let text = format!(
        "robot = \"{}\"\nduration = 0.1\ninitial_q = [0, 0, 0, 0, 0, 0, 0]\n[reference]\nkind = \"set_point\"\nq = [0, 0, 0, 0, 0, 0, 0]\n[controller]\nkind = \"ibs\"\n",
        tree.display()
    );
    let e = err(&text, &[]);
    assert!(e.contains("controller.g_bar") && e.contains("no dissertation default"), "{e}");
}

#[test]
fn unknown_keys_and_wrong_types_name_the_key() {
    for (over, needles) in [
        ("bogus=1", vec!["bogus"]),
        ("plant.substepz=3", vec!["substepz", "plant"]),
        ("sensors.quantisation=0.1", vec!["quantisation"]),
        ("duration=\"ten\"", vec!["duration", "ten"]),
        ("reference.kind=\"spiral\"", vec!["spiral", "reference.kind"]),
        ("controller.kind=\"lqr\"", vec!["lqr"]),
        ("plant.friction.viscus=[1,1,1]", vec!["viscus"]),
        ("reference.q=\"up\"", vec!["reference"]),
    ] {
        let e = err(SETPOINT, &[over]);
        for n in needles {
            assert!(e.contains(n), "--set {over}: '{n}' not in: {e}");
        }
    }
    let e = err("robot = \"planar3\"\nduration = 1\n[reference\nkind = 1", &[]);
    assert!(e.contains("test.toml") && e.contains("line"), "{e}");
}

#[test]
fn values_out_of_domain_name_the_key_and_value() {
    for (over, needles) in [
        ("duration=-1.0", vec!["duration", "-1"]),
        ("sample_time=0.0", vec!["sample_time", "0"]),
        ("sample_time=2.0", vec!["sample_time", "2"]),
        ("plant.substeps=0", vec!["plant.substeps"]),
        ("controller.kp=[1.0, 2.0]", vec!["controller.kp", "3 entries"]),
        ("controller.kd=-1.0", vec!["kd[0]", "-1"]),
        ("reference.q=[0.1, 0.2]", vec!["reference.q"]),
        ("reference.q=[0.1, 0.2, 9.0]", vec!["9"]),
        ("initial_q=[0.0, 0.0, 4.0]", vec!["initial_q[2]", "4"]),
        ("robot=\"no/such/arm.urdf\"", vec!["robot", "no/such/arm.urdf"]),
        ("robot=\"unicycle\"", vec!["robot", "unicycle"]),
        ("plant.friction=\"sticky\"", vec!["plant.friction", "sticky"]),
        ("sensors.differentiation=\"magic\"", vec!["sensors.differentiation", "magic"]),
        ("sensors.differentiation=\"low_pass\"", vec!["sensors.cutoff_hz"]),
        ("sensors.quantization=[0.1]", vec!["sensors.quantization"]),
        ("plant.payload=[{frame = \"hand\", mass = 1.0}]", vec!["plant.payload[0].frame", "hand"]),
        ("plant.payload=[{frame = \"ee\", mass = -1.0}]", vec!["plant.payload[0]", "-1"]),
        ("plant.payload=[{frame = \"ee\", mass = 1.0, time = 0.5, drop_at = 0.2}]", vec!["drop_at", "0.2"]),
        ("plant.disturbance=[{kind = \"step\", joint = 7, magnitude = 1.0}]", vec!["disturbance.joint", "7"]),
        ("reference={kind = \"rt4\"}", vec!["rt4", "iiwa14"]),
        ("divergence.position_margin=0.0", vec!["divergence.position_margin"]),
        ("limits.torque=[1.0, 2.0]", vec!["limits.torque"]),
    ] {
        let e = err(SETPOINT, &[over]);
        for n in needles {
            assert!(e.contains(n), "--set {over}: '{n}' not in: {e}");
        }
    }
    let e = err(SETPOINT, &["nonsense"]);
    assert!(e.contains("--set") && e.contains("nonsense"), "{e}");
}

fn run_text(text: &str, overrides: &[&str], out: &Path, plots: bool) -> Summary {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scenario = parse_scenario(text, &o, "test.toml").unwrap();
    let loaded = LoadedScenario { scenario, name: "t".into(), base_dir: root().join("scenarios") };
    run_scenario(&loaded, &RunOptions::new(out, plots)).unwrap()
}

#[test]
fn a_run_writes_summary_log_and_plots() {
    let dir = scratch("full");
    let out = dir.join("run");
    let s = run_text(SETPOINT, &[], &out, true);
    assert_eq!(s.status, "ok");
    assert_eq!(s.coordinates, ["q0", "q1", "q2"]);
    assert_eq!(s.units, ["rad", "rad", "rad"]);
    for f in ["summary.json", "log.csv", "tracking_errors.png", "torques.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in
        ["scenario", "controller", "robot", "status", "rms", "max_abs", "cost", "violations", "step_time_us"]
    {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert!(json["step_time_us"]["p99"].as_f64().unwrap() >= json["step_time_us"]["p50"].as_f64().unwrap());
    let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for c in [
        "t",
        "q0",
        "q0_meas",
        "v0_meas",
        "a0_meas",
        "q0_ref",
        "e0",
        "tau0_cmd",
        "tau0",
        "tau0_ext",
        "step_time_us",
    ] {
        assert!(header.contains(&c), "log.csv lacks {c}");
    }
    assert_eq!(csv.lines().count(), 1 + 1000, "header + one row per period");
    // The set-point is reached: the last error is small, the RMS is consistent with the log.
    let e0 = header.iter().position(|c| *c == "e0").unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert!(last[e0].abs() < 5e-3, "final error {}", last[e0]);
    // Re-running replaces the directory; nothing partial is left beside it.
    let s2 = run_text(SETPOINT, &[], &out, false);
    assert_eq!(s.rms, s2.rms, "deterministic");
    assert!(!out.join("torques.png").exists(), "old outputs replaced");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

#[test]
fn seeded_runs_are_reproducible_and_the_seed_matters() {
    let dir = scratch("seed");
    let noisy = ["sensors.noise_std=1e-4", "seed=5"];
    let a = run_text(SETPOINT, &noisy, &dir.join("a"), false);
    let b = run_text(SETPOINT, &noisy, &dir.join("b"), false);
    // Identical logs but for the wall-clock step times.
    let strip = |p: &str| -> Vec<String> {
        let text = std::fs::read_to_string(dir.join(p)).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let skip = header.iter().position(|c| *c == "step_time_us").unwrap();
        text.lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| *i != skip)
                    .map(|(_, x)| x)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(strip("a/log.csv"), strip("b/log.csv"));
    assert_eq!(a.rms, b.rms);
    let c = run_text(SETPOINT, &["sensors.noise_std=1e-4", "seed=6"], &dir.join("c"), false);
    assert_ne!(a.rms, c.rms);
}

#[test]
fn metrics_report_limit_violations_and_the_joint_cost() {
    let dir = scratch("viol");
    // A torque limit far below what PD asks at the start: PD clamps to it, so no violation of the
    // command — but a tight velocity limit is exceeded by the motion.
    let s = run_text(SETPOINT, &["limits.velocity=0.05", "limits.torque=1.0"], &dir.join("a"), false);
    assert!(
        s.violations.velocity.max_excess > 0.0 && s.violations.velocity.time_beyond > 0.0,
        "{:?}",
        s.violations
    );
    assert_eq!(s.violations.torque.max_excess, 0.0, "PD clamps at limits.torque");
    assert!(s.cost.joint.unwrap() > 0.0);
    assert!(s.cost.tasks.is_empty());
}

#[test]
fn a_blow_up_is_diverged_and_keeps_the_log_so_far() {
    let dir = scratch("div");
    // A stiff PD sampled at 20 ms with no saturation is unstable.
    let s = run_text(
        SETPOINT,
        &[
            "sample_time=0.02",
            "duration=10.0",
            "controller.kp=5000.0",
            "controller.kd=0.0",
            "plant.saturate=false",
            "limits.torque=1e9",
        ],
        &dir.join("a"),
        true,
    );
    assert_eq!(s.status, "diverged", "{s:?}");
    assert!(s.simulated_time < 10.0);
    let rows = std::fs::read_to_string(dir.join("a/log.csv")).unwrap().lines().count() - 1;
    assert!(rows > 0 && rows < 500, "log kept up to the divergence: {rows} rows");
    assert!(dir.join("a/tracking_errors.png").is_file());
}

#[test]
fn a_controller_that_cannot_follow_the_reference_fails_with_a_reason() {
    let dir = scratch("fail");
    let s = run_text(SETPOINT, &["reference={kind = \"rt1\"}", "duration=0.5"], &dir.join("a"), true);
    assert!(s.status.starts_with("failed:") && s.status.contains("joint-space reference"), "{}", s.status);
    assert_eq!(s.coordinates.len(), 3, "{:?}", s.coordinates);
    assert!(s.coordinates[0].ends_with(".x") && s.coordinates[1].ends_with(".y"), "{:?}", s.coordinates);
    assert_eq!(s.units, ["m", "m", "rad"]);
    assert!(s.cost.joint.is_none());
}

#[test]
fn payloads_and_disturbances_change_the_run() {
    let dir = scratch("plant");
    let base = run_text(SETPOINT, &[], &dir.join("a"), false);
    let loaded = run_text(
        SETPOINT,
        &["plant.payload=[{frame = \"ee\", mass = 1.0, time = 0.2}]"],
        &dir.join("b"),
        false,
    );
    let pushed = run_text(
        SETPOINT,
        &["plant.disturbance=[{kind = \"step\", joint = 0, start = 0.5, magnitude = 2.0}]"],
        &dir.join("c"),
        false,
    );
    assert_ne!(base.rms, loaded.rms);
    assert!(pushed.rms[0] > base.rms[0], "{:?} vs {:?}", pushed.rms, base.rms);
}
