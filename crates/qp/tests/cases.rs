//! Infeasible, degenerate and invalid problems; iteration limit; constraint updates; no allocation.

use crate::common::{clarabel, kkt, random_feasible, random_matrix, random_spd, random_vector, Qp};
use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdectl_qp::{Active, InputError, Settings, Side, Solver, Status};

fn solve(qp: &Qp) -> (Solver, Status) {
    let mut s = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
    let st = s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u);
    (s, st)
}

fn assert_kkt(qp: &Qp, s: &Solver, what: &str) {
    let r = kkt(qp, s);
    assert!(r.iter().all(|&v| v <= 1e-8), "{what}: KKT residuals {r:?}");
}

#[test]
fn random_infeasible_problems_are_reported_infeasible() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..300 {
        let n = rng.gen_range(1..=20);
        let me = rng.gen_range(0..=n / 3);
        let nb = rng.gen_range(0..=n);
        let mg = rng.gen_range(2..=3 * n + 2);
        let mut qp = random_feasible(&mut rng, n, me, mg, nb);
        let m = nb + mg;
        match case % 3 {
            0 => {
                // Two copies of a row (one scaled) with disjoint intervals.
                let (i, j) = (m - 2, m - 1);
                let r = qp.c.row(i) * -3.0;
                qp.c.set_row(j, &r);
                let t = (qp.c.row(i) * random_vector(&mut rng, n, 1.0))[0];
                qp.l[i] = f64::NEG_INFINITY;
                qp.u[i] = t;
                // −3 c x ≤ −3(t + δ)  ⇔  c x ≥ t + δ.
                let d = rng.gen_range(1e-3..1.0);
                qp.l[j] = f64::NEG_INFINITY;
                qp.u[j] = -3.0 * (t + d);
            }
            1 => {
                // Rows whose sum is bounded above by less than the bound below.
                let (i, j) = (m - 1, m - 2);
                let r = qp.c.row(i) + qp.c.row(j);
                let x = random_vector(&mut rng, n, 1.0);
                let ci = (qp.c.row(i) * &x)[0];
                let cj = (qp.c.row(j) * &x)[0];
                qp.l[i] = f64::NEG_INFINITY;
                qp.u[i] = ci;
                qp.l[j] = f64::NEG_INFINITY;
                qp.u[j] = cj;
                qp.c = qp.c.clone().insert_row(m, 0.0);
                qp.c.set_row(m, &r);
                qp.l = qp.l.clone().push(ci + cj + rng.gen_range(1e-3..1.0));
                qp.u = qp.u.clone().push(f64::INFINITY);
            }
            _ => {
                // Inconsistent dependent equalities.
                let r = random_matrix(&mut rng, 1, n);
                let me = qp.a_eq.nrows();
                qp.a_eq = qp.a_eq.clone().insert_rows(me, 2, 0.0);
                qp.a_eq.set_row(me, &r.row(0));
                let r2 = r.row(0) * 2.0;
                qp.a_eq.set_row(me + 1, &r2);
                let b = rng.gen_range(-1.0..1.0);
                qp.b_eq = qp.b_eq.clone().push(b).push(2.0 * b + rng.gen_range(1e-3..1.0));
            }
        }
        let (_, st) = solve(&qp);
        assert_eq!(st, Status::Infeasible, "case {case}");
        assert!(clarabel(&qp).is_none(), "case {case}: Clarabel solved it");
    }
}

