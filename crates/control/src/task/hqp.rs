//! HQP — hierarchical quadratic programming on the nominal model, the constrained model-based
//! Ch. 4 baseline "\[61\] style", as Sec. 4.1.1 and 4.4.3 describe it: one QP per priority level
//! over the torque, Cartesian forces through the equivalent Cartesian mass matrix (JM⁻¹Jᵀ)⁻¹ in the
//! costs, strict hierarchy by equality constraints built with the nominal inertia (no null-space
//! projection), torque limits as constraints.
//!
//! The bibliography is not available; this is the project's reading. With the nominal model's
//! M̂(q) (rotor inertia included) and ĥ = Ĉq̇ + ĝ + D̂q̇ (D̂ its viscous friction, as in
//! [`crate::osf`]), at each period and for i = 1 … r:
//!
//! - Λᵢ = (Jᵢ M̂⁻¹ Jᵢᵀ)⁻¹ (the unprojected Cartesian mass of level i), ẍ_{i,ref} =
//!   ẍ_{i,d} − K_V ẋ̃ᵢ − K_P x̃ᵢ (4.3);
//! - τ*ᵢ = argmin_τ ‖Λᵢ (Jᵢ M̂⁻¹ (τ − ĥ) + J̇ᵢq̇ − ẍ_{i,ref})‖² + ε‖τ − ĥ‖²
//!   s.t. J_p M̂⁻¹ τ = J_p M̂⁻¹ τ*_p for every higher level p < i, −τ_max ≤ τ ≤ τ_max.
//!
//! The cost is the level's Cartesian-force residual: Λᵢ times the difference between the task
//! acceleration the torque would give on the nominal model and the one (4.3) asks for. The
//! equalities keep each higher level's nominal task acceleration J_p M̂⁻¹(τ − ĥ) where its own QP
//! put it (−J_p M̂⁻¹ĥ is the same on both sides and drops out) — with the nominal inertia, which is
//! what the dissertation blames for HQP's degraded dynamic consistency under model error.
//! ε = `regularization` (default 10⁻⁶, in the cost's units: (N·m)⁻² against Λ-weighted
//! accelerations of order 1–100) makes the Hessian H = GᵀG + εI, G = Λᵢ Jᵢ M̂⁻¹, positive definite
//! and picks τ closest to ĥ among the torques the level leaves free; its bias on a level's own
//! task is of order ε/σ_min(G)². The QP handed to [`tdectl_qp::Solver`] is
//! min ½τᵀHτ + fᵀτ with f = Gᵀ(Λᵢ(J̇ᵢq̇ − ẍ_{i,ref}) − Gĥ) − εĥ; one solver per level, built once
//! with the level's shapes (Σ_{p<i} m_p equality rows), refactored with
//! [`tdectl_qp::Solver::update_hessian`] and [`tdectl_qp::Solver::update_constraints`] each period,
//! warm-started from its previous active set. τ = τ*_r.
//!
//! τ = τ*_{i−1} satisfies every constraint of level i, so a level's QP is always feasible in exact
//! arithmetic. If a QP still does not return `Solved` (iteration limit, numerical trouble), the
//! controller falls back to the last torque solved this period (τ*_{i−1}; for level 1 the previous
//! command), clamped, skips the remaining levels, and counts it (`fallbacks`).
//!
//! **Singularity** (kinematic, the one the dissertation attributes to \[61\]): level i is singular
//! when λ_min(Jᵢ M̂⁻¹ Jᵢᵀ) < `singular_tolerance` · λ_max(Jᵢ M̂⁻¹ Jᵢᵀ), or λ_max = 0 (a zero
//! Jacobian); then `step` returns [`ControlError::Singular`] naming Λᵢ. Default 10⁻⁴.
//!
//! **Inequality tasks** (not in the dissertation; [`crate::task::TaskBound`]): bounds on task
//! coordinates x_b, a constraint of their level and the levels below, as rows of every QP from
//! that level on: the look-ahead y = x_b + (T_s + τ_b) ẋ_b + τ_b T_s ẍ_b of the nominal model's
//! next step (ẍ_b = J_b M̂⁻¹(τ − ĥ) + J̇_b q̇) within [lower, upper], a velocity damper that slows
//! an approach with time constant τ_b. HQP has no softening: a bound the torque limits cannot meet
//! (the arm already beyond it and moving out) makes its level fall back as above.
//!
//! Diagnostics: `conditioning_L{i}` (λ_min/λ_max of Jᵢ M̂⁻¹ Jᵢᵀ), `qp_iterations` (sum over the
//! levels), `fallbacks` (cumulative).

