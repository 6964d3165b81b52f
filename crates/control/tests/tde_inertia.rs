//! The TDE inertia from a model (a labelled diagnostic): allocation-free steps through
//! `Tde::with_model` (IBS/TDC, AISMC, ASMC, TDEOSF) and the `ModelInertia` wrapper (IMPC, HIMPC).

use nalgebra::DVector;
use tdectl_control::aismc::{Aismc, AismcConfig};
use tdectl_control::ibs::{Ibs, TdcConfig};
use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::tde::{InertiaPart, TdeModel, WithTdeModel};
use tdectl_control::tde_adaptive::AdaptiveSettings;
use tdectl_control::tde_inertia::{ModelInertia, ModelInertiaConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample};
use tdectl_model::robots;
use tdectl_testkit::allocations_in;

const TS: f64 = 1e-3;

fn reference(t: f64, preview: usize) -> ReferenceSample {
    let target = |t: f64| {
        let mut j = JointTarget::zeros(3);
        for i in 0..3 {
            j.q[i] = 0.3 * (i as f64 + 1.0) * t.sin();
            j.v[i] = 0.3 * (i as f64 + 1.0) * t.cos();
        }
        j
    };
    let mut r = ReferenceSample::joint(t, target(t));
    r.preview = (1..=preview).map(|i| ReferenceSample::joint(t, target(t + i as f64 * TS))).collect();
    r
}

#[test]
fn model_inertia_steps_allocate_nothing() {
    let model = robots::load("planar3").unwrap();
    let g = vec![14.0, 32.0, 80.0];
    let tdc =
        TdcConfig { g_bar: g.clone(), kp: vec![64.0; 3], kd: vec![16.0; 3], torque_limit: vec![4.0; 3] };
    let mut ibs = Ibs::tdc(tdc).unwrap().with_tde_model(model.clone()).unwrap();
    let mut aismc = Aismc::new(AismcConfig::dissertation(TS, vec![4.0; 3]))
        .unwrap()
        .with_tde_model(model.clone())
        .unwrap();
    let impc =
        Impc::new(ImpcConfig::dissertation(TS, vec![4.0; 3], vec![(-2.0, 2.0); 3], vec![2.0; 3])).unwrap();
    let cfg = ModelInertiaConfig { g_bar: g, torque_limit: vec![4.0; 3] };
    let mut wrapped = ModelInertia::new(Box::new(impc), model.clone(), cfg.clone()).unwrap();
    // The same with the adaptive estimate (ours) and a model's diagonal.
    let adaptive =
        || TdeModel { model: model.clone(), part: InertiaPart::Adaptive(AdaptiveSettings::new(3)) };
    let mut ibs_adaptive = Ibs::tdc(TdcConfig {
        g_bar: cfg.g_bar.clone(),
        kp: vec![64.0; 3],
        kd: vec![16.0; 3],
        torque_limit: vec![4.0; 3],
    })
    .unwrap()
    .with_tde_model(adaptive())
    .unwrap();
    let impc2 =
        Impc::new(ImpcConfig::dissertation(TS, vec![4.0; 3], vec![(-2.0, 2.0); 3], vec![2.0; 3])).unwrap();
    let mut wrapped_adaptive = ModelInertia::new(Box::new(impc2), adaptive(), cfg.clone()).unwrap();
    let mut aismc_diagonal = Aismc::new(AismcConfig::dissertation(TS, vec![4.0; 3]))
        .unwrap()
        .with_tde_model(TdeModel { model: model.clone(), part: InertiaPart::Diagonal })
        .unwrap();
    let mut m = Measurement::zeros(3);
    let mut out = DVector::zeros(3);
    for k in 0..50 {
        let t = k as f64 * TS;
        let r = reference(t, wrapped.preview());
        m.time = t;
        for i in 0..3 {
            m.q[i] = 0.01 * k as f64 * (i as f64 + 1.0);
            m.v[i] = 0.1;
            m.a[i] = 0.5 - 0.01 * k as f64;
            m.tau_prev[i] = out[i];
        }
        let allocs = allocations_in(|| {
            ibs.step(&m, &r).unwrap();
            aismc.step(&m, &r).unwrap();
            ibs_adaptive.step(&m, &r).unwrap();
            aismc_diagonal.step(&m, &r).unwrap();
            wrapped_adaptive.step(&m, &r).unwrap();
            out.copy_from(wrapped.step(&m, &r).unwrap());
        });
        assert!(k < 2 || allocs == 0, "step {k}: {allocs} allocations");
        assert!(out.iter().all(|t| t.is_finite() && t.abs() <= 4.0), "step {k}: {out}");
    }
}
