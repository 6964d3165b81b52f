//! Simple bounds (`solve_with_bounds`): same answer as identity rows of C, agreement with
//! Clarabel, no allocation, rejected bad bounds.

use crate::common::{clarabel, random_feasible, random_vector, Qp};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdectl_qp::{Active, InputError, Settings, Side, Solver, Status};

/// A random feasible problem with general rows plus simple bounds (some infinite, some one-sided,
/// some lb = ub) around a point feasible for the rows, and the same problem with the bounds
/// appended to C as identity rows.
struct Bounded {
    qp: Qp,
    lb: DVector<f64>,
    ub: DVector<f64>,
    /// `qp` with the bounds as rows [C; I] (bounds of the identity rows last).
    rows: Qp,
}

fn random_bounded(rng: &mut ChaCha8Rng, n: usize, me: usize, mg: usize) -> Bounded {
    let full = random_feasible(rng, n, me, mg, 0);
    // A point feasible for the rows (the minimiser of ½‖x‖² over them); the bounds contain it.
    let mut s = Solver::new(&DMatrix::identity(n, n), &full.a_eq, &full.c, Settings::default()).unwrap();
    assert_eq!(s.solve(&DVector::zeros(n), &full.b_eq, &full.l, &full.u), Status::Solved);
    let x0 = s.x().clone();
    let mut lb = DVector::zeros(n);
    let mut ub = DVector::zeros(n);
    for i in 0..n {
        let t: f64 = rng.gen();
        let lo = x0[i] - if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0..0.5) };
        let hi = x0[i] + if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0..0.5) };
        (lb[i], ub[i]) = if t < 0.05 {
            (x0[i], x0[i])
        } else if t < 0.2 {
            (f64::NEG_INFINITY, hi)
        } else if t < 0.3 {
            (lo, f64::INFINITY)
        } else if t < 0.4 {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (lo, hi)
        };
    }
    let m = full.c.nrows();
    let mut c = full.c.clone().insert_rows(m, n, 0.0);
    c.view_mut((m, 0), (n, n)).copy_from(&DMatrix::identity(n, n));
    let l = full.l.clone().resize_vertically(m + n, 0.0);
    let u = full.u.clone().resize_vertically(m + n, 0.0);
    let mut rows = Qp { c, l, u, ..full.clone() };
    rows.l.rows_mut(m, n).copy_from(&lb);
    rows.u.rows_mut(m, n).copy_from(&ub);
    Bounded { qp: full, lb, ub, rows }
}

fn solve_bounds(b: &Bounded, settings: Settings) -> (Solver, Status) {
    let mut s = Solver::new(&b.qp.h, &b.qp.a_eq, &b.qp.c, settings).unwrap();
    let st = s.solve_with_bounds(&b.qp.f, &b.qp.b_eq, &b.qp.l, &b.qp.u, &b.lb, &b.ub);
    (s, st)
}

/// KKT residuals with bound multipliers: stationarity, primal, sign/complementarity.
fn kkt_bounds(b: &Bounded, s: &Solver) -> [f64; 3] {
    let qp = &b.qp;
    let x = s.x();
    let g = &qp.h * x
        + &qp.f
        + qp.a_eq.transpose() * s.eq_multipliers()
        + qp.c.transpose() * s.row_multipliers()
        + s.bound_multipliers();
    let scale = 1.0 + qp.f.amax() + (&qp.h * x).amax();
    let stat = g.amax() / scale;
    let mut primal: f64 = ((&qp.a_eq * x) - &qp.b_eq).amax();
    let cx = &qp.c * x;
    let mut comp: f64 = 0.0;
    let mut check = |v: f64, lo: f64, hi: f64, y: f64| {
        primal = primal.max((v - hi) / (1.0 + hi.abs())).max((lo - v) / (1.0 + lo.abs()));
        if y > 0.0 {
            comp = comp.max(if hi.is_finite() { y * (hi - v).abs() } else { y } / scale);
        } else if y < 0.0 {
            comp = comp.max(if lo.is_finite() { -y * (v - lo).abs() } else { -y } / scale);
        }
    };
    for i in 0..cx.len() {
        check(cx[i], qp.l[i], qp.u[i], s.row_multipliers()[i]);
    }
    for i in 0..x.len() {
        check(x[i], b.lb[i], b.ub[i], s.bound_multipliers()[i]);
    }
    [stat, primal, comp]
}

