//! The Ch. 4 task-space baselines OSF, TDEOSF and HQP in closed loop (Sec. 4.5, 4.6).
//!
//! planar3 with its URDF friction, the nominal model of `nominal_model` for OSF and HQP,
//! M̄ = diag(0.033, 0.033, 0.033) for TDEOSF, 4 N·m torque limits in the controllers (Table 4.2),
//! quantized encoders (`SensorSettings::dissertation`), gains of Table 4.1; iiwa14 with the gains of
//! Table 4.5 and its URDF effort limits. RMS bounds are loose (5–10× what the controllers reach
//! here, printed with `--nocapture`), so that they catch a broken controller, not a retuning. What
//! the dissertation reports only qualitatively (RT2's conflict, RT4's singular start) is printed
//! and only its robust part is asserted.

use nalgebra::DVector;
use tdectl_control::abs::nominal_model;
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::{Controller, Measurement, ReferenceSample, TaskKind};
use tdectl_model::{robots, Model};
use tdectl_sim::reference::{Reference, Rt1, Rt2, Rt3, Rt4};
use tdectl_sim::*;
use tdectl_testkit::allocations_in;

const PLANAR_LIMIT: f64 = 4.0;
const M_BAR: f64 = 0.033;

fn planar3() -> Model {
    robots::load("planar3").unwrap()
}

fn iiwa14() -> Model {
    robots::load("iiwa14").unwrap()
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Osf,
    Tdeosf,
    Hqp,
}

const ALL: [Kind; 3] = [Kind::Osf, Kind::Tdeosf, Kind::Hqp];

/// Table 4.1 (planar3) or Table 4.5 (iiwa14) gains on the tasks of `template`.
fn tasks(model: &Model, template: &ReferenceSample) -> Tasks {
    let (kp, kv): (Vec<f64>, Vec<f64>) =
        template.tasks.iter().map(|t| if t.level == 1 { (200.0, 10.0) } else { (50.0, 5.0) }).unzip();
    Tasks::from_reference(model, template, &kp, &kv).unwrap()
}

fn limits(model: &Model) -> Vec<f64> {
    if model.nv() == 3 {
        vec![PLANAR_LIMIT; 3]
    } else {
        model.effort_limits().collect()
    }
}

fn m_bar(model: &Model) -> Vec<f64> {
    if model.nv() == 3 {
        vec![M_BAR; 3]
    } else {
        // iiwa14: a small M̄ satisfying Remark 23 (project's choice, the same for every joint).
        vec![0.1; model.nv()]
    }
}

fn controller(kind: Kind, model: &Model, template: &ReferenceSample) -> Box<dyn Controller> {
    let t = tasks(model, template);
    let lim = limits(model);
    match kind {
        Kind::Osf => Box::new(Osf::new(nominal_model(model).unwrap(), OsfConfig::new(t, lim)).unwrap()),
        Kind::Tdeosf => Box::new(Tdeosf::new(TdeosfConfig::new(t, m_bar(model), lim)).unwrap()),
        Kind::Hqp => Box::new(Hqp::new(nominal_model(model).unwrap(), HqpConfig::new(t, lim)).unwrap()),
    }
}

struct Run {
    status: LoopStatus,
    /// RMS of the true task error per stacked task row (from the true q through the tasks).
    rms: Vec<f64>,
    max_tau: f64,
    /// Smallest conditioning per level over the run and when.
    worst_conditioning: Vec<(f64, f64)>,
    steps: usize,
    fallbacks: f64,
    max_qp_iterations: f64,
    /// RMS per row over RT2's conflict window [1.8, 4.1] s (the steps run in it).
    window_rms: Vec<f64>,
}

const WINDOW: (f64, f64) = (1.8, 4.1);

fn run(kind: Kind, model: Model, reference: Box<dyn Reference>, q0: &[f64], duration: f64) -> Run {
    let ctl = controller(kind, &model, &reference.template());
    run_with(ctl, model, reference, q0, duration)
}

