//! AISMC — adaptive incremental sliding mode control (Sec. 2.3, (2.19)–(2.31)).
//!
//! τ = τ₀ + Δu_d + Δu_o,noi + Δu_o,sm:
//! - Δu_d: the IBS increment (2.3) (see [`crate::ibs`]);
//! - Δu_o,noi = −K X, X = col(e₁, e₂), K = R⁻¹BᵀP from the CARE of the error system (2.21)
//!   Ẋ = AX + B(Δu_o + ε′), A = [−k₁I I; 0 −k₂I], B = [0; ḡ] (Q = 20I, R = I);
//! - Δu_o,sm = −ρ ⊙ sgn(s) (2.28) on the integral sliding variable (2.23)
//!   s = G(X(t) − X(0) − ∫(AX + BΔu_o,noi)dt), G = B⁺ = (BᵀB)⁻¹Bᵀ;
//! - ρᵢ = rᵢ + f̃_BF(sᵢ) (2.29) with the PSDBF f_BF(x) = ϖ|x|/(ϖ − |x|) (2.27), saturated at
//!   |x| = bϖ, and the adaptive law (2.30) for rᵢ.
//!
//! Discretized for the sampling period T_s: the integral in (2.23) by the left rectangle rule
//! (the integrand of the previous period), the adaptive law (2.30) by forward Euler with rᵢ kept
//! ≥ 0 (the continuous law keeps it there).
//!
//! [`Barrier::Obeng`] swaps (2.27)/(2.29)/(2.30) for the PSDBF of reference \[88\] used directly as
//! the gain, ρᵢ = |sᵢ|/(ϖ − |sᵢ|), no adaptive part — negative beyond ϖ (Remark 5), the case the
//! barrier study of Sec. 2.4.2 shows to be unstable.

use crate::common::{check_positive, check_scalar, clamp_torque, joint_target, sgn};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, ReferenceSample};
use crate::riccati::solve_care;
use crate::tde::{Tde, WithTdeModel};
use nalgebra::{DMatrix, DVector};

/// Which switching-gain law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Barrier {
    /// The dissertation's PSDBF (2.27) with the saturation of (2.29) and the adaptive law (2.30).
    Proposed,
    /// The PSDBF of reference \[88\] as the gain itself: ρ = |s|/(ϖ − |s|), no adaptation.
    Obeng,
}

/// AISMC parameters; defaults are Sec. 2.4.1 steps S1–S4.
#[derive(Clone, Debug, PartialEq)]
pub struct AismcConfig {
    /// ḡ = M̄⁻¹ per joint (S1: diag(14, 32, 80)).
    pub g_bar: Vec<f64>,
    /// k₁ per joint (S2: 8).
    pub k1: Vec<f64>,
    /// k₂ per joint (S2: 8).
    pub k2: Vec<f64>,
    /// Q = q_weight·I of the LQR (20).
    pub q_weight: f64,
    /// R = r_weight·I of the LQR (1).
    pub r_weight: f64,
    /// Use the LQR term Δu_o,noi (Fig. 2.9 compares with and without).
    pub lqr: bool,
    /// b of (2.29)–(2.30), in (0, 1) (S3: 10/11).
    pub b: f64,
    /// Setting bounds ϖ per joint (S3: [0.002, 0.001, 0.001]).
    pub setting_bound: Vec<f64>,
    /// ϕ of (2.30) (S4: 50).
    pub phi: f64,
    /// ς of (2.30) (1e-5).
    pub varsigma: f64,
    /// ι of sat(·) in (2.30) (1e-5).
    pub iota: f64,
    /// rᵢ(0) ≥ 0 (0).
    pub r0: f64,
    /// Switching-gain law.
    pub barrier: Barrier,
    /// Sampling period T_s, s.
    pub sample_time: f64,
    /// Torque limits, N·m.
    pub torque_limit: Vec<f64>,
}

