//! One `Controller::step` of each Chapter 2 controller on planar3 (the measurement varies a
//! little each call, as in a loop). `cargo bench -p tdectl-control`; results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::ibs::{Ibs, IbsConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample};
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

criterion_group! {
    name = controllers;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(controllers);