fn run_with(
    ctl: Box<dyn Controller>,
    model: Model,
    reference: Box<dyn Reference>,
    q0: &[f64],
    duration: f64,
) -> Run {
    let template = reference.template();
    let names = ctl.diagnostic_names();
    let eval = tasks(&model, &template);
    let mut state = eval.state();
    let lim = limits(&model);
    let n = model.nv();
    let settings = PlantSettings::for_model(&model);
    let mut cl = ClosedLoop {
        plant: Plant::new(model, settings, q0).unwrap(),
        sensors: Sensors::new(SensorSettings::dissertation(n), n).unwrap(),
        controller: ctl,
        reference,
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration, ..LoopSettings::default() },
    };
    let rows = eval.rows();
    let mut sq = vec![0.0; rows];
    let mut wsq = vec![0.0; rows];
    let mut wsteps = 0usize;
    let mut steps = 0usize;
    let mut max_tau = 0.0f64;
    let levels = eval.levels();
    let mut worst = vec![(f64::INFINITY, f64::NAN); levels];
    let (mut fallbacks, mut max_it) = (0.0, 0.0f64);
    let zeros = vec![0.0; n];
    let status = cl
        .run(|r| {
            eval.evaluate(r.q_true, &zeros, r.reference, &mut state).unwrap();
            let in_window = r.time >= WINDOW.0 && r.time <= WINDOW.1;
            for ((s, w), e) in sq.iter_mut().zip(wsq.iter_mut()).zip(state.error.iter()) {
                *s += e * e;
                if in_window {
                    *w += e * e;
                }
            }
            wsteps += usize::from(in_window);
            for (i, t) in r.tau_command.iter().enumerate() {
                assert!(t.is_finite() && t.abs() <= lim[i] + 1e-12, "τ[{i}] = {t} at t = {}", r.time);
                max_tau = max_tau.max(t.abs() / lim[i]);
            }
            for (name, &d) in names.iter().zip(r.diagnostics) {
                if let Some(l) = name.strip_prefix("conditioning_L") {
                    let l: usize = l.parse().unwrap();
                    if d < worst[l - 1].0 {
                        worst[l - 1] = (d, r.time);
                    }
                }
                if name == "fallbacks" {
                    fallbacks = d;
                }
                if name == "qp_iterations" {
                    max_it = max_it.max(d);
                }
            }
            steps += 1;
        })
        .unwrap();
    let rms = sq.iter().map(|s| (s / steps.max(1) as f64).sqrt()).collect();
    let window_rms = wsq.iter().map(|s| (s / wsteps.max(1) as f64).sqrt()).collect();
    Run {
        status,
        rms,
        max_tau,
        worst_conditioning: worst,
        steps,
        fallbacks,
        max_qp_iterations: max_it,
        window_rms,
    }
}

