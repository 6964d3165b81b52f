//! The null-space form of a level below the first: the priority equalities (4.33g) of level i,
//! G_above U_j = G_above U*_{i−1,j} for every step j, are I_N ⊗ G_above, and U*_{i−1} satisfies
//! them, so U = U* + (I_N ⊗ Z_p)V with Z_p an orthonormal basis of null(G_above) leaves
//! p = n − m_above free variables per step and no equalities: H_r = Zᵀ H Z (formed directly by
//! [`super::cost`]), f_r = Zᵀ(H U* + f), the rows C Z with their bounds shifted by C U*, and the
//! torque bounds (4.31f) as rows (I_N ⊗ Z_p)V ∈ [lb − U*, ub − U*]. The minimiser is the full
//! problem's (H is positive definite on the null space, Lemma 10).

use super::basis::NullBasis;
use super::cost::block;
use nalgebra::{DMatrix, DVector};
use tdectl_qp::{Settings as QpSettings, Solver, Status};

/// A level's reduced QP and its buffers.
#[derive(Clone, Debug)]
pub(super) struct Reduced {
    pub basis: NullBasis,
    /// g_r Z_p for the level's rows (m × p) and for its joint damping rows (n × p).
    pub gz: DMatrix<f64>,
    pub gz_damping: DMatrix<f64>,
    /// e_{j+1} at U* for the level's rows and the damping rows, [j·m + k].
    pub e: Vec<f64>,
    pub e_damping: Vec<f64>,
    pub h: DMatrix<f64>,
    pub f: DVector<f64>,
    pub a_eq: DMatrix<f64>,
    pub b_eq: DVector<f64>,
    /// [C (I ⊗ Z_p); I ⊗ Z_p] and their bounds.
    pub c: DMatrix<f64>,
    pub l: DVector<f64>,
    pub u: DVector<f64>,
    pub solver: Solver,
    pub status: Status,
    /// U* + (I ⊗ Z_p)x of the last solve (its best iterate when it did not finish).
    pub x_full: DVector<f64>,
    /// p × p scratch, the input-weight gradient (N·n), g_r·U*_s per step.
    pub scratch: DMatrix<f64>,
    pub grad: Vec<f64>,
    pub gu: Vec<f64>,
    /// C U* (rows of C).
    pub cu: Vec<f64>,
    /// Per column k of C, its nonzero rows among the constant ones (`nz[nz_at[k]..nz_at[k + 1]]`;
    /// the joint-limit rows are sparse); the rows from `dense_from` on (the inequality tasks',
    /// which change with J) are taken whole.
    nz: Vec<usize>,
    nz_at: Vec<usize>,
    dense_from: usize,
}

impl Reduced {
    /// For `n` joints, `nh` steps, `m_above` rows above, `m` own rows, the rows `c` (n_rows ×
    /// n·nh, constant above `dense_from`); the placeholder H sizes the solver.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        n: usize,
        nh: usize,
        m_above: usize,
        m: usize,
        c: &DMatrix<f64>,
        dense_from: usize,
        h: &DMatrix<f64>,
        settings: QpSettings,
    ) -> Result<Self, tdectl_qp::InputError> {
        let p = n - m_above;
        let nv = p * nh;
        let rows = c.nrows() + n * nh;
        let c_r = DMatrix::zeros(rows, nv);
        let a_eq = DMatrix::zeros(0, nv);
        let mut solver = Solver::new(h, &a_eq, &c_r, settings)?;
        // Z and with it H and the rows move every step: rows of M only for entering constraints.
        solver.use_row_spans();
        let (mut nz, mut nz_at) = (Vec::new(), vec![0]);
        for k in 0..c.ncols() {
            nz.extend((0..dense_from).filter(|&r| c[(r, k)] != 0.0));
            nz_at.push(nz.len());
        }
        Ok(Self {
            basis: NullBasis::new(n, m_above),
            gz: DMatrix::zeros(m, p),
            gz_damping: DMatrix::zeros(n, p),
            e: vec![0.0; nh * m],
            e_damping: vec![0.0; nh * n],
            h: h.clone(),
            f: DVector::zeros(nv),
            a_eq,
            b_eq: DVector::zeros(0),
            c: c_r,
            l: DVector::zeros(rows),
            u: DVector::zeros(rows),
            solver,
            status: Status::Solved,
            x_full: DVector::zeros(n * nh),
            scratch: DMatrix::zeros(p, p),
            grad: vec![0.0; n * nh],
            gu: vec![0.0; nh],
            cu: vec![0.0; c.nrows()],
            nz,
            nz_at,
            dense_from,
        })
    }

    /// Free variables per step.
    pub(super) fn p(&self) -> usize {
        self.gz.ncols()
    }

    /// The rows [C (I ⊗ Z_p); I ⊗ Z_p] and their bounds [l − C U*, u − C U*], [lb − U*, ub − U*],
    /// column by column of C (contiguous, column-major).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn load_rows(
        &mut self,
        c: &DMatrix<f64>,
        l: &DVector<f64>,
        u: &DVector<f64>,
        lb: &DVector<f64>,
        ub: &DVector<f64>,
        u_star: &DVector<f64>,
    ) {
        let (n, p) = (self.basis.z.nrows(), self.p());
        let (n_rows, nx) = c.shape();
        let (rows, nh) = (self.c.nrows(), nx / n);
        let z = &self.basis.z;
        self.c.as_mut_slice().fill(0.0);
        self.cu.fill(0.0);
        let out = self.c.as_mut_slice();
        let d = self.dense_from;
        for k in 0..nx {
            let (s, a) = (k / n, k % n);
            let col = &c.as_slice()[k * n_rows..(k + 1) * n_rows];
            let nz = &self.nz[self.nz_at[k]..self.nz_at[k + 1]];
            for &r in nz {
                self.cu[r] += col[r] * u_star[k];
            }
            axpy(u_star[k], &col[d..], &mut self.cu[d..]);
            for i in 0..p {
                let j = block(s, nh, true) * p + i;
                let zi = z[(a, i)];
                let out_col = &mut out[j * rows..j * rows + rows];
                for &r in nz {
                    out_col[r] += col[r] * zi;
                }
                axpy(zi, &col[d..], &mut out_col[d..n_rows]);
                // The torque rows (I ⊗ Z_p).
                out_col[n_rows + k] = zi;
            }
        }
        for row in 0..n_rows {
            self.l[row] = l[row] - self.cu[row];
            self.u[row] = u[row] - self.cu[row];
        }
        for k in 0..nx {
            self.l[n_rows + k] = lb[k] - u_star[k];
            self.u[n_rows + k] = ub[k] - u_star[k];
        }
    }

    /// U* + (I ⊗ Z_p)x of the solver's x into `x_full`.
    pub(super) fn expand(&mut self, u_star: &DVector<f64>) {
        let (n, p) = (self.basis.z.nrows(), self.p());
        let (x, nh) = (self.solver.x(), u_star.len() / n);
        for k in 0..u_star.len() {
            let (s, a) = (k / n, k % n);
            let b = block(s, nh, true) * p;
            self.x_full[k] = u_star[k] + (0..p).map(|i| self.basis.z[(a, i)] * x[b + i]).sum::<f64>();
        }
    }

    /// Forget the warm starts (active set and rotation).
    pub(super) fn reset(&mut self) {
        self.solver.reset();
        self.basis.reset();
    }
}

/// y += a·x.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}