// Comparisons are written so that NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::common::{check_scalar, clamp_torque};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, QpSnapshot, ReferenceSample};
use crate::osf::{
    check_common, cholesky_in_place, cholesky_solve, spd_inverse, subscript, sym_eig_extremes,
    task_accelerations, DEFAULT_SINGULAR_TOLERANCE,
};
use crate::task::{BoundState, TaskState, Tasks};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;
use tdectl_model::{crba, nonlinear_effects, Data, Model};
use tdectl_qp::{Settings, Solver, Status};

/// HQP parameters.
#[derive(Clone, Debug)]
pub struct HqpConfig {
    /// The task hierarchy with K_P, K_V per task (Table 4.1 / 4.5).
    pub tasks: Tasks,
    /// Torque limits, N·m (simple bounds of every QP).
    pub torque_limit: Vec<f64>,
    /// Relative eigenvalue floor of Jᵢ M̂⁻¹ Jᵢᵀ (> 0, < 1; default 10⁻⁴).
    pub singular_tolerance: f64,
    /// ε of the cost (> 0; default 10⁻⁶).
    pub regularization: f64,
    /// QP solver settings.
    pub qp: Settings,
    /// T_s, s: the step of the inequality tasks' one-step prediction (1 ms).
    pub sample_time: f64,
}

impl HqpConfig {
    /// Defaults: tolerance 10⁻⁴, ε = 10⁻⁶, default solver settings.
    pub fn new(tasks: Tasks, torque_limit: Vec<f64>) -> Self {
        Self {
            tasks,
            torque_limit,
            singular_tolerance: DEFAULT_SINGULAR_TOLERANCE,
            regularization: 1e-6,
            sample_time: 1e-3,
            qp: Settings::default(),
        }
    }
}

/// One level's QP and its buffers.
#[derive(Clone, Debug)]
struct Level {
    name: String,
    singular: String,
    rows: Range<usize>,
    solver: Solver,
    /// Jᵢ M̂⁻¹ Jᵢᵀ, then its Cholesky factor (m×m).
    b: DMatrix<f64>,
    work: DMatrix<f64>,
    /// G = Λᵢ Jᵢ M̂⁻¹ (m×n).
    g: DMatrix<f64>,
    /// Λᵢ(J̇q̇ − ẍ_ref) − Gĥ (m).
    d: DVector<f64>,
    h: DMatrix<f64>,
    f: DVector<f64>,
    a_eq: DMatrix<f64>,
    b_eq: DVector<f64>,
    /// The inequality tasks' rows J_b M̂⁻¹ (every level has them; the bounds of those that do not
    /// constrain it are ±∞).
    c: DMatrix<f64>,
    l: DVector<f64>,
    u: DVector<f64>,
    x: DVector<f64>,
    status: Status,
    iterations: usize,
}

