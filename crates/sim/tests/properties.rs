//! Property tests (reliability): for every controller, ≥ 10⁴ random states, references and
//! measurements give a finite torque within the limits, or an error — never a panic.
//!
//! Each controller is stepped along a seeded random sequence made of segments: independent samples
//! (positions within ±1.5× the joint limits, velocities within ±3× the velocity limits,
//! accelerations within ±500 rad/s², previous torques within ±1.5× the torque limits) and random
//! walks (so that warm starts, TDE memories and adaptive laws see sequences), with exact singular
//! configurations (planar3 q = 0, iiwa14 q = [0, 60°, 0, 60°, 0, 0, 0]), extreme entries (±1e6),
//! `reset()` now and then, and random reference targets (finite, plausible ranges; for the
//! predictive controllers a preview that is full, empty or shorter than asked for). One step in
//! about forty gets a single non-finite entry (NaN or ±∞) in the measurement or the reference.
//!
//! The property of a step: it does not panic; `Ok` has every |τᵢ| ≤ limitᵢ (+1e-12), finite; with a
//! non-finite input it is `Err`; with finite inputs `Err` is a failure, except for the null-space
//! baselines (OSF, TDEOSF, HQP), which may stop with `ControlError::Singular` (or an input error).
//! Failures are collected (the first few per controller, with the step's inputs) and reported at
//! the end; `--nocapture` prints steps and Ok/Err counts per controller.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig, Barrier};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::himpc::{Himpc, HimpcConfig, JointDamping};
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::ibs::{Ibs, IbsConfig, TdcConfig};
use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::margin::TdeMarginConfig;
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::pd::{Pd, PdConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tde::{InertiaPart, TdeModel};
use tdectl_control::tde_adaptive::AdaptiveSettings;
use tdectl_control::tde_inertia::{ModelInertia, ModelInertiaConfig};
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::{
    ControlError, Controller, JointTarget, Measurement, ReferenceSample, TaskKind, TaskTarget,
};
use tdectl_model::{robots, Model};
use tdectl_sim::reference::{Reference, Rt1, Rt4, Rt4Params};

const TS: f64 = 1e-3;
const STEPS: usize = 10_000;
/// HIMPC (N = 5) on iiwa14 in the test profile is slow; see `himpc_hiqp_iiwa14`.
const IIWA_HIMPC_STEPS: usize = 1_000;
const EXTREME: f64 = 1e6;
/// Failures kept per controller (the rest are only counted).
const KEEP: usize = 5;
/// planar3's torque limit in the Ch. 4 experiments (Table 4.2); Chs. 2–3 use the URDF's 10 N·m.
const PLANAR_TASK_LIMIT: f64 = 4.0;
/// iiwa14 M̄ of Sec. 4.6.1.
const IIWA_M_BAR: [f64; 7] = [0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003];

/// A robot and the ranges the random states are drawn from.
struct Robot {
    model: Model,
    position: Vec<(f64, f64)>,
    velocity: Vec<f64>,
    /// An exact singular configuration.
    singular: Vec<f64>,
}

impl Robot {
    fn planar3() -> Self {
        let model = robots::load("planar3").unwrap();
        Self {
            position: model.position_limits().collect(),
            velocity: model.velocity_limits().collect(),
            singular: vec![0.0; 3],
            model,
        }
    }

    fn iiwa14() -> Self {
        let model = robots::load("iiwa14").unwrap();
        Self {
            position: model.position_limits().collect(),
            velocity: model.velocity_limits().collect(),
            singular: Rt4Params::default().q0.to_vec(),
            model,
        }
    }

    fn n(&self) -> usize {
        self.model.nv()
    }
}

/// One controller under test.
struct Case {
    name: String,
    ctl: Box<dyn Controller>,
    limit: Vec<f64>,
    /// OSF, TDEOSF, HQP: may refuse a singular configuration.
    null_space: bool,
    template: ReferenceSample,
    steps: usize,
}

impl Case {
    fn new(name: &str, ctl: Box<dyn Controller>, limit: Vec<f64>, template: ReferenceSample) -> Self {
        Self { name: name.into(), ctl, limit, null_space: false, template, steps: STEPS }
    }
}

fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    rng.gen_range(-half..=half)
}