#[test]
fn degenerate_problems_are_solved() {
    // More active constraints than variables at a vertex: x = (1, 1), five rows through it.
    let h = DMatrix::identity(2, 2);
    let c = dmatrix![1.0, 0.0; 0.0, 1.0; 1.0, 1.0; 2.0, 2.0; 1.0, 2.0; 1.0, 0.0];
    let qp = Qp {
        h: h.clone(),
        f: dvector![-5.0, -5.0],
        a_eq: DMatrix::zeros(0, 2),
        b_eq: DVector::zeros(0),
        c: c.clone(),
        l: dvector![f64::NEG_INFINITY, -10.0, -10.0, -10.0, -10.0, -10.0],
        u: dvector![1.0, 1.0, 2.0, 4.0, 3.0, 1.0],
    };
    let (s, st) = solve(&qp);
    assert_eq!(st, Status::Solved);
    assert!((s.x() - dvector![1.0, 1.0]).amax() < 1e-12);
    assert_kkt(&qp, &s, "vertex");

    // Dependent consistent equalities (row 2 = row 0 + row 1, twice) and a duplicate row of C.
    let a_eq = dmatrix![1.0, 0.0, 1.0; 0.0, 1.0, 1.0; 1.0, 1.0, 2.0; 1.0, 1.0, 2.0];
    let x0 = dvector![0.3, -0.2, 0.5];
    let b_eq = &a_eq * &x0;
    let c = dmatrix![1.0, 1.0, 1.0; 1.0, 1.0, 1.0; -1.0, -1.0, -1.0];
    let qp = Qp {
        h: random_spd(&mut ChaCha8Rng::seed_from_u64(1), 3),
        f: dvector![3.0, 1.0, -2.0],
        a_eq,
        b_eq,
        c,
        l: dvector![0.0, 0.0, -0.6],
        u: dvector![0.6, 0.6, 0.0],
    };
    let (s, st) = solve(&qp);
    assert_eq!(st, Status::Solved);
    assert_kkt(&qp, &s, "dependent equalities");
    let xr = clarabel(&qp).unwrap();
    assert!((s.x() - xr).amax() < 1e-6);

    // Weakly active constraints: the unconstrained minimum lies on the boundary of many rows.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for case in 0..200 {
        let n = rng.gen_range(1..=12);
        let m = rng.gen_range(1..=3 * n);
        let h = random_spd(&mut rng, n);
        let x0 = random_vector(&mut rng, n, 1.0);
        let f = -(&h * &x0);
        let c = random_matrix(&mut rng, m, n);
        let cx = &c * &x0;
        let l = DVector::from_fn(m, |i, _| if i % 2 == 0 { cx[i] } else { cx[i] - 1.0 });
        let u = DVector::from_fn(m, |i, _| if i % 3 == 0 { cx[i] } else { cx[i] + 1.0 });
        // Plus a strongly active row, so the solution moves off x0 along the others.
        let qp = Qp { h, f, a_eq: DMatrix::zeros(0, n), b_eq: DVector::zeros(0), c, l, u };
        let (s, st) = solve(&qp);
        assert_eq!(st, Status::Solved, "case {case}");
        assert!((s.x() - &x0).amax() < 1e-9, "case {case}");
        assert_kkt(&qp, &s, "weakly active");
    }

    // Many duplicated and scaled rows in random problems.
    for case in 0..200 {
        let n = rng.gen_range(2..=10);
        let me = rng.gen_range(0..=n / 2);
        let mut qp = random_feasible(&mut rng, n, me, 3 * n, n);
        let m = qp.c.nrows();
        let extra = rng.gen_range(1..=m);
        let mut c = qp.c.clone().insert_rows(m, extra, 0.0);
        let mut l = qp.l.clone().resize_vertically(m + extra, 0.0);
        let mut u = qp.u.clone().resize_vertically(m + extra, 0.0);
        for k in 0..extra {
            let i = rng.gen_range(0..m);
            let sc: f64 = rng.gen_range(0.5..2.0);
            let r = qp.c.row(i) * sc;
            c.set_row(m + k, &r);
            l[m + k] = sc * qp.l[i];
            u[m + k] = sc * qp.u[i];
        }
        qp.c = c;
        qp.l = l;
        qp.u = u;
        qp.f *= 10.0;
        let (s, st) = solve(&qp);
        assert_eq!(st, Status::Solved, "duplicates case {case}");
        assert_kkt(&qp, &s, "duplicates");
        let xr = clarabel(&qp).unwrap();
        assert!((s.x() - xr).amax() / (1.0 + s.x().amax()) < 1e-6, "duplicates case {case}");
    }
}

