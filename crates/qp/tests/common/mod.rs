//! Shared test support: random problems, the Clarabel reference and a KKT checker.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tdectl_qp::Solver;

/// A QP instance: min ½xᵀHx + fᵀx, a_eq x = b_eq, l ≤ Cx ≤ u.
#[derive(Clone, Debug)]
pub struct Qp {
    pub h: DMatrix<f64>,
    pub f: DVector<f64>,
    pub a_eq: DMatrix<f64>,
    pub b_eq: DVector<f64>,
    pub c: DMatrix<f64>,
    pub l: DVector<f64>,
    pub u: DVector<f64>,
}

pub fn random_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.gen_range(-1.0..1.0))
}

pub fn random_vector(rng: &mut ChaCha8Rng, r: usize, scale: f64) -> DVector<f64> {
    DVector::from_fn(r, |_, _| rng.gen_range(-scale..scale))
}

/// Random SPD H with condition number up to ~1e3.
pub fn random_spd(rng: &mut ChaCha8Rng, n: usize) -> DMatrix<f64> {
    let b = random_matrix(rng, n, n);
    let h = b.transpose() * &b / n as f64 + DMatrix::identity(n, n) * rng.gen_range(0.01..1.0);
    (&h + h.transpose()) * 0.5
}

/// A random feasible problem: n variables, `me` equalities (some dependent if `dependent`),
/// bounds on a random subset of variables and `mg` general rows; some rows with l = u, some
/// one-sided, some duplicated; the bounds contain a random point x0 (some tightly).
pub fn random_feasible(rng: &mut ChaCha8Rng, n: usize, me: usize, mg: usize, nb: usize) -> Qp {
    let h = random_spd(rng, n);
    let x0 = random_vector(rng, n, 1.0);
    let mut a_eq = random_matrix(rng, me, n);
    if me >= 3 && rng.gen_bool(0.3) {
        // A dependent (consistent) equality.
        let r = a_eq.row(0) + a_eq.row(1) * 2.0;
        a_eq.set_row(me - 1, &r);
    }
    let b_eq = &a_eq * &x0;
    let m = nb + mg;
    let mut c = DMatrix::zeros(m, n);
    for i in 0..nb {
        c[(i, rng.gen_range(0..n))] = 1.0;
    }
    for i in nb..m {
        let r = random_matrix(rng, 1, n);
        c.set_row(i, &r.row(0));
        if i > nb && rng.gen_bool(0.05) {
            // Duplicate (possibly scaled) row.
            let s = if rng.gen_bool(0.5) { 1.0 } else { -2.0 };
            let r = c.row(i - 1) * s;
            c.set_row(i, &r);
        }
    }
    let cx = &c * &x0;
    let mut l = DVector::zeros(m);
    let mut u = DVector::zeros(m);
    for i in 0..m {
        let t: f64 = rng.gen();
        let lo = cx[i] - if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0..1.0) };
        let hi = cx[i] + if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0..1.0) };
        if t < 0.05 {
            l[i] = cx[i];
            u[i] = cx[i];
        } else if t < 0.2 {
            l[i] = f64::NEG_INFINITY;
            u[i] = hi;
        } else if t < 0.3 {
            l[i] = lo;
            u[i] = f64::INFINITY;
        } else if t < 0.32 {
            l[i] = f64::NEG_INFINITY;
            u[i] = f64::INFINITY;
        } else {
            l[i] = lo;
            u[i] = hi;
        }
    }
    // Duplicated rows: consistent bounds (the scaled copy gets the scaled bounds).
    for i in nb + 1..m {
        let ri = c.row(i).clone_owned();
        let rp = c.row(i - 1).clone_owned();
        if (&ri - &rp).amax() == 0.0 {
            l[i] = l[i - 1];
            u[i] = u[i - 1];
        } else if (&ri + &rp * 2.0).amax() == 0.0 {
            l[i] = -2.0 * u[i - 1];
            u[i] = -2.0 * l[i - 1];
        }
    }
    let f = random_vector(rng, n, 1.0) * rng.gen_range(0.1..10.0);
    Qp { h, f, a_eq, b_eq, c, l, u }
}

/// Clarabel's solution, or None if it does not report Solved.
pub fn clarabel(qp: &Qp) -> Option<DVector<f64>> {
    let none = DVector::zeros(0);
    tdectl_testkit::clarabel_solve(tdectl_testkit::QpRef {
        h: &qp.h,
        f: &qp.f,
        a_eq: &qp.a_eq,
        b_eq: &qp.b_eq,
        c: &qp.c,
        l: &qp.l,
        u: &qp.u,
        lb: &none,
        ub: &none,
    })
}

/// KKT residuals of the solver's answer: (stationarity, primal, dual, complementarity), each
/// scaled to be dimensionless.
pub fn kkt(qp: &Qp, s: &Solver) -> [f64; 4] {
    let x = s.x();
    let (ye, yr) = (s.eq_multipliers(), s.row_multipliers());
    let g = &qp.h * x + &qp.f + qp.a_eq.transpose() * ye + qp.c.transpose() * yr;
    let scale = 1.0 + qp.f.amax() + (&qp.h * x).amax();
    let stat = g.amax() / scale;
    let mut primal: f64 = 0.0;
    let ax = &qp.a_eq * x;
    for i in 0..ax.len() {
        primal = primal.max((ax[i] - qp.b_eq[i]).abs() / (1.0 + qp.b_eq[i].abs()));
    }
    let cx = &qp.c * x;
    let mut dual: f64 = 0.0;
    let mut comp: f64 = 0.0;
    for i in 0..cx.len() {
        if qp.u[i].is_finite() {
            primal = primal.max((cx[i] - qp.u[i]) / (1.0 + qp.u[i].abs()));
        }
        if qp.l[i].is_finite() {
            primal = primal.max((qp.l[i] - cx[i]) / (1.0 + qp.l[i].abs()));
        }
        let y = yr[i];
        if y > 0.0 {
            if qp.u[i].is_finite() {
                comp = comp.max(y * (qp.u[i] - cx[i]).abs() / scale);
            } else {
                dual = dual.max(y / scale);
            }
        } else if y < 0.0 {
            if qp.l[i].is_finite() {
                comp = comp.max(-y * (cx[i] - qp.l[i]).abs() / scale);
            } else {
                dual = dual.max(-y / scale);
            }
        }
    }
    [stat, primal, dual, comp]
}
