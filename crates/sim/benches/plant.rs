//! One 1 ms plant step (ZOH, 10 RK4 sub-steps = 40 ABA calls, friction on).
//! `cargo bench -p tdectl-sim`; results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tdectl_model::robots;
use tdectl_sim::{Plant, PlantSettings};

fn bench(c: &mut Criterion) {
    for name in ["planar3", "iiwa14"] {
        let model = robots::load(name).unwrap();
        let n = model.nv();
        let settings = PlantSettings::for_model(&model);
        let mut plant = Plant::new(model, settings, &vec![0.2; n]).unwrap();
        let tau = vec![0.3; n];
        let (q0, rest) = (vec![0.2; n], vec![0.0; n]);
        c.bench_function(&format!("{name}/plant_step_1ms"), |b| {
            b.iter(|| {
                plant.step(black_box(&tau), 1e-3).unwrap();
                // Keep the state bounded over millions of iterations.
                if plant.time() > 1.0 {
                    plant.set_state(&q0, &rest).unwrap();
                }
            })
        });
    }
}

criterion_group! {
    name = plant;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(plant);
