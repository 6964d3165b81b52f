//! Sequences of related condensed-MPC QPs (drifting initial state → drifting f, l, u), cold and
//! warm. n/m = 15/60, 45/130, 45/270, 105/420. Plus simple bounds: n = 45 with 130 one-sided
//! constraints of which 90 are the input bounds −1 ≤ u ≤ 1, as rows of C or as `lb`/`ub`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use tdectl_qp::{Settings, Solver, Status};

struct Sequence {
    solver: Solver,
    b_eq: DVector<f64>,
    problems: Vec<(DVector<f64>, DVector<f64>, DVector<f64>)>,
}

/// Condensed MPC model: H, Φ, Γ with X = Φx0 + ΓU.
fn model(
    rng: &mut ChaCha8Rng,
    nu: usize,
    nx: usize,
    hor: usize,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = nu * hor;
    let ac = DMatrix::from_fn(nx, nx, |_, _| rng.gen_range(-1.0..1.0));
    let a = DMatrix::identity(nx, nx) * 0.97 + ac * (0.15 / (nx as f64).sqrt());
    let b = DMatrix::from_fn(nx, nu, |_, _| rng.gen_range(-1.0..1.0)) * 0.3;
    // X = Φx0 + ΓU.
    let mut phi = DMatrix::zeros(nx * hor, nx);
    let mut gamma = DMatrix::zeros(nx * hor, n);
    let mut ak = a.clone();
    for k in 0..hor {
        phi.view_mut((k * nx, 0), (nx, nx)).copy_from(&ak);
        ak = &a * &ak;
        for j in 0..=k {
            let mut blk = b.clone();
            for _ in j..k {
                blk = &a * &blk;
            }
            gamma.view_mut((k * nx, j * nu), (nx, nu)).copy_from(&blk);
        }
    }
    let h = gamma.transpose() * &gamma + DMatrix::identity(n, n) * 0.3;
    let h = (&h + h.transpose()) * 0.5;
    (h, phi, gamma)
}

/// Condensed MPC: x⁺ = Ax + Bu, horizon `hor`, inputs `nu`, states `nx`; variables U (hor·nu);
/// rows: input bounds |u| ≤ 1, then the first `m − n` predicted-state rows with |x| ≤ 2.
fn sequence(nu: usize, nx: usize, hor: usize, m: usize, steps: usize) -> Sequence {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = nu * hor;
    let (h, phi, gamma) = model(&mut rng, nu, nx, hor);
    let ns = m - n;
    let mut c = DMatrix::zeros(m, n);
    c.view_mut((0, 0), (n, n)).copy_from(&DMatrix::identity(n, n));
    c.view_mut((n, 0), (ns, n)).copy_from(&gamma.rows(0, ns));
    let solver = Solver::new(&h, &DMatrix::zeros(0, n), &c, Settings::default()).unwrap();
    let phase: Vec<f64> = (0..nx).map(|_| rng.gen_range(0.0..std::f64::consts::TAU)).collect();
    let problems = (0..steps)
        .map(|t| {
            let x0 = DVector::from_fn(nx, |i, _| 1.8 * (0.02 * t as f64 + phase[i]).sin());
            let px = &phi * &x0;
            // Track a drifting reference r outside the state bounds on the first state of each step.
            let r = DVector::from_fn(
                nx * hor,
                |i, _| if i % nx == 0 { 3.5 * (0.03 * t as f64).cos() } else { 0.0 },
            );
            let f = gamma.transpose() * (&px - r);
            let mut l = DVector::from_element(m, -1.0);
            let mut u = DVector::from_element(m, 1.0);
            for i in 0..ns {
                l[n + i] = -3.0 - px[i];
                u[n + i] = 3.0 - px[i];
            }
            (f, l, u)
        })
        .collect();
    Sequence { solver, b_eq: DVector::zeros(0), problems }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("mpc_sequence");
    for &(nu, nx, hor, m) in &[(3, 9, 5, 60), (3, 6, 15, 130), (3, 15, 15, 270), (7, 21, 15, 420)] {
        let n = nu * hor;
        let mut seq = sequence(nu, nx, hor, m, 200);
        // Statistics of the sequence, warm.
        let (mut act, mut it_w, mut it_c) = (0, 0, 0);
        let mut cold = seq.solver.clone();
        for (f, l, u) in &seq.problems {
            let st = seq.solver.solve(f, &seq.b_eq, l, u);
            assert_eq!(st, Status::Solved, "n {n} m {m}");
            act += seq.solver.active_set().len();
            it_w += seq.solver.iterations();
            cold.reset();
            assert_eq!(cold.solve(f, &seq.b_eq, l, u), Status::Solved);
            it_c += cold.iterations();
        }
        let k = seq.problems.len() as f64;
        eprintln!(
            "n {n} m {m}: mean active {:.1}, mean iterations warm {:.1} cold {:.1}",
            act as f64 / k,
            it_w as f64 / k,
            it_c as f64 / k
        );
        let id = format!("{n}x{m}");
        let mut i = 0;
        group.bench_function(BenchmarkId::new("warm", &id), |bch| {
            bch.iter(|| {
                let (f, l, u) = &seq.problems[i % seq.problems.len()];
                i += 1;
                black_box(seq.solver.solve(f, &seq.b_eq, l, u))
            })
        });
        let mut i = 0;
        group.bench_function(BenchmarkId::new("cold", &id), |bch| {
            bch.iter(|| {
                let (f, l, u) = &seq.problems[i % seq.problems.len()];
                i += 1;
                seq.solver.reset();
                black_box(seq.solver.solve(f, &seq.b_eq, l, u))
            })
        });
    }
    group.finish();
}

