//! IMPC: incremental model predictive control on the TDE model (Sec. 3.2, (3.2)–(3.10)).
//!
//! Time-delay estimation turns the unknown dynamics into the incremental model (A.7); Euler
//! discretization gives, per joint j with ḡⱼ the only model parameter,
//!
//! ```text
//! q(k+1) = q(k) + T_s q̇(k)
//! q̇(k+1) = 2q̇(k) − q̇(k−1) + ḡ T_s Δu(k)                          (3.2)
//! X(k+1) = A X(k) + B Δu(k),   X = (q, q̇, q(k−1), q̇(k−1))           (3.4)–(3.5)
//! ```
//!
//! and each period the OCP (3.10) is solved: the stage cost (3.7)
//! ‖X − X_ref‖²_Q + ‖Δu − Δû_ref‖²_R summed over i = 0 … N−1 (3.9a), with Δû_ref from (3.6),
//! torque limits on u(k) + ΣΔu at every step of the horizon (3.9c) and position and velocity
//! limits on every predicted state (3.9d). No terminal ingredients (Sec. 3.2.2).
//!
//! # The QP actually solved
//!
//! The decision variables are the absolute torques U = (u_{k|k}, …, u_{k+N−1|k}), time-major
//! (`x[i·m + b]` is the QP's b-th joint at step i), with Δu_{k+i|k} = U_i − U_{i−1} and U_{−1}
//! the torque applied in the last period. The problem is the dissertation's (3.9)–(3.10) rewritten, not a
//! different one; the change of variables makes (3.9c) simple bounds, which the solver handles
//! more cheaply than rows, and keeps them exact. Q, R and ḡ are diagonal, so the prediction is
//! condensed per joint at construction: H (constant), the rows C of the state constraints
//! (constant), and the maps that give f and the row bounds from the measured state, the last
//! torque and the reference. A step only forms f, l and u — in O(Nn): the fixed part of the
//! prediction (3.3) by zᵢ₊₁ = Azᵢ and f by the costate recursion λᵢ = 2Wᵢeᵢ + Aᵀλᵢ₊₁, in place of
//! the condensed maps' O(N²n) — and warm-starts the dual active-set solver from the previous
//! active set. With none active (the usual step), the solver's first iteration only checks the
//! unconstrained minimiser −H⁻¹f against every limit; the block does that check itself with a
//! precomputed H⁻¹ and calls the solver only when a limit would be violated. Nothing couples two joints, so by default
//! each joint gets its own N-variable QP ([`ImpcConfig::split_joints`]); the single nN-variable
//! QP of Sec. 3.4.1 gives the same torques.
//!
//! The objective ½xᵀHx + fᵀx equals J_N of (3.9a) up to a constant. The state at i = 0 is
//! measured, and q(k+1) = q(k) + T_s q̇(k) does not depend on the decision, so the constrained
//! predicted states are q̇ at i = 1 … N−1 and q at i = 2 … N−1 (the rest of (3.9d) is fixed by
//! the measurement and cannot be acted on).
//!
//! # When the QP is infeasible
//!
//! With TDE error and sensor noise the measured state can already be beyond a state limit, so
//! that no torque sequence satisfies (3.9d). Then the same problem is solved with the state
//! constraints softened by an exact penalty: one slack sⱼ ≥ 0 per joint and limit kind (position,
//! velocity) relaxes every row of that joint and kind over the horizon, with cost
//! ρ·sⱼ + ½w·sⱼ² ([`SoftConstraints`]). For ρ above the multipliers of the hard problem the soft
//! problem has the hard solution whenever the hard one is feasible, so softening changes nothing
//! else. Torque limits are never softened. If a solve fails otherwise (iteration cap, the budget
//! below), the next input of the last solved plan is applied, clamped; the diagnostics report
//! which of the three happened (`qp_mode` 0, 1, 2).
//!
//! # Torque-rate limits (not in the dissertation)
//!
//! With [`ImpcConfig::torque_rate`] τ̇_max (N·m/s per joint), every move of the plan is bounded,
//! |Δu_{k+i|k}| ≤ τ̇_max·T_s, i = 0 … N−1. In the variables U the first move is a simple bound:
//! U_0 ∈ [−τ_max, τ_max] ∩ [τ(k−1) − τ̇_max·T_s, τ(k−1) + τ̇_max·T_s], with τ(k−1) the command
//! this controller returned last (τ₀ of the measurement at the first step after construction or
//! reset; one beyond the torque limit is brought within it first: the torque limit wins, so the
//! interval is never empty). The later moves are rows U_i − U_{i−1} ∈ ±τ̇_max·T_s of C, after the
//! state rows, in each joint's own QP (the per-joint split stays exact: no row couples two
//! joints). Like the torque limits (3.9c) they are never softened: the softened problem of
//! (3.9d) keeps them as hard rows with no slack, and stays feasible (a constant plan within the
//! window satisfies them). The applied torque is clamped into the same window again; for a
//! solved plan that moves it by the solver's tolerance only (`rate_clamped` reports a move of
//! more than 1e-9 N·m). Without `torque_rate` the QPs are those of the dissertation, unchanged.
//!
//! # Budget per step (not in the dissertation)
//!
//! A real-time loop must have a command in every period; the active-set solver's work depends on
//! how many constraints change. [`ImpcConfig::budget`] bounds what one step may spend:
//! `iterations` (QP iterations of all the step's QPs together — the deterministic mechanism: the
//! same commands on every machine) and/or `time_us` (wall time from the start of `step`;
//! opt-in, since the commands then depend on the machine). The joints' QPs are solved in joint
//! order, each given what is left ([`tdectl_qp::Solver::set_work_limits`]). A joint whose QP
//! the budget stops (or that has nothing left to start with) falls back exactly as after a
//! failed solve: it applies its last solved plan shifted by one step, u(k) = U*_{1|k−1} (the
//! plan's next input; after a run of such steps, further along it, and its last entry when it is
//! used up). The step then spends at most `iterations` QP iterations; `budget_fallback` (how many
//! joints' QPs the budget stopped) and [`Impc::budget_fallback_steps`] report it.
//!
//! What the command guarantees in every step, fallback or not: it is finite, within the torque
//! limits (3.9c), and within τ̇_max·T_s of the previous command (a shifted plan was made under
//! the same rate rows, and the final clamp enforces the window in any case). The state limits
//! (3.9d) hold for the plan's prediction from the state it was made at: a fresh plan's from the
//! measurement of this step (softened by the exact penalty when the measured state is already
//! beyond them); a shifted plan's from the measurement of the step that made it, not re-checked
//! against this one's.
//!
//! # Terminal cost (not in the dissertation; ours, docs/beyond.md)
//!
//! (3.9a) sums the state cost over z₁ … z_{N−1} (U_{N−1} enters only its R term, so it changes
//! no state of the sum). With [`ImpcConfig::terminal_cost`] the last of them, z_{N−1}, is
//! weighted by P, the stabilizing solution of the DARE of (3.5) with the same Q and R, in place
//! of Q: zᵀPz is the cost-to-go of the infinite-horizon LQR (3.11) from z, stage cost included, so
//! without active limits the first input is the LQR's (test: the gains agree to 1e-8) — the
//! literal receding-horizon law's position gain is 0.35–0.56 against the LQR's 8.2–9.4 per
//! joint (`tdectl impc-law`). The limits stay constraints of the horizon as before.
//!
//! # The unconstrained law (analysis)
//!
//! Without the limits (3.9c)–(3.9d) the minimiser of (3.9a) is linear in the measured X(k), the
//! reference and Δû_ref, so its first move is a fixed feedback law per joint. [`unconstrained_law`]
//! returns it with the poles it gives the nominal model (3.4), and [`lqr_law`] the infinite-horizon
//! LQR with the same Q and R (the comparison law (3.11)): what N = 15 without a terminal cost does
//! to the position feedback. An analysis of the controller, not part of it; nothing in a step uses
//! them.
//!
//! # Reference preview
//!
//! The OCP needs X_ref over the horizon: [`Controller::preview`] asks the closed loop for N
//! future samples. Missing samples (a caller that cannot look ahead) are extrapolated at constant
//! acceleration from the last one given; `preview_missing` counts them.

use crate::common::{check_positive, check_scalar, joint_target, TorqueRate};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, QpSnapshot, ReferenceSample};
use nalgebra::{Complex, DMatrix, DVector, Matrix4, Vector4};
use std::time::{Duration, Instant};
use tdectl_qp::{Settings as QpSettings, Solver, Status};

/// Exact-penalty softening of the state constraints, used only when the hard QP is infeasible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftConstraints {
    /// ρ: cost per unit of slack (per rad or rad/s); must exceed the hard problem's multipliers
    /// for the penalty to be exact (default 1e6).
    pub penalty: f64,
    /// w: quadratic weight on the slack, keeps H positive definite (default 1e6). With w ≈ ρ the
    /// unconstrained slack −ρ/w is of order 1, which keeps the solver's relative tolerances
    /// meaningful (a small w makes it huge and the accepted violations with it).
    pub weight: f64,
}

impl Default for SoftConstraints {
    fn default() -> Self {
        Self { penalty: 1e6, weight: 1e6 }
    }
}

/// The work one control step may spend in its QPs (module docs, "Budget per step"). Off by
/// default (`None` both): every QP then has only its own cap ([`ImpcConfig::qp`]'s
/// `max_iterations`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Budget {
    /// Most QP iterations per step, all QPs of the step together (hard and softened, every
    /// block or level): deterministic, the same on every machine — the mechanism to use.
    pub iterations: Option<usize>,
    /// Most wall time per step, µs, from the start of `step` (read once per QP iteration and
    /// between QPs). Opt-in: when it binds, the commands depend on the machine and its load, and a
    /// run is no longer repeatable.
    pub time_us: Option<f64>,
}

impl Budget {
    /// Whether any budget is set.
    pub fn is_set(&self) -> bool {
        self.iterations.is_some() || self.time_us.is_some()
    }

    pub(crate) fn check(&self) -> ControlResult<()> {
        if let Some(t) = self.time_us {
            check_scalar("budget_time_us", t)?;
        }
        Ok(())
    }
}

/// What is left of a [`Budget`] during one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepBudget {
    remaining: Option<usize>,
    deadline: Option<Instant>,
    /// The per-QP cap (`max_iterations`): a stop at it is not the budget's.
    per_qp: usize,
}

impl StepBudget {
    /// At the start of a step (the clock is read only with a time budget).
    pub(crate) fn start(b: &Budget, per_qp: usize) -> Self {
        let deadline = b.time_us.map(|t| Instant::now() + Duration::from_secs_f64(t * 1e-6));
        Self { remaining: b.iterations, deadline, per_qp }
    }

