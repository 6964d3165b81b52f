//! [`Solver`]: its workspace, set-up and updates of the problem data, the solve entry points with
//! their input checks and the shift to the least-distance problem, and the results.

use crate::check::{check_dims, check_finite, check_interval};
use crate::factor::{dot8, dot_short, solve_l, solve_lt, solve_lt_rows};
use crate::{Active, InputError, Settings, Side, Status};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// A dense strictly convex QP set up once (H factorized) and solved many times.
#[derive(Clone, Debug)]
pub struct Solver {
    pub(crate) settings: Settings,
    pub(crate) n: usize,
    pub(crate) me: usize,
    pub(crate) mc: usize,
    /// Cholesky factor L of H (lower), and with [`Solver::use_row_spans`] its rows
    /// (`l_rows[i·n + j]` = L_ij) for solves with Lᵀ.
    pub(crate) l: DMatrix<f64>,
    pub(crate) l_rows: Vec<f64>,
    /// The row-span mode ([`Solver::use_row_spans`]).
    pub(crate) row_spans: bool,
    /// [Aₑ; C] as given (kept to refactor after [`Solver::update_hessian`]).
    pub(crate) rows: DMatrix<f64>,
    /// With [`Solver::use_row_spans`], the same rows row-major, and per row the columns from its
    /// first to one past its last nonzero.
    pub(crate) rows_rm: Vec<f64>,
    pub(crate) row_span: Vec<(usize, usize)>,
    /// Set when [`Solver::update_hessian`] was given an H it cannot factor.
    pub(crate) broken: Option<InputError>,
    /// Rows of M = [Aₑ; C; I]L⁻ᵀ, stored transposed (column k = row k of M), n × (me + mc + n).
    /// Constraint me + mc + i is the simple bound of x_i; its column L⁻¹eᵢ is zero above row i.
    pub(crate) mt: DMatrix<f64>,
    /// Simple bounds given in this solve (else constraints me + mc.. are skipped).
    pub(crate) bounds_on: bool,
    /// ‖row k of M‖².
    pub(crate) row_norm2: Vec<f64>,
    /// Column k of `mt` and `row_norm2[k]` are those of the current L and rows (in the row-span
    /// mode they are formed when first needed).
    pub(crate) col_ready: Vec<bool>,
    /// Per constraint k: lower / upper bound of M_k v (shifted by the unconstrained solution).
    pub(crate) lo: Vec<f64>,
    pub(crate) hi: Vec<f64>,
    /// Original bound magnitudes, for relative tolerances.
    pub(crate) scale: Vec<f64>,
    pub(crate) is_eq: Vec<bool>,
    // Working set: constraint index, sign (+1 upper / equality as upper, −1 lower).
    pub(crate) w: Vec<usize>,
    pub(crate) sgn: Vec<f64>,
    pub(crate) lam: Vec<f64>,
    pub(crate) lam_star: Vec<f64>,
    pub(crate) dir: Vec<f64>,
    pub(crate) in_w: Vec<bool>,
    // LDLᵀ of the signed Gram matrix G = S M_W M_Wᵀ S: unit lower `ldl` (row-major, kmax×kmax), pivots.
    pub(crate) ldl: Vec<f64>,
    pub(crate) piv: Vec<f64>,
    pub(crate) tmp: Vec<f64>,
    pub(crate) kmax: usize,
    /// The LDLᵀ factor matches `w` and the current rows (false after `update_constraints`).
    pub(crate) factor_valid: bool,
    // Iterates.
    pub(crate) v: DVector<f64>,
    pub(crate) mv: DVector<f64>,
    pub(crate) x: DVector<f64>,
    pub(crate) y_eq: DVector<f64>,
    pub(crate) y_row: DVector<f64>,
    pub(crate) y_bound: DVector<f64>,
    pub(crate) x_free: DVector<f64>,
    /// L⁻ᵀL⁻¹f (so x = L⁻ᵀv − xw); the shift of the simple bounds.
    pub(crate) xw: DVector<f64>,
    /// Best primal iterate of the current solve (smallest violation) and its violation.
    pub(crate) best_v: DVector<f64>,
    pub(crate) best_viol: f64,
    /// Violation of the last iterate (differs from `violation` only after `IterationLimit`).
    pub(crate) last_viol: f64,
    pub(crate) active: Vec<Active>,
    pub(crate) iterations: usize,
    pub(crate) violation: f64,
    /// The iteration cap of the next solves: `settings.max_iterations`, or less after
    /// [`Solver::set_work_limits`].
    pub(crate) cap: usize,
    /// Stop at this instant ([`Status::TimeLimit`]), if set.
    pub(crate) deadline: Option<Instant>,
}

