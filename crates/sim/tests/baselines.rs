//! The Ch. 2–3 baselines in closed loop on planar3: ASMC/TSMC, ABS, computed torque.
//!
//! Setting of every run: planar3 with its URDF friction (viscous and smooth Coulomb), 1 kHz,
//! quantized encoders (`SensorSettings::dissertation`), the docs/ARCHITECTURE.md joint sinusoid for 10 s, a
//! 10 N·m torque limit in the controllers (the actuators' limit too). The RMS bounds (degrees)
//! are loose, about 2–5× what the controllers reach here (printed with `--nocapture`), so that
//! they catch a broken controller, not a retuning. Where a property is hidden by the encoder
//! quantization (ASMC's sliding variables near ε̄), it is also checked with ideal encoders.

use nalgebra::DVector;
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::ibs::{Ibs, TdcConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample};
use tdectl_model::{robots, Model};
use tdectl_sim::reference::JointSinusoid;
use tdectl_sim::*;
use tdectl_testkit::allocations_in;

const LIMIT: f64 = 10.0;
const DURATION: f64 = 10.0;

fn limits() -> Vec<f64> {
    vec![LIMIT; 3]
}

fn planar3() -> Model {
    robots::load("planar3").unwrap()
}

/// What one run gave.
struct Run {
    status: LoopStatus,
    /// RMS of q_true − q_ref per joint over the whole run, rad.
    rms: [f64; 3],
    /// Max |τ command| over the run.
    max_tau: f64,
    /// Diagnostics per period.
    diagnostics: Vec<Vec<f64>>,
    names: Vec<String>,
    /// True tracking error e = q_ref − q and its rate per period.
    errors: Vec<([f64; 3], [f64; 3])>,
}

fn run(controller: Box<dyn Controller>, plant_friction: bool) -> Run {
    run_with(controller, plant_friction, SensorSettings::dissertation(3))
}

fn run_with(controller: Box<dyn Controller>, plant_friction: bool, sensors: SensorSettings) -> Run {
    let model = planar3();
    let mut settings = PlantSettings::for_model(&model);
    if !plant_friction {
        settings.friction = Friction::none(3);
    }
    let names = controller.diagnostic_names();
    let reference = JointSinusoid::dissertation_default();
    let q0 = reference.center().to_vec();
    let mut cl = ClosedLoop {
        plant: Plant::new(model, settings, &q0).unwrap(),
        sensors: Sensors::new(sensors, 3).unwrap(),
        controller,
        reference: Box::new(reference),
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration: DURATION, ..LoopSettings::default() },
    };
    let mut sq = [0.0; 3];
    let mut steps = 0usize;
    let mut max_tau = 0.0f64;
    let mut diagnostics = Vec::new();
    let mut errors = Vec::new();
    let status = cl
        .run(|r| {
            let target = r.reference.joint.as_ref().unwrap();
            for (i, sq) in sq.iter_mut().enumerate() {
                let e = r.q_true[i] - target.q[i];
                *sq += e * e;
                let tau = r.tau_command[i];
                max_tau = max_tau.max(tau.abs());
                assert!(tau.is_finite() && tau.abs() <= LIMIT);
            }
            steps += 1;
            diagnostics.push(r.diagnostics.to_vec());
            let e: [f64; 3] = std::array::from_fn(|i| target.q[i] - r.q_true[i]);
            let de: [f64; 3] = std::array::from_fn(|i| target.v[i] - r.v_true[i]);
            errors.push((e, de));
        })
        .unwrap();
    let rms = sq.map(|s| (s / steps.max(1) as f64).sqrt());
    Run { status, rms, max_tau, diagnostics, names, errors }
}

fn report(label: &str, r: &Run) {
    let deg: Vec<String> = r.rms.iter().map(|e| format!("{:.2}", e.to_degrees() * 100.0)).collect();
    eprintln!(
        "{label}: status {:?}; RMS rad [{:.3e}, {:.3e}, {:.3e}] = [{}]×10⁻² deg; max |τ| {:.2} N·m",
        r.status,
        r.rms[0],
        r.rms[1],
        r.rms[2],
        deg.join(", "),
        r.max_tau
    );
}

