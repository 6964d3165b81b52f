//! ASMC / TSMC — time-delay control with an adaptive sliding-mode term, the Ch. 2 and Ch. 3
//! baseline of reference \[29\] (Baek et al.; Sec. 2.4.1 step S4, Sec. 3.4.1 Scenario 1).
//!
//! The bibliography is not available, so the law is the project's reading of the dissertation's
//! description of \[29\]:
//! - TDC part as in [`crate::ibs`]: τ = τ₀ + M̄(q̈_d + K_D ė + K_P e − q̈₀ + u_s), e = q_d − q.
//! - Integral sliding surface on the TDC error dynamics: s = ė + K_D e + K_P ∫e dt. With the
//!   TDE error ε, ë + K_D ė + K_P e = −u_s − ε, so ṡ = −u_s − ε.
//! - Switching term u_s = K̂ ⊙ sgn(s) (elementwise, sgn(0) = 0): s > 0 means e too large in the
//!   positive direction, and u_s then pushes q up, entering like K_P e; ṡ = −K̂ sgn(s) − ε drives
//!   s to zero once K̂ > |ε|.
//! - Adaptive gain per joint, the law of \[29\] (Baek, Jin and Han, "A New Adaptive Sliding-Mode
//!   Control Scheme for Application to Robot Manipulators", IEEE Trans. Ind. Electron. 2016 —
//!   identified from the dissertation's description: TDE plus pole placement, λ = 8, "ϕ
//!   corresponds to ϕᵢ/αᵢ in \[29\]"): outside the setting bound the gain grows in proportion to
//!   |s|, inside it falls in inverse proportion to |s| — "the derivatives of the adaptive gains are
//!   inversely proportional to the sliding variables" near the manifold, the shape of the
//!   dissertation's own (2.30):
//!   K̂̇ = (ϕ/α)·|s| for |s| > ε̄,  K̂̇ = −(ϕ/α) / max(|s|, ι) for |s| ≤ ε̄,
//!   with ι > 0 (default 10⁻⁵ rad/s) keeping the rate finite at s = 0. Only the ratio ϕ/α matters.
//!
//! Discretization (the controller runs at the sampling period `sample_time`, 1 kHz in the
//! dissertation): ∫e by the rectangle rule, ∫e(k) = ∫e(k−1) + T_s·e(k), so s(k) uses the current
//! error; K̂ by explicit Euler, u_s(k) uses K̂(k) and K̂(k+1) = max(k_min, K̂(k) + T_s·K̂̇(k)).
//! The floor `k_min` > 0 (default 10⁻³ rad/s²) keeps the gain positive, as \[29\] requires of an
//! adaptive gain; K̂(0) = `k0` (default k_min).
//!
//! Behaviour to know (planar3, `crates/sim/tests/baselines.rs`): with the 1.25×10⁻³ deg encoders
//! the backward-difference q̇ alone has ≈ 9×10⁻³ rad/s of noise, several times ε̄, so the
//! measured |s| is often outside the bound; the inverse-proportional decrease inside it pulls K̂
//! back to its floor within a few samples, so the gain stays bounded (peaks of a few rad/s² at
//! velocity reversals) instead of running away.

use crate::common::{check_positive, check_scalar, clamp_torque, joint_target, sgn};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, ReferenceSample};
use crate::tde::{Tde, WithTdeModel};
use nalgebra::DVector;

/// Default floor of the adaptive gain K̂, rad/s².
pub const DEFAULT_K_MIN: f64 = 1e-3;

/// Default ι of the gain's decrease inside the setting bound, rad/s.
pub const DEFAULT_IOTA: f64 = 1e-5;