impl AismcConfig {
    /// Sec. 2.4.1's values for planar3.
    pub fn dissertation(sample_time: f64, torque_limit: Vec<f64>) -> Self {
        Self {
            g_bar: vec![14.0, 32.0, 80.0],
            k1: vec![8.0; 3],
            k2: vec![8.0; 3],
            q_weight: 20.0,
            r_weight: 1.0,
            lqr: true,
            b: 10.0 / 11.0,
            setting_bound: vec![0.002, 0.001, 0.001],
            phi: 50.0,
            varsigma: 1e-5,
            iota: 1e-5,
            r0: 0.0,
            barrier: Barrier::Proposed,
            sample_time,
            torque_limit,
        }
    }
}

/// The AISMC controller.
#[derive(Clone, Debug)]
pub struct Aismc {
    c: AismcConfig,
    tde: Tde,
    /// LQR gain K (n × 2n); zero without LQR.
    k: DMatrix<f64>,
    started: bool,
    x: DVector<f64>,
    x0: DVector<f64>,
    /// ∫(AX + BΔu_o,noi) dt.
    integral: DVector<f64>,
    /// Integrand of the previous period.
    integrand: DVector<f64>,
    u_noi: DVector<f64>,
    /// Δu_o,sm of this step.
    u_sm: DVector<f64>,
    /// v of (2.3): the acceleration Δu_d realises.
    v: DVector<f64>,
    s: DVector<f64>,
    rho: DVector<f64>,
    r: DVector<f64>,
    tau: DVector<f64>,
    /// The last command had to be clamped (or a non-finite entry replaced): degraded operation.
    clamped: bool,
}

impl WithTdeModel for Aismc {
    fn with_tde_model(mut self, model: impl Into<crate::tde::TdeModel>) -> ControlResult<Self> {
        self.tde = self.tde.with_model(model)?;
        Ok(self)
    }
}

/// f_BF(x) = ϖ|x|/(ϖ − |x|) (2.27), for |x| < ϖ.
#[inline]
pub fn psdbf(x: f64, varpi: f64) -> f64 {
    varpi * x.abs() / (varpi - x.abs())
}

