//! HIMPC: hierarchical incremental MPC (Sec. 4.4, (4.28)–(4.34), App. B); HIQP is HIMPC with
//! N = 1 (Sec. 4.5.2), a configuration of this controller.
//!
//! TDE gives the incremental task model (4.12) ẍᵢ = ẍᵢ,₀ + Jᵢ M̄⁻¹ Δτ and the joint model (4.16)
//! q̈ = q̈₀ + M̄⁻¹ Δτ, discretized as (4.13)–(4.18) with Jᵢ held at its value at time k over the
//! horizon (Remark 22). Level i solves Problem i (4.31)/(4.33): the stage cost (4.30)
//! ‖e(xᵢ,k+j+1)‖²_Qᵢ + ‖Δτ_k+j‖²_Rᵢ with the target-dynamics error (4.28)
//! e = ẍ̃ + K_V ẋ̃ + K_P x̃, joint position and velocity limits on the predicted joint states
//! (4.31d–e), torque limits on τ₀ + ΣΔτ (4.31f), and for i ≥ 2 the priority equalities (4.33g)
//! J_p M̄⁻¹ Δτ*_p = J_p M̄⁻¹ Δτ_i for every higher level p and every step of the horizon. The
//! levels are solved in order and the last level's first input is applied, τ = τ₀ + Δτ*_r,k|k.
//! No Jacobian is inverted, and every Hessian is positive definite (Lemma 10): R ≻ 0 on the
//! torque increments.
//!
//! # The QPs actually solved
//!
//! As in [`crate::impc`], the variables are the absolute torques U_j = τ₀ + Σ_{s≤j}Δτ_s, time-major
//! (`x[j·n + a]` is joint a at step j), so (4.31f) are simple bounds. In these variables (4.33g)
//! reads J_p M̄⁻¹ U_j = J_p M̄⁻¹ U*_j (the sums telescope). Its right-hand side is taken from the
//! solution of level i−1, which satisfies every higher level's equalities itself: the same
//! constraint set, but exactly consistent when, at a singular configuration, the rows of different
//! levels become linearly dependent (the QP solver then keeps only independent rows, with no
//! special case here).
//!
//! Predictions (with ẍ(k) = (ẋ(k) − ẋ(k−1))/T_s, which makes the x and ẋ rows of (4.13)
//! agree): ẍ_{j+1} = ẍ₀ + G(U_j − τ₀), ẋ_{j+1} = ẋ_j + T_s ẍ_{j+1}, x_{j+1} = x_j + T_s ẋ_j with
//! G = J M̄⁻¹, so that e_{j+1} = c_j + Σ_{s≤j} w(j, s) G U_s with scalar weights
//! w(j, j) = 1 + K_V T_s and w(j, s) = K_V T_s + K_P T_s²(j − s) per task row. H, f and the
//! priority rows change with q every step (the solver refactors in place); the joint-limit rows
//! are constant. Task coordinates are errors in the chart of [`crate::task`] (x̃ = 0 at the target
//! of time k, the targets of later steps displaced from it), so orientation tasks need no global
//! coordinates.
//!
//! If Problem i is infeasible (the measured state already beyond a state limit), it is solved
//! with the state limits softened exactly as in IMPC ([`crate::impc::SoftConstraints`]); torque
//! limits are never softened.
//!
//! # When a level does not finish
//!
//! If the QP of level i fails otherwise (its iteration cap, a rejected input, a softened QP that
//! fails too), the hierarchy ends there for this step (the levels below are dropped) and the last
//! plan is shifted by one step: its next input, τ = U*_{1|k−1} (further along after a run of such
//! steps, its last entry when used up). When the budget below stops level i ≥ 2, the solution
//! of the last level that finished, U*_{i−1} (Problem i−1, (4.31)/(4.33)), gives the command
//! instead — it satisfies the torque and state limits of this step and every equality (4.33g)
//! above it, and only the lower-priority tasks go unserved for one step. (The same would serve
//! the other failures better than a plan one step old; they keep the shifted plan so that runs
//! without a budget stay as they were — on RT4 the two differ from 9.658 s on, where the run has
//! already left its velocity limits.)
//!
//! # Joint damping in every level (not in the dissertation; ours, docs/beyond.md)
//!
//! The cost (4.30) prices task errors and torque increments only. A direction of Δτ that moves
//! no task of the levels above and little of the level's own (near a singularity: iiwa14's
//! start, where A5 ∥ A7) is priced by R alone, and TDE error along it is positive feedback
//! (docs/results-ch4.md). With [`HimpcConfig::joint_damping`] every level's cost gains
//! ρ Σ_j ‖e_q,j+1‖², e_q = q̈ + K_V q̇ on every joint, predicted as the task rows are (J = I):
//! the rows are appended after the tasks' and enter every level's H and f, never the priority
//! equalities (4.33g), which stay those of the task rows. What it changes in the seed's
//! guarantees: each H stays positive definite (Lemma 10 holds: a positive semidefinite term is
//! added); the priority equalities are unchanged, so every level's solution still satisfies
//! those of the levels above and hierarchical feasibility is kept; but a level's optimum is no
//! longer that of its task alone: it trades ρ‖e_q‖² against Qᵢ‖eᵢ‖², so a task is tracked less
//! exactly where that needs fast joint motion, by a margin ρ/Qᵢ sets. With
//! [`JointDamping::first_level`] l > 1 the levels above l keep the dissertation's cost, and since
//! level l's equalities fix every task row above it, the term there moves only what those levels
//! leave free: their priority is strict again, and ρ can be large (a damped least-squares
//! regularisation of the nearly free direction, λ² = ρ/Qᵢ) without costing them anything.
//!
//! # Torque-rate limits (not in the dissertation)
//!
//! With [`HimpcConfig::torque_rate`] τ̇_max (N·m/s per joint) every level's plan obeys
//! |Δτ_{k+j}| ≤ τ̇_max·T_s, j = 0 … N−1: the first move as a simple bound on U_0 (the torque
//! limits (4.31f) ∩ the last command ± τ̇_max·T_s, as in [`crate::impc`]), the later ones as rows
//! U_j − U_{j−1} after the joint-limit rows, shared by every level and never softened. A level's
//! solution satisfies them, so the equalities (4.33g) leave each lower level a feasible point
//! (the level above's own solution) and the hierarchy never becomes infeasible through them. The
//! applied torque is clamped into the window again (`rate_clamped` when that moves it by more
//! than 1e-9 N·m: never for a solved plan).
//!
//! # Inequality tasks (not in the dissertation)
//!
//! Bounds on task coordinates ([`crate::task::TaskBound`]: a position along axes, a pointing
//! direction's components, joints) are constraints of their level and every level below it, on
//! the predicted coordinates: rows of C after the joint-limit and torque-rate rows, with the task
//! rows' prediction (above) of the look-ahead y_t = x_b,t + τ_b ẋ_b,t, t = 1 … N, inside
//! [lower, upper]. The look-ahead is a velocity damper: a 5 ms horizon cannot brake an arm that
//! reaches a bound at speed, while y ≤ upper limits the approach speed to (upper − x)/τ_b, so the
//! coordinate slows with time constant τ_b and stops at the bound. Their rows change with J every
//! step; a level whose QP is infeasible through them is softened like the joint limits (one slack
//! per bounded coordinate).
//!
//! # The null-space form (same solutions, less work)
//!
//! The equalities (4.33g) of level i ≥ 2 are I_N ⊗ G_above (G_above = the rows of every higher
//! level) and U*_{i−1} satisfies them, so with Z_p an orthonormal basis of null(G_above)
//! (n × (n − m_above), a one-sided Jacobi SVD of G_above each step) U = U*_{i−1} + (I_N ⊗ Z_p)V
//! removes them: (n − m_above)·N variables instead of n·N and no equalities; H_r = Zᵀ H Z and
//! f_r = Zᵀ(H U* + f) are formed directly by the Kronecker products below, C's rows become C Z with
//! their bounds shifted by C U*, and the torque bounds (4.31f) become rows on V. H is positive
//! definite on the null space (Lemma 10), so the minimiser is the full problem's. Where G_above
//! loses rank (σ_min/σ_max < 1e-7, a singular configuration) or n − m_above ≤ 0, the level is
//! solved in the full form for that step (diagnostic `qp_full_levels`,
//! [`Himpc::full_form_levels`]); a level whose null-space QP is infeasible is softened in the full
//! form exactly as before. [`HimpcConfig::null_space`] = false solves every level in the full form,
//! and so does HIQP (N = 1), whose QPs of n variables are cheaper than the basis's SVD.
//! Both forms price the task rows as (Σ_j w w) ⊗ Gᵀ diag(q) G per group of rows with equal gains
//! (Remark 22: J, hence w, is held over the horizon). Snapshots ([`Controller::visit_qps`]) show
//! every level in the full form, with the null-space solution as its x.
//!
//! # Budget per step (not in the dissertation)
//!
//! [`HimpcConfig::budget`] bounds the QP iterations of a step over all levels (deterministic) and,
//! opt-in, its wall time ([`crate::impc::Budget`]). The levels are solved in priority order, each
//! given what is left; a level the budget stops, or that has nothing left to start with, does not
//! finish: the levels below are dropped and the last finished level's solution is applied, or the
//! last plan shifted by one step when level 1 did not finish. `budget_fallback` and `budget_level` (the
//! level that was stopped, 1-based) report it, [`Himpc::budget_fallback_steps`] counts it. The
//! command is always finite, within the torque limits (4.31f) and the rate limit; the joint limits
//! (4.31d–e) hold for the prediction of the plan it comes from (this step's for a level's
//! solution, softened when the measured state is already beyond them; the step that made it for a
//! shifted plan).