/// The random measurement sequence: segments of independent samples or random walks.
struct StateGen {
    n: usize,
    position: Vec<(f64, f64)>,
    velocity: Vec<f64>,
    torque: Vec<f64>,
    singular: Vec<f64>,
    state: Measurement,
    walk: bool,
    left: usize,
}

impl StateGen {
    fn new(robot: &Robot, torque: &[f64]) -> Self {
        let n = robot.n();
        Self {
            n,
            position: robot.position.clone(),
            velocity: robot.velocity.clone(),
            torque: torque.to_vec(),
            singular: robot.singular.clone(),
            state: Measurement::zeros(n),
            walk: false,
            left: 0,
        }
    }

    fn q_range(&self, i: usize) -> (f64, f64) {
        let (lo, hi) = self.position[i];
        let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        (mid - 1.5 * half, mid + 1.5 * half)
    }

    fn independent(&mut self, rng: &mut ChaCha8Rng) {
        let singular = rng.gen_bool(0.05);
        for i in 0..self.n {
            let (lo, hi) = self.q_range(i);
            self.state.q[i] = if singular { self.singular[i] } else { rng.gen_range(lo..=hi) };
            self.state.v[i] =
                if singular && rng.gen_bool(0.5) { 0.0 } else { uniform(rng, 3.0 * self.velocity[i]) };
            self.state.a[i] = uniform(rng, 500.0);
            self.state.tau_prev[i] = uniform(rng, 1.5 * self.torque[i]);
        }
    }

    fn walk(&mut self, rng: &mut ChaCha8Rng) {
        for i in 0..self.n {
            let (lo, hi) = self.q_range(i);
            let (vmax, tmax) = (3.0 * self.velocity[i], 1.5 * self.torque[i]);
            let s = &mut self.state;
            s.q[i] = (s.q[i] + s.v[i] * TS + uniform(rng, 1e-3)).clamp(lo, hi);
            s.v[i] = (s.v[i] + s.a[i] * TS + uniform(rng, 0.02 * vmax)).clamp(-vmax, vmax);
            s.a[i] = (s.a[i] + uniform(rng, 20.0)).clamp(-500.0, 500.0);
            s.tau_prev[i] = (s.tau_prev[i] + uniform(rng, 0.05 * tmax)).clamp(-tmax, tmax);
        }
    }

    /// The next measurement (with an extreme entry now and then, not kept in the walk).
    fn next(&mut self, rng: &mut ChaCha8Rng, time: f64) -> Measurement {
        if self.left == 0 {
            self.left = rng.gen_range(1..=300);
            self.walk = rng.gen_bool(0.7);
            self.independent(rng);
            if self.walk && rng.gen_bool(0.2) {
                // A walk through the singular configuration.
                self.state.q.copy_from_slice(&self.singular);
            }
        } else if self.walk {
            self.walk(rng);
        } else {
            self.independent(rng);
        }
        self.left -= 1;
        self.state.time = time;
        let mut m = self.state.clone();
        if rng.gen_bool(0.01) {
            let i = rng.gen_range(0..self.n);
            let x = if rng.gen_bool(0.5) { EXTREME } else { -EXTREME };
            match rng.gen_range(0..5) {
                0 => m.q[i] = x,
                1 => m.v[i] = x,
                2 => m.a[i] = x,
                3 => m.tau_prev[i] = x,
                _ => {
                    m.q.fill(x);
                    m.v.fill(-x);
                    m.a.fill(x);
                    m.tau_prev.fill(x);
                }
            }
        }
        m
    }
}