fn assert_rms_below(label: &str, r: &Run, bound_deg: [f64; 3]) {
    report(label, r);
    assert_eq!(r.status, LoopStatus::Ok, "{label}");
    for (i, (rms, bound)) in r.rms.iter().zip(bound_deg).enumerate() {
        assert!(rms.to_degrees() < bound, "{label}: joint {i} RMS {} deg", rms.to_degrees());
    }
}

fn asmc(c: AsmcConfig) -> Box<dyn Controller> {
    Box::new(Asmc::new(c).unwrap())
}

fn abs() -> Box<dyn Controller> {
    Box::new(Abs::new(nominal_model(&planar3()).unwrap(), AbsConfig::dissertation(limits())).unwrap())
}

fn computed_torque(model: Model) -> Box<dyn Controller> {
    Box::new(ComputedTorque::new(model, ComputedTorqueConfig::standard(limits())).unwrap())
}

#[test]
fn tdc_for_comparison() {
    let c = TdcConfig {
        g_bar: vec![14.0, 32.0, 80.0],
        kp: vec![64.0; 3],
        kd: vec![16.0; 3],
        torque_limit: limits(),
    };
    let r = run(Box::new(Ibs::tdc(c).unwrap()), true);
    report("tdc (reference point, not asserted)", &r);
}

/// Sliding variables over the second half of a run, per joint, in units of ε̄: the controller's
/// s (from quantized q and backward-difference q̇) and the same surface on the true state.
struct Sliding {
    /// Median and 90th percentile of |s|/ε̄, measured.
    measured: [(f64, f64); 3],
    /// The same on the true state.
    true_state: [(f64, f64); 3],
    /// Fraction of periods with |s| ≤ 3ε̄: measured, true.
    within_3: [(f64, f64); 3],
}

fn sliding(r: &Run, c: &AsmcConfig) -> Sliding {
    let half = r.errors.len() / 2;
    let mut integral = [0.0; 3];
    let mut s_true = Vec::with_capacity(r.errors.len());
    for (e, de) in &r.errors {
        let s: [f64; 3] = std::array::from_fn(|i| {
            integral[i] += c.sample_time * e[i];
            de[i] + c.kd[i] * e[i] + c.kp[i] * integral[i]
        });
        s_true.push(s);
    }
    let stats = |xs: Vec<f64>| {
        let mut xs = xs;
        xs.sort_by(f64::total_cmp);
        let p = |q: f64| xs[((xs.len() - 1) as f64 * q) as usize];
        let within = xs.iter().filter(|x| **x <= 3.0).count() as f64 / xs.len() as f64;
        ((p(0.5), p(0.9)), within)
    };
    let mut out =
        Sliding { measured: [(0.0, 0.0); 3], true_state: [(0.0, 0.0); 3], within_3: [(0.0, 0.0); 3] };
    for i in 0..3 {
        let eps = c.setting_bound[i];
        let (m, wm) = stats(r.diagnostics[half..].iter().map(|d| d[i].abs() / eps).collect());
        let (t, wt) = stats(s_true[half..].iter().map(|s| s[i].abs() / eps).collect());
        out.measured[i] = m;
        out.true_state[i] = t;
        out.within_3[i] = (wm, wt);
        eprintln!(
            "  joint {i}: |s|/ε̄ measured p50 {:.2} p90 {:.2}, true p50 {:.2} p90 {:.2}; ≤ 3ε̄ {:.0}% / {:.0}%; K̂(end) {:.3}",
            m.0,
            m.1,
            t.0,
            t.1,
            wm * 100.0,
            wt * 100.0,
            r.diagnostics.last().unwrap()[3 + i]
        );
    }
    out
}

