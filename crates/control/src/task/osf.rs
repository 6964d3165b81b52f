//! OSF — the operational-space formulation with successive null-space projections, the model-based
//! Ch. 4 baseline "\[150\] style" (Khatib's OSF \[142\], dynamically consistent prioritization as
//! in Sentis and Khatib, tracking form of \[150\]; Sec. 4.1.1, 4.5).
//!
//! The bibliography is not available; this is the project's reading. With r priority levels of
//! tasks xᵢ = fᵢ(q), Jacobians Jᵢ (4.1)–(4.2), and an inertia W (here the nominal M̂(q), rotor
//! inertia included, of [`crate::abs::nominal_model`]):
//!
//! - N₀ = I; for i = 1 … r: prioritized Jacobian J_{i|p} = Jᵢ N_{i−1};
//!   Λ_{i|p} = (J_{i|p} W⁻¹ J_{i|p}ᵀ)⁻¹ (prioritized inertia);
//!   J̄_{i|p} = W⁻¹ J_{i|p}ᵀ Λ_{i|p} (dynamically consistent generalized inverse);
//!   Nᵢ = N_{i−1} − J̄_{i|p} J_{i|p} (so Jₖ Nᵢ = 0 for k ≤ i, and W Nᵢ = Nᵢᵀ W);
//! - task accelerations from the target dynamics (4.3): ẍ_{i,ref} = ẍ_{i,d} − K_V ẋ̃ᵢ − K_P x̃ᵢ;
//! - task forces Fᵢ = Λ_{i|p} (ẍ_{i,ref} − J̇ᵢq̇ − Jᵢ q̈_{i−1}) with q̈₀ = 0 and
//!   q̈ᵢ = q̈_{i−1} + W⁻¹ J_{i|p}ᵀ Fᵢ (= q̈_{i−1} + J̄_{i|p}(…)): the J̇q̇ term and the coupling
//!   Jᵢ q̈_{i−1} of the higher levels' accelerations into level i are compensated, so that
//!   Jᵢ q̈ᵣ + J̇ᵢ q̇ = ẍ_{i,ref} for every level when W is the true inertia;
//! - if rows are left (n > Σ mᵢ): q̈ ← q̈_r + N_r(−k_N q̇), a joint damping k_N (`null_damping`,
//!   1/s) acting only in the remaining null space (project's choice; 0 turns it off). None of the
//!   dissertation's hierarchies (planar3 2 + 1 rows, iiwa14 3 + 3 + 1 rows) leaves any;
//! - τ = W q̈ + ĥ = Σᵢ J_{i|p}ᵀ Fᵢ (+ N_rᵀ W (−k_N q̇)) + ĥ, with ĥ = Ĉ q̇ + ĝ + D̂ q̇ of the
//!   nominal model (D̂ its viscous friction, as in [`crate::computed_torque`]: the identified
//!   model includes it); clamped to ±`torque_limit`.
//!
//! W q̈ is the same torque as Σ J_{i|p}ᵀ Fᵢ (W J̄_{i|p} = J_{i|p}ᵀ Λ_{i|p}); it is computed through
//! q̈ because the same algebra serves TDEOSF ([`crate::tdeosf`]), whose W is the constant M̄ and
//! whose ĥ is the TDE.
//!
//! **Singularity criterion** (project's choice): level i is singular when
//! λ_min(J_{i|p} W⁻¹ J_{i|p}ᵀ) < `singular_tolerance` · λ_max(Jᵢ W⁻¹ Jᵢᵀ): the smallest
//! eigenvalue of the matrix to invert, relative to the largest of the same task's unprojected
//! inverse inertia (unit-free and invariant to scaling W, so one tolerance serves M̂ and M̄). It
//! trips at a kinematic singularity of a level (planar3 straight arm: J₁ M̂⁻¹ J₁ᵀ has rank 1) and
//! at an algorithmic one (J_{i|p} → 0 while Jᵢ does not, RT2's conflict), and is ≥ about 10⁻²
//! along ordinary motions. Default 10⁻⁴ (a singular value ratio of 10⁻² of J_{i|p} against Jᵢ).
//! Then `step` returns [`ControlError::Singular`] naming the matrix; it never inverts it.
//!
//! Diagnostics: `conditioning_L{i}` (the ratio of the criterion per level) and `clamped`.

