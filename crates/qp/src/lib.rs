//! `tdectl-qp`: dense strictly convex QP for real-time MPC,
//!
//! ```text
//! min ½xᵀHx + fᵀx   s.t.   Aₑx = bₑ,   l ≤ Cx ≤ u      (H symmetric positive definite)
//! ```
//!
//! with two-sided rows (`l[i] = −∞` or `u[i] = +∞` allowed; `l[i] = u[i]` is an equality row).
//!
//! # Method
//!
//! A dual active-set method of the Goldfarb–Idnani / DAQP family (Arnström, Bemporad & Axehill,
//! 2022). [`Solver::new`] factorizes H = LLᵀ once (Cholesky) and forms M = [Aₑ; C]L⁻ᵀ; with
//! v = Lᵀx + L⁻¹f the problem becomes the least-distance problem min ½‖v‖² s.t. bounds on Mv.
//! Starting from a dual-feasible λ (zero, or the previous active set with zero multipliers — the
//! warm start), each iteration solves (M_W M_Wᵀ)λ* = −b_W on the working set W with an LDLᵀ
//! factorization that is updated when a constraint is added and refactored from the removed
//! position when one leaves. If λ* is dual feasible the primal iterate moves to v = −M_Wᵀλ* and the
//! most violated constraint joins W; otherwise λ moves towards λ* until an inequality multiplier
//! reaches zero and that constraint leaves W.
//!
//! **Degeneracy.** A constraint whose row is (numerically) in the span of the working rows — LDLᵀ
//! pivot ≤ `dependency_tolerance`·‖row‖² — is never factorized (no division by ~0). Instead the
//! multipliers move along the null direction of M_Wᵀ (which leaves v unchanged) until an
//! inequality multiplier reaches zero; that constraint leaves and the new one enters in its
//! place. If no multiplier can reach zero, the dual is unbounded: the problem is `Infeasible`.
//! Redundant but consistent equalities are never violated, so they never enter W. Duplicate rows
//! behave the same way.
//!
//! `solve` allocates nothing: all workspace is sized for n active constraints. The work of one
//! `solve` is bounded by [`Settings::max_iterations`]; one iteration costs
//! O(n·(mₑ + m) + k·n + k²) for k active constraints (plus n²/2 with simple bounds, and O(k²·n)
//! to refactor after [`Solver::update_constraints`]).
//!
//! **Iteration limit.** When [`Settings::max_iterations`] is reached, [`Solver::x`] is the best
//! primal iterate of that solve — the one with the smallest largest constraint violation — and
//! [`Solver::violation`] is its violation (the multipliers and active set are those of the last
//! working set). The best iterate is kept in a preallocated buffer.
//!
//! # Simple bounds
//!
//! [`Solver::solve_with_bounds`] takes variable bounds lb ≤ x ≤ ub (n each; `lb[i] = −∞`,
//! `ub[i] = +∞` and `lb[i] = ub[i]` allowed) separately from C; [`Solver::solve`] is the same
//! with no bounds. Bounds are cheaper than the same bounds written as identity rows of C: their
//! rows of M are the rows of L⁻ᵀ (precomputed once in [`Solver::new`], unchanged by
//! [`Solver::update_constraints`]), whose transposes L⁻¹eᵢ vanish above entry i, so products with
//! them skip the leading zeros; and their values are checked through x = L⁻ᵀ(v − L⁻¹f), one
//! triangular solve of O(n²/2) per iteration for all n bounds and O(n) to test them, instead of n
//! row products. Their multipliers are [`Solver::bound_multipliers`], active ones appear as
//! [`Active::Bound`].
//!
//! Multipliers: Hx + f + Aₑᵀy_eq + Cᵀy_row + y_bound = 0 with `y_row[i]` ≥ 0 when Cᵢx = uᵢ is
//! active, ≤ 0 when Cᵢx = lᵢ is active, and 0 for inactive rows; `y_bound[i]` likewise ≥ 0 when
//! xᵢ = ubᵢ is active and ≤ 0 when xᵢ = lbᵢ is active.
//!
//! # Example
//!
//! ```
//! use nalgebra::{dmatrix, dvector, DMatrix, DVector};
//! use tdectl_qp::{Settings, Solver, Status};
//!
//! // min ½(x₀² + x₁²) − x₀ − x₁  s.t.  x₀ + x₁ = 1,  0 ≤ x₀ ≤ 0.2
//! let h = DMatrix::<f64>::identity(2, 2);
//! let a_eq = dmatrix![1.0, 1.0];
//! let c = dmatrix![1.0, 0.0];
//! let mut solver = Solver::new(&h, &a_eq, &c, Settings::default()).unwrap();
//! let status = solver.solve(&dvector![-1.0, -1.0], &dvector![1.0], &dvector![0.0], &dvector![0.2]);
//! assert_eq!(status, Status::Solved);
//! assert!((solver.x()[0] - 0.2).abs() < 1e-12 && (solver.x()[1] - 0.8).abs() < 1e-12);
//! assert!(solver.row_multipliers()[0] > 0.0); // upper side active: positive multiplier
//! let _: &DVector<f64> = solver.eq_multipliers();
//!
//! // The same bound on x₀ as a simple bound (no rows of C).
//! let mut solver = Solver::new(&h, &a_eq, &DMatrix::zeros(0, 2), Settings::default()).unwrap();
//! let none = DVector::zeros(0);
//! let (lb, ub) = (dvector![0.0, f64::NEG_INFINITY], dvector![0.2, f64::INFINITY]);
//! let status = solver.solve_with_bounds(&dvector![-1.0, -1.0], &dvector![1.0], &none, &none, &lb, &ub);
//! assert_eq!(status, Status::Solved);
//! assert!((solver.x()[0] - 0.2).abs() < 1e-12 && solver.bound_multipliers()[0] > 0.0);
//! ```

