//! HIMPC in closed loop and step by step: the priority equalities (4.33g) hold in the solved
//! plans, HIQP is HIMPC with N = 1, a step allocates nothing, RT1 and RT3 (straight arm) are
//! tracked within the torque limits, and the singular start of RT4 is passed on levels 1–2.

use tdectl_control::himpc::{Himpc, HimpcConfig};
use tdectl_control::task::Tasks;
use tdectl_control::{Controller, Measurement, ReferenceSample};
use tdectl_model::{robots, Model};
use tdectl_sim::reference::{Reference, Rt1, Rt2, Rt3, Rt4, Rt4Params};
use tdectl_sim::*;
use tdectl_testkit::allocations_in;

const TS: f64 = 1e-3;

fn planar_config(model: &Model, template: &ReferenceSample) -> HimpcConfig {
    let tasks = Tasks::from_reference(model, template, &[200.0, 50.0], &[10.0, 5.0]).unwrap();
    HimpcConfig::dissertation(
        tasks,
        vec![0.033; 3],
        TS,
        vec![4.0; 3],
        model.position_limits().collect(),
        model.velocity_limits().collect(),
    )
}

/// The sample with its preview, as the closed loop fills it.
fn sample(r: &dyn Reference, t: f64, n: usize) -> ReferenceSample {
    let mut s = r.template();
    r.sample(t, &mut s);
    s.preview = (1..=n)
        .map(|i| {
            let mut p = r.template();
            r.sample(t + i as f64 * TS, &mut p);
            p
        })
        .collect();
    s
}

fn measurement(q: &[f64], v: &[f64], a: &[f64], tau: &[f64]) -> Measurement {
    let mut m = Measurement::zeros(q.len());
    m.q.copy_from_slice(q);
    m.v.copy_from_slice(v);
    m.a.copy_from_slice(a);
    m.tau_prev.copy_from_slice(tau);
    m
}

#[test]
fn lower_levels_never_change_a_higher_levels_predicted_task_acceleration() {
    // RT2 makes the levels conflict; states along a made-up path activate limits now and then.
    let model = robots::load("planar3").unwrap();
    let rt2 = Rt2::new().unwrap();
    let mut c = Himpc::new(planar_config(&model, &rt2.template())).unwrap();
    let (mut worst, mut moved) = (0.0f64, 0.0f64);
    for k in 0..400 {
        let t = 1.5 + k as f64 * 0.01;
        let q = [0.3 * t.sin(), 1.5 + 0.2 * (2.0 * t).cos(), -1.5 + 0.3 * t.sin()];
        let v = [0.5 * t.cos(), -0.4 * (2.0 * t).sin(), 0.9 * t.cos()];
        let m = measurement(&q, &v, &[1.0, -2.0, 0.5], &[1.0, -0.5, 0.3]);
        c.step(&m, &sample(&rt2, t, 5)).unwrap();
        let g = c.input_matrix().clone();
        let (u1, u2) = (c.level_plan(0).clone(), c.level_plan(1).clone());
        // Level 1's rows are 0 and 1 (ee x, y): G₁ U*₂,j = G₁ U*₁,j at every step j.
        for j in 0..5 {
            for row in 0..2 {
                let a: f64 = (0..3).map(|i| g[(row, i)] * u1[j * 3 + i]).sum();
                let b: f64 = (0..3).map(|i| g[(row, i)] * u2[j * 3 + i]).sum();
                worst = worst.max((a - b).abs() / (1.0 + a.abs()));
            }
        }
        moved = moved.max((&u1 - &u2).amax());
    }
    assert!(worst < 1e-8, "level 2 changed level 1's predicted acceleration by {worst:e}");
    assert!(moved > 1e-3, "level 2 did change the torques ({moved})");
}

#[test]
fn hiqp_is_himpc_with_one_step() {
    let model = robots::load("planar3").unwrap();
    let rt1 = Rt1::new().unwrap();
    let mut hiqp = Himpc::new(planar_config(&model, &rt1.template()).hiqp()).unwrap();
    let mut one = Himpc::new(HimpcConfig { horizon: 1, ..planar_config(&model, &rt1.template()) }).unwrap();
    assert_eq!((hiqp.name(), hiqp.preview()), ("hiqp", 1));
    for k in 0..50 {
        let t = k as f64 * 0.02;
        let q = [0.01 * t, 1.57 - 0.02 * t, -1.57 + 0.01 * t];
        let m = measurement(&q, &[0.1, -0.05, 0.02], &[0.5, 0.1, -0.2], &[0.2, 0.1, 0.0]);
        let a = hiqp.step(&m, &sample(&rt1, t, 1)).unwrap().clone();
        let b = one.step(&m, &sample(&rt1, t, 1)).unwrap().clone();
        assert_eq!(a, b);
    }
}