#[test]
fn bad_input_is_rejected_with_a_reason() {
    let h = DMatrix::identity(2, 2);
    let a = DMatrix::zeros(0, 2);
    let c = dmatrix![1.0, 0.0];
    let s = Settings::default();
    let e = Solver::new(&dmatrix![1.0, 2.0; 2.0, 1.0], &a, &c, s).unwrap_err();
    assert_eq!(e, InputError::NotPositiveDefinite { row: 1 });
    assert!(e.to_string().contains("row 1"));
    let e = Solver::new(&dmatrix![1.0, 0.5; 0.0, 1.0], &a, &c, s).unwrap_err();
    assert_eq!(e, InputError::NotSymmetric { row: 1, col: 0 });
    let e = Solver::new(&dmatrix![1.0, f64::NAN; f64::NAN, 1.0], &a, &c, s).unwrap_err();
    assert!(matches!(e, InputError::NonFinite { matrix: "h", row: 0, col: 1, .. }), "{e}");
    let e = Solver::new(&h, &a, &dmatrix![1.0, 0.0; 0.0, f64::INFINITY], s).unwrap_err();
    assert!(matches!(e, InputError::NonFinite { matrix: "c", row: 1, col: 1, .. }), "{e}");
    assert!(e.to_string().starts_with("c[1, 1]"), "{e}");
    let e = Solver::new(&h, &DMatrix::zeros(1, 3), &c, s).unwrap_err();
    assert!(matches!(e, InputError::Dimension { matrix: "a_eq", .. }), "{e}");
    let e = Solver::new(&h, &a, &c, Settings { primal_tolerance: f64::NAN, ..s }).unwrap_err();
    assert_eq!(e, InputError::InvalidSetting { field: "primal_tolerance" });

    let mut sv = Solver::new(&h, &a, &c, s).unwrap();
    let (b, f) = (DVector::zeros(0), dvector![1.0, 1.0]);
    let st = sv.solve(&f, &b, &dvector![1.0], &dvector![0.0]);
    assert_eq!(st, Status::InvalidInput(InputError::CrossedBounds { row: 0, lower: 1.0, upper: 0.0 }));
    let st = sv.solve(&dvector![1.0, f64::NAN], &b, &dvector![0.0], &dvector![1.0]);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "f", row: 1, .. })));
    let st = sv.solve(&f, &b, &dvector![f64::NAN], &dvector![1.0]);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "l", row: 0, .. })));
    let st = sv.solve(&f, &b, &dvector![0.0], &dvector![f64::NEG_INFINITY]);
    assert!(matches!(st, Status::InvalidInput(InputError::NonFinite { matrix: "u", row: 0, .. })));
    let st = sv.solve(&dvector![1.0], &b, &dvector![0.0], &dvector![1.0]);
    assert!(matches!(st, Status::InvalidInput(InputError::Dimension { matrix: "f", .. })));
    let e = sv.update_constraints(&a, &dmatrix![1.0, 0.0; 0.0, 1.0]).unwrap_err();
    assert!(matches!(e, InputError::Dimension { matrix: "c", .. }));
    // Still usable.
    assert_eq!(sv.solve(&f, &b, &dvector![0.0], &dvector![1.0]), Status::Solved);
    assert_eq!(sv.active_set(), &[Active::Row(0, Side::Lower)]);
    assert!((sv.row_multipliers()[0] + 1.0).abs() < 1e-12);
}

#[test]
fn iteration_limit_returns_the_iterate_and_its_violation() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let qp = random_feasible(&mut rng, 30, 5, 100, 30);
    let mut s =
        Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings { max_iterations: 3, ..Settings::default() }).unwrap();
    assert_eq!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::IterationLimit);
    assert_eq!(s.iterations(), 3);
    assert!(s.violation() > 1e-6);
    let mut full = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
    assert_eq!(full.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
    assert!(full.violation() < 1e-9);
}

#[test]
fn iteration_limit_returns_the_best_iterate() {
    // A problem that needs many iterations, stopped at every cap below that count.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let qp = random_feasible(&mut rng, 30, 5, 100, 30);
    let mut full = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
    assert_eq!(full.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
    let needed = full.iterations();
    assert!(needed >= 20, "only {needed} iterations");
    let mut previous = f64::INFINITY;
    for cap in 1..needed {
        let settings = Settings { max_iterations: cap, ..Settings::default() };
        let mut s = Solver::new(&qp.h, &qp.a_eq, &qp.c, settings).unwrap();
        assert_eq!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::IterationLimit, "cap {cap}");
        // The violation of x() itself, from the problem data.
        let x = s.x();
        let mut viol: f64 = 0.0;
        let (ax, cx) = (&qp.a_eq * x, &qp.c * x);
        for i in 0..ax.len() {
            viol = viol.max((ax[i] - qp.b_eq[i]).abs());
        }
        for i in 0..cx.len() {
            viol = viol.max(cx[i] - qp.u[i]).max(qp.l[i] - cx[i]);
        }
        let tol = 1e-9 * (1.0 + viol);
        assert!((viol - s.violation()).abs() <= tol, "cap {cap}: {viol:e} vs {:e}", s.violation());
        // The best over a growing set of iterates never increases (the last iterate's does).
        assert!(s.violation() <= previous, "cap {cap}: {:e} > {previous:e}", s.violation());
        previous = s.violation();
    }
}