// Comparisons are written so that NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::{DMatrix, DVector};

/// Iteration cap and tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Most active-set iterations per `solve` (each adds or removes one constraint; default 5000 —
    /// a cold solve needs about 1–3 per active constraint, a warm one far fewer).
    pub max_iterations: usize,
    /// Largest accepted constraint violation, relative to 1 + |bound| (default 1e-10).
    pub primal_tolerance: f64,
    /// A multiplier of an inequality above −dual_tolerance counts as non-negative (default 1e-12).
    pub dual_tolerance: f64,
    /// A new row with LDLᵀ pivot ≤ this × ‖row‖² is linearly dependent on the working set
    /// (default 1e-12).
    pub dependency_tolerance: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: 5000,
            primal_tolerance: 1e-10,
            dual_tolerance: 1e-12,
            dependency_tolerance: 1e-12,
        }
    }
}

/// Why an input was rejected. `Copy`, so that reporting it never allocates.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    /// An argument of the wrong shape.
    #[error("{matrix}: expected {expected_rows}×{expected_cols}, found {rows}×{cols}")]
    Dimension {
        /// `h`, `a_eq`, `c`, `f`, `b_eq`, `l`, `u`, `lb` or `ub`.
        matrix: &'static str,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// A NaN entry, or an infinite one where none is allowed.
    #[error("{matrix}[{row}, {col}] is not finite ({value})")]
    NonFinite {
        /// The argument.
        matrix: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The value.
        value: f64,
    },
    /// H not symmetric (to 1e-10 relative to its largest entry).
    #[error("h is not symmetric: h[{row}, {col}] ≠ h[{col}, {row}]")]
    NotSymmetric {
        /// Row of the first asymmetric pair.
        row: usize,
        /// Column.
        col: usize,
    },
    /// H not (numerically) positive definite: Cholesky pivot `row` is not positive.
    #[error("h is not positive definite (Cholesky fails at row {row})")]
    NotPositiveDefinite {
        /// The first failing pivot.
        row: usize,
    },
    /// `lb[index] > ub[index]` (simple bounds).
    #[error("lb[{index}] = {lower} > ub[{index}] = {upper}")]
    CrossedVariableBounds {
        /// The variable.
        index: usize,
        /// `lb[index]`.
        lower: f64,
        /// `ub[index]`.
        upper: f64,
    },
    /// `l[row] > u[row]`.
    #[error("l[{row}] = {lower} > u[{row}] = {upper}")]
    CrossedBounds {
        /// The row of C.
        row: usize,
        /// `l[row]`.
        lower: f64,
        /// `u[row]`.
        upper: f64,
    },
    /// An invalid [`Settings`] field.
    #[error("invalid setting {field}")]
    InvalidSetting {
        /// The field.
        field: &'static str,
    },
}