    /// Nothing is left: the next QP cannot even start.
    pub(crate) fn exhausted(&self) -> bool {
        self.remaining == Some(0) || self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Give `solver` what is left for its next solve.
    pub(crate) fn limit(&self, solver: &mut Solver) {
        solver.set_work_limits(self.remaining, self.deadline);
    }

    /// Account for a finished solve with `iterations` and `status`; whether the budget (and not
    /// the per-QP cap or the problem) stopped it.
    pub(crate) fn spend(&mut self, iterations: usize, status: Status) -> bool {
        let before = self.remaining;
        if let Some(r) = self.remaining.as_mut() {
            *r = r.saturating_sub(iterations);
        }
        match status {
            Status::TimeLimit => true,
            Status::IterationLimit => before.is_some_and(|r| r <= self.per_qp),
            _ => false,
        }
    }
}

/// IMPC parameters (Sec. 3.4.1).
#[derive(Clone, Debug, PartialEq)]
pub struct ImpcConfig {
    /// ḡ = M̄⁻¹ diagonal, one per joint (3.2).
    pub g_bar: Vec<f64>,
    /// T_s, s.
    pub sample_time: f64,
    /// Prediction horizon N (≥ 2: with N = 1, (3.9a) has no term that depends on the decision
    /// through the state).
    pub horizon: usize,
    /// Q diagonal, 4n entries in the order of X = (q, q̇, q(k−1), q̇(k−1)) (3.7).
    pub state_weight: Vec<f64>,
    /// R diagonal, n entries (3.7).
    pub input_weight: Vec<f64>,
    /// |τ| ≤ torque_limit, per joint, N·m (3.9c).
    pub torque_limit: Vec<f64>,
    /// (lower, upper) joint position limits (3.9d); ±∞ for none.
    pub position_limit: Vec<(f64, f64)>,
    /// |q̇| ≤ velocity_limit (3.9d); +∞ for none.
    pub velocity_limit: Vec<f64>,
    /// Softening used when the hard QP is infeasible.
    pub soft: SoftConstraints,
    /// QP solver settings (iteration cap 500 by default here: a warm solve needs a few).
    pub qp: QpSettings,
    /// Solve one QP per joint instead of one for all (default true). With diagonal ḡ, Q and R
    /// (all the dissertation uses) (3.10) separates by joint exactly — no term or constraint
    /// couples two joints — so both give the same torques; per joint is 1.2× faster at the
    /// median for three joints, and with active limits its p99 less than half
    /// (BENCHMARKS.md). `false` solves the single dense QP of Sec. 3.4.1.
    pub split_joints: bool,
    /// Not in the dissertation: |Δu| ≤ τ̇_max·T_s per joint, τ̇_max in N·m/s (module docs,
    /// "Torque-rate limits"); `None` (the default) for none.
    pub torque_rate: Option<Vec<f64>>,
    /// Not in the dissertation: the QP work one step may spend, and the fallback when it would
    /// spend more (module docs, "Budget per step"); off by default.
    pub budget: Budget,
    /// Not in the dissertation (ours, docs/beyond.md): the state bounds tightened by the measured
    /// TDE error ([`crate::predictive::margin`]); `None` (the default) for none.
    pub tde_margin: Option<crate::predictive::margin::TdeMarginConfig>,
    /// Not in the dissertation (ours, docs/beyond.md): the last predicted state weighted by P of
    /// the DARE of (3.5) with the same Q, R (module docs, "Terminal cost"); off by default.
    pub terminal_cost: bool,
}

impl ImpcConfig {
    /// Sec. 3.4.1 for the 3-DoF arm: ḡ = diag(14, 32, 80), N = 15, Q = diag(500I, 10I, 50I, I),
    /// R = 5I, with the scenario's limits.
    pub fn dissertation(
        sample_time: f64,
        torque_limit: Vec<f64>,
        position_limit: Vec<(f64, f64)>,
        velocity_limit: Vec<f64>,
    ) -> Self {
        let n = torque_limit.len();
        let g_bar = if n == 3 { vec![14.0, 32.0, 80.0] } else { vec![1.0; n] };
        Self {
            g_bar,
            sample_time,
            horizon: 15,
            state_weight: Self::block_weights(&[500.0, 10.0, 50.0, 1.0], n),
            input_weight: vec![5.0; n],
            torque_limit,
            position_limit,
            velocity_limit,
            soft: SoftConstraints::default(),
            qp: QpSettings { max_iterations: 500, ..QpSettings::default() },
            split_joints: true,
            torque_rate: None,
            budget: Budget::default(),
            tde_margin: None,
            terminal_cost: false,
        }
    }

    /// Q = diag(w₀I, w₁I, w₂I, w₃I) for n joints.
    pub fn block_weights(w: &[f64; 4], n: usize) -> Vec<f64> {
        w.iter().flat_map(|&x| std::iter::repeat(x).take(n)).collect()
    }
}

/// What happened to the QP in one step (`qp_mode` in the diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpMode {
    /// The hard QP (3.10) was solved.
    Hard = 0,
    /// The hard QP was infeasible; the softened one was solved.
    Softened = 1,
    /// No QP was solved; the last plan's next input was applied, clamped.
    Fallback = 2,
}

/// Per-joint condensed prediction (constant).
#[derive(Clone, Debug)]
struct JointMaps {
    /// f = fz·z₀ + ftau·τ₀ + fref·ρ + (R part); N×4, N, N×2N.
    fz: DMatrix<f64>,
    ftau: DVector<f64>,
    fref: DMatrix<f64>,
    /// This joint's N×N block of H.
    h: DMatrix<f64>,
    /// q̇ rows (i = 1 … N−1) and q rows (i = 2 … N−1) in this joint's U: (N−1)×N, (N−2)×N.
    cv: DMatrix<f64>,
    cq: DMatrix<f64>,
    /// T_s and ḡT_s (A of (3.4), B = ḡT_s e₂), Q's diagonal and the terminal weight (ours), for
    /// the step's formation in O(N) ([`JointMaps::predict`], [`JointMaps::state_gradient`]).
    dt: f64,
    gdt: f64,
    qw: Vector4<f64>,
    terminal: Option<Matrix4<f64>>,
}

/// A·z for the A of (3.4), written out: q + T_s q̇, 2q̇ − q̇(k−1), q, q̇ (the dense product's
/// other terms are exact zeros).
fn free_response(z: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    Vector4::new(z[0] + dt * z[1], 2.0 * z[1] - z[3], z[0], z[1])
}

/// Aᵀ·λ for the A of (3.4), written out.
fn adjoint_response(l: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    Vector4::new(l[0] + l[2], dt * l[0] + 2.0 * l[1] + l[3], 0.0, -l[1])
}

/// A and B of one joint's incremental model (3.4)–(3.5), X = (q, q̇, q(k−1), q̇(k−1)).
fn incremental_model(g_bar: f64, dt: f64) -> (Matrix4<f64>, Vector4<f64>) {
    #[rustfmt::skip]
    let a = Matrix4::new(
        1.0, dt, 0.0, 0.0,
        0.0, 2.0, 0.0, -1.0,
        1.0, 0.0, 0.0, 0.0,
        0.0, 1.0, 0.0, 0.0,
    );
    (a, Vector4::new(0.0, g_bar * dt, 0.0, 0.0))
}

impl JointMaps {
    /// Condense (3.3)–(3.9) for one joint: z = (q, q̇, q(k−1), q̇(k−1)), weights `qw`, `r`; with
    /// `terminal` (ours) the last predicted state of the sum, z_{N−1}, weighted by that matrix in
    /// place of Q (module docs, "Terminal cost").
    fn new(
        g_bar: f64,
        dt: f64,
        nh: usize,
        qw: Vector4<f64>,
        r: f64,
        terminal: Option<&Matrix4<f64>>,
    ) -> Self {
        let (a, b) = incremental_model(g_bar, dt);
        let mut phi = vec![Matrix4::identity(); nh + 1];
        let mut a_b = vec![b; nh + 1];
        for i in 1..=nh {
            phi[i] = a * phi[i - 1];
            a_b[i] = a * a_b[i - 1];
        }
        // zᵢ = Φᵢz₀ − A^{i−1}Bτ₀ + Σ_{m<i} G(i, m)U_m, G(i, m) = A^{i−1−m}B − A^{i−2−m}B.
        let g = |i: usize, m: usize| -> Vector4<f64> {
            let d = i - 1 - m;
            if d == 0 {
                a_b[0]
            } else {
                a_b[d] - a_b[d - 1]
            }
        };
        let mut h = DMatrix::zeros(nh, nh);
        let mut fz = DMatrix::zeros(nh, 4);
        let mut ftau = DVector::zeros(nh);
        let mut fref = DMatrix::zeros(nh, 2 * nh);
        let mut cv = DMatrix::zeros(nh - 1, nh);
        let mut cq = DMatrix::zeros(nh - 2, nh);
        // Objective ½UᵀHU + fᵀU = J_N − const, so H and f carry the factor 2 of the squares.
        let diag = Matrix4::from_diagonal(&qw);
        for i in 1..nh {
            let w = match terminal {
                Some(p) if i == nh - 1 => p,
                _ => &diag,
            };
            let qphi = w * phi[i];
            let qab = w * a_b[i - 1];
            for m in 0..i {
                let gm = g(i, m);
                for mm in 0..i {
                    h[(m, mm)] += 2.0 * gm.dot(&(w * g(i, mm)));
                }
                let row = 2.0 * gm.transpose() * qphi;
                for col in 0..4 {
                    fz[(m, col)] += row[col];
                }
                ftau[m] -= 2.0 * gm.dot(&qab);
                // −2GᵀQ z_ref,i with z_ref,i = (q_ref,i, q̇_ref,i, q_ref,i−1, q̇_ref,i−1).
                let wq = 2.0 * (w * gm);
                fref[(m, i)] -= wq[0];
                fref[(m, nh + i)] -= wq[1];
                fref[(m, i - 1)] -= wq[2];
                fref[(m, nh + i - 1)] -= wq[3];
                cv[(i - 1, m)] = gm[1];
                if i >= 2 {
                    cq[(i - 2, m)] = gm[0];
                }
            }
        }
        // R part: Σ r(U_m − U_{m−1} − Δû_ref,m)², DᵀD tridiagonal; the −τ₀ of m = 0 goes to ftau.
        for m in 0..nh {
            h[(m, m)] += 2.0 * r * if m + 1 < nh { 2.0 } else { 1.0 };
            if m + 1 < nh {
                h[(m, m + 1)] -= 2.0 * r;
                h[(m + 1, m)] -= 2.0 * r;
            }
        }
        ftau[0] -= 2.0 * r;
        let (gdt, terminal) = (g_bar * dt, terminal.copied());
        Self { fz, ftau, fref, h, cv, cq, dt, gdt, qw, terminal }
    }

    /// The fixed part of the predicted states, Φᵢz₀ − A^{i−1}Bτ₀ of (3.3) (what they are with
    /// U = τ₀ throughout), for i = 1 … N−1 into `fixed[i]`, by zᵢ₊₁ = A zᵢ: O(N).
    fn predict(&self, z0: &Vector4<f64>, tau_prev: f64, fixed: &mut [Vector4<f64>]) {
        let mut z = free_response(z0, self.dt);
        z[1] -= self.gdt * tau_prev;
        for f in fixed.iter_mut().skip(1) {
            *f = z;
            z = free_response(&z, self.dt);
        }
    }

    /// The state part of f, 2Σᵢ Gᵢᵀ Wᵢ (fixedᵢ − z_ref,i) over i = 1 … N−1 (Wᵢ = Q, P at i = N−1
    /// with the terminal cost), into `f` (N entries), with the reference state of step i from
    /// `z_ref(i)`. Gᵢ's columns are A^{i−1−m}B − A^{i−2−m}B, so with the costate
    /// λᵢ = 2Wᵢeᵢ + Aᵀλᵢ₊₁ (λ_N = 0) the sum is f_m = Bᵀ(λ_{m+1} − λ_{m+2}): O(N), where the
    /// condensed maps fz, ftau, fref take O(N²).
    fn state_gradient(&self, fixed: &[Vector4<f64>], z_ref: impl Fn(usize) -> Vector4<f64>, f: &mut [f64]) {
        let nh = f.len();
        let mut lam = Vector4::zeros();
        let mut next = 0.0;
        for m in (0..nh).rev() {
            let i = m + 1;
            if i < nh {
                let e = fixed[i] - z_ref(i);
                let we = match &self.terminal {
                    Some(p) if i == nh - 1 => p * e,
                    _ => self.qw.component_mul(&e),
                };
                lam = 2.0 * we + adjoint_response(&lam, self.dt);
            }
            f[m] = self.gdt * (lam[1] - next);
            next = lam[1];
        }
    }
}

