//! One `Controller::step` of each Chapter 2 controller on planar3 (the measurement varies a
//! little each call, as in a loop), and of IMPC for N = 8, 12, 15, 30, one QP per joint and one
//! dense QP, with Scenario 1's limits and with Scenario 3's position limit, and of the Ch. 4
//! task-space baselines OSF, TDEOSF, HQP on planar3 (RT1's tasks) and iiwa14 (RT4's three levels,
//! at a regular configuration), and of HIMPC (HIQP for N = 1) on planar3 (RT1's two levels;
//! N = 1, 3, 5, 10) and iiwa14 (RT4-like 1, 2, 3 levels at N = 5; 3 levels at N = 1, 3, 10).
//! `cargo bench -p tdectl-control`; results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::himpc::{Himpc, HimpcConfig};
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::ibs::{Ibs, IbsConfig};
use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::spatial::rotation_log;
use tdectl_model::{forward_kinematics, frame_placement, robots, Data, Model};

fn bench(c: &mut Criterion) {
    let model = robots::load("planar3").unwrap();
    let limit = vec![10.0; 3];
    let controllers: Vec<Box<dyn Controller>> = vec![
        Box::new(Ibs::new(IbsConfig::dissertation(limit.clone())).unwrap()),
        Box::new(Aismc::new(AismcConfig::dissertation(1e-3, limit.clone())).unwrap()),
        Box::new(Asmc::new(AsmcConfig::chapter2(limit.clone())).unwrap()),
        Box::new(Abs::new(nominal_model(&model).unwrap(), AbsConfig::dissertation(limit.clone())).unwrap()),
        Box::new(
            ComputedTorque::new(
                nominal_model(&model).unwrap(),
                ComputedTorqueConfig::standard(limit.clone()),
            )
            .unwrap(),
        ),
    ];
    let mut meas = Measurement::zeros(3);
    let mut target = JointTarget::zeros(3);
    target.q.copy_from_slice(&[0.1, -0.2, 0.7]);
    let reference = ReferenceSample { time: 0.0, joint: Some(target), tasks: vec![], preview: vec![] };
    let mut g = c.benchmark_group("planar3");
    for mut ctl in controllers {
        let name = ctl.name().to_string();
        let mut k = 0u64;
        g.bench_function(&name, |b| {
            b.iter(|| {
                k += 1;
                let w = (k % 1000) as f64 * 1e-3;
                meas.q[0] = 0.1 * w;
                meas.v[1] = 0.2 - w;
                meas.a[2] = w;
                black_box(ctl.step(black_box(&meas), &reference).unwrap()[0]);
            })
        });
    }
    g.finish();
}

/// The sinusoid q = [0.5, 0.2, 0.8]·sin(2πt/5) + [0, 0, 0.6] of Fig. 2.3 and its derivatives.
fn sinusoid(t: f64) -> JointTarget {
    let (amp, centre, w) = ([0.5, 0.2, 0.8], [0.0, 0.0, 0.6], 2.0 * std::f64::consts::PI / 5.0);
    let mut target = JointTarget::zeros(3);
    for j in 0..3 {
        target.q[j] = centre[j] + amp[j] * (w * t).sin();
        target.v[j] = amp[j] * w * (w * t).cos();
        target.a[j] = -amp[j] * w * w * (w * t).sin();
    }
    target
}

/// One IMPC step along the sinusoid: 1000 precomputed (measurement, reference with an N-sample
/// preview) pairs 1 ms apart, cycled, so the warm start sees a moving problem as in a loop. With
/// Scenario 1's limits (±2 rad: none active), and with Scenario 3's 1.1 rad ("S3/…"), where the
/// measurement is held at 1.09 rad (at rest) while the lagged reference is beyond it, as the arm
/// rides its limit in the closed loop: position rows active on joint 3.
fn bench_impc(c: &mut Criterion) {
    let dt = 1e-3;
    let mut g = c.benchmark_group("impc_planar3");
    for (prefix, q_limit) in [("", 2.0), ("S3/", 1.1)] {
        bench_impc_limits(&mut g, dt, prefix, q_limit);
    }
    g.finish();
}