#[test]
fn asmc_and_tsmc_track_with_quantized_encoders() {
    // Std of the backward-difference velocity error from quantization alone: two independent
    // rounding errors of one count q_step, (q_step/T)/√6 ≈ 8.9×10⁻³ rad/s.
    let sigma_v = 1.25e-3_f64.to_radians() / 1e-3 / 6.0_f64.sqrt();
    for (config, bound) in [
        (AsmcConfig::chapter2(limits()), [0.03, 0.04, 0.04]),
        (AsmcConfig::chapter3(limits()), [0.08, 0.1, 0.1]),
    ] {
        let r = run(asmc(config.clone()), true);
        assert_rms_below(&config.name, &r, bound);
        assert_eq!(r.names[..6], ["s1", "s2", "s3", "k_hat1", "k_hat2", "k_hat3"]);
        assert!(r.diagnostics.iter().all(|d| d[3..6].iter().all(|k| *k >= config.k_min && k.is_finite())));
        // [29]'s law pulls the gain back inside the bound in inverse proportion to |s|: it stays
        // bounded under quantization (a decrease in proportion to |s| lets it run away to
        // hundreds of rad/s² within 10 s in Ch. 3).
        let k_max = r.diagnostics.iter().flat_map(|d| d[3..6].iter().copied()).fold(0.0, f64::max);
        assert!(k_max < 10.0, "{}: the switching gain reached {k_max} rad/s²", config.name);
        let st = sliding(&r, &config);
        if config.name == "asmc" {
            // The measured s cannot sit inside ε̄ (1–2 ×10⁻³ rad/s): the q̇ estimate alone is
            // noisier. Its median stays within ε̄ plus twice that noise.
            for i in 0..3 {
                let eps = config.setting_bound[i];
                assert!(st.measured[i].0 * eps <= eps + 2.0 * sigma_v, "joint {i}: {:?}", st.measured[i]);
            }
        }
    }
}

#[test]
fn asmc_sliding_variables_stay_within_a_few_bounds_with_ideal_encoders() {
    for config in [AsmcConfig::chapter2(limits()), AsmcConfig::chapter3(limits())] {
        let r = run_with(asmc(config.clone()), true, SensorSettings::ideal(3));
        assert_rms_below(&format!("{} (ideal encoders)", config.name), &r, [0.05, 0.05, 0.05]);
        let st = sliding(&r, &config);
        for i in 0..3 {
            // The median |s| stays within a few bounds, measured and true (the gain, falling fast
            // inside the bound, lets s leave it now and then: p90 up to ≈ 7ε̄ in Ch. 2).
            let (measured, true_state) = (st.measured[i].0, st.true_state[i].0);
            assert!(measured < 3.0 && true_state < 3.0, "{} joint {i}: {:?}", config.name, st.measured[i]);
        }
        let k_end = &r.diagnostics.last().unwrap()[3..6];
        assert!(
            k_end.iter().all(|k| *k < 0.1),
            "{}: the gain did not come back down: {k_end:?}",
            config.name
        );
    }
}

#[test]
fn abs_tracks_with_bounded_estimates() {
    let r = run(abs(), true);
    assert_rms_below("abs", &r, [3.0, 2.0, 1.5]);
    let last = r.diagnostics.last().unwrap();
    eprintln!("abs: θ̂(end) = {:?}", &last[..9]);
    for d in &r.diagnostics {
        assert!(d[..9].iter().all(|t| t.is_finite() && *t > 0.1 && *t < 10.0), "{d:?}");
    }
}

#[test]
fn computed_torque_with_the_exact_model_beats_the_nominal_one() {
    // Nominal model (inertia errors, half the viscous friction, no Coulomb friction) on the real
    // plant: joint 3's error is mostly its 0.4 N·m Coulomb friction against the stiffness
    // M̂₃₃K_P ≈ 1.8 N·m/rad of computed torque.
    let nominal = run(computed_torque(nominal_model(&planar3()).unwrap()), true);
    assert_rms_below("computed_torque (nominal model)", &nominal, [4.0, 4.0, 25.0]);
    // Friction-free plant: the nominal inertias alone, then the exact model (scaled(1, 1, 0, 0):
    // no viscous term, since the plant has none).
    let inertia_only = run(computed_torque(planar3().scaled(0.85, 0.8, 0.0, 0.0).unwrap()), false);
    assert_rms_below("computed_torque (nominal inertias, no friction)", &inertia_only, [0.3, 0.1, 0.5]);
    let exact = run(computed_torque(planar3().scaled(1.0, 1.0, 0.0, 0.0).unwrap()), false);
    assert_rms_below("computed_torque (exact model, no friction)", &exact, [0.02, 0.02, 0.02]);
    for i in 0..3 {
        assert!(
            exact.rms[i] < 0.2 * inertia_only.rms[i] && exact.rms[i] < 0.05 * nominal.rms[i],
            "joint {i}"
        );
    }
}

