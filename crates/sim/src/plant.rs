//! The plant: true rigid-body dynamics of a robot model plus joint friction and actuator
//! saturation, driven by a torque held constant over each sampling period (zero-order hold) and
//! integrated with classical RK4 at a fixed number of sub-steps.
//!
//! Beyond the dissertation's idealisation, and off by default (docs/plant.md): the actuators'
//! delay, torque-rate limit, noise and position-periodic ripple ([`Actuator`]), a reflected rotor
//! inertia of the plant's own (`PlantSettings::armature`), and series-elastic joints
//! ([`Elasticity`]) integrated in the same RK4 as the links.

// Comparisons are written so that NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{SimError, SimResult};
use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tdectl_model::{aba, check_vector, crba, kinetic_energy, potential_energy, Data, Model};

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
        let stribeck = if self.stribeck[i] != 0.0 {
            self.stribeck[i] * (-(v / self.stribeck_velocity).powi(2)).exp()
        } else {
            0.0
        };
        let level = self.coulomb[i] + stribeck;
        // A zero level times tanh(v/v_c) is a zero of v's sign, as times signum(v): no tanh for
        // joints without Coulomb friction.
        let s = if level == 0.0 { v.signum() } else { (v / self.coulomb_velocity).tanh() };
        self.viscous[i] * v + level * s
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

/// The most periods of actuation delay a plant accepts (one second at 1 kHz).
pub const MAX_DELAY_PERIODS: usize = 1000;

/// The actuators between the command and the joints. Every effect is off in [`Actuator::ideal`]
/// (the dissertation's plant: the command of sample k acts at once and exactly).
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// Actuation delay d, periods: the command of sample k acts from period k + d (0: at once).
    /// Before the first command arrives the torque applied before t = 0 is held.
    pub delay: usize,
    /// Torque-rate limit per joint, N·m/s (+∞: none): the held torque changes by at most
    /// `rate_limit`·(period length) from one period to the next.
    pub rate_limit: Vec<f64>,
    /// Standard deviation of the Gaussian motor-torque noise per joint, N·m (0: none), drawn once
    /// per period and held over it.
    pub noise_std: Vec<f64>,
    /// Amplitude of the position-periodic torque ripple A·sin(2π x / P) per joint, N·m (0: none).
    pub ripple_amplitude: Vec<f64>,
    /// Its period P per joint, rad (or m) of the motor position (the joint position x = q of a
    /// rigid joint, θ of an elastic one).
    pub ripple_period: Vec<f64>,
    /// Seed of the torque noise.
    pub seed: u64,
}

impl Actuator {
    /// Ideal actuators on `n` joints.
    pub fn ideal(n: usize) -> Self {
        Self {
            delay: 0,
            rate_limit: vec![f64::INFINITY; n],
            noise_std: vec![0.0; n],
            ripple_amplitude: vec![0.0; n],
            ripple_period: vec![1.0; n],
            seed: 0,
        }
    }

    fn check(&self, n: usize) -> SimResult<()> {
        if self.delay > MAX_DELAY_PERIODS {
            return Err(SimError::Setting {
                field: "actuator.delay",
                value: format!("{}", self.delay),
                reason: "at most 1000 periods",
            });
        }
        for (field, x) in [
            ("actuator.rate_limit", &self.rate_limit),
            ("actuator.noise_std", &self.noise_std),
            ("actuator.ripple_amplitude", &self.ripple_amplitude),
            ("actuator.ripple_period", &self.ripple_period),
        ] {
            if x.len() != n {
                return Err(SimError::Setting {
                    field,
                    value: format!("{} entries", x.len()),
                    reason: "needs one entry per joint",
                });
            }
        }
        let bad = |field, v: f64, reason| Err(SimError::Setting { field, value: format!("{v}"), reason });
        for i in 0..n {
            if !(self.rate_limit[i] > 0.0) {
                return bad("actuator.rate_limit", self.rate_limit[i], "must be positive (inf: no limit)");
            }
            if !(self.noise_std[i].is_finite() && self.noise_std[i] >= 0.0) {
                return bad("actuator.noise_std", self.noise_std[i], "must be finite and ≥ 0");
            }
            if !(self.ripple_amplitude[i].is_finite() && self.ripple_amplitude[i] >= 0.0) {
                return bad("actuator.ripple_amplitude", self.ripple_amplitude[i], "must be finite and ≥ 0");
            }
            if !(self.ripple_period[i].is_finite() && self.ripple_period[i] > 0.0) {
                return bad("actuator.ripple_period", self.ripple_period[i], "must be positive and finite");
            }
        }
        Ok(())
    }

