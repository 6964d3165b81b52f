//! The working set W and the LDLᵀ factor of its signed Gram matrix G = S M_W M_Wᵀ S: bounds and
//! rows of working entries, products with M, factorizing a new row, solving with G, removing an
//! entry and refactoring after it.

use crate::factor::{dot8, dot_short, solve_lt, solve_lt_rows};
use crate::Solver;

impl Solver {
    /// Bound b_w of working entry (k, s): s·M_k v ≤ b.
    pub(crate) fn bound(&self, k: usize, s: f64) -> f64 {
        if s > 0.0 {
            self.hi[k]
        } else {
            -self.lo[k]
        }
    }

    /// First possibly nonzero entry of column k of `mt` (bound columns are zero above i).
    pub(crate) fn start(&self, k: usize) -> usize {
        k.saturating_sub(self.me + self.mc)
    }

    /// Constraints checked in this solve (the simple bounds only if given).
    pub(crate) fn m_active(&self) -> usize {
        self.me + self.mc + if self.bounds_on { self.n } else { 0 }
    }

    /// Signed Gram entry ⟨s_a M_a, s_b M_b⟩.
    pub(crate) fn gram(&self, a: usize, sa: f64, b: usize, sb: f64) -> f64 {
        let (s, n) = (self.start(a).max(self.start(b)), self.n);
        let mt = self.mt.as_slice();
        sa * sb * dot8(&mt[a * n + s..(a + 1) * n], &mt[b * n + s..(b + 1) * n])
    }

    /// `mv` = Mv: a product for the general rows, one triangular solve (x + xw = L⁻ᵀv) for the
    /// simple bounds; in the row-span mode each row as a_k·(L⁻ᵀv) over its span, so that the
    /// rows of M are needed only for the working entries.
    pub(crate) fn compute_mv(&mut self) {
        let (mg, n) = (self.me + self.mc, self.n);
        if self.row_spans {
            let (rows, t) = self.mv.as_mut_slice().split_at_mut(mg);
            let t = &mut t[..n];
            t.copy_from_slice(self.v.as_slice());
            solve_lt_rows(&self.l_rows, t);
            for (k, (mvk, &(first, last))) in rows.iter_mut().zip(&self.row_span).enumerate() {
                *mvk = dot_short(&self.rows_rm[k * n + first..k * n + last], &t[first..last]);
            }
            return;
        }
        let (mt, v) = (self.mt.as_slice(), self.v.as_slice());
        for (mvk, col) in self.mv.as_mut_slice()[..mg].iter_mut().zip(mt.chunks_exact(n)) {
            *mvk = dot8(col, v);
        }
        if self.bounds_on {
            let t = &mut self.mv.as_mut_slice()[mg..mg + n];
            t.copy_from_slice(self.v.as_slice());
            solve_lt(&self.l, t);
        }
    }

    /// Largest violation of the current `mv` over the checked constraints (≥ 0).
    pub(crate) fn current_violation(&self) -> f64 {
        let m = self.m_active();
        let mv = &self.mv.as_slice()[..m];
        let mut viol: f64 = 0.0;
        // Plain comparisons: no NaN here (finite Mv, bounds checked at load), and f64::max's NaN
        // handling costs more than the rest of the loop.
        for ((&x, &lo), &hi) in mv.iter().zip(&self.lo[..m]).zip(&self.hi[..m]) {
            let d = if x - hi > lo - x { x - hi } else { lo - x };
            if d > viol {
                viol = d;
            }
        }
        viol
    }

    /// Computes row `p` of the LDLᵀ factor for working entry p (entries < p factorized).
    /// Returns the pivot (not stored if it is a dependency).
    pub(crate) fn factor_row(&mut self, p: usize, k: usize, s: f64) -> f64 {
        self.ensure_column(k);
        let km = self.kmax + 1;
        for i in 0..p {
            let mut g = self.gram(self.w[i], self.sgn[i], k, s);
            for j in 0..i {
                g -= self.ldl[p * km + j] * self.piv[j] * self.ldl[i * km + j];
            }
            self.ldl[p * km + i] = g / self.piv[i];
        }
        let mut d = self.row_norm2[k];
        for j in 0..p {
            let z = self.ldl[p * km + j];
            d -= z * z * self.piv[j];
        }
        d
    }

    pub(crate) fn is_dependent(&self, d: f64, k: usize) -> bool {
        !(d > self.settings.dependency_tolerance * self.row_norm2[k])
    }

    /// Solves G z = rhs in place (rhs in `tmp[0..k]`), k = |W|.
    pub(crate) fn ldl_solve(&mut self, k: usize) {
        let km = self.kmax + 1;
        for i in 0..k {
            let mut s = self.tmp[i];
            for j in 0..i {
                s -= self.ldl[i * km + j] * self.tmp[j];
            }
            self.tmp[i] = s;
        }
        for i in 0..k {
            self.tmp[i] /= self.piv[i];
        }
        for i in (0..k).rev() {
            let mut s = self.tmp[i];
            for j in i + 1..k {
                s -= self.ldl[j * km + i] * self.tmp[j];
            }
            self.tmp[i] = s;
        }
    }

    /// Removes working entry p and refactors the rows after it. A remaining row that became
    /// numerically dependent (impossible in exact arithmetic) is dropped too, with its multiplier.
    pub(crate) fn remove(&mut self, p: usize) {
        self.drop_entry(p);
        self.refactor_from(p);
    }

    /// Takes working entry i (and its multiplier) out of the working set.
    pub(crate) fn drop_entry(&mut self, i: usize) {
        self.in_w[self.w[i]] = false;
        self.w.remove(i);
        self.sgn.remove(i);
        self.lam.remove(i);
    }

    /// Refactors the working rows from position i on. A row whose active bound is infinite, or
    /// that became numerically dependent (impossible in exact arithmetic for a subset of
    /// independent rows), is dropped with its multiplier.
    pub(crate) fn refactor_from(&mut self, mut i: usize) {
        while i < self.w.len() {
            let (k, s) = (self.w[i], self.sgn[i]);
            let d = if self.bound(k, s).is_finite() { self.factor_row(i, k, s) } else { 0.0 };
            if self.is_dependent(d, k) {
                self.drop_entry(i);
                continue;
            }
            self.piv[i] = d;
            i += 1;
        }
    }
}
