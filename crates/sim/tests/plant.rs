//! The plant: energy conservation, an analytic single-joint case, saturation, bad input, and no
//! allocation in a step.

use tdectl_model::{robots, Model, ModelError};
use tdectl_sim::{Friction, Plant, PlantSettings, SimError};
use tdectl_testkit::allocations_in;

fn frictionless(model: &Model) -> PlantSettings {
    PlantSettings { friction: Friction::none(model.nv()), ..PlantSettings::for_model(model) }
}

/// Energy drift over 10 s at 1 kHz, 10 RK4 sub-steps, no friction, no input.
fn energy_drift(name: &str, q0: &[f64], v0: &[f64]) -> (f64, f64) {
    let model = robots::load(name).unwrap();
    let settings = frictionless(&model);
    let mut plant = Plant::new(model, settings, q0).unwrap();
    plant.set_state(q0, v0).unwrap();
    let e0 = plant.energy().unwrap();
    let zero = vec![0.0; q0.len()];
    let mut worst = 0.0f64;
    let mut travelled = 0.0f64;
    for _ in 0..10_000 {
        plant.step(&zero, 1e-3).unwrap();
        worst = worst.max((plant.energy().unwrap() - e0).abs());
        travelled = travelled.max((plant.q()[0] - q0[0]).abs());
    }
    assert!((plant.time() - 10.0).abs() < 1e-9);
    eprintln!("{name}: E0 = {e0:.6} J, max |E − E0| = {worst:.3e} J, joint 1 moved up to {travelled:.2} rad");
    (worst / e0.abs(), travelled)
}

#[test]
fn energy_is_conserved_without_friction_and_input() {
    // planar3 is horizontal: all kinetic energy, the arm spinning and folding.
    let (rel, moved) = energy_drift("planar3", &[0.0, 0.5, -0.5], &[2.0, -3.0, 4.0]);
    assert!(rel < 1e-6, "planar3 relative drift {rel:e}");
    assert!(moved > 1.0, "the arm must actually move");
    // iiwa14 falling from RT4's start pose under gravity.
    let q0: Vec<f64> = [0.0, 60.0, 0.0, 60.0, 0.0, 0.0, 0.0].iter().map(|d: &f64| d.to_radians()).collect();
    let (rel, _) = energy_drift("iiwa14", &q0, &[0.0; 7]);
    assert!(rel < 1e-6, "iiwa14 relative drift {rel:e}");
    let (rel, _) = energy_drift("planar3_vertical", &[0.3, 0.5, -0.5], &[0.0; 3]);
    assert!(rel < 1e-6, "planar3_vertical relative drift {rel:e}");
}

const ROTOR: &str = r#"<robot name="rotor">
  <link name="base"/>
  <link name="disc"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05"/></inertial></link>
  <joint name="j" type="continuous"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
    <limit effort="3" velocity="10"/><dynamics damping="0.2" friction="0"/></joint>
</robot>"#;

#[test]
fn single_rotor_with_viscous_friction_follows_the_analytic_solution() {
    // I ω̇ = τ − b ω  ⇒  ω(t) = τ/b (1 − e^{−bt/I}),  θ(t) = τ/b (t − I/b (1 − e^{−bt/I})).
    let model = Model::from_urdf_str(ROTOR).unwrap();
    let settings = PlantSettings::for_model(&model);
    assert_eq!(settings.friction.viscous, [0.2]);
    let mut plant = Plant::new(model, settings, &[0.0]).unwrap();
    let (i, b, tau) = (0.05, 0.2, 1.5);
    for _ in 0..1000 {
        plant.step(&[tau], 1e-3).unwrap();
    }
    let t = plant.time();
    let omega = tau / b * (1.0 - (-b * t / i).exp());
    let theta = tau / b * (t - i / b * (1.0 - (-b * t / i).exp()));
    assert!((plant.v()[0] - omega).abs() < 1e-10, "ω = {} vs {omega}", plant.v()[0]);
    assert!((plant.q()[0] - theta).abs() < 1e-10, "θ = {} vs {theta}", plant.q()[0]);
}

#[test]
fn commands_beyond_the_effort_limit_are_saturated() {
    let model = Model::from_urdf_str(ROTOR).unwrap();
    let mut settings = PlantSettings::for_model(&model);
    settings.friction = Friction::none(1);
    let mut plant = Plant::new(model.clone(), settings.clone(), &[0.0]).unwrap();
    plant.step(&[50.0], 1e-3).unwrap();
    assert_eq!(plant.applied_torque(), [3.0]);
    // ω after one period = τ_limit·dt / I exactly (constant torque, no friction).
    assert!((plant.v()[0] - 3.0 * 1e-3 / 0.05).abs() < 1e-12);
    settings.saturate = false;
    let mut free = Plant::new(model, settings, &[0.0]).unwrap();
    free.step(&[50.0], 1e-3).unwrap();
    assert_eq!(free.applied_torque(), [50.0]);
}