#[test]
fn update_constraints_and_warm_start() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for case in 0..100 {
        let n = rng.gen_range(2..=20);
        let qp = random_feasible(&mut rng, n, n / 4, 3 * n, n);
        let (mut s, st) = solve(&qp);
        assert_eq!(st, Status::Solved);
        // New C rows: perturb, with bounds still containing the old solution's neighbourhood.
        let c2 = &qp.c + random_matrix(&mut rng, qp.c.nrows(), n) * 0.05;
        let x = s.x().clone();
        let cx = &c2 * &x;
        let l2 =
            DVector::from_fn(cx.len(), |i, _| if qp.l[i].is_finite() { cx[i].min(qp.l[i]) } else { qp.l[i] });
        let u2 =
            DVector::from_fn(cx.len(), |i, _| if qp.u[i].is_finite() { cx[i].max(qp.u[i]) } else { qp.u[i] });
        let qp2 = Qp { c: c2.clone(), l: l2.clone(), u: u2.clone(), ..qp.clone() };
        s.update_constraints(&qp.a_eq, &c2).unwrap();
        assert_eq!(s.solve(&qp.f, &qp.b_eq, &l2, &u2), Status::Solved, "case {case}");
        assert_kkt(&qp2, &s, "updated");
        let (cold, _) = solve(&qp2);
        assert!((s.x() - cold.x()).amax() / (1.0 + cold.x().amax()) < 1e-9, "case {case}");
        s.reset();
        assert_eq!(s.solve(&qp.f, &qp.b_eq, &l2, &u2), Status::Solved);
    }
}

#[test]
fn warm_solve_does_not_allocate() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let qp = random_feasible(&mut rng, 45, 0, 100, 30);
    let mut s = Solver::new(&qp.h, &qp.a_eq, &qp.c, Settings::default()).unwrap();
    let mut fs: Vec<DVector<f64>> = (0..50).map(|_| &qp.f + random_vector(&mut rng, 45, 0.5)).collect();
    fs.insert(0, qp.f.clone());
    assert_eq!(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u), Status::Solved);
    let mut statuses = Vec::with_capacity(fs.len() + 1);
    let allocs = tdectl_testkit::allocations_in(|| {
        for f in &fs {
            statuses.push(s.solve(f, &qp.b_eq, &qp.l, &qp.u));
        }
        // Also a cold start.
        s.reset();
        statuses.push(s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u));
    });
    assert_eq!(allocs, 0);
    assert!(statuses.iter().all(|s| *s == Status::Solved));
    // New rows, an invalid input and an infeasible one do not allocate either.
    let c2 = &qp.c * 1.01;
    let mut bad = qp.l.clone();
    bad[3] = f64::NAN;
    let (mut l3, mut u3) = (qp.l.clone(), qp.u.clone());
    let row = qp.c.nrows() - 1;
    l3[row] = 1e6;
    u3[row] = 2e6;
    let mut out = [Status::Solved; 3];
    let allocs = tdectl_testkit::allocations_in(|| {
        s.update_constraints(&qp.a_eq, &c2).unwrap();
        out[0] = s.solve(&qp.f, &qp.b_eq, &qp.l, &qp.u);
        out[1] = s.solve(&qp.f, &qp.b_eq, &bad, &qp.u);
        out[2] = s.solve(&qp.f, &qp.b_eq, &l3, &u3);
    });
    assert_eq!(allocs, 0);
    assert_eq!(out[0], Status::Solved);
    assert!(matches!(out[1], Status::InvalidInput(InputError::NonFinite { matrix: "l", row: 3, .. })));
    assert_eq!(out[2], Status::Infeasible);
}
