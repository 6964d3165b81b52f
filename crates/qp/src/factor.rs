//! The factorizations set up once per H and per [Aₑ; C]: H = LLᵀ (Cholesky), the columns of
//! M = [Aₑ; C; I]L⁻ᵀ, and the triangular solves with L that the iteration uses.

use crate::check::check_finite;
use crate::{InputError, Solver};
use nalgebra::DMatrix;

/// a·b summed in the order of nalgebra's `dot` on a column (eight accumulators over the whole
/// column, added in pairs, then the tail), so that it is bit-identical to the view's product it
/// replaces, without the view's set-up per call.
pub(crate) fn dot8(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 8];
    let mut i = 0;
    while i + 8 <= n {
        for k in 0..8 {
            acc[k] += a[i + k] * b[i + k];
        }
        i += 8;
    }
    let mut res = 0.0;
    for k in 0..4 {
        res += acc[k] + acc[k + 4];
    }
    while i < n {
        res += a[i] * b[i];
        i += 1;
    }
    res
}

/// y ← y + c·x (the order of nalgebra's `axpy` with b = 1).
pub(crate) fn axpy(c: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += c * xi;
    }
}

/// y ← L⁻¹y (L lower triangular, column-major), column-oriented.
pub(crate) fn solve_l(l: &DMatrix<f64>, y: &mut [f64]) {
    let n = y.len();
    let ls = l.as_slice();
    for j in 0..n {
        let yj = y[j] / ls[j * n + j];
        y[j] = yj;
        for (yi, lij) in y[j + 1..].iter_mut().zip(&ls[j * n + j + 1..(j + 1) * n]) {
            *yi -= lij * yj;
        }
    }
}

/// a·b with four accumulators (no bounds checks in the loop).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let mut i = 0;
    while i + 4 <= n {
        for k in 0..4 {
            acc[k] += a[i + k] * b[i + k];
        }
        i += 4;
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    while i < n {
        s += a[i] * b[i];
        i += 1;
    }
    s
}

/// y ← L⁻ᵀy (L lower triangular, column-major), by contiguous column dot products.
pub(crate) fn solve_lt(l: &DMatrix<f64>, y: &mut [f64]) {
    let n = y.len();
    let ls = l.as_slice();
    for i in (0..n).rev() {
        let (head, tail) = y.split_at_mut(i + 1);
        head[i] = (head[i] - dot(&ls[i * n + i + 1..(i + 1) * n], tail)) / ls[i * n + i];
    }
}

/// y ← L⁻ᵀy, from L's rows (`l_rows[i·n + j]` = L_ij): back substitution with Lᵀ by
/// contiguous updates y[..i] −= yᵢ·L[i, ..i], which have no reduction to wait on (the row-span
/// mode, [`Solver::use_row_spans`]).
pub(crate) fn solve_lt_rows(l_rows: &[f64], y: &mut [f64]) {
    let n = y.len();
    for i in (0..n).rev() {
        let row = &l_rows[i * n..i * n + i + 1];
        let yi = y[i] / row[i];
        y[i] = yi;
        for (yj, &lij) in y[..i].iter_mut().zip(&row[..i]) {
            *yj -= lij * yi;
        }
    }
}

