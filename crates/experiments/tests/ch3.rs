//! Chapter 3 from the scenario files, shortened to 6 s (one period and a bit of the sinusoids):
//! what the dissertation claims of IMPC, checked loosely enough to survive a retuning of the
//! plant but not a broken controller.

use std::path::PathBuf;
use tdectl_experiments::*;

fn run(file: &str, overrides: &[&str]) -> Summary {
    run_expecting(file, overrides, "ok")
}

fn run_expecting(file: &str, overrides: &[&str], status: &str) -> Summary {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut o: Vec<String> = vec!["duration=6.0".into()];
    o.extend(overrides.iter().map(|s| s.to_string()));
    let loaded = load_scenario(&root.join(file), &o).unwrap();
    let dir = std::env::temp_dir().join(format!("tdectl-ch3-{}-{}", std::process::id(), loaded.name));
    let s = run_scenario(&loaded, &RunOptions::new(&dir, false)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(s.status, status, "{file}: {:?}", s.status_detail);
    s
}

#[test]
fn scenario_1_impc_has_a_far_lower_cost_than_tdc_and_tsmc() {
    let impc = run("scenarios/ch3/s1-impc.toml", &[]);
    let tdc = run("scenarios/ch3/s1-tdc.toml", &[]);
    let tsmc = run("scenarios/ch3/s1-tsmc.toml", &[]);
    let (ci, ct, cs) = (impc.cost.joint.unwrap(), tdc.cost.joint.unwrap(), tsmc.cost.joint.unwrap());
    eprintln!(
        "cost (3.63): impc {ci:.3}, tdc {ct:.3}, tsmc {cs:.3}; rms impc {:?} tdc {:?}",
        impc.rms, tdc.rms
    );
    // Table 3.2 / Sec. 3.4.2: 3.37 against 16.25 and 16.12; the torque increments dominate.
    assert!(ci < 0.2 * ct && ci < 0.2 * cs);
    assert!(impc.cost.joint_input.unwrap() < 0.1 * tdc.cost.joint_input.unwrap());
    // Tracking within a few 10⁻² deg on every joint.
    for (i, e) in impc.rms.iter().enumerate() {
        assert!(e.to_degrees() < 0.15, "joint {i}: {} deg", e.to_degrees());
    }
    let qp = impc.qp.unwrap();
    assert_eq!((qp.softened_steps, qp.fallback_steps), (0, 0));
    assert_eq!(impc.violations.torque.max_excess, 0.0);
}

#[test]
fn tightened_limits_hold_torque_exactly_and_states_nearly() {
    // Scenario 2: 2 N·m. Scenario 3: 1.1 rad. Scenario 4: 0.8 rad/s. Scenario 5: both 2 and 3.
    // Scenario 4's joint 3 rides its velocity limit and is beyond it (by 2 %) for longer than the
    // 50 ms the health check tolerates: limits_violated, naming the joint.
    for (file, position, velocity, torque, status) in [
        ("scenarios/ch3/s2-impc.toml", 2.0, 2.0, 2.0, "ok"),
        ("scenarios/ch3/s3-impc.toml", 1.1, 2.0, 4.0, "ok"),
        ("scenarios/ch3/s4-impc.toml", 2.0, 0.8, 4.0, "limits_violated"),
        ("scenarios/ch3/s5-impc.toml", 1.1, 2.0, 2.0, "ok"),
    ] {
        let s = run_expecting(file, &[], status);
        if status != "ok" {
            let detail = s.status_detail.as_deref().unwrap_or_default();
            assert!(detail.starts_with("joint 2 velocity"), "{file}: {detail}");
        }
        let v = &s.violations;
        eprintln!(
            "{file}: rms {:?}; excess q {:.2e} q̇ {:.2e} τ {:.2e}",
            s.rms, v.position.max_excess, v.velocity.max_excess, v.torque.max_excess
        );
        assert_eq!(v.torque.max_excess, 0.0, "{file}: torque limit {torque} never exceeded");
        // "Slightly violated" at most (Sec. 3.4.2): 1 % of the limit.
        assert!(v.position.max_excess <= 0.01 * position, "{file}");
        assert!(v.velocity.max_excess <= 0.05 * velocity, "{file}");
    }
}

#[test]
fn a_longer_horizon_does_not_track_worse() {
    // Scenario 6 on Scenario 3: joint 3 runs into its position limit, joints 1 and 2 do not.
    let short = run("scenarios/ch3/s3-impc.toml", &["controller.horizon=8"]);
    let long = run("scenarios/ch3/s3-impc.toml", &["controller.horizon=15"]);
    eprintln!("rms N=8 {:?}, N=15 {:?}", short.rms, long.rms);
    for i in 0..3 {
        assert!(long.rms[i] <= 1.05 * short.rms[i], "joint {i}");
    }
}
