//! External joint-torque disturbances, evaluated at the start of each sampling period and held
//! over it (like the command). Deterministic: noise comes from a seed.

use crate::error::{SimError, SimResult};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The shape of one disturbance on one joint.
#[derive(Clone, Debug, PartialEq)]
pub enum DisturbanceKind {
    /// `magnitude` N·m from `start` on.
    Step {
        /// Onset, s.
        start: f64,
        /// Torque, N·m.
        magnitude: f64,
    },
    /// A rectangular pulse of `magnitude` N·m lasting `width` s from `start`.
    Impulse {
        /// Onset, s.
        start: f64,
        /// Torque, N·m.
        magnitude: f64,
        /// Duration, s (> 0).
        width: f64,
    },
    /// `amplitude`·sin(2π f (t − start) + phase) from `start` on.
    Sinusoid {
        /// Onset, s.
        start: f64,
        /// Amplitude, N·m.
        amplitude: f64,
        /// Frequency, Hz (> 0).
        frequency_hz: f64,
        /// Phase, rad.
        phase: f64,
    },
    /// Gaussian white noise of standard deviation `std` N·m through a first-order low-pass at
    /// `bandwidth_hz`, from `start` on.
    BandLimitedNoise {
        /// Onset, s.
        start: f64,
        /// Standard deviation of the white noise before filtering, N·m.
        std: f64,
        /// Filter bandwidth, Hz (> 0).
        bandwidth_hz: f64,
        /// Seed.
        seed: u64,
    },
}

/// A disturbance acting on one joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Disturbance {
    /// Joint index (q order).
    pub joint: usize,
    /// Shape.
    pub kind: DisturbanceKind,
}

/// All disturbances of a run, with the state of the noise filters.
#[derive(Clone, Debug)]
pub struct Disturbances {
    items: Vec<(Disturbance, ChaCha8Rng, f64)>,
}

fn positive(field: &'static str, v: f64) -> SimResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::Setting { field, value: format!("{v}"), reason: "must be positive and finite" })
    }
}

fn finite(field: &'static str, v: f64) -> SimResult<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SimError::Setting { field, value: format!("{v}"), reason: "must be finite" })
    }
}

impl Disturbances {
    /// Check and collect disturbances for a robot with `n` joints.
    pub fn new(list: Vec<Disturbance>, n: usize) -> SimResult<Self> {
        let mut items = Vec::with_capacity(list.len());
        for d in list {
            if d.joint >= n {
                return Err(SimError::Setting {
                    field: "disturbance.joint",
                    value: format!("{}", d.joint),
                    reason: "no such joint (indices start at 0)",
                });
            }
            let seed = match d.kind {
                DisturbanceKind::Step { start, magnitude } => {
                    finite("disturbance.start", start)?;
                    finite("disturbance.magnitude", magnitude)?;
                    0
                }
                DisturbanceKind::Impulse { start, magnitude, width } => {
                    finite("disturbance.start", start)?;
                    finite("disturbance.magnitude", magnitude)?;
                    positive("disturbance.width", width)?;
                    0
                }
                DisturbanceKind::Sinusoid { start, amplitude, frequency_hz, phase } => {
                    finite("disturbance.start", start)?;
                    finite("disturbance.amplitude", amplitude)?;
                    positive("disturbance.frequency_hz", frequency_hz)?;
                    finite("disturbance.phase", phase)?;
                    0
                }
                DisturbanceKind::BandLimitedNoise { start, std, bandwidth_hz, seed } => {
                    finite("disturbance.start", start)?;
                    if !(std.is_finite() && std >= 0.0) {
                        return Err(SimError::Setting {
                            field: "disturbance.std",
                            value: format!("{std}"),
                            reason: "must be finite and ≥ 0",
                        });
                    }
                    positive("disturbance.bandwidth_hz", bandwidth_hz)?;
                    seed
                }
            };
            items.push((d, ChaCha8Rng::seed_from_u64(seed), 0.0));
        }
        Ok(Self { items })
    }

    /// No disturbances.
    pub fn none() -> Self {
        Self { items: Vec::new() }
    }

    /// The external torque for the period starting at `t` (length `dt`) into `out` (zeroed first).
    pub fn evaluate(&mut self, t: f64, dt: f64, out: &mut [f64]) {
        out.fill(0.0);
        for (d, rng, filtered) in &mut self.items {
            let tau = match d.kind {
                DisturbanceKind::Step { start, magnitude } => {
                    if t >= start {
                        magnitude
                    } else {
                        0.0
                    }
                }
                DisturbanceKind::Impulse { start, magnitude, width } => {
                    if t >= start && t < start + width {
                        magnitude
                    } else {
                        0.0
                    }
                }
                DisturbanceKind::Sinusoid { start, amplitude, frequency_hz, phase } => {
                    if t >= start {
                        amplitude * (2.0 * std::f64::consts::PI * frequency_hz * (t - start) + phase).sin()
                    } else {
                        0.0
                    }
                }
                DisturbanceKind::BandLimitedNoise { start, std, bandwidth_hz, .. } => {
                    if t >= start {
                        let z: f64 = StandardNormal.sample(rng);
                        let alpha = dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * bandwidth_hz));
                        *filtered += alpha * (std * z - *filtered);
                        *filtered
                    } else {
                        0.0
                    }
                }
            };
            out[d.joint] += tau;
        }
    }
}
