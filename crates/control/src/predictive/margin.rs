//! Strict state limits under TDE error (not in the dissertation; ours, docs/beyond.md).
//!
//! IMPC's (3.9c–d) and HIMPC's (4.31d–e) bound the *predicted* joint states of the TDE model
//! q̈ = q̈₀ + ḡΔτ; the plant departs from that prediction by the TDE error ε, and a plan that
//! rides a velocity limit in the model exceeds it in the plant. The error of the last period is
//! measured: the model predicted q̈(k) = q̈₀(k−1) + ḡ(u(k−1) − τ₀(k−1)) for the period just ended
//! (u the controller's own command), and q̈₀(k) is what the differences measured, so
//! ε(k) = q̈₀(k) − q̈₀(k−1) − ḡ(u(k−1) − τ₀(k−1)). With ε̂ = `factor` · max |ε| over the last
//! `window` periods per joint, the bounds on every predicted state are tightened by what an
//! acceleration error ε̂ adds over one period: T_s·ε̂ on q̇ and T_s²·ε̂ on q. One period, not
//! the horizon's i·T_s·ε̂: the plan is made again at every step, so what must hold in the plant
//! is the next state, which departs from its prediction by T_s·ε; tightening the later states
//! by the error accumulated over the horizon cost S4 two orders of magnitude of tracking on
//! joint 1 (docs/beyond.md) for nothing the next state needs. Each tightening is at most half
//! the limit (an estimate swollen by noise must not close the box).

use crate::error::{ControlError, ControlResult};

/// The margin's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TdeMarginConfig {
    /// ε̂ = factor · the largest |ε| of the window (> 0).
    pub factor: f64,
    /// Periods the largest |ε| is taken over (≥ 1).
    pub window: usize,
}

/// The running estimate ε̂ per joint, its buffers allocated once.
#[derive(Clone, Debug)]
pub struct TdeMargin {
    cfg: TdeMarginConfig,
    /// |ε| of the last `window` periods, joint-major: [j·window + slot].
    ring: Vec<f64>,
    slot: usize,
    /// q̈₀, τ₀ and the command of the last step, and whether there is one.
    prev_a: Vec<f64>,
    prev_tau0: Vec<f64>,
    prev_cmd: Vec<f64>,
    steps: usize,
    eps_hat: Vec<f64>,
}

impl TdeMargin {
    /// For `n` joints; checks the settings.
    pub fn new(cfg: TdeMarginConfig, n: usize) -> ControlResult<Self> {
        if !(cfg.factor.is_finite() && cfg.factor > 0.0) {
            return Err(ControlError::Parameter {
                field: "tde_margin".into(),
                value: format!("{}", cfg.factor),
                reason: "the factor must be positive and finite".into(),
            });
        }
        if cfg.window == 0 {
            return Err(ControlError::Parameter {
                field: "tde_margin_window".into(),
                value: "0".into(),
                reason: "must be at least 1 period".into(),
            });
        }
        Ok(Self {
            cfg,
            ring: vec![0.0; n * cfg.window],
            slot: 0,
            prev_a: vec![0.0; n],
            prev_tau0: vec![0.0; n],
            prev_cmd: vec![0.0; n],
            steps: 0,
            eps_hat: vec![0.0; n],
        })
    }

    /// Forget the history (a new run).
    pub fn reset(&mut self) {
        self.ring.fill(0.0);
        self.slot = 0;
        self.steps = 0;
        self.eps_hat.fill(0.0);
    }

    /// The step's measured q̈₀ and τ₀: updates ε̂ from the last step's prediction.
    pub fn observe(&mut self, a: &[f64], tau0: &[f64], g_bar: &[f64]) {
        let w = self.cfg.window;
        if self.steps > 0 {
            for j in 0..a.len() {
                let predicted = self.prev_a[j] + g_bar[j] * (self.prev_cmd[j] - self.prev_tau0[j]);
                let e = (a[j] - predicted).abs();
                self.ring[j * w + self.slot] = if e.is_finite() { e } else { 0.0 };
                let m = self.ring[j * w..(j + 1) * w].iter().cloned().fold(0.0, f64::max);
                self.eps_hat[j] = self.cfg.factor * m;
            }
            self.slot = (self.slot + 1) % w;
        }
        self.prev_a.copy_from_slice(a);
        self.prev_tau0.copy_from_slice(tau0);
    }

    /// The command the controller applies this step (the prediction's input).
    pub fn commanded(&mut self, u: &[f64]) {
        self.prev_cmd.copy_from_slice(u);
        self.steps += 1;
    }

    /// The tightening of |q̇| ≤ limit for joint `j` (every predicted state).
    pub fn velocity(&self, j: usize, dt: f64, limit: f64) -> f64 {
        (dt * self.eps_hat[j]).min(0.5 * limit)
    }

    /// The tightening of lower ≤ q ≤ upper for joint `j` (every predicted state).
    pub fn position(&self, j: usize, dt: f64, width: f64) -> f64 {
        (dt * dt * self.eps_hat[j]).min(0.25 * width)
    }

    /// ε̂ per joint, rad/s².
    pub fn estimate(&self) -> &[f64] {
        &self.eps_hat
    }
}

#[cfg(test)]
mod tests {
    use super::{TdeMargin, TdeMarginConfig};

    #[test]
    fn the_estimate_is_the_largest_error_of_the_window_times_the_factor() {
        let mut m = TdeMargin::new(TdeMarginConfig { factor: 2.0, window: 3 }, 1).unwrap();
        let g = [10.0];
        // The model predicts q̈(k) = q̈₀(k−1) + ḡ(u − τ₀); the plant gives that plus ε.
        let eps = [0.5, -3.0, 0.2, 0.1, 0.1];
        let (mut a, tau0, u) = (1.0, 0.0, 0.1);
        m.observe(&[a], &[tau0], &g);
        m.commanded(&[u]);
        let mut seen = Vec::new();
        for e in eps {
            a += g[0] * (u - tau0) + e;
            m.observe(&[a], &[tau0], &g);
            m.commanded(&[u]);
            seen.push(m.estimate()[0]);
        }
        let want = [1.0, 6.0, 6.0, 6.0, 0.4];
        for (s, w) in seen.iter().zip(want) {
            assert!((s - w).abs() < 1e-12, "{seen:?}");
        }
        assert!((m.velocity(0, 1e-3, 2.0) - 0.4e-3).abs() < 1e-15);
        assert_eq!(m.velocity(0, 1.0, 0.2), 0.1, "at most half the limit");
        assert!(TdeMargin::new(TdeMarginConfig { factor: 0.0, window: 3 }, 1).is_err());
        assert!(TdeMargin::new(TdeMarginConfig { factor: 1.0, window: 0 }, 1).is_err());
    }
}