/// Outcome of [`Solver::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// Optimal to the tolerances: x, multipliers and active set are valid.
    Solved,
    /// No x satisfies the constraints (a dual unbounded direction was found).
    Infeasible,
    /// The iteration cap was reached; [`Solver::x`] is the best primal iterate of the solve (the
    /// smallest largest constraint violation) and [`Solver::violation`] its violation.
    IterationLimit,
    /// The input was rejected; nothing was solved.
    InvalidInput(InputError),
}

/// Which side of a constraint is active.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Cx ≥ l (multiplier ≤ 0).
    Lower,
    /// Cx ≤ u (multiplier ≥ 0).
    Upper,
    /// An equality (row of Aₑ, or a row of C with l = u); multiplier of either sign.
    Equal,
}

/// One active constraint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Active {
    /// Row `i` of Aₑ.
    Eq(usize),
    /// Row `i` of C, with the active side.
    Row(usize, Side),
    /// Simple bound of variable `i` (see [`Solver::solve_with_bounds`]), with the active side.
    Bound(usize, Side),
}

/// A dense strictly convex QP set up once (H factorized) and solved many times.
#[derive(Clone, Debug)]
pub struct Solver {
    settings: Settings,
    n: usize,
    me: usize,
    mc: usize,
    /// Cholesky factor L of H (lower).
    l: DMatrix<f64>,
    /// [Aₑ; C] as given (kept to refactor after [`Solver::update_hessian`]).
    rows: DMatrix<f64>,
    /// Set when [`Solver::update_hessian`] was given an H it cannot factor.
    broken: Option<InputError>,
    /// Rows of M = [Aₑ; C; I]L⁻ᵀ, stored transposed (column k = row k of M), n × (me + mc + n).
    /// Constraint me + mc + i is the simple bound of x_i; its column L⁻¹eᵢ is zero above row i.
    mt: DMatrix<f64>,
    /// Simple bounds given in this solve (else constraints me + mc.. are skipped).
    bounds_on: bool,
    /// ‖row k of M‖².
    row_norm2: Vec<f64>,
    /// Per constraint k: lower / upper bound of M_k v (shifted by the unconstrained solution).
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Original bound magnitudes, for relative tolerances.
    scale: Vec<f64>,
    is_eq: Vec<bool>,
    // Working set: constraint index, sign (+1 upper / equality as upper, −1 lower).
    w: Vec<usize>,
    sgn: Vec<f64>,
    lam: Vec<f64>,
    lam_star: Vec<f64>,
    dir: Vec<f64>,
    in_w: Vec<bool>,
    // LDLᵀ of the signed Gram matrix G = S M_W M_Wᵀ S: unit lower `ldl` (row-major, kmax×kmax), pivots.
    ldl: Vec<f64>,
    piv: Vec<f64>,
    tmp: Vec<f64>,
    kmax: usize,
    /// The LDLᵀ factor matches `w` and the current rows (false after `update_constraints`).
    factor_valid: bool,
    // Iterates.
    v: DVector<f64>,
    mv: DVector<f64>,
    x: DVector<f64>,
    y_eq: DVector<f64>,
    y_row: DVector<f64>,
    y_bound: DVector<f64>,
    x_free: DVector<f64>,
    /// L⁻ᵀL⁻¹f (so x = L⁻ᵀv − xw); the shift of the simple bounds.
    xw: DVector<f64>,
    /// Best primal iterate of the current solve (smallest violation) and its violation.
    best_v: DVector<f64>,
    best_viol: f64,
    /// Violation of the last iterate (differs from `violation` only after `IterationLimit`).
    last_viol: f64,
    active: Vec<Active>,
    iterations: usize,
    violation: f64,
}

fn check_finite(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), InputError> {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(InputError::NonFinite { matrix, row: i, col: j, value });
            }
        }
    }
    Ok(())
}