/// A linear feedback Δu(k) = −K·X(k) on one joint's incremental model (3.4), and the poles of the
/// nominal closed loop X(k+1) = (A − BK)·X(k) it gives (zero reference).
#[derive(Clone, Debug, PartialEq)]
pub struct FeedbackLaw {
    /// T_s, s.
    pub sample_time: f64,
    /// K on X = (q, q̇, q(k−1), q̇(k−1)): N·m of torque increment per period, per rad (per rad/s).
    pub state_gain: Vector4<f64>,
    /// The eigenvalues of A − BK, largest modulus first.
    pub poles: [Complex<f64>; 4],
}

impl FeedbackLaw {
    fn new(a: &Matrix4<f64>, b: &Vector4<f64>, k: Vector4<f64>, sample_time: f64) -> ControlResult<Self> {
        let closed = a - b * k.transpose();
        let schur = nalgebra::Schur::try_new(closed, f64::EPSILON, 10_000).ok_or_else(|| {
            parameter(
                "feedback",
                format!("K = {:?}", k.as_slice()),
                "the closed loop's eigenvalues did not converge",
            )
        })?;
        let mut poles: [Complex<f64>; 4] = schur.complex_eigenvalues().into();
        poles.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
        Ok(Self { sample_time, state_gain: k, poles })
    }

    /// K's position entry: the torque increment per period per rad of q(k).
    pub fn position_gain(&self) -> f64 {
        self.state_gain[0]
    }

    /// τ = −T_s / ln|z| for each pole, in the order of `poles`: 0 for z = 0, +∞ on the unit
    /// circle, negative for a growing mode.
    pub fn time_constants(&self) -> [f64; 4] {
        self.poles.map(|z| {
            let m = z.norm();
            if m == 1.0 {
                f64::INFINITY
            } else {
                -self.sample_time / m.ln()
            }
        })
    }

    /// The time constant of the largest pole: the slowest mode of a stable law.
    pub fn slowest_time_constant(&self) -> f64 {
        self.time_constants()[0]
    }
}

/// The unconstrained receding-horizon law of one joint: the first move of the minimiser of
/// (3.9a) with the limits (3.9c)–(3.9d) left out, which is linear in the data of the step,
///
/// ```text
/// u(k) = c·u(k−1) + Δu(k),   Δu(k) = −K·X(k) + k_ρ·ρ + k_d·Δû_ref,   c = 1
/// ```
///
/// with ρ = (q_ref(k … k+N−1), q̇_ref(k … k+N−1)) and Δû_ref(k … k+N−1) of (3.6). IMPC applies
/// exactly this in every step in which no limit is active. An analysis, not the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct UnconstrainedLaw {
    /// K and the poles of the nominal closed loop.
    pub feedback: FeedbackLaw,
    /// N.
    pub horizon: usize,
    /// k_ρ (2N entries, in ρ's order).
    pub reference_gain: DVector<f64>,
    /// k_d (N entries).
    pub increment_gain: DVector<f64>,
    /// c: 1 up to rounding, as (3.9a) depends on the torques only through their increments.
    pub previous_input_gain: f64,
}

impl UnconstrainedLaw {
    /// Δu(k) for X(k), ρ (2N entries) and Δû_ref(k … k+N−1) (N entries).
    ///
    /// # Panics
    /// If `reference` or `du_ref` has the wrong length.
    pub fn increment(&self, x: &Vector4<f64>, reference: &[f64], du_ref: &[f64]) -> f64 {
        assert_eq!(reference.len(), 2 * self.horizon, "ρ needs 2N entries");
        assert_eq!(du_ref.len(), self.horizon, "Δû_ref needs N entries");
        -self.feedback.state_gain.dot(x)
            + self.reference_gain.iter().zip(reference).map(|(k, r)| k * r).sum::<f64>()
            + self.increment_gain.iter().zip(du_ref).map(|(k, d)| k * d).sum::<f64>()
    }
}

/// ḡ, T_s, Q's four block weights and R of one joint, checked with [`Impc::new`]'s messages.
fn check_joint(
    g_bar: f64,
    sample_time: f64,
    state_weight: &[f64; 4],
    input_weight: f64,
) -> ControlResult<()> {
    check_scalar("g_bar", g_bar)?;
    check_scalar("sample_time", sample_time)?;
    check_positive("state_weight", state_weight, 4, false)?;
    check_scalar("input_weight", input_weight)
}

/// The unconstrained receding-horizon law of one joint with ḡ, T_s, horizon N, Q's block weights
/// (for X = (q, q̇, q(k−1), q̇(k−1))) and R: the first row of −H⁻¹ applied to the condensed
/// linear term of the QP IMPC solves (module docs, "The unconstrained law"). Allocates; not for
/// a control step.
pub fn unconstrained_law(
    g_bar: f64,
    sample_time: f64,
    horizon: usize,
    state_weight: [f64; 4],
    input_weight: f64,
) -> ControlResult<UnconstrainedLaw> {
    unconstrained_law_with(g_bar, sample_time, horizon, state_weight, input_weight, false)
}

/// [`unconstrained_law`], with the terminal cost of the DARE (ours, module docs, "Terminal
/// cost") when `terminal`.
pub fn unconstrained_law_with(
    g_bar: f64,
    sample_time: f64,
    horizon: usize,
    state_weight: [f64; 4],
    input_weight: f64,
    terminal: bool,
) -> ControlResult<UnconstrainedLaw> {
    check_joint(g_bar, sample_time, &state_weight, input_weight)?;
    if !(2..=200).contains(&horizon) {
        return Err(parameter("horizon", horizon.to_string(), "must be in 2 … 200"));
    }
    let nh = horizon;
    let p = terminal.then(|| terminal_weight(g_bar, sample_time, state_weight, input_weight)).transpose()?;
    let maps = JointMaps::new(g_bar, sample_time, nh, Vector4::from(state_weight), input_weight, p.as_ref());
    let chol = maps.h.clone().cholesky().ok_or_else(|| {
        parameter(
            "state_weight",
            format!("{state_weight:?}"),
            "the condensed Hessian is not positive definite",
        )
    })?;
    // U* = −H⁻¹f with f = fz·X + ftau·u(k−1) + fref·ρ + (R part in Δû_ref); y = H⁻¹e₀ is the
    // first row of H⁻¹ (H is symmetric), so u(k) = −yᵀf.
    let mut e0 = DVector::zeros(nh);
    e0[0] = 1.0;
    let y = chol.solve(&e0);
    let k = Vector4::from_fn(|c, _| maps.fz.column(c).dot(&y));
    let reference_gain = -maps.fref.tr_mul(&y);
    // f_m carries −2r·Δû_ref,m + 2r·Δû_ref,m+1 (see `Impc::form`).
    let r2 = 2.0 * input_weight;
    let increment_gain = DVector::from_fn(nh, |m, _| r2 * y[m] - if m > 0 { r2 * y[m - 1] } else { 0.0 });
    let (a, b) = incremental_model(g_bar, sample_time);
    Ok(UnconstrainedLaw {
        feedback: FeedbackLaw::new(&a, &b, k, sample_time)?,
        horizon: nh,
        reference_gain,
        increment_gain,
        previous_input_gain: -maps.ftau.dot(&y),
    })
}

/// P of the DARE of one joint's incremental model (3.4)–(3.5) with Q = diag(`state_weight`) and
/// R = `input_weight`: the infinite-horizon cost-to-go zᵀPz, IMPC's terminal weight when
/// [`ImpcConfig::terminal_cost`] is on. Allocates; not for a control step.
pub fn terminal_weight(
    g_bar: f64,
    sample_time: f64,
    state_weight: [f64; 4],
    input_weight: f64,
) -> ControlResult<Matrix4<f64>> {
    let sol = joint_dare(g_bar, sample_time, state_weight, input_weight, "terminal_cost")?;
    Ok(Matrix4::from_fn(|i, j| sol.p[(i, j)]))
}

/// The stabilizing solution of the DARE of one joint's incremental model (3.4) with
/// Q = diag(`state_weight`) and R = `input_weight`, checked; its failure named as `field`.
fn joint_dare(
    g_bar: f64,
    sample_time: f64,
    state_weight: [f64; 4],
    input_weight: f64,
    field: &str,
) -> ControlResult<crate::riccati::RiccatiSolution> {
    check_joint(g_bar, sample_time, &state_weight, input_weight)?;
    let (a, b) = incremental_model(g_bar, sample_time);
    let q = DMatrix::from_diagonal(&DVector::from_column_slice(&state_weight));
    let r = DMatrix::from_element(1, 1, input_weight);
    let da = DMatrix::from_column_slice(4, 4, a.as_slice());
    let db = DMatrix::from_column_slice(4, 1, b.as_slice());
    crate::riccati::solve_dare(&da, &db, &q, &r)
        .map_err(|e| parameter(field, "DARE of (3.4)".into(), &e.to_string()))
}

/// The infinite-horizon LQR of one joint's incremental model (3.4) with the same Q block weights
/// and R: Δu(k) = −K·X(k), K from the stabilizing solution of the DARE — the law (3.11) IMPC is
/// compared with. Allocates; not for a control step.
pub fn lqr_law(
    g_bar: f64,
    sample_time: f64,
    state_weight: [f64; 4],
    input_weight: f64,
) -> ControlResult<FeedbackLaw> {
    let sol = joint_dare(g_bar, sample_time, state_weight, input_weight, "lqr")?;
    let (a, b) = incremental_model(g_bar, sample_time);
    let k = Vector4::from_fn(|c, _| sol.k[(0, c)]);
    FeedbackLaw::new(&a, &b, k, sample_time)
}

/// One QP of the controller (all joints, or one joint), hard and softened, with its buffers.
#[derive(Clone, Debug)]
struct Block {
    joints: Vec<usize>,
    name: String,
    soft_name: String,
    h: DMatrix<f64>,
    c: DMatrix<f64>,
    a_eq: DMatrix<f64>,
    b_eq: DVector<f64>,
    f: DVector<f64>,
    l: DVector<f64>,
    u: DVector<f64>,
    lb: DVector<f64>,
    ub: DVector<f64>,
    solver: Solver,
    status: Status,
    /// The hard QP's solution and its iterations (from the solver, or from
    /// [`Block::unconstrained_is_optimal`] without it).
    x: DVector<f64>,
    hard_iterations: usize,
    /// Each joint's N×N block of H⁻¹ (H couples no two joints), the solver's primal tolerance,
    /// and for C·x by the prediction: N, T_s, ḡT_s per joint of the block, whether there are
    /// rate rows, C·x, and one joint's f and x: the first iteration of a warm start with no
    /// active constraint, done without the solver.
    h_inv: Vec<DMatrix<f64>>,
    primal_tolerance: f64,
    horizon: usize,
    dt: f64,
    gdt: Vec<f64>,
    has_rate: bool,
    cx: Vec<f64>,
    f_one: Vec<f64>,
    x_one: Vec<f64>,
    h_soft: DMatrix<f64>,
    c_soft: DMatrix<f64>,
    a_eq_soft: DMatrix<f64>,
    f_soft: DVector<f64>,
    l_soft: DVector<f64>,
    u_soft: DVector<f64>,
    lb_soft: DVector<f64>,
    ub_soft: DVector<f64>,
    soft_solver: Solver,
    soft_status: Option<Status>,
    mode: QpMode,
    iterations: usize,
    active: usize,
    slack: f64,
    /// A QP of this block was started in the last step (not when the budget was spent before).
    attempted: bool,
    /// The step's budget, not the problem or the per-QP cap, stopped this block in the last step.
    budget_stop: bool,
}

