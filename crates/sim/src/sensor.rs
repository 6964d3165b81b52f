//! Sensors as a controller sees them on hardware: quantized encoders, optional Gaussian noise,
//! and velocity and acceleration by backward differences of the sampled positions (Sec. 2.4.1):
//! q̇(k) = (q(k) − q(k−1))/T_s,  q̈(k) = (q(k) − 2q(k−1) + q(k−2))/T_s².

use crate::error::{SimError, SimResult};
use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tdectl_control::Measurement;
use tdectl_model::check_vector;

/// How q̇ and q̈ are estimated from the sampled positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Differentiation {
    /// The dissertation's backward differences (Sec. 2.4.1), unfiltered.
    BackwardDifference,
    /// Backward differences passed through a first-order low-pass filter at `cutoff_hz`
    /// (not in the dissertation; labelled as filtered in logs).
    LowPass {
        /// Cut-off frequency, Hz (> 0).
        cutoff_hz: f64,
    },
    /// A diagnostic, not the dissertation's method and possible only in simulation: the plant's
    /// true q̇ and q̈ (the acceleration the last period's torque produces at the sample), so that
    /// a run shows what the differentiation noise costs. The positions still go through the
    /// encoder model. The closed loop fills them in ([`Sensors::measure`] gives the backward
    /// differences).
    Exact,
}

/// Which torque the measurement reports as τ₀, the torque of the period that just ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueSource {
    /// The torque the actuators applied (after the delay, saturation, rate limit and noise): an
    /// ideal actuator-torque sensor. With ideal actuators this is the saturated command, the
    /// dissertation's τ₀ (the default).
    Applied,
    /// The command the loop sent in the last period (the controller's or the watchdog's), as the
    /// controller itself knows it: never delayed or dropped, blind to every actuator effect.
    Commanded,
    /// A link-side joint-torque sensor at the sample: K(θ − q) + D(θ̇ − q̇) of an elastic joint,
    /// the applied torque plus the ripple of a rigid one. Delayed with the rest of the
    /// measurement.
    JointSensor,
}

/// The most periods of measurement latency (one second at 1 kHz).
pub const MAX_LATENCY_PERIODS: usize = 1000;

/// Sensor settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSettings {
    /// Encoder resolution per joint, rad per count (0 = ideal encoder).
    pub quantization: Vec<f64>,
    /// Standard deviation of additive Gaussian position noise per joint, rad (0 = none).
    pub noise_std: Vec<f64>,
    /// Seed of the noise.
    pub seed: u64,
    /// Velocity and acceleration estimation.
    pub differentiation: Differentiation,
    /// Measurement latency l, periods: the measurement delivered at sample k is the reading of
    /// sample k − l (before the first l samples, the reading of sample 0: the robot at rest).
    /// The closed loop applies it.
    pub latency: usize,
    /// Which torque is reported as τ₀ (the closed loop supplies it).
    pub torque: TorqueSource,
}

impl SensorSettings {
    /// The planar3 encoders of Sec. 2.4: 1.25×10⁻³ deg per count, no noise, backward differences.
    pub fn dissertation(n: usize) -> Self {
        Self {
            quantization: vec![1.25e-3_f64.to_radians(); n],
            noise_std: vec![0.0; n],
            seed: 0,
            differentiation: Differentiation::BackwardDifference,
            latency: 0,
            torque: TorqueSource::Applied,
        }
    }

    /// Perfect position sensing (still differentiated).
    pub fn ideal(n: usize) -> Self {
        Self {
            quantization: vec![0.0; n],
            noise_std: vec![0.0; n],
            seed: 0,
            differentiation: Differentiation::BackwardDifference,
            latency: 0,
            torque: TorqueSource::Applied,
        }
    }
}

/// The sensor chain. Before the first sample the robot is taken to have been at rest at the first
/// sampled position (so the first velocity and acceleration estimates are zero).
#[derive(Clone, Debug)]
pub struct Sensors {
    settings: SensorSettings,
    rng: ChaCha8Rng,
    q1: DVector<f64>,
    q2: DVector<f64>,
    samples: u64,
    meas: Measurement,
    /// Added to each encoder's reading before quantization (fault injection: an offset jump or a
    /// spike is seen by the differentiator, as on hardware).
    bias: Vec<f64>,
}