/// a·b with four accumulators (no bounds checks in the loop).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// y ← L⁻¹y (L lower triangular, column-major), column-oriented.
fn solve_l(l: &DMatrix<f64>, y: &mut [f64]) {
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

/// y ← L⁻ᵀy (L lower triangular, column-major), by contiguous column dot products.
fn solve_lt(l: &DMatrix<f64>, y: &mut [f64]) {
    let n = y.len();
    let ls = l.as_slice();
    for i in (0..n).rev() {
        let (head, tail) = y.split_at_mut(i + 1);
        head[i] = (head[i] - dot(&ls[i * n + i + 1..(i + 1) * n], tail)) / ls[i * n + i];
    }
}

/// |t| if finite, else 0.
fn finite_abs(t: f64) -> f64 {
    if t.is_finite() {
        t.abs()
    } else {
        0.0
    }
}

fn check_dims(
    matrix: &'static str,
    (rows, cols): (usize, usize),
    expected_rows: usize,
    expected_cols: usize,
) -> Result<(), InputError> {
    if rows != expected_rows || cols != expected_cols {
        return Err(InputError::Dimension { matrix, expected_rows, expected_cols, rows, cols });
    }
    Ok(())
}

impl Solver {
    /// Sets up the QP with Hessian `h` (n×n, symmetric positive definite), equality matrix
    /// `a_eq` (mₑ×n, mₑ may be 0) and constraint matrix `c` (m×n, m may be 0).
    pub fn new(
        h: &DMatrix<f64>,
        a_eq: &DMatrix<f64>,
        c: &DMatrix<f64>,
        settings: Settings,
    ) -> Result<Self, InputError> {
        let n = h.nrows();
        check_dims("h", h.shape(), n, n)?;
        if n == 0 {
            return Err(InputError::Dimension {
                matrix: "h",
                expected_rows: 1,
                expected_cols: 1,
                rows: 0,
                cols: 0,
            });
        }
        if settings.max_iterations == 0 {
            return Err(InputError::InvalidSetting { field: "max_iterations" });
        }
        for (field, t) in [
            ("primal_tolerance", settings.primal_tolerance),
            ("dual_tolerance", settings.dual_tolerance),
            ("dependency_tolerance", settings.dependency_tolerance),
        ] {
            if !(t > 0.0 && t < 1.0) {
                return Err(InputError::InvalidSetting { field });
            }
        }
        let l = DMatrix::<f64>::zeros(n, n);
        let me = a_eq.nrows();
        let mc = c.nrows();
        let mtot = me + mc;
        let kmax = n;
        let mall = mtot + n;
        let mut s = Self {
            settings,
            n,
            me,
            mc,
            l,
            rows: DMatrix::zeros(mtot, n),
            broken: None,
            mt: DMatrix::zeros(n, mall),
            bounds_on: false,
            row_norm2: vec![0.0; mall],
            lo: vec![0.0; mall],
            hi: vec![0.0; mall],
            scale: vec![1.0; mall],
            is_eq: vec![false; mall],
            w: Vec::with_capacity(kmax + 1),
            sgn: Vec::with_capacity(kmax + 1),
            lam: Vec::with_capacity(kmax + 1),
            lam_star: vec![0.0; kmax + 1],
            dir: vec![0.0; kmax + 1],
            in_w: vec![false; mall],
            ldl: vec![0.0; (kmax + 1) * (kmax + 1)],
            piv: vec![0.0; kmax + 1],
            tmp: vec![0.0; kmax + 1],
            kmax,
            factor_valid: false,
            v: DVector::zeros(n),
            mv: DVector::zeros(mall),
            x: DVector::zeros(n),
            y_eq: DVector::zeros(me),
            y_row: DVector::zeros(mc),
            y_bound: DVector::zeros(n),
            x_free: DVector::zeros(n),
            xw: DVector::zeros(n),
            best_v: DVector::zeros(n),
            best_viol: 0.0,
            last_viol: 0.0,
            active: Vec::with_capacity(kmax + 1),
            iterations: 0,
            violation: 0.0,
        };
        s.factor_hessian(h)?;
        s.update_constraints(a_eq, c)?;
        Ok(s)
    }

    /// Replaces H (same size, symmetric positive definite) and refactorizes; keeps Aₑ and C (their
    /// rows of M are recomputed) and the warm-start active set. For problems whose Hessian moves
    /// with the state (task-space MPC: it depends on the Jacobians). O(n³ + (mₑ + m)n²), no
    /// allocation.
    pub fn update_hessian(&mut self, h: &DMatrix<f64>) -> Result<(), InputError> {
        check_dims("h", h.shape(), self.n, self.n)?;
        let result = self.factor_hessian(h).and_then(|()| self.load_rows());
        // A failed factorization leaves no usable L: every solve reports it until a good H comes.
        self.broken = result.err();
        result
    }

    /// Cholesky factor of H into `l` and the simple-bound columns L⁻¹eᵢ of `mt`.
    fn factor_hessian(&mut self, h: &DMatrix<f64>) -> Result<(), InputError> {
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

    /// Replaces Aₑ and C (same shapes as at [`Solver::new`]); keeps the warm-start active set.
    pub fn update_constraints(&mut self, a_eq: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<(), InputError> {
        self.set_rows(a_eq, c)?;
        self.load_rows()
    }

    /// Check and keep [Aₑ; C] (their rows of M are formed by `load_rows`).
    fn set_rows(&mut self, a_eq: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<(), InputError> {
        check_dims("a_eq", a_eq.shape(), self.me, self.n)?;
        check_dims("c", c.shape(), self.mc, self.n)?;
        check_finite("a_eq", a_eq)?;
        check_finite("c", c)?;
        self.rows.view_mut((0, 0), (self.me, self.n)).copy_from(a_eq);
        self.rows.view_mut((self.me, 0), (self.mc, self.n)).copy_from(c);
        Ok(())
    }

    /// Columns of mt = L⁻¹ (row k)ᵀ for the rows of Aₑ and C. A sparse row is a combination of
    /// the bound columns L⁻¹eⱼ (nnz·n flops); a dense one takes a forward substitution (n²/2).
    fn load_rows(&mut self) -> Result<(), InputError> {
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

    /// [`Solver::update_hessian`] and [`Solver::update_constraints`] in one: H, Aₑ and C replaced,
    /// one factorization, one pass over the rows (what a task-space MPC needs every step).
    pub fn update(
        &mut self,
        h: &DMatrix<f64>,
        a_eq: &DMatrix<f64>,
        c: &DMatrix<f64>,
    ) -> Result<(), InputError> {
        check_dims("h", h.shape(), self.n, self.n)?;
        self.set_rows(a_eq, c)?;
        self.update_hessian(h)
    }

    /// Forgets the warm-start active set (the next solve starts cold).
    pub fn reset(&mut self) {
        for &k in &self.w {
            self.in_w[k] = false;
        }
        self.w.clear();
        self.sgn.clear();
        self.lam.clear();
    }

    /// Solves with linear term `f` (n), equality right-hand side `b_eq` (mₑ) and row bounds `l`,
    /// `u` (m; ±∞ allowed). Warm-starts from the previous active set. Allocates nothing.
    pub fn solve(
        &mut self,
        f: &DVector<f64>,
        b_eq: &DVector<f64>,
        l: &DVector<f64>,
        u: &DVector<f64>,
    ) -> Status {
        self.solve_inner(f, b_eq, l, u, None)
    }

    /// [`Solver::solve`] with simple bounds `lb` ≤ x ≤ `ub` (n each; `lb[i] = −∞`, `ub[i] = +∞`
    /// and `lb[i] = ub[i]` allowed), handled more cheaply than identity rows of C (see the crate
    /// docs). Warm-starts from the previous active set. Allocates nothing.
    pub fn solve_with_bounds(
        &mut self,
        f: &DVector<f64>,
        b_eq: &DVector<f64>,
        l: &DVector<f64>,
        u: &DVector<f64>,
        lb: &DVector<f64>,
        ub: &DVector<f64>,
    ) -> Status {
        self.solve_inner(f, b_eq, l, u, Some((lb, ub)))
    }

    fn solve_inner(
        &mut self,
        f: &DVector<f64>,
        b_eq: &DVector<f64>,
        l: &DVector<f64>,
        u: &DVector<f64>,
        bounds: Option<(&DVector<f64>, &DVector<f64>)>,
    ) -> Status {
        self.iterations = 0;
        if let Some(e) = self.broken {
            return Status::InvalidInput(e);
        }
        if let Err(e) = self.load(f, b_eq, l, u, bounds) {
            return Status::InvalidInput(e);
        }
        let status = self.run();
        self.finish(status)
    }

    fn load(
        &mut self,
        f: &DVector<f64>,
        b_eq: &DVector<f64>,
        l: &DVector<f64>,
        u: &DVector<f64>,
        bounds: Option<(&DVector<f64>, &DVector<f64>)>,
    ) -> Result<(), InputError> {
        let (n, me, mc) = (self.n, self.me, self.mc);
        check_dims("f", f.shape(), n, 1)?;
        check_dims("b_eq", b_eq.shape(), me, 1)?;
        check_dims("l", l.shape(), mc, 1)?;
        check_dims("u", u.shape(), mc, 1)?;
        for (matrix, vec) in [("f", f), ("b_eq", b_eq)] {
            for (i, &value) in vec.iter().enumerate() {
                if !value.is_finite() {
                    return Err(InputError::NonFinite { matrix, row: i, col: 0, value });
                }
            }
        }
        check_interval(("l", "u"), l, u, |row, lower, upper| InputError::CrossedBounds {
            row,
            lower,
            upper,
        })?;
        if let Some((lb, ub)) = bounds {
            check_dims("lb", lb.shape(), n, 1)?;
            check_dims("ub", ub.shape(), n, 1)?;
            check_interval(("lb", "ub"), lb, ub, |index, lower, upper| InputError::CrossedVariableBounds {
                index,
                lower,
                upper,
            })?;
        }
        // w0 = L⁻¹f; the unconstrained v-problem has v = Lᵀx + w0, x_free = −L⁻ᵀw0.
        self.x_free.copy_from(f);
        solve_l(&self.l, self.x_free.as_mut_slice());
        // Row k: a_k x = a_k L⁻ᵀ (v − w0) = M_k v − M_k w0.
        for k in 0..me + mc {
            let shift = self.mt.column(k).dot(&self.x_free);
            let (lo, hi, sc) = if k < me {
                (b_eq[k], b_eq[k], b_eq[k].abs())
            } else {
                let (a, b) = (l[k - me], u[k - me]);
                let sc =
                    if a.is_finite() { a.abs() } else { 0.0 }.max(if b.is_finite() { b.abs() } else { 0.0 });
                (a, b, sc)
            };
            self.lo[k] = lo + shift;
            self.hi[k] = hi + shift;
            self.is_eq[k] = k < me || lo == hi;
            self.scale[k] = 1.0 + sc + shift.abs();
        }
        // Simple bound i: x_i = (L⁻ᵀv)_i − xw_i with xw = L⁻ᵀw0.
        let mg = me + mc;
        self.bounds_on = bounds.is_some();
        match bounds {
            Some((lb, ub)) => {
                self.xw.copy_from(&self.x_free);
                solve_lt(&self.l, self.xw.as_mut_slice());
                for i in 0..n {
                    let (a, b, shift) = (lb[i], ub[i], self.xw[i]);
                    let sc = finite_abs(a).max(finite_abs(b));
                    self.lo[mg + i] = a + shift;
                    self.hi[mg + i] = b + shift;
                    self.is_eq[mg + i] = a == b;
                    self.scale[mg + i] = 1.0 + sc + shift.abs();
                }
            }
            None => {
                for k in mg..mg + n {
                    self.lo[k] = f64::NEG_INFINITY;
                    self.hi[k] = f64::INFINITY;
                    self.is_eq[k] = false;
                    self.scale[k] = 1.0;
                }
            }
        }
        Ok(())
    }

    /// Bound b_w of working entry (k, s): s·M_k v ≤ b.
    fn bound(&self, k: usize, s: f64) -> f64 {
        if s > 0.0 {
            self.hi[k]
        } else {
            -self.lo[k]
        }
    }

    /// First possibly nonzero entry of column k of `mt` (bound columns are zero above i).
    fn start(&self, k: usize) -> usize {
        k.saturating_sub(self.me + self.mc)
    }

    /// Constraints checked in this solve (the simple bounds only if given).
    fn m_active(&self) -> usize {
        self.me + self.mc + if self.bounds_on { self.n } else { 0 }
    }

    /// Signed Gram entry ⟨s_a M_a, s_b M_b⟩.
    fn gram(&self, a: usize, sa: f64, b: usize, sb: f64) -> f64 {
        let (s, n) = (self.start(a).max(self.start(b)), self.n);
        sa * sb * self.mt.column(a).rows(s, n - s).dot(&self.mt.column(b).rows(s, n - s))
    }

    /// `mv` = Mv: a product for the general rows, one triangular solve (x + xw = L⁻ᵀv) for the
    /// simple bounds.
    fn compute_mv(&mut self) {
        let (mg, n) = (self.me + self.mc, self.n);
        self.mv.rows_mut(0, mg).gemv_tr(1.0, &self.mt.columns(0, mg), &self.v, 0.0);
        if self.bounds_on {
            let t = &mut self.mv.as_mut_slice()[mg..mg + n];
            t.copy_from_slice(self.v.as_slice());
            solve_lt(&self.l, t);
        }
    }

    /// Largest violation of the current `mv` over the checked constraints (≥ 0).
    fn current_violation(&self) -> f64 {
        let mut viol: f64 = 0.0;
        for k in 0..self.m_active() {
            viol = viol.max(self.mv[k] - self.hi[k]).max(self.lo[k] - self.mv[k]);
        }
        viol
    }

    /// Computes row `p` of the LDLᵀ factor for working entry p (entries < p factorized).
    /// Returns the pivot (not stored if it is a dependency).
    fn factor_row(&mut self, p: usize, k: usize, s: f64) -> f64 {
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

    fn is_dependent(&self, d: f64, k: usize) -> bool {
        !(d > self.settings.dependency_tolerance * self.row_norm2[k])
    }

    /// Solves G z = rhs in place (rhs in `tmp[0..k]`), k = |W|.
    fn ldl_solve(&mut self, k: usize) {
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
    fn remove(&mut self, p: usize) {
        self.drop_entry(p);
        self.refactor_from(p);
    }

    /// Takes working entry i (and its multiplier) out of the working set.
    fn drop_entry(&mut self, i: usize) {
        self.in_w[self.w[i]] = false;
        self.w.remove(i);
        self.sgn.remove(i);
        self.lam.remove(i);
    }

    /// Refactors the working rows from position i on. A row whose active bound is infinite, or
    /// that became numerically dependent (impossible in exact arithmetic for a subset of
    /// independent rows), is dropped with its multiplier.
    fn refactor_from(&mut self, mut i: usize) {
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

    fn run(&mut self) -> Status {
        let status = self.run_iterations();
        if status == Status::IterationLimit {
            self.last_viol = self.current_violation();
            if self.best_viol < self.last_viol {
                // Report the best iterate instead of the last.
                self.v.copy_from(&self.best_v);
                self.compute_mv();
            }
        }
        status
    }

    fn run_iterations(&mut self) -> Status {
        // Warm start from the previous working set with λ = 0: entries whose bound is now infinite
        // (or whose row kind changed) leave; the factorization is rebuilt from the first change.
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
        self.v.fill(0.0);
        self.mv.fill(0.0);
        self.best_v.fill(0.0);
        self.best_viol = self.current_violation();
        self.refactor_from(first);
        let mtot = self.m_active();
        loop {
            if self.iterations >= self.settings.max_iterations {
                return Status::IterationLimit;
            }
            self.iterations += 1;
            let k = self.w.len();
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
                continue;
            }
            // Full step: λ = λ*, v = −Σ λ s M_k.
            self.v.fill(0.0);
            for i in 0..k {
                self.lam[i] =
                    self.lam_star[i].max(if self.is_eq[self.w[i]] { f64::NEG_INFINITY } else { 0.0 });
                let c = -self.lam[i] * self.sgn[i];
                let (wk, n) = (self.w[i], self.n);
                let s = self.start(wk);
                self.v.rows_mut(s, n - s).axpy(c, &self.mt.column(wk).rows(s, n - s), 1.0);
            }
            self.compute_mv();
            // Most violated constraint (relative to its scale); largest absolute violation.
            let mut best = 0.0;
            let mut add = usize::MAX;
            let mut add_s = 0.0;
            let mut viol: f64 = 0.0;
            for j in 0..mtot {
                let (up, down) = (self.mv[j] - self.hi[j], self.lo[j] - self.mv[j]);
                viol = viol.max(up).max(down);
                if self.in_w[j] {
                    continue;
                }
                let tol = self.settings.primal_tolerance * self.scale[j];
                if up > tol && up / self.scale[j] > best {
                    best = up / self.scale[j];
                    add = j;
                    add_s = 1.0;
                } else if down > tol && down / self.scale[j] > best {
                    best = down / self.scale[j];
                    add = j;
                    add_s = -1.0;
                }
            }
            if viol < self.best_viol {
                self.best_viol = viol;
                self.best_v.copy_from(&self.v);
            }
            if add == usize::MAX {
                return Status::Solved;
            }
            if let Some(status) = self.add(add, add_s) {
                return status;
            }
        }
    }

    /// Adds constraint j with sign s (λ_j = 0). Handles a dependent row by the null direction.
    fn add(&mut self, j: usize, s: f64) -> Option<Status> {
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
            for i in 0..p {
                self.lam[i] += alpha * self.dir[i];
            }
            lam_j += alpha;
            self.remove(block);
            self.iterations += 1;
            if self.iterations >= self.settings.max_iterations {
                return Some(Status::IterationLimit);
            }
        }
    }

    fn finish(&mut self, status: Status) -> Status {
        // x = L⁻ᵀ(v − w0).
        let (n, mg) = (self.n, self.me + self.mc);
        if self.bounds_on {
            // mv holds L⁻ᵀv for the bounds already.
            for i in 0..n {
                self.x[i] = self.mv[mg + i] - self.xw[i];
            }
        } else {
            for i in 0..n {
                self.x[i] = self.v[i] - self.x_free[i];
            }
            solve_lt(&self.l, self.x.as_mut_slice());
        }
        self.y_eq.fill(0.0);
        self.y_row.fill(0.0);
        self.y_bound.fill(0.0);
        self.active.clear();
        for i in 0..self.w.len() {
            let (k, s) = (self.w[i], self.sgn[i]);
            let y = s * self.lam[i];
            let side = if self.is_eq[k] {
                Side::Equal
            } else if s > 0.0 {
                Side::Upper
            } else {
                Side::Lower
            };
            if k < self.me {
                self.y_eq[k] = y;
                self.active.push(Active::Eq(k));
            } else if k < mg {
                self.y_row[k - self.me] = y;
                self.active.push(Active::Row(k - self.me, side));
            } else {
                self.y_bound[k - mg] = y;
                self.active.push(Active::Bound(k - mg, side));
            }
        }
        // Largest absolute violation of the returned x (in v coordinates; `mv` = Mv always).
        self.violation = self.current_violation();
        status
    }

    /// The solution (or, after `IterationLimit`, the iterate with the smallest violation).
    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }
    /// Multipliers y of the equalities: Hx + f + Aₑᵀy_eq + Cᵀy_row = 0.
    pub fn eq_multipliers(&self) -> &DVector<f64> {
        &self.y_eq
    }
    /// Multipliers of the rows of C: ≥ 0 with the upper side active, ≤ 0 with the lower, 0 inactive.
    pub fn row_multipliers(&self) -> &DVector<f64> {
        &self.y_row
    }
    /// Multipliers of the simple bounds of [`Solver::solve_with_bounds`] (zero after
    /// [`Solver::solve`]): ≥ 0 with xᵢ = ubᵢ active, ≤ 0 with xᵢ = lbᵢ active, 0 inactive.
    pub fn bound_multipliers(&self) -> &DVector<f64> {
        &self.y_bound
    }
    /// The active set of the last solve (the warm start of the next).
    pub fn active_set(&self) -> &[Active] {
        &self.active
    }
    /// Iterations of the last solve.
    pub fn iterations(&self) -> usize {
        self.iterations
    }
    /// Largest constraint violation of [`Solver::x`] (absolute; ≤ 0 when strictly feasible).
    pub fn violation(&self) -> f64 {
        self.violation.max(0.0)
    }
    /// Number of variables n.
    pub fn num_variables(&self) -> usize {
        self.n
    }
}

/// Lower/upper bound vectors are usable: no NaN, no lower = +∞ or upper = −∞, lower ≤ upper
/// (`crossed` builds the error for the last case, which differs for rows and variables).
fn check_interval(
    names: (&'static str, &'static str),
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    crossed: impl Fn(usize, f64, f64) -> InputError,
) -> Result<(), InputError> {
    for (i, (&l, &u)) in lo.iter().zip(hi.iter()).enumerate() {
        if l.is_nan() || l == f64::INFINITY {
            return Err(InputError::NonFinite { matrix: names.0, row: i, col: 0, value: l });
        }
        if u.is_nan() || u == f64::NEG_INFINITY {
            return Err(InputError::NonFinite { matrix: names.1, row: i, col: 0, value: u });
        }
        if l > u {
            return Err(crossed(i, l, u));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