use crate::common::{check_positive, check_scalar, TorqueRate};
use crate::error::{ControlError, ControlResult};
use crate::impc::{
    check_state_limits, parameter, soft_matrices, Budget, QpMode, SoftConstraints, StepBudget,
};
use crate::interface::{Controller, Measurement, QpSnapshot, ReferenceSample};
use crate::predictive::margin::{TdeMargin, TdeMarginConfig};
use crate::task::{BoundState, TaskState, Tasks};
use nalgebra::{DMatrix, DVector};
use std::cell::{Cell, RefCell};
use std::ops::Range;
use tdectl_qp::{Settings as QpSettings, Solver, Status};

mod basis;
mod cost;
mod reduced;

use cost::{add_input_gradient, add_input_weight_reversed, RowCost};
use reduced::Reduced;

/// The joint damping term of every level's cost (ours): ρ Σ_j ‖q̈_{j+1} + K_V q̇_{j+1}‖² over the
/// horizon, on the predicted joint motion (4.16)–(4.18).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDamping {
    /// K_V, 1/s (≥ 0; 0 prices the predicted joint acceleration alone).
    pub kv: f64,
    /// ρ, the weight beside each level's Qᵢ (> 0).
    pub weight: f64,
    /// The first level (0-based) whose cost carries the term; the levels above it keep the
    /// dissertation's cost. From level 2 on, the term can move only what the priority
    /// equalities (4.33g) leave free, so level 1 is tracked as without it.
    pub first_level: usize,
}

/// HIMPC parameters (Secs. 4.5.1, 4.6.1).
#[derive(Clone, Debug)]
pub struct HimpcConfig {
    /// The task hierarchy (tasks, levels, K_P, K_V of (4.3)).
    pub tasks: Tasks,
    /// M̄ diagonal, one per joint (4.5).
    pub m_bar: Vec<f64>,
    /// T_s, s.
    pub sample_time: f64,
    /// Prediction horizon N (5; 1 = HIQP).
    pub horizon: usize,
    /// Qᵢ = `task_weight[i]`·I per level (200).
    pub task_weight: Vec<f64>,
    /// Rᵢ = `input_weight[i]`·I per level (10).
    pub input_weight: Vec<f64>,
    /// |τ| ≤ torque_limit (4.31f).
    pub torque_limit: Vec<f64>,
    /// (lower, upper) joint position limits (4.31d); ±∞ for none.
    pub position_limit: Vec<(f64, f64)>,
    /// |q̇| ≤ velocity_limit (4.31e); +∞ for none.
    pub velocity_limit: Vec<f64>,
    /// Softening used when a level's QP is infeasible.
    pub soft: SoftConstraints,
    /// QP settings (iteration cap 500 per level by default).
    pub qp: QpSettings,
    /// Name in logs: `himpc`, or `hiqp` for N = 1.
    pub name: String,
    /// Not in the dissertation: K_V of an extra lowest-priority level e = q̈ + K_V q̇ on every joint
    /// (None = off, the dissertation's HIMPC). The cost (4.30) acts only on task accelerations and
    /// torque increments, so a motion in the null space of all task Jacobians keeps whatever
    /// acceleration TDE last saw; at a singular configuration (iiwa14's start, where A5 ∥ A7)
    /// that motion exists and drifts. This level damps it without touching any task (it is below
    /// all of them).
    pub null_damping: Option<f64>,
    /// Not in the dissertation (ours, docs/beyond.md): a joint damping term in the cost of every
    /// level (module docs, "Joint damping in every level"); `None` (the default) for none. Not
    /// with `null_damping`.
    pub joint_damping: Option<JointDamping>,
    /// Not in the dissertation: |Δτ| ≤ τ̇_max·T_s per joint and step of the horizon, τ̇_max in
    /// N·m/s (module docs, "Torque-rate limits"); `None` (the default) for none.
    pub torque_rate: Option<Vec<f64>>,
    /// Not in the dissertation: the QP work one step may spend over all levels, and the fallback
    /// when it would spend more (module docs, "Budget per step"); off by default.
    pub budget: Budget,
    /// Not in the dissertation (ours, docs/beyond.md): the joint-limit bounds tightened by the
    /// measured TDE error ([`crate::predictive::margin`]); `None` (the default) for none.
    pub tde_margin: Option<TdeMarginConfig>,
    /// Levels below the first solved in the null-space form of their priority equalities
    /// (module docs, "The null-space form"; the same solutions as the full form); `true` by
    /// default (N ≥ 2 only), `false` solves every level with (4.33g) as equality rows.
    pub null_space: bool,
}

impl HimpcConfig {
    /// Secs. 4.5.1 / 4.6.1: N = 5, Qᵢ = 200 I, Rᵢ = 10 I on every level.
    pub fn dissertation(
        tasks: Tasks,
        m_bar: Vec<f64>,
        sample_time: f64,
        torque_limit: Vec<f64>,
        position_limit: Vec<(f64, f64)>,
        velocity_limit: Vec<f64>,
    ) -> Self {
        let r = tasks.levels();
        Self {
            tasks,
            m_bar,
            sample_time,
            horizon: 5,
            task_weight: vec![200.0; r],
            input_weight: vec![10.0; r],
            torque_limit,
            position_limit,
            velocity_limit,
            soft: SoftConstraints::default(),
            qp: QpSettings { max_iterations: 500, ..QpSettings::default() },
            name: "himpc".into(),
            null_damping: None,
            joint_damping: None,
            torque_rate: None,
            budget: Budget::default(),
            tde_margin: None,
            null_space: true,
        }
    }

    /// HIQP: the same with N = 1 (Sec. 4.5.2).
    pub fn hiqp(mut self) -> Self {
        self.horizon = 1;
        self.name = "hiqp".into();
        self
    }
}

/// One level: its QP (hard and softened) and buffers.
#[derive(Clone, Debug)]
struct Level {
    rows: Range<usize>,
    q_w: f64,
    r_w: f64,
    name: String,
    soft_name: String,
    /// w(j, s) per task row: [(j·N + s)·m + r].
    w: Vec<f64>,
    /// Σ_j w(j, s) w(j, s') per row: [(s·N + s')·m + r].
    ww: Vec<f64>,
    /// The full form (H, f, A_eq, b_eq): formed each step for a level solved in it, and only on
    /// demand (the softened QP, a snapshot) for one solved in the null-space form.
    full: RefCell<FullForm>,
    full_formed: Cell<bool>,
    solver: Solver,
    status: Status,
    h_soft: DMatrix<f64>,
    f_soft: DVector<f64>,
    a_eq_soft: DMatrix<f64>,
    c_soft: DMatrix<f64>,
    /// The general rows' bounds for this level (the inequality tasks it sees active).
    l: DVector<f64>,
    u: DVector<f64>,
    l_soft: DVector<f64>,
    u_soft: DVector<f64>,
    lb_soft: DVector<f64>,
    ub_soft: DVector<f64>,
    soft_solver: Solver,
    soft_status: Option<Status>,
    /// c_j per row, [j·m + r].
    c: Vec<f64>,
    /// The rows' groups of equal K_P, K_V.
    groups: Vec<Range<usize>>,
    /// The joint damping rows priced in this level (ours).
    damping: Option<RowsCost>,
    /// The null-space form (levels below the first with fewer rows above than joints).
    reduced: Option<Reduced>,
    /// This step's QP is the null-space one.
    reduced_step: bool,
    solution: DVector<f64>,
    mode: QpMode,
    iterations: usize,
    /// A QP of this level was started in the last step.
    attempted: bool,
    /// The step's budget, not the problem or the per-QP cap, stopped this level.
    budget_stop: bool,
}

/// Rows priced in a level's cost beside its own: their range, prediction weights w and Σww, the
/// weight, and c_j.
#[derive(Clone, Debug)]
struct RowsCost {
    rows: Range<usize>,
    w: Vec<f64>,
    ww: Vec<f64>,
    q_w: f64,
    c: Vec<f64>,
    groups: Vec<Range<usize>>,
}

/// A level's QP in the full form, with its scratch.
#[derive(Clone, Debug)]
struct FullForm {
    h: DMatrix<f64>,
    f: DVector<f64>,
    a_eq: DMatrix<f64>,
    b_eq: DVector<f64>,
    /// G of the level's rows (m × n) and of its joint damping rows (n × n); n × n scratch; the
    /// input-weight gradient (N·n).
    gz: DMatrix<f64>,
    gz_damping: DMatrix<f64>,
    scratch: DMatrix<f64>,
    grad: Vec<f64>,
}