impl Sensors {
    /// Sensors for `n` joints; checks the settings.
    pub fn new(settings: SensorSettings, n: usize) -> SimResult<Self> {
        check_vector("sensors.quantization", &settings.quantization, n)?;
        check_vector("sensors.noise_std", &settings.noise_std, n)?;
        for (field, x) in
            [("sensors.quantization", &settings.quantization), ("sensors.noise_std", &settings.noise_std)]
        {
            if let Some(v) = x.iter().find(|v| **v < 0.0) {
                return Err(SimError::Setting { field, value: format!("{v}"), reason: "must be ≥ 0" });
            }
        }
        if settings.latency > MAX_LATENCY_PERIODS {
            return Err(SimError::Setting {
                field: "sensors.latency",
                value: format!("{}", settings.latency),
                reason: "at most 1000 periods",
            });
        }
        if let Differentiation::LowPass { cutoff_hz } = settings.differentiation {
            if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
                return Err(SimError::Setting {
                    field: "sensors.cutoff_hz",
                    value: format!("{cutoff_hz}"),
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            settings,
            q1: DVector::zeros(n),
            q2: DVector::zeros(n),
            samples: 0,
            meas: Measurement::zeros(n),
            bias: vec![0.0; n],
        })
    }

    /// Forget the history (next sample starts at rest again) and reseed the noise.
    pub fn reset(&mut self) {
        self.samples = 0;
        self.rng = ChaCha8Rng::seed_from_u64(self.settings.seed);
        self.bias.fill(0.0);
    }

    /// Start on an arm already moving at (q, v), sampled every `dt`: the history holds the
    /// encoder readings of q − v·dt and q − 2v·dt, so that the next measurement, of the arm at q,
    /// has velocity v (to the encoder's resolution) and acceleration about 0, instead of taking
    /// the arm to have been at rest.
    /// For a bumpless start of a controller on a running robot (with the measured torque as
    /// the first τ₀). Reseeds the noise as [`Sensors::reset`] does.
    pub fn start_moving(&mut self, q: &[f64], v: &[f64], dt: f64) -> SimResult<()> {
        let n = self.q1.len();
        check_vector("q", q, n)?;
        check_vector("v", v, n)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::Setting {
                field: "dt",
                value: format!("{dt}"),
                reason: "must be positive and finite",
            });
        }
        self.reset();
        for i in 0..n {
            let step = self.settings.quantization[i];
            let read = |x: f64| if step > 0.0 { (x / step).round() * step } else { x };
            self.q1[i] = read(q[i] - v[i] * dt);
            self.q2[i] = read(q[i] - 2.0 * v[i] * dt);
            self.meas.v[i] = v[i];
            self.meas.a[i] = 0.0;
        }
        self.samples = 2;
        Ok(())
    }

    /// Encoder bias of joint `i` from the next sample on (rad or m; 0 = none). Out-of-range
    /// joints are ignored.
    pub fn set_bias(&mut self, i: usize, bias: f64) {
        if let Some(b) = self.bias.get_mut(i) {
            *b = bias;
        }
    }

    /// Sample the true positions `q_true` at `time` (period `dt`); `tau_prev` is the torque
    /// applied during the period that just ended. No allocation.
    pub fn measure(
        &mut self,
        time: f64,
        q_true: &[f64],
        tau_prev: &[f64],
        dt: f64,
    ) -> SimResult<&Measurement> {
        let n = self.q1.len();
        check_vector("q", q_true, n)?;
        check_vector("tau_prev", tau_prev, n)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::Setting {
                field: "dt",
                value: format!("{dt}"),
                reason: "must be positive and finite",
            });
        }
        let m = &mut self.meas;
        m.time = time;
        for i in 0..n {
            let noise = if self.settings.noise_std[i] > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                self.settings.noise_std[i] * z
            } else {
                0.0
            };
            let raw = q_true[i] + noise + self.bias[i];
            let step = self.settings.quantization[i];
            m.q[i] = if step > 0.0 { (raw / step).round() * step } else { raw };
            m.tau_prev[i] = tau_prev[i];
        }
        if self.samples == 0 {
            self.q1.copy_from(&m.q);
            self.q2.copy_from(&m.q);
        }
        let filter = match self.settings.differentiation {
            Differentiation::BackwardDifference | Differentiation::Exact => None,
            // Discrete first-order low-pass, y += α (x − y), α = dt/(dt + 1/(2π f_c)).
            Differentiation::LowPass { cutoff_hz } => {
                Some(dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz)))
            }
        };
        for i in 0..n {
            let v = (m.q[i] - self.q1[i]) / dt;
            let a = (m.q[i] - 2.0 * self.q1[i] + self.q2[i]) / (dt * dt);
            match filter {
                None => {
                    m.v[i] = v;
                    m.a[i] = a;
                }
                Some(alpha) if self.samples > 0 => {
                    m.v[i] += alpha * (v - m.v[i]);
                    m.a[i] += alpha * (a - m.a[i]);
                }
                Some(_) => {
                    m.v[i] = 0.0;
                    m.a[i] = 0.0;
                }
            }
            self.q2[i] = self.q1[i];
            self.q1[i] = m.q[i];
        }
        self.samples += 1;
        Ok(&self.meas)
    }

    /// The last measurement.
    pub fn last(&self) -> &Measurement {
        &self.meas
    }

    /// The settings.
    pub fn settings(&self) -> &SensorSettings {
        &self.settings
    }
}