fn bench_impc_limits(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    dt: f64,
    prefix: &str,
    q_limit: f64,
) {
    for split in [true, false] {
        for horizon in [8, 12, 15, 30] {
            let cfg = ImpcConfig {
                horizon,
                split_joints: split,
                ..ImpcConfig::dissertation(dt, vec![4.0; 3], vec![(-q_limit, q_limit); 3], vec![2.0; 3])
            };
            let mut ctl = Impc::new(cfg).unwrap();
            let cases: Vec<(Measurement, ReferenceSample)> = (0..1000)
                .map(|k| {
                    let t = k as f64 * dt;
                    let now = sinusoid(t);
                    // The arm lags the reference a little, as a tracking controller's would.
                    let mut meas = Measurement::zeros(3);
                    meas.time = t;
                    let lag = sinusoid(t - 0.004);
                    meas.q.copy_from(&lag.q);
                    meas.v.copy_from(&lag.v);
                    meas.a.copy_from(&lag.a);
                    for j in 0..3 {
                        if lag.q[j].abs() > q_limit - 0.01 {
                            meas.q[j] = (q_limit - 0.01).copysign(lag.q[j]);
                            (meas.v[j], meas.a[j]) = (0.0, 0.0);
                        }
                    }
                    let mut reference = ReferenceSample::joint(t, now);
                    reference.preview = (1..=horizon)
                        .map(|i| ReferenceSample::joint(t + i as f64 * dt, sinusoid(t + i as f64 * dt)))
                        .collect();
                    (meas, reference)
                })
                .collect();
            let name = format!("{prefix}N={horizon}/{}", if split { "split" } else { "dense" });
            let mut meas = Measurement::zeros(3);
            let mut k = 0usize;
            g.bench_function(&name, |b| {
                b.iter(|| {
                    let (m, reference) = &cases[k % cases.len()];
                    if k > 0 && k % cases.len() == 0 {
                        // The cycle jumps back to t = 0: start over as a new run would.
                        ctl.reset();
                        meas.tau_prev.fill(0.0);
                    }
                    k += 1;
                    meas.time = m.time;
                    meas.q.copy_from(&m.q);
                    meas.v.copy_from(&m.v);
                    meas.a.copy_from(&m.a);
                    // u(k−1) is the last command, as the closed loop feeds it back.
                    let tau = ctl.step(black_box(&meas), reference).unwrap();
                    meas.tau_prev.copy_from(tau);
                    black_box(tau[0]);
                })
            });
        }
    }
}

fn task(name: &str, kind: TaskKind, level: usize, x: &[f64]) -> TaskTarget {
    let m = x.len();
    TaskTarget {
        name: name.into(),
        kind,
        level,
        x: nalgebra::DVector::from_column_slice(x),
        v: nalgebra::DVector::zeros(m),
        a: nalgebra::DVector::zeros(m),
    }
}

/// One step of OSF, TDEOSF and HQP: planar3 near RT1's start, iiwa14 near an RT4-like pose.
fn bench_task_baselines(c: &mut Criterion) {
    let d = std::f64::consts::FRAC_PI_2;
    let planar = (
        "planar3",
        vec![
            task("ee_xy", TaskKind::Position { frame: "ee".into(), axes: vec![0, 1] }, 1, &[0.6, 0.3]),
            task("q1", TaskKind::Joint { joints: vec![0] }, 2, &[0.0]),
        ],
        vec![0.0, d, -d],
        vec![4.0; 3],
        vec![0.033; 3],
    );
    let iiwa = (
        "iiwa14",
        vec![
            task(
                "tcp_xyz",
                TaskKind::Position { frame: "tcp".into(), axes: vec![0, 1, 2] },
                1,
                &[0.4, 0.1, 0.9],
            ),
            task("tcp_rot", TaskKind::Orientation { frame: "tcp".into() }, 2, &[0.1, 0.2, 0.3]),
            task("q1", TaskKind::Joint { joints: vec![0] }, 3, &[0.3]),
        ],
        vec![0.3, 0.7, -0.4, 1.1, 0.5, -0.6, 0.2],
        robots::load("iiwa14").unwrap().effort_limits().collect::<Vec<f64>>(),
        vec![0.1; 7],
    );
    let mut g = c.benchmark_group("task_baselines");
    for (robot, targets, q0, limit, m_bar) in [planar, iiwa] {
        let model = robots::load(robot).unwrap();
        let reference = ReferenceSample::tasks(0.0, targets);
        let (kp, kv): (Vec<f64>, Vec<f64>) =
            reference.tasks.iter().map(|t| if t.level == 1 { (200.0, 10.0) } else { (50.0, 5.0) }).unzip();
        let tasks = Tasks::from_reference(&model, &reference, &kp, &kv).unwrap();
        let nominal = nominal_model(&model).unwrap();
        let controllers: Vec<Box<dyn Controller>> = vec![
            Box::new(Osf::new(nominal.clone(), OsfConfig::new(tasks.clone(), limit.clone())).unwrap()),
            Box::new(Tdeosf::new(TdeosfConfig::new(tasks.clone(), m_bar, limit.clone())).unwrap()),
            Box::new(Hqp::new(nominal, HqpConfig::new(tasks, limit)).unwrap()),
        ];
        let n = model.nv();
        for mut ctl in controllers {
            let name = format!("{robot}/{}", ctl.name());
            let mut meas = Measurement::zeros(n);
            meas.q.copy_from_slice(&q0);
            let mut k = 0u64;
            g.bench_function(&name, |b| {
                b.iter(|| {
                    k += 1;
                    let w = (k % 1000) as f64 * 1e-3;
                    meas.q[0] = q0[0] + 0.1 * w;
                    meas.v[1] = 0.2 - w;
                    meas.a[n - 1] = w;
                    let tau = ctl.step(black_box(&meas), &reference).unwrap();
                    meas.tau_prev.copy_from(tau);
                    black_box(meas.tau_prev[0]);
                })
            });
        }
    }
    g.finish();
}

