//! An adaptive TDE inertia (not in the dissertation; ours, docs/beyond.md): the diagonal M̄ that
//! realises a TDE controller's increments, estimated online from the increments themselves.
//!
//! The TDE model says q̈(k) − q̈(k−1) = ḡ_true (τ₀(k) − τ₀(k−1)) per joint, τ₀(k) the torque of the
//! period that produced q̈(k), plus what the other joints' increments, friction and noise add.
//! Recursive least squares with forgetting λ estimates θᵢ ≈ ḡ_true,i on each joint from the
//! pairs (Δτ₀, Δq̈₀), updating only when |Δτ₀| exceeds an excitation threshold (below it Δq̈₀ is
//! the encoders' noise, Sec. 2.4). The realising inertia is M̄ᵢ = α/θᵢ — with α ∈ (0, 2) the
//! eigenvalue of M⁻¹M̄ the estimate aims at, ½ by default, the rule of the repository's M̄ for
//! robots without dissertation values — projected into [M̄₀/b, b·M̄₀] around the user's M̄₀ and
//! below the noise budget M̄ᵢ ≤ σ_τ,i/σ_q̈ (the torque noise M̄ q̈ noise implies).

use crate::error::{ControlError, ControlResult};

/// The estimator's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// Forgetting factor λ ∈ (0, 1] (0.999: about 1000 periods of memory).
    pub forgetting: f64,
    /// |Δτ₀| (filtered) below this is no excitation, N·m (0.005).
    pub excitation: f64,
    /// Pole p ∈ [0, 1) of the first-order low-pass filter y ← p·y + (1 − p)·x applied alike to
    /// Δτ₀ and Δq̈₀ before the regression (0.95: about 8 Hz at 1 kHz). It keeps the relation
    /// (a linear filter commutes with the gain) and removes the encoders' noise, which the TDE
    /// feeds back into Δτ₀ and would otherwise bias θ upwards (closed-loop identification).
    pub filter: f64,
    /// α: the eigenvalue of M⁻¹M̄ aimed at (0.5; in (0, 2)).
    pub target: f64,
    /// b: M̄ stays within [M̄₀/b, b·M̄₀] (4).
    pub bound: f64,
    /// The largest M̄ per joint the torque-noise budget allows, kg·m² (∞ for none).
    pub noise_limit: Vec<f64>,
}

impl AdaptiveSettings {
    /// The defaults for `n` joints, no noise budget.
    pub fn new(n: usize) -> Self {
        Self {
            forgetting: 0.999,
            excitation: 0.005,
            filter: 0.95,
            target: 0.5,
            bound: 4.0,
            noise_limit: vec![f64::INFINITY; n],
        }
    }

    fn check(&self, n: usize) -> ControlResult<()> {
        let bad = |field: &str, v: f64, reason: &str| {
            Err(ControlError::Parameter { field: field.into(), value: format!("{v}"), reason: reason.into() })
        };
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return bad("adaptive.forgetting", self.forgetting, "must be in (0, 1]");
        }
        if !(self.filter >= 0.0 && self.filter < 1.0) {
            return bad("adaptive.filter", self.filter, "must be in [0, 1)");
        }
        if !(self.excitation.is_finite() && self.excitation >= 0.0) {
            return bad("adaptive.excitation", self.excitation, "must be finite and ≥ 0");
        }
        if !(self.target > 0.0 && self.target < 2.0) {
            return bad("adaptive.target", self.target, "must be in (0, 2): the TDE stability band");
        }
        if !(self.bound.is_finite() && self.bound >= 1.0) {
            return bad("adaptive.bound", self.bound, "must be finite and ≥ 1");
        }
        if self.noise_limit.len() != n || self.noise_limit.iter().any(|x| x.is_nan() || *x <= 0.0) {
            return Err(ControlError::Parameter {
                field: "adaptive.noise_limit".into(),
                value: format!("{:?}", self.noise_limit),
                reason: format!("needs {n} positive values"),
            });
        }
        Ok(())
    }
}

/// The running estimate, its buffers allocated once.
#[derive(Clone, Debug)]
pub struct AdaptiveInertia {
    s: AdaptiveSettings,
    m0: Vec<f64>,
    theta: Vec<f64>,
    p: Vec<f64>,
    m: Vec<f64>,
    prev_a: Vec<f64>,
    prev_tau0: Vec<f64>,
    /// The filtered Δτ₀ and Δq̈₀.
    f_tau: Vec<f64>,
    f_a: Vec<f64>,
    have_prev: bool,
    updates: usize,
}