/// The HIMPC (or HIQP) controller.
#[derive(Clone, Debug)]
pub struct Himpc {
    name: String,
    n: usize,
    horizon: usize,
    dt: f64,
    g_bar: Vec<f64>,
    limit: Vec<f64>,
    pos: Vec<(f64, f64)>,
    vel: Vec<f64>,
    soft_penalty: f64,
    tasks: Tasks,
    state: TaskState,
    levels: Vec<Level>,
    /// K_P, K_V per row (the tasks', then the null-damping rows).
    kp: Vec<f64>,
    kv: Vec<f64>,
    /// Each row's task weight within its level's Qᵢ (1 for the null-damping rows).
    weight: Vec<f64>,
    task_rows: usize,
    /// Inequality tasks (module docs, "Inequality tasks"): their coordinates, G_b = J_b M̄⁻¹,
    /// ẋ_b of the last step, the first of their rows in C, and their bounds this step.
    bounds: BoundState,
    gb: DMatrix<f64>,
    xb_prev: DVector<f64>,
    bound_start: usize,
    bl: DVector<f64>,
    bu: DVector<f64>,
    /// Joint-limit rows (constant): q̇ at steps 1 … N, then q at steps 2 … N.
    c: DMatrix<f64>,
    l: DVector<f64>,
    u: DVector<f64>,
    lb: DVector<f64>,
    ub: DVector<f64>,
    /// G = J M̄⁻¹ (rows × n).
    g: DMatrix<f64>,
    /// Per task row: x̃, ẋ and ẍ at k; ẋ(k−1).
    x0: DVector<f64>,
    xd0: DVector<f64>,
    xdd0: DVector<f64>,
    xd_prev: DVector<f64>,
    /// Targets over the horizon, [j·rows + r] for steps k+1 … k+N: displacement, ẋ_d, ẍ_d.
    ref_x: Vec<f64>,
    ref_v: Vec<f64>,
    ref_a: Vec<f64>,
    /// Joint q̇(k−1).
    v_prev: Vec<f64>,
    have_prev: bool,
    plan: DVector<f64>,
    plan_age: usize,
    have_plan: bool,
    tau: DVector<f64>,
    preview_missing: usize,
    softened_steps: usize,
    fallback_steps: usize,
    /// The torque-rate limit (off without `torque_rate`) and the command it is relative to.
    rate: TorqueRate,
    /// The last step's final clamp moved the command off the plan by more than rounding.
    rate_clamped: bool,
    budget: Budget,
    /// Per-QP iteration cap.
    per_qp: usize,
    /// Steps since reset in which the budget stopped a level.
    budget_fallback_steps: usize,
    /// The level (1-based) the budget stopped in the last step, 0 if none.
    budget_level: usize,
    /// The TDE-error margin of the joint limits (ours), and q̈₀ of the step.
    margin: Option<TdeMargin>,
    qdd0: Vec<f64>,
    /// Levels of the last step solved in the full form because the rows above them lost rank,
    /// and their sum since reset.
    full_form_step: usize,
    full_form_levels: usize,
    /// τ₀ of the last step (the full forms formed on demand need it).
    tau0: DVector<f64>,
}

fn qp_error(e: tdectl_qp::InputError) -> ControlError {
    parameter("himpc.qp", format!("{e:?}"), "the QP solver rejected the problem")
}

/// Every parameter of `cfg` for `n` joints and `r` levels.
fn check_config(cfg: &HimpcConfig, n: usize, r: usize) -> ControlResult<()> {
    if let Some(d) = cfg.null_damping {
        check_scalar("null_damping", d)?;
    }
    if let Some(d) = cfg.joint_damping {
        if !(d.kv.is_finite() && d.kv >= 0.0) {
            return Err(parameter("joint_damping.kv", format!("{}", d.kv), "must be finite and ≥ 0"));
        }
        if !(d.weight.is_finite() && d.weight > 0.0) {
            return Err(parameter(
                "joint_damping.weight",
                format!("{}", d.weight),
                "must be positive and finite",
            ));
        }
        if d.first_level >= r {
            return Err(parameter(
                "joint_damping.first_level",
                format!("{}", d.first_level + 1),
                &format!("must be a level of the hierarchy, 1 … {r}"),
            ));
        }
        if cfg.null_damping.is_some() {
            return Err(parameter(
                "joint_damping",
                format!("{d:?}"),
                "not with null_damping (both act on the joint rows)",
            ));
        }
    }
    check_positive("m_bar", &cfg.m_bar, n, false)?;
    check_scalar("sample_time", cfg.sample_time)?;
    if cfg.horizon == 0 || cfg.horizon > 50 {
        return Err(parameter("horizon", cfg.horizon.to_string(), "must be in 1 … 50 (1 = HIQP)"));
    }
    check_positive("task_weight", &cfg.task_weight, r, false)?;
    check_positive("input_weight", &cfg.input_weight, r, false)?;
    check_positive("torque_limit", &cfg.torque_limit, n, false)?;
    check_state_limits(&cfg.position_limit, &cfg.velocity_limit, &cfg.soft, n)?;
    cfg.budget.check()
}

/// The constant joint-limit rows C of (4.31d–e) over the horizon `nh` in the absolute torques:
/// q̇_t = … + T_s ḡ Σ_{s<t} U_s for t = 1 … N, then q_t = … + T_s² ḡ Σ_{s≤t−2} (t−1−s) U_s for
/// t = 2 … N.
fn joint_limit_rows(g_bar: &[f64], nh: usize, dt: f64) -> DMatrix<f64> {
    let n = g_bar.len();
    let nx = n * nh;
    let n_vel = n * nh;
    let n_rows = n_vel + n * (nh - 1);
    let mut c = DMatrix::zeros(n_rows, nx);
    for t in 1..=nh {
        for a in 0..n {
            for s in 0..t {
                c[((t - 1) * n + a, s * n + a)] = dt * g_bar[a];
                if t >= 2 && s + 2 <= t {
                    c[(n_vel + (t - 2) * n + a, s * n + a)] = dt * dt * g_bar[a] * (t - 1 - s) as f64;
                }
            }
        }
    }
    c
}

/// With a torque-rate limit, the rows U_t − U_{t−1}, t = 1 … N−1, appended to the joint-limit
/// rows `c` (bounds ±τ̇_max·T_s, set by the caller); the first move's is a bound on U_0.
fn with_rate_rows(c: DMatrix<f64>, n: usize, nh: usize) -> DMatrix<f64> {
    let (rows, nx) = c.shape();
    let extra = n * (nh - 1);
    let mut out = c.insert_rows(rows, extra, 0.0);
    for t in 1..nh {
        for a in 0..n {
            let row = rows + (t - 1) * n + a;
            out[(row, t * n + a)] = 1.0;
            out[(row, (t - 1) * n + a)] = -1.0;
        }
    }
    debug_assert_eq!(out.ncols(), nx);
    out
}

/// The torque limits (4.31f) as simple bounds on U_j, every step of the horizon `nh`.
fn torque_bounds(torque_limit: &[f64], nh: usize) -> (DVector<f64>, DVector<f64>) {
    let n = torque_limit.len();
    let (mut lb, mut ub) = (DVector::zeros(n * nh), DVector::zeros(n * nh));
    for j in 0..nh {
        for a in 0..n {
            lb[j * n + a] = -torque_limit[a];
            ub[j * n + a] = torque_limit[a];
        }
    }
    (lb, ub)
}

/// The rows of the levels: the tasks', then (null damping) one per joint, with their gains and
/// each level's weights.
struct LevelRows {
    /// K_P, K_V per row.
    kp: Vec<f64>,
    kv: Vec<f64>,
    /// The task's weight within its level's Qᵢ, per row.
    weight: Vec<f64>,
    /// Rows of each level.
    ranges: Vec<Range<usize>>,
    /// Qᵢ and Rᵢ weights per level.
    q_weights: Vec<f64>,
    r_weights: Vec<f64>,
    /// The joint damping rows (ours), their weight ρ and the first level that prices them.
    damping: Option<(Range<usize>, f64, usize)>,
}

impl LevelRows {
    fn new(cfg: &HimpcConfig, n: usize, r: usize) -> Self {
        let task_rows = cfg.tasks.rows();
        let mut kp: Vec<f64> = cfg.tasks.stiffness().iter().copied().collect();
        let mut kv: Vec<f64> = cfg.tasks.damping().iter().copied().collect();
        let mut weight: Vec<f64> = cfg.tasks.weight().iter().copied().collect();
        let mut ranges: Vec<Range<usize>> = (0..r).map(|l| cfg.tasks.level_rows(l)).collect();
        let (mut q_weights, mut r_weights) = (cfg.task_weight.clone(), cfg.input_weight.clone());
        if let Some(d) = cfg.null_damping {
            kp.extend(std::iter::repeat(0.0).take(n));
            kv.extend(std::iter::repeat(d).take(n));
            weight.extend(std::iter::repeat(1.0).take(n));
            ranges.push(task_rows..task_rows + n);
            q_weights.push(cfg.task_weight[r - 1]);
            r_weights.push(cfg.input_weight[r - 1]);
        }
        let mut damping = None;
        if let Some(d) = cfg.joint_damping {
            kp.extend(std::iter::repeat(0.0).take(n));
            kv.extend(std::iter::repeat(d.kv).take(n));
            weight.extend(std::iter::repeat(1.0).take(n));
            damping = Some((task_rows..task_rows + n, d.weight, d.first_level));
        }
        Self { kp, kv, weight, ranges, q_weights, r_weights, damping }
    }
}

