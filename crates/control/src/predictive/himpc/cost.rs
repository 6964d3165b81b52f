//! A level's cost (4.30) as H and f by Kronecker products (Remark 22): J is held over the
//! horizon, so the task rows' prediction weights w(j, s) are constant and per group of rows with
//! equal K_P, K_V the Hessian is (Σ_j w w) ⊗ Σ_r q_r (g_r Z)(g_r Z)ᵀ. The same code forms the full
//! problem (Z = I, U* = 0) and the null-space one (U = U* + (I_N ⊗ Z_p)V).

use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// Rows priced in a level's cost, in the variables V.
pub(super) struct RowCost<'a> {
    /// g_r Z per row (m × p).
    pub gz: &'a DMatrix<f64>,
    /// w(j, s) per row, [(j·N + s)·m + k], and Σ_j w(j, s) w(j, s'), [(s·N + s')·m + k].
    pub w: &'a [f64],
    pub ww: &'a [f64],
    /// e_{j+1} at V = 0, [j·m + k].
    pub e: &'a [f64],
    /// Each row's weight within Qᵢ.
    pub weight: &'a [f64],
    /// Contiguous rows of equal K_P, K_V (equal w).
    pub groups: &'a [Range<usize>],
    /// Qᵢ.
    pub q_w: f64,
    /// The variables' steps in reverse order (the null-space form, see [`block`]).
    pub reversed: bool,
}

/// The position of step `s`'s block among `nh`: reversed in the null-space form, so that the
/// rows of C, which involve the first steps of the horizon, have their nonzeros last and the
/// solver's triangular solves with them skip the leading zeros.
pub(super) fn block(s: usize, nh: usize, reversed: bool) -> usize {
    if reversed {
        nh - 1 - s
    } else {
        s
    }
}

impl RowCost<'_> {
    /// H += 2Q Σ_groups (Σ_j w w) ⊗ Σ_r q_r (g_r Z)(g_r Z)ᵀ and f += 2Q Σ_r q_r (g_r Z)ᵀ Σ_j w e_j
    /// (`s` is p × p scratch).
    pub(super) fn add(&self, h: &mut DMatrix<f64>, f: &mut DVector<f64>, s: &mut DMatrix<f64>, nh: usize) {
        let (m, p) = self.gz.shape();
        for g in self.groups {
            self.gram(g.clone(), s);
            for sb in 0..nh {
                for s2 in sb..nh {
                    let c = 2.0 * self.q_w * self.ww[(sb * nh + s2) * m + g.start];
                    let (b1, b2) = (block(sb, nh, self.reversed), block(s2, nh, self.reversed));
                    add_block(h, s, c, b1 * p, b2 * p);
                }
            }
        }
        for sb in 0..nh {
            for k in 0..m {
                let t: f64 = (sb..nh).map(|j| self.w[(j * nh + sb) * m + k] * self.e[j * m + k]).sum();
                let t = 2.0 * self.q_w * self.weight[k] * t;
                let b = block(sb, nh, self.reversed) * p;
                for i in 0..p {
                    f[b + i] += t * self.gz[(k, i)];
                }
            }
        }
    }

    /// s = Σ_{k ∈ rows} q_k (g_k Z)(g_k Z)ᵀ, upper triangle.
    fn gram(&self, rows: Range<usize>, s: &mut DMatrix<f64>) {
        let p = self.gz.ncols();
        s.fill(0.0);
        for k in rows {
            let q = self.weight[k];
            for j in 0..p {
                let qj = q * self.gz[(k, j)];
                for i in 0..=j {
                    s[(i, j)] += self.gz[(k, i)] * qj;
                }
            }
        }
    }
}

/// H[r0.., c0..] += c·s (s symmetric, upper triangle), mirrored so that H stays exactly
/// symmetric; on the diagonal (r0 = c0) the block's upper triangle only.
fn add_block(h: &mut DMatrix<f64>, s: &DMatrix<f64>, c: f64, r0: usize, c0: usize) {
    let (p, nrows) = (s.nrows(), h.nrows());
    let (hs, ss) = (h.as_mut_slice(), s.as_slice());
    for j in 0..p {
        let top = if r0 == c0 { j + 1 } else { p };
        for i in 0..top {
            let v = c * if i <= j { ss[j * p + i] } else { ss[i * p + j] };
            hs[(c0 + j) * nrows + r0 + i] += v;
            if r0 != c0 || i != j {
                hs[(r0 + i) * nrows + c0 + j] += v;
            }
        }
    }
}

/// The rows' groups of equal K_P, K_V, as local ranges of `rows`.
pub(super) fn groups(rows: Range<usize>, kp: &[f64], kv: &[f64]) -> Vec<Range<usize>> {
    let mut out: Vec<Range<usize>> = Vec::new();
    for (k, row) in rows.clone().enumerate() {
        match out.last_mut() {
            Some(g) if kp[rows.start + g.start] == kp[row] && kv[rows.start + g.start] == kv[row] => {
                g.end = k + 1
            }
            _ => out.push(k..k + 1),
        }
    }
    out
}

/// The gradient of R Σ_j ‖U_j − U_{j−1}‖² (U_{−1} = τ₀) at `u` (None: U = 0), projected on Z per
/// step: f[s·p ..] += Zᵀ 2R((U_s − U_{s−1}) − (U_{s+1} − U_s)) (with Z: the blocks reversed).
pub(super) fn add_input_gradient(
    f: &mut DVector<f64>,
    z: Option<&DMatrix<f64>>,
    u: Option<&DVector<f64>>,
    tau0: &DVector<f64>,
    r: f64,
    nh: usize,
    grad: &mut [f64],
) {
    let n = tau0.len();
    let at = |j: usize, a: usize| u.map_or(0.0, |u| u[j * n + a]);
    for j in 0..nh {
        for a in 0..n {
            let prev = if j == 0 { tau0[a] } else { at(j - 1, a) };
            let mut d = at(j, a) - prev;
            if j + 1 < nh {
                d -= at(j + 1, a) - at(j, a);
            }
            grad[j * n + a] = 2.0 * r * d;
        }
    }
    match z {
        None => {
            for (fi, gi) in f.iter_mut().zip(grad.iter()) {
                *fi += gi;
            }
        }
        Some(z) => {
            let p = z.ncols();
            for j in 0..nh {
                let b = block(j, nh, true) * p;
                for i in 0..p {
                    f[b + i] += (0..n).map(|a| z[(a, i)] * grad[j * n + a]).sum::<f64>();
                }
            }
        }
    }
}

/// H += 2R DᵀD ⊗ I_p with the steps' blocks reversed ([`block`]; Zᵀ Z = I).
pub(super) fn add_input_weight_reversed(h: &mut DMatrix<f64>, r: f64, p: usize, nh: usize) {
    for j in 0..nh {
        let b = block(j, nh, true) * p;
        for i in 0..p {
            h[(b + i, b + i)] += 2.0 * r * if j + 1 < nh { 2.0 } else { 1.0 };
            if j + 1 < nh {
                // Step j + 1's block is the one before.
                h[(b + i, b - p + i)] -= 2.0 * r;
                h[(b - p + i, b + i)] -= 2.0 * r;
            }
        }
    }
}
