//! ABS — adaptive backstepping on the nominal model, the Ch. 2 model-based baseline of reference
//! \[72\] (Sec. 2.4.1; k₁ = k₂ = 8 by step S2).
//!
//! The bibliography is not available; this is the project's reading, the Slotine–Li form of
//! adaptive backstepping:
//! - e₁ = q − q_d; virtual velocity α = q̇_d − k₁e₁; e₂ = q̇ − α;
//!   reference velocity and acceleration q̇_r = α, q̈_r = q̈_d − k₁(q̇ − q̇_d);
//! - τ = Y(q, q̇, q̇_r, q̈_r) θ̂ − k₂e₂ − e₁;
//! - θ̂̇ = −Γ Yᵀ e₂, by explicit Euler at the sampling period, θ̂(0) = 1 (the nominal model).
//!
//! With V = ½e₁ᵀe₁ + ½e₂ᵀMe₂ + ½θ̃ᵀΓ⁻¹θ̃ and M ė₂ + C e₂ = τ − Yθ this gives
//! V̇ = −k₁|e₁|² − k₂|e₂|² when the plant is exactly Yθ (C Christoffel-consistent, so Ṁ − 2C is
//! skew).
//!
//! Parameters θ (3n, a reduced, physically consistent parametrization that works for any URDF,
//! chosen here): θ_b scales body b's nominal inertia (mass, first moment and rotational inertia
//! together), θ_{n+j} joint j's nominal rotor inertia, θ_{2n+j} joint j's nominal viscous
//! friction. Columns of Y: body b → M_b q̈_r + C_b q̇_r + g_b, the contribution of body b's
//! nominal inertia alone ([`tdectl_model::regressor::body_regressor`]); rotor j → e_j·armature_j·
//! q̈_r,j; friction j → e_j·viscous_j·q̇_j. Coulomb friction and payloads are not in the model
//! class: they act as disturbances. The true planar3 values relative to the nominal model of
//! [`nominal_model`] are θ = 1/0.85 (bodies), 1/0.8 (rotors), 2 (viscous friction).
//!
//! Project's safeguard, not in \[72\]: θ̂ is projected onto the box [θ_min, θ_max] (default
//! [0.05, 20]) after each update, so that a scaled inertia never turns negative; with the default
//! gains the estimates stay well inside it on the planar3 sinusoid test.

use crate::common::{check_positive, check_scalar, clamp_torque, joint_target};
use crate::error::{ControlError, ControlResult};
use crate::interface::{Controller, Measurement, ReferenceSample};
use nalgebra::{DMatrix, DVector};
use tdectl_model::regressor::body_regressor;
use tdectl_model::{Data, Model};

/// The nominal ("identified") model given to the model-based baselines (docs/ARCHITECTURE.md,
/// "The built-in robots"): link masses and inertias × 0.85, rotor inertia × 0.8, viscous
/// friction × 0.5, no Coulomb friction, no payload.
pub fn nominal_model(true_model: &Model) -> tdectl_model::Result<Model> {
    true_model.scaled(0.85, 0.8, 0.5, 0.0)
}

/// ABS parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct AbsConfig {
    /// k₁ per joint, 1/s (> 0; S2: 8).
    pub k1: Vec<f64>,
    /// k₂ per joint, N·m·s/rad (> 0; S2: 8).
    pub k2: Vec<f64>,
    /// Diagonal of the adaptation gain Γ, one entry per parameter (3n; ≥ 0, zero freezes that
    /// estimate). Project's choice: 0.5 (tuned only so far as to be stable on the planar3
    /// sinusoid of docs/ARCHITECTURE.md).
    pub gamma: Vec<f64>,
    /// θ̂(0), 3n entries (1 = the nominal model).
    pub theta0: Vec<f64>,
    /// Lower bound of the projection box (≥ 0; default 0.05).
    pub theta_min: f64,
    /// Upper bound of the projection box (> theta_min; default 20).
    pub theta_max: f64,
    /// Sampling period T_s, s (1 ms).
    pub sample_time: f64,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
}

impl AbsConfig {
    /// The Ch. 2 values for `torque_limit.len()` joints: k₁ = k₂ = 8 (S2), Γ = 0.5·I,
    /// θ̂(0) = 1, box [0.05, 20], T_s = 1 ms.
    pub fn dissertation(torque_limit: Vec<f64>) -> Self {
        let n = torque_limit.len();
        Self {
            k1: vec![8.0; n],
            k2: vec![8.0; n],
            gamma: vec![0.5; 3 * n],
            theta0: vec![1.0; 3 * n],
            theta_min: 0.05,
            theta_max: 20.0,
            sample_time: 1e-3,
            torque_limit,
        }
    }
}

/// The ABS controller (owns its nominal model and a workspace for it).
#[derive(Clone, Debug)]
pub struct Abs {
    model: Model,
    data: Data,
    k1: Vec<f64>,
    k2: Vec<f64>,
    gamma: Vec<f64>,
    theta0: Vec<f64>,
    theta_min: f64,
    theta_max: f64,
    dt: f64,
    limit: Vec<f64>,
    /// Nominal rotor inertia and viscous friction per joint.
    armature: Vec<f64>,
    viscous: Vec<f64>,
    theta: Vec<f64>,
    y_body: DMatrix<f64>,
    v_r: DVector<f64>,
    a_r: DVector<f64>,
    e2: DVector<f64>,
    tau: DVector<f64>,
    clamped: bool,
}