/// w(j, s) = 1 + K_V T_s (s = j) and K_V T_s + K_P T_s²(j − s) (s < j) per row of `rows`
/// (module docs), as [(j·N + s)·m + r].
fn prediction_weights(rows: Range<usize>, kp: &[f64], kv: &[f64], nh: usize, dt: f64) -> Vec<f64> {
    let m = rows.len();
    let mut w = vec![0.0; nh * nh * m];
    for j in 0..nh {
        for s in 0..=j {
            for (k, row) in rows.clone().enumerate() {
                let base = kv[row] * dt + kp[row] * dt * dt * (j - s) as f64;
                w[(j * nh + s) * m + k] = if s == j { 1.0 + base } else { base };
            }
        }
    }
    w
}

/// Σ_j w(j, s) w(j, s') per row (`m` rows), as [(s·N + s')·m + r].
fn weight_products(w: &[f64], m: usize, nh: usize) -> Vec<f64> {
    let mut ww = vec![0.0; nh * nh * m];
    for s in 0..nh {
        for s2 in 0..nh {
            for k in 0..m {
                ww[(s * nh + s2) * m + k] =
                    (s.max(s2)..nh).map(|j| w[(j * nh + s) * m + k] * w[(j * nh + s2) * m + k]).sum();
            }
        }
    }
    ww
}

impl Level {
    /// Level `l` (0-based) on `range` of `rows`, below `above` rows of higher levels: its
    /// weights, and its hard and softened QPs sized with the joint-limit rows `c` and the torque
    /// bounds `lb`, `ub`.
    #[allow(clippy::too_many_arguments)]
    fn new(
        cfg: &HimpcConfig,
        l: usize,
        range: Range<usize>,
        rows: &LevelRows,
        above: usize,
        c: &DMatrix<f64>,
        lb: &DVector<f64>,
        ub: &DVector<f64>,
    ) -> ControlResult<Self> {
        let n = cfg.tasks.model().nv();
        let r = cfg.tasks.levels();
        let (nh, dt) = (cfg.horizon, cfg.sample_time);
        let nx = n * nh;
        let n_vel = n * nh;
        let n_rows = c.nrows();
        let m = range.len();
        let w = prediction_weights(range.clone(), &rows.kp, &rows.kv, nh, dt);
        let ww = weight_products(&w, m, nh);
        // A placeholder H (R part only, positive definite) sizes the solver; the true H comes
        // with the first step.
        let mut h = DMatrix::zeros(nx, nx);
        add_input_weight(&mut h, rows.r_weights[l], n, nh);
        let me = above * nh;
        let a_eq = DMatrix::zeros(me, nx);
        let mut solver = Solver::new(&h, &a_eq, c, cfg.qp).map_err(qp_error)?;
        // H moves every step: the rows of M are formed only for the constraints that enter.
        solver.use_row_spans();
        let mb = cfg.tasks.bound_rows();
        let ns = 2 * n + mb;
        // The joint-limit rows are softened, the torque-rate rows after them never, the
        // inequality tasks' rows (last) with a slack per bounded coordinate.
        let n_state = n_vel + n * (nh - 1);
        let (h_soft, c_soft) =
            soft_with_bounds(&h, c, n_vel, n_state, n, cfg.soft.weight, n_rows - mb * nh, mb);
        let a_eq_soft = DMatrix::zeros(me, nx + ns);
        let mut soft_solver = Solver::new(&h_soft, &a_eq_soft, &c_soft, cfg.qp).map_err(qp_error)?;
        soft_solver.use_row_spans();
        let mut f_soft = DVector::zeros(nx + ns);
        f_soft.rows_mut(nx, ns).fill(cfg.soft.penalty);
        let mut lb_soft = DVector::zeros(nx + ns);
        let mut ub_soft = DVector::from_element(nx + ns, f64::INFINITY);
        lb_soft.rows_mut(0, nx).copy_from(lb);
        ub_soft.rows_mut(0, nx).copy_from(ub);
        let name =
            if l < r { format!("{}_level{}", cfg.name, l + 1) } else { format!("{}_null_damping", cfg.name) };
        let groups = cost::groups(range.clone(), &rows.kp, &rows.kv);
        // At N = 1 (HIQP) the basis's SVD costs more than the smaller QP saves.
        let reduced = if cfg.null_space && cfg.horizon > 1 && l > 0 && above < n {
            let mut h_r = DMatrix::zeros((n - above) * nh, (n - above) * nh);
            add_input_weight_reversed(&mut h_r, rows.r_weights[l], n - above, nh);
            let dense_from = n_rows - cfg.tasks.bound_rows() * nh;
            Some(Reduced::new(n, nh, above, m, c, dense_from, &h_r, cfg.qp).map_err(qp_error)?)
        } else {
            None
        };
        Ok(Level {
            rows: range,
            q_w: rows.q_weights[l],
            r_w: rows.r_weights[l],
            soft_name: format!("{name}_soft"),
            name,
            w,
            ww,
            full: RefCell::new(FullForm {
                h,
                f: DVector::zeros(nx),
                a_eq,
                b_eq: DVector::zeros(me),
                gz: DMatrix::zeros(m, n),
                gz_damping: DMatrix::zeros(n, n),
                scratch: DMatrix::zeros(n, n),
                grad: vec![0.0; nx],
            }),
            full_formed: Cell::new(false),
            solver,
            status: Status::Solved,
            h_soft,
            f_soft,
            a_eq_soft,
            c_soft,
            l: DVector::from_element(n_rows, f64::NEG_INFINITY),
            u: DVector::from_element(n_rows, f64::INFINITY),
            l_soft: DVector::from_element(2 * n_rows, f64::NEG_INFINITY),
            u_soft: DVector::from_element(2 * n_rows, f64::INFINITY),
            lb_soft,
            ub_soft,
            soft_solver,
            soft_status: None,
            c: vec![0.0; nh * m],
            groups,
            damping: rows.damping.clone().filter(|&(_, _, first)| l >= first).map(|(range, q_w, _)| {
                let w = prediction_weights(range.clone(), &rows.kp, &rows.kv, nh, dt);
                let ww = weight_products(&w, range.len(), nh);
                let groups = cost::groups(range.clone(), &rows.kp, &rows.kv);
                RowsCost { c: vec![0.0; nh * range.len()], rows: range, w, ww, q_w, groups }
            }),
            reduced,
            reduced_step: false,
            solution: DVector::zeros(nx),
            mode: QpMode::Hard,
            iterations: 0,
            attempted: false,
            budget_stop: false,
        })
    }
}

impl Himpc {
    /// Build; checks every parameter.
    pub fn new(cfg: HimpcConfig) -> ControlResult<Self> {
        let n = cfg.tasks.model().nv();
        let r = cfg.tasks.levels();
        check_config(&cfg, n, r)?;
        let (nh, dt) = (cfg.horizon, cfg.sample_time);
        let g_bar: Vec<f64> = cfg.m_bar.iter().map(|m| 1.0 / m).collect();
        let nx = n * nh;
        let rate = TorqueRate::new(cfg.torque_rate.as_deref(), dt, n)?;
        let c = joint_limit_rows(&g_bar, nh, dt);
        let n_state = c.nrows();
        let c = if rate.is_on() { with_rate_rows(c, n, nh) } else { c };
        let bound_start = c.nrows();
        let mb = cfg.tasks.bound_rows();
        let c = c.insert_rows(bound_start, mb * nh, 0.0);
        let n_rows = c.nrows();
        let (mut l, mut u) = (DVector::zeros(n_rows), DVector::zeros(n_rows));
        l.rows_mut(bound_start, mb * nh).fill(f64::NEG_INFINITY);
        u.rows_mut(bound_start, mb * nh).fill(f64::INFINITY);
        if let Some(r) = &cfg.torque_rate {
            for row in n_state..bound_start {
                let a = (row - n_state) % n;
                (l[row], u[row]) = (-r[a] * dt, r[a] * dt);
            }
        }
        let (lb, ub) = torque_bounds(&cfg.torque_limit, nh);
        let rows = LevelRows::new(&cfg, n, r);
        let task_rows = cfg.tasks.rows();
        let mut levels = Vec::with_capacity(rows.ranges.len());
        let mut above = 0;
        for (l, range) in rows.ranges.iter().cloned().enumerate() {
            let m = range.len();
            levels.push(Level::new(&cfg, l, range, &rows, above, &c, &lb, &ub)?);
            above += m;
        }
        let LevelRows { kp, kv, weight, .. } = rows;
        let rows = kp.len();
        Ok(Self {
            kp,
            kv,
            weight,
            task_rows,
            bounds: cfg.tasks.bound_state(),
            gb: DMatrix::zeros(mb, n),
            xb_prev: DVector::zeros(mb),
            bound_start,
            bl: DVector::zeros(mb * nh),
            bu: DVector::zeros(mb * nh),
            name: cfg.name,
            n,
            horizon: nh,
            dt,
            g_bar,
            limit: cfg.torque_limit,
            pos: cfg.position_limit,
            vel: cfg.velocity_limit,
            soft_penalty: cfg.soft.penalty,
            state: cfg.tasks.state(),
            tasks: cfg.tasks,
            levels,
            c,
            l,
            u,
            lb,
            ub,
            g: DMatrix::zeros(rows, n),
            x0: DVector::zeros(rows),
            xd0: DVector::zeros(rows),
            xdd0: DVector::zeros(rows),
            xd_prev: DVector::zeros(rows),
            ref_x: vec![0.0; nh * rows],
            ref_v: vec![0.0; nh * rows],
            ref_a: vec![0.0; nh * rows],
            v_prev: vec![0.0; n],
            have_prev: false,
            plan: DVector::zeros(nx),
            plan_age: 0,
            have_plan: false,
            tau: DVector::zeros(n),
            preview_missing: 0,
            softened_steps: 0,
            fallback_steps: 0,
            rate,
            rate_clamped: false,
            budget: cfg.budget,
            per_qp: cfg.qp.max_iterations,
            budget_fallback_steps: 0,
            budget_level: 0,
            margin: cfg.tde_margin.map(|m| TdeMargin::new(m, n)).transpose()?,
            qdd0: vec![0.0; n],
            full_form_step: 0,
            full_form_levels: 0,
            tau0: DVector::zeros(n),
        })
    }

