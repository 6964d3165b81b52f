//! Identities the dynamics must satisfy, checked independently of the Pinocchio fixtures:
//! Ṁ − 2C skew-symmetric (Ṁ by finite differences), C q̇ + g = h, ½ q̇ᵀMq̇ = kinetic energy,
//! ∂V/∂q = g, ABA = Cholesky solve of M, payload attach/detach.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use tdectl_model::spatial::Inertia;
use tdectl_model::*;

fn models() -> Vec<(&'static str, Model)> {
    let tree = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tree.urdf");
    vec![
        ("planar3", robots::load("planar3").unwrap()),
        ("planar3_vertical", robots::load("planar3_vertical").unwrap()),
        ("iiwa14", robots::load("iiwa14").unwrap()),
        ("tree", Model::from_urdf_file(tree).unwrap()),
    ]
}

/// A random state inside the position and velocity limits (±π, ±2 where unlimited).
fn random_state(model: &Model, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut q = Vec::new();
    let mut v = Vec::new();
    let mut a = Vec::new();
    for j in model.joints() {
        let (lo, hi) = (j.limits.lower.max(-3.0), j.limits.upper.min(3.0));
        q.push(rng.gen_range(lo..=hi));
        let vl = j.limits.velocity.min(2.0);
        v.push(rng.gen_range(-vl..=vl));
        a.push(rng.gen_range(-5.0..=5.0));
    }
    (q, v, a)
}

fn mass_matrix(model: &Model, data: &mut Data, q: &[f64]) -> DMatrix<f64> {
    crba(model, data, q).unwrap().clone()
}

#[test]
fn mdot_minus_two_c_is_skew_symmetric() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (name, model) in models() {
        let mut data = Data::new(&model);
        for _ in 0..30 {
            let (q, v, _) = random_state(&model, &mut rng);
            let eps = 1e-6;
            let qp: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q + eps * v).collect();
            let qm: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q - eps * v).collect();
            let mdot =
                (mass_matrix(&model, &mut data, &qp) - mass_matrix(&model, &mut data, &qm)) / (2.0 * eps);
            let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap().clone();
            let n = mdot - &c * 2.0;
            let asym = (&n + n.transpose()).abs().max();
            assert!(asym < 1e-7 * (1.0 + c.abs().max()), "{name}: Ṁ − 2C not skew ({asym:e})");
        }
    }
}

#[test]
fn coriolis_times_velocity_plus_gravity_is_nonlinear_effects() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for (name, model) in models() {
        let mut data = Data::new(&model);
        for _ in 0..30 {
            let (q, v, _) = random_state(&model, &mut rng);
            let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap().clone();
            let g = gravity_torque(&model, &mut data, &q).unwrap().clone();
            let h = nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
            let err = (c * DVector::from_column_slice(&v) + g - &h).abs().max();
            assert!(err < 1e-12 * (1.0 + h.abs().max()), "{name}: C q̇ + g ≠ h ({err:e})");
        }
    }
}

#[test]
fn kinetic_energy_is_half_qdot_m_qdot_and_gravity_is_potential_gradient() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for (name, model) in models() {
        let mut data = Data::new(&model);
        for _ in 0..20 {
            let (q, v, _) = random_state(&model, &mut rng);
            let m = mass_matrix(&model, &mut data, &q);
            let vv = DVector::from_column_slice(&v);
            let ke = 0.5 * vv.dot(&(&m * &vv));
            let ke2 = kinetic_energy(&model, &mut data, &q, &v).unwrap();
            assert!((ke - ke2).abs() < 1e-12 * (1.0 + ke), "{name}: kinetic energy {ke2} vs {ke}");
            let g = gravity_torque(&model, &mut data, &q).unwrap().clone();
            for k in 0..model.nv() {
                let eps = 1e-6;
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += eps;
                qm[k] -= eps;
                let dv = (potential_energy(&model, &mut data, &qp).unwrap()
                    - potential_energy(&model, &mut data, &qm).unwrap())
                    / (2.0 * eps);
                assert!(
                    (dv - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()),
                    "{name}: ∂V/∂q{k} = {dv} vs g = {}",
                    g[k]
                );
            }
        }
    }
}