/// Ranges of one target coordinate: (centre, half width of x, of v, of a).
fn target_ranges(kind: &TaskKind, robot: &Robot, j: usize) -> (f64, f64, f64, f64) {
    match kind {
        TaskKind::Position { axes, .. } => {
            let axis = axes[j];
            if robot.n() == 3 {
                (0.0, 1.0, 2.0, 20.0)
            } else if axis == 2 {
                (0.6, 0.9, 2.0, 20.0)
            } else {
                (0.0, 1.2, 2.0, 20.0)
            }
        }
        TaskKind::Orientation { .. } => (0.0, 0.0, 3.0, 30.0),
        // Components of a unit direction.
        TaskKind::Pointing { .. } => (0.0, 1.0, 3.0, 30.0),
        TaskKind::Joint { joints } => {
            let (lo, hi) = robot.position[joints[j]];
            (0.5 * (lo + hi), 0.55 * (hi - lo), 1.5 * robot.velocity[joints[j]], 100.0)
        }
    }
}

/// The random reference sequence (joint or task targets, per the template), with its preview.
struct RefGen {
    sample: ReferenceSample,
    walk: bool,
    left: usize,
    preview: usize,
}

impl RefGen {
    fn new(template: &ReferenceSample, preview: usize) -> Self {
        Self { sample: template.clone(), walk: false, left: 0, preview }
    }

    fn independent(&mut self, rng: &mut ChaCha8Rng, robot: &Robot) {
        if let Some(j) = self.sample.joint.as_mut() {
            for i in 0..j.q.len() {
                let (lo, hi) = robot.position[i];
                let (mid, half) = (0.5 * (lo + hi), 0.55 * (hi - lo));
                j.q[i] = mid + uniform(rng, half);
                j.v[i] = uniform(rng, 1.5 * robot.velocity[i]);
                j.a[i] = uniform(rng, 100.0);
            }
        }
        for t in self.sample.tasks.iter_mut() {
            if let TaskKind::Orientation { .. } = t.kind {
                // A rotation vector: random axis, angle in [0, π).
                let axis = nalgebra::Vector3::new(uniform(rng, 1.0), uniform(rng, 1.0), uniform(rng, 1.0))
                    .try_normalize(1e-9)
                    .unwrap_or_else(nalgebra::Vector3::z);
                let angle = rng.gen_range(0.0..std::f64::consts::PI);
                t.x.copy_from_slice((axis * angle).as_slice());
            }
            for j in 0..t.x.len() {
                let (c, hx, hv, ha) = target_ranges(&t.kind, robot, j);
                if hx > 0.0 {
                    t.x[j] = c + uniform(rng, hx);
                }
                t.v[j] = uniform(rng, hv);
                t.a[j] = uniform(rng, ha);
            }
        }
    }

    fn walk(&mut self, rng: &mut ChaCha8Rng, robot: &Robot) {
        if let Some(j) = self.sample.joint.as_mut() {
            for i in 0..j.q.len() {
                let (lo, hi) = robot.position[i];
                let (mid, half, vmax) = (0.5 * (lo + hi), 0.55 * (hi - lo), 1.5 * robot.velocity[i]);
                j.q[i] = (j.q[i] + j.v[i] * TS + uniform(rng, 1e-3)).clamp(mid - half, mid + half);
                j.v[i] = (j.v[i] + j.a[i] * TS + uniform(rng, 0.01)).clamp(-vmax, vmax);
                j.a[i] = (j.a[i] + uniform(rng, 5.0)).clamp(-100.0, 100.0);
            }
        }
        for t in self.sample.tasks.iter_mut() {
            let orientation = matches!(t.kind, TaskKind::Orientation { .. });
            for j in 0..t.x.len() {
                let (c, hx, hv, ha) = target_ranges(&t.kind, robot, j);
                t.x[j] += t.v[j] * TS + uniform(rng, 1e-4);
                if hx > 0.0 {
                    t.x[j] = t.x[j].clamp(c - hx, c + hx);
                }
                t.v[j] = (t.v[j] + t.a[j] * TS + uniform(rng, 1e-3)).clamp(-hv, hv);
                t.a[j] = (t.a[j] + uniform(rng, 1.0)).clamp(-ha, ha);
            }
            if orientation {
                // Keep the rotation vector's angle below π.
                let norm = t.x.norm();
                if norm > 3.1 {
                    t.x *= 3.1 / norm;
                }
            }
        }
    }