#[test]
fn bounds_agree_with_identity_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut worst_x, mut worst_y): (f64, f64) = (0.0, 0.0);
    for case in 0..500 {
        let n = rng.gen_range(1..=25);
        let me = rng.gen_range(0..=n / 3);
        let mg = rng.gen_range(0..=3 * n);
        let b = random_bounded(&mut rng, n, me, mg);
        let (s, st) = solve_bounds(&b, Settings::default());
        assert_eq!(st, Status::Solved, "case {case}");
        let r = kkt_bounds(&b, &s);
        assert!(r.iter().all(|&v| v <= 1e-8), "case {case}: KKT {r:?}");
        let mut sr = Solver::new(&b.rows.h, &b.rows.a_eq, &b.rows.c, Settings::default()).unwrap();
        assert_eq!(sr.solve(&b.rows.f, &b.rows.b_eq, &b.rows.l, &b.rows.u), Status::Solved);
        let dx = (s.x() - sr.x()).amax() / (1.0 + sr.x().amax());
        assert!(dx <= 1e-9, "case {case}: x differs by {dx:e}");
        worst_x = worst_x.max(dx);
        let m = b.qp.c.nrows();
        let yr = sr.row_multipliers();
        let ys = 1.0 + yr.amax();
        let dy = (s.eq_multipliers() - sr.eq_multipliers())
            .amax()
            .max((s.row_multipliers() - yr.rows(0, m)).amax())
            .max((s.bound_multipliers() - yr.rows(m, n)).amax())
            / ys;
        assert!(dy <= 1e-8, "case {case}: multipliers differ by {dy:e}");
        worst_y = worst_y.max(dy);
        // Same active set, bounds reported as `Bound` with the rows' side.
        let mapped: Vec<Active> = sr
            .active_set()
            .iter()
            .map(|&a| match a {
                Active::Row(i, side) if i >= m => Active::Bound(i - m, side),
                a => a,
            })
            .collect();
        assert_eq!(s.active_set(), &mapped[..], "case {case}");
        // Warm start with a drifted f, then a plain solve (bounds dropped) from the same solver.
        let mut s = s;
        let f2 = &b.qp.f + random_vector(&mut rng, n, 0.1);
        assert_eq!(
            s.solve_with_bounds(&f2, &b.qp.b_eq, &b.qp.l, &b.qp.u, &b.lb, &b.ub),
            Status::Solved,
            "case {case} warm"
        );
        assert_eq!(sr.solve(&f2, &b.rows.b_eq, &b.rows.l, &b.rows.u), Status::Solved);
        let dx = (s.x() - sr.x()).amax() / (1.0 + sr.x().amax());
        assert!(dx <= 1e-9, "case {case} warm: x differs by {dx:e}");
        assert_eq!(s.solve(&f2, &b.qp.b_eq, &b.qp.l, &b.qp.u), Status::Solved);
        assert!(s.bound_multipliers().iter().all(|&y| y == 0.0));
        assert!(s.active_set().iter().all(|a| !matches!(a, Active::Bound(..))));
    }
    println!("bounds vs rows: worst x {worst_x:e}, worst multipliers {worst_y:e}");
}

#[test]
fn bounds_agree_with_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let (count, mut compared) = (300, 0);
    let mut worst: f64 = 0.0;
    for case in 0..count {
        let n = if case < 250 { rng.gen_range(1..=15) } else { rng.gen_range(16..=50) };
        let me = rng.gen_range(0..=n / 3);
        let mg = rng.gen_range(0..=3 * n);
        let b = random_bounded(&mut rng, n, me, mg);
        let (s, st) = solve_bounds(&b, Settings::default());
        assert_eq!(st, Status::Solved, "case {case}");
        let r = kkt_bounds(&b, &s);
        assert!(r.iter().all(|&v| v <= 1e-8), "case {case}: KKT {r:?}");
        if let Some(xr) = clarabel(&b.rows) {
            let err = (s.x() - &xr).amax() / (1.0 + xr.amax());
            assert!(err <= 1e-6, "case {case}: |x − x_clarabel| = {err:e}");
            worst = worst.max(err);
            compared += 1;
        }
    }
    assert!(compared >= 200, "Clarabel solved only {compared} of {count}");
    println!("{compared} bounded problems compared with Clarabel: worst x error {worst:e}");
}

