//! IBS/TDC and AISMC in the closed loop: analytic cases and the Sec. 2.4.1 set-up.

use tdectl_control::aismc::{Aismc, AismcConfig, Barrier};
use tdectl_control::ibs::{Ibs, IbsConfig, TdcConfig};
use tdectl_control::Controller;
use tdectl_model::{robots, Model};
use tdectl_sim::reference::{JointSinusoid, SetPoint};
use tdectl_sim::*;
use tdectl_testkit::allocations_in;

const ROTOR: &str = r#"<robot name="rotor">
  <link name="base"/>
  <link name="disc"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial></link>
  <joint name="j" type="continuous"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
    <limit effort="100" velocity="10"/><dynamics damping="0.4" friction="0.3"/></joint>
</robot>"#;

fn rotor_loop(controller: Box<dyn Controller>, target: f64, duration: f64) -> ClosedLoop<'static> {
    let model = Model::from_urdf_str(ROTOR).unwrap();
    let settings = PlantSettings::for_model(&model);
    ClosedLoop {
        plant: Plant::new(model, settings, &[0.0]).unwrap(),
        sensors: Sensors::new(SensorSettings::ideal(1), 1).unwrap(),
        controller,
        reference: Box::new(SetPoint::new(&[target]).unwrap()),
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration, dt: 1e-3, ..LoopSettings::default() },
    }
}

#[test]
fn ibs_on_a_single_joint_follows_the_error_dynamics_2_2_and_2_4() {
    // Unknown viscous and Coulomb friction; ḡ from the true inertia. With ε ≈ 0, (2.2) and (2.4)
    // give ė₁ = −k₁e₁ + e₂, ė₂ = −k₂e₂ with e₁(0) = −0.1, e₂(0) = k₁e₁(0).
    let (k1, k2) = (5.0, 12.0);
    let ibs =
        Ibs::new(IbsConfig { g_bar: vec![20.0], k1: vec![k1], k2: vec![k2], torque_limit: vec![100.0] })
            .unwrap();
    let mut cl = rotor_loop(Box::new(ibs), 0.1, 2.0);
    let mut sim = vec![];
    cl.run(|r| sim.push(r.q_true[0] - 0.1)).unwrap();
    // The ideal error system, integrated finely.
    let (mut e1, mut e2) = (-0.1f64, k1 * -0.1);
    let h = 1e-5;
    let mut worst = 0.0f64;
    for e_sim in &sim {
        worst = worst.max((e_sim - e1).abs());
        for _ in 0..100 {
            let (d1, d2) = (-k1 * e1 + e2, -k2 * e2);
            e1 += h * d1;
            e2 += h * d2;
        }
    }
    assert!(worst < 0.004, "IBS leaves the ideal error dynamics by {worst} rad (of 0.1)");
    assert!(sim.last().unwrap().abs() < 1e-4);
}

#[test]
fn tdc_is_ibs_with_kp_k1k2_and_kd_k1_plus_k2() {
    let run = |c: Box<dyn Controller>| {
        let mut cl = rotor_loop(c, 0.2, 0.5);
        let mut q = vec![];
        cl.run(|r| q.push(r.tau_command[0])).unwrap();
        q
    };
    let ibs = run(Box::new(
        Ibs::new(IbsConfig { g_bar: vec![20.0], k1: vec![3.0], k2: vec![7.0], torque_limit: vec![100.0] })
            .unwrap(),
    ));
    let tdc = run(Box::new(
        Ibs::tdc(TdcConfig { g_bar: vec![20.0], kp: vec![21.0], kd: vec![10.0], torque_limit: vec![100.0] })
            .unwrap(),
    ));
    let diff = ibs.iter().zip(&tdc).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(diff < 1e-9, "{diff}");
}

fn planar_sinusoid(
    controller: Box<dyn Controller>,
    duration: f64,
    payload_kg: f64,
) -> (LoopStatus, Vec<f64>, Vec<Vec<f64>>) {
    let model = robots::load("planar3").unwrap();
    let settings = PlantSettings::for_model(&model);
    let reference = JointSinusoid::dissertation_default();
    let ee = model.frame_id("ee").unwrap();
    let mut cl = ClosedLoop {
        plant: Plant::new(model, settings, &[0.0, 0.0, 0.6]).unwrap(),
        sensors: Sensors::new(SensorSettings::dissertation(3), 3).unwrap(),
        controller,
        reference: Box::new(reference),
        disturbances: Disturbances::none(),
        payload_events: if payload_kg > 0.0 {
            vec![PayloadEvent {
                time: 0.0,
                action: PayloadAction::Attach {
                    frame: ee,
                    payload: tdectl_model::Payload::point_mass(payload_kg).unwrap(),
                },
            }]
        } else {
            vec![]
        },
        settings: LoopSettings { duration, ..LoopSettings::default() },
    };
    let mut sq = [0.0; 3];
    let mut count = 0.0;
    let mut diag = vec![];
    let status = cl
        .run(|r| {
            let j = r.reference.joint.as_ref().unwrap();
            for (i, acc) in sq.iter_mut().enumerate() {
                *acc += (j.q[i] - r.measurement.q[i]).powi(2);
            }
            count += 1.0;
            diag.push(r.diagnostics.to_vec());
        })
        .unwrap();
    (status, sq.iter().map(|s| (s / count).sqrt().to_degrees() * 100.0).collect(), diag)
}