    /// Whether any joint has ripple.
    fn has_ripple(&self) -> bool {
        self.ripple_amplitude.iter().any(|a| *a != 0.0)
    }

    /// Ripple torque of joint `i` at motor position `x`.
    #[inline]
    fn ripple(&self, i: usize, x: f64) -> f64 {
        let a = self.ripple_amplitude[i];
        if a == 0.0 {
            0.0
        } else {
            a * (std::f64::consts::TAU * x / self.ripple_period[i]).sin()
        }
    }
}

/// Series-elastic joints (every joint): a motor of inertia B drives the link through a spring K
/// with damping D,
///
///   B θ̈ + K(θ − q) + D(θ̇ − q̇) + τ_f(θ̇) = τ_m                (motor side, friction here)
///   M(q) q̈ + h(q, q̇) = K(θ − q) + D(θ̇ − q̇) + τ_ext           (link side)
///
/// (Spong's reduced model of elastic-joint robots). The link-side model carries no rotor inertia:
/// the rotor is the motor inertia B.
#[derive(Clone, Debug, PartialEq)]
pub struct Elasticity {
    /// K per joint, N·m/rad (> 0).
    pub stiffness: Vec<f64>,
    /// D per joint, N·m·s/rad (≥ 0).
    pub damping: Vec<f64>,
    /// B per joint, kg·m² (> 0); `None`: the joint's rotor inertia (the plant's armature), moved
    /// from the link to the motor side.
    pub motor_inertia: Option<Vec<f64>>,
    /// The drive's joint-torque feedback (the inner loop of torque-controlled arms such as the
    /// DLR/KUKA LWR and the iiwa): the motor torque is τ_m = τ + K_T(τ − τ_J) − D_T·τ̇_J with τ the
    /// actuator's torque command, τ_J = K(θ − q) + D(θ̇ − q̇) the joint-torque sensor and
    /// τ̇_J ≈ K(θ̇ − q̇), clamped at the effort limit when the plant saturates. K_T per joint
    /// (≥ 0; empty or 0: none, the motor torque is τ).
    pub torque_gain: Vec<f64>,
    /// D_T per joint, s (≥ 0; empty: none).
    pub torque_damping: Vec<f64>,
}

/// Settings of the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSettings {
    /// RK4 sub-steps per sampling period (≥ 1; default 10).
    pub substeps: usize,
    /// Joint friction (on the motor side of an elastic joint).
    pub friction: Friction,
    /// Clamp the commanded torque at the URDF effort limits (the actuators' limit).
    pub saturate: bool,
    /// The actuators' delay, rate limit, noise and ripple (ideal by default).
    pub actuator: Actuator,
    /// The plant's reflected rotor inertia per joint, kg·m² (or kg), replacing the model's
    /// `armature` in the plant only (the controllers' models keep theirs); `None`: the model's.
    pub armature: Option<Vec<f64>>,
    /// Series-elastic joints (`None`: rigid joints).
    pub elasticity: Option<Elasticity>,
}

impl PlantSettings {
    /// Defaults for `model`: 10 sub-steps, the URDF's friction, saturation on, ideal actuators,
    /// the model's rotor inertia, rigid joints.
    pub fn for_model(model: &Model) -> Self {
        Self {
            substeps: 10,
            friction: Friction::from_model(model),
            saturate: true,
            actuator: Actuator::ideal(model.nv()),
            armature: None,
            elasticity: None,
        }
    }
}

/// The motor side of series-elastic joints: parameters, state and RK4 workspace.
#[derive(Clone, Debug)]
struct MotorSide {
    k: Vec<f64>,
    d: Vec<f64>,
    b: Vec<f64>,
    /// Joint-torque feedback K_T, D_T, and the motor's torque limit (∞ without saturation).
    kt: Vec<f64>,
    dt: Vec<f64>,
    limit: Vec<f64>,
    feedback: bool,
    theta: DVector<f64>,
    omega: DVector<f64>,
    stage_theta: DVector<f64>,
    stage_omega: DVector<f64>,
    ktheta: [DVector<f64>; 4],
    komega: [DVector<f64>; 4],
}