    fn next(&mut self, rng: &mut ChaCha8Rng, robot: &Robot, time: f64) -> ReferenceSample {
        if self.left == 0 {
            self.left = rng.gen_range(1..=400);
            self.walk = rng.gen_bool(0.7);
            self.independent(rng, robot);
        } else if self.walk {
            self.walk(rng, robot);
        } else {
            self.independent(rng, robot);
        }
        self.left -= 1;
        self.sample.time = time;
        let mut s = self.sample.clone();
        if self.preview > 0 {
            let count = match rng.gen_range(0..10) {
                0 => 0,
                1 => rng.gen_range(1..self.preview.max(2)),
                _ => self.preview,
            };
            s.preview = (1..=count)
                .map(|i| {
                    let dt = i as f64 * TS;
                    let mut p = self.sample.clone();
                    p.time = time + dt;
                    if let Some(j) = p.joint.as_mut() {
                        j.q += &j.v * dt;
                        j.v += &j.a * dt;
                    }
                    for t in p.tasks.iter_mut() {
                        t.x += &t.v * dt;
                        t.v += &t.a * dt;
                    }
                    p
                })
                .collect();
        }
        s
    }
}

/// Put one non-finite value somewhere in the inputs; says where.
fn poison(rng: &mut ChaCha8Rng, m: &mut Measurement, r: &mut ReferenceSample) -> String {
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.gen_range(0..3)];
    let n = m.q.len();
    let i = rng.gen_range(0..n);
    let pick = rng.gen_range(0..8);
    match pick {
        0 => m.q[i] = bad,
        1 => m.v[i] = bad,
        2 => m.a[i] = bad,
        3 => m.tau_prev[i] = bad,
        4 => m.time = bad,
        _ => {
            // The reference: the sample itself, or (6, 7) one of its preview samples if it has any.
            let target = if pick >= 6 && !r.preview.is_empty() {
                let k = rng.gen_range(0..r.preview.len());
                &mut r.preview[k]
            } else {
                r
            };
            let which = rng.gen_range(0..3);
            if let Some(j) = target.joint.as_mut() {
                [&mut j.q, &mut j.v, &mut j.a][which][i] = bad;
                return format!("reference joint {}[{i}] = {bad}", ["q", "v", "a"][which]);
            }
            let t = rng.gen_range(0..target.tasks.len());
            let task: &mut TaskTarget = &mut target.tasks[t];
            let row = rng.gen_range(0..task.x.len());
            [&mut task.x, &mut task.v, &mut task.a][which][row] = bad;
            return format!("reference task {} {}[{row}] = {bad}", task.name, ["x", "v", "a"][which]);
        }
    }
    if pick == 4 {
        return format!("measurement time = {bad}");
    }
    format!("measurement {}[{i}] = {bad}", ["q", "v", "a", "tau_prev"][pick])
}

/// What one controller gave over its sequence.
#[derive(Default)]
struct Report {
    steps: usize,
    ok: usize,
    err: usize,
    singular: usize,
    nonfinite_steps: usize,
    resets: usize,
    /// Steps with an entry at ±1e6 in the measurement.
    extreme: usize,
    /// Steps at the exact singular configuration.
    singular_q: usize,
    failures: Vec<String>,
    failure_count: usize,
}