/// ASMC/TSMC parameters. Units: K̂, u_s in rad/s² (an acceleration, scaled by M̄ into torque);
/// s and ε̄ in rad/s.
#[derive(Clone, Debug, PartialEq)]
pub struct AsmcConfig {
    /// Name for logs: `asmc` (Ch. 2) or `tsmc` (Ch. 3).
    pub name: String,
    /// ḡ = M̄⁻¹ per joint (Sec. 2.4.1 S1: diag(14, 32, 80)).
    pub g_bar: Vec<f64>,
    /// K_P per joint (S2: 64).
    pub kp: Vec<f64>,
    /// K_D per joint (S2: 16).
    pub kd: Vec<f64>,
    /// α per joint (S4: 50).
    pub alpha: Vec<f64>,
    /// ϕ per joint (S4: 2.5×10³ in Ch. 2; 2.5×10⁴ in Ch. 3).
    pub phi: Vec<f64>,
    /// Setting bound ε̄ per joint, rad/s (S3: [0.002, 0.001, 0.001]).
    pub setting_bound: Vec<f64>,
    /// Floor of K̂ (> 0), rad/s² (project's choice: 10⁻³).
    pub k_min: f64,
    /// ι > 0 of the decrease −(ϕ/α)/max(|s|, ι) inside the bound, rad/s (project's choice:
    /// 10⁻⁵; 10⁻⁴ and 10⁻³ give the same runs).
    pub iota: f64,
    /// K̂(0) per joint (≥ k_min), rad/s² (project's choice: k_min).
    pub k0: Vec<f64>,
    /// Sampling period T_s, s (1 ms).
    pub sample_time: f64,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
}

impl AsmcConfig {
    /// Chapter 2 ASMC on planar3 (Sec. 2.4.1, S1–S4): ḡ = diag(14, 32, 80), K_P = 64, K_D = 16,
    /// α = 50, ϕ = 2.5×10³, ε̄ = [0.002, 0.001, 0.001], T_s = 1 ms.
    pub fn chapter2(torque_limit: Vec<f64>) -> Self {
        Self {
            name: "asmc".into(),
            g_bar: vec![14.0, 32.0, 80.0],
            kp: vec![64.0; 3],
            kd: vec![16.0; 3],
            alpha: vec![50.0; 3],
            phi: vec![2.5e3; 3],
            setting_bound: vec![0.002, 0.001, 0.001],
            k_min: DEFAULT_K_MIN,
            iota: DEFAULT_IOTA,
            k0: vec![DEFAULT_K_MIN; 3],
            sample_time: 1e-3,
            torque_limit,
        }
    }

    /// Chapter 3 TSMC (Sec. 3.4.1, Scenario 1): as [`AsmcConfig::chapter2`] with ϕ = 2.5×10⁴,
    /// named `tsmc`.
    pub fn chapter3(torque_limit: Vec<f64>) -> Self {
        Self { name: "tsmc".into(), phi: vec![2.5e4; 3], ..Self::chapter2(torque_limit) }
    }
}

/// The ASMC/TSMC controller.
#[derive(Clone, Debug)]
pub struct Asmc {
    name: String,
    tde: Tde,
    kp: Vec<f64>,
    kd: Vec<f64>,
    /// ϕ/α per joint.
    rate: Vec<f64>,
    bound: Vec<f64>,
    k_min: f64,
    iota: f64,
    k0: Vec<f64>,
    dt: f64,
    limit: Vec<f64>,
    /// ∫e dt.
    integral: Vec<f64>,
    /// Sliding variable s of the last step.
    s: Vec<f64>,
    /// K̂ to be used at the next step.
    k_hat: Vec<f64>,
    /// The TDC acceleration with the switching term, v = q̈_ref + K_D ė + K_P e + K̂ sgn(s).
    v: DVector<f64>,
    tau: DVector<f64>,
    clamped: bool,
}