#[test]
fn aba_equals_cholesky_solve_and_inverts_rnea() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for (name, model) in models() {
        let mut data = Data::new(&model);
        for _ in 0..30 {
            let (q, v, a) = random_state(&model, &mut rng);
            let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
            let qdd = aba(&model, &mut data, &q, &v, tau.as_slice()).unwrap().clone();
            let err = (&qdd - DVector::from_column_slice(&a)).abs().max();
            assert!(err < 1e-9, "{name}: ABA(RNEA(a)) ≠ a ({err:e})");
            let m = mass_matrix(&model, &mut data, &q);
            let h = nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
            let chol = m.clone().cholesky().expect("M is positive definite");
            let qdd2 = chol.solve(&(&tau - h));
            assert!((&qdd - qdd2).abs().max() < 1e-9, "{name}: ABA ≠ M⁻¹(τ − h)");
            assert!((&m - m.transpose()).abs().max() == 0.0, "{name}: M not exactly symmetric");
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_the_frame_pose() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (name, model) in models() {
        let frame = model.frame_id(robots::tool_frame(name).unwrap_or("tool")).unwrap();
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let (q, _, _) = random_state(&model, &mut rng);
            let j = frame_jacobian(&model, &mut data, &q, frame).unwrap().clone();
            for k in 0..model.nv() {
                let eps = 1e-6;
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += eps;
                qm[k] -= eps;
                forward_kinematics(&model, &mut data, &qp).unwrap();
                let pp = frame_placement(&model, &data, frame).unwrap();
                forward_kinematics(&model, &mut data, &qm).unwrap();
                let pm = frame_placement(&model, &data, frame).unwrap();
                let dp = (pp.translation - pm.translation) / (2.0 * eps);
                // Angular velocity from Ṙ Rᵀ = [ω]×.
                let w = (pp.rotation - pm.rotation) / (2.0 * eps) * pp.rotation.transpose();
                let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                for r in 0..3 {
                    assert!((j[(r, k)] - dp[r]).abs() < 1e-6, "{name}: J linear ({r},{k})");
                    assert!((j[(r + 3, k)] - omega[r]).abs() < 1e-6, "{name}: J angular ({r},{k})");
                }
            }
        }
    }
}

#[test]
fn payload_attach_and_detach_restore_the_model_exactly() {
    let mut model = robots::load("iiwa14").unwrap();
    let original: Vec<Inertia> = (0..model.nv()).map(|i| *model.body_inertia(i)).collect();
    let tcp = model.frame_id("tcp").unwrap();
    let base = model.frame_id("base").unwrap();
    let mut data = Data::new(&model);
    let q = [0.1, 0.6, -0.2, 1.0, 0.3, -0.4, 0.2];
    let g0 = gravity_torque(&model, &mut data, &q).unwrap().clone();
    let jlin = frame_jacobian(&model, &mut data, &q, tcp).unwrap().fixed_rows::<3>(0).into_owned();
    let point = model.attach_payload(tcp, Payload::point_mass(1.5).unwrap()).unwrap();
    let g1 = gravity_torque(&model, &mut data, &q).unwrap().clone();
    // A point mass m at the tool adds ∂(−m gᵀp)/∂q = −m J_linᵀ g.
    let expected = &g0 - jlin.transpose() * model.gravity() * 1.5;
    assert!((&g1 - expected).abs().max() < 1e-12, "Δg = {:?}", (&g1 - &g0).as_slice());
    model.detach_payload(point).unwrap();
    let p = Payload::new(1.5, Vector3::new(0.0, 0.01, 0.05), Matrix3::from_diagonal_element(0.002)).unwrap();
    let id = model.attach_payload(tcp, p).unwrap();
    let on_base = model.attach_payload(base, Payload::point_mass(10.0).unwrap()).unwrap();
    assert_eq!(model.payloads().count(), 2);
    assert_eq!(model.detach_payload(id).unwrap(), p);
    model.detach_payload(on_base).unwrap();
    for (i, inertia) in original.iter().enumerate() {
        assert_eq!(model.body_inertia(i), inertia, "body {i} not restored exactly");
    }
    let g2 = gravity_torque(&model, &mut data, &q).unwrap().clone();
    assert_eq!(g0, g2);
}

