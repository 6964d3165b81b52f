//! RNEA, CRBA, ABA, Coriolis matrix and frame Jacobian on the built-in robots.
//! `cargo bench -p tdectl-model`; results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tdectl_model::*;

fn bench_robot(c: &mut Criterion, name: &str) {
    let model = robots::load(name).unwrap();
    let frame = model.frame_id(robots::tool_frame(name).unwrap()).unwrap();
    let mut data = Data::new(&model);
    let n = model.nv();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
    let a: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
    let mut g = c.benchmark_group(name);
    g.bench_function("rnea", |b| {
        b.iter(|| {
            rnea(&model, &mut data, black_box(&q), black_box(&v), black_box(&a)).unwrap();
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            crba(&model, &mut data, black_box(&q)).unwrap();
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            aba(&model, &mut data, black_box(&q), black_box(&v), black_box(&a)).unwrap();
        })
    });
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| {
            nonlinear_effects(&model, &mut data, black_box(&q), black_box(&v)).unwrap();
        })
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            coriolis_matrix(&model, &mut data, black_box(&q), black_box(&v)).unwrap();
        })
    });
    g.bench_function("frame_jacobian", |b| {
        b.iter(|| {
            frame_jacobian(&model, &mut data, black_box(&q), frame).unwrap();
        })
    });
    g.bench_function("frame_jdot_qdot", |b| {
        b.iter(|| {
            frame_jdot_qdot(&model, &mut data, black_box(&q), black_box(&v), frame).unwrap();
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_robot(c, "iiwa14");
    bench_robot(c, "planar3");
}

criterion_group! {
    name = dynamics;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(dynamics);