/// The arm's motion in the HIMPC bench: q(t) = q0 + a·sin(2πt/5 + φⱼ) per joint, and q̇, q̈.
fn arm_motion(q0: &[f64], t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let w = 2.0 * std::f64::consts::PI / 5.0;
    let amp = 0.05;
    let mut out = (vec![0.0; q0.len()], vec![0.0; q0.len()], vec![0.0; q0.len()]);
    for (j, &q) in q0.iter().enumerate() {
        let phase = w * t + 0.7 * j as f64;
        out.0[j] = q + amp * phase.sin();
        out.1[j] = amp * w * phase.cos();
        out.2[j] = -amp * w * w * phase.sin();
    }
    out
}

/// Task targets of `template` at the arm configuration q(t) of [`arm_motion`]: positions and joint
/// angles from forward kinematics, velocities and accelerations by central differences in time
/// (orientation: ω from log(R(t + h) R(t − h)ᵀ), its derivative likewise).
fn task_sample(
    model: &Model,
    data: &mut Data,
    template: &ReferenceSample,
    q0: &[f64],
    t: f64,
) -> ReferenceSample {
    let h = 1e-4;
    let mut coords = |t: f64| -> Vec<(Vec<f64>, nalgebra::Matrix3<f64>)> {
        let (q, _, _) = arm_motion(q0, t);
        forward_kinematics(model, data, &q).unwrap();
        template
            .tasks
            .iter()
            .map(|task| match &task.kind {
                TaskKind::Position { frame, axes } => {
                    let p = frame_placement(model, data, model.frame_id(frame).unwrap()).unwrap().translation;
                    (axes.iter().map(|&a| p[a]).collect(), nalgebra::Matrix3::identity())
                }
                TaskKind::Orientation { frame } => {
                    let r = frame_placement(model, data, model.frame_id(frame).unwrap()).unwrap().rotation;
                    (rotation_log(&r).as_slice().to_vec(), r)
                }
                TaskKind::Joint { joints } => {
                    (joints.iter().map(|&j| q[j]).collect(), nalgebra::Matrix3::identity())
                }
                TaskKind::Pointing { frame, axis, basis } => {
                    let r = frame_placement(model, data, model.frame_id(frame).unwrap()).unwrap().rotation;
                    (
                        tdectl_control::pointing_coordinates(&r, axis, basis).to_vec(),
                        nalgebra::Matrix3::identity(),
                    )
                }
            })
            .collect()
    };
    let (before, now, after) = (coords(t - h), coords(t), coords(t + h));
    let (before2, after2) = (coords(t - 2.0 * h), coords(t + 2.0 * h));
    let mut tasks = template.tasks.clone();
    for (i, task) in tasks.iter_mut().enumerate() {
        task.x = nalgebra::DVector::from_column_slice(&now[i].0);
        if let TaskKind::Orientation { .. } = task.kind {
            let omega = |a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>| {
                rotation_log(&(a * b.transpose())) / (2.0 * h)
            };
            let w_now = omega(&after[i].1, &before[i].1);
            let w_dot = (omega(&after2[i].1, &now[i].1) - omega(&now[i].1, &before2[i].1)) / (2.0 * h);
            task.v = nalgebra::DVector::from_column_slice(w_now.as_slice());
            task.a = nalgebra::DVector::from_column_slice(w_dot.as_slice());
        } else {
            let m = task.x.len();
            task.v = nalgebra::DVector::from_fn(m, |r, _| (after[i].0[r] - before[i].0[r]) / (2.0 * h));
            task.a = nalgebra::DVector::from_fn(m, |r, _| {
                (after[i].0[r] - 2.0 * now[i].0[r] + before[i].0[r]) / (h * h)
            });
        }
    }
    ReferenceSample::tasks(t, tasks)
}

