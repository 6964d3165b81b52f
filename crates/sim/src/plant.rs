//! The plant: true rigid-body dynamics of a robot model plus joint friction and actuator
//! saturation, driven by a torque held constant over each sampling period (zero-order hold) and
//! integrated with classical RK4 at a fixed number of sub-steps.

use crate::error::{SimError, SimResult};
use nalgebra::DVector;
use tdectl_model::{aba, check_vector, kinetic_energy, potential_energy, Data, Model};

/// Joint friction, unknown to every controller:
/// τ_f(q̇) = viscous·q̇ + (coulomb + stribeck·exp(−(q̇/v_s)²))·tanh(q̇/v_c).
#[derive(Clone, Debug, PartialEq)]
pub struct Friction {
    /// Viscous coefficient per joint, N·m·s/rad.
    pub viscous: Vec<f64>,
    /// Coulomb level per joint, N·m.
    pub coulomb: Vec<f64>,
    /// Velocity scale v_c of the smooth sign, rad/s (docs/ARCHITECTURE.md: 0.01).
    pub coulomb_velocity: f64,
    /// Stribeck excess (breakaway − Coulomb) per joint, N·m; zero turns it off.
    pub stribeck: Vec<f64>,
    /// Stribeck velocity v_s, rad/s.
    pub stribeck_velocity: f64,
}

impl Friction {
    /// No friction on `n` joints.
    pub fn none(n: usize) -> Self {
        Self {
            viscous: vec![0.0; n],
            coulomb: vec![0.0; n],
            coulomb_velocity: 0.01,
            stribeck: vec![0.0; n],
            stribeck_velocity: 0.1,
        }
    }

    /// The URDF's `<dynamics damping friction>` as viscous and Coulomb friction.
    pub fn from_model(model: &Model) -> Self {
        let mut f = Self::none(model.nv());
        for (i, j) in model.joints().iter().enumerate() {
            f.viscous[i] = j.damping;
            f.coulomb[i] = j.friction;
        }
        f
    }

    /// Friction torque of joint `i` at velocity `v`.
    #[inline]
    pub fn torque(&self, i: usize, v: f64) -> f64 {
        let s = (v / self.coulomb_velocity).tanh();
        let stribeck = if self.stribeck[i] != 0.0 {
            self.stribeck[i] * (-(v / self.stribeck_velocity).powi(2)).exp()
        } else {
            0.0
        };
        self.viscous[i] * v + (self.coulomb[i] + stribeck) * s
    }

    fn check(&self, n: usize) -> SimResult<()> {
        for (field, x) in [
            ("friction.viscous", &self.viscous),
            ("friction.coulomb", &self.coulomb),
            ("friction.stribeck", &self.stribeck),
        ] {
            check_vector(field, x, n)?;
            if let Some(v) = x.iter().find(|v| **v < 0.0) {
                return Err(SimError::Setting { field, value: format!("{v}"), reason: "must be ≥ 0" });
            }
        }
        for (field, v) in [
            ("friction.coulomb_velocity", self.coulomb_velocity),
            ("friction.stribeck_velocity", self.stribeck_velocity),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::Setting {
                    field,
                    value: format!("{v}"),
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(())
    }
}

/// Settings of the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSettings {
    /// RK4 sub-steps per sampling period (≥ 1; default 10).
    pub substeps: usize,
    /// Joint friction.
    pub friction: Friction,
    /// Clamp the commanded torque at the URDF effort limits (the actuators' limit).
    pub saturate: bool,
}

impl PlantSettings {
    /// Defaults for `model`: 10 sub-steps, the URDF's friction, saturation on.
    pub fn for_model(model: &Model) -> Self {
        Self { substeps: 10, friction: Friction::from_model(model), saturate: true }
    }
}

/// The simulated robot. Nothing allocates in [`Plant::step`].
#[derive(Clone, Debug)]
pub struct Plant {
    model: Model,
    data: Data,
    settings: PlantSettings,
    time: f64,
    q: DVector<f64>,
    v: DVector<f64>,
    /// Torque acting on the joints this period: the command after saturation.
    tau: DVector<f64>,
    /// External joint torque (disturbances), held until changed.
    external: DVector<f64>,
    // RK4 workspace.
    stage_q: DVector<f64>,
    stage_v: DVector<f64>,
    kq: [DVector<f64>; 4],
    kv: [DVector<f64>; 4],
    net: DVector<f64>,
}

impl Plant {
    /// A plant at rest at `q0` (velocities zero), time 0.
    pub fn new(model: Model, settings: PlantSettings, q0: &[f64]) -> SimResult<Self> {
        let n = model.nv();
        check_vector("q0", q0, n)?;
        if settings.substeps == 0 {
            return Err(SimError::Setting {
                field: "substeps",
                value: "0".into(),
                reason: "at least one sub-step per period",
            });
        }
        settings.friction.check(n)?;
        let z = DVector::zeros(n);
        Ok(Self {
            data: Data::new(&model),
            model,
            settings,
            time: 0.0,
            q: DVector::from_column_slice(q0),
            v: z.clone(),
            tau: z.clone(),
            external: z.clone(),
            stage_q: z.clone(),
            stage_v: z.clone(),
            kq: [z.clone(), z.clone(), z.clone(), z.clone()],
            kv: [z.clone(), z.clone(), z.clone(), z.clone()],
            net: z,
        })
    }

