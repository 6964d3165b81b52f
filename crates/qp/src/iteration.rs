//! The dual active-set iteration: warm start from the previous working set, full and partial
//! dual steps, adding the most violated constraint (a dependent one by the null direction) and
//! keeping the best iterate for an iteration limit.

use crate::factor::axpy;
use crate::{Solver, Status};
use std::time::Instant;

impl Solver {
    /// Runs the iteration; after an iteration limit, reports the best iterate of the solve
    /// instead of the last one.
    pub(crate) fn run(&mut self) -> Status {
        let status = self.run_iterations();
        if matches!(status, Status::IterationLimit | Status::TimeLimit) {
            self.last_viol = self.current_violation();
            if self.best_viol < self.last_viol {
                // Report the best iterate instead of the last.
                self.v.as_mut_slice().copy_from_slice(self.best_v.as_slice());
                self.compute_mv();
            }
        }
        status
    }

    /// The iteration: warm start, then per iteration a dual step on the working set — partial
    /// (a blocking inequality leaves W) or full (the primal iterate moves) — and after a full step
    /// the most violated constraint joins W, until none is violated or the cap is reached.
    pub(crate) fn run_iterations(&mut self) -> Status {
        self.warm_start();
        let mtot = self.m_active();
        loop {
            if self.iterations >= self.cap {
                return Status::IterationLimit;
            }
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                return Status::TimeLimit;
            }
            self.iterations += 1;
            let k = self.w.len();
            if self.partial_step(k) {
                continue;
            }
            self.full_step(k);
            let Some((add, add_s)) = self.most_violated(mtot) else {
                return Status::Solved;
            };
            if let Some(status) = self.add(add, add_s) {
                return status;
            }
        }
    }

    /// Warm start from the previous working set with λ = 0: entries whose bound is now infinite
    /// (or whose row kind changed) leave; the factorization is rebuilt from the first change.
    fn warm_start(&mut self) {
        let mut first = if self.factor_valid { self.w.len() } else { 0 };
        for i in 0..self.w.len() {
            let (k, s) = (self.w[i], self.sgn[i]);
            if !self.bound(k, s).is_finite() {
                first = first.min(i);
            }
        }
        for l in self.lam.iter_mut() {
            *l = 0.0;
        }
        self.factor_valid = true;
        // The primal iterate starts at the unconstrained minimum (λ = 0).
        self.v.as_mut_slice().fill(0.0);
        self.mv.as_mut_slice().fill(0.0);
        self.best_v.as_mut_slice().fill(0.0);
        self.best_viol = self.current_violation();
        self.refactor_from(first);
    }

    /// Solves for λ* on the k working entries (into `lam_star`). If λ* is not dual feasible, moves
    /// λ towards it until the blocking inequality's multiplier reaches zero, removes that entry
    /// and returns true; otherwise returns false and leaves λ unchanged.
    fn partial_step(&mut self, k: usize) -> bool {
        for i in 0..k {
            self.tmp[i] = -self.bound(self.w[i], self.sgn[i]);
        }
        self.ldl_solve(k);
        // Blocking inequality, if λ* is not dual feasible.
        let mut block = usize::MAX;
        let mut alpha = f64::INFINITY;
        for i in 0..k {
            self.lam_star[i] = self.tmp[i];
            if !self.is_eq[self.w[i]] && self.tmp[i] < -self.settings.dual_tolerance {
                let p = self.tmp[i] - self.lam[i];
                let a = if p < 0.0 { (self.lam[i] / -p).max(0.0) } else { 0.0 };
                if a < alpha {
                    alpha = a;
                    block = i;
                }
            }
        }
        if block != usize::MAX {
            let alpha = alpha.min(1.0);
            for i in 0..k {
                self.lam[i] += alpha * (self.lam_star[i] - self.lam[i]);
            }
            self.remove(block);
            return true;
        }
        false
    }

    /// Full step: λ = λ*, v = −Σ λ s M_k, and `mv` = Mv.
    fn full_step(&mut self, k: usize) {
        self.v.as_mut_slice().fill(0.0);
        if k == 0 {
            // v = 0, so Mv = 0: the warm start with an empty working set (the unconstrained
            // minimiser) needs no product.
            self.mv.as_mut_slice().fill(0.0);
            return;
        }
        let n = self.n;
        for i in 0..k {
            self.lam[i] = self.lam_star[i].max(if self.is_eq[self.w[i]] { f64::NEG_INFINITY } else { 0.0 });
            let c = -self.lam[i] * self.sgn[i];
            let wk = self.w[i];
            let s = self.start(wk);
            axpy(c, &self.mt.as_slice()[wk * n + s..(wk + 1) * n], &mut self.v.as_mut_slice()[s..]);
        }
        self.compute_mv();
    }

    /// The most violated constraint outside W (relative to its scale) with its side (+1 upper,
    /// −1 lower), or `None` when every checked constraint holds to the tolerance. Also keeps the
    /// iterate as the best one if its largest absolute violation is the smallest so far.
    fn most_violated(&mut self, mtot: usize) -> Option<(usize, f64)> {
        let mut best = 0.0;
        let mut add = usize::MAX;
        let mut add_s = 0.0;
        let mut viol: f64 = 0.0;
        let ptol = self.settings.primal_tolerance;
        let (mv, lo, hi) = (&self.mv.as_slice()[..mtot], &self.lo[..mtot], &self.hi[..mtot]);
        let (scale, in_w) = (&self.scale[..mtot], &self.in_w[..mtot]);
        for j in 0..mtot {
            let (up, down) = (mv[j] - hi[j], lo[j] - mv[j]);
            // Comparisons in place of f64::max (no NaN here: finite Mv, checked bounds).
            if up > viol {
                viol = up;
            }
            if down > viol {
                viol = down;
            }
            if in_w[j] {
                continue;
            }
            let tol = ptol * scale[j];
            if up > tol && up / scale[j] > best {
                best = up / scale[j];
                add = j;
                add_s = 1.0;
            } else if down > tol && down / scale[j] > best {
                best = down / scale[j];
                add = j;
                add_s = -1.0;
            }
        }
        if viol < self.best_viol {
            self.best_viol = viol;
            self.best_v.as_mut_slice().copy_from_slice(self.v.as_slice());
        }
        if add == usize::MAX {
            return None;
        }
        Some((add, add_s))
    }

    /// Adds constraint j with sign s (λ_j = 0). Handles a dependent row by the null direction.
    pub(crate) fn add(&mut self, j: usize, s: f64) -> Option<Status> {
        let mut lam_j = 0.0;
        loop {
            let p = self.w.len();
            let d = self.factor_row(p, j, s);
            if !self.is_dependent(d, j) && p < self.kmax {
                self.piv[p] = d;
                self.w.push(j);
                self.sgn.push(s);
                self.lam.push(lam_j);
                self.in_w[j] = true;
                return None;
            }
            // Null direction: Δλ_W = −G⁻¹ S M_W (s M_j), Δλ_j = 1 keeps M_Wᵀ S λ + s λ_j M_j fixed.
            for i in 0..p {
                self.tmp[i] = -self.gram(self.w[i], self.sgn[i], j, s);
            }
            self.ldl_solve(p);
            let mut block = usize::MAX;
            let mut alpha = f64::INFINITY;
            for i in 0..p {
                self.dir[i] = self.tmp[i];
                if !self.is_eq[self.w[i]] && self.tmp[i] < 0.0 {
                    let a = (self.lam[i] / -self.tmp[i]).max(0.0);
                    if a < alpha {
                        alpha = a;
                        block = i;
                    }
                }
            }
            if block == usize::MAX {
                return Some(Status::Infeasible);
            }
            // The null step is an iteration of its own: checked before it is taken, so that a
            // solve never does more than the cap (the step leaves v, hence x, unchanged).
            if self.iterations >= self.cap {
                return Some(Status::IterationLimit);
            }
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                return Some(Status::TimeLimit);
            }
            for i in 0..p {
                self.lam[i] += alpha * self.dir[i];
            }
            lam_j += alpha;
            self.remove(block);
            self.iterations += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Settings;
    use nalgebra::{DMatrix, DVector};

    /// After `IterationLimit` the reported violation is the best seen, never above the last
    /// iterate's (kept privately in `last_viol`).
    #[test]
    fn iteration_limit_reports_no_worse_than_the_last_iterate() {
        // min ½‖x‖² − 10·1ᵀx s.t. many rows aᵢx ≤ 1, with growing iteration caps.
        let n = 12;
        let h = DMatrix::<f64>::identity(n, n);
        let c = DMatrix::from_fn(40, n, |i, j| (((i * 7 + j * 13) % 11) as f64 - 3.0) / 5.0);
        let (l, u) = (DVector::from_element(40, f64::NEG_INFINITY), DVector::from_element(40, 1.0));
        let f = DVector::from_element(n, -10.0);
        let b = DVector::zeros(0);
        let mut strictly_better = 0;
        for cap in 1..40 {
            let settings = Settings { max_iterations: cap, ..Settings::default() };
            let mut s = Solver::new(&h, &DMatrix::zeros(0, n), &c, settings).unwrap();
            if s.solve(&f, &b, &l, &u) != Status::IterationLimit {
                break;
            }
            assert!(s.violation() <= s.last_viol, "cap {cap}");
            if s.violation() < s.last_viol {
                strictly_better += 1;
            }
        }
        assert!(strictly_better > 0);
    }
}