/// Joints without Coulomb or Stribeck friction skip the smooth sign's tanh: the torque is still
/// the formula's to the bit, zeros' signs included.
#[test]
fn friction_without_a_coulomb_level_is_the_formula_to_the_bit() {
    let mut f = Friction::none(3);
    f.viscous = vec![0.0, 0.7, 2.5];
    f.coulomb = vec![0.0, 0.0, 1.5];
    f.stribeck = vec![0.0, 0.0, 0.3];
    let formula = |i: usize, v: f64| {
        let s = (v / f.coulomb_velocity).tanh();
        let stribeck = if f.stribeck[i] != 0.0 {
            f.stribeck[i] * (-(v / f.stribeck_velocity).powi(2)).exp()
        } else {
            0.0
        };
        f.viscous[i] * v + (f.coulomb[i] + stribeck) * s
    };
    let mut vs = vec![0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-3, -0.25, 7.0, -40.0, f64::MAX];
    let mut x = 0.123_f64;
    for _ in 0..2000 {
        x = (x * 3.7 + 0.31).fract();
        vs.push((x - 0.5) * 4.0);
    }
    for i in 0..3 {
        for &v in &vs {
            assert_eq!(f.torque(i, v).to_bits(), formula(i, v).to_bits(), "joint {i}, v = {v:e}");
        }
    }
}

#[test]
fn coulomb_friction_opposes_motion() {
    let model = robots::load("planar3").unwrap();
    let settings = PlantSettings::for_model(&model);
    let mut plant = Plant::new(model, settings, &[0.0; 3]).unwrap();
    plant.set_state(&[0.0; 3], &[1.0, 0.0, 0.0]).unwrap();
    for _ in 0..2000 {
        plant.step(&[0.0; 3], 1e-3).unwrap();
    }
    // With viscous and Coulomb friction and no input the arm comes to rest.
    assert!(plant.v().iter().all(|v| v.abs() < 1e-3), "{:?}", plant.v());
}

#[test]
fn bad_input_is_an_error_naming_the_field() {
    let model = robots::load("planar3").unwrap();
    let ok = PlantSettings::for_model(&model);
    let e = Plant::new(model.clone(), PlantSettings { substeps: 0, ..ok.clone() }, &[0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("substeps"), "{e}");
    let mut f = ok.friction.clone();
    f.viscous[1] = -1.0;
    let e = Plant::new(model.clone(), PlantSettings { friction: f, ..ok.clone() }, &[0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("friction.viscous") && e.to_string().contains("-1"), "{e}");
    let mut f = ok.friction.clone();
    f.coulomb_velocity = 0.0;
    assert!(Plant::new(model.clone(), PlantSettings { friction: f, ..ok.clone() }, &[0.0; 3]).is_err());
    let e = Plant::new(model.clone(), ok.clone(), &[0.0; 2]).unwrap_err();
    assert!(
        matches!(e, SimError::Model(ModelError::Dimension { field: "q0", expected: 3, found: 2 })),
        "{e:?}"
    );
    let mut plant = Plant::new(model, ok, &[0.0; 3]).unwrap();
    let e = plant.step(&[0.0, f64::NAN, 0.0], 1e-3).unwrap_err();
    assert!(matches!(e, SimError::Model(ModelError::NonFinite { field: "tau", index: 1, .. })), "{e:?}");
    for dt in [0.0, -1e-3, f64::INFINITY] {
        let e = plant.step(&[0.0; 3], dt).unwrap_err();
        assert!(e.to_string().contains("dt"), "{e}");
    }
    assert!(plant.set_state(&[0.0; 3], &[0.0; 4]).is_err());
    assert_eq!(plant.time(), 0.0, "rejected steps do not advance time");
}

#[test]
fn a_step_does_not_allocate() {
    for name in ["planar3", "iiwa14"] {
        let model = robots::load(name).unwrap();
        let n = model.nv();
        let settings = PlantSettings::for_model(&model);
        let mut plant = Plant::new(model, settings, &vec![0.1; n]).unwrap();
        let tau = vec![0.5; n];
        plant.step(&tau, 1e-3).unwrap();
        let count = allocations_in(|| {
            for _ in 0..100 {
                plant.step(&tau, 1e-3).unwrap();
            }
        });
        assert_eq!(count, 0, "{name}: allocation in Plant::step");
    }
}