impl Aismc {
    /// Build: checks every parameter and solves the CARE (an error if it has no stabilizing
    /// solution).
    pub fn new(c: AismcConfig) -> ControlResult<Self> {
        let tde = Tde::new(&c.g_bar)?;
        let n = tde.nv();
        check_positive("k1", &c.k1, n, false)?;
        check_positive("k2", &c.k2, n, false)?;
        check_positive("setting_bound", &c.setting_bound, n, false)?;
        check_positive("torque_limit", &c.torque_limit, n, false)?;
        for (field, v) in [
            ("q_weight", c.q_weight),
            ("r_weight", c.r_weight),
            ("phi", c.phi),
            ("varsigma", c.varsigma),
            ("iota", c.iota),
            ("sample_time", c.sample_time),
        ] {
            check_scalar(field, v)?;
        }
        if !(c.b > 0.0 && c.b < 1.0) {
            return Err(ControlError::Parameter {
                field: "b".into(),
                value: format!("{}", c.b),
                reason: "must lie in (0, 1)".into(),
            });
        }
        if !(c.r0.is_finite() && c.r0 >= 0.0) {
            return Err(ControlError::Parameter {
                field: "r0".into(),
                value: format!("{}", c.r0),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        let k = if c.lqr {
            let (a, b) = error_system(&c.k1, &c.k2, tde.g_bar());
            let q = DMatrix::identity(2 * n, 2 * n) * c.q_weight;
            let r = DMatrix::identity(n, n) * c.r_weight;
            solve_care(&a, &b, &q, &r)
                .map_err(|e| ControlError::Parameter {
                    field: "lqr".into(),
                    value: "CARE (2.21)".into(),
                    reason: e.to_string(),
                })?
                .k
        } else {
            DMatrix::zeros(n, 2 * n)
        };
        let z = DVector::zeros(n);
        let z2 = DVector::zeros(2 * n);
        Ok(Self {
            r: DVector::from_element(n, c.r0),
            c,
            tde,
            k,
            started: false,
            x: z2.clone(),
            x0: z2.clone(),
            integral: z2.clone(),
            integrand: z2,
            u_noi: z.clone(),
            u_sm: z.clone(),
            v: z.clone(),
            s: z.clone(),
            rho: z.clone(),
            tau: z,
            clamped: false,
        })
    }

    /// The LQR gain K = R⁻¹BᵀP.
    pub fn lqr_gain(&self) -> &DMatrix<f64> {
        &self.k
    }

    /// Sliding variables s.
    pub fn sliding(&self) -> &DVector<f64> {
        &self.s
    }

    /// Switching gains ρ.
    pub fn switching_gain(&self) -> &DVector<f64> {
        &self.rho
    }

    /// The switching gain of joint `i` and the rate of its adaptive part, from the current sᵢ.
    fn gain(&self, i: usize) -> (f64, f64) {
        let s = self.s[i].abs();
        let varpi = self.c.setting_bound[i];
        match self.c.barrier {
            Barrier::Obeng => (s / (varpi - s), 0.0),
            Barrier::Proposed => {
                let bw = self.c.b * varpi;
                let f = psdbf(s.min(bw), varpi);
                let rate = if self.r[i].abs() <= self.c.varsigma && s < bw {
                    0.0
                } else {
                    let theta = (s - bw).signum();
                    self.c.phi * s.max(self.c.iota) * theta
                };
                (self.r[i] + f, rate)
            }
        }
    }
}

/// A and B of the error system (2.21).
pub fn error_system(k1: &[f64], k2: &[f64], g_bar: &DVector<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = g_bar.len();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DMatrix::zeros(2 * n, n);
    for i in 0..n {
        a[(i, i)] = -k1[i];
        a[(i, n + i)] = 1.0;
        a[(n + i, n + i)] = -k2[i];
        b[(n + i, i)] = g_bar[i];
    }
    (a, b)
}

impl Controller for Aismc {
    fn name(&self) -> &str {
        match (self.c.barrier, self.c.lqr) {
            (Barrier::Proposed, true) => "aismc",
            (Barrier::Proposed, false) => "aismc-no-lqr",
            (Barrier::Obeng, _) => "aismc-psdbf88",
        }
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tde.reset();
        self.started = false;
        self.integral.fill(0.0);
        self.integrand.fill(0.0);
        self.s.fill(0.0);
        self.rho.fill(0.0);
        self.r.fill(self.c.r0);
        self.tau.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let t = joint_target(reference, n, "aismc")?;
        let g = self.tde.g_bar();
        // Tracking errors (2.1)–(2.2): e₁ = q − q_ref, e₂ = q̇ − x₂d = ė₁ + k₁e₁.
        for i in 0..n {
            let e1 = meas.q[i] - t.q[i];
            self.x[i] = e1;
            self.x[n + i] = (meas.v[i] - t.v[i]) + self.c.k1[i] * e1;
        }
        if !self.started {
            self.x0.copy_from(&self.x);
            self.started = true;
        } else {
            self.integral.axpy(self.c.sample_time, &self.integrand, 1.0);
        }
        // Δu_o,noi = −K X.
        self.u_noi.gemv(-1.0, &self.k, &self.x, 0.0);
        let dt = self.c.sample_time;
        for i in 0..n {
            // s = G(X − X(0) − ∫…): G picks the e₂ rows and divides by ḡ.
            self.s[i] = (self.x[n + i] - self.x0[n + i] - self.integral[n + i]) / g[i];
            let (rho, rate) = self.gain(i);
            self.rho[i] = rho;
            if self.c.barrier == Barrier::Proposed {
                self.r[i] = (self.r[i] + dt * rate).max(0.0);
            }
            self.u_sm[i] = -rho * sgn(self.s[i]);
            // v = −k₂e₂ + ẋ₂d with ẋ₂d = −k₁ė₁ + q̈_ref, as in IBS.
            self.v[i] = -self.c.k2[i] * self.x[n + i] - self.c.k1[i] * (meas.v[i] - t.v[i]) + t.a[i];
            // Integrand of (2.23) for the next period: A X + B Δu_o,noi.
            self.integrand[i] = -self.c.k1[i] * self.x[i] + self.x[n + i];
            self.integrand[n + i] = -self.c.k2[i] * self.x[n + i] + g[i] * self.u_noi[i];
        }
        // τ = τ₀ + Δu_d + Δu_o,noi + Δu_sm (2.20).
        self.tde.realise(meas, &self.v, &[&self.u_noi, &self.u_sm], &mut self.tau)?;
        self.clamped = clamp_torque(&mut self.tau, &self.c.torque_limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let n = self.tau.len();
        let mut v: Vec<String> = (0..n).map(|i| format!("s{i}")).collect();
        v.extend((0..n).map(|i| format!("rho{i}")));
        v.extend((0..n).map(|i| format!("r{i}")));
        v.push("clamped".into());
        v
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let n = self.tau.len();
        out[..n].copy_from_slice(self.s.as_slice());
        out[n..2 * n].copy_from_slice(self.rho.as_slice());
        out[2 * n..3 * n].copy_from_slice(self.r.as_slice());
        out[3 * n] = f64::from(u8::from(self.clamped));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::JointTarget;

    #[test]
    fn psdbf_shape() {
        assert_eq!(psdbf(0.0, 0.5), 0.0);
        assert!((psdbf(0.25, 0.5) - 0.5).abs() < 1e-15);
        assert!(psdbf(-0.25, 0.5) == psdbf(0.25, 0.5));
        assert!(psdbf(0.4999999, 0.5) > 1e5);
    }

    fn ctl(barrier: Barrier) -> Aismc {
        let mut c = AismcConfig::dissertation(1e-3, vec![10.0; 3]);
        c.barrier = barrier;
        Aismc::new(c).unwrap()
    }

    #[test]
    fn gain_and_adaptive_law_follow_2_29_and_2_30() {
        let mut a = ctl(Barrier::Proposed);
        let varpi = 0.002;
        let bw = 10.0 / 11.0 * varpi;
        // Inside bϖ with r = 0 ≤ ς: ρ = f_BF(s), r frozen.
        a.s[0] = 0.5 * bw;
        let (rho, rate) = a.gain(0);
        assert!((rho - psdbf(0.5 * bw, varpi)).abs() < 1e-15);
        assert_eq!(rate, 0.0);
        // Outside: the PSDBF part saturates at f_BF(bϖ) and r grows at ϕ|s|.
        a.s[0] = 2.0 * varpi;
        let (rho, rate) = a.gain(0);
        assert!((rho - psdbf(bw, varpi)).abs() < 1e-12);
        assert!((rate - 50.0 * 2.0 * varpi).abs() < 1e-12);
        // Inside with r > ς: r decays at ϕ·sat(|s|).
        a.r[0] = 1.0;
        a.s[0] = 0.0;
        let (rho, rate) = a.gain(0);
        assert!((rho - 1.0).abs() < 1e-15);
        assert!((rate + 50.0 * 1e-5).abs() < 1e-15, "sat(|s|) = ι below ι");
        // [88]: the gain turns negative beyond ϖ.
        let mut o = ctl(Barrier::Obeng);
        o.s[0] = 2.0 * varpi;
        assert!(o.gain(0).0 < 0.0);
    }

    #[test]
    fn lqr_gain_solves_the_error_system_care() {
        let a = ctl(Barrier::Proposed);
        let k = a.lqr_gain();
        assert_eq!(k.shape(), (3, 6));
        // Decoupled joints: K only couples e₁ᵢ, e₂ᵢ of the same joint.
        for i in 0..3 {
            for j in 0..3 {
                if i != j {
                    assert!(k[(i, j)].abs() < 1e-9 && k[(i, 3 + j)].abs() < 1e-9);
                }
            }
        }
        let (am, bm) = error_system(&[8.0; 3], &[8.0; 3], &DVector::from_vec(vec![14.0, 32.0, 80.0]));
        let closed = am - bm * k;
        // Each joint's 2×2 block of A − BK is Hurwitz: trace < 0, determinant > 0.
        for i in 0..3 {
            let (a, b, c, d) =
                (closed[(i, i)], closed[(i, 3 + i)], closed[(3 + i, i)], closed[(3 + i, 3 + i)]);
            assert!(a + d < 0.0 && a * d - b * c > 0.0, "joint {i}");
        }
    }

    #[test]
    fn first_step_has_zero_sliding_variable_and_is_ibs_plus_lqr() {
        let mut a = ctl(Barrier::Proposed);
        let mut m = Measurement::zeros(3);
        m.q[0] = 0.01;
        let r =
            ReferenceSample { time: 0.0, joint: Some(JointTarget::zeros(3)), tasks: vec![], preview: vec![] };
        let tau = a.step(&m, &r).unwrap().clone();
        assert_eq!(a.sliding().abs().max(), 0.0);
        // IBS: M̄(−K_P e₁ − K_D ė₁) with e₂ = k₁e₁; LQR: −K X.
        let ibs = (1.0 / 14.0) * (-8.0 * 8.0 * 0.01 - 8.0 * 0.0) - (1.0 / 14.0) * 8.0 * 0.0;
        let lqr = -(a.lqr_gain()[(0, 0)] * 0.01 + a.lqr_gain()[(0, 3)] * 8.0 * 0.01);
        assert!((tau[0] - (ibs + lqr)).abs() < 1e-12, "{} vs {}", tau[0], ibs + lqr);
    }

    #[test]
    fn step_by_step_the_adaptive_part_integrates_2_30() {
        // Without LQR, s follows e₂ directly: s = (e₂ − e₂(0) − ∫−k₂e₂ dt)/ḡ.
        let mut c = AismcConfig::dissertation(1e-3, vec![1e6; 3]);
        c.lqr = false;
        let mut a = Aismc::new(c).unwrap();
        let r =
            ReferenceSample { time: 0.0, joint: Some(JointTarget::zeros(3)), tasks: vec![], preview: vec![] };
        let mut m = Measurement::zeros(3);
        a.step(&m, &r).unwrap();
        assert_eq!(a.r[0], 0.0);
        // Jump the velocity of joint 1: e₂ = 0.5 → s = 0.5/14, far outside bϖ.
        m.v[0] = 0.5;
        a.step(&m, &r).unwrap();
        let s1 = 0.5 / 14.0;
        assert!((a.sliding()[0] - s1).abs() < 1e-15);
        // r grew by T_s·ϕ·|s| (2.30), ρ = r + f_BF(bϖ) (2.29).
        let r1 = 1e-3 * 50.0 * s1;
        assert!((a.r[0] - r1).abs() < 1e-15, "r = {}", a.r[0]);
        let bw = 10.0 / 11.0 * 0.002;
        assert!(
            (a.switching_gain()[0] - (0.0 + psdbf(bw, 0.002))).abs() < 1e-12,
            "ρ uses r before this step's update"
        );
        // Next period: the integral adds T_s·(−k₂e₂) of the previous period.
        a.step(&m, &r).unwrap();
        let s2 = (0.5 - 0.0 - 1e-3 * (-8.0 * 0.5)) / 14.0;
        assert!((a.sliding()[0] - s2).abs() < 1e-15);
        assert!((a.switching_gain()[0] - (r1 + psdbf(bw, 0.002))).abs() < 1e-12);
        assert!((a.r[0] - (r1 + 1e-3 * 50.0 * s2)).abs() < 1e-15);
        // The switching term opposes s: τ₁ below the IBS part.
        assert!(a.tau[0] < 0.0);
    }

    #[test]
    fn bad_parameters() {
        let ok = AismcConfig::dissertation(1e-3, vec![10.0; 3]);
        for (c, field) in [
            (AismcConfig { b: 1.0, ..ok.clone() }, "b"),
            (AismcConfig { b: 0.0, ..ok.clone() }, "b"),
            (AismcConfig { setting_bound: vec![0.0, 1.0, 1.0], ..ok.clone() }, "setting_bound[0]"),
            (AismcConfig { phi: -1.0, ..ok.clone() }, "phi"),
            (AismcConfig { g_bar: vec![14.0, f64::NAN, 80.0], ..ok.clone() }, "g_bar[1]"),
            (AismcConfig { k1: vec![8.0; 2], ..ok.clone() }, "k1"),
            (AismcConfig { sample_time: 0.0, ..ok.clone() }, "sample_time"),
        ] {
            let e = Aismc::new(c).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }
}
