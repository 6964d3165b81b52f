//! IBS — incremental backstepping on the TDE model (Sec. 2.2.2, (2.1)–(2.3)).
//!
//! x₂d = −k₁e₁ + q̇_ref (2.1), e₂ = q̇ − x₂d, v = −k₂e₂ + ẋ₂d, Δτ = ḡ⁻¹(v − q̈₀) (2.3), with
//! e₁ = q − q_ref. Written out (Remark 2) this is TDC:
//! τ = τ₀ + M̄(q̈_ref + K_D ė + K_P e − q̈₀), e = q_ref − q, K_P = k₁k₂, K_D = k₁ + k₂.
//! One implementation, two named configurations: [`IbsConfig`] (k₁, k₂) and [`TdcConfig`]
//! (K_P, K_D).

use crate::common::{check_positive, clamp_torque, joint_target};
use crate::error::ControlResult;
use crate::interface::{Controller, Measurement, ReferenceSample};
use crate::tde::{Tde, WithTdeModel};
use nalgebra::DVector;

/// IBS parameters (Sec. 2.4.1, steps S1–S2: ḡ = diag(14, 32, 80), k₁ = k₂ = 8).
#[derive(Clone, Debug, PartialEq)]
pub struct IbsConfig {
    /// ḡ = M̄⁻¹ per joint.
    pub g_bar: Vec<f64>,
    /// k₁ per joint (> 0).
    pub k1: Vec<f64>,
    /// k₂ per joint (> 0).
    pub k2: Vec<f64>,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
}

impl IbsConfig {
    /// The dissertation's planar3 values with the given torque limit.
    pub fn dissertation(torque_limit: Vec<f64>) -> Self {
        Self { g_bar: vec![14.0, 32.0, 80.0], k1: vec![8.0; 3], k2: vec![8.0; 3], torque_limit }
    }
}

/// TDC parameters: the same controller written with K_P and K_D (Remark 2; Sec. 3.4.1 uses
/// ω_n = 8, ζ = 1 → K_P = 64, K_D = 16).
#[derive(Clone, Debug, PartialEq)]
pub struct TdcConfig {
    /// ḡ = M̄⁻¹ per joint.
    pub g_bar: Vec<f64>,
    /// K_P per joint (> 0).
    pub kp: Vec<f64>,
    /// K_D per joint (> 0).
    pub kd: Vec<f64>,
    /// Torque limits, N·m.
    pub torque_limit: Vec<f64>,
}

/// The IBS/TDC controller.
#[derive(Clone, Debug)]
pub struct Ibs {
    name: &'static str,
    tde: Tde,
    kp: Vec<f64>,
    kd: Vec<f64>,
    limit: Vec<f64>,
    tau: DVector<f64>,
    /// Desired acceleration v of the previous period, for the TDE-error diagnostic.
    v_prev: DVector<f64>,
    /// TDE error estimate ε ≈ q̈₀ − v(k−1) of (2.4)–(2.5).
    tde_error: DVector<f64>,
    /// Whether the last command was clamped.
    clamped: bool,
}

impl Ibs {
    /// IBS from k₁, k₂.
    pub fn new(c: IbsConfig) -> ControlResult<Self> {
        let n = c.g_bar.len();
        check_positive("k1", &c.k1, n, false)?;
        check_positive("k2", &c.k2, n, false)?;
        let kp = c.k1.iter().zip(&c.k2).map(|(a, b)| a * b).collect();
        let kd = c.k1.iter().zip(&c.k2).map(|(a, b)| a + b).collect();
        Self::build("ibs", &c.g_bar, kp, kd, c.torque_limit)
    }

    /// TDC from K_P, K_D.
    pub fn tdc(c: TdcConfig) -> ControlResult<Self> {
        let n = c.g_bar.len();
        check_positive("kp", &c.kp, n, false)?;
        check_positive("kd", &c.kd, n, false)?;
        Self::build("tdc", &c.g_bar, c.kp, c.kd, c.torque_limit)
    }

    fn build(
        name: &'static str,
        g_bar: &[f64],
        kp: Vec<f64>,
        kd: Vec<f64>,
        limit: Vec<f64>,
    ) -> ControlResult<Self> {
        let tde = Tde::new(g_bar)?;
        let n = tde.nv();
        check_positive("torque_limit", &limit, n, false)?;
        let z = DVector::zeros(n);
        Ok(Self { name, tde, kp, kd, limit, tau: z.clone(), v_prev: z.clone(), tde_error: z, clamped: false })
    }

    /// The TDE part.
    pub fn tde(&self) -> &Tde {
        &self.tde
    }

    /// v = q̈_ref + K_D ė + K_P e for joint `i` (the pseudo control of (2.3)).
    #[inline]
    fn desired_acceleration(&self, i: usize, meas: &Measurement, q_ref: f64, v_ref: f64, a_ref: f64) -> f64 {
        a_ref + self.kd[i] * (v_ref - meas.v[i]) + self.kp[i] * (q_ref - meas.q[i])
    }

    /// k₁ + k₂ and k₁k₂ per joint.
    pub fn gains(&self) -> (&[f64], &[f64]) {
        (&self.kd, &self.kp)
    }
}

impl WithTdeModel for Ibs {
    fn with_tde_model(mut self, model: impl Into<crate::tde::TdeModel>) -> ControlResult<Self> {
        self.tde = self.tde.with_model(model)?;
        Ok(self)
    }
}

impl Controller for Ibs {
    fn name(&self) -> &str {
        self.name
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tde.reset();
        self.tau.fill(0.0);
        self.v_prev.fill(0.0);
        self.tde_error.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let t = joint_target(reference, n, self.name)?;
        for i in 0..n {
            let v = self.desired_acceleration(i, meas, t.q[i], t.v[i], t.a[i]);
            self.tde_error[i] = meas.a[i] - self.v_prev[i];
            self.v_prev[i] = v;
        }
        self.tde.realise(meas, &self.v_prev, &[], &mut self.tau)?;
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v: Vec<String> = (0..self.tau.len()).map(|i| format!("tde_error{i}")).collect();
        v.push("clamped".into());
        v
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let n = self.tau.len();
        out[..n].copy_from_slice(self.tde_error.as_slice());
        out[n] = f64::from(u8::from(self.clamped));
    }
}