// Comparisons are written so that NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::common::{check_positive, check_scalar, clamp_torque};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, ReferenceSample};
use crate::task::{TaskState, Tasks};
use nalgebra::{DMatrix, DVector};
use std::ops::Range;
use tdectl_model::{crba, nonlinear_effects, Data, Model};

/// Default relative eigenvalue floor of the inverted matrices.
pub const DEFAULT_SINGULAR_TOLERANCE: f64 = 1e-4;

/// OSF parameters.
#[derive(Clone, Debug)]
pub struct OsfConfig {
    /// The task hierarchy with K_P, K_V per task (Table 4.1 / 4.5).
    pub tasks: Tasks,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
    /// Relative eigenvalue floor of the singularity criterion (> 0; default 10⁻⁴).
    pub singular_tolerance: f64,
    /// Joint damping in the remaining null space, 1/s (≥ 0; default 10; unused without spare
    /// joints).
    pub null_damping: f64,
}

impl OsfConfig {
    /// Defaults: tolerance 10⁻⁴, null-space damping 10 1/s.
    pub fn new(tasks: Tasks, torque_limit: Vec<f64>) -> Self {
        Self { tasks, torque_limit, singular_tolerance: DEFAULT_SINGULAR_TOLERANCE, null_damping: 10.0 }
    }
}

/// Subscript digits for matrix names.
pub(crate) fn subscript(i: usize) -> String {
    i.to_string().chars().map(|c| char::from_u32(0x2080 + c.to_digit(10).unwrap_or(0)).unwrap_or(c)).collect()
}

/// Checks shared by the task-space baselines.
pub(crate) fn check_common(
    tasks: &Tasks,
    n: usize,
    torque_limit: &[f64],
    singular_tolerance: f64,
) -> ControlResult<()> {
    if tasks.model().nv() != n {
        return Err(ControlError::Parameter {
            field: "tasks".into(),
            value: format!("{} joints", tasks.model().nv()),
            reason: format!("the tasks' model must have the controller's {n} joints"),
        });
    }
    check_positive("torque_limit", torque_limit, n, false)?;
    check_scalar("singular_tolerance", singular_tolerance)?;
    if singular_tolerance >= 1.0 {
        return Err(ControlError::Parameter {
            field: "singular_tolerance".into(),
            value: format!("{singular_tolerance}"),
            reason: "must be < 1 (a ratio of eigenvalues)".into(),
        });
    }
    Ok(())
}