impl AdaptiveInertia {
    /// Starting from the user's M̄₀ (θ = α/M̄₀, so that the first M̄ is M̄₀).
    pub fn new(s: AdaptiveSettings, m0: &[f64]) -> ControlResult<Self> {
        let n = m0.len();
        s.check(n)?;
        let theta: Vec<f64> = m0.iter().map(|m| s.target / m).collect();
        // The initial covariance: the estimate may move by its own size within a few excited
        // periods of Δτ ~ 1 N·m.
        let p = theta.iter().map(|t| t * t).collect();
        let mut a = Self {
            s,
            m0: m0.to_vec(),
            theta,
            p,
            m: m0.to_vec(),
            prev_a: vec![0.0; n],
            prev_tau0: vec![0.0; n],
            f_tau: vec![0.0; n],
            f_a: vec![0.0; n],
            have_prev: false,
            updates: 0,
        };
        a.project();
        Ok(a)
    }

    /// Forget everything learned (a new run).
    pub fn reset(&mut self) {
        for i in 0..self.m0.len() {
            self.theta[i] = self.s.target / self.m0[i];
            self.p[i] = self.theta[i] * self.theta[i];
        }
        self.f_tau.fill(0.0);
        self.f_a.fill(0.0);
        self.have_prev = false;
        self.updates = 0;
        self.project();
    }

    /// One period's measurement q̈₀ and τ₀: update the estimate.
    pub fn observe(&mut self, a: &[f64], tau0: &[f64]) {
        if self.have_prev {
            let lam = self.s.forgetting;
            for i in 0..a.len() {
                let (raw_t, raw_a) = (tau0[i] - self.prev_tau0[i], a[i] - self.prev_a[i]);
                if !(raw_t.is_finite() && raw_a.is_finite()) {
                    continue;
                }
                let f = self.s.filter;
                self.f_tau[i] = f * self.f_tau[i] + (1.0 - f) * raw_t;
                self.f_a[i] = f * self.f_a[i] + (1.0 - f) * raw_a;
                let (dt, da) = (self.f_tau[i], self.f_a[i]);
                if dt.abs() <= self.s.excitation {
                    continue;
                }
                let k = self.p[i] * dt / (lam + dt * dt * self.p[i]);
                self.theta[i] += k * (da - self.theta[i] * dt);
                self.p[i] = (self.p[i] - k * dt * self.p[i]) / lam;
                self.updates += 1;
            }
            self.project();
        }
        self.prev_a.copy_from_slice(a);
        self.prev_tau0.copy_from_slice(tau0);
        self.have_prev = true;
    }

    /// M̄ᵢ = α/θᵢ within the bounds (a θ ≤ 0, which no inertia has, leaves M̄ at the upper bound).
    fn project(&mut self) {
        for i in 0..self.m.len() {
            let (lo, hi) =
                (self.m0[i] / self.s.bound, (self.m0[i] * self.s.bound).min(self.s.noise_limit[i]));
            let raw = if self.theta[i] > 0.0 { self.s.target / self.theta[i] } else { hi };
            self.m[i] = raw.clamp(lo.min(hi), hi);
        }
    }

    /// The current M̄ per joint.
    pub fn m_bar(&self) -> &[f64] {
        &self.m
    }

    /// Excited updates so far (all joints).
    pub fn updates(&self) -> usize {
        self.updates
    }
}

#[cfg(test)]
mod tests {
    use super::{AdaptiveInertia, AdaptiveSettings};

    #[test]
    fn on_a_pure_inertia_the_estimate_finds_target_times_the_inertia() {
        // One joint, q̈ = τ/J with J = 0.2 kg·m², excited by a torque sinusoid, from M̄₀ = 0.05.
        let j = 0.2;
        let mut s = AdaptiveSettings::new(1);
        s.bound = 100.0;
        let mut a = AdaptiveInertia::new(s, &[0.05]).unwrap();
        assert_eq!(a.m_bar(), &[0.05]);
        for k in 0..20000 {
            let tau = (k as f64 * 0.01).sin();
            a.observe(&[tau / j], &[tau]);
        }
        assert!((a.m_bar()[0] - 0.5 * j).abs() < 1e-6, "{:?}", a.m_bar());
        assert!(a.updates() > 10000);
        // Bounds and the noise budget win over the estimate.
        let mut s = AdaptiveSettings::new(1);
        s.noise_limit = vec![0.08];
        let mut b = AdaptiveInertia::new(s, &[0.05]).unwrap();
        for k in 0..3000 {
            let tau = (k as f64 * 0.01).sin();
            b.observe(&[tau / j], &[tau]);
        }
        assert_eq!(b.m_bar(), &[0.08]);
        a.reset();
        assert_eq!(a.m_bar(), &[0.05]);
        let mut bad = AdaptiveSettings::new(1);
        bad.target = 2.0;
        assert!(AdaptiveInertia::new(bad, &[0.05]).unwrap_err().to_string().contains("adaptive.target"));
    }
}