fn report(label: &str, r: &Run) {
    let rms: Vec<String> = r.rms.iter().map(|e| format!("{e:.3e}")).collect();
    let cond: Vec<String> =
        r.worst_conditioning.iter().map(|(c, t)| format!("{c:.2e} at {t:.3} s")).collect();
    eprintln!(
        "{label}: status {:?} after {} steps; RMS per task row [{}]; max |τ|/limit {:.2}; min conditioning per level [{}]; fallbacks {}; max QP iterations {}",
        r.status,
        r.steps,
        rms.join(", "),
        r.max_tau,
        cond.join(", "),
        r.fallbacks,
        r.max_qp_iterations
    );
    let w: Vec<String> = r.window_rms.iter().map(|e| format!("{e:.3e}")).collect();
    eprintln!("  RMS over [{}, {}] s: [{}]", WINDOW.0, WINDOW.1, w.join(", "));
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

fn rt_q0() -> Vec<f64> {
    vec![0.0, deg(90.0), deg(-90.0)]
}

#[test]
fn rt1_every_baseline_tracks() {
    // Dissertation (Table 4.3, experiment): OSF/HQP ~3×10⁻³ m, TDEOSF ~10⁻⁴ m on the EE.
    for kind in ALL {
        let r = run(kind, planar3(), Box::new(Rt1::new().unwrap()), &rt_q0(), 5.0);
        report(&format!("RT1 {kind:?} (5 s)"), &r);
        assert_eq!(r.status, LoopStatus::Ok, "{kind:?}");
        // Bounds (m, m, rad) ~3–10× what the controllers reach here. The model-based ones reach
        // ~1–2×10⁻² m: mostly the plant's unknown Coulomb friction (see the true-model run below).
        let bound = match kind {
            Kind::Tdeosf => [1e-3, 1e-3, 1e-2],
            _ => [5e-2, 5e-2, 0.25],
        };
        for (i, (rms, b)) in r.rms.iter().zip(bound).enumerate() {
            assert!(*rms < b, "{kind:?}: row {i} RMS {rms}");
        }
    }
}

fn expect_singular_at_start(kind: Kind, r: &Run) {
    match &r.status {
        LoopStatus::Failed { time, reason } => {
            assert!(*time < 2e-3, "{kind:?}: failed at {time}");
            assert!(reason.contains("singular") && reason.contains("J"), "{kind:?}: {reason}");
        }
        other => panic!("{kind:?}: expected a singular failure at t = 0, got {other:?}"),
    }
}

#[test]
fn rt3_straight_arm_is_singular_at_the_start() {
    for kind in ALL {
        let r = run(kind, planar3(), Box::new(Rt3::new().unwrap()), &[0.0; 3], 0.1);
        report(&format!("RT3 {kind:?}"), &r);
        expect_singular_at_start(kind, &r);
        if let LoopStatus::Failed { reason, .. } = &r.status {
            eprintln!("  {reason}");
        }
    }
}

#[test]
fn rt2_conflict() {
    for kind in ALL {
        let r = run(kind, planar3(), Box::new(Rt2::new().unwrap()), &rt_q0(), 10.0);
        report(&format!("RT2 {kind:?} (10 s)"), &r);
        match &r.status {
            LoopStatus::Ok => {}
            LoopStatus::Failed { reason, time } => {
                eprintln!("  failed at {time:.3} s: {reason}");
                assert!(reason.contains("singular"), "{kind:?}: {reason}");
                assert!(kind != Kind::Hqp || !reason.contains("|p"), "HQP has no prioritized Jacobian");
            }
            LoopStatus::Diverged { time, reason } => eprintln!("  diverged at {time:.3} s: {reason}"),
        }
    }
}

#[test]
fn rt4_iiwa14_from_the_singular_start() {
    let q0 = Rt4::new().unwrap().params().q0;
    for kind in ALL {
        let r = run(kind, iiwa14(), Box::new(Rt4::new().unwrap()), &q0, 10.0);
        report(&format!("RT4 {kind:?} (10 s)"), &r);
        match &r.status {
            LoopStatus::Ok => eprintln!("  ran (finite, within limits)"),
            LoopStatus::Failed { reason, time } => {
                eprintln!("  failed at {time:.3} s: {reason}");
                assert!(reason.contains("singular"), "{kind:?}: {reason}");
            }
            LoopStatus::Diverged { time, reason } => eprintln!("  diverged at {time:.3} s: {reason}"),
        }
    }
}

/// Measurements near RT1's start (the stepping test's input).
fn planar_inputs() -> (Vec<Measurement>, Vec<ReferenceSample>) {
    let reference = Rt1::new().unwrap();
    let mut meas = Vec::new();
    let mut refs = Vec::new();
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        let mut m = Measurement::zeros(3);
        m.time = t;
        let q0 = rt_q0();
        for (i, q0) in q0.iter().enumerate() {
            m.q[i] = q0 + 0.01 * (t * (i as f64 + 1.0)).sin();
            m.v[i] = 0.01 * (i as f64 + 1.0) * (t * (i as f64 + 1.0)).cos();
            m.a[i] = 0.1 * (i as f64 - 1.0);
            m.tau_prev[i] = 0.5 * (i as f64 - 1.0);
        }
        let mut s = reference.template();
        reference.sample(t, &mut s);
        meas.push(m);
        refs.push(s);
    }
    (meas, refs)
}

#[test]
fn no_allocation_per_step() {
    let (meas, refs) = planar_inputs();
    for kind in ALL {
        let mut c = controller(kind, &planar3(), &refs[0]);
        let mut diag = vec![0.0; c.diagnostic_names().len()];
        c.step(&meas[0], &refs[0]).unwrap();
        let n = allocations_in(|| {
            for (m, r) in meas.iter().zip(&refs) {
                c.step(m, r).unwrap();
                c.diagnostics(&mut diag);
            }
        });
        assert_eq!(n, 0, "{kind:?} allocates in step");
    }
    // iiwa14, three levels.
    let rt4 = Rt4::new().unwrap();
    let q0 = rt4.params().q0;
    let mut s = rt4.template();
    rt4.sample(0.5, &mut s);
    let model = iiwa14();
    for kind in ALL {
        let mut c = controller(kind, &model, &s);
        let mut m = Measurement::zeros(7);
        for (i, q0) in q0.iter().enumerate() {
            m.q[i] = q0 + 0.2 * (i as f64 + 1.0).sin();
        }
        c.step(&m, &s).unwrap();
        let n = allocations_in(|| {
            for k in 0..50 {
                m.q[0] += 1e-4 * k as f64;
                c.step(&m, &s).unwrap();
            }
        });
        assert_eq!(n, 0, "{kind:?} allocates in step on iiwa14");
    }
}