fn describe(m: &Measurement, r: &ReferenceSample) -> String {
    let mut s = format!(
        "measurement {{ time: {:e}, q: {:?}, v: {:?}, a: {:?}, tau_prev: {:?} }}",
        m.time,
        m.q.as_slice(),
        m.v.as_slice(),
        m.a.as_slice(),
        m.tau_prev.as_slice()
    );
    if let Some(j) = &r.joint {
        let _ = write!(
            s,
            ", reference joint {{ q: {:?}, v: {:?}, a: {:?} }}",
            j.q.as_slice(),
            j.v.as_slice(),
            j.a.as_slice()
        );
    }
    for t in &r.tasks {
        let _ = write!(
            s,
            ", task {} {{ x: {:?}, v: {:?}, a: {:?} }}",
            t.name,
            t.x.as_slice(),
            t.v.as_slice(),
            t.a.as_slice()
        );
    }
    let _ = write!(s, ", preview: {} samples", r.preview.len());
    s
}

/// Step `case` along its random sequence (seeded) and check every step.
fn run(case: &mut Case, robot: &Robot, seed: u64) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut states = StateGen::new(robot, &case.limit);
    let mut refs = RefGen::new(&case.template, case.ctl.preview());
    let mut report = Report::default();
    let mut since_reset = 0usize;
    let start = std::time::Instant::now();
    let mut diagnostics = vec![0.0; case.ctl.diagnostic_names().len()];
    for k in 0..case.steps {
        if rng.gen_bool(0.002) {
            case.ctl.reset();
            report.resets += 1;
            since_reset = 0;
        }
        let time = since_reset as f64 * TS;
        let mut m = states.next(&mut rng, time);
        let mut r = refs.next(&mut rng, robot, time);
        let poisoned = rng.gen_bool(0.025).then(|| poison(&mut rng, &mut m, &mut r));
        report.steps += 1;
        report.nonfinite_steps += poisoned.is_some() as usize;
        report.extreme +=
            m.q.iter().chain(&m.v).chain(&m.a).chain(&m.tau_prev).any(|x| x.abs() == EXTREME) as usize;
        report.singular_q += (m.q.as_slice() == robot.singular.as_slice()) as usize;
        let ctl = &mut case.ctl;
        let limit = &case.limit;
        let result = catch_unwind(AssertUnwindSafe(|| {
            let out = match ctl.step(&m, &r) {
                Ok(tau) => {
                    let bad = tau
                        .iter()
                        .zip(limit)
                        .position(|(t, l)| !t.is_finite() || t.abs() > l + 1e-12)
                        .map(|i| format!("τ[{i}] = {} (limit {})", tau[i], limit[i]));
                    Ok(bad.map_or(Ok(()), Err))
                }
                Err(e) => Err(e),
            };
            // The diagnostics after any step must not panic either.
            ctl.diagnostics(&mut diagnostics);
            out
        }));
        let problem = match result {
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "(no message)".into());
                case.ctl.reset();
                since_reset = 0;
                Some(format!("panicked: {msg}"))
            }
            Ok(Ok(Ok(_))) => {
                report.ok += 1;
                poisoned.as_ref().map(|p| format!("Ok with a non-finite input ({p})"))
            }
            Ok(Ok(Err(bad))) => {
                report.ok += 1;
                Some(format!("Ok with {bad}"))
            }
            Ok(Err(e)) => {
                report.err += 1;
                let singular = matches!(e, ControlError::Singular { .. });
                report.singular += singular as usize;
                let input = matches!(e, ControlError::Input { .. });
                if poisoned.is_some() {
                    // A non-finite input is the caller's fault and must be named as such.
                    (!input).then(|| format!("a non-finite input gave a {e:?}, not an input error"))
                } else {
                    let allowed = case.null_space && (singular || input);
                    (!allowed).then(|| format!("Err with finite inputs: {e}"))
                }
            }
        };
        if let Some(p) = problem {
            report.failure_count += 1;
            if report.failures.len() < KEEP {
                report.failures.push(format!(
                    "{}: step {k} (seed {seed}, {since_reset} steps since reset{}): {p}\n    {}",
                    case.name,
                    poisoned.as_ref().map_or(String::new(), |p| format!(", {p}")),
                    describe(&m, &r)
                ));
            }
        }
        since_reset += 1;
    }
    eprintln!(
        "{:<28} {:>6} steps: {:>6} Ok, {:>5} Err ({} with a non-finite input, {} singular), {} with ±1e6, {} at the singular q, {} resets, {} failures, {:.1} s",
        case.name,
        report.steps,
        report.ok,
        report.err,
        report.nonfinite_steps,
        report.singular,
        report.extreme,
        report.singular_q,
        report.resets,
        report.failure_count,
        start.elapsed().as_secs_f64()
    );
    report
}

