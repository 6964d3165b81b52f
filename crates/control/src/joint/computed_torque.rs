//! Computed torque on the nominal model — not in the dissertation's comparisons; a common
//! model-based reference point for the bench:
//!
//! τ = M̂(q)(q̈_d + K_D ė + K_P e) + ĥ(q, q̇) + D̂ q̇, e = q_d − q,
//!
//! with M̂ (rotor inertia included), ĥ = Ĉq̇ + ĝ and the viscous friction D̂ = diag(damping) of
//! the model it is given (the nominal model of [`crate::abs::nominal_model`] for the baseline,
//! or the true model to show what the model error costs). M̂a + ĥ is one RNEA call; q and q̇ are
//! the measured ones. K_P = 64, K_D = 16 by default (ω_n = 8 rad/s, ζ = 1, as for TDC in
//! Sec. 3.4.1).

use crate::common::{check_positive, clamp_torque, joint_target};
use crate::error::ControlResult;
use crate::interface::{Controller, Measurement, ReferenceSample};
use nalgebra::DVector;
use tdectl_model::{rnea, Data, Model};

/// Computed-torque parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorqueConfig {
    /// K_P per joint, 1/s² (> 0).
    pub kp: Vec<f64>,
    /// K_D per joint, 1/s (> 0).
    pub kd: Vec<f64>,
    /// Torque limits, N·m (the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
}

impl ComputedTorqueConfig {
    /// K_P = 64, K_D = 16 on `torque_limit.len()` joints.
    pub fn standard(torque_limit: Vec<f64>) -> Self {
        let n = torque_limit.len();
        Self { kp: vec![64.0; n], kd: vec![16.0; n], torque_limit }
    }
}

/// The computed-torque controller (owns its model and a workspace for it).
#[derive(Clone, Debug)]
pub struct ComputedTorque {
    model: Model,
    data: Data,
    kp: Vec<f64>,
    kd: Vec<f64>,
    limit: Vec<f64>,
    viscous: Vec<f64>,
    /// The commanded acceleration q̈_d + K_D ė + K_P e.
    accel: DVector<f64>,
    tau: DVector<f64>,
    clamped: bool,
}

impl ComputedTorque {
    /// Computed torque on `model`; checks every parameter.
    pub fn new(model: Model, c: ComputedTorqueConfig) -> ControlResult<Self> {
        let n = model.nv();
        check_positive("kp", &c.kp, n, false)?;
        check_positive("kd", &c.kd, n, false)?;
        check_positive("torque_limit", &c.torque_limit, n, false)?;
        let viscous = model.joints().iter().map(|j| j.damping).collect();
        Ok(Self {
            data: Data::new(&model),
            model,
            kp: c.kp,
            kd: c.kd,
            limit: c.torque_limit,
            viscous,
            accel: DVector::zeros(n),
            tau: DVector::zeros(n),
            clamped: false,
        })
    }

    /// The model the controller computes with.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

impl Controller for ComputedTorque {
    fn name(&self) -> &str {
        "computed_torque"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tau.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        let t = joint_target(reference, n, "computed_torque")?;
        for i in 0..n {
            self.accel[i] = t.a[i] + self.kd[i] * (t.v[i] - meas.v[i]) + self.kp[i] * (t.q[i] - meas.q[i]);
        }
        let inverse =
            rnea(&self.model, &mut self.data, meas.q.as_slice(), meas.v.as_slice(), self.accel.as_slice())?;
        for i in 0..n {
            self.tau[i] = inverse[i] + self.viscous[i] * meas.v[i];
        }
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        vec!["clamped".into()]
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[0] = f64::from(u8::from(self.clamped));
    }
}
