//! An orthonormal basis Z_p of null(G_above) for the null-space form of a level's priority
//! equalities (4.33g): one-sided Jacobi SVD of the small G_above (m_above × n) every step,
//! warm-started from the last step's rotation so that a sweep or two usually suffices.

use nalgebra::DMatrix;

/// Below this σ_min/σ_max of G_above = J_above M̄⁻¹ the rows above count as rank-deficient (a
/// singular configuration) and the level is solved in the full form. M̄⁻¹ alone spreads G's
/// columns over a factor ~700 on the iiwa14 (σ_min/σ_max ≈ 5e-4 at regular configurations), so
/// the tolerance sits well below that and well above the ~1e-16 of a true singularity, where the
/// QP solver's own dependency test (pivot ≤ 1e-12·‖row‖²) would drop a row.
pub(super) const RANK_TOLERANCE: f64 = 1e-7;

/// Most Jacobi sweeps; a basis not converged by then counts as rank-deficient.
const MAX_SWEEPS: usize = 40;

/// The rotation V (n × n, orthogonal) with G_above·V of orthogonal columns; its columns of the
/// n − m_above smallest column norms are Z_p.
#[derive(Clone, Debug)]
pub(super) struct NullBasis {
    v: DMatrix<f64>,
    /// G_above·V (m_above × n).
    a: DMatrix<f64>,
    norm2: Vec<f64>,
    /// Column indices of V by decreasing ‖(G_above V)_k‖.
    order: Vec<usize>,
    /// The basis, n × (n − m_above).
    pub z: DMatrix<f64>,
}

impl NullBasis {
    pub(super) fn new(n: usize, m_above: usize) -> Self {
        Self {
            v: DMatrix::identity(n, n),
            a: DMatrix::zeros(m_above, n),
            norm2: vec![0.0; n],
            order: (0..n).collect(),
            z: DMatrix::zeros(n, n - m_above),
        }
    }

    /// Forget the warm start.
    pub(super) fn reset(&mut self) {
        self.v.fill_with_identity();
    }

    /// Z_p of the rows `rows` of `g` (n columns); false when they are rank-deficient
    /// (σ_min/σ_max below [`RANK_TOLERANCE`]) or the rotation did not converge.
    pub(super) fn update(&mut self, g: &DMatrix<f64>, rows: std::ops::Range<usize>) -> bool {
        let n = self.v.nrows();
        let ma = rows.len();
        for (k, row) in rows.enumerate() {
            for c in 0..n {
                self.a[(k, c)] = (0..n).map(|b| g[(row, b)] * self.v[(b, c)]).sum();
            }
        }
        if !self.rotate() {
            self.v.fill_with_identity();
            return false;
        }
        for c in 0..n {
            self.norm2[c] = self.a.column(c).norm_squared();
        }
        let norm2 = &self.norm2;
        self.order.sort_unstable_by(|&x, &y| norm2[y].total_cmp(&norm2[x]).then(x.cmp(&y)));
        let (s_max, s_min) = (self.norm2[self.order[0]].sqrt(), self.norm2[self.order[ma - 1]].sqrt());
        // NaN counts as rank-deficient too.
        if s_min.is_nan() || s_min <= RANK_TOLERANCE * s_max {
            return false;
        }
        // The null columns in their index order, so that Z_p moves smoothly from step to step.
        let mut col = 0;
        for c in 0..n {
            if self.order[ma..].contains(&c) {
                self.z.column_mut(col).copy_from(&self.v.column(c));
                col += 1;
            }
        }
        true
    }

    /// Jacobi sweeps until every pair of columns of `a` is orthogonal to rounding; false if that
    /// takes more than [`MAX_SWEEPS`].
    fn rotate(&mut self) -> bool {
        let n = self.v.nrows();
        let floor = (1e-15 * self.a.norm_squared()).powi(2);
        for _ in 0..MAX_SWEEPS {
            let mut rotated = false;
            for i in 0..n {
                for j in i + 1..n {
                    rotated |= self.rotate_pair(i, j, floor);
                }
            }
            if !rotated {
                return true;
            }
        }
        false
    }

    /// One rotation of columns i, j of `a` (and of V) that makes them orthogonal; false if they
    /// already are (relative to their norms, or below the absolute `floor` on γ²).
    fn rotate_pair(&mut self, i: usize, j: usize, floor: f64) -> bool {
        let (alpha, beta) = (self.a.column(i).norm_squared(), self.a.column(j).norm_squared());
        let gamma = self.a.column(i).dot(&self.a.column(j));
        if gamma * gamma <= 1e-30 * alpha * beta || gamma * gamma <= floor {
            return false;
        }
        let zeta = (beta - alpha) / (2.0 * gamma);
        let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
        let c = 1.0 / (1.0 + t * t).sqrt();
        let s = c * t;
        for m in [&mut self.a, &mut self.v] {
            for r in 0..m.nrows() {
                let (x, y) = (m[(r, i)], m[(r, j)]);
                m[(r, i)] = c * x - s * y;
                m[(r, j)] = s * x + c * y;
            }
        }
        true
    }
}