    /// Steps since reset in which the budget ran out before a level finished (module docs,
    /// "Budget per step").
    pub fn budget_fallback_steps(&self) -> usize {
        self.budget_fallback_steps
    }

    /// Replace the budget per step (e.g. when the loop's period changes); checked as in `new`.
    /// The diagnostics' names follow: `budget_fallback`, `budget_level` are there only while a
    /// budget is set.
    pub fn set_budget(&mut self, budget: Budget) -> ControlResult<()> {
        budget.check()?;
        self.budget = budget;
        Ok(())
    }

    /// The plan the last command came from (time-major, N·n): the last level's solution, that of
    /// the last level that finished, or an earlier plan when level 1 did not finish (its entry
    /// one step further on was applied).
    pub fn plan(&self) -> &DVector<f64> {
        &self.plan
    }

    /// The task hierarchy.
    pub fn tasks(&self) -> &Tasks {
        &self.tasks
    }

    /// What happened in the last step: the worst over the levels.
    pub fn mode(&self) -> QpMode {
        self.levels.iter().map(|l| l.mode).max_by_key(|m| *m as u8).unwrap_or(QpMode::Hard)
    }

    /// The plan U*_l of level `l` (0-based) from the last step (time-major, N·n).
    pub fn level_plan(&self, l: usize) -> &DVector<f64> {
        &self.levels[l].solution
    }

    /// G = J M̄⁻¹ of the last step (stacked task rows, then the null-damping rows, × n).
    pub fn input_matrix(&self) -> &DMatrix<f64> {
        &self.g
    }

    /// Steps since reset in which some level had to be softened.
    pub fn softened_steps(&self) -> usize {
        self.softened_steps
    }

    /// Steps since reset in which some level fell back to the last plan.
    pub fn fallback_steps(&self) -> usize {
        self.fallback_steps
    }

    /// Levels (summed over the steps since reset) that have a null-space form but were solved in
    /// the full form because the rows above them lost rank (module docs, "The null-space form").
    pub fn full_form_levels(&self) -> usize {
        self.full_form_levels
    }

    /// Whether the level `l` (0-based) was solved in the null-space form in the last step.
    pub fn level_in_null_space(&self, l: usize) -> bool {
        self.levels[l].reduced_step
    }

    /// Some level has a null-space form.
    fn has_null_space(&self) -> bool {
        self.levels.iter().any(|l| l.reduced.is_some())
    }

    /// Targets of steps k+1 … k+N from the preview (constant-acceleration extrapolation past its
    /// end), in the error chart.
    fn load_targets(&mut self, reference: &ReferenceSample) -> ControlResult<()> {
        let (rows, nh, dt) = (self.kp.len(), self.horizon, self.dt);
        let task_rows = self.task_rows;
        self.preview_missing = 0;
        let mut last = 0usize; // last preview step available (0 = none)
        for j in 0..nh {
            let span = j * rows..j * rows + task_rows;
            if let Some(p) = reference.preview.get(j) {
                let (rx, rv, ra) =
                    (&mut self.ref_x[span.clone()], &mut self.ref_v[span.clone()], &mut self.ref_a[span]);
                self.tasks.target_step(reference, p, rx, rv, ra).map_err(|e| match e {
                    ControlError::Input { reason, .. } => {
                        ControlError::Input { field: "reference.preview", reason }
                    }
                    e => e,
                })?;
                last = j + 1;
            } else {
                self.preview_missing += 1;
                // From the last available sample (or the current one): constant acceleration.
                let h = (j + 1 - last) as f64 * dt;
                for k in 0..task_rows {
                    let (x, v, a) = if last == 0 {
                        (0.0, self.state.target_velocity[k], self.state.target_acceleration[k])
                    } else {
                        let b = (last - 1) * rows + k;
                        (self.ref_x[b], self.ref_v[b], self.ref_a[b])
                    };
                    self.ref_x[j * rows + k] = x + h * v + 0.5 * h * h * a;
                    self.ref_v[j * rows + k] = v + h * a;
                    self.ref_a[j * rows + k] = a;
                }
            }
        }
        Ok(())
    }

