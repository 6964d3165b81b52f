//! The built-in robots are what docs/ARCHITECTURE.md specifies, and planar3 meets the TDE condition.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdectl_model::analysis::tde_spectral_radius;
use tdectl_model::*;

#[test]
fn planar3_meets_the_tde_condition_over_workspace_and_payloads() {
    let g_bar = [14.0, 32.0, 80.0];
    let m_bar_from_g: Vec<f64> = g_bar.iter().map(|g| 1.0 / g).collect();
    let m_bar_ch4 = [0.033, 0.033, 0.033];
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for payload_kg in [0.0, 0.2, 0.5, 1.0] {
        let mut model = robots::load("planar3").unwrap();
        if payload_kg > 0.0 {
            let ee = model.frame_id("ee").unwrap();
            model.attach_payload(ee, Payload::point_mass(payload_kg).unwrap()).unwrap();
        }
        let mut data = Data::new(&model);
        let mut worst = [0.0f64; 2];
        for _ in 0..2000 {
            let q: Vec<f64> =
                model.joints().iter().map(|j| rng.gen_range(j.limits.lower..=j.limits.upper)).collect();
            let m = crba(&model, &mut data, &q).unwrap().clone();
            worst[0] = worst[0].max(tde_spectral_radius(&m, &m_bar_from_g));
            worst[1] = worst[1].max(tde_spectral_radius(&m, &m_bar_ch4));
        }
        eprintln!(
            "payload {payload_kg} kg: max ρ(I − M⁻¹M̄) = {:.3} (ḡ = diag(14, 32, 80)), {:.3} (M̄ = 0.033 I)",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1.0, "ḡ = diag(14, 32, 80), payload {payload_kg} kg: ρ = {}", worst[0]);
        assert!(worst[1] < 1.0, "M̄ = 0.033 I, payload {payload_kg} kg: ρ = {}", worst[1]);
    }
}

#[test]
fn planar3_is_as_specified() {
    let model = robots::load("planar3").unwrap();
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["j1", "j2", "j3"]);
    let masses: Vec<f64> = (0..3).map(|i| model.body_inertia(i).mass).collect();
    assert_eq!(masses, [1.0, 0.8, 0.5]);
    let arm: Vec<f64> = model.joints().iter().map(|j| j.armature).collect();
    assert_eq!(arm, [0.04, 0.03, 0.02]);
    let visc: Vec<f64> = model.joints().iter().map(|j| j.damping).collect();
    let coul: Vec<f64> = model.joints().iter().map(|j| j.friction).collect();
    assert_eq!(visc, [1.5, 1.0, 0.5]);
    assert_eq!(coul, [1.2, 0.8, 0.4]);
    for j in model.joints() {
        assert!((j.limits.upper - 150f64.to_radians()).abs() < 1e-15);
        assert!((j.limits.lower + 150f64.to_radians()).abs() < 1e-15);
        assert!((j.limits.velocity - 100f64.to_radians()).abs() < 1e-15);
        assert_eq!(j.limits.effort, 10.0);
    }
    // Izz about each COM is m·l²/12 (slender rod), the COM at mid-link.
    for (i, m) in masses.iter().enumerate() {
        let b = model.body_inertia(i);
        let com = b.com();
        assert!((com - nalgebra::Vector3::new(0.15, 0.0, 0.0)).norm() < 1e-15);
        let izz_com = b.rotational[(2, 2)] - m * 0.15 * 0.15;
        assert!((izz_com - m * 0.09 / 12.0).abs() < 1e-15);
    }
    // Tool frame at the tip: 0.9 m out at q = 0.
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &[0.0; 3]).unwrap();
    let ee = frame_placement(&model, &data, model.frame_id("ee").unwrap()).unwrap();
    assert!((ee.translation - nalgebra::Vector3::new(0.9, 0.0, 0.0)).norm() < 1e-15);
}

#[test]
fn iiwa14_is_as_specified() {
    let model = robots::load("iiwa14").unwrap();
    assert_eq!(model.nv(), 7);
    let masses: Vec<f64> = (0..7).map(|i| model.body_inertia(i).mass).collect();
    assert_eq!(masses, [5.76, 6.35, 3.5, 3.5, 3.5, 1.8, 1.2]);
    let pos = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
    let vel = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
    let eff = [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0];
    for (k, j) in model.joints().iter().enumerate() {
        assert!((j.limits.upper - f64::to_radians(pos[k])).abs() < 1e-12, "{}", j.name);
        assert!((j.limits.lower + f64::to_radians(pos[k])).abs() < 1e-12, "{}", j.name);
        assert!((j.limits.velocity - f64::to_radians(vel[k])).abs() < 1e-12, "{}", j.name);
        assert_eq!(j.limits.effort, eff[k], "{}", j.name);
    }
    // Straight up at q = 0: TCP at 0.1575 + 0.2025 + 0.2045 + 0.2155 + 0.1845 + 0.2155 + 0.081 + 0.045.
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &[0.0; 7]).unwrap();
    let tcp = frame_placement(&model, &data, model.frame_id("tcp").unwrap()).unwrap();
    assert!(
        (tcp.translation - nalgebra::Vector3::new(0.0, 0.0, 1.306)).norm() < 1e-12,
        "{:?}",
        tcp.translation
    );
    // Joint 1 turns about the vertical: gravity never loads it.
    let q = [0.4, 0.9, -0.3, 1.1, 0.2, -0.7, 0.5];
    let g = gravity_torque(&model, &mut data, &q).unwrap();
    assert!(g[0].abs() < 1e-12 && g[1].abs() > 1.0, "{g:?}");
}