impl Block {
    /// Variables U time-major over `joints` (x[i·m + b] = joint `joints[b]` at step i); rows:
    /// q̇ at i = 1 … N−1, then q at i = 2 … N−1, each time-major; with a torque-rate limit then
    /// U_i − U_{i−1} at i = 1 … N−1 (constant bounds ±τ̇_max·T_s).
    fn new(joints: Vec<usize>, name: String, maps: &[JointMaps], cfg: &ImpcConfig) -> ControlResult<Self> {
        let (m, nh) = (joints.len(), cfg.horizon);
        let nx = m * nh;
        let n_vel = m * (nh - 1);
        let n_state = n_vel + m * (nh - 2);
        let n_rate = if cfg.torque_rate.is_some() { m * (nh - 1) } else { 0 };
        let n_rows = n_state + n_rate;
        let mut h = DMatrix::zeros(nx, nx);
        let mut c = DMatrix::zeros(n_rows, nx);
        let mut lb = DVector::zeros(nx);
        let mut ub = DVector::zeros(nx);
        let mut l = DVector::zeros(n_rows);
        let mut u = DVector::zeros(n_rows);
        for (b, &j) in joints.iter().enumerate() {
            let mp = &maps[j];
            for i in 0..nh {
                for k in 0..nh {
                    h[(i * m + b, k * m + b)] = mp.h[(i, k)];
                }
                lb[i * m + b] = -cfg.torque_limit[j];
                ub[i * m + b] = cfg.torque_limit[j];
            }
            for i in 1..nh {
                for k in 0..nh {
                    c[((i - 1) * m + b, k * m + b)] = mp.cv[(i - 1, k)];
                    if i >= 2 {
                        c[(n_vel + (i - 2) * m + b, k * m + b)] = mp.cq[(i - 2, k)];
                    }
                }
            }
            if let Some(rate) = &cfg.torque_rate {
                let step = rate[j] * cfg.sample_time;
                for i in 1..nh {
                    let row = n_state + (i - 1) * m + b;
                    c[(row, i * m + b)] = 1.0;
                    c[(row, (i - 1) * m + b)] = -1.0;
                    l[row] = -step;
                    u[row] = step;
                }
            }
        }
        let a_eq = DMatrix::zeros(0, nx);
        let gdt = joints.iter().map(|&j| cfg.g_bar[j] * cfg.sample_time).collect();
        let mut solver = Solver::new(&h, &a_eq, &c, cfg.qp).map_err(qp_error)?;
        // The prediction rows are triangular in U (no input acts on an earlier state).
        solver.use_row_spans();
        // The solver accepted H as positive definite, so each joint's block has a Cholesky factor.
        let h_inv = joints
            .iter()
            .map(|&j| maps[j].h.clone().cholesky().map(|ch| ch.inverse()))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| qp_error(tdectl_qp::InputError::NotPositiveDefinite { row: 0 }))?;

        // Soft problem: x = (U, s_pos (m), s_vel (m)); rows [C −S; C +S] (upper sides, then lower),
        // the rate rows with no slack.
        let ns = 2 * m;
        let (h_soft, c_soft) = soft_matrices(&h, &c, n_vel, n_state, m, cfg.soft.weight);
        let a_eq_soft = DMatrix::zeros(0, nx + ns);
        let mut soft_solver = Solver::new(&h_soft, &a_eq_soft, &c_soft, cfg.qp).map_err(qp_error)?;
        soft_solver.use_row_spans();
        let mut f_soft = DVector::zeros(nx + ns);
        f_soft.rows_mut(nx, ns).fill(cfg.soft.penalty);
        let mut lb_soft = DVector::zeros(nx + ns);
        let mut ub_soft = DVector::from_element(nx + ns, f64::INFINITY);
        lb_soft.rows_mut(0, nx).copy_from(&lb);
        ub_soft.rows_mut(0, nx).copy_from(&ub);
        Ok(Self {
            joints,
            soft_name: format!("{name}_soft"),
            name,
            h,
            c,
            a_eq,
            b_eq: DVector::zeros(0),
            f: DVector::zeros(nx),
            l,
            u,
            lb,
            ub,
            solver,
            status: Status::Solved,
            x: DVector::zeros(nx),
            hard_iterations: 0,
            h_inv,
            primal_tolerance: cfg.qp.primal_tolerance,
            horizon: nh,
            dt: cfg.sample_time,
            gdt,
            has_rate: n_rate > 0,
            cx: vec![0.0; n_rows],
            f_one: vec![0.0; nh],
            x_one: vec![0.0; nh],
            h_soft,
            c_soft,
            a_eq_soft,
            f_soft,
            l_soft: DVector::from_element(2 * n_rows, f64::NEG_INFINITY),
            u_soft: DVector::from_element(2 * n_rows, f64::INFINITY),
            lb_soft,
            ub_soft,
            soft_solver,
            soft_status: None,
            mode: QpMode::Hard,
            iterations: 0,
            active: 0,
            slack: 0.0,
            attempted: false,
            budget_stop: false,
        })
    }

    fn reset(&mut self) {
        self.solver.reset();
        self.soft_solver.reset();
        self.status = Status::Solved;
        self.soft_status = None;
        self.mode = QpMode::Hard;
        self.iterations = 0;
        self.active = 0;
        self.slack = 0.0;
        self.attempted = false;
        self.budget_stop = false;
    }

    fn solve_soft(&mut self) -> Status {
        let (nx, rows) = (self.f.len(), self.l.len());
        self.f_soft.rows_mut(0, nx).copy_from(&self.f);
        self.u_soft.rows_mut(0, rows).copy_from(&self.u);
        self.l_soft.rows_mut(rows, rows).copy_from(&self.l);
        self.soft_solver.solve_with_bounds(
            &self.f_soft,
            &self.b_eq,
            &self.l_soft,
            &self.u_soft,
            &self.lb_soft,
            &self.ub_soft,
        )
    }

    /// Hard QP; the softened one if that is infeasible, each with what is left of `budget`. Sets
    /// `mode` (and `budget_stop` when the budget ran out first); the solution of a solved QP is
    /// `solution()`.
    fn solve(&mut self, budget: &mut StepBudget) {
        self.soft_status = None;
        self.iterations = 0;
        self.slack = 0.0;
        self.budget_stop = false;
        self.attempted = false;
        if budget.exhausted() {
            // Nothing left to start this QP with: its warm start stays for the next step.
            self.budget_stop = true;
            self.mode = QpMode::Fallback;
            return;
        }
        self.attempted = true;
        if self.solver.warm_start_len() == 0 && self.unconstrained_is_optimal() {
            // What the solver's one iteration would conclude, without its set-up.
            (self.status, self.hard_iterations, self.iterations, self.active) = (Status::Solved, 1, 1, 0);
            self.budget_stop = budget.spend(1, Status::Solved);
            self.mode = QpMode::Hard;
            return;
        }
        budget.limit(&mut self.solver);
        let status = self.solver.solve_with_bounds(&self.f, &self.b_eq, &self.l, &self.u, &self.lb, &self.ub);
        self.status = status;
        self.iterations = self.solver.iterations();
        self.hard_iterations = self.iterations;
        self.budget_stop = budget.spend(self.iterations, status);
        self.mode = match status {
            Status::Solved => {
                self.active = self.solver.active_set().len();
                self.x.copy_from(self.solver.x());
                QpMode::Hard
            }
            Status::Infeasible => {
                // Its working set says nothing useful about the next step: start it cold.
                self.solver.reset();
                if budget.exhausted() {
                    self.budget_stop = true;
                    self.mode = QpMode::Fallback;
                    return;
                }
                budget.limit(&mut self.soft_solver);
                let s = self.solve_soft();
                self.soft_status = Some(s);
                let it = self.soft_solver.iterations();
                self.iterations += it;
                self.budget_stop = budget.spend(it, s);
                if s == Status::Solved {
                    let x = self.soft_solver.x();
                    self.slack = x.rows(self.f.len(), x.len() - self.f.len()).max();
                    self.active = self.soft_solver.active_set().len();
                    QpMode::Softened
                } else {
                    self.soft_solver.reset();
                    QpMode::Fallback
                }
            }
            Status::IterationLimit | Status::TimeLimit | Status::InvalidInput(_) => {
                self.solver.reset();
                QpMode::Fallback
            }
        };
    }

    /// The torque plan U of this block's solved QP.
    fn solution(&self) -> &DVector<f64> {
        if self.mode == QpMode::Softened {
            self.soft_solver.x()
        } else {
            &self.x
        }
    }

    /// The dual active-set solver's first iteration from an empty working set, without the
    /// solver: x = −H⁻¹f into `x`, and whether it satisfies every row and bound to the solver's
    /// tolerance (relative to 1 + |bound| + |shift|, the shift being the row's value at x, as in
    /// the solver). Then x is the solution the solver would return after that one iteration; if
    /// not (or an input is not finite, or crossed: every comparison below fails on NaN), the
    /// solver takes over and reports it.
    fn unconstrained_is_optimal(&mut self) -> bool {
        let (tol, m) = (self.primal_tolerance, self.joints.len());
        // x = −H⁻¹f joint by joint (x[i·m + b] is joint b at step i); with several joints, each
        // joint's f gathered and its x scattered back around the contiguous product.
        if m == 1 {
            neg_mul(&self.h_inv[0], self.f.as_slice(), self.x.as_mut_slice());
        } else {
            for (b, h_inv) in self.h_inv.iter().enumerate() {
                for (fk, &v) in self.f_one.iter_mut().zip(self.f.as_slice()[b..].iter().step_by(m)) {
                    *fk = v;
                }
                neg_mul(h_inv, &self.f_one, &mut self.x_one);
                for (xi, &v) in self.x.as_mut_slice()[b..].iter_mut().step_by(m).zip(&self.x_one) {
                    *xi = v;
                }
            }
        }
        self.row_values();
        let within = |value: f64, lo: f64, hi: f64| {
            let (a, b) = (finite_abs(lo), finite_abs(hi));
            let t = tol * (1.0 + if b > a { b } else { a } + value.abs());
            value - hi <= t && lo - value <= t
        };
        let rows = self.l.as_slice().iter().zip(self.u.as_slice());
        let simple = self.lb.as_slice().iter().zip(self.ub.as_slice());
        self.cx.iter().zip(rows).all(|(&v, (&lo, &hi))| within(v, lo, hi))
            && self.x.as_slice().iter().zip(simple).all(|(&v, (&lo, &hi))| within(v, lo, hi))
    }

    /// C·x into `cx` by the prediction itself, O(N) per joint where C's rows take O(N²): the
    /// state rows are the part of (3.3) that depends on U, zᵢ₊₁ = Azᵢ + B(Uᵢ − Uᵢ₋₁) from z₀ = 0
    /// and U₋₁ = 0 (q̇ of i = 1 … N−1, q of i = 2 … N−1), the rate rows Uᵢ − Uᵢ₋₁ (i = 1 … N−1).
    fn row_values(&mut self) {
        let (m, nh) = (self.joints.len(), self.horizon);
        let n_vel = m * (nh - 1);
        let n_state = n_vel + m * (nh - 2);
        let (x, cx) = (self.x.as_slice(), &mut self.cx);
        for (b, &gdt) in self.gdt.iter().enumerate() {
            let (mut z, mut prev) = (Vector4::zeros(), 0.0);
            for i in 1..nh {
                let u = x[(i - 1) * m + b];
                z = free_response(&z, self.dt);
                z[1] += gdt * (u - prev);
                prev = u;
                cx[(i - 1) * m + b] = z[1];
                if i >= 2 {
                    cx[n_vel + (i - 2) * m + b] = z[0];
                }
                if self.has_rate {
                    cx[n_state + (i - 1) * m + b] = x[i * m + b] - u;
                }
            }
        }
    }
}