    /// The predictions of this step that the levels' costs are formed from.
    fn prediction(&self) -> Prediction<'_> {
        Prediction {
            g: &self.g,
            x0: &self.x0,
            xd0: &self.xd0,
            xdd0: &self.xdd0,
            ref_x: &self.ref_x,
            ref_v: &self.ref_v,
            ref_a: &self.ref_a,
            kp: &self.kp,
            kv: &self.kv,
            rows_total: self.kp.len(),
            n: self.n,
            nh: self.horizon,
            dt: self.dt,
        }
    }

    /// Level `l`'s problem (the levels above solved) and its QP: the null-space form when it has
    /// one and the rows above have full rank, else the full form with (4.33g) as rows.
    fn form_level(&mut self, l: usize, tau0: &DVector<f64>) -> ControlResult<()> {
        self.level_errors(l, tau0);
        self.level_bounds(l);
        let reduced = self.form_reduced(l, tau0)?;
        let lv = &mut self.levels[l];
        lv.reduced_step = reduced;
        lv.full_formed.set(false);
        if !reduced {
            self.full_form_step += lv.reduced.is_some() as usize;
            self.form_full(l);
            let lv = &mut self.levels[l];
            let full = lv.full.borrow();
            // Without inequality tasks C is constant and level 1 has no equalities: H alone.
            if full.a_eq.nrows() == 0 && self.gb.nrows() == 0 {
                lv.solver.update_hessian(&full.h).map_err(qp_error)?;
            } else {
                lv.solver.update(&full.h, &full.a_eq, &self.c).map_err(qp_error)?;
            }
        }
        Ok(())
    }

    /// c_j of level `l`'s rows and of its joint damping rows (U = 0).
    fn level_errors(&mut self, l: usize, tau0: &DVector<f64>) {
        let mut levels = std::mem::take(&mut self.levels);
        let p = self.prediction();
        let lv = &mut levels[l];
        p.errors(lv.rows.clone(), &mut lv.c, tau0);
        if let Some(d) = lv.damping.as_mut() {
            p.errors(d.rows.clone(), &mut d.c, tau0);
        }
        self.levels = levels;
    }

    /// Level `l`'s full form from this step's predictions, unless formed already.
    fn form_full(&self, l: usize) {
        let lv = &self.levels[l];
        if lv.full_formed.get() {
            return;
        }
        let prev = l.checked_sub(1).map(|p| (&self.levels[p].solution, self.levels[0].rows.start));
        form_full(&self.prediction(), &self.weight, lv, prev, &self.tau0, &mut lv.full.borrow_mut());
        lv.full_formed.set(true);
    }

    /// The general rows' bounds of level `l`: the inequality tasks of this level and the ones
    /// above; and the softened rows.
    fn level_bounds(&mut self, l: usize) {
        let (n, nh) = (self.n, self.horizon);
        let lv = &mut self.levels[l];
        lv.l.copy_from(&self.l);
        lv.u.copy_from(&self.u);
        let mb = self.gb.nrows();
        for row in 0..mb * nh {
            if self.tasks.bound_level(row % mb) <= l + 1 {
                lv.l[self.bound_start + row] = self.bl[row];
                lv.u[self.bound_start + row] = self.bu[row];
            }
        }
        if mb > 0 {
            let n_rows = self.c.nrows();
            lv.c_soft.view_mut((0, 0), (n_rows, n * nh)).copy_from(&self.c);
            lv.c_soft.view_mut((n_rows, 0), (n_rows, n * nh)).copy_from(&self.c);
        }
    }

    /// Level `l`'s null-space QP (module docs) about U* = U*_{l−1}; false (nothing formed) when
    /// the level has none or the rows above are rank-deficient.
    fn form_reduced(&mut self, l: usize, tau0: &DVector<f64>) -> ControlResult<bool> {
        let nh = self.horizon;
        let (upper, lower) = self.levels.split_at_mut(l);
        let lv = &mut lower[0];
        let Some(rd) = lv.reduced.as_mut() else { return Ok(false) };
        if !rd.basis.update(&self.g, upper[0].rows.start..lv.rows.start) {
            return Ok(false);
        }
        let u_star = &upper[l - 1].solution;
        rd.h.fill(0.0);
        rd.f.fill(0.0);
        project_rows(&self.g, lv.rows.clone(), &rd.basis.z, &mut rd.gz);
        errors_at(&self.g, lv.rows.clone(), &lv.w, nh, u_star, &lv.c, &mut rd.e, &mut rd.gu);
        let own = RowCost {
            gz: &rd.gz,
            w: &lv.w,
            ww: &lv.ww,
            e: &rd.e,
            weight: &self.weight[lv.rows.clone()],
            groups: &lv.groups,
            q_w: lv.q_w,
            reversed: true,
        };
        own.add(&mut rd.h, &mut rd.f, &mut rd.scratch, nh);
        if let Some(d) = lv.damping.as_ref() {
            project_rows(&self.g, d.rows.clone(), &rd.basis.z, &mut rd.gz_damping);
            errors_at(&self.g, d.rows.clone(), &d.w, nh, u_star, &d.c, &mut rd.e_damping, &mut rd.gu);
            let cost = RowCost {
                gz: &rd.gz_damping,
                w: &d.w,
                ww: &d.ww,
                e: &rd.e_damping,
                weight: &self.weight[d.rows.clone()],
                groups: &d.groups,
                q_w: d.q_w,
                reversed: true,
            };
            cost.add(&mut rd.h, &mut rd.f, &mut rd.scratch, nh);
        }
        add_input_weight_reversed(&mut rd.h, lv.r_w, rd.basis.z.ncols(), nh);
        add_input_gradient(&mut rd.f, Some(&rd.basis.z), Some(u_star), tau0, lv.r_w, nh, &mut rd.grad);
        rd.load_rows(&self.c, &lv.l, &lv.u, &self.lb, &self.ub, u_star);
        rd.solver.update(&rd.h, &rd.a_eq, &rd.c).map_err(qp_error)?;
        Ok(true)
    }

    /// The inequality tasks' rows of C and their bounds this step: the look-ahead
    /// y_t = x_b,t + τ_b ẋ_b,t for t = 1 … N inside [lower, upper], with the task rows' prediction
    /// (module docs) ẋ_b,t = ẋ_b + T_s Σ_{s<t} (α + G_b U_s) and
    /// x_b,t = x_b + t·T_s·ẋ_b + T_s² Σ_{s≤t−2} (t−1−s)(α + G_b U_s), α = ẍ_b − G_b τ₀.
    fn bound_rows(&mut self, meas: &Measurement) -> ControlResult<()> {
        let mb = self.gb.nrows();
        if mb == 0 {
            return Ok(());
        }
        let (n, nh, dt) = (self.n, self.horizon, self.dt);
        self.tasks.evaluate_bounds(meas.q.as_slice(), meas.v.as_slice(), &mut self.bounds)?;
        let (lower, upper) = self.tasks.bound_limits();
        let lookahead = self.tasks.bound_lookahead();
        for k in 0..mb {
            for a in 0..n {
                self.gb[(k, a)] = self.bounds.jacobian[(k, a)] * self.g_bar[a];
            }
            let xdd0 = if self.have_prev {
                (self.bounds.velocity[k] - self.xb_prev[k]) / dt
            } else {
                (0..n).map(|a| self.bounds.jacobian[(k, a)] * meas.a[a]).sum::<f64>()
                    + self.bounds.jdot_qdot[k]
            };
            let alpha = xdd0 - (0..n).map(|a| self.gb[(k, a)] * meas.tau_prev[a]).sum::<f64>();
            let (x, xd, tau_b) = (self.bounds.value[k], self.bounds.velocity[k], lookahead[k]);
            for t in 1..=nh {
                let row = (t - 1) * mb + k;
                let tf = t as f64;
                let position = x + dt * tf * xd + dt * dt * alpha * (t * (t - 1)) as f64 / 2.0;
                let fixed = position + tau_b * (xd + dt * tf * alpha);
                self.bl[row] = lower[k] - fixed;
                self.bu[row] = upper[k] - fixed;
                for s in 0..nh {
                    let w_pos = if s + 2 <= t { dt * dt * (t - 1 - s) as f64 } else { 0.0 };
                    let w_vel = if s < t { tau_b * dt } else { 0.0 };
                    for a in 0..n {
                        self.c[(self.bound_start + row, s * n + a)] = (w_pos + w_vel) * self.gb[(k, a)];
                    }
                }
            }
        }
        Ok(())
    }

    /// Level `l`'s hard QP, and its softened one if that is infeasible, with what is left of
    /// `budget`; sets its `mode` (and `budget_stop` when the budget ran out first).
    fn solve_level(&mut self, l: usize, budget: &mut StepBudget) -> ControlResult<()> {
        let status = self.solve_hard(l, budget);
        let lv = &mut self.levels[l];
        lv.status = status;
        lv.soft_status = None;
        lv.budget_stop = budget.spend(lv.iterations, status);
        if status == Status::Infeasible && budget.exhausted() {
            lv.reset_hard();
            lv.budget_stop = true;
            lv.mode = QpMode::Fallback;
            return Ok(());
        }
        let mode = match status {
            Status::Solved => {
                lv.take_solution();
                QpMode::Hard
            }
            Status::Infeasible => {
                lv.reset_hard();
                self.solve_soft(l, budget)?
            }
            Status::IterationLimit | Status::TimeLimit | Status::InvalidInput(_) => {
                lv.reset_hard();
                QpMode::Fallback
            }
        };
        self.levels[l].mode = mode;
        Ok(())
    }

    /// Level `l`'s hard QP in the form chosen for this step; its status (`iterations` set).
    fn solve_hard(&mut self, l: usize, budget: &StepBudget) -> Status {
        let (upper, lower) = self.levels.split_at_mut(l);
        let lv = &mut lower[0];
        lv.attempted = true;
        if let Some(rd) = lv.reduced.as_mut().filter(|_| lv.reduced_step) {
            budget.limit(&mut rd.solver);
            let status = rd.solver.solve(&rd.f, &rd.b_eq, &rd.l, &rd.u);
            rd.status = status;
            rd.expand(&upper[l - 1].solution);
            lv.iterations = rd.solver.iterations();
            return status;
        }
        budget.limit(&mut lv.solver);
        let full = lv.full.borrow();
        let status = lv.solver.solve_with_bounds(&full.f, &full.b_eq, &lv.l, &lv.u, &self.lb, &self.ub);
        lv.iterations = lv.solver.iterations();
        status
    }

    /// Level `l`'s softened QP (the full form, its hard one infeasible).
    fn solve_soft(&mut self, l: usize, budget: &mut StepBudget) -> ControlResult<QpMode> {
        let nx = self.n * self.horizon;
        self.form_full(l);
        let lv = &mut self.levels[l];
        let full = lv.full.borrow();
        let ns = lv.f_soft.len() - nx;
        lv.h_soft.view_mut((0, 0), (nx, nx)).copy_from(&full.h);
        lv.a_eq_soft.view_mut((0, 0), (full.a_eq.nrows(), nx)).copy_from(&full.a_eq);
        lv.soft_solver.update(&lv.h_soft, &lv.a_eq_soft, &lv.c_soft).map_err(qp_error)?;
        lv.f_soft.rows_mut(0, nx).copy_from(&full.f);
        lv.f_soft.rows_mut(nx, ns).fill(self.soft_penalty);
        let rows = lv.l.len();
        lv.u_soft.rows_mut(0, rows).copy_from(&lv.u);
        lv.l_soft.rows_mut(rows, rows).copy_from(&lv.l);
        lv.lb_soft.rows_mut(0, nx).copy_from(&self.lb);
        lv.ub_soft.rows_mut(0, nx).copy_from(&self.ub);
        budget.limit(&mut lv.soft_solver);
        let s = lv.soft_solver.solve_with_bounds(
            &lv.f_soft,
            &full.b_eq,
            &lv.l_soft,
            &lv.u_soft,
            &lv.lb_soft,
            &lv.ub_soft,
        );
        drop(full);
        lv.soft_status = Some(s);
        let it = lv.soft_solver.iterations();
        lv.iterations += it;
        lv.budget_stop = budget.spend(it, s);
        if s == Status::Solved {
            lv.solution.copy_from(&lv.soft_solver.x().rows(0, nx));
            Ok(QpMode::Softened)
        } else {
            lv.soft_solver.reset();
            Ok(QpMode::Fallback)
        }
    }
}

