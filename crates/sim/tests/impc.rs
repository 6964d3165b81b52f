//! IMPC in the closed loop's terms: a preview-fed step allocates nothing, bad measurements are
//! errors, and whatever the state, the command is finite and within the torque limits.

use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::{Controller, Measurement, ReferenceSample};
use tdectl_sim::reference::{JointSinusoid, Reference};
use tdectl_testkit::allocations_in;

const TS: f64 = 1e-3;

fn impc(split: bool) -> Impc {
    impc_with(split, None)
}

fn impc_with(split: bool, tde_margin: Option<tdectl_control::margin::TdeMarginConfig>) -> Impc {
    let mut cfg = ImpcConfig::dissertation(TS, vec![4.0; 3], vec![(-1.1, 1.1); 3], vec![0.8; 3]);
    cfg.split_joints = split;
    cfg.tde_margin = tde_margin;
    Impc::new(cfg).unwrap()
}

/// The reference with its preview, as the closed loop fills it.
fn reference(r: &JointSinusoid, t: f64, out: &mut ReferenceSample, n: usize) {
    if out.preview.len() != n {
        out.preview = vec![r.template(); n];
    }
    r.sample(t, out);
    for (i, p) in out.preview.iter_mut().enumerate() {
        r.sample(t + (i + 1) as f64 * TS, p);
    }
}

fn measurement(k: usize) -> Measurement {
    let t = k as f64 * TS;
    let mut m = Measurement::zeros(3);
    m.time = t;
    for i in 0..3 {
        m.q[i] = [0.0, 0.0, 0.6][i] + [0.5, 0.2, 0.8][i] * (1.2566 * t).sin() + 1e-4 * (37.0 * t).sin();
        m.v[i] = [0.5, 0.2, 0.8][i] * 1.2566 * (1.2566 * t).cos();
        m.a[i] = 3.0 * (29.0 * t + i as f64).sin();
        m.tau_prev[i] = 2.0 * (3.0 * t + i as f64).sin();
    }
    m
}

#[test]
fn a_step_allocates_nothing() {
    let r = JointSinusoid::dissertation_default();
    // The dissertation's IMPC, split and dense, and with the TDE-error margin (ours).
    let margin = Some(tdectl_control::margin::TdeMarginConfig { factor: 1.0, window: 100 });
    for (split, tde_margin) in [(true, None), (false, None), (true, margin), (false, margin)] {
        let mut c = impc_with(split, tde_margin);
        let mut sample = r.template();
        reference(&r, 0.0, &mut sample, c.preview());
        let mut diag = vec![0.0; c.diagnostic_names().len()];
        c.step(&measurement(0), &sample).unwrap();
        let mut steps = Vec::new();
        for k in 0..2000 {
            let mut s = r.template();
            reference(&r, k as f64 * TS, &mut s, c.preview());
            steps.push((measurement(k), s));
        }
        let n = allocations_in(|| {
            for (m, s) in &steps {
                c.step(m, s).unwrap();
                c.diagnostics(&mut diag);
            }
        });
        assert_eq!(n, 0, "split_joints = {split}, margin {tde_margin:?}");
        assert!(diag[2] > 0.0 || c.softened_steps() > 0, "constraints were active at some point");
    }
}

#[test]
fn any_state_gives_a_finite_torque_within_limits() {
    let r = JointSinusoid::dissertation_default();
    let mut c = impc(true);
    let mut sample = r.template();
    // States far outside the limits, huge velocities and accelerations, torques at the limit.
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for k in 0..3000 {
        reference(&r, k as f64 * TS, &mut sample, c.preview());
        let mut m = Measurement::zeros(3);
        for i in 0..3 {
            m.q[i] = 3.0 * rnd();
            m.v[i] = 10.0 * rnd();
            m.a[i] = 1e3 * rnd();
            m.tau_prev[i] = 6.0 * rnd();
        }
        let tau = c.step(&m, &sample).unwrap();
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= 4.0), "step {k}: {tau}");
    }
    assert!(c.softened_steps() > 100, "most of those states are infeasible: {}", c.softened_steps());
}

#[test]
fn non_finite_measurements_are_errors() {
    let r = JointSinusoid::dissertation_default();
    let mut c = impc(true);
    let mut sample = r.template();
    reference(&r, 0.0, &mut sample, c.preview());
    for field in 0..4 {
        let mut m = measurement(0);
        match field {
            0 => m.q[1] = f64::NAN,
            1 => m.v[2] = f64::INFINITY,
            2 => m.a[0] = f64::NAN,
            _ => m.tau_prev[0] = f64::NEG_INFINITY,
        }
        let e = c.step(&m, &sample).unwrap_err().to_string();
        assert!(e.contains("measurement."), "{e}");
    }
    assert!(c.step(&Measurement::zeros(2), &sample).is_err());
}