// --- parameters, inputs, allocation -------------------------------------------------------

fn sample(t: f64) -> ReferenceSample {
    let mut j = JointTarget::zeros(3);
    for i in 0..3 {
        j.q[i] = 0.3 * (t + i as f64).sin();
        j.v[i] = 0.3 * (t + i as f64).cos();
        j.a[i] = -j.q[i];
    }
    ReferenceSample { time: t, joint: Some(j), tasks: vec![], preview: vec![] }
}

fn measurement(t: f64) -> Measurement {
    let mut m = Measurement::zeros(3);
    m.time = t;
    for i in 0..3 {
        m.q[i] = 0.31 * (t + i as f64).sin();
        m.v[i] = 0.28 * (t + i as f64).cos();
        m.a[i] = -0.3 * (t + i as f64).sin() + 0.5 * (37.0 * t).sin();
        m.tau_prev[i] = (3.0 * t + i as f64).sin();
    }
    m
}

fn all_controllers() -> Vec<Box<dyn Controller>> {
    vec![
        asmc(AsmcConfig::chapter2(limits())),
        asmc(AsmcConfig::chapter3(limits())),
        abs(),
        computed_torque(nominal_model(&planar3()).unwrap()),
    ]
}

#[test]
fn no_allocation_per_step() {
    for mut c in all_controllers() {
        let (meas, refs): (Vec<_>, Vec<_>) =
            (0..200).map(|k| (measurement(k as f64 * 1e-3), sample(k as f64 * 1e-3))).unzip();
        let mut diag = vec![0.0; c.diagnostic_names().len()];
        c.step(&meas[0], &refs[0]).unwrap();
        let n = allocations_in(|| {
            for (m, r) in meas.iter().zip(&refs) {
                c.step(m, r).unwrap();
                c.diagnostics(&mut diag);
            }
        });
        assert_eq!(n, 0, "{} allocates in step", c.name());
    }
}

#[test]
fn bad_measurements_are_errors_and_commands_are_clamped() {
    for mut c in all_controllers() {
        let mut m = measurement(0.0);
        m.v[2] = f64::NAN;
        let e = c.step(&m, &sample(0.0)).unwrap_err();
        assert!(e.to_string().contains("measurement.v"), "{}: {e}", c.name());
        let mut m = measurement(0.0);
        m.q[0] = f64::INFINITY;
        assert!(c.step(&m, &sample(0.0)).is_err());
        let no_joint = ReferenceSample { time: 0.0, joint: None, tasks: vec![], preview: vec![] };
        assert!(c.step(&measurement(0.0), &no_joint).is_err());
        assert!(c.step(&Measurement::zeros(2), &sample(0.0)).is_err());
        // A far target: every command saturates at ±10 N·m, finite, for many periods.
        let mut far = sample(0.0);
        far.joint.as_mut().unwrap().q.fill(3.0);
        for k in 0..500 {
            let tau: DVector<f64> = c.step(&measurement(k as f64 * 1e-3), &far).unwrap().clone();
            assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= LIMIT), "{}: {tau}", c.name());
        }
        c.reset();
    }
}

