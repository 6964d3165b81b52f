//! One `Controller::step` of each Chapter 2 controller on planar3 (the measurement varies a
//! little each call, as in a loop), and of IMPC for N = 8, 12, 15, 30, one QP per joint and one
//! dense QP, and of the Ch. 4 task-space baselines OSF, TDEOSF, HQP on planar3 (RT1's tasks) and
//! iiwa14 (RT4's three levels, at a regular configuration). `cargo bench -p tdectl-control`;
//! results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::ibs::{Ibs, IbsConfig};
use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::robots;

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
/// preview) pairs 1 ms apart, cycled, so the warm start sees a moving problem as in a loop.
fn bench_impc(c: &mut Criterion) {
    let dt = 1e-3;
    let mut g = c.benchmark_group("impc_planar3");
    for split in [true, false] {
        for horizon in [8, 12, 15, 30] {
            let cfg = ImpcConfig {
                horizon,
                split_joints: split,
                ..ImpcConfig::dissertation(dt, vec![4.0; 3], vec![(-2.0, 2.0); 3], vec![2.0; 3])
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
                    let mut reference = ReferenceSample::joint(t, now);
                    reference.preview = (1..=horizon)
                        .map(|i| ReferenceSample::joint(t + i as f64 * dt, sinusoid(t + i as f64 * dt)))
                        .collect();
                    (meas, reference)
                })
                .collect();
            let name = format!("N={horizon}/{}", if split { "split" } else { "dense" });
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
    g.finish();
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

criterion_group! {
    name = controllers;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench, bench_impc, bench_task_baselines
}
criterion_main!(controllers);