/// One HIMPC step (HIQP at N = 1): planar3 with RT1's two levels (EE x, y; q1) and iiwa14 with
/// RT4-like levels (TCP x, y, z; + TCP orientation; + q1) at the regular configuration
/// q0 = [0.1, 0.9, −0.2, 1.1, 0.3, −0.4, 0.2]. The arm moves a little (0.05 rad sinusoids, see
/// [`arm_motion`]) and the reference is the same motion 4 ms ahead, so the task errors are small
/// and non-zero; 1000 precomputed (measurement, reference + N-sample preview) pairs 1 ms apart,
/// cycled (reset at the wrap), so the warm start sees a moving problem. u(k−1) is the previous
/// command. Mean QP iterations per step (summed over the levels) go to stderr.
fn bench_himpc(c: &mut Criterion) {
    let dt = 1e-3;
    let lead = 0.004;
    let d = std::f64::consts::FRAC_PI_2;
    let planar_tasks = vec![
        task("ee_xy", TaskKind::Position { frame: "ee".into(), axes: vec![0, 1] }, 1, &[0.0, 0.0]),
        task("q1", TaskKind::Joint { joints: vec![0] }, 2, &[0.0]),
    ];
    let iiwa_tasks = vec![
        task("tcp_xyz", TaskKind::Position { frame: "tcp".into(), axes: vec![0, 1, 2] }, 1, &[0.0; 3]),
        task("tcp_rot", TaskKind::Orientation { frame: "tcp".into() }, 2, &[0.0; 3]),
        task("q1", TaskKind::Joint { joints: vec![0] }, 3, &[0.0]),
    ];
    let iiwa_q0 = vec![0.1, 0.9, -0.2, 1.1, 0.3, -0.4, 0.2];
    let cases = [
        HimpcCase {
            robot: "planar3",
            tasks: &planar_tasks,
            levels: 2,
            horizons: vec![1, 3, 5, 10],
            q0: vec![0.0, d, -d],
            m_bar: vec![0.033; 3],
            torque: Some(4.0),
        },
        HimpcCase {
            robot: "iiwa14",
            tasks: &iiwa_tasks,
            levels: 1,
            horizons: vec![5],
            q0: iiwa_q0.clone(),
            m_bar: iiwa_m_bar(),
            torque: None,
        },
        HimpcCase {
            robot: "iiwa14",
            tasks: &iiwa_tasks,
            levels: 2,
            horizons: vec![5],
            q0: iiwa_q0.clone(),
            m_bar: iiwa_m_bar(),
            torque: None,
        },
        HimpcCase {
            robot: "iiwa14",
            tasks: &iiwa_tasks,
            levels: 3,
            horizons: vec![1, 3, 5, 10],
            q0: iiwa_q0,
            m_bar: iiwa_m_bar(),
            torque: None,
        },
    ];
    let mut g = c.benchmark_group("himpc");
    for HimpcCase { robot, tasks: all_tasks, levels, horizons, q0, m_bar, torque } in cases {
        let model = robots::load(robot).unwrap();
        let mut data = Data::new(&model);
        let n = model.nv();
        let template =
            ReferenceSample::tasks(0.0, all_tasks.iter().filter(|t| t.level <= levels).cloned().collect());
        let (kp, kv): (Vec<f64>, Vec<f64>) =
            template.tasks.iter().map(|t| if t.level == 1 { (200.0, 10.0) } else { (50.0, 5.0) }).unzip();
        let tasks = Tasks::from_reference(&model, &template, &kp, &kv).unwrap();
        let torque_limit = match torque {
            Some(t) => vec![t; n],
            None => model.effort_limits().collect(),
        };
        for horizon in horizons {
            let cfg = HimpcConfig {
                horizon,
                ..HimpcConfig::dissertation(
                    tasks.clone(),
                    m_bar.clone(),
                    dt,
                    torque_limit.clone(),
                    model.position_limits().collect(),
                    model.velocity_limits().collect(),
                )
            };
            let cfg = if horizon == 1 { cfg.hiqp() } else { cfg };
            let mut ctl = Himpc::new(cfg).unwrap();
            let samples: Vec<ReferenceSample> = (0..1000 + horizon)
                .map(|k| task_sample(&model, &mut data, &template, &q0, k as f64 * dt + lead))
                .collect();
            let steps: Vec<(Measurement, ReferenceSample)> = (0..1000)
                .map(|k| {
                    let t = k as f64 * dt;
                    let (q, v, a) = arm_motion(&q0, t);
                    let mut meas = Measurement::zeros(n);
                    meas.time = t;
                    meas.q.copy_from_slice(&q);
                    meas.v.copy_from_slice(&v);
                    meas.a.copy_from_slice(&a);
                    let mut reference = samples[k].clone();
                    reference.time = t;
                    reference.preview = samples[k + 1..=k + horizon].to_vec();
                    for (i, p) in reference.preview.iter_mut().enumerate() {
                        p.time = t + (i + 1) as f64 * dt;
                    }
                    (meas, reference)
                })
                .collect();
            let name = format!("{robot}/levels={levels}/N={horizon}");
            let mut meas = Measurement::zeros(n);
            let run = |ctl: &mut Himpc, meas: &mut Measurement, k: usize| -> f64 {
                let (m, reference) = &steps[k % steps.len()];
                if k > 0 && k % steps.len() == 0 {
                    // The cycle jumps back to t = 0: start over as a new run would.
                    ctl.reset();
                    meas.tau_prev.fill(0.0);
                }
                meas.time = m.time;
                meas.q.copy_from(&m.q);
                meas.v.copy_from(&m.v);
                meas.a.copy_from(&m.a);
                let tau = ctl.step(black_box(&*meas), reference).unwrap();
                meas.tau_prev.copy_from(tau);
                meas.tau_prev[0]
            };
            // Iterations over one pass of the cycle (the same problems the timing loop sees).
            let mut diag = vec![0.0; ctl.diagnostic_names().len()];
            let (mut iterations, mut peak) = (0.0, 0.0f64);
            for k in 0..steps.len() {
                run(&mut ctl, &mut meas, k);
                ctl.diagnostics(&mut diag);
                iterations += diag[1];
                peak = (0..n).map(|a| (meas.tau_prev[a] / torque_limit[a]).abs()).fold(peak, f64::max);
            }
            eprintln!(
                "himpc/{name}: {:.2} QP iterations per step (mean over the cycle), max |τ|/limit {peak:.2}",
                iterations / steps.len() as f64
            );
            ctl.reset();
            meas.tau_prev.fill(0.0);
            let mut k = 0usize;
            g.bench_function(&name, |b| {
                b.iter(|| {
                    black_box(run(&mut ctl, &mut meas, k));
                    k += 1;
                })
            });
        }
    }
    g.finish();
}

/// One robot and hierarchy of [`bench_himpc`]: its top `levels` levels, at each horizon.
struct HimpcCase<'a> {
    robot: &'static str,
    tasks: &'a [TaskTarget],
    levels: usize,
    horizons: Vec<usize>,
    q0: Vec<f64>,
    m_bar: Vec<f64>,
    /// Torque limit on every joint, or None for the URDF's.
    torque: Option<f64>,
}

/// M̄ of Sec. 4.6.1 for iiwa14.
fn iiwa_m_bar() -> Vec<f64> {
    vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003]
}

criterion_group! {
    name = controllers;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench, bench_impc, bench_task_baselines, bench_himpc
}
criterion_main!(controllers);