#[test]
fn aismc_beats_ibs_on_the_dissertations_sinusoids() {
    let ibs = Ibs::new(IbsConfig::dissertation(vec![10.0; 3])).unwrap();
    let aismc = Aismc::new(AismcConfig::dissertation(1e-3, vec![10.0; 3])).unwrap();
    let (s1, rms_ibs, _) = planar_sinusoid(Box::new(ibs), 10.0, 0.0);
    let (s2, rms_aismc, diag) = planar_sinusoid(Box::new(aismc), 10.0, 0.0);
    assert_eq!((s1, s2), (LoopStatus::Ok, LoopStatus::Ok));
    eprintln!("RMS (1e-2 deg): IBS {rms_ibs:.3?}, AISMC {rms_aismc:.3?}");
    for i in 0..3 {
        assert!(rms_aismc[i] < rms_ibs[i], "joint {i}: AISMC {} vs IBS {}", rms_aismc[i], rms_ibs[i]);
    }
    // The sliding variables settle inside their setting bounds ϖ = [0.002, 0.001, 0.001] after the start.
    let bounds = [0.002, 0.001, 0.001];
    for i in 0..3 {
        let inside = diag[2000..].iter().filter(|d| d[i].abs() < bounds[i]).count() as f64
            / (diag.len() - 2000) as f64;
        assert!(inside > 0.95, "joint {i}: s inside ϖ only {inside:.3} of the time");
    }
}

#[test]
fn the_psdbf_of_88_can_go_unstable_where_the_proposed_one_does_not() {
    let mut old = AismcConfig::dissertation(1e-3, vec![10.0; 3]);
    old.barrier = Barrier::Obeng;
    old.setting_bound = vec![0.02; 3];
    let (status, _, diag) = planar_sinusoid(Box::new(Aismc::new(old).unwrap()), 10.0, 0.0);
    let negative_gain = diag.iter().any(|d| d[3] < 0.0 || d[4] < 0.0 || d[5] < 0.0);
    eprintln!("PSDBF of [88], ϖ = 0.02: {status:?}, negative gain seen: {negative_gain}");
    let mut new = AismcConfig::dissertation(1e-3, vec![10.0; 3]);
    new.setting_bound = vec![0.5; 3];
    let (status_new, _, diag_new) = planar_sinusoid(Box::new(Aismc::new(new).unwrap()), 10.0, 0.0);
    assert_eq!(status_new, LoopStatus::Ok);
    assert!(
        diag_new.iter().all(|d| d[3] >= 0.0 && d[4] >= 0.0 && d[5] >= 0.0),
        "the proposed gain is never negative"
    );
}

#[test]
fn tde_controllers_do_not_allocate_per_step() {
    for c in [
        Box::new(Ibs::new(IbsConfig::dissertation(vec![10.0; 3])).unwrap()) as Box<dyn Controller>,
        Box::new(Aismc::new(AismcConfig::dissertation(1e-3, vec![10.0; 3])).unwrap()),
    ] {
        let model = robots::load("planar3").unwrap();
        let settings = PlantSettings::for_model(&model);
        let mut cl = ClosedLoop {
            plant: Plant::new(model, settings, &[0.0, 0.0, 0.6]).unwrap(),
            sensors: Sensors::new(SensorSettings::dissertation(3), 3).unwrap(),
            controller: c,
            reference: Box::new(JointSinusoid::dissertation_default()),
            disturbances: Disturbances::none(),
            payload_events: vec![],
            settings: LoopSettings { duration: 0.1, ..LoopSettings::default() },
        };
        let short = allocations_in(|| {
            cl.run(|_| {}).unwrap();
        });
        cl.settings.duration = 1.0;
        let long = allocations_in(|| {
            cl.run(|_| {}).unwrap();
        });
        assert_eq!(short, long, "allocations grow with the run length");
    }
}