impl Level {
    /// Jᵢ M̂⁻¹ Jᵢᵀ (symmetrized) into `b` from `jm` = J M̂⁻¹ and the stacked Jacobian; returns
    /// λ_min/λ_max of it (0 when λ_max ≤ 0), the singularity criterion's ratio.
    fn factor_task_inverse_inertia(&mut self, jm: &DMatrix<f64>, jacobian: &DMatrix<f64>) -> f64 {
        let n = jm.ncols();
        let r = self.rows.clone();
        for (a, i) in r.clone().enumerate() {
            for (b, c) in r.clone().enumerate() {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += jm[(i, k)] * jacobian[(c, k)];
                }
                self.b[(a, b)] = acc;
            }
        }
        let m = r.len();
        for a in 0..m {
            for b in a + 1..m {
                let x = 0.5 * (self.b[(a, b)] + self.b[(b, a)]);
                self.b[(a, b)] = x;
                self.b[(b, a)] = x;
            }
        }
        self.work.copy_from(&self.b);
        let (lo, hi) = sym_eig_extremes(&mut self.work);
        if hi > 0.0 {
            lo / hi
        } else {
            0.0
        }
    }

    /// G = Λᵢ Jᵢ M̂⁻¹, column by column through the Cholesky factor in `b` of Jᵢ M̂⁻¹ Jᵢᵀ (`col`:
    /// scratch of at least the level's rows).
    fn force_map(&mut self, jm: &DMatrix<f64>, col: &mut [f64]) {
        let r = self.rows.clone();
        let m = r.len();
        for j in 0..jm.ncols() {
            let col = &mut col[..m];
            for (a, i) in r.clone().enumerate() {
                col[a] = jm[(i, j)];
            }
            cholesky_solve(&self.b, col);
            for (a, x) in col.iter().enumerate() {
                self.g[(a, j)] = *x;
            }
        }
    }

    /// d = Λᵢ(J̇ᵢq̇ − ẍ_{i,ref}) − G ĥ.
    fn force_offset(&mut self, jdot_qdot: &DVector<f64>, xdd_ref: &DVector<f64>, h_hat: &DVector<f64>) {
        let r = self.rows.clone();
        let m = r.len();
        for (a, i) in r.clone().enumerate() {
            self.d[a] = jdot_qdot[i] - xdd_ref[i];
        }
        cholesky_solve(&self.b, self.d.as_mut_slice());
        for a in 0..m {
            let mut acc = 0.0;
            for k in 0..h_hat.len() {
                acc += self.g[(a, k)] * h_hat[k];
            }
            self.d[a] -= acc;
        }
    }

    /// The cost: H = GᵀG + εI, f = Gᵀd − εĥ.
    fn cost(&mut self, eps: f64, h_hat: &DVector<f64>) {
        let m = self.rows.len();
        for i in 0..h_hat.len() {
            for j in 0..=i {
                let mut acc = 0.0;
                for a in 0..m {
                    acc += self.g[(a, i)] * self.g[(a, j)];
                }
                self.h[(i, j)] = acc;
                self.h[(j, i)] = acc;
            }
            self.h[(i, i)] += eps;
            let mut acc = 0.0;
            for a in 0..m {
                acc += self.g[(a, i)] * self.d[a];
            }
            self.f[i] = acc - eps * h_hat[i];
        }
    }

    /// The priority equalities of level `l`: J_p M̂⁻¹ τ = J_p M̂⁻¹ τ*_p for every p < l.
    fn priority_equalities(&mut self, l: usize, tasks: &Tasks, jm: &DMatrix<f64>, tau_star: &DMatrix<f64>) {
        let n = jm.ncols();
        for p in 0..l {
            let rp = tasks.level_rows(p);
            for i in rp {
                let mut acc = 0.0;
                for k in 0..n {
                    self.a_eq[(i, k)] = jm[(i, k)];
                    acc += jm[(i, k)] * tau_star[(p, k)];
                }
                self.b_eq[i] = acc;
            }
        }
    }

    /// The inequality tasks' rows for level `l` (0-based): the look-ahead of the nominal model's
    /// next step, y = x_b + (T_s + τ_b) ẋ_b + τ_b T_s ẍ_b with ẍ_b = J_b M̂⁻¹(τ − ĥ) + J̇_b q̇, inside
    /// [lower, upper] for the bounds of this level and above (rows divided by τ_b T_s); ±∞ for the
    /// others.
    fn bound_rows(
        &mut self,
        l: usize,
        tasks: &Tasks,
        b: &BoundState,
        m_inv: &DMatrix<f64>,
        h_hat: &DVector<f64>,
        dt: f64,
    ) {
        let n = m_inv.nrows();
        let (lower, upper) = tasks.bound_limits();
        let lookahead = tasks.bound_lookahead();
        for k in 0..self.c.nrows() {
            let mut drift = b.jdot_qdot[k];
            for a in 0..n {
                let jm: f64 = (0..n).map(|j| b.jacobian[(k, j)] * m_inv[(j, a)]).sum();
                self.c[(k, a)] = jm;
                drift -= jm * h_hat[a];
            }
            if tasks.bound_level(k) > l + 1 {
                (self.l[k], self.u[k]) = (f64::NEG_INFINITY, f64::INFINITY);
                continue;
            }
            let tau_b = lookahead[k];
            let scale = tau_b * dt;
            let fixed = b.value[k] + (dt + tau_b) * b.velocity[k] + scale * drift;
            self.l[k] = (lower[k] - fixed) / scale;
            self.u[k] = (upper[k] - fixed) / scale;
        }
    }

    /// Refactor the solver with this period's H and equalities and solve with the torque bounds;
    /// the status, iterations and x are kept.
    fn solve(&mut self, lb: &DVector<f64>, ub: &DVector<f64>) {
        let ok = self.solver.update_hessian(&self.h).is_ok()
            && self.solver.update_constraints(&self.a_eq, &self.c).is_ok();
        self.status = if ok {
            self.solver.solve_with_bounds(&self.f, &self.b_eq, &self.l, &self.u, lb, ub)
        } else {
            Status::InvalidInput(tdectl_qp::InputError::NotPositiveDefinite { row: 0 })
        };
        self.iterations = self.solver.iterations();
        self.x.copy_from(self.solver.x());
    }
}