/// a·b summed in order (short spans: no set-up to amortize).
pub(crate) fn dot_short(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Solver {
    /// Cholesky factor of H into `l` and the simple-bound columns L⁻¹eᵢ of `mt`.
    pub(crate) fn factor_hessian(&mut self, h: &DMatrix<f64>) -> Result<(), InputError> {
        let n = self.n;
        check_finite("h", h)?;
        let hs = h.as_slice();
        // max |hᵢⱼ| (as `amax`; no NaN after the check above), by plain comparisons.
        let hmax = hs.iter().fold(0.0, |m: f64, x| if x.abs() > m { x.abs() } else { m });
        for i in 0..n {
            for j in 0..i {
                // h[(i, j)] and h[(j, i)], column-major.
                if !((hs[j * n + i] - hs[i * n + j]).abs() <= 1e-10 * hmax) {
                    return Err(InputError::NotSymmetric { row: i, col: j });
                }
            }
        }
        // Cholesky by hand (left-looking, column-oriented, on L's column-major storage), to name
        // the failing pivot and reject a near-singular H.
        // Only the lower triangle is written and read; the upper stays zero from `new`.
        let ls = self.l.as_mut_slice();
        for j in 0..n {
            for i in j..n {
                ls[j * n + i] = 0.5 * (hs[j * n + i] + hs[i * n + j]);
            }
            let (left, right) = ls.split_at_mut(j * n);
            let col_j = &mut right[j..n];
            for k in 0..j {
                let col_k = &left[k * n + j..(k + 1) * n];
                let ljk = col_k[0];
                if ljk != 0.0 {
                    axpy(-ljk, col_k, col_j);
                }
            }
            let d = col_j[0];
            if !(d > 1e-14 * hmax.max(f64::MIN_POSITIVE)) {
                return Err(InputError::NotPositiveDefinite { row: j });
            }
            let d = d.sqrt();
            col_j[0] = d;
            for x in &mut col_j[1..] {
                *x /= d;
            }
        }
        if self.row_spans {
            self.copy_factor_rows();
        }
        // Bound columns L⁻¹eᵢ: now, or in the row-span mode when an entry first needs them.
        self.col_ready.fill(false);
        if !self.row_spans {
            for i in 0..n {
                self.bound_column(i);
            }
        }
        Ok(())
    }

    /// L's rows into `l_rows` (the row-span mode's solves with Lᵀ).
    pub(crate) fn copy_factor_rows(&mut self) {
        let n = self.n;
        self.l_rows.resize(n * n, 0.0);
        // The lower triangle (the solves read no more), column by column.
        let ls = self.l.as_slice();
        for j in 0..n {
            for (i, &lij) in ls[j * n + j..(j + 1) * n].iter().enumerate() {
                self.l_rows[(j + i) * n + j] = lij;
            }
        }
    }

    /// Column me + mc + i of `mt`, L⁻¹eᵢ (zero above row i), by column-oriented forward
    /// substitution, and its squared norm.
    fn bound_column(&mut self, i: usize) {
        let n = self.n;
        let k = self.me + self.mc + i;
        let ls = self.l.as_slice();
        let col = &mut self.mt.as_mut_slice()[k * n..(k + 1) * n];
        col.fill(0.0);
        col[i] = 1.0;
        for j in i..n {
            let x = col[j] / ls[j * n + j];
            col[j] = x;
            if x != 0.0 && j + 1 < n {
                axpy(-x, &ls[j * n + j + 1..(j + 1) * n], &mut col[j + 1..]);
            }
        }
        self.row_norm2[k] = self.mt.column(k).rows(i, n - i).norm_squared();
        self.col_ready[k] = true;
    }

    /// Columns of mt = L⁻¹ (row k)ᵀ for the rows of Aₑ and C: all of them now, or in the
    /// row-span mode, where the iteration takes the rows' values from the rows themselves, each
    /// when it first enters the working set ([`Solver::ensure_column`]). A step that activates
    /// three of a hundred rows then transforms three.
    pub(crate) fn load_rows(&mut self) -> Result<(), InputError> {
        let mtot = self.me + self.mc;
        self.col_ready[..mtot].fill(false);
        if !self.row_spans {
            for k in 0..mtot {
                self.row_column(k);
            }
        }
        self.factor_valid = false;
        Ok(())
    }

    /// Column k of `mt` and its squared norm, unless they are up to date for the current L and
    /// rows. Every working entry passes here before its column is read.
    pub(crate) fn ensure_column(&mut self, k: usize) {
        if self.col_ready[k] {
            return;
        }
        let mtot = self.me + self.mc;
        if k < mtot {
            self.row_column(k);
        } else {
            self.bound_column(k - mtot);
        }
    }

    /// Column k < me + mc of `mt`. A sparse row is a combination of the bound columns L⁻¹eⱼ
    /// (nnz·n flops); a dense one takes a forward substitution (n²/2).
    fn row_column(&mut self, k: usize) {
        let (n, mtot) = (self.n, self.me + self.mc);
        // Row k of the column-major [Aₑ; C] is rows[j·mtot + k], j = 0..n.
        let nnz = (0..n).filter(|&j| self.rows.as_slice()[j * mtot + k] != 0.0).count();
        if 2 * nnz < n {
            for j in 0..n {
                if self.rows.as_slice()[j * mtot + k] != 0.0 {
                    self.ensure_column(mtot + j);
                }
            }
            let (head, bound_part) = self.mt.as_mut_slice().split_at_mut(mtot * n);
            let col = &mut head[k * n..(k + 1) * n];
            col.fill(0.0);
            let rows = self.rows.as_slice();
            for j in 0..n {
                let c = rows[j * mtot + k];
                if c != 0.0 {
                    // L⁻¹eⱼ vanishes above row j.
                    axpy(c, &bound_part[j * n + j..(j + 1) * n], &mut col[j..]);
                }
            }
        } else {
            let ls = self.l.as_slice();
            let rows = self.rows.as_slice();
            let col = &mut self.mt.as_mut_slice()[k * n..(k + 1) * n];
            for (j, x) in col.iter_mut().enumerate() {
                *x = rows[j * mtot + k];
            }
            for i in 0..n {
                let x = col[i] / ls[i * n + i];
                col[i] = x;
                if x != 0.0 {
                    for (c, &lri) in col[i + 1..].iter_mut().zip(&ls[i * n + i + 1..(i + 1) * n]) {
                        *c -= x * lri;
                    }
                }
            }
        }
        self.row_norm2[k] = self.mt.column(k).norm_squared();
        self.col_ready[k] = true;
    }
}
