//! TDE tuning: the q̈ noise of the sensor chain, the suggested M̄ (in (0, 2) with the margin it
//! states, within the budget) and the controllers' defaults on a robot that is not planar3:
//! every kind builds on 7 joints with an empty `[controller]`, on a URDF robot a TDE
//! controller takes the suggestion, and a task reference is sampled along its kinematic path.

use tdectl_experiments::tde_tuning::{
    qdd_noise_std, scenario_samples, tde_tuning, DEFAULT_NOISE_BUDGET, NEAR_START_SAMPLES, QDD_NOISE_FLOOR,
};
use tdectl_experiments::{check_scenario, load_scenario};
use tdectl_sim::{Differentiation, SensorSettings};

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const SINUSOID7: &str = "duration = 0.5\n[reference]\nkind = \"joint_sinusoid\"\n\
    center = [0.0, 0.8, 0.0, 1.0, 0.0, 0.5, 0.0]\namplitude = [0.2, 0.1, 0.2, 0.1, 0.2, 0.2, 0.2]\n";

#[test]
fn qdd_noise_of_the_backward_double_difference_and_the_floor() {
    let step = 1.25e-3_f64.to_radians();
    let sigma = qdd_noise_std(&SensorSettings::dissertation(2), 1e-3).unwrap();
    let expect = step / (2f64.sqrt() * 1e-6);
    assert!((sigma[0] - expect).abs() < 1e-9 * expect && (sigma[0] - 15.43).abs() < 0.01, "{sigma:?}");
    let filtered = SensorSettings {
        differentiation: Differentiation::LowPass { cutoff_hz: 50.0 },
        ..SensorSettings::dissertation(1)
    };
    assert!(qdd_noise_std(&filtered, 1e-3).unwrap()[0] < sigma[0]);
    assert_eq!(qdd_noise_std(&SensorSettings::ideal(1), 1e-3).unwrap(), vec![QDD_NOISE_FLOOR]);
}

#[test]
fn every_kind_builds_on_seven_joints_and_a_urdf_robot_takes_the_suggestion() {
    let dir = std::env::temp_dir().join(format!("tdectl-exp-tde-{}", std::process::id()));
    for kind in ["ibs", "tdc", "aismc", "asmc", "tsmc", "impc", "abs", "computed_torque"] {
        let f = write(
            &dir,
            "iiwa.toml",
            &format!("robot = \"iiwa14\"\n{SINUSOID7}[controller]\nkind = \"{kind}\"\n"),
        );
        check_scenario(&load_scenario(&f, &[]).unwrap()).unwrap_or_else(|e| panic!("{kind}: {e}"));
    }
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/iiwa14.urdf"), dir.join("arm.urdf"))
        .unwrap();
    let f =
        write(&dir, "arm.toml", &format!("robot = \"arm.urdf\"\n{SINUSOID7}[controller]\nkind = \"ibs\"\n"));
    let loaded = load_scenario(&f, &[]).unwrap();
    check_scenario(&loaded).unwrap();
    let t = tde_tuning(&loaded, None, 50, DEFAULT_NOISE_BUDGET).unwrap();
    // The controller's own M̄ (through ḡ = M̄⁻¹) is the suggestion over the reference's
    // configurations.
    let own = t.m_bar_given.clone().unwrap();
    let plain = tde_tuning(&loaded, None, 0, DEFAULT_NOISE_BUDGET).unwrap();
    for (a, b) in own.iter().zip(&plain.suggested.m_bar) {
        assert!((a - b).abs() < 1e-14 * b, "{own:?} vs {:?}", plain.suggested.m_bar);
    }
    let c = &t.suggested.condition;
    assert!(c.holds && c.eigenvalue_min > 0.0 && c.eigenvalue_max < 2.0);
    assert!((c.margin - c.margin_low.min(c.margin_high)).abs() < 1e-15);
    for i in 0..7 {
        assert!(t.suggested.torque_noise[i] <= DEFAULT_NOISE_BUDGET * t.torque_limit[i] * (1.0 + 1e-9));
    }
    // A given g_bar is the controller's, not the suggestion.
    let g = load_scenario(&f, &["controller.g_bar=[1, 2, 3, 4, 5, 6, 7]".into()]).unwrap();
    assert_eq!(tde_tuning(&g, None, 0, 0.05).unwrap().m_bar_given.unwrap()[1], 0.5);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_task_reference_is_sampled_along_its_kinematic_path() {
    // The Panda's three levels: the TCP circle and orientation leave the elbow self-motion, on
    // which the posture task swings joint 1 by ±0.2 rad; 10 s every 20 ms plus t = 0.
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/panda/himpc-tasks.toml");
    let loaded = load_scenario(std::path::Path::new(f), &[]).unwrap();
    let samples = scenario_samples(&loaded, 0).unwrap();
    assert_eq!(samples.reference, "task_reference");
    assert_eq!((samples.path, samples.near_start, samples.random), (501, NEAR_START_SAMPLES, 0));
    assert_eq!(samples.configurations.len(), 501 + NEAR_START_SAMPLES);
    assert!((samples.path_interval.unwrap() - 0.02).abs() < 1e-12);
    assert!(samples.description.contains("kinematic path"), "{}", samples.description);
    let q0 = loaded.scenario.initial_q.clone().unwrap();
    assert_eq!(samples.configurations[0], q0);
    let path = &samples.configurations[..samples.path];
    let swing = path.iter().map(|q| (q[0] - q0[0]).abs()).fold(0.0, f64::max);
    assert!(swing > 0.15 && swing < 0.2 + 1e-3, "joint 1 moves {swing} rad along the path");
    // The suggestion holds over these samples, and the start-only samples' suggestion does not:
    // along the path its eigenvalues leave (0, 2).
    let t = tde_tuning(&loaded, Some(vec![0.16, 0.28, 0.25, 0.28, 0.031, 0.031, 0.0065]), 0, 0.05).unwrap();
    assert_eq!(t.samples.count, samples.configurations.len());
    let c = &t.suggested.condition;
    assert!(c.holds && c.margin > 0.05, "{c:?}");
    let old = t.condition_given.unwrap();
    assert!(!old.holds && old.eigenvalue_max > 2.0, "{old:?}");
    assert!(t.suggested.method.contains("kinematic path"), "{}", t.suggested.method);
}