/// The HQP controller (owns its nominal model, one QP solver per level and workspaces).
#[derive(Clone, Debug)]
pub struct Hqp {
    model: Model,
    data: Data,
    tasks: Tasks,
    state: TaskState,
    levels: Vec<Level>,
    limit: Vec<f64>,
    lb: DVector<f64>,
    ub: DVector<f64>,
    eps: f64,
    tolerance: f64,
    viscous: Vec<f64>,
    xdd_ref: DVector<f64>,
    m_hat: DMatrix<f64>,
    m_inv: DMatrix<f64>,
    chol: DMatrix<f64>,
    h_hat: DVector<f64>,
    /// Jᵢ M̂⁻¹ stacked (rows × n).
    jm: DMatrix<f64>,
    /// τ*ᵢ stacked per level (r × n).
    tau_star: DMatrix<f64>,
    col: Vec<f64>,
    tau: DVector<f64>,
    conditioning: Vec<f64>,
    qp_iterations: usize,
    fallbacks: usize,
    /// Levels solved in the last step (for `visit_qps`).
    solved_levels: usize,
    /// The inequality tasks' coordinates, and T_s.
    bounds: BoundState,
    dt: f64,
}

impl Hqp {
    /// HQP on the nominal `model` (e.g. [`crate::abs::nominal_model`]); checks every parameter.
    pub fn new(model: Model, c: HqpConfig) -> ControlResult<Self> {
        let n = model.nv();
        check_common(&c.tasks, n, &c.torque_limit, c.singular_tolerance)?;
        check_scalar("regularization", c.regularization)?;
        let qp_err = |e: tdectl_qp::InputError| ControlError::Parameter {
            field: "qp".into(),
            value: format!("{:?}", c.qp),
            reason: e.to_string(),
        };
        let mut levels = Vec::with_capacity(c.tasks.levels());
        for l in 0..c.tasks.levels() {
            let rows = c.tasks.level_rows(l);
            let m = rows.len();
            let me = rows.start;
            let h = DMatrix::identity(n, n);
            let a_eq = DMatrix::zeros(me, n);
            let cm = DMatrix::zeros(c.tasks.bound_rows(), n);
            let solver = Solver::new(&h, &a_eq, &cm, c.qp).map_err(qp_err)?;
            let s = subscript(l + 1);
            levels.push(Level {
                name: format!("hqp_L{}", l + 1),
                singular: format!("Λ{s} = (J{s} M̂⁻¹ J{s}ᵀ)⁻¹"),
                rows,
                solver,
                b: DMatrix::zeros(m, m),
                work: DMatrix::zeros(m, m),
                g: DMatrix::zeros(m, n),
                d: DVector::zeros(m),
                h,
                f: DVector::zeros(n),
                a_eq,
                b_eq: DVector::zeros(me),
                l: DVector::from_element(cm.nrows(), f64::NEG_INFINITY),
                u: DVector::from_element(cm.nrows(), f64::INFINITY),
                c: cm,
                x: DVector::zeros(n),
                status: Status::Solved,
                iterations: 0,
            });
        }
        let lim = DVector::from_column_slice(&c.torque_limit);
        let viscous = model.joints().iter().map(|j| j.damping).collect();
        let r = c.tasks.levels();
        check_scalar("sample_time", c.sample_time)?;
        Ok(Self {
            bounds: c.tasks.bound_state(),
            dt: c.sample_time,
            data: Data::new(&model),
            model,
            state: c.tasks.state(),
            xdd_ref: DVector::zeros(c.tasks.rows()),
            jm: DMatrix::zeros(c.tasks.rows(), n),
            tasks: c.tasks,
            levels,
            lb: -&lim,
            ub: lim,
            limit: c.torque_limit,
            eps: c.regularization,
            tolerance: c.singular_tolerance,
            viscous,
            m_hat: DMatrix::zeros(n, n),
            m_inv: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            h_hat: DVector::zeros(n),
            tau_star: DMatrix::zeros(r, n),
            col: vec![0.0; n],
            tau: DVector::zeros(n),
            conditioning: vec![f64::NAN; r],
            qp_iterations: 0,
            fallbacks: 0,
            solved_levels: 0,
        })
    }