fn err_of<T>(r: Result<T, tdectl_control::ControlError>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_parameters_and_measurements() {
    let model = planar3();
    let template = Rt1::new().unwrap().template();
    let t = tasks(&model, &template);
    let nominal = nominal_model(&model).unwrap();
    // Unknown frame (from Tasks).
    let mut bad = template.clone();
    bad.tasks[0].kind = TaskKind::Position { frame: "nope".into(), axes: vec![0, 1] };
    let e = err_of(Tasks::from_reference(&model, &bad, &[200.0, 50.0], &[10.0, 5.0]));
    assert!(e.contains("frame"), "{e}");
    let e = err_of(Tdeosf::new(TdeosfConfig::new(t.clone(), vec![0.033, 0.0, 0.033], vec![4.0; 3])));
    assert!(e.contains("m_bar[1]"), "{e}");
    let e = err_of(Tdeosf::new(TdeosfConfig::new(t.clone(), vec![0.033; 2], vec![4.0; 3])));
    assert!(e.contains("m_bar"), "{e}");
    let mut c = OsfConfig::new(t.clone(), vec![4.0; 3]);
    c.singular_tolerance = 0.0;
    assert!(err_of(Osf::new(nominal.clone(), c)).contains("singular_tolerance"));
    let mut c = TdeosfConfig::new(t.clone(), vec![0.033; 3], vec![4.0; 3]);
    c.singular_tolerance = -1.0;
    assert!(err_of(Tdeosf::new(c)).contains("singular_tolerance"));
    let mut c = HqpConfig::new(t.clone(), vec![4.0; 3]);
    c.singular_tolerance = f64::NAN;
    assert!(err_of(Hqp::new(nominal.clone(), c)).contains("singular_tolerance"));
    let mut c = HqpConfig::new(t.clone(), vec![4.0; 3]);
    c.regularization = 0.0;
    assert!(err_of(Hqp::new(nominal.clone(), c)).contains("regularization"));
    assert!(
        err_of(Osf::new(nominal.clone(), OsfConfig::new(t.clone(), vec![4.0; 2]))).contains("torque_limit")
    );
    assert!(
        err_of(Hqp::new(nominal.clone(), HqpConfig::new(t.clone(), vec![4.0; 4]))).contains("torque_limit")
    );
    assert!(err_of(Tdeosf::new(TdeosfConfig::new(t.clone(), vec![0.033; 3], vec![4.0, -1.0, 4.0])))
        .contains("torque_limit"));
    // Tasks on another robot.
    let e = err_of(Osf::new(nominal_model(&iiwa14()).unwrap(), OsfConfig::new(t.clone(), vec![4.0; 7])));
    assert!(e.contains("tasks"), "{e}");
    // NaN measurements, wrong sizes, a reference without the tasks.
    let (meas, refs) = planar_inputs();
    for kind in ALL {
        let mut c = controller(kind, &model, &refs[0]);
        let mut m = meas[0].clone();
        m.v[1] = f64::NAN;
        assert!(err_of(c.step(&m, &refs[0])).contains("measurement.v"), "{kind:?}");
        assert!(c.step(&Measurement::zeros(2), &refs[0]).is_err());
        let empty = ReferenceSample { time: 0.0, joint: None, tasks: vec![], preview: vec![] };
        assert!(err_of(c.step(&meas[0], &empty)).contains("reference.tasks"));
        // A far target: commands stay finite and within the limits.
        let mut far = refs[0].clone();
        far.tasks[0].x = DVector::from_vec(vec![0.2, 0.7]);
        for m in &meas {
            let tau = c.step(m, &far).unwrap().clone();
            assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= PLANAR_LIMIT), "{kind:?}: {tau}");
        }
        c.reset();
    }
}

#[test]
fn rt1_osf_with_the_true_model_for_comparison() {
    // Not asserted: how much of OSF's and HQP's RT1 error is the nominal model's error (the
    // unknown Coulomb friction remains).
    let model = planar3();
    let reference = Rt1::new().unwrap();
    let t = tasks(&model, &reference.template());
    let osf = Osf::new(model.clone(), OsfConfig::new(t, limits(&model))).unwrap();
    let r = run_with(Box::new(osf), model, Box::new(reference), &rt_q0(), 5.0);
    report("RT1 OSF on the true model (reference point)", &r);
}

