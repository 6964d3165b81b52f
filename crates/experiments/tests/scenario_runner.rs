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
    for dir in [
        "scenarios",
        "scenarios/ch2",
        "scenarios/ch3",
        "scenarios/ch4",
        "scenarios/faults",
        "scenarios/analysis",
        "scenarios/panda",
        "scenarios/ur5",
    ] {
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
        // A small step: the full one drives joint 2 past its velocity limit (limits_violated).
        let small = "reference.q=[0.05, -0.03, 0.05]";
        let s = run_text(SETPOINT, &[over.as_str(), small, "duration=0.5"], &dir.join(kind), false);
        // The "exact" model has the URDF's viscous friction, which it compensates; this plant has
        // none, so the compensation is negative damping and the joints run away within 0.5 s.
        let expected = if extra.contains("exact") { "limits_violated" } else { "ok" };
        assert_eq!(s.status, expected, "{kind}{extra}: {:?}", s.status_detail);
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
    // A URDF robot has no dissertation ḡ: without one the controller takes the suggested M̄
    // (tde_tuning), and builds.
    let tree = root().join("crates/model/tests/data/tree.urdf");
    let text = format!(
        "robot = \"{}\"\nduration = 0.1\ninitial_q = [0, 0, 0, 0, 0, 0, 0]\n[reference]\nkind = \"set_point\"\nq = [0, 0, 0, 0, 0, 0, 0]\n[controller]\nkind = \"ibs\"\n",
        tree.display()
    );
    let loaded = tdectl_experiments::LoadedScenario {
        scenario: tdectl_experiments::parse_scenario(&text, &[], "tree").unwrap(),
        name: "tree".into(),
        base_dir: root(),
    };
    tdectl_experiments::check_scenario(&loaded).unwrap();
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
            "limits.allow_beyond_urdf=true",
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

// ---- Health: limits_violated, warnings, [health] ----

fn run_file(file: &str, overrides: &[&str], name: &str) -> Summary {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = load_scenario(&root().join(file), &o).unwrap_or_else(|e| panic!("{file}: {e}"));
    let out = scratch(name).join("run");
    let s = run_scenario(&loaded, &RunOptions::new(&out, false)).unwrap_or_else(|e| panic!("{file}: {e}"));
    // Whatever the status, every output is written, with the status and the warnings.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["status"], s.status.as_str());
    assert_eq!(json["warnings"].as_array().map(Vec::len), Some(s.warnings.len()));
    assert!(out.join("log.csv").is_file());
    s
}

fn codes(s: &Summary) -> Vec<(&str, &str)> {
    s.warnings.iter().map(|w| (w.code.as_str(), w.subject.as_str())).collect()
}

fn has(s: &Summary, code: &str) -> bool {
    s.warnings.iter().any(|w| w.code == code)
}

/// planar3, a 2-D end-effector task (one redundant joint) from the start pose (0, 1, 1) rad.
const CARTESIAN: &str = r#"
robot = "planar3"
duration = 2.0
initial_q = [0.0, 1.0, 1.0]
[reference]
kind = "cartesian_waypoints"
frame = "ee"
times = [0.0, 2.0]
positions = [[0.33725, 0.52523, 0.0], [-0.3, 0.6, 0.0]]
axes = [0, 1]
[controller]
kind = "himpc"
"#;

#[test]
fn health_an_unstable_g_bar_violates_the_limits_and_the_dissertations_is_ok() {
    // The dissertation's ḡ = diag(14, 32, 80): ok and nothing to warn about.
    let good = run_file("scenarios/ch2/table2.1-ibs.toml", &["duration=2.0"], "gbar-good");
    assert_eq!(good.status, "ok");
    assert!(good.warnings.is_empty(), "{:?}", good.warnings);
    // ḡ = 0.05: TDE unstable, the torque saturated, joint 2 far beyond its velocity limit.
    let bad =
        run_file("scenarios/ch2/table2.1-ibs.toml", &["duration=2.0", "controller.g_bar=0.05"], "gbar-bad");
    assert_eq!(bad.status, "limits_violated");
    let detail = bad.status_detail.clone().unwrap();
    assert!(detail.starts_with("joint 2 velocity") && detail.contains("1.7453"), "{detail}");
    for code in ["torque_chatter", "at_velocity_limit", "at_torque_limit", "tde_unstable"] {
        assert!(has(&bad, code), "{code} missing: {:?}", codes(&bad));
    }
    let tde = bad.warnings.iter().find(|w| w.code == "tde_unstable").unwrap();
    assert!(tde.value > 2.0 && tde.threshold == 2.0 && tde.subject == "run", "{tde:?}");
    // A failed run keeps its status.
    let failed = run_file("scenarios/ch4/rt3-osf.toml", &["duration=0.1"], "failed");
    assert!(failed.status.starts_with("failed:"), "{}", failed.status);
}

#[test]
fn health_every_warning_code_is_provoked_and_absent_on_healthy_runs() {
    // Healthy task-space run: ok, no warning (no null space, targets reached, TDE stable).
    let rt1 = run_file("scenarios/ch4/rt1-himpc.toml", &["duration=1.0"], "rt1");
    assert_eq!(rt1.status, "ok");
    assert!(rt1.warnings.is_empty(), "{:?}", rt1.warnings);

    // A PD step with a light damping overshoots a position limit set just below its peak:
    // 1.2 mrad for 32 ms, below the limits_violated tolerance → position_excess.
    let pd = run_text(
        SETPOINT,
        &[
            "controller={kind = \"pd\", kp = 20.0, kd = 0.6}",
            "reference.q=[0.0, 0.0, 0.05]",
            "limits.position=[2.6, 2.6, 0.0595]",
        ],
        &scratch("overshoot").join("run"),
        false,
    );
    assert_eq!(pd.status, "ok", "{:?}", pd.status_detail);
    assert_eq!(codes(&pd), [("position_excess", "joint 2")]);

    // IMPC started outside a tightened position limit: limits_violated on that joint, a brief
    // small velocity excess, softened QPs.
    let soft = run_file("scenarios/ch3/s3-impc.toml", &["duration=0.3", "limits.position=0.5"], "soft");
    assert_eq!(soft.status, "limits_violated");
    assert!(
        soft.status_detail.as_deref().unwrap().starts_with("joint 2 position"),
        "{:?}",
        soft.status_detail
    );
    assert!(codes(&soft).contains(&("velocity_excess", "joint 2")), "{:?}", codes(&soft));
    assert!(has(&soft, "qp_softened"));

    // One iteration per QP: some steps solve nothing and fall back on the last plan.
    let capped =
        run_file("scenarios/ch3/s1-impc.toml", &["duration=1.0", "controller.max_iterations=1"], "cap");
    assert!(has(&capped, "qp_fallback"), "{:?}", codes(&capped));
    let impc = run_file("scenarios/ch3/s1-impc.toml", &["duration=1.0"], "impc");
    assert!(impc.warnings.is_empty(), "{:?}", impc.warnings);

    // torque_chatter, at_velocity_limit, at_torque_limit, tde_unstable: the ḡ = 0.05 test above.

    // A redundant arm: HIMPC leaves the null space of the 2-D task undamped, TDEOSF damps it.
    let dir = scratch("null");
    let himpc = run_text(CARTESIAN, &[], &dir.join("himpc"), false);
    assert_eq!(himpc.status, "ok", "{:?}", himpc.status_detail);
    assert_eq!(codes(&himpc), [("null_space_drift", "run")]);
    let tdeosf = run_text(CARTESIAN, &["controller.kind=\"tdeosf\""], &dir.join("tdeosf"), false);
    assert!(tdeosf.warnings.is_empty(), "{:?}", tdeosf.warnings);

    // A target 1.3 m from the base of a 0.9 m arm.
    let far = run_text(
        CARTESIAN,
        &[
            "duration=1.0",
            "reference.times=[0.0, 1.0]",
            "reference.positions=[[0.33725, 0.52523, 0.0], [1.2, 0.5, 0.0]]",
        ],
        &dir.join("far"),
        false,
    );
    let w = far.warnings.iter().find(|w| w.code == "task_unreachable").expect("task_unreachable");
    assert_eq!(w.subject, "task ee_xy");
    assert!((w.value - 1.3).abs() < 1e-3 && (w.threshold - 0.9).abs() < 1e-9, "{w:?}");
}

#[test]
fn health_thresholds_tighten_loosen_and_reject_bad_values() {
    // Tighter than the default: used, no health_loosened (IBS changes τ by 12 % of its limit
    // RMS per step on joint 0, under the default 25 %).
    let tight =
        run_file("scenarios/ch2/table2.1-ibs.toml", &["duration=1.0", "health.torque_chatter=0.05"], "tight");
    assert_eq!(codes(&tight), [("torque_chatter", "joint 0"), ("torque_chatter", "joint 1")]);
    assert_eq!(tight.warnings[0].threshold, 0.05);
    // An error that never comes below a tightened threshold: task_unreachable.
    let rt1 = run_file(
        "scenarios/ch4/rt1-himpc.toml",
        &["duration=1.0", "health.task_error_position=1e-9"],
        "rt1t",
    );
    assert!(codes(&rt1).contains(&("task_unreachable", "task ee_xy")), "{:?}", codes(&rt1));

    // Looser: used, and said. With ḡ = 0.05 the excess is within a tolerance of 10 × the limit
    // and 100 s: the run is ok, the excess a warning, and both loosened keys are named.
    let loose = run_file(
        "scenarios/ch2/table2.1-ibs.toml",
        &["duration=1.0", "controller.g_bar=0.05", "health.limit_excess=10", "health.limit_time=100"],
        "loose",
    );
    assert_eq!(loose.status, "ok", "{:?}", loose.status_detail);
    let loosened: Vec<&Warning> = loose.warnings.iter().filter(|w| w.code == "health_loosened").collect();
    assert_eq!(loosened.len(), 2, "{:?}", loose.warnings);
    assert_eq!(
        (loosened[0].subject.as_str(), loosened[0].value, loosened[0].threshold),
        ("health.limit_excess", 10.0, 0.05)
    );
    assert_eq!(
        (loosened[1].subject.as_str(), loosened[1].value, loosened[1].threshold),
        ("health.limit_time", 100.0, 0.05)
    );
    assert!(loosened[1].message.contains("health.limit_time") && loosened[1].message.contains("0.05"));
    assert!(has(&loose, "velocity_excess"));
    // The default is not loosened.
    let same =
        run_file("scenarios/ch2/table2.1-ibs.toml", &["duration=0.5", "health.tde_eigenvalue=2.0"], "same");
    assert!(same.warnings.is_empty(), "{:?}", same.warnings);

    // Bad values name the key and the value; no run starts.
    for (over, needles) in [
        ("health.limit_time=-1.0", vec!["health.limit_time", "-1"]),
        ("health.torque_chatter=nan", vec!["health.torque_chatter", "NaN"]),
        ("health.tde_eigenvalue=inf", vec!["health.tde_eigenvalue", "inf"]),
        ("health.qp_softened=-3", vec!["health.qp_softened", "-3"]),
        ("health.chatter=0.1", vec!["chatter"]),
        ("health.limit_excess=\"tight\"", vec!["limit_excess"]),
    ] {
        let e = err(SETPOINT, &[over]);
        for n in needles {
            assert!(e.contains(n), "--set {over}: '{n}' not in: {e}");
        }
    }
    let o = vec!["health.limit_time=-1.0".to_string()];
    assert!(matches!(parse_scenario(SETPOINT, &o, "t.toml"), Err(ExperimentError::Scenario { .. })));
}

#[test]
fn tde_inertia_is_one_key_for_every_tde_controller() {
    let model = ["controller.tde_inertia=\"model\"", "controller.model=\"exact\""];
    for file in [
        "ch2/table2.1-ibs",
        "ch2/table2.1-aismc",
        "ch2/table2.1-asmc",
        "ch3/s1-tdc",
        "ch3/s1-tsmc",
        "ch3/s1-impc",
        "ch4/rt1-himpc",
        "ch4/rt1-hiqp",
        "ch4/rt1-tdeosf",
    ] {
        let path = format!("scenarios/{file}.toml");
        let tag = file.replace('/', "-");
        let constant = run_file(&path, &["duration=0.5"], &format!("{tag}-c"));
        let explicit =
            run_file(&path, &["duration=0.5", "controller.tde_inertia=\"constant\""], &format!("{tag}-e"));
        assert_eq!(constant.rms, explicit.rms, "{file}: \"constant\" is the default");
        assert!(constant.diagnostic_options.is_empty(), "{file}: {:?}", constant.diagnostic_options);
        let exact = run_file(&path, &[&["duration=0.5"][..], &model[..]].concat(), &format!("{tag}-m"));
        assert_eq!(exact.controller, format!("{}+mhat_exact", constant.controller), "{file}");
        assert_eq!(exact.diagnostic_options.len(), 1, "{file}");
        assert!(exact.diagnostic_options[0].contains("not the dissertation's method"), "{file}");
        assert!(
            exact.ran_to_end() && exact.torque_finite && exact.max_torque_ratio <= 1.0,
            "{file}: {exact:?}"
        );
        assert_ne!(exact.rms, constant.rms, "{file}: M̂(q) changed nothing");
    }
    // IBS realises v with M̂(q) alone: ḡ drops out, so the ḡ = 0.05 that makes the TDE unstable
    // (IBS beyond its velocity limits) gives exactly the run of the dissertation's ḡ.
    let file = "scenarios/ch2/table2.1-ibs.toml";
    let unstable = ["duration=2.0", "controller.g_bar=0.05"];
    assert_eq!(run_file(file, &unstable, "inertia-bad").status, "limits_violated");
    let fixed = run_file(file, &[&unstable[..], &model[..]].concat(), "inertia-fixed");
    let reference = run_file(file, &[&["duration=2.0"][..], &model[..]].concat(), "inertia-ref");
    assert!(fixed.ran_to_end() && !has(&fixed, "tde_unstable"), "{:?}", codes(&fixed));
    assert_eq!(fixed.rms, reference.rms);
}

#[test]
fn tde_inertia_bad_values_name_the_key() {
    for (text, over, needles) in [
        (
            SETPOINT.replace("kind = \"pd\"\nkp = 100.0\nkd = 20.0", "kind = \"ibs\""),
            vec!["controller.tde_inertia=\"adaptive_magic\""],
            vec!["controller.tde_inertia", "adaptive_magic", "constant"],
        ),
        (
            SETPOINT.replace("kind = \"pd\"\nkp = 100.0\nkd = 20.0", "kind = \"ibs\""),
            vec!["controller.model=\"exact\""],
            vec!["controller.model", "tde_inertia"],
        ),
        (
            SETPOINT.replace("kind = \"pd\"\nkp = 100.0\nkd = 20.0", "kind = \"ibs\""),
            vec!["controller.tde_inertia=\"model\"", "controller.model=\"perfect\""],
            vec!["controller.model", "perfect"],
        ),
        (SETPOINT.to_string(), vec!["controller.tde_inertia=\"model\""], vec!["tde_inertia"]),
        (
            CARTESIAN.replace("kind = \"himpc\"", "kind = \"osf\""),
            vec!["controller.tde_inertia=\"model\""],
            vec!["controller.tde_inertia", "osf"],
        ),
    ] {
        let e = err(&text, &over);
        for n in needles {
            assert!(e.contains(n), "{over:?}: '{n}' not in: {e}");
        }
    }
}