/// The IMPC controller.
#[derive(Clone, Debug)]
pub struct Impc {
    n: usize,
    horizon: usize,
    dt: f64,
    g_bar: Vec<f64>,
    r: Vec<f64>,
    limit: Vec<f64>,
    pos: Vec<(f64, f64)>,
    vel: Vec<f64>,
    maps: Vec<JointMaps>,
    blocks: Vec<Block>,
    // Per-step work, preallocated.
    /// Measured X(k) per joint.
    z0: Vec<Vector4<f64>>,
    /// Reference q and q̇ per joint at k−1 … k+N (N+2 entries, index 0 = k−1).
    q_ref: DMatrix<f64>,
    v_ref: DMatrix<f64>,
    /// One joint's fixed part of the predicted states (index i = 1 … N−1) and its f (N).
    fixed: Vec<Vector4<f64>>,
    f_joint: Vec<f64>,
    /// The last solved plan U (time-major over all joints), and per joint how many steps ago
    /// it was made and whether there is one.
    plan: DVector<f64>,
    plan_age: Vec<usize>,
    have_plan: Vec<bool>,
    /// x(k−1) and x_ref(k−1) (q, q̇ per joint), valid after the first step.
    prev: (Vec<f64>, Vec<f64>),
    prev_ref: (Vec<f64>, Vec<f64>),
    have_prev: bool,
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
    /// Steps since reset in which the budget stopped some block.
    budget_fallback_steps: usize,
    /// The TDE-error margin of the state limits (ours), and q̈₀ of the step.
    margin: Option<crate::predictive::margin::TdeMargin>,
    qdd0: Vec<f64>,
}

/// The sample's joint target if it has n finite entries in q, q̇ and q̈ (a fast pass; `None` lets
/// `joint_target` name what is wrong).
fn checked_joint(reference: &ReferenceSample, n: usize) -> Option<&crate::JointTarget> {
    let t = reference.joint.as_ref()?;
    let ok = |x: &DVector<f64>| x.len() == n && x.as_slice().iter().all(|v| v.is_finite());
    (ok(&t.q) && ok(&t.v) && ok(&t.a)).then_some(t)
}

/// x = −A·f for a square column-major A, column by column (contiguous).
fn neg_mul(a: &DMatrix<f64>, f: &[f64], x: &mut [f64]) {
    x.fill(0.0);
    for (col, &fk) in a.as_slice().chunks_exact(x.len()).zip(f) {
        for (xi, &aik) in x.iter_mut().zip(col) {
            *xi -= aik * fk;
        }
    }
}

/// |t| if finite, else 0 (the solver's bound magnitude for its relative tolerance).
fn finite_abs(t: f64) -> f64 {
    if t.is_finite() {
        t.abs()
    } else {
        0.0
    }
}

pub(crate) fn parameter(field: &str, value: String, reason: &str) -> ControlError {
    ControlError::Parameter { field: field.into(), value, reason: reason.into() }
}

fn qp_error(e: tdectl_qp::InputError) -> ControlError {
    parameter("impc.qp", format!("{e:?}"), "the QP solver rejected the condensed problem")
}

/// Position limits (lower < upper, ±∞ allowed), velocity limits (> 0, +∞ allowed) and the
/// softening weights: the checks IMPC and HIMPC share.
pub(crate) fn check_state_limits(
    position: &[(f64, f64)],
    velocity: &[f64],
    soft: &SoftConstraints,
    n: usize,
) -> ControlResult<()> {
    if position.len() != n {
        return Err(parameter(
            "position_limit",
            format!("{position:?}"),
            "needs one (lower, upper) pair per joint",
        ));
    }
    for (i, &(lo, hi)) in position.iter().enumerate() {
        if lo.is_nan() || hi.is_nan() || lo >= hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
            return Err(parameter(
                &format!("position_limit[{i}]"),
                format!("({lo}, {hi})"),
                "needs lower < upper (±∞ for none)",
            ));
        }
    }
    if velocity.len() != n {
        return Err(parameter("velocity_limit", format!("{velocity:?}"), "needs one entry per joint"));
    }
    for (i, &v) in velocity.iter().enumerate() {
        if v.is_nan() || v <= 0.0 {
            return Err(parameter(
                &format!("velocity_limit[{i}]"),
                v.to_string(),
                "must be > 0 (+∞ for none)",
            ));
        }
    }
    check_scalar("soft.penalty", soft.penalty)?;
    check_scalar("soft.weight", soft.weight)
}

/// H and C of the softened problem: variables (U, s_pos (m), s_vel (m)) with w on the slacks'
/// squares, rows [C −S; C +S] (the upper sides, then the lower), where the first `n_vel` rows of C
/// are velocity rows, the rows up to `n_soft` position rows, and row r belongs to joint r mod m.
/// Rows from `n_soft` on (the torque-rate rows) get no slack: like the torque limits, they are
/// never softened.
pub(crate) fn soft_matrices(
    h: &DMatrix<f64>,
    c: &DMatrix<f64>,
    n_vel: usize,
    n_soft: usize,
    m: usize,
    weight: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (nx, n_rows, ns) = (h.nrows(), c.nrows(), 2 * m);
    let mut h_soft = DMatrix::zeros(nx + ns, nx + ns);
    h_soft.view_mut((0, 0), (nx, nx)).copy_from(h);
    for k in 0..ns {
        h_soft[(nx + k, nx + k)] = weight;
    }
    let mut c_soft = DMatrix::zeros(2 * n_rows, nx + ns);
    c_soft.view_mut((0, 0), (n_rows, nx)).copy_from(c);
    c_soft.view_mut((n_rows, 0), (n_rows, nx)).copy_from(c);
    for row in 0..n_soft {
        let b = row % m;
        let slack = if row < n_vel { nx + m + b } else { nx + b };
        c_soft[(row, slack)] = -1.0;
        c_soft[(n_rows + row, slack)] = 1.0;
    }
    (h_soft, c_soft)
}

impl Impc {
    /// Build; checks every parameter and condenses the prediction.
    pub fn new(cfg: ImpcConfig) -> ControlResult<Self> {
        let n = cfg.g_bar.len();
        if n == 0 {
            return Err(parameter("g_bar", "[]".into(), "needs one entry per joint"));
        }
        check_positive("g_bar", &cfg.g_bar, n, false)?;
        check_scalar("sample_time", cfg.sample_time)?;
        if cfg.horizon < 2 || cfg.horizon > 200 {
            return Err(parameter(
                "horizon",
                cfg.horizon.to_string(),
                "must be in 2 … 200 (with N = 1, (3.9a) has no state term)",
            ));
        }
        check_positive("state_weight", &cfg.state_weight, 4 * n, false).map_err(|e| match e {
            ControlError::Parameter { field, value, reason } => ControlError::Parameter {
                field,
                value,
                reason: format!("{reason} (Q must be positive definite; 4n entries in X order)"),
            },
            e => e,
        })?;
        check_positive("input_weight", &cfg.input_weight, n, false)?;
        check_positive("torque_limit", &cfg.torque_limit, n, false)?;
        check_state_limits(&cfg.position_limit, &cfg.velocity_limit, &cfg.soft, n)?;
        let rate = TorqueRate::new(cfg.torque_rate.as_deref(), cfg.sample_time, n)?;
        cfg.budget.check()?;

        let (nh, dt) = (cfg.horizon, cfg.sample_time);
        let w = &cfg.state_weight;
        let maps: Vec<JointMaps> = (0..n)
            .map(|j| {
                let qw = [w[j], w[n + j], w[2 * n + j], w[3 * n + j]];
                let p = cfg
                    .terminal_cost
                    .then(|| terminal_weight(cfg.g_bar[j], dt, qw, cfg.input_weight[j]))
                    .transpose()?;
                Ok(JointMaps::new(cfg.g_bar[j], dt, nh, Vector4::from(qw), cfg.input_weight[j], p.as_ref()))
            })
            .collect::<ControlResult<_>>()?;
        let blocks = if cfg.split_joints {
            (0..n).map(|j| Block::new(vec![j], format!("impc_joint{j}"), &maps, &cfg)).collect()
        } else {
            Block::new((0..n).collect(), "impc".into(), &maps, &cfg).map(|b| vec![b])
        }?;
        Ok(Self {
            n,
            horizon: nh,
            dt,
            g_bar: cfg.g_bar,
            r: cfg.input_weight,
            limit: cfg.torque_limit,
            pos: cfg.position_limit,
            vel: cfg.velocity_limit,
            maps,
            blocks,
            z0: vec![Vector4::zeros(); n],
            q_ref: DMatrix::zeros(n, nh + 2),
            v_ref: DMatrix::zeros(n, nh + 2),
            fixed: vec![Vector4::zeros(); nh],
            f_joint: vec![0.0; nh],
            plan: DVector::zeros(n * nh),
            plan_age: vec![0; n],
            have_plan: vec![false; n],
            prev: (vec![0.0; n], vec![0.0; n]),
            prev_ref: (vec![0.0; n], vec![0.0; n]),
            have_prev: false,
            tau: DVector::zeros(n),
            preview_missing: 0,
            softened_steps: 0,
            fallback_steps: 0,
            rate,
            rate_clamped: false,
            budget: cfg.budget,
            per_qp: cfg.qp.max_iterations,
            budget_fallback_steps: 0,
            margin: cfg.tde_margin.map(|m| crate::predictive::margin::TdeMargin::new(m, n)).transpose()?,
            qdd0: vec![0.0; n],
        })
    }

    /// Steps since reset in which the budget ran out before some joint's QP finished (those
    /// joints used their last plan shifted by one step).
    pub fn budget_fallback_steps(&self) -> usize {
        self.budget_fallback_steps
    }

    /// Replace the budget per step (e.g. when the loop's period changes); checked as in `new`.
    /// The diagnostics' names follow: `budget_fallback` is there only while a budget is set.
    pub fn set_budget(&mut self, budget: Budget) -> ControlResult<()> {
        budget.check()?;
        self.budget = budget;
        Ok(())
    }

    /// The budget per step.
    pub fn budget(&self) -> Budget {
        self.budget
    }

    /// Prediction horizon N.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// What happened to the QPs in the last step: the worst over the blocks.
    pub fn mode(&self) -> QpMode {
        self.blocks.iter().map(|b| b.mode).max_by_key(|m| *m as u8).unwrap_or(QpMode::Hard)
    }

    /// Steps since reset in which some state constraint had to be softened.
    pub fn softened_steps(&self) -> usize {
        self.softened_steps
    }

    /// Steps since reset in which some joint got no solved QP and used its last plan.
    pub fn fallback_steps(&self) -> usize {
        self.fallback_steps
    }

    /// The torque plan U of the last solved QPs (time-major, N·n).
    pub fn plan(&self) -> &DVector<f64> {
        &self.plan
    }