    /// The nominal model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// QPs that did not return `Solved` since construction or reset.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// M̂(q), ĥ = Ĉq̇ + ĝ + D̂q̇ and M̂⁻¹ of the nominal model at the measured state.
    fn nominal_dynamics(&mut self, meas: &Measurement) -> ControlResult<()> {
        let (q, v) = (meas.q.as_slice(), meas.v.as_slice());
        self.m_hat.copy_from(crba(&self.model, &mut self.data, q)?);
        self.h_hat.copy_from(nonlinear_effects(&self.model, &mut self.data, q, v)?);
        for i in 0..self.h_hat.len() {
            self.h_hat[i] += self.viscous[i] * meas.v[i];
        }
        if !spd_inverse(&self.m_hat, &mut self.chol, &mut self.m_inv, &mut self.col) {
            return Err(ControlError::Singular { matrix: "M̂".into(), time: meas.time });
        }
        Ok(())
    }

    /// Jᵢ M̂⁻¹ for all rows, into `jm`.
    fn task_inverse_inertia(&mut self) {
        let n = self.tau.len();
        let s = &self.state;
        for i in 0..self.tasks.rows() {
            for j in 0..n {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += s.jacobian[(i, k)] * self.m_inv[(k, j)];
                }
                self.jm[(i, j)] = acc;
            }
        }
    }

    /// Each level's QP in priority order, its solution τ*ᵢ kept in `tau_star`; stops at the first
    /// that does not return `Solved` with a finite τ and returns its index.
    fn solve_levels(&mut self) -> Option<usize> {
        let n = self.tau.len();
        for l in 0..self.levels.len() {
            let lv = &mut self.levels[l];
            lv.bound_rows(l, &self.tasks, &self.bounds, &self.m_inv, &self.h_hat, self.dt);
            lv.force_map(&self.jm, &mut self.col);
            lv.force_offset(&self.state.jdot_qdot, &self.xdd_ref, &self.h_hat);
            lv.cost(self.eps, &self.h_hat);
            lv.priority_equalities(l, &self.tasks, &self.jm, &self.tau_star);
            lv.solve(&self.lb, &self.ub);
            self.qp_iterations += lv.iterations;
            self.solved_levels = l + 1;
            if lv.status != Status::Solved || lv.x.iter().any(|x| !x.is_finite()) {
                return Some(l);
            }
            for k in 0..n {
                self.tau_star[(l, k)] = lv.x[k];
            }
        }
        None
    }

    /// τ = τ*_r, or after a failed QP at level `fallback_from` the last torque solved this period
    /// (τ*_{l−1}; for level 1 the previous command), counted as a fallback.
    fn apply_last_solution(&mut self, fallback_from: Option<usize>) {
        let n = self.tau.len();
        match fallback_from {
            None => {
                let r = self.levels.len() - 1;
                for k in 0..n {
                    self.tau[k] = self.tau_star[(r, k)];
                }
            }
            Some(l) => {
                self.fallbacks += 1;
                if l > 0 {
                    for k in 0..n {
                        self.tau[k] = self.tau_star[(l - 1, k)];
                    }
                }
                // Level 1 failed: keep the previous command.
            }
        }
    }
}

