//! IMPC's step in a loop, for a profiler: the criterion bench's case (planar3, the sinusoid of
//! Fig. 2.3 with the measurement 4 ms behind, u(k−1) fed back) for `steps` steps.
//!
//! ```sh
//! cargo build --release -p tdectl-control --example impc_profile
//! valgrind --tool=callgrind target/release/examples/impc_profile 15 split 5000
//! ```
//!
//! Arguments: horizon N (default 15), `split` or `dense` (default `split`), steps (default 5000),
//! and optionally a position limit in rad (default 2; 1.1 is Scenario 3's). Prints the sum of the
//! commands (to compare two builds' solutions) and the wall-clock p50/p99 of a step.

use tdectl_control::impc::{Impc, ImpcConfig};
use tdectl_control::{Controller, JointTarget, Measurement, ReferenceSample};

/// The sinusoid q = [0.5, 0.2, 0.8]·sin(2πt/5) + [0, 0, 0.6] and its derivatives.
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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let horizon = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let split = args.get(2).map_or(true, |s| s != "dense");
    let steps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5000);
    let qmax: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let dt = 1e-3;
    let cfg = ImpcConfig {
        horizon,
        split_joints: split,
        ..ImpcConfig::dissertation(dt, vec![4.0; 3], vec![(-qmax, qmax); 3], vec![2.0; 3])
    };
    let mut ctl = match Impc::new(cfg) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("impc_profile: {e}");
            std::process::exit(1);
        }
    };
    let cases: Vec<(Measurement, ReferenceSample)> = (0..1000)
        .map(|k| {
            let t = k as f64 * dt;
            let lag = sinusoid(t - 0.004);
            let mut meas = Measurement::zeros(3);
            meas.time = t;
            meas.q.copy_from(&lag.q);
            meas.v.copy_from(&lag.v);
            meas.a.copy_from(&lag.a);
            let mut reference = ReferenceSample::joint(t, sinusoid(t));
            reference.preview = (1..=horizon)
                .map(|i| ReferenceSample::joint(t + i as f64 * dt, sinusoid(t + i as f64 * dt)))
                .collect();
            (meas, reference)
        })
        .collect();
    let mut meas = Measurement::zeros(3);
    let mut checksum = 0.0;
    let mut times_ns: Vec<u64> = Vec::with_capacity(steps);
    for k in 0..steps {
        let (m, reference) = &cases[k % cases.len()];
        if k > 0 && k % cases.len() == 0 {
            ctl.reset();
            meas.tau_prev.fill(0.0);
        }
        meas.time = m.time;
        meas.q.copy_from(&m.q);
        meas.v.copy_from(&m.v);
        meas.a.copy_from(&m.a);
        let start = std::time::Instant::now();
        let result = ctl.step(&meas, reference);
        times_ns.push(start.elapsed().as_nanos() as u64);
        match result {
            Ok(tau) => {
                meas.tau_prev.copy_from(tau);
                checksum += tau.sum();
            }
            Err(e) => {
                eprintln!("impc_profile: step {k}: {e}");
                std::process::exit(1);
            }
        }
    }
    times_ns.sort_unstable();
    let pct =
        |p: f64| times_ns.get(((times_ns.len() as f64 - 1.0) * p) as usize).map_or(0.0, |&t| t as f64 * 1e-3);
    println!(
        "{steps} steps, N = {horizon}, {}, Σ τ = {checksum:?}; step p50 {:.2} µs, p99 {:.2} µs (wall clock)",
        if split { "split" } else { "dense" },
        pct(0.5),
        pct(0.99)
    );
}