/// |t| if finite, else 0.
fn finite_abs(t: f64) -> f64 {
    if t.is_finite() {
        t.abs()
    } else {
        0.0
    }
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
            l_rows: Vec::new(),
            row_spans: false,
            rows: DMatrix::zeros(mtot, n),
            rows_rm: Vec::new(),
            row_span: Vec::new(),
            broken: None,
            mt: DMatrix::zeros(n, mall),
            bounds_on: false,
            row_norm2: vec![0.0; mall],
            col_ready: vec![false; mall],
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
            cap: settings.max_iterations,
            deadline: None,
        };
        s.factor_hessian(h)?;
        s.update_constraints(a_eq, c)?;
        Ok(s)
    }

    /// Replaces H (same size, symmetric positive definite) and refactorizes; keeps Aₑ and C (their
    /// rows of M are recomputed) and the warm-start active set. For problems whose Hessian moves
    /// with the state (task-space MPC: it depends on the Jacobians). O(n³ + (mₑ + m)n²), or in
    /// the row-span mode ([`Solver::use_row_spans`]) O(n³) here and O(n²) in the solve for each
    /// constraint that enters the working set; no allocation.
    pub fn update_hessian(&mut self, h: &DMatrix<f64>) -> Result<(), InputError> {
        check_dims("h", h.shape(), self.n, self.n)?;
        let result = self.factor_hessian(h).and_then(|()| self.load_rows());
        // A failed factorization leaves no usable L: every solve reports it until a good H comes.
        self.broken = result.err();
        result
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
        if self.row_spans {
            self.copy_row_spans();
        }
        Ok(())
    }

    /// Products with the rows over their nonzero spans, from the rows themselves, in place of
    /// the dense rows of M = [Aₑ; C]L⁻ᵀ: each row's bound shift as aₖ·H⁻¹f, and each row's value
    /// as aₖ·(L⁻ᵀv), one triangular solve per iteration (which the simple bounds need anyway). For rows
    /// with leading and trailing zeros (an MPC's prediction rows are triangular) this is about
    /// half the work. The rows of M are then needed only for the working entries, so after
    /// [`Solver::update_hessian`] or [`Solver::update_constraints`] each is formed when it first
    /// enters the working set (O(n²) each) instead of all at once (O((mₑ + m + n)n²)): for a
    /// Hessian that moves every step, the solve pays for the constraints it activates. The
    /// result is the same up to rounding (the sums are taken in another order), so a caller
    /// whose results must stay bit-identical keeps the default. Kept through the updates;
    /// allocates once, here.
    pub fn use_row_spans(&mut self) {
        self.row_spans = true;
        self.copy_factor_rows();
        self.copy_row_spans();
    }

    /// The rows row-major with their nonzero spans (the row-span mode).
    fn copy_row_spans(&mut self) {
        let (n, mtot) = (self.n, self.me + self.mc);
        self.rows_rm.resize(mtot * n, 0.0);
        self.row_span.resize(mtot, (0, 0));
        let rows = self.rows.as_slice();
        for k in 0..mtot {
            let row = &mut self.rows_rm[k * n..(k + 1) * n];
            for (j, r) in row.iter_mut().enumerate() {
                *r = rows[j * mtot + k];
            }
            let first = row.iter().position(|&r| r != 0.0).unwrap_or(0);
            let last = row.iter().rposition(|&r| r != 0.0).map_or(0, |i| i + 1);
            self.row_span[k] = (first, last.max(first));
        }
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

    /// Bounds the work of the following solves below [`Settings::max_iterations`]: at most
    /// `max_iterations` iterations (the smaller of the two counts; `None`: the setting's; 0 allowed:
    /// the solve stops at once with the unconstrained minimiser as its best iterate) and, with a
    /// `deadline`, no iteration started at or after that instant ([`Status::TimeLimit`]). A
    /// real-time caller gives each QP of a step what is left of the step's budget. The deadline
    /// is read once per iteration (a clock read, tens of ns); results stop being repeatable once
    /// it binds. Kept until changed; allocates nothing.
    pub fn set_work_limits(&mut self, max_iterations: Option<usize>, deadline: Option<Instant>) {
        self.cap =
            max_iterations.map_or(self.settings.max_iterations, |m| m.min(self.settings.max_iterations));
        self.deadline = deadline;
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
            if vec.as_slice().iter().all(|v| v.is_finite()) {
                continue;
            }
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
        self.x_free.as_mut_slice().copy_from_slice(f.as_slice());
        solve_l(&self.l, self.x_free.as_mut_slice());
        if self.row_spans {
            // xw = L⁻ᵀw0 = H⁻¹f: the shift of the simple bounds, and (times a row) of the rows.
            self.xw.as_mut_slice().copy_from_slice(self.x_free.as_slice());
            solve_lt_rows(&self.l_rows, self.xw.as_mut_slice());
        }
        // Row k: a_k x = a_k L⁻ᵀ (v − w0) = M_k v − M_k w0, with M_k w0 = a_k H⁻¹f = a_k xw.
        for k in 0..me + mc {
            let shift = if self.row_spans {
                let (first, last) = self.row_span[k];
                dot_short(&self.rows_rm[k * n + first..k * n + last], &self.xw.as_slice()[first..last])
            } else {
                dot8(&self.mt.as_slice()[k * n..(k + 1) * n], self.x_free.as_slice())
            };
            let (lo, hi, sc) = if k < me {
                (b_eq[k], b_eq[k], b_eq[k].abs())
            } else {
                let (a, b) = (l[k - me], u[k - me]);
                let (sa, sb) = (finite_abs(a), finite_abs(b));
                (a, b, if sb > sa { sb } else { sa })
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
                if !self.row_spans {
                    self.xw.as_mut_slice().copy_from_slice(self.x_free.as_slice());
                    solve_lt(&self.l, self.xw.as_mut_slice());
                }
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

    /// x from the final v, the multipliers and the active set from the working set, and the
    /// violation of x.
    pub(crate) fn finish(&mut self, status: Status) -> Status {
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
        self.y_eq.as_mut_slice().fill(0.0);
        self.y_row.as_mut_slice().fill(0.0);
        self.y_bound.as_mut_slice().fill(0.0);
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
    /// How many constraints the next solve's warm start begins with (0 after [`Solver::reset`],
    /// or when the last solve ended with none active): with none, the first iteration only
    /// checks the unconstrained minimiser −H⁻¹f against every constraint.
    pub fn warm_start_len(&self) -> usize {
        self.w.len()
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