fn run_all(robot: &Robot, cases: Vec<Case>, seed: u64) {
    let mut failures = Vec::new();
    for (i, mut case) in cases.into_iter().enumerate() {
        let r = run(&mut case, robot, seed + i as u64);
        assert!(r.steps >= case.steps);
        if r.failure_count > 0 {
            failures.push(format!(
                "{} failures in {} ({} shown):",
                r.failure_count,
                case.name,
                r.failures.len()
            ));
            failures.extend(r.failures);
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

// ---- joint space (planar3, Chs. 2–3) ----

fn joint_template(n: usize) -> ReferenceSample {
    ReferenceSample::joint(0.0, JointTarget::zeros(n))
}

fn planar_limit(robot: &Robot) -> Vec<f64> {
    robot.model.effort_limits().collect()
}

const G_BAR: [f64; 3] = [14.0, 32.0, 80.0];

#[test]
fn pd_ibs_tdc_aismc() {
    let robot = Robot::planar3();
    let lim = planar_limit(&robot);
    let t = joint_template(3);
    let aismc = |barrier| {
        Box::new(Aismc::new(AismcConfig { barrier, ..AismcConfig::dissertation(TS, lim.clone()) }).unwrap())
    };
    let cases = vec![
        Case::new(
            "pd",
            Box::new(
                Pd::new(PdConfig { kp: vec![100.0; 3], kd: vec![20.0; 3], torque_limit: lim.clone() }, 3)
                    .unwrap(),
            ),
            lim.clone(),
            t.clone(),
        ),
        Case::new(
            "ibs",
            Box::new(Ibs::new(IbsConfig::dissertation(lim.clone())).unwrap()),
            lim.clone(),
            t.clone(),
        ),
        Case::new(
            "tdc",
            Box::new(
                Ibs::tdc(TdcConfig {
                    g_bar: G_BAR.to_vec(),
                    kp: vec![64.0; 3],
                    kd: vec![16.0; 3],
                    torque_limit: lim.clone(),
                })
                .unwrap(),
            ),
            lim.clone(),
            t.clone(),
        ),
        Case::new("aismc (proposed)", aismc(Barrier::Proposed), lim.clone(), t.clone()),
        Case::new("aismc (psdbf88)", aismc(Barrier::Obeng), lim.clone(), t.clone()),
    ];
    run_all(&robot, cases, 100);
}

/// Regression: PD answered a non-finite reference with Ok(τ = 0) instead of an input error (and
/// never looked at the reference acceleration).
#[test]
fn pd_rejects_a_non_finite_reference() {
    let lim = vec![10.0; 3];
    let mut pd = Pd::new(PdConfig { kp: vec![100.0; 3], kd: vec![20.0; 3], torque_limit: lim }, 3).unwrap();
    let m = Measurement::zeros(3);
    for field in 0..3 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut r = joint_template(3);
            let t = r.joint.as_mut().unwrap();
            [&mut t.q, &mut t.v, &mut t.a][field][1] = bad;
            let e = pd.step(&m, &r).unwrap_err();
            assert!(matches!(e, ControlError::Input { field: "reference.joint", .. }), "{e}");
        }
    }
    assert!(pd.step(&m, &joint_template(3)).is_ok());
}

#[test]
fn asmc_tsmc_abs_computed_torque() {
    let robot = Robot::planar3();
    let lim = planar_limit(&robot);
    let t = joint_template(3);
    let nominal = nominal_model(&robot.model).unwrap();
    let cases = vec![
        Case::new(
            "asmc",
            Box::new(Asmc::new(AsmcConfig::chapter2(lim.clone())).unwrap()),
            lim.clone(),
            t.clone(),
        ),
        Case::new(
            "tsmc",
            Box::new(Asmc::new(AsmcConfig::chapter3(lim.clone())).unwrap()),
            lim.clone(),
            t.clone(),
        ),
        Case::new(
            "abs",
            Box::new(Abs::new(nominal.clone(), AbsConfig::dissertation(lim.clone())).unwrap()),
            lim.clone(),
            t.clone(),
        ),
        Case::new(
            "computed torque",
            Box::new(ComputedTorque::new(nominal, ComputedTorqueConfig::standard(lim.clone())).unwrap()),
            lim.clone(),
            t.clone(),
        ),
    ];
    run_all(&robot, cases, 200);
}

fn impc(robot: &Robot, split_joints: bool) -> Case {
    let lim = planar_limit(robot);
    let cfg = ImpcConfig {
        split_joints,
        ..ImpcConfig::dissertation(TS, lim.clone(), robot.position.clone(), robot.velocity.clone())
    };
    let name = if split_joints { "impc (split)" } else { "impc (dense)" };
    Case::new(name, Box::new(Impc::new(cfg).unwrap()), lim, joint_template(3))
}

#[test]
fn impc_split() {
    let robot = Robot::planar3();
    let case = impc(&robot, true);
    run_all(&robot, vec![case], 300);
}

#[test]
fn impc_dense() {
    let robot = Robot::planar3();
    let case = impc(&robot, false);
    run_all(&robot, vec![case], 400);
}

/// IMPC with the extensions of docs/beyond.md (ours): the terminal cost and the TDE-error margin,
/// realised with a nominal model's M̂(q) (split) or the adaptive M̄ (dense).
fn impc_extended(robot: &Robot, split_joints: bool) -> Case {
    let lim = planar_limit(robot);
    let cfg = ImpcConfig {
        split_joints,
        terminal_cost: true,
        tde_margin: Some(TdeMarginConfig { factor: 2.0, window: 100 }),
        ..ImpcConfig::dissertation(TS, lim.clone(), robot.position.clone(), robot.velocity.clone())
    };
    let g_bar = cfg.g_bar.clone();
    let impc = Box::new(Impc::new(cfg).unwrap());
    let model = nominal_model(&robot.model).unwrap();
    let inertia = if split_joints {
        TdeModel { model, part: InertiaPart::Full }
    } else {
        TdeModel { model, part: InertiaPart::Adaptive(AdaptiveSettings::new(robot.n())) }
    };
    let ctl =
        ModelInertia::new(impc, inertia, ModelInertiaConfig { g_bar, torque_limit: lim.clone() }).unwrap();
    let name = if split_joints {
        "impc + P + margin + M̂(q) (split)"
    } else {
        "impc + P + margin + adaptive M̄ (dense)"
    };
    Case::new(name, Box::new(ctl), lim, joint_template(3))
}

#[test]
fn impc_with_the_extensions() {
    let robot = Robot::planar3();
    run_all(&robot, vec![impc_extended(&robot, true), impc_extended(&robot, false)], 450);
}

// ---- task space (Ch. 4): planar3 with RT1's two levels, iiwa14 with RT4's three ----

/// Table 4.1 / 4.5 gains: 200 / 10 on level 1, 50 / 5 below.
fn tasks(robot: &Robot, template: &ReferenceSample) -> Tasks {
    let (kp, kv): (Vec<f64>, Vec<f64>) =
        template.tasks.iter().map(|t| if t.level == 1 { (200.0, 10.0) } else { (50.0, 5.0) }).unzip();
    Tasks::from_reference(&robot.model, template, &kp, &kv).unwrap()
}

/// The robot's task reference template, torque limits and M̄.
fn task_setting(robot: &Robot) -> (ReferenceSample, Vec<f64>, Vec<f64>) {
    if robot.n() == 3 {
        (Rt1::new().unwrap().template(), vec![PLANAR_TASK_LIMIT; 3], vec![0.033; 3])
    } else {
        (Rt4::new().unwrap().template(), robot.model.effort_limits().collect(), IIWA_M_BAR.to_vec())
    }
}

/// HIMPC, HIQP, HIMPC with null-space damping and HIMPC with the joint damping and the margin
/// (ours), with these numbers of steps (0 leaves one out).
fn himpc_cases(robot: &Robot, steps: [usize; 4]) -> Vec<Case> {
    let (template, lim, m_bar) = task_setting(robot);
    let base = HimpcConfig::dissertation(
        tasks(robot, &template),
        m_bar,
        TS,
        lim.clone(),
        robot.position.clone(),
        robot.velocity.clone(),
    );
    let extended = HimpcConfig {
        joint_damping: Some(JointDamping { kv: 10.0, weight: 10.0, first_level: 1 }),
        tde_margin: Some(TdeMarginConfig { factor: 2.0, window: 100 }),
        ..base.clone()
    };
    let variants = [
        ("himpc", base.clone()),
        ("hiqp", base.clone().hiqp()),
        ("himpc (null damping 10)", HimpcConfig { null_damping: Some(10.0), ..base }),
        ("himpc + joint damping 10 from level 2 + margin (ours)", extended),
    ];
    let robot_name = if robot.n() == 3 { "planar3" } else { "iiwa14" };
    variants
        .into_iter()
        .zip(steps)
        .filter(|(_, steps)| *steps > 0)
        .map(|((name, cfg), steps)| Case {
            steps,
            ..Case::new(
                &format!("{name}, {robot_name}"),
                Box::new(Himpc::new(cfg).unwrap()),
                lim.clone(),
                template.clone(),
            )
        })
        .collect()
}

fn baseline_cases(robot: &Robot) -> Vec<Case> {
    let (template, lim, m_bar) = task_setting(robot);
    let t = || tasks(robot, &template);
    let nominal = || nominal_model(&robot.model).unwrap();
    let robot_name = if robot.n() == 3 { "planar3" } else { "iiwa14" };
    let ctls: Vec<(&str, Box<dyn Controller>)> = vec![
        ("osf", Box::new(Osf::new(nominal(), OsfConfig::new(t(), lim.clone())).unwrap())),
        ("tdeosf", Box::new(Tdeosf::new(TdeosfConfig::new(t(), m_bar, lim.clone())).unwrap())),
        ("hqp", Box::new(Hqp::new(nominal(), HqpConfig::new(t(), lim.clone())).unwrap())),
    ];
    ctls.into_iter()
        .map(|(name, ctl)| Case {
            null_space: true,
            ..Case::new(&format!("{name}, {robot_name}"), ctl, lim.clone(), template.clone())
        })
        .collect()
}

#[test]
fn himpc_planar3() {
    let robot = Robot::planar3();
    let cases = himpc_cases(&robot, [STEPS, 0, 0, STEPS]);
    run_all(&robot, cases, 500);
}

#[test]
fn hiqp_and_himpc_with_null_damping_planar3() {
    let robot = Robot::planar3();
    let cases = himpc_cases(&robot, [0, STEPS, STEPS, 0]);
    run_all(&robot, cases, 510);
}

/// HIMPC on iiwa14 takes about 9 ms a step in the test profile (three levels, 35 variables each):
/// 10⁴ steps only for HIQP.
#[test]
fn himpc_hiqp_iiwa14() {
    let robot = Robot::iiwa14();
    let cases = himpc_cases(&robot, [IIWA_HIMPC_STEPS, STEPS, IIWA_HIMPC_STEPS, IIWA_HIMPC_STEPS]);
    run_all(&robot, cases, 600);
}

#[test]
fn osf_tdeosf_hqp_planar3() {
    let robot = Robot::planar3();
    let cases = baseline_cases(&robot);
    run_all(&robot, cases, 700);
}

#[test]
fn osf_tdeosf_hqp_iiwa14() {
    let robot = Robot::iiwa14();
    let cases = baseline_cases(&robot);
    run_all(&robot, cases, 800);
}
