//! TDEOSF — the OSF with time-delay estimation, the model-free Ch. 4 baseline "\[145\] style"
//! (TDE-based operational-space control \[145\]–\[147\]; Sec. 4.1.1, 4.5).
//!
//! The bibliography is not available; this is the project's reading. The structure is OSF's
//! ([`crate::osf`], the same successive null-space projections, one implementation) with
//! - the inertia W = M̄, the constant diagonal of the TDE (Remark 23; Table 4.2's
//!   M̄ = diag(0.033, 0.033, 0.033) on planar3), in the prioritized Jacobians J_{i|p} = Jᵢ N_{i−1},
//!   the prioritized inertias Λ̄_{i|p} = (J_{i|p} M̄⁻¹ J_{i|p}ᵀ)⁻¹ and the M̄-weighted, dynamically
//!   consistent inverses J̄_{i|p} = M̄⁻¹ J_{i|p}ᵀ Λ̄_{i|p}, Nᵢ = N_{i−1} − J̄_{i|p} J_{i|p};
//! - the unknown dynamics by TDE (App. A, (A.4)–(A.7); for tasks (4.5)–(4.12)):
//!   Ĥ = τ₀ − M̄ q̈₀ (τ₀ the torque applied in the previous period, q̈₀ the measured acceleration,
//!   [`crate::tde::Tde`]);
//! - q̈_des = Σᵢ M̄⁻¹ J_{i|p}ᵀ Fᵢ (+ null-space damping), Fᵢ = Λ̄_{i|p}(ẍ_{i,ref} − J̇ᵢq̇ − Jᵢ q̈_{i−1}),
//!   ẍ_{i,ref} = ẍ_{i,d} − K_V ẋ̃ᵢ − K_P x̃ᵢ (4.3);
//! - τ = M̄ q̈_des + τ₀ − M̄ q̈₀, clamped to ±`torque_limit`.
//!
//! Singularity criterion and diagnostics as in [`crate::osf`] (with M̄ in place of M̂; the
//! criterion is invariant to the scale of W).

use crate::common::{check_positive, clamp_torque};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, ReferenceSample};
use crate::osf::{check_common, subscript, task_accelerations, Prioritized, DEFAULT_SINGULAR_TOLERANCE};
use crate::task::{TaskState, Tasks};
use crate::tde::{Tde, WithTdeModel};
use nalgebra::{DMatrix, DVector};

/// TDEOSF parameters.
#[derive(Clone, Debug)]
pub struct TdeosfConfig {
    /// The task hierarchy with K_P, K_V per task (Table 4.1 / 4.5).
    pub tasks: Tasks,
    /// M̄ diagonal, kg·m² per joint (> 0; Table 4.2: 0.033 on planar3).
    pub m_bar: Vec<f64>,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
    /// Relative eigenvalue floor of the singularity criterion (> 0, < 1; default 10⁻⁴).
    pub singular_tolerance: f64,
    /// Joint damping in the remaining null space, 1/s (≥ 0; default 10).
    pub null_damping: f64,
}

impl TdeosfConfig {
    /// Defaults: tolerance 10⁻⁴, null-space damping 10 1/s.
    pub fn new(tasks: Tasks, m_bar: Vec<f64>, torque_limit: Vec<f64>) -> Self {
        Self {
            tasks,
            m_bar,
            torque_limit,
            singular_tolerance: DEFAULT_SINGULAR_TOLERANCE,
            null_damping: 10.0,
        }
    }
}

/// The TDEOSF controller.
#[derive(Clone, Debug)]
pub struct Tdeosf {
    tde: Tde,
    tasks: Tasks,
    state: TaskState,
    prio: Prioritized,
    limit: Vec<f64>,
    xdd_ref: DVector<f64>,
    m_bar_inv: DMatrix<f64>,
    tau: DVector<f64>,
    singular_names: Vec<String>,
    clamped: bool,
}

impl Tdeosf {
    /// TDEOSF; checks every parameter.
    pub fn new(c: TdeosfConfig) -> ControlResult<Self> {
        let n = c.tasks.model().nv();
        check_positive("m_bar", &c.m_bar, n, false)?;
        check_common(&c.tasks, n, &c.torque_limit, c.singular_tolerance)?;
        check_positive("null_damping", &[c.null_damping], 1, true)?;
        let g_bar: Vec<f64> = c.m_bar.iter().map(|m| 1.0 / m).collect();
        let tde = Tde::new(&g_bar)?;
        let m_bar_inv = DMatrix::from_diagonal(&DVector::from_vec(g_bar));
        let singular_names = (1..=c.tasks.levels())
            .map(|i| {
                let s = subscript(i);
                format!("Λ̄{s}|p = (J{s}|p M̄⁻¹ J{s}|pᵀ)⁻¹")
            })
            .collect();
        Ok(Self {
            tde,
            state: c.tasks.state(),
            prio: Prioritized::new(&c.tasks, c.singular_tolerance, c.null_damping),
            xdd_ref: DVector::zeros(c.tasks.rows()),
            tasks: c.tasks,
            limit: c.torque_limit,
            m_bar_inv,
            tau: DVector::zeros(n),
            singular_names,
            clamped: false,
        })
    }
}

impl WithTdeModel for Tdeosf {
    fn with_tde_model(mut self, model: impl Into<crate::tde::TdeModel>) -> ControlResult<Self> {
        self.tde = self.tde.with_model(model)?;
        Ok(self)
    }
}

impl Controller for Tdeosf {
    fn name(&self) -> &str {
        "tdeosf"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tde.reset();
        self.tau.fill(0.0);
        self.clamped = false;
        self.prio.conditioning.fill(f64::NAN);
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        self.tasks.evaluate(meas.q.as_slice(), meas.v.as_slice(), reference, &mut self.state)?;
        task_accelerations(&self.tasks, &self.state, &mut self.xdd_ref);
        if let Err(l) = self.prio.solve(&self.state, &self.xdd_ref, &self.m_bar_inv, &meas.v) {
            return Err(ControlError::Singular { matrix: self.singular_names[l].clone(), time: meas.time });
        }
        // τ = τ₀ + M̄ (q̈_des − q̈₀).
        self.tde.realise(meas, &self.prio.qdd, &[], &mut self.tau)?;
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