impl MotorSide {
    /// Transmitted torque K(θ − q) + D(θ̇ − q̇) of joint `i`.
    #[inline]
    fn spring(&self, i: usize, theta: f64, q: f64, omega: f64, v: f64) -> f64 {
        self.k[i] * (theta - q) + self.d[i] * (omega - v)
    }

    /// The motor torque for the actuator torque `tau` of joint `i` with the spring torque `spring`
    /// and the stretch rate `rate` = θ̇ − q̇: `tau` itself without torque feedback.
    #[inline]
    fn motor_torque(&self, i: usize, tau: f64, spring: f64, rate: f64) -> f64 {
        if self.feedback {
            let t = tau + self.kt[i] * (tau - spring) - self.dt[i] * self.k[i] * rate;
            t.clamp(-self.limit[i], self.limit[i])
        } else {
            tau
        }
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
    /// Torque acting on the joints (the motors of elastic joints) this period: the command after
    /// the delay, saturation and rate limit, plus the noise; the ripple comes on top.
    tau: DVector<f64>,
    /// The same before the noise: the rate limiter's state.
    drive: DVector<f64>,
    /// External joint torque (disturbances), held until changed.
    external: DVector<f64>,
    /// Commands waiting out the actuation delay, `delay` slots of n, and the one taken out.
    delay_line: Vec<f64>,
    delayed: Vec<f64>,
    steps: usize,
    noise: ChaCha8Rng,
    /// What a joint-torque sensor reads at the current state.
    joint_torque: DVector<f64>,
    motor: Option<MotorSide>,
    // RK4 workspace.
    stage_q: DVector<f64>,
    stage_v: DVector<f64>,
    kq: [DVector<f64>; 4],
    kv: [DVector<f64>; 4],
    net: DVector<f64>,
}

fn positive_finite(field: &'static str, x: &[f64], n: usize) -> SimResult<()> {
    check_vector(field, x, n)?;
    match x.iter().find(|v| !(**v > 0.0)) {
        Some(v) => Err(SimError::Setting { field, value: format!("{v}"), reason: "must be positive" }),
        None => Ok(()),
    }
}

impl Plant {
    /// A plant at rest at `q0` (velocities zero), time 0.
    pub fn new(mut model: Model, settings: PlantSettings, q0: &[f64]) -> SimResult<Self> {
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
        settings.actuator.check(n)?;
        if let Some(a) = &settings.armature {
            check_vector("armature", a, n)?;
            for (i, v) in a.iter().enumerate() {
                model.set_armature(i, *v).map_err(|_| SimError::Setting {
                    field: "armature",
                    value: format!("{v}"),
                    reason: "must be finite and ≥ 0",
                })?;
            }
        }
        let z = DVector::zeros(n);
        let motor = match &settings.elasticity {
            None => None,
            Some(e) => {
                positive_finite("elasticity.stiffness", &e.stiffness, n)?;
                check_vector("elasticity.damping", &e.damping, n)?;
                if let Some(v) = e.damping.iter().find(|v| **v < 0.0) {
                    return Err(SimError::Setting {
                        field: "elasticity.damping",
                        value: format!("{v}"),
                        reason: "must be ≥ 0",
                    });
                }
                let b: Vec<f64> = match &e.motor_inertia {
                    Some(b) => b.clone(),
                    None => model.joints().iter().map(|j| j.armature).collect(),
                };
                if e.motor_inertia.is_none() && b.iter().any(|x| !(*x > 0.0)) {
                    return Err(SimError::Setting {
                        field: "elasticity.motor_inertia",
                        value: format!("{b:?}"),
                        reason: "not given and a joint has no rotor inertia to take it from",
                    });
                }
                positive_finite("elasticity.motor_inertia", &b, n)?;
                let gains = |field: &'static str, x: &[f64]| -> SimResult<Vec<f64>> {
                    if x.is_empty() {
                        return Ok(vec![0.0; n]);
                    }
                    check_vector(field, x, n)?;
                    match x.iter().find(|v| !(**v >= 0.0)) {
                        Some(v) => {
                            Err(SimError::Setting { field, value: format!("{v}"), reason: "must be ≥ 0" })
                        }
                        None => Ok(x.to_vec()),
                    }
                };
                let kt = gains("elasticity.torque_gain", &e.torque_gain)?;
                let dt = gains("elasticity.torque_damping", &e.torque_damping)?;
                let feedback = kt.iter().chain(&dt).any(|g| *g > 0.0);
                let limit = model
                    .joints()
                    .iter()
                    .map(|j| if settings.saturate { j.limits.effort } else { f64::INFINITY })
                    .collect();
                // The rotor is the motor side now: the link side keeps none.
                for i in 0..n {
                    model.set_armature(i, 0.0)?;
                }
                Some(MotorSide {
                    k: e.stiffness.clone(),
                    d: e.damping.clone(),
                    b,
                    kt,
                    dt,
                    limit,
                    feedback,
                    theta: DVector::from_column_slice(q0),
                    omega: z.clone(),
                    stage_theta: z.clone(),
                    stage_omega: z.clone(),
                    ktheta: [z.clone(), z.clone(), z.clone(), z.clone()],
                    komega: [z.clone(), z.clone(), z.clone(), z.clone()],
                })
            }
        };
        let delay = settings.actuator.delay;
        let mut plant = Self {
            data: Data::new(&model),
            model,
            noise: ChaCha8Rng::seed_from_u64(settings.actuator.seed),
            settings,
            time: 0.0,
            q: DVector::from_column_slice(q0),
            v: z.clone(),
            tau: z.clone(),
            drive: z.clone(),
            external: z.clone(),
            delay_line: vec![0.0; delay * n],
            delayed: vec![0.0; n],
            steps: 0,
            joint_torque: z.clone(),
            motor,
            stage_q: z.clone(),
            stage_v: z.clone(),
            kq: [z.clone(), z.clone(), z.clone(), z.clone()],
            kv: [z.clone(), z.clone(), z.clone(), z.clone()],
            net: z,
        };
        plant.update_joint_torque();
        Ok(plant)
    }