fn planar_run(
    reference: Box<dyn Reference>,
    q0: &[f64],
    hiqp: bool,
    seconds: f64,
) -> (LoopStatus, [f64; 2], f64) {
    let model = robots::load("planar3").unwrap();
    let mut cfg = planar_config(&model, &reference.template());
    if hiqp {
        cfg = cfg.hiqp();
    }
    let mut cl = ClosedLoop {
        plant: Plant::new(model.clone(), PlantSettings::for_model(&model), q0).unwrap(),
        sensors: Sensors::new(SensorSettings::dissertation(3), 3).unwrap(),
        controller: Box::new(Himpc::new(cfg).unwrap()),
        reference,
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration: seconds, ..LoopSettings::default() },
    };
    let (mut sq, mut count, mut max_tau) = ([0.0; 2], 0usize, 0.0f64);
    let mut kin = tdectl_model::Data::new(&model);
    let ee = model.frame_id("ee").unwrap();
    let status = cl
        .run(|r| {
            tdectl_model::forward_kinematics(&model, &mut kin, r.q_true).unwrap();
            let p = tdectl_model::frame_placement(&model, &kin, ee).unwrap().translation;
            for (c, s) in sq.iter_mut().enumerate() {
                *s += (p[c] - r.reference.tasks[0].x[c]).powi(2);
            }
            count += 1;
            max_tau = r.tau_command.iter().fold(max_tau, |m, t| m.max(t.abs()));
        })
        .unwrap();
    (status, sq.map(|s| (s / count as f64).sqrt()), max_tau)
}

#[test]
fn rt1_is_tracked_and_rt3_passes_the_straight_arm() {
    let d = std::f64::consts::FRAC_PI_2;
    for hiqp in [false, true] {
        let (st, rms, tau) = planar_run(Box::new(Rt1::new().unwrap()), &[0.0, d, -d], hiqp, 4.0);
        eprintln!("RT1 (hiqp {hiqp}): {st:?}, ee RMS {rms:?} m, max |τ| {tau:.2}");
        assert_eq!(st, LoopStatus::Ok);
        assert!(rms[0] < 5e-4 && rms[1] < 5e-4 && tau <= 4.0);
    }
    // RT3 starts at the kinematic singularity q = 0 and returns to it at 8 s.
    let (st, rms, tau) = planar_run(Box::new(Rt3::new().unwrap()), &[0.0; 3], false, 9.0);
    eprintln!("RT3: {st:?}, ee RMS {rms:?} m, max |τ| {tau:.2}");
    assert_eq!(st, LoopStatus::Ok);
    assert!(rms[0] < 2e-3 && rms[1] < 2e-3 && tau <= 4.0);
}

#[test]
fn a_step_allocates_nothing_on_iiwa14_with_three_levels() {
    let model = robots::load("iiwa14").unwrap();
    let rt4 = Rt4::new().unwrap();
    let tasks =
        Tasks::from_reference(&model, &rt4.template(), &[200.0, 50.0, 50.0], &[10.0, 5.0, 5.0]).unwrap();
    let cfg = HimpcConfig::dissertation(
        tasks,
        vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003],
        TS,
        model.effort_limits().collect(),
        model.position_limits().collect(),
        model.velocity_limits().collect(),
    );
    let q0 = Rt4Params::default().q0;
    let samples: Vec<ReferenceSample> = (0..100).map(|k| sample(&rt4, k as f64 * TS, 5)).collect();
    let m = measurement(&q0, &[0.01; 7], &[0.1; 7], &[0.0, -60.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
    // The dissertation's HIMPC, and with the joint damping of every level (ours).
    let margin = Some(tdectl_control::margin::TdeMarginConfig { factor: 2.0, window: 100 });
    for (joint_damping, tde_margin) in [
        (None, None),
        (Some(tdectl_control::himpc::JointDamping { kv: 10.0, weight: 0.1, first_level: 1 }), margin),
    ] {
        let mut c = Himpc::new(HimpcConfig { joint_damping, tde_margin, ..cfg.clone() }).unwrap();
        c.step(&m, &samples[0]).unwrap();
        let mut diag = vec![0.0; c.diagnostic_names().len()];
        let n = allocations_in(|| {
            for s in &samples {
                let tau = c.step(&m, s).unwrap();
                assert!(tau.iter().all(|t| t.is_finite()));
                c.diagnostics(&mut diag);
            }
        });
        assert_eq!(n, 0, "joint damping {joint_damping:?}");
        // Levels 2 and 3 in the null-space form of (4.33g), level 1 in the full one.
        assert!(!c.level_in_null_space(0) && c.level_in_null_space(1) && c.level_in_null_space(2));
    }
}

#[test]
fn bad_inputs_are_named() {
    let model = robots::load("planar3").unwrap();
    let rt1 = Rt1::new().unwrap();
    let base = planar_config(&model, &rt1.template());
    let err = |cfg: HimpcConfig| Himpc::new(cfg).unwrap_err().to_string();
    assert!(err(HimpcConfig { horizon: 0, ..base.clone() }).contains("horizon = 0"));
    assert!(err(HimpcConfig { m_bar: vec![0.033, 0.0, 0.033], ..base.clone() }).contains("m_bar[1] = 0"));
    assert!(err(HimpcConfig { task_weight: vec![200.0], ..base.clone() }).contains("task_weight"));
    assert!(
        err(HimpcConfig { input_weight: vec![10.0, -1.0], ..base.clone() }).contains("input_weight[1] = -1")
    );
    assert!(err(HimpcConfig { velocity_limit: vec![1.0, 1.0, 0.0], ..base.clone() })
        .contains("velocity_limit[2]"));
    assert!(err(HimpcConfig { null_damping: Some(-1.0), ..base.clone() }).contains("null_damping"));
    let mut c = Himpc::new(base).unwrap();
    let mut m = measurement(&[0.0, 1.5, -1.5], &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    m.q[0] = f64::NAN;
    assert!(c.step(&m, &sample(&rt1, 0.0, 5)).unwrap_err().to_string().contains("measurement.q"));
    let m = measurement(&[0.0, 1.5, -1.5], &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    let joint_only = ReferenceSample::joint(0.0, tdectl_control::JointTarget::zeros(3));
    assert!(c.step(&m, &joint_only).is_err());
}