/// iiwa14 with levels 1 (TCP position) and 2 (TCP orientation), one joint left for the null-space
/// damping, at a regular configuration.
fn iiwa_two_levels() -> (Model, ReferenceSample, Measurement) {
    let model = iiwa14();
    let rt4 = Rt4::new().unwrap();
    let mut s = rt4.template();
    rt4.sample(2.0, &mut s);
    s.tasks.truncate(2);
    let mut m = Measurement::zeros(7);
    let q: [f64; 7] = [0.3, 0.7, -0.4, 1.1, 0.5, -0.6, 0.2];
    let v: [f64; 7] = [0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.1];
    m.q.copy_from_slice(&q);
    m.v.copy_from_slice(&v);
    (model, s, m)
}

#[test]
fn osf_meets_every_level_on_its_model_and_hqp_agrees_without_active_limits() {
    use tdectl_model::{crba, nonlinear_effects, Data};
    let (model, s, m) = iiwa_two_levels();
    let nominal = nominal_model(&model).unwrap();
    let t = tasks(&model, &s);
    let big = vec![1e4; 7];
    let mut osf = Osf::new(nominal.clone(), OsfConfig::new(t.clone(), big.clone())).unwrap();
    let tau_osf = osf.step(&m, &s).unwrap().clone();
    // q̈ the nominal model gives under τ: M̂⁻¹(τ − ĥ − D̂q̇).
    let mut data = Data::new(&nominal);
    let mh = crba(&nominal, &mut data, m.q.as_slice()).unwrap().clone();
    let h = nonlinear_effects(&nominal, &mut data, m.q.as_slice(), m.v.as_slice()).unwrap().clone();
    let d = DVector::from_iterator(7, nominal.joints().iter().map(|j| j.damping));
    let qdd = mh.clone().cholesky().unwrap().solve(&(&tau_osf - &h - d.component_mul(&m.v)));
    let mut state = t.state();
    t.evaluate(m.q.as_slice(), m.v.as_slice(), &s, &mut state).unwrap();
    for r in 0..t.rows() {
        let acc = (state.jacobian.row(r) * &qdd)[0] + state.jdot_qdot[r];
        let want = state.target_acceleration[r]
            - t.damping()[r] * state.error_rate(r)
            - t.stiffness()[r] * state.error[r];
        assert!((acc - want).abs() < 1e-8 * (1.0 + want.abs()), "row {r}: {acc} vs {want}");
    }
    // The null-space damping: M̂ (q̈ − q̈ without it) is in the remaining null space.
    let mut c = OsfConfig::new(t.clone(), big.clone());
    c.null_damping = 0.0;
    let tau0 = Osf::new(nominal.clone(), c).unwrap().step(&m, &s).unwrap().clone();
    let dq = mh.clone().cholesky().unwrap().solve(&(&tau_osf - &tau0));
    assert!((&state.jacobian * &dq).amax() < 1e-9 && dq.amax() > 1e-3, "{dq}");
    // HQP without active limits solves the same levels exactly: the same torque up to ε's bias
    // (and the free direction, where OSF damps and HQP stays closest to ĥ).
    let mut t3 = Rt1::new().unwrap().template();
    let rt1 = Rt1::new().unwrap();
    rt1.sample(1.3, &mut t3);
    let p = planar3();
    let mut mp = Measurement::zeros(3);
    mp.q.copy_from_slice(&[0.2, 1.4, -1.2]);
    mp.v.copy_from_slice(&[0.1, -0.2, 0.3]);
    let tp = tasks(&p, &t3);
    let a = Osf::new(nominal_model(&p).unwrap(), OsfConfig::new(tp.clone(), vec![1e3; 3]))
        .unwrap()
        .step(&mp, &t3)
        .unwrap()
        .clone();
    let mut hqp = Hqp::new(nominal_model(&p).unwrap(), HqpConfig::new(tp, vec![1e3; 3])).unwrap();
    let b = hqp.step(&mp, &t3).unwrap().clone();
    eprintln!("planar3 OSF τ = {:?}, HQP τ = {:?}", a.as_slice(), b.as_slice());
    assert!((&a - &b).amax() < 1e-4 * (1.0 + a.amax()), "OSF {a} vs HQP {b}");
}