impl Abs {
    /// ABS on `model` (the nominal model, e.g. from [`nominal_model`]); checks every parameter.
    pub fn new(model: Model, c: AbsConfig) -> ControlResult<Self> {
        let n = model.nv();
        check_positive("k1", &c.k1, n, false)?;
        check_positive("k2", &c.k2, n, false)?;
        check_per_parameter("gamma", &c.gamma, 3 * n)?;
        check_per_parameter("theta0", &c.theta0, 3 * n)?;
        if !(c.theta_min.is_finite() && c.theta_min >= 0.0) {
            return Err(ControlError::Parameter {
                field: "theta_min".into(),
                value: format!("{}", c.theta_min),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        if !(c.theta_max.is_finite() && c.theta_max > c.theta_min) {
            return Err(ControlError::Parameter {
                field: "theta_max".into(),
                value: format!("{}", c.theta_max),
                reason: format!("must be finite and > theta_min = {}", c.theta_min),
            });
        }
        if let Some(i) = c.theta0.iter().position(|&t| t < c.theta_min || t > c.theta_max) {
            return Err(ControlError::Parameter {
                field: format!("theta0[{i}]"),
                value: format!("{}", c.theta0[i]),
                reason: format!("must lie in [theta_min, theta_max] = [{}, {}]", c.theta_min, c.theta_max),
            });
        }
        check_scalar("sample_time", c.sample_time)?;
        check_positive("torque_limit", &c.torque_limit, n, false)?;
        let armature = model.joints().iter().map(|j| j.armature).collect();
        let viscous = model.joints().iter().map(|j| j.damping).collect();
        Ok(Self {
            data: Data::new(&model),
            model,
            k1: c.k1,
            k2: c.k2,
            gamma: c.gamma,
            theta: c.theta0.clone(),
            theta0: c.theta0,
            theta_min: c.theta_min,
            theta_max: c.theta_max,
            dt: c.sample_time,
            limit: c.torque_limit,
            armature,
            viscous,
            y_body: DMatrix::zeros(n, n),
            v_r: DVector::zeros(n),
            a_r: DVector::zeros(n),
            e2: DVector::zeros(n),
            tau: DVector::zeros(n),
            clamped: false,
        })
    }

    /// The parameter estimates θ̂: n body scales, n rotor-inertia scales, n viscous-friction
    /// scales.
    pub fn estimates(&self) -> &[f64] {
        &self.theta
    }

    /// The nominal model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

/// `x` has `len` finite entries ≥ 0.
fn check_per_parameter(field: &str, x: &[f64], len: usize) -> ControlResult<()> {
    if x.len() != len {
        return Err(ControlError::Parameter {
            field: field.to_string(),
            value: format!("{x:?}"),
            reason: format!("needs {len} entries: one per body, one per rotor, one per joint's friction"),
        });
    }
    check_positive(field, x, len, true)
}

impl Controller for Abs {
    fn name(&self) -> &str {
        "abs"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.theta.copy_from_slice(&self.theta0);
        self.tau.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let t = joint_target(reference, n, "abs")?;
        for i in 0..n {
            let e1 = meas.q[i] - t.q[i];
            let alpha = t.v[i] - self.k1[i] * e1;
            self.v_r[i] = alpha;
            self.a_r[i] = t.a[i] - self.k1[i] * (meas.v[i] - t.v[i]);
            self.e2[i] = meas.v[i] - alpha;
            // Feedback −k₂e₂ − e₁; Yθ̂ is added below.
            self.tau[i] = -self.k2[i] * self.e2[i] - e1;
        }
        body_regressor(
            &self.model,
            &mut self.data,
            meas.q.as_slice(),
            meas.v.as_slice(),
            self.v_r.as_slice(),
            self.a_r.as_slice(),
            &mut self.y_body,
        )?;
        // τ += Yθ̂ with the current estimates, then θ̂ ← θ̂ − T_s Γ Yᵀ e₂.
        for b in 0..n {
            let col = self.y_body.column(b);
            let mut grad = 0.0;
            for i in 0..n {
                self.tau[i] += col[i] * self.theta[b];
                grad += col[i] * self.e2[i];
            }
            let (old, lo, hi) = (self.theta[b], self.theta_min, self.theta_max);
            self.theta[b] = project(old, old - self.dt * self.gamma[b] * grad, lo, hi);
        }
        for j in 0..n {
            let y_rotor = self.armature[j] * self.a_r[j];
            let y_friction = self.viscous[j] * meas.v[j];
            let (r, f) = (n + j, 2 * n + j);
            self.tau[j] += y_rotor * self.theta[r] + y_friction * self.theta[f];
            let (lo, hi, e2) = (self.theta_min, self.theta_max, self.e2[j]);
            let old = self.theta[r];
            self.theta[r] = project(old, old - self.dt * self.gamma[r] * y_rotor * e2, lo, hi);
            let old = self.theta[f];
            self.theta[f] = project(old, old - self.dt * self.gamma[f] * y_friction * e2, lo, hi);
        }
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let n = self.tau.len();
        let mut names: Vec<String> = (1..=n).map(|i| format!("theta_body{i}")).collect();
        names.extend((1..=n).map(|i| format!("theta_rotor{i}")));
        names.extend((1..=n).map(|i| format!("theta_viscous{i}")));
        names.push("clamped".into());
        names
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let m = self.theta.len();
        out[..m].copy_from_slice(&self.theta);
        out[m] = f64::from(u8::from(self.clamped));
    }
}

/// θ̂ after an update: `new` projected onto [lo, hi]; a non-finite update (impossible with
/// finite, checked inputs) keeps `old`.
#[inline]
fn project(old: f64, new: f64, lo: f64, hi: f64) -> f64 {
    if new.is_finite() {
        new.clamp(lo, hi)
    } else {
        old
    }
}