#[test]
fn point_payload_equals_a_link_with_that_mass() {
    // The payload path and the URDF path must give the same dynamics.
    let urdf = robots::PLANAR3_URDF.replace(
        "<link name=\"ee\"/>",
        "<link name=\"ee\"><inertial><mass value=\"0.5\"/>\
         <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>",
    );
    assert_ne!(urdf, robots::PLANAR3_URDF, "the ee link element was found");
    let with_link = Model::from_urdf_str(&urdf).unwrap();
    let mut with_payload = robots::load("planar3").unwrap();
    let ee = with_payload.frame_id("ee").unwrap();
    with_payload.attach_payload(ee, Payload::point_mass(0.5).unwrap()).unwrap();
    let q = [0.3, -1.0, 0.7];
    let m1 = mass_matrix(&with_link, &mut Data::new(&with_link), &q);
    let m2 = mass_matrix(&with_payload, &mut Data::new(&with_payload), &q);
    assert!((m1 - m2).abs().max() < 1e-15);
}

#[test]
fn gravity_is_configurable() {
    let mut model = robots::load("planar3").unwrap();
    let mut data = Data::new(&model);
    let q = [0.0, 0.0, 0.0];
    assert_eq!(gravity_torque(&model, &mut data, &q).unwrap().abs().max(), 0.0, "horizontal arm");
    // Gravity along −y, in the plane of motion: the stretched arm at q = 0 feels m·g·x torques.
    model.set_gravity(Vector3::new(0.0, -9.81, 0.0)).unwrap();
    let g = gravity_torque(&model, &mut data, &q).unwrap().clone();
    let expect_j3 = 0.5 * 9.81 * 0.15;
    assert!((g[2] - expect_j3).abs() < 1e-12, "g3 = {} vs {expect_j3}", g[2]);
    let expect_j1 = 9.81 * (1.0 * 0.15 + 0.8 * 0.45 + 0.5 * 0.75);
    assert!((g[0] - expect_j1).abs() < 1e-12, "g1 = {} vs {expect_j1}", g[0]);
}

#[test]
fn scaled_model_scales_the_dynamics() {
    let model = robots::load("planar3").unwrap();
    let nominal = model.scaled(0.85, 0.8, 0.5, 0.0).unwrap();
    let q = [0.3, -0.7, 1.1];
    let m = mass_matrix(&model, &mut Data::new(&model), &q);
    let mn = mass_matrix(&nominal, &mut Data::new(&nominal), &q);
    let arm = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.04, 0.03, 0.02]));
    // Body part × 0.85, rotor part × 0.8.
    assert!(((&m - &arm) * 0.85 + &arm * 0.8 - mn).abs().max() < 1e-14);
    assert_eq!(nominal.joints()[0].damping, 0.75);
    assert_eq!(nominal.joints()[0].friction, 0.0);
    assert!(model.scaled(-1.0, 1.0, 1.0, 1.0).is_err());
    let mut edited = model.clone();
    edited.set_body_inertia(2, Inertia::zero()).unwrap();
    edited.set_armature(2, 1.0).unwrap();
    assert!(edited.set_body_inertia(3, Inertia::zero()).is_err());
    assert_eq!(edited.body_inertia(2).mass, 0.0);
}