/// The same sequence with the input bounds as 2n one-sided identity rows of C (`rows`) or as
/// simple bounds (`bounds`), plus `ns` two-sided state rows.
struct BoundsSequence {
    rows: Solver,
    bounds: Solver,
    b_eq: DVector<f64>,
    lb: DVector<f64>,
    ub: DVector<f64>,
    /// f, then l, u of the rows version, then l, u of the state rows only.
    problems: Vec<[DVector<f64>; 5]>,
}

fn bounds_sequence(nu: usize, nx: usize, hor: usize, ns: usize, steps: usize) -> BoundsSequence {
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    let n = nu * hor;
    let (h, phi, gamma) = model(&mut rng, nu, nx, hor);
    let mut c = DMatrix::zeros(2 * n + ns, n);
    c.view_mut((0, 0), (n, n)).copy_from(&DMatrix::identity(n, n));
    c.view_mut((n, 0), (n, n)).copy_from(&DMatrix::identity(n, n));
    c.view_mut((2 * n, 0), (ns, n)).copy_from(&gamma.rows(0, ns));
    let e = DMatrix::zeros(0, n);
    let rows = Solver::new(&h, &e, &c, Settings::default()).unwrap();
    let bounds = Solver::new(&h, &e, &gamma.rows(0, ns).clone_owned(), Settings::default()).unwrap();
    let phase: Vec<f64> = (0..nx).map(|_| rng.gen_range(0.0..std::f64::consts::TAU)).collect();
    let problems = (0..steps)
        .map(|t| {
            let x0 = DVector::from_fn(nx, |i, _| 1.8 * (0.02 * t as f64 + phase[i]).sin());
            let px = &phi * &x0;
            let r = DVector::from_fn(
                nx * hor,
                |i, _| if i % nx == 0 { 3.5 * (0.03 * t as f64).cos() } else { 0.0 },
            );
            let f = gamma.transpose() * (&px - r);
            let ls = DVector::from_fn(ns, |i, _| -3.0 - px[i]);
            let us = DVector::from_fn(ns, |i, _| 3.0 - px[i]);
            let mut l = DVector::from_element(2 * n + ns, f64::NEG_INFINITY);
            let mut u = DVector::from_element(2 * n + ns, f64::INFINITY);
            for i in 0..n {
                u[i] = 1.0;
                l[n + i] = -1.0;
            }
            l.rows_mut(2 * n, ns).copy_from(&ls);
            u.rows_mut(2 * n, ns).copy_from(&us);
            [f, l, u, ls, us]
        })
        .collect();
    BoundsSequence {
        rows,
        bounds,
        b_eq: DVector::zeros(0),
        lb: DVector::from_element(n, -1.0),
        ub: DVector::from_element(n, 1.0),
        problems,
    }
}

fn bench_bounds(c: &mut Criterion) {
    let mut group = c.benchmark_group("simple_bounds");
    let (nu, nx, hor, ns) = (3, 6, 15, 40);
    let n = nu * hor;
    let mut seq = bounds_sequence(nu, nx, hor, ns, 200);
    let (mut it_r, mut it_b, mut act, mut dx): (usize, usize, usize, f64) = (0, 0, 0, 0.0);
    for [f, l, u, ls, us] in &seq.problems {
        assert_eq!(seq.rows.solve(f, &seq.b_eq, l, u), Status::Solved);
        assert_eq!(seq.bounds.solve_with_bounds(f, &seq.b_eq, ls, us, &seq.lb, &seq.ub), Status::Solved);
        it_r += seq.rows.iterations();
        it_b += seq.bounds.iterations();
        act += seq.bounds.active_set().len();
        dx = dx.max((seq.rows.x() - seq.bounds.x()).amax());
    }
    let k = seq.problems.len() as f64;
    eprintln!(
        "n {n}, {} rows ({} bounds): mean active {:.1}, mean warm iterations rows {:.1} bounds {:.1}; \
         max |x_rows − x_bounds| {dx:e}",
        2 * n + ns,
        2 * n,
        act as f64 / k,
        it_r as f64 / k,
        it_b as f64 / k
    );
    let id = format!("{n}x{}", 2 * n + ns);
    for cold in [false, true] {
        let mode = if cold { "cold" } else { "warm" };
        let mut i = 0;
        group.bench_function(BenchmarkId::new(format!("rows_{mode}"), &id), |bch| {
            bch.iter(|| {
                let [f, l, u, _, _] = &seq.problems[i % seq.problems.len()];
                i += 1;
                if cold {
                    seq.rows.reset();
                }
                black_box(seq.rows.solve(f, &seq.b_eq, l, u))
            })
        });
        let mut i = 0;
        group.bench_function(BenchmarkId::new(format!("bounds_{mode}"), &id), |bch| {
            bch.iter(|| {
                let [f, _, _, ls, us] = &seq.problems[i % seq.problems.len()];
                i += 1;
                if cold {
                    seq.bounds.reset();
                }
                black_box(seq.bounds.solve_with_bounds(f, &seq.b_eq, ls, us, &seq.lb, &seq.ub))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, bench_bounds);
criterion_main!(benches);