impl Asmc {
    /// Build; checks every parameter (dimensions from `g_bar`).
    pub fn new(c: AsmcConfig) -> ControlResult<Self> {
        if c.name.trim().is_empty() {
            return Err(ControlError::Parameter {
                field: "name".into(),
                value: format!("{:?}", c.name),
                reason: "must not be empty".into(),
            });
        }
        let tde = Tde::new(&c.g_bar)?;
        let n = tde.nv();
        check_positive("kp", &c.kp, n, false)?;
        check_positive("kd", &c.kd, n, false)?;
        check_positive("alpha", &c.alpha, n, false)?;
        check_positive("phi", &c.phi, n, false)?;
        check_positive("setting_bound", &c.setting_bound, n, false)?;
        check_scalar("k_min", c.k_min)?;
        check_scalar("iota", c.iota)?;
        check_positive("k0", &c.k0, n, false)?;
        if let Some(i) = c.k0.iter().position(|&k| k < c.k_min) {
            return Err(ControlError::Parameter {
                field: format!("k0[{i}]"),
                value: format!("{}", c.k0[i]),
                reason: format!("must be ≥ k_min = {}", c.k_min),
            });
        }
        check_scalar("sample_time", c.sample_time)?;
        check_positive("torque_limit", &c.torque_limit, n, false)?;
        let rate = c.phi.iter().zip(&c.alpha).map(|(p, a)| p / a).collect();
        Ok(Self {
            name: c.name,
            tde,
            kp: c.kp,
            kd: c.kd,
            rate,
            bound: c.setting_bound,
            k_min: c.k_min,
            iota: c.iota,
            k_hat: c.k0.clone(),
            k0: c.k0,
            dt: c.sample_time,
            limit: c.torque_limit,
            integral: vec![0.0; n],
            s: vec![0.0; n],
            v: DVector::zeros(n),
            tau: DVector::zeros(n),
            clamped: false,
        })
    }

    /// The sliding variables s of the last step, rad/s.
    pub fn sliding_variables(&self) -> &[f64] {
        &self.s
    }

    /// The adaptive switching gains K̂ (the values the next step will use), rad/s².
    pub fn switching_gains(&self) -> &[f64] {
        &self.k_hat
    }

    /// The setting bounds ε̄, rad/s.
    pub fn setting_bounds(&self) -> &[f64] {
        &self.bound
    }
}

impl WithTdeModel for Asmc {
    fn with_tde_model(mut self, model: impl Into<crate::tde::TdeModel>) -> ControlResult<Self> {
        self.tde = self.tde.with_model(model)?;
        Ok(self)
    }
}

impl Controller for Asmc {
    fn name(&self) -> &str {
        &self.name
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tde.reset();
        self.integral.fill(0.0);
        self.s.fill(0.0);
        self.k_hat.copy_from_slice(&self.k0);
        self.tau.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let t = joint_target(reference, n, &self.name)?;
        for i in 0..n {
            let e = t.q[i] - meas.q[i];
            let de = t.v[i] - meas.v[i];
            self.integral[i] += self.dt * e;
            let s = de + self.kd[i] * e + self.kp[i] * self.integral[i];
            let k = self.k_hat[i];
            let u_s = k * sgn(s);
            self.v[i] = t.a[i] + self.kd[i] * de + self.kp[i] * e + u_s;
            let k_dot = if s.abs() > self.bound[i] {
                self.rate[i] * s.abs()
            } else {
                -self.rate[i] / s.abs().max(self.iota)
            };
            self.k_hat[i] = (k + self.dt * k_dot).max(self.k_min);
            self.s[i] = s;
        }
        self.tde.realise(meas, &self.v, &[], &mut self.tau)?;
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let n = self.tau.len();
        let mut names: Vec<String> = (1..=n).map(|i| format!("s{i}")).collect();
        names.extend((1..=n).map(|i| format!("k_hat{i}")));
        names.push("clamped".into());
        names
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let n = self.tau.len();
        out[..n].copy_from_slice(&self.s);
        out[n..2 * n].copy_from_slice(&self.k_hat);
        out[2 * n] = f64::from(u8::from(self.clamped));
    }
}