    /// The torque that was applied before the first step (what the first measurement reports as
    /// τ₀): zero for a plant switched on at `q0`, g(q0) for an arm held at rest there by its
    /// previous controller or brakes. It is also what the actuators hold until the first command
    /// has passed the actuation delay, and where the rate limit starts; elastic joints are wound
    /// up to carry it (θ = q + τ/K).
    pub fn set_initial_torque(&mut self, tau: &[f64]) -> SimResult<()> {
        check_vector("initial_torque", tau, self.model.nv())?;
        self.tau.copy_from_slice(tau);
        self.drive.copy_from_slice(tau);
        let n = tau.len();
        if n > 0 {
            for slot in self.delay_line.chunks_mut(n) {
                slot.copy_from_slice(tau);
            }
        }
        if let Some(m) = &mut self.motor {
            for (i, t) in tau.iter().enumerate() {
                m.theta[i] = self.q[i] + t / m.k[i];
            }
        }
        self.update_joint_torque();
        Ok(())
    }

    /// Set position and velocity (time unchanged). Elastic joints: the motors are put at the
    /// links with the same velocity (springs relaxed); [`Plant::set_motor_state`] sets them apart.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> SimResult<()> {
        let n = self.model.nv();
        check_vector("q", q, n)?;
        check_vector("v", v, n)?;
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        if let Some(m) = &mut self.motor {
            m.theta.copy_from_slice(q);
            m.omega.copy_from_slice(v);
        }
        self.update_joint_torque();
        Ok(())
    }

    /// Motor positions θ and velocities θ̇ of elastic joints (an error on rigid ones).
    pub fn set_motor_state(&mut self, theta: &[f64], omega: &[f64]) -> SimResult<()> {
        let n = self.model.nv();
        check_vector("theta", theta, n)?;
        check_vector("omega", omega, n)?;
        let Some(m) = &mut self.motor else {
            return Err(SimError::Setting {
                field: "elasticity",
                value: "none".into(),
                reason: "rigid joints have no motor state",
            });
        };
        m.theta.copy_from_slice(theta);
        m.omega.copy_from_slice(omega);
        self.update_joint_torque();
        Ok(())
    }

    /// External joint torque (disturbance) acting from the next step on, added after the
    /// actuators' saturation (on the link side).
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
        let delay = self.settings.actuator.delay;
        if delay > 0 {
            // The slot of this step holds the command of step − d: take it out, put this one in.
            let slot = &mut self.delay_line[(self.steps % delay) * n..][..n];
            self.delayed.copy_from_slice(slot);
            slot.copy_from_slice(tau_command);
        }
        self.steps += 1;
        let act = &self.settings.actuator;
        for (i, &command) in tau_command.iter().enumerate() {
            let c = if delay > 0 { self.delayed[i] } else { command };
            let limit = self.model.joints()[i].limits.effort;
            let mut t = if self.settings.saturate { c.clamp(-limit, limit) } else { c };
            let rate = act.rate_limit[i];
            if rate.is_finite() {
                let most = rate * dt;
                t = t.clamp(self.drive[i] - most, self.drive[i] + most);
            }
            self.drive[i] = t;
            self.tau[i] = if act.noise_std[i] > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.noise);
                t + act.noise_std[i] * z
            } else {
                t
            };
        }
        let h = dt / self.settings.substeps as f64;
        for _ in 0..self.settings.substeps {
            if self.motor.is_some() {
                self.rk4_elastic(h)?;
            } else {
                self.rk4(h)?;
            }
        }
        self.time += dt;
        let motor_bad = |i: usize| {
            self.motor.as_ref().is_some_and(|m| !(m.theta[i].is_finite() && m.omega[i].is_finite()))
        };
        if let Some(joint) =
            (0..n).find(|&i| !(self.q[i].is_finite() && self.v[i].is_finite()) || motor_bad(i))
        {
            return Err(SimError::Diverged { time: self.time, joint });
        }
        self.update_joint_torque();
        Ok(())
    }

    /// One classical Runge–Kutta step of length `h` for ẋ = (v, q̈(q, v)).
    fn rk4(&mut self, h: f64) -> SimResult<()> {
        const STAGE: [f64; 3] = [0.5, 0.5, 1.0];
        let ripple = self.settings.actuator.has_ripple();
        let Plant { model, data, settings, time, q, v, tau, external, stage_q, stage_v, kq, kv, net, .. } =
            self;
        stage_q.copy_from(q);
        stage_v.copy_from(v);
        for k in 0..4 {
            if k > 0 {
                let c = STAGE[k - 1] * h;
                stage_from(stage_q, q, c, &kq[k - 1]);
                stage_from(stage_v, v, c, &kv[k - 1]);
            }
            kq[k].copy_from(stage_v);
            let stage = stage_q.as_slice().iter().zip(stage_v.as_slice());
            for (i, (net, (&sq, &sv))) in net.as_mut_slice().iter_mut().zip(stage).enumerate() {
                let motor = if ripple { tau[i] + settings.actuator.ripple(i, sq) } else { tau[i] };
                *net = motor + external[i] - settings.friction.torque(i, sv);
            }
            let a = aba(model, data, stage_q.as_slice(), stage_v.as_slice(), net.as_slice())
                .map_err(|_| SimError::Diverged { time: *time, joint: first_bad(stage_q, stage_v) })?;
            kv[k].copy_from(a);
        }
        let w = h / 6.0;
        rk4_update(q, kq, w);
        rk4_update(v, kv, w);
        Ok(())
    }

    /// One RK4 step of length `h` for the elastic joints' state (q, q̇, θ, θ̇): the links under the
    /// transmitted torque, the motors under the actuator torque, the ripple, the spring and the
    /// friction.
    fn rk4_elastic(&mut self, h: f64) -> SimResult<()> {
        const STAGE: [f64; 3] = [0.5, 0.5, 1.0];
        let Plant {
            model,
            data,
            settings,
            time,
            q,
            v,
            tau,
            external,
            motor,
            stage_q,
            stage_v,
            kq,
            kv,
            net,
            ..
        } = self;
        let m = motor.as_mut().expect("elastic joints");
        let n = q.len();
        stage_q.copy_from(q);
        stage_v.copy_from(v);
        m.stage_theta.copy_from(&m.theta);
        m.stage_omega.copy_from(&m.omega);
        for k in 0..4 {
            if k > 0 {
                let c = STAGE[k - 1] * h;
                for i in 0..n {
                    stage_q[i] = q[i] + c * kq[k - 1][i];
                    stage_v[i] = v[i] + c * kv[k - 1][i];
                    m.stage_theta[i] = m.theta[i] + c * m.ktheta[k - 1][i];
                    m.stage_omega[i] = m.omega[i] + c * m.komega[k - 1][i];
                }
            }
            kq[k].copy_from(stage_v);
            m.ktheta[k].copy_from(&m.stage_omega);
            for i in 0..n {
                let spring = m.spring(i, m.stage_theta[i], stage_q[i], m.stage_omega[i], stage_v[i]);
                net[i] = spring + external[i];
                let rate = m.stage_omega[i] - stage_v[i];
                let motor_torque =
                    m.motor_torque(i, tau[i], spring, rate) + settings.actuator.ripple(i, m.stage_theta[i]);
                m.komega[k][i] =
                    (motor_torque - spring - settings.friction.torque(i, m.stage_omega[i])) / m.b[i];
            }
            let a = aba(model, data, stage_q.as_slice(), stage_v.as_slice(), net.as_slice())
                .map_err(|_| SimError::Diverged { time: *time, joint: first_bad(stage_q, stage_v) })?;
            kv[k].copy_from(a);
        }
        let w = h / 6.0;
        let sum = |k: &[DVector<f64>; 4], i: usize| k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i];
        for i in 0..n {
            q[i] += w * sum(kq, i);
            v[i] += w * sum(kv, i);
            m.theta[i] += w * sum(&m.ktheta, i);
            m.omega[i] += w * sum(&m.komega, i);
        }
        Ok(())
    }

    /// What a joint-torque sensor reads at the current state: the transmitted K(θ − q) + D(θ̇ − q̇)
    /// of an elastic joint; the actuator torque with its ripple at q of a rigid one.
    fn update_joint_torque(&mut self) {
        for i in 0..self.q.len() {
            self.joint_torque[i] = match &self.motor {
                Some(m) => m.spring(i, m.theta[i], self.q[i], m.omega[i], self.v[i]),
                None => self.tau[i] + self.settings.actuator.ripple(i, self.q[i]),
            };
        }
    }

    /// q̈ at the current state under the torque of the period that just ended (the applied torque,
    /// the external torque and friction; for elastic joints the transmitted torque): what an ideal
    /// accelerometer would read at the sample. No allocation.
    pub fn acceleration(&mut self) -> SimResult<&DVector<f64>> {
        let ripple = self.settings.actuator.has_ripple();
        for i in 0..self.q.len() {
            self.net[i] = match &self.motor {
                Some(_) => self.joint_torque[i] + self.external[i],
                None => {
                    let motor = if ripple {
                        self.tau[i] + self.settings.actuator.ripple(i, self.q[i])
                    } else {
                        self.tau[i]
                    };
                    motor + self.external[i] - self.settings.friction.torque(i, self.v[i])
                }
            };
        }
        aba(&self.model, &mut self.data, self.q.as_slice(), self.v.as_slice(), self.net.as_slice())
            .map_err(|_| SimError::Diverged { time: self.time, joint: first_bad(&self.q, &self.v) })
    }

    /// Kinetic plus gravitational potential energy, J; with elastic joints also the motors'
    /// kinetic energy ½Bθ̇² and the springs' ½K(θ − q)².
    pub fn energy(&mut self) -> SimResult<f64> {
        let ke = kinetic_energy(&self.model, &mut self.data, self.q.as_slice(), self.v.as_slice())?;
        let pe = potential_energy(&self.model, &mut self.data, self.q.as_slice())?;
        let motor = self.motor.as_ref().map_or(0.0, |m| {
            (0..self.q.len())
                .map(|i| {
                    let stretch = m.theta[i] - self.q[i];
                    0.5 * m.b[i] * m.omega[i] * m.omega[i] + 0.5 * m.k[i] * stretch * stretch
                })
                .sum()
        });
        Ok(ke + pe + motor)
    }

    /// The fastest rate of the elastic joints' spring modes at the current configuration, 1/s,
    /// and its joint: max over joints of √(K((1 + K_T)/B + 1/m)) and D(1/B + 1/m) + D_T K/B,
    /// m = 1/(M(q)⁻¹)ᵢᵢ the link inertia that joint sees with the others free (K_T, D_T: the drive's
    /// torque loop). `None` for rigid joints. For checking that the RK4 sub-step resolves them;
    /// allocates.
    pub fn fastest_spring_rate(&mut self) -> SimResult<Option<(usize, f64)>> {
        let Some(m) = &self.motor else { return Ok(None) };
        let mass = crba(&self.model, &mut self.data, self.q.as_slice())?.clone_owned();
        let Some(inv) = mass.try_inverse() else {
            return Err(SimError::Setting {
                field: "elasticity",
                value: "M(q0)".into(),
                reason: "the link inertia matrix is singular at the start",
            });
        };
        let mut worst = (0, 0.0f64);
        for i in 0..self.q.len() {
            let stiff = (1.0 + m.kt[i]) / m.b[i] + inv[(i, i)];
            let damp = m.d[i] * (1.0 / m.b[i] + inv[(i, i)]) + m.dt[i] * m.k[i] / m.b[i];
            let rate = (m.k[i] * stiff).sqrt().max(damp);
            if rate > worst.1 {
                worst = (i, rate);
            }
        }
        Ok(Some(worst))
    }

    /// Joint (link) positions.
    pub fn q(&self) -> &[f64] {
        self.q.as_slice()
    }

    /// Joint (link) velocities.
    pub fn v(&self) -> &[f64] {
        self.v.as_slice()
    }

    /// Motor positions θ of elastic joints.
    pub fn motor_position(&self) -> Option<&[f64]> {
        self.motor.as_ref().map(|m| m.theta.as_slice())
    }

    /// Motor velocities θ̇ of elastic joints.
    pub fn motor_velocity(&self) -> Option<&[f64]> {
        self.motor.as_ref().map(|m| m.omega.as_slice())
    }

    /// Motor inertias B of elastic joints.
    pub fn motor_inertia(&self) -> Option<&[f64]> {
        self.motor.as_ref().map(|m| m.b.as_slice())
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Torque applied during the last period: the command after the actuation delay, saturation
    /// and rate limit, plus the torque noise (the position-periodic ripple acts on top). For
    /// elastic joints, the motor torque.
    pub fn applied_torque(&self) -> &[f64] {
        self.tau.as_slice()
    }

    /// What a joint-torque sensor reads now: K(θ − q) + D(θ̇ − q̇) of elastic joints, the applied
    /// torque plus the ripple at q of rigid ones.
    pub fn joint_torque(&self) -> &[f64] {
        self.joint_torque.as_slice()
    }

    /// The true model (the link side: with elastic joints it carries no rotor inertia).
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

/// stage = x + c·k, entry by entry (over slices: nalgebra's iterators cost more).
#[inline]
fn stage_from(stage: &mut DVector<f64>, x: &DVector<f64>, c: f64, k: &DVector<f64>) {
    for ((s, x), k) in stage.as_mut_slice().iter_mut().zip(x.as_slice()).zip(k.as_slice()) {
        *s = x + c * k;
    }
}

/// x += w·(k₀ + 2k₁ + 2k₂ + k₃), entry by entry.
#[inline]
fn rk4_update(x: &mut DVector<f64>, k: &[DVector<f64>; 4], w: f64) {
    let slopes = k[0].as_slice().iter().zip(k[1].as_slice()).zip(k[2].as_slice()).zip(k[3].as_slice());
    for (x, (((k0, k1), k2), k3)) in x.as_mut_slice().iter_mut().zip(slopes) {
        *x += w * (k0 + 2.0 * k1 + 2.0 * k2 + k3);
    }
}

fn first_bad(q: &DVector<f64>, v: &DVector<f64>) -> usize {
    (0..q.len()).find(|&i| !(q[i].is_finite() && v[i].is_finite())).unwrap_or(0)
}