/// Smallest and largest eigenvalue of the symmetric matrix in `a` (destroyed) by cyclic Jacobi
/// rotations (m ≤ a few; no allocation).
pub(crate) fn sym_eig_extremes(a: &mut DMatrix<f64>) -> (f64, f64) {
    let m = a.nrows();
    for _sweep in 0..50 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..m {
            diag += a[(i, i)] * a[(i, i)];
            for j in i + 1..m {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        if !(off > 1e-30 * diag) {
            break;
        }
        for p in 0..m {
            for q in p + 1..m {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..m {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..m {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..m {
        lo = lo.min(a[(i, i)]);
        hi = hi.max(a[(i, i)]);
    }
    (lo, hi)
}

/// In-place Cholesky A = LLᵀ (lower triangle of `a` becomes L); false if a pivot is not > 0.
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let m = a.nrows();
    for j in 0..m {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..m {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves LLᵀ x = b in place (`l` from [`cholesky_in_place`]).
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let m = l.nrows();
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// W⁻¹ for a symmetric positive definite W (`work` n×n receives its Cholesky factor, `col` n).
/// False if W is not positive definite.
pub(crate) fn spd_inverse(
    w: &DMatrix<f64>,
    work: &mut DMatrix<f64>,
    out: &mut DMatrix<f64>,
    col: &mut [f64],
) -> bool {
    work.copy_from(w);
    if !cholesky_in_place(work) {
        return false;
    }
    let n = w.nrows();
    for j in 0..n {
        col.fill(0.0);
        col[j] = 1.0;
        cholesky_solve(work, col);
        for i in 0..n {
            out[(i, j)] = col[i];
        }
    }
    true
}

/// The successive null-space projections shared by OSF and TDEOSF: from the stacked task state,
/// the task accelerations (4.3) and an inverse inertia W⁻¹, the joint acceleration
/// q̈ = Σ W⁻¹ J_{i|p}ᵀ Fᵢ (+ null-space damping) of the module docs. Preallocated for one
/// hierarchy; [`Prioritized::solve`] allocates nothing.
#[derive(Clone, Debug)]
pub(crate) struct Prioritized {
    n: usize,
    levels: Vec<Range<usize>>,
    tolerance: f64,
    null_damping: f64,
    /// N_{i−1}, then N_r.
    nproj: DMatrix<f64>,
    /// J_{i|p} stacked (rows × n).
    jp: DMatrix<f64>,
    /// W⁻¹ J_{i|p}ᵀ stacked by columns (n × rows).
    wj: DMatrix<f64>,
    /// W⁻¹ Jᵢᵀ of one level (n × rows, columns of the level used).
    wj0: DMatrix<f64>,
    /// Per level, m×m: J_{i|p} W⁻¹ J_{i|p}ᵀ, then its Cholesky factor.
    a: Vec<DMatrix<f64>>,
    /// Per level, m×m scratch for the eigenvalues.
    work: Vec<DMatrix<f64>>,
    /// Λ_{i|p} J_{i|p} of one level (rows × n, rows of the level used).
    lj: DMatrix<f64>,
    /// Right-hand sides / forces (rows).
    force: DVector<f64>,
    col: DVector<f64>,
    /// The joint acceleration q̈.
    pub qdd: DVector<f64>,
    /// λ_min(J_{i|p} W⁻¹ J_{i|p}ᵀ) / λ_max(Jᵢ W⁻¹ Jᵢᵀ) per level (NaN before the first step and
    /// for levels below a singular one).
    pub conditioning: Vec<f64>,
}

impl Prioritized {
    pub(crate) fn new(tasks: &Tasks, tolerance: f64, null_damping: f64) -> Self {
        let n = tasks.model().nv();
        let rows = tasks.rows();
        let levels: Vec<Range<usize>> = (0..tasks.levels()).map(|l| tasks.level_rows(l)).collect();
        let a: Vec<DMatrix<f64>> = levels.iter().map(|r| DMatrix::zeros(r.len(), r.len())).collect();
        Self {
            n,
            tolerance,
            null_damping,
            nproj: DMatrix::identity(n, n),
            jp: DMatrix::zeros(rows, n),
            wj: DMatrix::zeros(n, rows),
            wj0: DMatrix::zeros(n, rows),
            work: a.clone(),
            a,
            lj: DMatrix::zeros(rows, n),
            force: DVector::zeros(rows),
            col: DVector::zeros(rows.max(n)),
            qdd: DVector::zeros(n),
            conditioning: vec![f64::NAN; levels.len()],
            levels,
        }
    }

    /// The joint acceleration for task accelerations `xdd_ref` (rows; ẍ_{i,ref} of (4.3)) at the
    /// state `s` with inverse inertia `winv`, and joint velocity `v`. Err(level, 0-based) when that
    /// level's J_{i|p} W⁻¹ J_{i|p}ᵀ is singular by the criterion.
    pub(crate) fn solve(
        &mut self,
        s: &TaskState,
        xdd_ref: &DVector<f64>,
        winv: &DMatrix<f64>,
        v: &DVector<f64>,
    ) -> Result<(), usize> {
        self.nproj.fill_with_identity();
        self.qdd.fill(0.0);
        self.conditioning.fill(f64::NAN);
        for l in 0..self.levels.len() {
            let r = self.levels[l].clone();
            self.project_jacobian(s, r.clone());
            self.weighted_transposes(s, winv, r.clone());
            let ratio = self.conditioning_ratio(s, l);
            self.conditioning[l] = ratio;
            if !(ratio >= self.tolerance) || !cholesky_in_place(&mut self.a[l]) {
                return Err(l);
            }
            self.task_force(s, xdd_ref, l);
            self.add_task_acceleration(r.clone());
            self.update_null_space(l);
        }
        self.damp_null_space(v);
        Ok(())
    }

    /// J_{i|p} = Jᵢ N_{i−1} for the rows `r` of one level.
    fn project_jacobian(&mut self, s: &TaskState, r: Range<usize>) {
        let n = self.n;
        for i in r {
            for j in 0..n {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += s.jacobian[(i, k)] * self.nproj[(k, j)];
                }
                self.jp[(i, j)] = acc;
            }
        }
    }

    /// W⁻¹ J_{i|p}ᵀ and W⁻¹ Jᵢᵀ for the rows `r` of one level.
    fn weighted_transposes(&mut self, s: &TaskState, winv: &DMatrix<f64>, r: Range<usize>) {
        let n = self.n;
        for c in r {
            for i in 0..n {
                let (mut acc, mut acc0) = (0.0, 0.0);
                for k in 0..n {
                    acc += winv[(i, k)] * self.jp[(c, k)];
                    acc0 += winv[(i, k)] * s.jacobian[(c, k)];
                }
                self.wj[(i, c)] = acc;
                self.wj0[(i, c)] = acc0;
            }
        }
    }

    /// The singularity criterion of level `l`: λ_min(J_{i|p} W⁻¹ J_{i|p}ᵀ) / λ_max(Jᵢ W⁻¹ Jᵢᵀ)
    /// (0 when λ_max ≤ 0); leaves A = J_{i|p} W⁻¹ J_{i|p}ᵀ (symmetrized) in `a[l]`.
    fn conditioning_ratio(&mut self, s: &TaskState, l: usize) -> f64 {
        let n = self.n;
        let r = self.levels[l].clone();
        // λ_max(Jᵢ W⁻¹ Jᵢᵀ).
        let work = &mut self.work[l];
        for (a, i) in r.clone().enumerate() {
            for (b, c) in r.clone().enumerate() {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += s.jacobian[(i, k)] * self.wj0[(k, c)];
                }
                work[(a, b)] = acc;
            }
        }
        symmetrize(work);
        let (_, ref_max) = sym_eig_extremes(work);
        // A = J_{i|p} W⁻¹ J_{i|p}ᵀ and its smallest eigenvalue.
        let a = &mut self.a[l];
        for (ai, i) in r.clone().enumerate() {
            for (bi, c) in r.clone().enumerate() {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += self.jp[(i, k)] * self.wj[(k, c)];
                }
                a[(ai, bi)] = acc;
            }
        }
        symmetrize(a);
        work.copy_from(a);
        let (lo, _) = sym_eig_extremes(work);
        if ref_max > 0.0 {
            lo / ref_max
        } else {
            0.0
        }
    }

    /// Fᵢ = Λ_{i|p} (ẍ_ref − J̇q̇ − Jᵢ q̈_{i−1}) of level `l`, through the Cholesky factor in `a[l]`.
    fn task_force(&mut self, s: &TaskState, xdd_ref: &DVector<f64>, l: usize) {
        let n = self.n;
        let r = self.levels[l].clone();
        for i in r.clone() {
            let mut jq = 0.0;
            for k in 0..n {
                jq += s.jacobian[(i, k)] * self.qdd[k];
            }
            self.force[i] = xdd_ref[i] - s.jdot_qdot[i] - jq;
        }
        cholesky_solve(&self.a[l], &mut self.force.as_mut_slice()[r]);
    }

    /// q̈ += W⁻¹ J_{i|p}ᵀ Fᵢ for the rows `r` of one level.
    fn add_task_acceleration(&mut self, r: Range<usize>) {
        for i in 0..self.n {
            let mut acc = 0.0;
            for c in r.clone() {
                acc += self.wj[(i, c)] * self.force[c];
            }
            self.qdd[i] += acc;
        }
    }

    /// Nᵢ = N_{i−1} − W⁻¹ J_{i|p}ᵀ Λ_{i|p} J_{i|p} of level `l`.
    fn update_null_space(&mut self, l: usize) {
        let n = self.n;
        let r = self.levels[l].clone();
        let m = r.len();
        for j in 0..n {
            let col = &mut self.col.as_mut_slice()[..m];
            for (a, i) in r.clone().enumerate() {
                col[a] = self.jp[(i, j)];
            }
            cholesky_solve(&self.a[l], col);
            for (a, i) in r.clone().enumerate() {
                self.lj[(i, j)] = col[a];
            }
        }
        for i in 0..n {
            for j in 0..n {
                let mut acc = 0.0;
                for c in r.clone() {
                    acc += self.wj[(i, c)] * self.lj[(c, j)];
                }
                self.nproj[(i, j)] -= acc;
            }
        }
    }

    /// q̈ −= k_N N_r q̇ when rows are left after the last level and the damping is on.
    fn damp_null_space(&mut self, v: &DVector<f64>) {
        let n = self.n;
        let rows = self.levels.last().map_or(0, |r| r.end);
        if rows < n && self.null_damping > 0.0 {
            for i in 0..n {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += self.nproj[(i, k)] * v[k];
                }
                self.qdd[i] -= self.null_damping * acc;
            }
        }
    }
}

fn symmetrize(a: &mut DMatrix<f64>) {
    let m = a.nrows();
    for i in 0..m {
        for j in i + 1..m {
            let x = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = x;
            a[(j, i)] = x;
        }
    }
}

/// ẍ_ref = ẍ_d − K_V ẋ̃ − K_P x̃ (4.3) per row into `out`.
pub(crate) fn task_accelerations(tasks: &Tasks, s: &TaskState, out: &mut DVector<f64>) {
    let (kp, kv) = (tasks.stiffness(), tasks.damping());
    for r in 0..tasks.rows() {
        out[r] = s.target_acceleration[r] - kv[r] * s.error_rate(r) - kp[r] * s.error[r];
    }
}

/// The OSF controller (owns its nominal model and workspaces).
#[derive(Clone, Debug)]
pub struct Osf {
    model: Model,
    data: Data,
    tasks: Tasks,
    state: TaskState,
    prio: Prioritized,
    limit: Vec<f64>,
    viscous: Vec<f64>,
    xdd_ref: DVector<f64>,
    m_hat: DMatrix<f64>,
    m_inv: DMatrix<f64>,
    chol: DMatrix<f64>,
    h_hat: DVector<f64>,
    col: Vec<f64>,
    tau: DVector<f64>,
    singular_names: Vec<String>,
    clamped: bool,
}

impl Osf {
    /// OSF on the nominal `model` (e.g. [`crate::abs::nominal_model`]); checks every parameter.
    pub fn new(model: Model, c: OsfConfig) -> ControlResult<Self> {
        let n = model.nv();
        check_common(&c.tasks, n, &c.torque_limit, c.singular_tolerance)?;
        check_positive("null_damping", &[c.null_damping], 1, true)?;
        let viscous = model.joints().iter().map(|j| j.damping).collect();
        let singular_names = (1..=c.tasks.levels())
            .map(|i| {
                let s = subscript(i);
                format!("Λ{s}|p = (J{s}|p M̂⁻¹ J{s}|pᵀ)⁻¹")
            })
            .collect();
        Ok(Self {
            data: Data::new(&model),
            model,
            state: c.tasks.state(),
            prio: Prioritized::new(&c.tasks, c.singular_tolerance, c.null_damping),
            xdd_ref: DVector::zeros(c.tasks.rows()),
            tasks: c.tasks,
            limit: c.torque_limit,
            viscous,
            m_hat: DMatrix::zeros(n, n),
            m_inv: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            h_hat: DVector::zeros(n),
            col: vec![0.0; n],
            tau: DVector::zeros(n),
            singular_names,
            clamped: false,
        })
    }

    /// The nominal model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

impl Controller for Osf {
    fn name(&self) -> &str {
        "osf"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tau.fill(0.0);
        self.clamped = false;
        self.prio.conditioning.fill(f64::NAN);
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let (q, v) = (meas.q.as_slice(), meas.v.as_slice());
        self.tasks.evaluate(q, v, reference, &mut self.state)?;
        task_accelerations(&self.tasks, &self.state, &mut self.xdd_ref);
        self.m_hat.copy_from(crba(&self.model, &mut self.data, q)?);
        self.h_hat.copy_from(nonlinear_effects(&self.model, &mut self.data, q, v)?);
        if !spd_inverse(&self.m_hat, &mut self.chol, &mut self.m_inv, &mut self.col) {
            return Err(ControlError::Singular { matrix: "M̂".into(), time: meas.time });
        }
        if let Err(l) = self.prio.solve(&self.state, &self.xdd_ref, &self.m_inv, &meas.v) {
            return Err(ControlError::Singular { matrix: self.singular_names[l].clone(), time: meas.time });
        }
        // τ = M̂ q̈ + ĥ + D̂ q̇.
        for i in 0..n {
            let mut acc = self.h_hat[i] + self.viscous[i] * meas.v[i];
            for k in 0..n {
                acc += self.m_hat[(i, k)] * self.prio.qdd[k];
            }
            self.tau[i] = acc;
        }
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut names: Vec<String> =
            (1..=self.tasks.levels()).map(|i| format!("conditioning_L{i}")).collect();
        names.push("clamped".into());
        names
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let r = self.prio.conditioning.len();
        out[..r].copy_from_slice(&self.prio.conditioning);
        out[r] = f64::from(u8::from(self.clamped));
    }
}