#[test]
fn warm_solve_with_bounds_does_not_allocate() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let b = random_bounded(&mut rng, 45, 0, 40);
    let (mut s, st) = solve_bounds(&b, Settings::default());
    assert_eq!(st, Status::Solved);
    let fs: Vec<DVector<f64>> = (0..50).map(|_| &b.qp.f + random_vector(&mut rng, 45, 0.5)).collect();
    let mut bad = b.ub.clone();
    bad[7] = f64::NAN;
    let mut statuses = Vec::with_capacity(fs.len() + 3);
    let allocs = tdectl_testkit::allocations_in(|| {
        for f in &fs {
            statuses.push(s.solve_with_bounds(f, &b.qp.b_eq, &b.qp.l, &b.qp.u, &b.lb, &b.ub));
        }
        s.reset();
        statuses.push(s.solve_with_bounds(&b.qp.f, &b.qp.b_eq, &b.qp.l, &b.qp.u, &b.lb, &b.ub));
        statuses.push(s.solve(&b.qp.f, &b.qp.b_eq, &b.qp.l, &b.qp.u));
        statuses.push(s.solve_with_bounds(&b.qp.f, &b.qp.b_eq, &b.qp.l, &b.qp.u, &b.lb, &bad));
    });
    assert_eq!(allocs, 0);
    let last = statuses.pop().unwrap();
    assert!(statuses.iter().all(|s| *s == Status::Solved), "{statuses:?}");
    assert!(matches!(last, Status::InvalidInput(InputError::NonFinite { matrix: "ub", row: 7, .. })));
}

#[test]
fn bad_bounds_are_rejected_with_a_reason() {
    let h = DMatrix::identity(3, 3);
    let mut s = Solver::new(&h, &DMatrix::zeros(0, 3), &DMatrix::zeros(0, 3), Settings::default()).unwrap();
    let (f, e) = (DVector::from_element(3, 1.0), DVector::zeros(0));
    let lb = DVector::from_vec(vec![0.0, 2.0, f64::NEG_INFINITY]);
    let ub = DVector::from_vec(vec![1.0, 1.0, f64::INFINITY]);
    let st = s.solve_with_bounds(&f, &e, &e, &e, &lb, &ub);
    let err = InputError::CrossedVariableBounds { index: 1, lower: 2.0, upper: 1.0 };
    assert_eq!(st, Status::InvalidInput(err));
    assert_eq!(err.to_string(), "lb[1] = 2 > ub[1] = 1");
    let mut lb2 = lb.clone();
    lb2[1] = f64::NAN;
    let st = s.solve_with_bounds(&f, &e, &e, &e, &lb2, &ub);
    match st {
        Status::InvalidInput(err @ InputError::NonFinite { matrix: "lb", row: 1, .. }) => {
            assert!(err.to_string().starts_with("lb[1, 0]"), "{err}")
        }
        other => panic!("{other:?}"),
    }
    lb2[1] = f64::INFINITY;
    let st = s.solve_with_bounds(&f, &e, &e, &e, &lb2, &ub);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "lb", row: 1, .. })));
    let mut ub2 = ub.clone();
    ub2[1] = 3.0;
    ub2[2] = f64::NAN;
    let st = s.solve_with_bounds(&f, &e, &e, &e, &lb, &ub2);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "ub", row: 2, .. })));
    ub2[2] = f64::NEG_INFINITY;
    let st = s.solve_with_bounds(&f, &e, &e, &e, &lb, &ub2);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "ub", row: 2, .. })));
    let st = s.solve_with_bounds(&f, &e, &e, &e, &DVector::zeros(2), &ub);
    assert!(matches!(st, Status::InvalidInput(InputError::Dimension { matrix: "lb", .. })));
    // Still usable: x = clamp(−f) = (0, 0, −1) with lb = (0, 0, −∞), ub = (1, 1, ∞).
    let lb = DVector::from_vec(vec![0.0, 0.0, f64::NEG_INFINITY]);
    let ub = DVector::from_vec(vec![1.0, 1.0, f64::INFINITY]);
    assert_eq!(s.solve_with_bounds(&f, &e, &e, &e, &lb, &ub), Status::Solved);
    assert!((s.x() - DVector::from_vec(vec![0.0, 0.0, -1.0])).amax() < 1e-12);
    assert_eq!(s.active_set().len(), 2);
    assert!(s.active_set().iter().all(|a| matches!(a, Active::Bound(_, Side::Lower))));
    assert!((s.bound_multipliers() - DVector::from_vec(vec![-1.0, -1.0, 0.0])).amax() < 1e-12);
}