    /// The torque that was applied before the first step (what the first measurement reports as
    /// τ₀): zero for a plant switched on at `q0`, g(q0) for an arm held at rest there by its
    /// previous controller or brakes.
    pub fn set_initial_torque(&mut self, tau: &[f64]) -> SimResult<()> {
        check_vector("initial_torque", tau, self.model.nv())?;
        self.tau.copy_from_slice(tau);
        Ok(())
    }

    /// Set position and velocity (time unchanged).
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> SimResult<()> {
        let n = self.model.nv();
        check_vector("q", q, n)?;
        check_vector("v", v, n)?;
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        Ok(())
    }

    /// External joint torque (disturbance) acting from the next step on, added after the
    /// actuators' saturation.
    pub fn set_external_torque(&mut self, tau: &[f64]) -> SimResult<()> {
        check_vector("external_torque", tau, self.model.nv())?;
        self.external.copy_from_slice(tau);
        Ok(())
    }

    /// Advance one sampling period `dt` with the command `tau_command` held constant.
    pub fn step(&mut self, tau_command: &[f64], dt: f64) -> SimResult<()> {
        let n = self.model.nv();
        check_vector("tau", tau_command, n)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::Setting {
                field: "dt",
                value: format!("{dt}"),
                reason: "must be positive and finite",
            });
        }
        for (i, (t, c)) in self.tau.iter_mut().zip(tau_command).enumerate() {
            let limit = self.model.joints()[i].limits.effort;
            *t = if self.settings.saturate { c.clamp(-limit, limit) } else { *c };
        }
        let h = dt / self.settings.substeps as f64;
        for _ in 0..self.settings.substeps {
            self.rk4(h)?;
        }
        self.time += dt;
        if let Some(joint) = (0..n).find(|&i| !(self.q[i].is_finite() && self.v[i].is_finite())) {
            return Err(SimError::Diverged { time: self.time, joint });
        }
        Ok(())
    }

    /// One classical Runge–Kutta step of length `h` for ẋ = (v, q̈(q, v)).
    fn rk4(&mut self, h: f64) -> SimResult<()> {
        const STAGE: [f64; 3] = [0.5, 0.5, 1.0];
        self.stage_q.copy_from(&self.q);
        self.stage_v.copy_from(&self.v);
        for k in 0..4 {
            if k > 0 {
                let c = STAGE[k - 1] * h;
                // stage = x + c·k_{k−1}
                for i in 0..self.q.len() {
                    self.stage_q[i] = self.q[i] + c * self.kq[k - 1][i];
                    self.stage_v[i] = self.v[i] + c * self.kv[k - 1][i];
                }
            }
            self.kq[k].copy_from(&self.stage_v);
            for i in 0..self.q.len() {
                self.net[i] =
                    self.tau[i] + self.external[i] - self.settings.friction.torque(i, self.stage_v[i]);
            }
            let a = aba(
                &self.model,
                &mut self.data,
                self.stage_q.as_slice(),
                self.stage_v.as_slice(),
                self.net.as_slice(),
            )
            .map_err(|_| SimError::Diverged {
                time: self.time,
                joint: first_bad(&self.stage_q, &self.stage_v),
            })?;
            self.kv[k].copy_from(a);
        }
        let w = h / 6.0;
        for i in 0..self.q.len() {
            self.q[i] += w * (self.kq[0][i] + 2.0 * self.kq[1][i] + 2.0 * self.kq[2][i] + self.kq[3][i]);
            self.v[i] += w * (self.kv[0][i] + 2.0 * self.kv[1][i] + 2.0 * self.kv[2][i] + self.kv[3][i]);
        }
        Ok(())
    }

    /// q̈ at the current state under the torque of the period that just ended (the applied torque,
    /// the external torque and friction): what an ideal accelerometer would read at the sample. No
    /// allocation.
    pub fn acceleration(&mut self) -> SimResult<&DVector<f64>> {
        for i in 0..self.q.len() {
            self.net[i] = self.tau[i] + self.external[i] - self.settings.friction.torque(i, self.v[i]);
        }
        aba(&self.model, &mut self.data, self.q.as_slice(), self.v.as_slice(), self.net.as_slice())
            .map_err(|_| SimError::Diverged { time: self.time, joint: first_bad(&self.q, &self.v) })
    }

    /// Kinetic plus gravitational potential energy, J.
    pub fn energy(&mut self) -> SimResult<f64> {
        let ke = kinetic_energy(&self.model, &mut self.data, self.q.as_slice(), self.v.as_slice())?;
        let pe = potential_energy(&self.model, &mut self.data, self.q.as_slice())?;
        Ok(ke + pe)
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        self.q.as_slice()
    }

    /// Joint velocities.
    pub fn v(&self) -> &[f64] {
        self.v.as_slice()
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Torque applied during the last period (the command after saturation).
    pub fn applied_torque(&self) -> &[f64] {
        self.tau.as_slice()
    }

    /// The true model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The true model, to attach or drop payloads mid-run (takes effect from the next step).
    pub fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }

    /// The settings.
    pub fn settings(&self) -> &PlantSettings {
        &self.settings
    }
}

fn first_bad(q: &DVector<f64>, v: &DVector<f64>) -> usize {
    (0..q.len()).find(|&i| !(q[i].is_finite() && v[i].is_finite())).unwrap_or(0)
}
