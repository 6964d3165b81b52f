//! Joint-space PD: τ = K_P(q_d − q) + K_D(q̇_d − q̇), clamped to the torque limits.
//!
//! Not from the dissertation: the simplest controller, used to test the simulator and runner.

use crate::common::{check_positive, joint_target};
use crate::error::ControlResult;
use crate::interface::{Controller, Measurement, ReferenceSample};
use nalgebra::DVector;

/// PD parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct PdConfig {
    /// Proportional gains K_P per joint, N·m/rad (> 0).
    pub kp: Vec<f64>,
    /// Derivative gains K_D per joint, N·m·s/rad (≥ 0).
    pub kd: Vec<f64>,
    /// Torque limits per joint, N·m (> 0; the command is clamped to ±limit).
    pub torque_limit: Vec<f64>,
}

/// The PD controller.
#[derive(Clone, Debug)]
pub struct Pd {
    config: PdConfig,
    tau: DVector<f64>,
}

impl Pd {
    /// Build for `n` joints; checks every parameter.
    pub fn new(config: PdConfig, n: usize) -> ControlResult<Self> {
        check_positive("kp", &config.kp, n, false)?;
        check_positive("kd", &config.kd, n, true)?;
        check_positive("torque_limit", &config.torque_limit, n, false)?;
        Ok(Self { config, tau: DVector::zeros(n) })
    }
}

impl Controller for Pd {
    fn name(&self) -> &str {
        "pd"
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tau.fill(0.0);
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let n = self.tau.len();
        meas.check(n)?;
        // Checks the sizes and that q, v and a are finite (a is unused, but a non-finite reference
        // is an input error for every controller).
        let target = joint_target(reference, n, "the PD controller")?;
        for i in 0..n {
            let c = &self.config;
            let u = c.kp[i] * (target.q[i] - meas.q[i]) + c.kd[i] * (target.v[i] - meas.v[i]);
            // Finite inputs with huge gains could still overflow: never command that.
            self.tau[i] = if u.is_finite() { u.clamp(-c.torque_limit[i], c.torque_limit[i]) } else { 0.0 };
        }
        Ok(&self.tau)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::JointTarget;

    fn pd() -> Pd {
        Pd::new(PdConfig { kp: vec![10.0, 20.0], kd: vec![1.0, 0.0], torque_limit: vec![5.0, 5.0] }, 2)
            .unwrap()
    }

    #[test]
    fn law_and_clamp() {
        let mut c = pd();
        let mut m = Measurement::zeros(2);
        m.q[0] = 0.1;
        m.v[0] = -0.5;
        let mut t = JointTarget::zeros(2);
        t.q[1] = 1.0;
        let r = ReferenceSample { time: 0.0, joint: Some(t), tasks: vec![], preview: vec![] };
        let tau = c.step(&m, &r).unwrap();
        assert!((tau[0] - (10.0 * -0.1 + 1.0 * 0.5)).abs() < 1e-15);
        assert_eq!(tau[1], 5.0, "20 N·m clamped to 5");
    }

    #[test]
    fn bad_parameters_and_inputs() {
        let e =
            Pd::new(PdConfig { kp: vec![10.0, -1.0], kd: vec![1.0, 1.0], torque_limit: vec![5.0, 5.0] }, 2)
                .unwrap_err();
        assert!(e.to_string().contains("kp[1]") && e.to_string().contains("-1"), "{e}");
        assert!(
            Pd::new(PdConfig { kp: vec![1.0], kd: vec![1.0, 1.0], torque_limit: vec![5.0, 5.0] }, 2).is_err()
        );
        let mut c = pd();
        let mut m = Measurement::zeros(2);
        m.v[1] = f64::NAN;
        let r =
            ReferenceSample { time: 0.0, joint: Some(JointTarget::zeros(2)), tasks: vec![], preview: vec![] };
        let e = c.step(&m, &r).unwrap_err();
        assert!(e.to_string().contains("measurement.v"), "{e}");
        let no_joint = ReferenceSample { time: 0.0, joint: None, tasks: vec![], preview: vec![] };
        assert!(c.step(&Measurement::zeros(2), &no_joint).is_err());
    }
}