    /// Fill the reference buffers from the sample and its preview (constant-acceleration
    /// extrapolation past the end of the preview).
    fn load_reference(&mut self, reference: &ReferenceSample) -> ControlResult<()> {
        let (n, nh, dt) = (self.n, self.horizon, self.dt);
        let now = checked_joint(reference, n).map_or_else(|| joint_target(reference, n, "impc"), Ok)?;
        for j in 0..n {
            self.q_ref[(j, 1)] = now.q[j];
            self.v_ref[(j, 1)] = now.v[j];
        }
        let mut last = (now, 0usize);
        self.preview_missing = 0;
        for i in 1..=nh {
            if let Some(p) = reference.preview.get(i - 1) {
                let t =
                    checked_joint(p, n).map_or_else(|| joint_target(p, n, "impc"), Ok).map_err(
                        |e| match e {
                            ControlError::Input { reason, .. } => {
                                ControlError::Input { field: "reference.preview", reason }
                            }
                            e => e,
                        },
                    )?;
                // Column i + 1 of the (joint, step) buffers is contiguous.
                let col = (i + 1) * n..(i + 2) * n;
                self.q_ref.as_mut_slice()[col.clone()].copy_from_slice(t.q.as_slice());
                self.v_ref.as_mut_slice()[col].copy_from_slice(t.v.as_slice());
                last = (t, i);
            } else {
                self.preview_missing += 1;
                let h = (i - last.1) as f64 * dt;
                for j in 0..n {
                    let t = last.0;
                    self.q_ref[(j, i + 1)] = t.q[j] + h * t.v[j] + 0.5 * h * h * t.a[j];
                    self.v_ref[(j, i + 1)] = t.v[j] + h * t.a[j];
                }
            }
        }
        // x_ref(k−1): the last step's reference, or extrapolated back at the first step.
        for j in 0..n {
            let (q, v) = if self.have_prev {
                (self.prev_ref.0[j], self.prev_ref.1[j])
            } else {
                (now.q[j] - dt * now.v[j], now.v[j] - dt * now.a[j])
            };
            self.q_ref[(j, 0)] = q;
            self.v_ref[(j, 0)] = v;
        }
        Ok(())
    }

    /// f and the row bounds of every block from z₀, τ₀ and the reference, O(N) per joint
    /// ([`JointMaps::predict`], [`JointMaps::state_gradient`]); [`Impc::form_condensed`] is the
    /// same from the condensed maps.
    fn form(&mut self, tau_prev: &DVector<f64>) {
        for bi in 0..self.blocks.len() {
            for b in 0..self.blocks[bi].joints.len() {
                let j = self.blocks[bi].joints[b];
                let (mp, tp) = (&self.maps[j], tau_prev[j]);
                mp.predict(&self.z0[j], tp, &mut self.fixed);
                let (q_ref, v_ref, n) = (self.q_ref.as_slice(), self.v_ref.as_slice(), self.n);
                let z_ref = |i: usize| {
                    let (now, before) = ((i + 1) * n + j, i * n + j);
                    Vector4::new(q_ref[now], v_ref[now], q_ref[before], v_ref[before])
                };
                mp.state_gradient(&self.fixed, z_ref, &mut self.f_joint);
                self.add_input_term(j, tp);
                self.scatter(bi, b, j);
            }
        }
    }

    /// The R part of f for joint j: 2r(Dᵀy)_k with y_k = −Δû_ref,k of (3.6), and −2rτ₀ in f₀.
    fn add_input_term(&mut self, j: usize, tau_prev: f64) {
        let (nh, n) = (self.horizon, self.n);
        let gt = self.g_bar[j] * self.dt;
        let r2 = 2.0 * self.r[j];
        // (3.6): Δû_ref(k+i) = B†(X_ref(k+i+1) − A X_ref(k+i)) = Δ²q̇_ref / (ḡT_s).
        let v = self.v_ref.as_slice();
        let du = |i: usize| (v[(i + 2) * n + j] - 2.0 * v[(i + 1) * n + j] + v[i * n + j]) / gt;
        let mut next = du(0);
        for k in 0..nh {
            let cur = next;
            self.f_joint[k] -= r2 * cur;
            if k + 1 < nh {
                next = du(k + 1);
                self.f_joint[k] += r2 * next;
            }
        }
        self.f_joint[0] -= r2 * tau_prev;
    }

    /// Joint j's f and row bounds (from `fixed`) into block `bi` as its b-th joint.
    fn scatter(&mut self, bi: usize, b: usize, j: usize) {
        let nh = self.horizon;
        let block = &mut self.blocks[bi];
        let m = block.joints.len();
        let n_vel = m * (nh - 1);
        let f = block.f.as_mut_slice();
        for (k, &v) in self.f_joint.iter().enumerate() {
            f[k * m + b] = v;
        }
        // Row bounds minus the fixed part of the predicted state: q̇ rows of i = 1 … N−1, then q
        // rows of i = 2 … N−1, this joint's every m-th.
        let width = self.pos[j].1 - self.pos[j].0;
        let dv = self.margin.as_ref().map_or(0.0, |mg| mg.velocity(j, self.dt, self.vel[j]));
        let dq = self.margin.as_ref().map_or(0.0, |mg| mg.position(j, self.dt, width));
        let (l, u) = (block.l.as_mut_slice(), block.u.as_mut_slice());
        let (vmax, (qlo, qhi)) = (self.vel[j], self.pos[j]);
        for i in 1..nh {
            let (fixed, row) = (&self.fixed[i], (i - 1) * m + b);
            (l[row], u[row]) = (-vmax - fixed[1] + dv, vmax - fixed[1] - dv);
            if i >= 2 {
                let row = n_vel + (i - 2) * m + b;
                (l[row], u[row]) = (qlo - fixed[0] + dq, qhi - fixed[0] - dq);
            }
        }
    }

    /// f and the row bounds as [`Impc::form`] gives them, from the condensed maps (O(N²) per
    /// joint): the formation before the O(N) one, kept to test it against.
    #[cfg(test)]
    fn form_condensed(&mut self, tau_prev: &DVector<f64>) {
        let nh = self.horizon;
        for block in self.blocks.iter_mut() {
            let m = block.joints.len();
            let n_vel = m * (nh - 1);
            for (b, &j) in block.joints.iter().enumerate() {
                let mp = &self.maps[j];
                let z0 = self.z0[j];
                let rho: Vec<f64> = (0..nh)
                    .map(|i| self.q_ref[(j, i + 1)])
                    .chain((0..nh).map(|i| self.v_ref[(j, i + 1)]))
                    .collect();
                let tp = tau_prev[j];
                let gt = self.g_bar[j] * self.dt;
                let r2 = 2.0 * self.r[j];
                let v_ref = &self.v_ref;
                let du = |i: usize| (v_ref[(j, i + 2)] - 2.0 * v_ref[(j, i + 1)] + v_ref[(j, i)]) / gt;
                for k in 0..nh {
                    let mut s = mp.ftau[k] * tp;
                    for col in 0..4 {
                        s += mp.fz[(k, col)] * z0[col];
                    }
                    for (col, r) in rho.iter().enumerate() {
                        s += mp.fref[(k, col)] * r;
                    }
                    s -= r2 * du(k);
                    if k + 1 < nh {
                        s += r2 * du(k + 1);
                    }
                    block.f[k * m + b] = s;
                }
                let width = self.pos[j].1 - self.pos[j].0;
                // Φᵢ = Aⁱ and A^{i−1}B by powers, as the condensed maps were built.
                let (a, _) = incremental_model(self.g_bar[j], self.dt);
                let (mut phi, mut a_b) = (Matrix4::identity(), Vector4::new(0.0, mp.gdt, 0.0, 0.0));
                for i in 1..nh {
                    phi = a * phi;
                    if i >= 2 {
                        a_b = a * a_b;
                    }
                    let fixed = phi * z0 - a_b * tp;
                    let row = (i - 1) * m + b;
                    let dv = self.margin.as_ref().map_or(0.0, |mg| mg.velocity(j, self.dt, self.vel[j]));
                    block.l[row] = -self.vel[j] - fixed[1] + dv;
                    block.u[row] = self.vel[j] - fixed[1] - dv;
                    if i >= 2 {
                        let row = n_vel + (i - 2) * m + b;
                        let dq = self.margin.as_ref().map_or(0.0, |mg| mg.position(j, self.dt, width));
                        block.l[row] = self.pos[j].0 - fixed[0] + dq;
                        block.u[row] = self.pos[j].1 - fixed[0] - dq;
                    }
                }
            }
        }
    }
}

impl Controller for Impc {
    fn name(&self) -> &str {
        "impc"
    }

    fn nv(&self) -> usize {
        self.n
    }

    fn reset(&mut self) {
        for b in self.blocks.iter_mut() {
            b.reset();
        }
        if let Some(m) = self.margin.as_mut() {
            m.reset();
        }
        self.plan.fill(0.0);
        self.plan_age.fill(0);
        self.have_plan.fill(false);
        self.have_prev = false;
        self.tau.fill(0.0);
        self.preview_missing = 0;
        self.softened_steps = 0;
        self.fallback_steps = 0;
        self.rate.reset();
        self.rate_clamped = false;
        self.budget_fallback_steps = 0;
    }

    fn preview(&self) -> usize {
        self.horizon
    }

    /// One OCP (3.10); applies u(k) = u(k−1) + Δu*_{k|k}.
    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let (n, nh) = (self.n, self.horizon);
        meas.check(n)?;
        self.load_reference(reference)?;
        // X(k) = (x(k), x(k−1)): the last measurement, or reconstructed at the first step.
        for j in 0..n {
            let (qp, vp) = if self.have_prev {
                (self.prev.0[j], self.prev.1[j])
            } else {
                (meas.q[j] - self.dt * meas.v[j], meas.v[j] - self.dt * meas.a[j])
            };
            self.z0[j] = Vector4::new(meas.q[j], meas.v[j], qp, vp);
            self.qdd0[j] = (meas.v[j] - vp) / self.dt;
        }
        if let Some(m) = self.margin.as_mut() {
            m.observe(&self.qdd0, meas.tau_prev.as_slice(), &self.g_bar);
        }
        self.form(&meas.tau_prev);
        if self.rate.is_on() {
            // The first move's bounds: the torque limits ∩ the last command ± τ̇_max·T_s.
            for block in self.blocks.iter_mut() {
                for (b, &j) in block.joints.iter().enumerate() {
                    let (lo, hi) = self.rate.window(j, self.limit[j], &meas.tau_prev);
                    (block.lb[b], block.ub[b]) = (lo, hi);
                    (block.lb_soft[b], block.ub_soft[b]) = (lo, hi);
                }
            }
        }
        let mut budget = StepBudget::start(&self.budget, self.per_qp);
        let (mut softened, mut fallback, mut over_budget) = (false, false, false);
        for block in self.blocks.iter_mut() {
            block.solve(&mut budget);
            over_budget |= block.budget_stop;
            let m = block.joints.len();
            for (b, &j) in block.joints.iter().enumerate() {
                if block.mode == QpMode::Fallback {
                    self.plan_age[j] += 1;
                    continue;
                }
                let x = block.solution().as_slice();
                let plan = self.plan.as_mut_slice()[j..].iter_mut().step_by(n);
                for (p, &xi) in plan.zip(x[b..].iter().step_by(m)).take(nh) {
                    *p = xi;
                }
                self.plan_age[j] = 0;
                self.have_plan[j] = true;
            }
            softened |= block.mode == QpMode::Softened;
            fallback |= block.mode == QpMode::Fallback;
        }
        self.softened_steps += softened as usize;
        self.fallback_steps += fallback as usize;
        self.budget_fallback_steps += over_budget as usize;
        for j in 0..n {
            let idx = self.plan_age[j].min(nh - 1);
            let t = if self.have_plan[j] { self.plan[idx * n + j] } else { meas.tau_prev[j] };
            let t = if t.is_finite() { t } else { 0.0 };
            self.tau[j] = t.clamp(-self.limit[j], self.limit[j]);
        }
        // The plan satisfies the rate bounds up to the solver's tolerance; a fallback's shifted
        // plan was made relative to an earlier command. Either way the command stays within them.
        let moved = self.rate.limit(&mut self.tau, &self.limit, &meas.tau_prev);
        self.rate_clamped = moved > 1e-9;
        self.prev.0.copy_from_slice(meas.q.as_slice());
        self.prev.1.copy_from_slice(meas.v.as_slice());
        for j in 0..n {
            self.prev_ref.0[j] = self.q_ref[(j, 1)];
            self.prev_ref.1[j] = self.v_ref[(j, 1)];
        }
        self.have_prev = true;
        if let Some(m) = self.margin.as_mut() {
            m.commanded(self.tau.as_slice());
        }
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["qp_mode", "qp_iterations", "qp_active", "qp_slack", "preview_missing"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        if self.rate.is_on() {
            v.push("rate_clamped".into());
        }
        if self.budget.is_set() {
            v.push("budget_fallback".into());
        }
        v
    }