impl Controller for Hqp {
    fn name(&self) -> &str {
        "hqp"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tau.fill(0.0);
        self.conditioning.fill(f64::NAN);
        self.qp_iterations = 0;
        self.fallbacks = 0;
        self.solved_levels = 0;
        for lv in &mut self.levels {
            lv.solver.reset();
        }
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let (q, v) = (meas.q.as_slice(), meas.v.as_slice());
        self.tasks.evaluate(q, v, reference, &mut self.state)?;
        task_accelerations(&self.tasks, &self.state, &mut self.xdd_ref);
        self.nominal_dynamics(meas)?;
        self.tasks.evaluate_bounds(q, v, &mut self.bounds)?;
        self.task_inverse_inertia();
        self.conditioning.fill(f64::NAN);
        self.qp_iterations = 0;
        self.solved_levels = 0;
        // Every level's kinematic check first: a singular level stops the controller before any QP.
        for (l, lv) in self.levels.iter_mut().enumerate() {
            let ratio = lv.factor_task_inverse_inertia(&self.jm, &self.state.jacobian);
            self.conditioning[l] = ratio;
            if !(ratio >= self.tolerance) || !cholesky_in_place(&mut lv.b) {
                return Err(ControlError::Singular { matrix: lv.singular.clone(), time: meas.time });
            }
        }
        let fallback_from = self.solve_levels();
        self.apply_last_solution(fallback_from);
        clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut names: Vec<String> = (1..=self.levels.len()).map(|i| format!("conditioning_L{i}")).collect();
        names.push("qp_iterations".into());
        names.push("fallbacks".into());
        names
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let r = self.levels.len();
        out[..r].copy_from_slice(&self.conditioning);
        out[r] = self.qp_iterations as f64;
        out[r + 1] = self.fallbacks as f64;
    }

    fn visit_qps(&self, visit: &mut dyn FnMut(&QpSnapshot<'_>)) {
        for lv in &self.levels[..self.solved_levels] {
            visit(&QpSnapshot {
                name: &lv.name,
                constant_matrices: false,
                h: &lv.h,
                f: &lv.f,
                a_eq: &lv.a_eq,
                b_eq: &lv.b_eq,
                c: &lv.c,
                l: &lv.l,
                u: &lv.u,
                lb: &self.lb,
                ub: &self.ub,
                x: &lv.x,
                status: lv.status,
                iterations: lv.iterations,
            });
        }
    }
}