fn err_of<T>(r: Result<T, tdectl_control::ControlError>) -> String {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_parameters_name_the_field() {
    type Edit = fn(&mut AsmcConfig);
    let asmc_cases: [(&str, Edit); 12] = [
        ("g_bar[1]", |c| c.g_bar[1] = 0.0),
        ("kp[0]", |c| c.kp[0] = -1.0),
        ("kd", |c| c.kd = vec![16.0; 2]),
        ("alpha[2]", |c| c.alpha[2] = f64::NAN),
        ("phi[0]", |c| c.phi[0] = 0.0),
        ("setting_bound[1]", |c| c.setting_bound[1] = -0.001),
        ("k_min", |c| c.k_min = 0.0),
        ("k0[0]", |c| c.k0[0] = 1e-4),
        ("k0", |c| c.k0 = vec![]),
        ("sample_time", |c| c.sample_time = f64::INFINITY),
        ("torque_limit[2]", |c| c.torque_limit[2] = 0.0),
        ("name", |c| c.name = " ".into()),
    ];
    for (field, edit) in asmc_cases {
        let mut c = AsmcConfig::chapter2(limits());
        edit(&mut c);
        let e = err_of(Asmc::new(c));
        assert!(e.contains(field), "{field}: {e}");
    }

    type AbsEdit = fn(&mut AbsConfig);
    let abs_cases: [(&str, AbsEdit); 9] = [
        ("k1[0]", |c| c.k1[0] = 0.0),
        ("k2", |c| c.k2 = vec![8.0; 4]),
        ("gamma", |c| c.gamma = vec![0.5; 3]),
        ("gamma[4]", |c| c.gamma[4] = -0.5),
        ("theta0[8]", |c| c.theta0[8] = f64::NAN),
        ("theta0[1]", |c| c.theta0[1] = 100.0),
        ("theta_min", |c| c.theta_min = -1.0),
        ("theta_max", |c| c.theta_max = 0.01),
        ("sample_time", |c| c.sample_time = 0.0),
    ];
    let nominal = nominal_model(&planar3()).unwrap();
    for (field, edit) in abs_cases {
        let mut c = AbsConfig::dissertation(limits());
        edit(&mut c);
        let e = err_of(Abs::new(nominal.clone(), c));
        assert!(e.contains(field), "{field}: {e}");
    }
    let e = err_of(Abs::new(nominal.clone(), AbsConfig::dissertation(vec![10.0; 7])));
    assert!(e.contains("k1"), "{e}");

    type CtEdit = fn(&mut ComputedTorqueConfig);
    let ct_cases: [(&str, CtEdit); 3] = [
        ("kp[2]", |c| c.kp[2] = f64::NEG_INFINITY),
        ("kd[0]", |c| c.kd[0] = 0.0),
        ("torque_limit", |c| c.torque_limit = vec![10.0]),
    ];
    for (field, edit) in ct_cases {
        let mut c = ComputedTorqueConfig::standard(limits());
        edit(&mut c);
        let e = err_of(ComputedTorque::new(nominal.clone(), c));
        assert!(e.contains(field), "{field}: {e}");
    }
}

#[test]
fn asmc_sign_convention_pushes_towards_the_target() {
    // q below the target and at rest: e > 0, s > 0, so the switching term adds torque (+).
    let mut c = Asmc::new(AsmcConfig { k0: vec![5.0; 3], ..AsmcConfig::chapter2(limits()) }).unwrap();
    let mut target = JointTarget::zeros(3);
    target.q.fill(0.01);
    let r = ReferenceSample { time: 0.0, joint: Some(target), tasks: vec![], preview: vec![] };
    let tau = c.step(&Measurement::zeros(3), &r).unwrap().clone();
    let s = c.sliding_variables().to_vec();
    for i in 0..3 {
        let g = [14.0, 32.0, 80.0][i];
        // τ = M̄(K_P e + K̂ sgn s) with τ₀ = q̈₀ = 0.
        let want = (64.0 * 0.01 + 5.0) / g;
        assert!(s[i] > 0.0);
        assert!((tau[i] - want).abs() < 1e-12, "joint {i}: {} vs {want}", tau[i]);
    }
    // Outside the bound the gain grows.
    assert!(c.switching_gains().iter().all(|&k| k > 5.0));
}