    /// `qp_mode`: 0 hard, 1 softened, 2 fallback (worst block); iterations and active
    /// constraints summed over the blocks; the largest slack; with a torque-rate limit
    /// `rate_clamped` (1 when the final clamp moved the command by more than 1e-9 N·m: never for a
    /// solved plan); with a budget `budget_fallback`, how many joints' QPs (blocks) the budget
    /// stopped, which used their last plan shifted by one step.
    fn diagnostics(&self, out: &mut [f64]) {
        out[0] = self.mode() as u8 as f64;
        out[1] = self.blocks.iter().map(|b| b.iterations).sum::<usize>() as f64;
        out[2] = self.blocks.iter().map(|b| b.active).sum::<usize>() as f64;
        out[3] = self.blocks.iter().map(|b| b.slack).fold(0.0, f64::max);
        out[4] = self.preview_missing as f64;
        let mut k = 5;
        if self.rate.is_on() {
            out[k] = f64::from(u8::from(self.rate_clamped));
            k += 1;
        }
        if self.budget.is_set() {
            out[k] = self.blocks.iter().filter(|b| b.budget_stop).count() as f64;
        }
    }

    /// The QPs started in the last step (a block the budget left no work for is not visited).
    fn visit_qps(&self, visit: &mut dyn FnMut(&QpSnapshot<'_>)) {
        for b in self.blocks.iter().filter(|b| b.attempted) {
            visit(&QpSnapshot {
                name: &b.name,
                constant_matrices: true,
                h: &b.h,
                f: &b.f,
                a_eq: &b.a_eq,
                b_eq: &b.b_eq,
                c: &b.c,
                l: &b.l,
                u: &b.u,
                lb: &b.lb,
                ub: &b.ub,
                x: &b.x,
                status: b.status,
                iterations: b.hard_iterations,
            });
            if let Some(status) = b.soft_status {
                visit(&QpSnapshot {
                    name: &b.soft_name,
                    constant_matrices: true,
                    h: &b.h_soft,
                    f: &b.f_soft,
                    a_eq: &b.a_eq_soft,
                    b_eq: &b.b_eq,
                    c: &b.c_soft,
                    l: &b.l_soft,
                    u: &b.u_soft,
                    lb: &b.lb_soft,
                    ub: &b.ub_soft,
                    x: b.soft_solver.x(),
                    status,
                    iterations: b.soft_solver.iterations(),
                });
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // (joint, step) indices mirror the equations
mod tests {
    use super::*;
    use crate::JointTarget;

    const TS: f64 = 1e-3;

    /// Scenario 1 of Table 3.1: 2 rad, 2 rad/s, 4 N·m.
    fn config() -> ImpcConfig {
        ImpcConfig::dissertation(TS, vec![4.0; 3], vec![(-2.0, 2.0); 3], vec![2.0; 3])
    }

    fn target(t: f64) -> JointTarget {
        let mut j = JointTarget::zeros(3);
        for i in 0..3 {
            let w = 2.0 * std::f64::consts::PI / 5.0;
            let a = [0.5, 0.2, 0.8][i];
            j.q[i] = a * (w * t).sin() + [0.0, 0.0, 0.6][i];
            j.v[i] = a * w * (w * t).cos();
            j.a[i] = -a * w * w * (w * t).sin();
        }
        j
    }

    fn reference(t: f64, preview: usize) -> ReferenceSample {
        let mut r = ReferenceSample::joint(t, target(t));
        r.preview = (1..=preview).map(|i| ReferenceSample::joint(t, target(t + i as f64 * TS))).collect();
        r
    }

    fn measurement(q: [f64; 3], v: [f64; 3], tau: [f64; 3]) -> Measurement {
        let mut m = Measurement::zeros(3);
        m.q.copy_from_slice(&q);
        m.v.copy_from_slice(&v);
        m.a.copy_from_slice(&[0.3, -0.2, 0.5]);
        m.tau_prev.copy_from_slice(&tau);
        m
    }

    /// J_N of (3.9a) by simulating (3.5) forward, from the controller's own X(k) and reference
    /// buffers (filled by a step), for a torque sequence `u` (time-major).
    fn cost_direct(c: &Impc, tau_prev: &[f64], u: &[f64]) -> (f64, Vec<Vec<Vector4<f64>>>) {
        let (n, nh, dt) = (c.n, c.horizon, c.dt);
        let (w, r) = (ImpcConfig::block_weights(&[500.0, 10.0, 50.0, 1.0], n), &c.r);
        let mut j_total = 0.0;
        let mut states = vec![];
        for j in 0..n {
            let mut z = c.z0[j];
            let mut traj = vec![z];
            let mut u_prev = tau_prev[j];
            for i in 0..nh {
                let zr =
                    Vector4::new(c.q_ref[(j, i + 1)], c.v_ref[(j, i + 1)], c.q_ref[(j, i)], c.v_ref[(j, i)]);
                let e = z - zr;
                let qd = Vector4::new(w[j], w[n + j], w[2 * n + j], w[3 * n + j]);
                j_total += e.component_mul(&e).dot(&qd);
                let du = u[i * n + j] - u_prev;
                // (3.6), written out from B† and A.
                let du_ref =
                    (c.v_ref[(j, i + 2)] - (2.0 * c.v_ref[(j, i + 1)] - c.v_ref[(j, i)])) / (c.g_bar[j] * dt);
                j_total += r[j] * (du - du_ref).powi(2);
                // (3.2)
                z = Vector4::new(z[0] + dt * z[1], 2.0 * z[1] - z[3] + c.g_bar[j] * dt * du, z[0], z[1]);
                traj.push(z);
                u_prev = u[i * n + j];
            }
            states.push(traj);
        }
        (j_total, states)
    }

    fn qp_objective(b: &Block, u: &DVector<f64>) -> f64 {
        0.5 * (u.transpose() * &b.h * u)[0] + b.f.dot(u)
    }

    fn dense() -> ImpcConfig {
        ImpcConfig { split_joints: false, ..config() }
    }

    #[test]
    fn condensed_qp_is_the_ocp_of_3_9() {
        let mut c = Impc::new(dense()).unwrap();
        let tau = [0.5, -0.3, 1.2];
        let m = measurement([0.1, -0.05, 0.7], [0.4, 0.1, -0.6], tau);
        c.step(&m, &reference(0.3, 15)).unwrap();
        let nx = 45;
        let u1 = DVector::from_fn(nx, |i, _| (0.37 * i as f64).sin() * 3.0);
        let u2 = DVector::from_fn(nx, |i, _| (1.1 * i as f64 + 0.2).cos() * 2.0);
        let (j1, s1) = cost_direct(&c, &tau, u1.as_slice());
        let (j2, _) = cost_direct(&c, &tau, u2.as_slice());
        let blk = &c.blocks[0];
        let (q1, q2) = (qp_objective(blk, &u1), qp_objective(blk, &u2));
        // Same function up to a constant.
        assert!(((j1 - j2) - (q1 - q2)).abs() <= 1e-8 * (j1.abs() + j2.abs()), "{j1} {j2} {q1} {q2}");
        // State rows: C·U + fixed part = the simulated q̇ (i = 1 … N−1) and q (i = 2 … N−1).
        let cu = &blk.c * &u1;
        for j in 0..3 {
            for i in 1..15 {
                let row = (i - 1) * 3 + j;
                let fixed = c.vel[j] - blk.u[row];
                assert!((cu[row] + fixed - s1[j][i][1]).abs() < 1e-9, "v j{j} i{i}");
                if i >= 2 {
                    let row = 42 + (i - 2) * 3 + j;
                    let fixed = c.pos[j].1 - blk.u[row];
                    assert!((cu[row] + fixed - s1[j][i][0]).abs() < 1e-12, "q j{j} i{i}");
                }
            }
        }
        // The solved plan minimizes J: no perturbation inside the (inactive) limits lowers it.
        assert_eq!(c.mode(), QpMode::Hard);
        let (j_opt, _) = cost_direct(&c, &tau, c.plan().as_slice());
        for k in 0..nx {
            for d in [-1e-3, 1e-3] {
                let mut p = c.plan().clone();
                p[k] += d;
                if p[k].abs() <= 4.0 {
                    assert!(cost_direct(&c, &tau, p.as_slice()).0 >= j_opt - 1e-12);
                }
            }
        }
    }

    #[test]
    fn with_no_limit_active_the_step_is_the_unconstrained_law() {
        let cfg = config();
        let laws: Vec<UnconstrainedLaw> = (0..3)
            .map(|j| {
                let w = &cfg.state_weight;
                unconstrained_law(cfg.g_bar[j], TS, 15, [w[j], w[3 + j], w[6 + j], w[9 + j]], 5.0).unwrap()
            })
            .collect();
        let mut c = Impc::new(cfg).unwrap();
        for k in 0..50 {
            let t = 0.3 + k as f64 * TS;
            // Near the reference (2e-3 rad, 0.02 rad/s off), so that no limit binds.
            let (tgt, tau) = (target(t), [0.5 + 0.01 * k as f64, -0.3, 1.2]);
            let q = [tgt.q[0] + 2e-3, tgt.q[1] - 1e-3, tgt.q[2] + 1e-3];
            let v = [tgt.v[0] - 0.02, tgt.v[1] + 0.01, tgt.v[2]];
            let m = measurement(q, v, tau);
            let out = c.step(&m, &reference(t, 15)).unwrap().clone();
            assert_eq!(c.mode(), QpMode::Hard);
            for j in 0..3 {
                assert_eq!(c.blocks[j].active, 0, "step {k}: no limit active");
                let rho: Vec<f64> = (0..15)
                    .map(|i| c.q_ref[(j, i + 1)])
                    .chain((0..15).map(|i| c.v_ref[(j, i + 1)]))
                    .collect();
                let du: Vec<f64> = (0..15)
                    .map(|i| {
                        (c.v_ref[(j, i + 2)] - 2.0 * c.v_ref[(j, i + 1)] + c.v_ref[(j, i)])
                            / (c.g_bar[j] * TS)
                    })
                    .collect();
                let want = laws[j].previous_input_gain * tau[j] + laws[j].increment(&c.z0[j], &rho, &du);
                assert!((out[j] - want).abs() < 1e-9, "step {k} joint {j}: {} vs {want}", out[j]);
            }
        }
    }

    #[test]
    fn soft_problem_has_the_hard_solution_when_feasible() {
        // Scenario 3 (1.1 rad on every joint), joint 3 running into its limit: constraints active.
        let mut cfg = config();
        cfg.position_limit = vec![(-1.1, 1.1); 3];
        let mut c = Impc::new(ImpcConfig { split_joints: false, ..cfg }).unwrap();
        let m = measurement([0.1, 0.0, 1.095], [0.3, 0.1, 1.5], [0.2, 0.1, 0.5]);
        let mut r = reference(0.0, 15);
        r.joint.as_mut().unwrap().q[2] = 1.3;
        for p in r.preview.iter_mut() {
            p.joint.as_mut().unwrap().q[2] = 1.3;
        }
        c.step(&m, &r).unwrap();
        assert_eq!(c.mode(), QpMode::Hard);
        let blk = &mut c.blocks[0];
        assert!(blk.solver.active_set().iter().any(|a| matches!(a, tdectl_qp::Active::Row(..))));
        let hard = blk.solver.x().clone();
        assert_eq!(blk.solve_soft(), Status::Solved);
        let x = blk.soft_solver.x();
        assert!(x.rows(45, 6).amax() < 1e-9, "slack {}", x.rows(45, 6));
        let d = (x.rows(0, 45) - &hard).amax();
        assert!(d < 1e-6, "{d}");
    }

    #[test]
    fn a_start_beyond_a_limit_is_softened_and_torque_stays_within_limits() {
        let mut cfg = config();
        cfg.position_limit = vec![(-1.1, 1.1); 3];
        let mut c = Impc::new(cfg).unwrap();
        // Already 0.05 rad past the limit and moving out at 1.5 rad/s.
        let m = measurement([0.0, 0.0, 1.15], [0.0, 0.0, 1.5], [0.0, 0.0, 0.0]);
        let tau = c.step(&m, &reference(0.0, 15)).unwrap().clone();
        assert_eq!(c.mode(), QpMode::Softened);
        assert!(c.diagnostics_vec()[3] > 0.0, "slack reported");
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= 4.0), "{tau}");
        assert!(tau[2] < -3.9, "brakes joint 3 as hard as allowed: {tau}");
        assert_eq!(c.softened_steps(), 1);
    }

    #[test]
    fn an_iteration_cap_falls_back_to_the_last_plan_within_limits() {
        let mut cfg = config();
        cfg.position_limit = vec![(-1.1, 1.1); 3];
        let mut c = Impc::new(cfg.clone()).unwrap();
        let m = measurement([0.0, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]);
        c.step(&m, &reference(0.0, 15)).unwrap();
        let plan = c.plan().clone();
        // Same controller, cap of one iteration, a state that needs many.
        cfg.qp.max_iterations = 1;
        let mut capped = Impc::new(cfg).unwrap();
        capped.step(&m, &reference(0.0, 15)).unwrap();
        capped.plan.copy_from(&plan);
        capped.have_plan.fill(true);
        let hard = measurement([0.0, 0.0, 1.09], [2.0, -1.9, 1.9], [3.9, -3.9, 3.9]);
        let tau = capped.step(&hard, &reference(0.001, 15)).unwrap().clone();
        assert_eq!(capped.mode(), QpMode::Fallback);
        for j in 0..3 {
            assert_eq!(tau[j], plan[3 + j].clamp(-4.0, 4.0), "the plan's next input");
        }
        assert_eq!(capped.fallback_steps(), 1);
    }

    #[test]
    fn one_qp_per_joint_gives_the_dense_qp_torques() {
        // Scenario 5 limits, a state that activates position, velocity and torque constraints.
        let mut cfg = config();
        cfg.position_limit = vec![(-1.1, 1.1); 3];
        cfg.torque_limit = vec![2.0; 3];
        let mut split = Impc::new(cfg.clone()).unwrap();
        let mut one = Impc::new(ImpcConfig { split_joints: false, ..cfg }).unwrap();
        assert_eq!((split.blocks.len(), one.blocks.len()), (3, 1));
        let mut active = 0;
        for k in 0..300 {
            let t = k as f64 * TS;
            let q = [0.5 * t.sin(), -0.2 + 0.1 * t, 1.07 + 0.02 * (9.0 * t).sin()];
            let v = [1.5 * t.cos(), 0.3, 1.8 * (9.0 * t).cos()];
            let m = measurement(q, v, [1.9 * (3.0 * t).sin(), -0.5, 1.0]);
            let a = split.step(&m, &reference(t, 15)).unwrap().clone();
            let b = one.step(&m, &reference(t, 15)).unwrap().clone();
            assert_eq!(split.mode(), one.mode(), "step {k}");
            assert!((&a - &b).amax() < 1e-7, "step {k}: {a} vs {b}");
            active += one.blocks[0].active;
        }
        assert!(active > 300, "constraints were active ({active})");
    }

    /// The O(N) formation of f and the row bounds against the condensed maps' O(N²) one, and the
    /// plans solved from each and by the solver alone (no unconstrained check first), on a moving
    /// problem with active limits: split and dense, with and without the terminal cost.
    #[test]
    fn the_linear_time_formation_is_the_condensed_one() {
        let mut cfg = config();
        cfg.position_limit = vec![(-1.1, 1.1); 3];
        cfg.torque_limit = vec![2.0; 3];
        let (mut active, mut unconstrained) = (0, 0);
        for (split, terminal) in [(true, false), (false, false), (true, true), (false, true)] {
            let mut c = Impc::new(ImpcConfig { split_joints: split, terminal_cost: terminal, ..cfg.clone() })
                .unwrap();
            for k in 0..300 {
                let t = k as f64 * TS;
                let q = [0.5 * t.sin(), -0.2 + 0.1 * t, 1.07 + 0.02 * (9.0 * t).sin()];
                let v = [1.5 * t.cos(), 0.3, 1.8 * (9.0 * t).cos()];
                let m = measurement(q, v, [1.9 * (3.0 * t).sin(), -0.5, 1.0]);
                c.step(&m, &reference(t, 15)).unwrap();
                let fast: Vec<(DVector<f64>, DVector<f64>, DVector<f64>)> =
                    c.blocks.iter().map(|b| (b.f.clone(), b.l.clone(), b.u.clone())).collect();
                let plans: Vec<DVector<f64>> = c.blocks.iter().map(|b| b.solution().clone()).collect();
                c.form_condensed(&m.tau_prev);
                for (bi, (f, l, u)) in fast.iter().enumerate() {
                    let b = &c.blocks[bi];
                    let scale = 1.0 + b.f.amax();
                    assert!((f - &b.f).amax() <= 1e-10 * scale, "step {k} f {}", (f - &b.f).amax());
                    assert!((l - &b.l).amax() <= 1e-10 && (u - &b.u).amax() <= 1e-10, "step {k} bounds");
                }
                // C·x by the prediction is C·x.
                for b in c.blocks.iter_mut() {
                    b.row_values();
                    let cx = &b.c * &b.x;
                    let d = cx.iter().zip(&b.cx).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
                    assert!(d <= 1e-12 * (1.0 + cx.amax()), "step {k}: C·x {d}");
                }
                // The same QPs: solved again from the condensed data, the same plans to 1e-8.
                let mut budget = StepBudget::start(&Budget::default(), 500);
                for (bi, plan) in plans.iter().enumerate() {
                    let mut b = c.blocks[bi].clone();
                    let mode = b.mode;
                    b.solve(&mut budget);
                    assert_eq!(b.mode, mode, "step {k}");
                    assert!(
                        (b.solution() - plan).amax() <= 1e-8,
                        "step {k}: {}",
                        (b.solution() - plan).amax()
                    );
                    active += b.active;
                    // And by the solver itself, bypassing the unconstrained check.
                    if mode == QpMode::Hard {
                        unconstrained += usize::from(b.solver.warm_start_len() == 0 && b.active == 0);
                        let st = b.solver.solve_with_bounds(&b.f, &b.b_eq, &b.l, &b.u, &b.lb, &b.ub);
                        assert_eq!(st, Status::Solved, "step {k}");
                        let d = (b.solver.x() - plan).amax();
                        assert!(d <= 1e-8, "step {k}: solver {d}");
                    }
                }
            }
        }
        assert!(
            active > 1000 && unconstrained > 100,
            "limits active: {active}; none active: {unconstrained}"
        );
    }

    #[test]
    fn missing_preview_is_extrapolated_and_counted() {
        let mut full = Impc::new(config()).unwrap();
        let mut short = Impc::new(config()).unwrap();
        let m = measurement([0.0, 0.0, 0.6], [0.0, 0.0, 0.0], [0.0; 3]);
        let a = full.step(&m, &reference(1.0, 15)).unwrap().clone();
        let b = short.step(&m, &reference(1.0, 0)).unwrap().clone();
        assert_eq!(short.diagnostics_vec()[4], 15.0);
        assert_eq!(full.diagnostics_vec()[4], 0.0);
        // A sinusoid over 15 ms is nearly parabolic: close, not equal.
        assert!((&a - &b).amax() < 0.05 && a != b, "{a} {b}");
    }

    #[test]
    fn bad_parameters_and_inputs_are_named() {
        let err = |cfg: ImpcConfig| Impc::new(cfg).unwrap_err().to_string();
        let mut cfg = config();
        cfg.horizon = 0;
        assert!(err(cfg).contains("horizon = 0"));
        let mut cfg = config();
        cfg.state_weight[4] = 0.0;
        assert!(err(cfg).contains("state_weight[4] = 0"));
        let mut cfg = config();
        cfg.state_weight.pop();
        assert!(err(cfg).contains("state_weight"));
        let mut cfg = config();
        cfg.input_weight[1] = -5.0;
        assert!(err(cfg).contains("input_weight[1] = -5"));
        let mut cfg = config();
        cfg.g_bar[2] = 0.0;
        assert!(err(cfg).contains("g_bar[2] = 0"));
        let mut cfg = config();
        cfg.position_limit[1] = (1.0, -1.0);
        assert!(err(cfg).contains("position_limit[1] = (1, -1)"));
        let mut cfg = config();
        cfg.velocity_limit[0] = f64::NAN;
        assert!(err(cfg).contains("velocity_limit[0] = NaN"));
        let mut cfg = config();
        cfg.torque_limit = vec![4.0; 2];
        assert!(err(cfg).contains("torque_limit"));

        let mut c = Impc::new(config()).unwrap();
        let mut m = measurement([0.0; 3], [0.0; 3], [0.0; 3]);
        m.v[1] = f64::NAN;
        assert!(c.step(&m, &reference(0.0, 15)).unwrap_err().to_string().contains("measurement.v"));
        let m = measurement([0.0; 3], [0.0; 3], [0.0; 3]);
        let mut r = reference(0.0, 15);
        r.preview[3].joint.as_mut().unwrap().q = DVector::zeros(2);
        assert!(c.step(&m, &r).unwrap_err().to_string().contains("reference.preview"));
        let r = ReferenceSample::tasks(0.0, vec![]);
        assert!(c.step(&m, &r).is_err());
    }

    impl Impc {
        fn diagnostics_vec(&self) -> Vec<f64> {
            let mut d = vec![0.0; self.diagnostic_names().len()];
            self.diagnostics(&mut d);
            d
        }
    }
}
