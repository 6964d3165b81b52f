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
        let hmax = h.amax();
        for i in 0..n {
            for j in 0..i {
                if !((h[(i, j)] - h[(j, i)]).abs() <= 1e-10 * hmax) {
                    return Err(InputError::NotSymmetric { row: i, col: j });
                }
            }
        }
        // Cholesky by hand (left-looking, column-oriented), to name the failing pivot and reject
        // a near-singular H.
        let l = &mut self.l;
        l.fill(0.0);
        for j in 0..n {
            for i in j..n {
                l[(i, j)] = 0.5 * (h[(i, j)] + h[(j, i)]);
            }
            for k in 0..j {
                let ljk = l[(j, k)];
                if ljk != 0.0 {
                    let (left, mut right) = l.columns_range_pair_mut(k, j);
                    right.rows_mut(j, n - j).axpy(-ljk, &left.rows(j, n - j), 1.0);
                }
            }
            let d = l[(j, j)];
            if !(d > 1e-14 * hmax.max(f64::MIN_POSITIVE)) {
                return Err(InputError::NotPositiveDefinite { row: j });
            }
            let d = d.sqrt();
            l[(j, j)] = d;
            for i in j + 1..n {
                l[(i, j)] /= d;
            }
        }
        if self.row_spans {
            self.copy_factor_rows();
        }
        let mtot = self.me + self.mc;
        // Bound columns L⁻¹eᵢ (zero above row i), column-oriented forward substitution.
        for i in 0..n {
            let k = mtot + i;
            self.mt.column_mut(k).fill(0.0);
            self.mt[(i, k)] = 1.0;
            for j in i..n {
                let x = self.mt[(j, k)] / self.l[(j, j)];
                self.mt[(j, k)] = x;
                if x != 0.0 && j + 1 < n {
                    let mut col = self.mt.column_mut(k);
                    col.rows_mut(j + 1, n - j - 1).axpy(-x, &self.l.column(j).rows(j + 1, n - j - 1), 1.0);
                }
            }
            self.row_norm2[k] = self.mt.column(k).rows(i, n - i).norm_squared();
        }
        Ok(())
    }

    /// L's rows into `l_rows` (the row-span mode's solves with Lᵀ).
    pub(crate) fn copy_factor_rows(&mut self) {
        let n = self.n;
        self.l_rows.resize(n * n, 0.0);
        for i in 0..n {
            for j in 0..n {
                self.l_rows[i * n + j] = self.l[(i, j)];
            }
        }
    }

    /// Columns of mt = L⁻¹ (row k)ᵀ for the rows of Aₑ and C. A sparse row is a combination of
    /// the bound columns L⁻¹eⱼ (nnz·n flops); a dense one takes a forward substitution (n²/2).
    pub(crate) fn load_rows(&mut self) -> Result<(), InputError> {
        let (n, mtot) = (self.n, self.me + self.mc);
        for k in 0..mtot {
            let nnz = (0..n).filter(|&j| self.rows[(k, j)] != 0.0).count();
            if 2 * nnz < n {
                let (rows_part, bound_part) = self.mt.columns_range_pair_mut(k, mtot..mtot + n);
                let mut col = rows_part;
                col.fill(0.0);
                for j in 0..n {
                    let c = self.rows[(k, j)];
                    if c != 0.0 {
                        // L⁻¹eⱼ vanishes above row j.
                        col.rows_mut(j, n - j).axpy(c, &bound_part.column(j).rows(j, n - j), 1.0);
                    }
                }
            } else {
                for j in 0..n {
                    self.mt[(j, k)] = self.rows[(k, j)];
                }
                for i in 0..n {
                    let x = self.mt[(i, k)] / self.l[(i, i)];
                    self.mt[(i, k)] = x;
                    if x != 0.0 {
                        for r in i + 1..n {
                            self.mt[(r, k)] -= x * self.l[(r, i)];
                        }
                    }
                }
            }
            self.row_norm2[k] = self.mt.column(k).norm_squared();
        }
        self.factor_valid = false;
        Ok(())
    }
}