/// H, f, A_eq, b_eq of level `lv` in the full form (its own QP, the softened QP and the
/// snapshots), below the level whose solution is `prev` (with the first row above it):
/// H = 2Q Σ_groups (Σ_j w w) ⊗ Gᵀ diag(q) G + 2R DᵀD ⊗ I (Remark 22); f = 2Q Gᵀ Σ_j w c_j − 2R τ₀
/// at s = 0; with joint damping (ours) its rows' terms too; (4.33g) as G_p U_j = G_p U*_{l−1, j}.
fn form_full(
    p: &Prediction<'_>,
    weight: &[f64],
    lv: &Level,
    prev: Option<(&DVector<f64>, usize)>,
    tau0: &DVector<f64>,
    full: &mut FullForm,
) {
    let (n, nh, g) = (p.n, p.nh, p.g);
    let FullForm { h, f, a_eq, b_eq, gz, gz_damping, scratch, grad } = full;
    h.fill(0.0);
    f.fill(0.0);
    copy_rows(g, lv.rows.clone(), gz);
    let own = RowCost {
        gz,
        w: &lv.w,
        ww: &lv.ww,
        e: &lv.c,
        weight: &weight[lv.rows.clone()],
        groups: &lv.groups,
        q_w: lv.q_w,
        reversed: false,
    };
    own.add(h, f, scratch, nh);
    if let Some(d) = lv.damping.as_ref() {
        copy_rows(g, d.rows.clone(), gz_damping);
        let cost = RowCost {
            gz: gz_damping,
            w: &d.w,
            ww: &d.ww,
            e: &d.c,
            weight: &weight[d.rows.clone()],
            groups: &d.groups,
            q_w: d.q_w,
            reversed: false,
        };
        cost.add(h, f, scratch, nh);
    }
    add_input_weight(h, lv.r_w, n, nh);
    add_input_gradient(f, None, None, tau0, lv.r_w, nh, grad);
    if let Some((prev, first)) = prev {
        let above = first..lv.rows.start;
        let ma = above.len();
        for j in 0..nh {
            for (k, row) in above.clone().enumerate() {
                let eq = j * ma + k;
                let mut b = 0.0;
                for a in 0..n {
                    let gv = g[(row, a)];
                    a_eq[(eq, j * n + a)] = gv;
                    b += gv * prev[j * n + a];
                }
                b_eq[eq] = b;
            }
        }
    }
}

impl Level {
    /// The hard QP's solution (either form) into `solution`.
    fn take_solution(&mut self) {
        match self.reduced.as_ref().filter(|_| self.reduced_step) {
            Some(rd) => self.solution.copy_from(&rd.x_full),
            None => self.solution.copy_from(self.solver.x()),
        }
    }

    /// Forget the warm start of the hard QP solved in this step.
    fn reset_hard(&mut self) {
        match self.reduced.as_mut().filter(|_| self.reduced_step) {
            Some(rd) => rd.solver.reset(),
            None => self.solver.reset(),
        }
    }
}

/// G's rows `rows` into `out` (m × n).
fn copy_rows(g: &DMatrix<f64>, rows: Range<usize>, out: &mut DMatrix<f64>) {
    for (k, row) in rows.enumerate() {
        for a in 0..g.ncols() {
            out[(k, a)] = g[(row, a)];
        }
    }
}

/// g_r Z for the rows `rows` of G into `out` (m × p).
fn project_rows(g: &DMatrix<f64>, rows: Range<usize>, z: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    for (k, row) in rows.enumerate() {
        for i in 0..z.ncols() {
            out[(k, i)] = (0..z.nrows()).map(|a| g[(row, a)] * z[(a, i)]).sum();
        }
    }
}

/// e_{j+1} at U* of the rows `rows`: c_j (U = 0) + Σ_{s≤j} w(j, s) g_r U*_s, [j·m + k]
/// (`gu`: N scratch).
#[allow(clippy::too_many_arguments)]
fn errors_at(
    g: &DMatrix<f64>,
    rows: Range<usize>,
    w: &[f64],
    nh: usize,
    u_star: &DVector<f64>,
    c: &[f64],
    e: &mut [f64],
    gu: &mut [f64],
) {
    let (m, n) = (rows.len(), g.ncols());
    for (k, row) in rows.enumerate() {
        for (s, v) in gu.iter_mut().enumerate() {
            *v = (0..n).map(|a| g[(row, a)] * u_star[s * n + a]).sum();
        }
        for j in 0..nh {
            let shift: f64 = (0..=j).map(|s| w[(j * nh + s) * m + k] * gu[s]).sum();
            e[j * m + k] = c[j * m + k] + shift;
        }
    }
}

/// The softened H and C ([`soft_matrices`]) with one more slack per bounded coordinate of the
/// inequality tasks (`mb` of them), whose rows start at `bound_start`, time-major.
#[allow(clippy::too_many_arguments)]
fn soft_with_bounds(
    h: &DMatrix<f64>,
    c: &DMatrix<f64>,
    n_vel: usize,
    n_state: usize,
    n: usize,
    weight: f64,
    bound_start: usize,
    mb: usize,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (h_soft, c_soft) = soft_matrices(h, c, n_vel, n_state, n, weight);
    if mb == 0 {
        return (h_soft, c_soft);
    }
    let (nx, n_rows) = (h.nrows(), c.nrows());
    let col0 = nx + 2 * n;
    let mut h_soft = h_soft.insert_columns(col0, mb, 0.0).insert_rows(col0, mb, 0.0);
    let mut c_soft = c_soft.insert_columns(col0, mb, 0.0);
    for k in 0..mb {
        h_soft[(col0 + k, col0 + k)] = weight;
    }
    for row in bound_start..n_rows {
        let k = (row - bound_start) % mb;
        c_soft[(row, col0 + k)] = -1.0;
        c_soft[(n_rows + row, col0 + k)] = 1.0;
    }
    (h_soft, c_soft)
}

/// H += 2R DᵀD ⊗ I_n (Σ_j ‖U_j − U_{j−1}‖², U_{−1} = τ₀ in f).
fn add_input_weight(h: &mut DMatrix<f64>, r: f64, n: usize, nh: usize) {
    for j in 0..nh {
        for a in 0..n {
            let i = j * n + a;
            h[(i, i)] += 2.0 * r * if j + 1 < nh { 2.0 } else { 1.0 };
            if j + 1 < nh {
                h[(i, i + n)] -= 2.0 * r;
                h[(i + n, i)] -= 2.0 * r;
            }
        }
    }
}

/// The predictions of one step that a level's cost is formed from (module docs).
struct Prediction<'a> {
    g: &'a DMatrix<f64>,
    x0: &'a DVector<f64>,
    xd0: &'a DVector<f64>,
    xdd0: &'a DVector<f64>,
    ref_x: &'a [f64],
    ref_v: &'a [f64],
    ref_a: &'a [f64],
    kp: &'a [f64],
    kv: &'a [f64],
    rows_total: usize,
    n: usize,
    nh: usize,
    dt: f64,
}

impl Prediction<'_> {
    /// c_j of `rows` (e_{j+1} with U = 0), [j·m + k].
    fn errors(&self, rows: Range<usize>, c: &mut [f64], tau0: &DVector<f64>) {
        let (n, nh, dt) = (self.n, self.nh, self.dt);
        let m = rows.len();
        for (k, row) in rows.enumerate() {
            // α = ẍ₀ − Gτ₀.
            let alpha = self.xdd0[row] - (0..n).map(|a| self.g[(row, a)] * tau0[a]).sum::<f64>();
            for j in 0..nh {
                let t = (j + 1) as f64;
                let b = j * self.rows_total + row;
                let acc = alpha - self.ref_a[b];
                let vel = self.xd0[row] + dt * t * alpha - self.ref_v[b];
                let pos =
                    self.x0[row] + dt * t * self.xd0[row] + dt * dt * alpha * (j * (j + 1)) as f64 / 2.0
                        - self.ref_x[b];
                c[j * m + k] = acc + self.kv[row] * vel + self.kp[row] * pos;
            }
        }
    }
}

impl Controller for Himpc {
    fn name(&self) -> &str {
        &self.name
    }

    fn nv(&self) -> usize {
        self.n
    }

    fn reset(&mut self) {
        if let Some(m) = self.margin.as_mut() {
            m.reset();
        }
        for l in self.levels.iter_mut() {
            l.solver.reset();
            l.soft_solver.reset();
            if let Some(rd) = l.reduced.as_mut() {
                rd.reset();
            }
            l.reduced_step = false;
            l.status = Status::Solved;
            l.soft_status = None;
            l.mode = QpMode::Hard;
            l.iterations = 0;
            l.solution.fill(0.0);
            l.attempted = false;
            l.budget_stop = false;
        }
        self.rate.reset();
        self.rate_clamped = false;
        self.budget_fallback_steps = 0;
        self.budget_level = 0;
        self.have_prev = false;
        self.plan.fill(0.0);
        self.plan_age = 0;
        self.have_plan = false;
        self.tau.fill(0.0);
        self.preview_missing = 0;
        self.softened_steps = 0;
        self.fallback_steps = 0;
        self.full_form_step = 0;
        self.full_form_levels = 0;
    }

    fn preview(&self) -> usize {
        self.horizon
    }

    /// Problems 1 … r (4.31), (4.33); τ = τ₀ + Δτ*_r,k|k.
    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let (n, nh, dt) = (self.n, self.horizon, self.dt);
        meas.check(n)?;
        self.tasks.evaluate(meas.q.as_slice(), meas.v.as_slice(), reference, &mut self.state)?;
        let rows = self.task_rows;
        for r in 0..rows {
            for a in 0..n {
                self.g[(r, a)] = self.state.jacobian[(r, a)] * self.g_bar[a];
            }
            self.x0[r] = self.state.error[r];
            self.xd0[r] = self.state.velocity[r];
            // ẍ(k) as the backward difference of ẋ (consistent with (4.13)); at the first step
            // J q̈ + J̇q̇ from the measured acceleration.
            self.xdd0[r] = if self.have_prev {
                (self.state.velocity[r] - self.xd_prev[r]) / dt
            } else {
                (0..n).map(|a| self.state.jacobian[(r, a)] * meas.a[a]).sum::<f64>() + self.state.jdot_qdot[r]
            };
        }
        // Null-damping rows: J = I, x̃ = 0, ẋ = q̇ (target at rest), ẍ = q̈₀.
        for a in 0..self.kp.len() - rows {
            let r = rows + a;
            self.g.row_mut(r).fill(0.0);
            self.g[(r, a)] = self.g_bar[a];
            self.x0[r] = 0.0;
            self.xd0[r] = meas.v[a];
            self.xdd0[r] = if self.have_prev { (meas.v[a] - self.v_prev[a]) / dt } else { meas.a[a] };
        }
        self.load_targets(reference)?;
        // Joint-limit bounds: fixed parts of q̇_t and q_t (β = q̈₀ − ḡτ₀).
        let n_vel = n * nh;
        for a in 0..n {
            self.qdd0[a] = if self.have_prev { (meas.v[a] - self.v_prev[a]) / dt } else { meas.a[a] };
        }
        if let Some(m) = self.margin.as_mut() {
            m.observe(&self.qdd0, meas.tau_prev.as_slice(), &self.g_bar);
        }
        for a in 0..n {
            let beta = self.qdd0[a] - self.g_bar[a] * meas.tau_prev[a];
            let width = self.pos[a].1 - self.pos[a].0;
            for t in 1..=nh {
                let tf = t as f64;
                let v_fixed = meas.v[a] + dt * tf * beta;
                let dv = self.margin.as_ref().map_or(0.0, |m| m.velocity(a, dt, self.vel[a]));
                self.l[(t - 1) * n + a] = -self.vel[a] - v_fixed + dv;
                self.u[(t - 1) * n + a] = self.vel[a] - v_fixed - dv;
                if t >= 2 {
                    let q_fixed =
                        meas.q[a] + dt * tf * meas.v[a] + dt * dt * beta * (t * (t - 1)) as f64 / 2.0;
                    let dq = self.margin.as_ref().map_or(0.0, |m| m.position(a, dt, width));
                    self.l[n_vel + (t - 2) * n + a] = self.pos[a].0 - q_fixed + dq;
                    self.u[n_vel + (t - 2) * n + a] = self.pos[a].1 - q_fixed - dq;
                }
            }
        }
        self.bound_rows(meas)?;
        if self.rate.is_on() {
            // The first move's bounds: the torque limits ∩ the last command ± τ̇_max·T_s.
            for a in 0..n {
                (self.lb[a], self.ub[a]) = self.rate.window(a, self.limit[a], &meas.tau_prev);
            }
        }
        for lv in self.levels.iter_mut() {
            // A level dropped in this step counts no iterations (nor the last step's).
            lv.attempted = false;
            lv.budget_stop = false;
            lv.iterations = 0;
        }
        self.full_form_step = 0;
        self.tau0.copy_from(&meas.tau_prev);
        let mut budget = StepBudget::start(&self.budget, self.per_qp);
        let mut softened = false;
        // The first level that did not finish, and the last one that did.
        let (mut stopped, mut finished) = (None, None);
        for l in 0..self.levels.len() {
            if budget.exhausted() {
                // Nothing left to start this level with.
                self.levels[l].budget_stop = true;
                self.levels[l].mode = QpMode::Fallback;
            } else {
                self.form_level(l, &meas.tau_prev)?;
                self.solve_level(l, &mut budget)?;
            }
            match self.levels[l].mode {
                QpMode::Softened => softened = true,
                QpMode::Fallback => {
                    stopped = Some(l);
                    // The levels below are dropped for this step.
                    for lower in self.levels[l + 1..].iter_mut() {
                        lower.mode = QpMode::Fallback;
                        lower.soft_status = None;
                    }
                    break;
                }
                QpMode::Hard => {}
            }
            finished = Some(l);
        }
        let fallback = stopped.is_some();
        let over_budget = stopped.is_some_and(|l| self.levels[l].budget_stop);
        self.budget_level = if over_budget { stopped.map_or(0, |l| l + 1) } else { 0 };
        self.softened_steps += softened as usize;
        self.fallback_steps += fallback as usize;
        self.full_form_levels += self.full_form_step;
        self.budget_fallback_steps += over_budget as usize;
        // The last level that finished gives the command: all of them when none failed, the one
        // above a level the budget stopped; when level 1 did not finish, or a level failed
        // otherwise (the dissertation's controller as it was), the last plan shifted by one step.
        let source = if fallback && !over_budget { None } else { finished };
        match source {
            Some(l) => {
                self.plan.copy_from(&self.levels[l].solution);
                self.plan_age = 0;
                self.have_plan = true;
            }
            None => self.plan_age += 1,
        }
        let idx = self.plan_age.min(nh - 1);
        for a in 0..n {
            let t = if self.have_plan { self.plan[idx * n + a] } else { meas.tau_prev[a] };
            let t = if t.is_finite() { t } else { 0.0 };
            self.tau[a] = t.clamp(-self.limit[a], self.limit[a]);
        }
        // Within the rate bounds up to the solver's tolerance (a shifted plan: relative to the
        // command it followed); the final clamp keeps the command within them in every case.
        let moved = self.rate.limit(&mut self.tau, &self.limit, &meas.tau_prev);
        self.rate_clamped = moved > 1e-9;
        self.xd_prev.rows_mut(0, rows).copy_from(&self.state.velocity);
        self.xb_prev.copy_from(&self.bounds.velocity);
        self.v_prev.copy_from_slice(meas.v.as_slice());
        self.have_prev = true;
        if let Some(m) = self.margin.as_mut() {
            m.commanded(self.tau.as_slice());
        }
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v: Vec<String> =
            ["qp_mode", "qp_iterations", "preview_missing"].iter().map(|s| s.to_string()).collect();
        if self.rate.is_on() {
            v.push("rate_clamped".into());
        }
        if self.budget.is_set() {
            v.extend(["budget_fallback".to_string(), "budget_level".to_string()]);
        }
        if self.has_null_space() {
            v.push("qp_full_levels".into());
        }
        v
    }

    /// `qp_mode` 0 hard, 1 softened, 2 fallback (worst level); iterations summed over levels;
    /// with a torque-rate limit `rate_clamped` (1 when the final clamp moved the command by more
    /// than 1e-9 N·m); with a budget `budget_fallback` (1 when the budget stopped a level) and
    /// `budget_level`, the level it stopped (1-based; the command is then level
    /// `budget_level − 1`'s solution, or the last plan shifted by one step for level 1; 0: none);
    /// with the null-space form `qp_full_levels` (the levels solved in the full form because the
    /// rows above them lost rank).
    fn diagnostics(&self, out: &mut [f64]) {
        out[0] = self.mode() as u8 as f64;
        out[1] = self.levels.iter().map(|l| l.iterations).sum::<usize>() as f64;
        out[2] = self.preview_missing as f64;
        let mut k = 3;
        if self.rate.is_on() {
            out[k] = f64::from(u8::from(self.rate_clamped));
            k += 1;
        }
        if self.budget.is_set() {
            out[k] = f64::from(u8::from(self.budget_level > 0));
            out[k + 1] = self.budget_level as f64;
            k += 2;
        }
        if self.has_null_space() {
            out[k] = self.full_form_step as f64;
        }
    }

    /// The QPs started in the last step (levels dropped after a failed one are not visited).
    fn visit_qps(&self, visit: &mut dyn FnMut(&QpSnapshot<'_>)) {
        for (l, lv) in self.levels.iter().enumerate().filter(|(_, l)| l.attempted) {
            // Always the full form (formed now if the step did not need it): a null-space
            // level's solution and work are shown with it.
            self.form_full(l);
            let full = lv.full.borrow();
            let (x, iterations) = match lv.reduced.as_ref().filter(|_| lv.reduced_step) {
                Some(rd) => (&rd.x_full, rd.solver.iterations()),
                None => (lv.solver.x(), lv.solver.iterations()),
            };
            visit(&QpSnapshot {
                name: &lv.name,
                constant_matrices: false,
                h: &full.h,
                f: &full.f,
                a_eq: &full.a_eq,
                b_eq: &full.b_eq,
                c: &self.c,
                l: &lv.l,
                u: &lv.u,
                lb: &self.lb,
                ub: &self.ub,
                x,
                status: lv.status,
                iterations,
            });
            if let Some(status) = lv.soft_status {
                visit(&QpSnapshot {
                    name: &lv.soft_name,
                    constant_matrices: false,
                    h: &lv.h_soft,
                    f: &lv.f_soft,
                    a_eq: &lv.a_eq_soft,
                    b_eq: &full.b_eq,
                    c: &lv.c_soft,
                    l: &lv.l_soft,
                    u: &lv.u_soft,
                    lb: &lv.lb_soft,
                    ub: &lv.ub_soft,
                    x: lv.soft_solver.x(),
                    status,
                    iterations: lv.soft_solver.iterations(),
                });
            }
        }
    }
}
