//! TDE tuning for any robot: the TDE stability condition of a constant diagonal M̄ over a
//! scenario's configurations, and a suggested M̄ that maximizes its stability margin within a
//! torque-noise budget. `tdectl tde` prints it; a TDE controller whose M̄ (ḡ) the scenario does not
//! give, on a robot without dissertation defaults, uses the suggestion (the summary's
//! `m_bar_suggested`). One implementation for both.
//!
//! **The condition** is the model crate's [`tde_condition`] (every eigenvalue of M(q)⁻¹M̄ in
//! (0, 2)), evaluated at each sampled configuration; the report gives its range.
//!
//! **The configurations.** A joint reference: its positions at [`REFERENCE_SAMPLES`] instants
//! evenly spread over the scenario's duration (t = 0 and t = duration included). A task
//! reference: its [`kinematic_path`] from the start pose (the scenario's initial configuration),
//! one configuration every [`PATH_INTERVAL`] (at most [`PATH_MAX_SAMPLES`]), and
//! [`NEAR_START_SAMPLES`] configurations drawn uniformly within ±[`NEAR_START_RADIUS`] (rad or m)
//! of the start pose, clipped to the joint limits (so that a short run, or one whose controller
//! strays from the kinematic path early, is still covered). Optionally `samples` more, drawn
//! uniformly within the joint limits (a continuous joint: within ±π). Every random draw is seeded
//! by the scenario's seed, so the result is repeatable.
//!
//! **The q̈ noise.** The controller estimates q̈ from quantized encoder readings
//! ([`tdectl_sim::Sensors`]). A quantization step Δ gives a reading error uniform in ±Δ/2 —
//! variance Δ²/12, independent from sample to sample once the joint moves through many counts —
//! and `sensors.noise_std` σₙ adds σₙ². The estimate is a linear filter h of the readings, so
//! σ_q̈ = √((Δ²/12 + σₙ²)·Σₖ hₖ²), with h the scheme's impulse response taken from
//! [`tdectl_sim::Sensors`] itself (a unit step of one reading through an ideal encoder). For the
//! dissertation's backward double difference (Sec. 2.4.1), h = (1, −2, 1)/T_s², Σh² = 6/T_s⁴ and
//! σ_q̈ = Δ/(√2·T_s²): 15.4 rad/s² RMS for 1.25×10⁻³ deg at 1 kHz. `low_pass` shrinks Σh²
//! through its filter. Exact differentiation or an ideal, noiseless encoder give σ = 0: the
//! floor [`QDD_NOISE_FLOOR`] applies instead (and to any smaller σ).
//!
//! **The suggestion.** TDE multiplies the q̈ estimate's noise by M̄ into torque noise,
//! τ_noise,i ≈ M̄ᵢ·σ_q̈,i; the budget is a fraction β (default [`DEFAULT_NOISE_BUDGET`], 5 % RMS)
//! of joint i's torque limit, a cap M̄ᵢ ≤ β·τ_max,i/σ_q̈,i. The shape is cᵢ = min over the
//! samples of M_ii(q) (the diagonal of M where it is smallest, so M̄ᵢ < 2·M_ii holds wherever
//! s·cᵢ < 2; for a diagonally dominant M the eigenvalues of M⁻¹·diag(c) cluster near 1) and
//! M̄ᵢ(s) = min(s·cᵢ, capᵢ). The eigenvalues of M⁻¹M̄ grow with s (M̄ grows in the Loewner
//! order), so the margin min(λ_min, 2 − λ_max) over the samples is largest where
//! λ_min + λ_max = 2, found by bisection on s — unless every joint reaches its cap first, then
//! at the caps. A joint's binding constraint is `noise_budget` when its cap holds it, else
//! `stability_margin`.

use crate::error::{ExperimentError, ExperimentResult};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use tdectl_control::task::Tasks;
use tdectl_model::analysis::{tde_condition, TdeCondition};
use tdectl_model::{crba, Data, Model};
use tdectl_sim::{Differentiation, SensorSettings, Sensors};

/// Default torque-noise budget: 5 % of each joint's torque limit, RMS.
pub const DEFAULT_NOISE_BUDGET: f64 = 0.05;
/// Smallest q̈ noise assumed, rad/s² RMS (ideal sensors or exact differentiation).
pub const QDD_NOISE_FLOOR: f64 = 1.0;
/// Instants sampled along a joint reference.
pub const REFERENCE_SAMPLES: usize = 201;
/// Configurations drawn near the start pose of a task reference.
pub const NEAR_START_SAMPLES: usize = 64;
/// Half-width of the box around the start pose, rad (or m).
pub const NEAR_START_RADIUS: f64 = 0.25;
/// Integration step of the [`kinematic_path`], s.
pub const PATH_STEP: f64 = 0.002;
/// Interval between the configurations kept along the [`kinematic_path`], s (longer when the
/// duration would give more than [`PATH_MAX_SAMPLES`]).
pub const PATH_INTERVAL: f64 = 0.02;
/// Most configurations kept along the [`kinematic_path`].
pub const PATH_MAX_SAMPLES: usize = 1000;
/// Gain K of the [`kinematic_path`]'s error feedback, 1/s.
pub const PATH_GAIN: f64 = 20.0;
/// Singular values of a level's J·P below this are damped (damped least squares), and
/// [`PATH_DAMPING`] is the damping at a zero singular value.
const PATH_SINGULAR: f64 = 0.05;
/// Damping λ of the [`kinematic_path`]'s pseudo-inverses at a singular value 0.
const PATH_DAMPING: f64 = 0.05;
/// A floor on every damping, λ₀ (keeps the inverse bounded by 1/(2λ₀) even at σ → 0).
const PATH_DAMPING_FLOOR: f64 = 1e-3;

/// The configurations the condition is evaluated at, and where they come from.
#[derive(Clone, Debug, Serialize)]
pub struct TdeSamples {
    /// One configuration per sample; the first is the start pose (t = 0).
    pub configurations: Vec<Vec<f64>>,
    /// `"joint_reference"` or `"task_reference"`.
    pub reference: String,
    /// How they were taken, one sentence.
    pub description: String,
    /// Of which along the task hierarchy's [`kinematic_path`] (0 for a joint reference).
    pub path: usize,
    /// The interval between those, s (`None` for a joint reference).
    pub path_interval: Option<f64>,
    /// Of which near the start pose (0 for a joint reference).
    pub near_start: usize,
    /// Of which random within the joint limits.
    pub random: usize,
}

/// The condition over the samples.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SampledCondition {
    /// Every sample's eigenvalues in (0, 2).
    pub holds: bool,
    /// Smallest eigenvalue of M⁻¹M̄ over the samples.
    pub eigenvalue_min: f64,
    /// Largest.
    pub eigenvalue_max: f64,
    /// λ_min (over the samples).
    pub margin_low: f64,
    /// 2 − λ_max.
    pub margin_high: f64,
    /// min(margin_low, margin_high).
    pub margin: f64,
    /// Largest ρ(I − M⁻¹M̄).
    pub spectral_radius_max: f64,
    /// Largest ‖I − M⁻¹M̄‖₂ (the dissertation's sufficient bound, Sec. 4.4.3).
    pub two_norm_max: f64,
    /// Samples where the condition fails.
    pub failing: usize,
    /// At the start pose (the first sample).
    pub at_start: StartCondition,
}

/// The condition at one configuration, as [`TdeCondition`] with its margins.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct StartCondition {
    /// Eigenvalues in (0, 2).
    pub holds: bool,
    /// λ_min.
    pub eigenvalue_min: f64,
    /// λ_max.
    pub eigenvalue_max: f64,
    /// ρ(I − M⁻¹M̄).
    pub spectral_radius: f64,
    /// ‖I − M⁻¹M̄‖₂.
    pub two_norm: f64,
}

impl From<TdeCondition> for StartCondition {
    fn from(c: TdeCondition) -> Self {
        Self {
            holds: c.holds(),
            eigenvalue_min: c.eigenvalue_min,
            eigenvalue_max: c.eigenvalue_max,
            spectral_radius: c.spectral_radius,
            two_norm: c.two_norm,
        }
    }
}

/// A suggested M̄ and how it was found.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MBarSuggestion {
    /// M̄ diagonal, kg·m² (or kg) per joint.
    pub m_bar: Vec<f64>,
    /// How it was found, one sentence.
    pub method: String,
    /// Shape cᵢ (module docs).
    pub shape: Vec<f64>,
    /// Which shape: `min_q 1/(M(q)⁻¹)_ii` or `min_q M_ii(q)`.
    pub shape_rule: String,
    /// Scale s of M̄ᵢ = min(s·cᵢ, capᵢ).
    pub scale: f64,
    /// capᵢ = budget·τ_max,i/σ_q̈,i.
    pub cap: Vec<f64>,
    /// Per joint: `"noise_budget"` or `"stability_margin"`.
    pub binding: Vec<String>,
    /// σ_q̈ per joint assumed, rad/s² RMS.
    pub qdd_noise: Vec<f64>,
    /// M̄ᵢ·σ_q̈,i, N·m RMS.
    pub torque_noise: Vec<f64>,
    /// The budget, fraction of the torque limit.
    pub noise_budget: f64,
    /// Configurations the condition was evaluated at.
    pub samples: usize,
    /// The condition with this M̄ over the samples.
    pub condition: SampledCondition,
}

fn bad(key: &str, value: String, reason: impl Into<String>) -> ExperimentError {
    ExperimentError::Scenario { key: key.into(), value, reason: reason.into() }
}

/// A small deterministic generator (SplitMix64) for the random configurations.
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A joint's sampling interval: its limits, ±π for an unlimited one.
fn interval(lo: f64, hi: f64) -> (f64, f64) {
    (
        if lo.is_finite() { lo } else { -std::f64::consts::PI },
        if hi.is_finite() { hi } else { std::f64::consts::PI },
    )
}

/// A task hierarchy's kinematic path: the configurations q(t) of [`kinematic_path`].
#[derive(Clone, Debug)]
pub struct KinematicPath {
    /// One configuration every `interval`, from q0 at t = 0 to the duration.
    pub configurations: Vec<Vec<f64>>,
    /// Their spacing, s.
    pub interval: f64,
    /// Integration steps at which a joint limit (position or velocity) clamped the path.
    pub clamped_steps: usize,
}

/// The damped least-squares inverse of `a` (m × n) and the projector onto its row space, from
/// one SVD: each singular value σ is inverted as σ/(σ² + λ²), λ² = λ₀² + λ_s²·(1 − (σ/σ_s)²)
/// below σ_s = [`PATH_SINGULAR`] (λ_s = [`PATH_DAMPING`], λ₀ = [`PATH_DAMPING_FLOOR`]), so the
/// inverse stays bounded through a singularity; the projector keeps the directions with
/// σ > 10⁻⁹ (the exact pseudo-inverse's A⁺A).
fn damped_inverse_and_row_projector(a: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let (m, n) = a.shape();
    let svd = a.clone().svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return (DMatrix::zeros(n, m), DMatrix::zeros(n, n));
    };
    let mut inverse = DMatrix::zeros(n, m);
    let mut projector = DMatrix::zeros(n, n);
    for (k, &sigma) in svd.singular_values.iter().enumerate() {
        let shortfall = (1.0 - (sigma / PATH_SINGULAR).powi(2)).max(0.0);
        let lambda2 = PATH_DAMPING_FLOOR.powi(2) + PATH_DAMPING.powi(2) * shortfall;
        let v = vt.row(k).transpose();
        inverse += (sigma / (sigma * sigma + lambda2)) * &v * u.column(k).transpose();
        if sigma > 1e-9 {
            projector += &v * v.transpose();
        }
    }
    (inverse, projector)
}

/// The kinematic path of a task reference from `q0`: prioritized differential inverse kinematics
/// (Siciliano–Slotine), q̇ = Σᵢ (JᵢPᵢ₋₁)^#(ẋ_d,i − K·x̃ᵢ − Jᵢq̇ᵢ₋₁), q̇ᵢ the sum up to level i,
/// P₀ = I and Pᵢ = Pᵢ₋₁ − (JᵢPᵢ₋₁)⁺(JᵢPᵢ₋₁) the projector onto the null space of levels 1 … i,
/// with damped least-squares inverses (^#, [`damped_inverse_and_row_projector`]) and K =
/// [`PATH_GAIN`]; J, x̃ (the controllers' error chart: x − x_d, for an orientation
/// log(R·R_dᵀ)) and ẋ_d are [`Tasks::evaluate`]'s on `model`. Integrated by explicit Euler with
/// step [`PATH_STEP`] over 0 … `duration`, each joint's velocity clamped to the model's velocity
/// limit and its position to `position_limits`; one configuration kept every [`PATH_INTERVAL`]
/// (at most [`PATH_MAX_SAMPLES`], evenly spaced), t = 0 first.
///
/// What it is not: the closed-loop run. It is a first-order kinematic tracker with perfect
/// velocity control — no dynamics, no torque limits, no inequality tasks, no controller gains or
/// horizon — so where a run lags, saturates or is held by a bound, its q(t) differs from this
/// path, and a joint limit clamps the path where the tasks would cross it. It samples the
/// configurations the tasks ask for; `tdectl tde --check` runs the scenario to see the ones the
/// controller reaches.
pub fn kinematic_path(
    model: &Model,
    reference: &dyn tdectl_sim::reference::Reference,
    q0: &[f64],
    duration: f64,
    position_limits: &[(f64, f64)],
) -> ExperimentResult<KinematicPath> {
    let n = model.nv();
    if q0.len() != n || position_limits.len() != n {
        return Err(bad(
            "initial_q",
            format!("{q0:?}"),
            format!("{} entries, the robot has {n} joints", q0.len()),
        ));
    }
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(bad("duration", format!("{duration}"), "must be finite and ≥ 0"));
    }
    let mut sample = reference.template();
    let unit = vec![1.0; sample.tasks.len()];
    let tasks = Tasks::from_reference(model, &sample, &unit, &unit)?;
    let mut state = tasks.state();
    let velocity_limit: Vec<f64> =
        model.velocity_limits().map(|v| if v.is_finite() && v > 0.0 { v } else { f64::INFINITY }).collect();
    let steps = (duration / PATH_STEP).ceil().max(0.0) as usize;
    let h = if steps > 0 { duration / steps as f64 } else { 0.0 };
    // Keep every `every`-th step: PATH_INTERVAL, or wider to stay within PATH_MAX_SAMPLES.
    let every =
        ((PATH_INTERVAL / PATH_STEP).round() as usize).max(steps.div_ceil(PATH_MAX_SAMPLES - 1)).max(1);
    let zero = vec![0.0; n];
    let mut q = DVector::from_column_slice(q0);
    let mut configurations = vec![q0.to_vec()];
    let mut clamped_steps = 0;
    for k in 0..steps {
        reference.sample(k as f64 * h, &mut sample);
        tasks.evaluate(q.as_slice(), &zero, &sample, &mut state)?;
        let mut qdot = DVector::zeros(n);
        let mut p = DMatrix::<f64>::identity(n, n);
        for l in 0..tasks.levels() {
            let rows = tasks.level_rows(l);
            if rows.is_empty() {
                continue;
            }
            let j = state.jacobian.rows(rows.start, rows.len()).clone_owned();
            let desired = state.target_velocity.rows(rows.start, rows.len())
                - PATH_GAIN * state.error.rows(rows.start, rows.len());
            let a = &j * &p;
            let (inverse, row_space) = damped_inverse_and_row_projector(&a);
            qdot += inverse * (desired - &j * &qdot);
            p -= row_space;
        }
        let mut clamped = false;
        for i in 0..n {
            let v = qdot[i].clamp(-velocity_limit[i], velocity_limit[i]);
            let (lo, hi) = position_limits[i];
            let next = q[i] + h * v;
            let c = if next < lo {
                lo
            } else if next > hi {
                hi
            } else {
                next
            };
            clamped |= v != qdot[i] || c != next;
            q[i] = c;
        }
        clamped_steps += usize::from(clamped);
        if q.iter().any(|x| !x.is_finite()) {
            return Err(bad(
                "tasks",
                format!("t = {:.3} s", k as f64 * h),
                "the kinematic path left the finite numbers",
            ));
        }
        if (k + 1) % every == 0 || k + 1 == steps {
            configurations.push(q.as_slice().to_vec());
        }
    }
    Ok(KinematicPath { configurations, interval: every as f64 * h, clamped_steps })
}

/// The configurations of the module's rule: along a joint reference; or along the task
/// hierarchy's [`kinematic_path`] on `model` and near the start pose for a task reference; plus
/// `random` within `position_limits`; seeded by `seed`. A task reference whose path cannot be
/// followed (an error of the task model) keeps the start pose and the near-start samples, and says
/// why in the description.
pub fn sample_configurations(
    model: &Model,
    reference: &dyn tdectl_sim::reference::Reference,
    q0: &[f64],
    duration: f64,
    position_limits: &[(f64, f64)],
    random: usize,
    seed: u64,
) -> TdeSamples {
    let mut rng = SplitMix(seed ^ 0x7DE0_7DE0_7DE0_7DE0);
    let mut sample = reference.template();
    let mut configurations = Vec::new();
    let (kind, description);
    let (mut path, mut path_interval, mut near_start) = (0, None, 0);
    if sample.joint.is_some() {
        for k in 0..REFERENCE_SAMPLES {
            let t = duration * k as f64 / (REFERENCE_SAMPLES - 1) as f64;
            reference.sample(t, &mut sample);
            if let Some(j) = &sample.joint {
                configurations.push(j.q.as_slice().to_vec());
            }
        }
        kind = "joint_reference";
        description =
            format!("the joint reference's positions at {REFERENCE_SAMPLES} instants over 0…{duration} s");
    } else {
        let along = match kinematic_path(model, reference, q0, duration, position_limits) {
            Ok(p) => {
                path = p.configurations.len();
                path_interval = Some(p.interval);
                configurations = p.configurations;
                let clamped = if p.clamped_steps > 0 {
                    format!(", a joint limit clamping it at {} of its {PATH_STEP} s steps", p.clamped_steps)
                } else {
                    String::new()
                };
                format!(
                    "the kinematic path of the task hierarchy from the start pose (prioritized differential IK, not the closed-loop run{clamped}): {path} configurations every {:.0} ms over 0…{duration} s",
                    p.interval * 1e3
                )
            }
            Err(e) => {
                configurations.push(q0.to_vec());
                format!("the start pose (no kinematic path: {e})")
            }
        };
        for _ in 0..NEAR_START_SAMPLES {
            configurations.push(
                q0.iter()
                    .zip(position_limits)
                    .map(|(&q, &(lo, hi))| {
                        let (lo, hi) = interval(lo, hi);
                        (q + NEAR_START_RADIUS * (2.0 * rng.uniform() - 1.0)).clamp(lo, hi)
                    })
                    .collect(),
            );
        }
        near_start = NEAR_START_SAMPLES;
        kind = "task_reference";
        description = format!(
            "a task reference: {along}, and {NEAR_START_SAMPLES} configurations within ±{NEAR_START_RADIUS} of the start pose inside the joint limits"
        );
    }
    for _ in 0..random {
        configurations.push(
            position_limits
                .iter()
                .map(|&(lo, hi)| {
                    let (lo, hi) = interval(lo, hi);
                    lo + (hi - lo) * rng.uniform()
                })
                .collect(),
        );
    }
    let description = if random > 0 {
        format!("{description}, and {random} random configurations within the joint limits")
    } else {
        description
    };
    TdeSamples {
        configurations,
        reference: kind.into(),
        description,
        path,
        path_interval,
        near_start,
        random,
    }
}

/// M(q) at each configuration.
pub fn inertias(model: &Model, configurations: &[Vec<f64>]) -> ExperimentResult<Vec<DMatrix<f64>>> {
    let mut data = Data::new(model);
    configurations.iter().map(|q| Ok(crba(model, &mut data, q)?.clone())).collect()
}

/// Check an M̄ diagonal: `n` entries, each finite and > 0; `key` names it in the error.
pub fn check_m_bar(key: &str, m_bar: &[f64], n: usize) -> ExperimentResult<()> {
    if m_bar.len() != n {
        return Err(bad(
            key,
            format!("{m_bar:?}"),
            format!("{} entries, the robot has {n} joints", m_bar.len()),
        ));
    }
    if let Some(i) = m_bar.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(bad(key, format!("{}", m_bar[i]), format!("entry {} must be finite and > 0", i + 1)));
    }
    Ok(())
}

/// The condition of M̄ over the inertias (the first is the start pose).
pub fn condition_over(inertias: &[DMatrix<f64>], m_bar: &[f64]) -> ExperimentResult<SampledCondition> {
    let mut all = Vec::with_capacity(inertias.len());
    for (k, m) in inertias.iter().enumerate() {
        check_m_bar("m_bar", m_bar, m.nrows())?;
        let c = tde_condition(m, m_bar).ok_or_else(|| {
            bad("robot", format!("sample {k}"), "M(q) is not positive definite at this configuration")
        })?;
        all.push(c);
    }
    let first = *all
        .first()
        .ok_or_else(|| bad("reference", "(no samples)".into(), "no configuration to evaluate"))?;
    let lo = all.iter().map(|c| c.eigenvalue_min).fold(f64::INFINITY, f64::min);
    let hi = all.iter().map(|c| c.eigenvalue_max).fold(f64::NEG_INFINITY, f64::max);
    Ok(SampledCondition {
        holds: all.iter().all(|c| c.holds()),
        eigenvalue_min: lo,
        eigenvalue_max: hi,
        margin_low: lo,
        margin_high: 2.0 - hi,
        margin: lo.min(2.0 - hi),
        spectral_radius_max: all.iter().map(|c| c.spectral_radius).fold(0.0, f64::max),
        two_norm_max: all.iter().map(|c| c.two_norm).fold(0.0, f64::max),
        failing: all.iter().filter(|c| !c.holds()).count(),
        at_start: first.into(),
    })
}

/// σ_q̈ per joint, rad/s² RMS, of the sensors (module docs), at least [`QDD_NOISE_FLOOR`].
pub fn qdd_noise_std(settings: &SensorSettings, dt: f64) -> ExperimentResult<Vec<f64>> {
    let gain = impulse_energy(settings.differentiation, dt)?;
    Ok(settings
        .quantization
        .iter()
        .zip(&settings.noise_std)
        .map(|(&d, &s)| ((d * d / 12.0 + s * s) * gain).sqrt().max(QDD_NOISE_FLOOR))
        .collect())
}

/// Σₖ hₖ² of the q̈ estimate's impulse response, from the sensor chain itself.
fn impulse_energy(differentiation: Differentiation, dt: f64) -> ExperimentResult<f64> {
    if differentiation == Differentiation::Exact {
        return Ok(0.0);
    }
    let settings = SensorSettings { differentiation, ..SensorSettings::ideal(1) };
    let mut sensors = Sensors::new(settings, 1)?;
    let mut sum = 0.0;
    for k in 0..200_000usize {
        let q = if k == 2 { 1.0 } else { 0.0 };
        let a = sensors.measure(k as f64 * dt, &[q], &[0.0], dt)?.a[0];
        sum += a * a;
        if k > 10 && a.abs() * dt * dt < 1e-12 {
            break;
        }
    }
    Ok(sum)
}

/// M̄ᵢ = min(s·cᵢ, capᵢ).
fn m_bar_for(shape: &[f64], cap: &[f64], s: f64) -> Vec<f64> {
    shape.iter().zip(cap).map(|(c, cap)| (s * c).min(*cap)).collect()
}

/// The scale s with the largest margin for `shape` under `cap` (module docs).
fn scale_for(inertias: &[DMatrix<f64>], shape: &[f64], cap: &[f64]) -> ExperimentResult<f64> {
    let n = shape.len();
    if let Some(i) = shape.iter().position(|c| !(c.is_finite() && *c > 0.0)) {
        return Err(bad(
            "robot",
            format!("M[{i}][{i}] = {}", shape[i]),
            "joint moves no inertia: no M̄ for it",
        ));
    }
    // λ_min + λ_max − 2 over the samples, nondecreasing in s.
    let balance = |s: f64| -> ExperimentResult<f64> {
        let c = condition_over(inertias, &m_bar_for(shape, cap, s))?;
        Ok(c.eigenvalue_min + c.eigenvalue_max - 2.0)
    };
    // Every cap reached at s_cap.
    let s_cap = (0..n).map(|i| cap[i] / shape[i]).fold(0.0, f64::max);
    let mut hi = 1.0;
    while balance(hi)? < 0.0 && hi < s_cap && hi < 1e12 {
        hi *= 2.0;
    }
    if balance(hi.min(s_cap))? < 0.0 {
        return Ok(s_cap);
    }
    let (mut lo, mut hi) = (0.0, hi.min(s_cap));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if balance(mid)? < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// The suggested M̄ for these inertias (module docs): `torque_limit` and `qdd_noise` per joint,
/// `budget` a fraction of the torque limit.
pub fn suggest_m_bar(
    inertias: &[DMatrix<f64>],
    qdd_noise: &[f64],
    torque_limit: &[f64],
    budget: f64,
) -> ExperimentResult<MBarSuggestion> {
    if !(budget.is_finite() && budget > 0.0) {
        return Err(bad(
            "noise_budget",
            format!("{budget}"),
            "must be finite and > 0 (a fraction of the torque limit)",
        ));
    }
    let n = inertias.first().map_or(0, |m| m.nrows());
    if n == 0 {
        return Err(bad("reference", "(no samples)".into(), "no configuration to evaluate"));
    }
    let cap: Vec<f64> = (0..n)
        .map(|i| {
            let t = torque_limit[i];
            if t.is_finite() && t > 0.0 {
                budget * t / qdd_noise[i]
            } else {
                f64::INFINITY
            }
        })
        .collect();
    // Two shapes: the smallest M_ii(q), and the smallest 1/(M(q)⁻¹)_ii (the inertia joint i
    // feels with the others free; it scales M⁻¹ to a unit diagonal, within a factor n of the
    // best diagonal scaling's condition number, van der Sluis). The larger margin wins.
    let diagonal: Vec<f64> =
        (0..n).map(|i| inertias.iter().map(|m| m[(i, i)]).fold(f64::INFINITY, f64::min)).collect();
    let inverses: Vec<DMatrix<f64>> = inertias
        .iter()
        .map(|m| m.clone().cholesky().map(|c| c.inverse()))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("robot", "M(q)".into(), "not positive definite at a sampled configuration"))?;
    let effective: Vec<f64> =
        (0..n).map(|i| inverses.iter().map(|m| 1.0 / m[(i, i)]).fold(f64::INFINITY, f64::min)).collect();
    let mut best: Option<(f64, Vec<f64>, f64, &str)> = None;
    for (shape, rule) in [(effective, "min_q 1/(M(q)⁻¹)_ii"), (diagonal, "min_q M_ii(q)")] {
        let s = scale_for(inertias, &shape, &cap)?;
        let margin = condition_over(inertias, &m_bar_for(&shape, &cap, s))?.margin;
        if best.as_ref().map_or(true, |b| margin > b.0) {
            best = Some((margin, shape, s, rule));
        }
    }
    let Some((_, shape, s, rule)) = best else {
        return Err(bad("robot", "M(q)".into(), "no M̄ shape could be scaled"));
    };
    let m_bar = m_bar_for(&shape, &cap, s);
    let condition = condition_over(inertias, &m_bar)?;
    let binding = (0..n)
        .map(|i| if s * shape[i] >= cap[i] { "noise_budget" } else { "stability_margin" }.to_string())
        .collect();
    Ok(MBarSuggestion {
        torque_noise: (0..n).map(|i| m_bar[i] * qdd_noise[i]).collect(),
        method: format!(
            "M̄ᵢ = min(s·cᵢ, {budget}·τ_max,i/σ_q̈,i), cᵢ = {rule}, with s maximizing the margin min(λ_min, 2 − λ_max) of M(q)⁻¹M̄ over {} configurations (tdectl tde, docs/scenarios.md)",
            inertias.len()
        ),
        m_bar,
        shape_rule: rule.to_string(),
        shape,
        scale: s,
        cap,
        binding,
        qdd_noise: qdd_noise.to_vec(),
        noise_budget: budget,
        samples: inertias.len(),
        condition,
    })
}

/// What `tdectl tde` reports for a scenario.
#[derive(Clone, Debug, Serialize)]
pub struct TdeTuning {
    /// Scenario name.
    pub scenario: String,
    /// Robot.
    pub robot: String,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// The configurations (their count and rule).
    pub samples: TdeSamplesInfo,
    /// Where M̄ given comes from: `"--m-bar"`, `"controller"` or `null` (none).
    pub m_bar_given_source: Option<String>,
    /// M̄ given (the `--m-bar`, or the controller's own), if any.
    pub m_bar_given: Option<Vec<f64>>,
    /// Its condition over the samples.
    pub condition_given: Option<SampledCondition>,
    /// M_ii over the samples per joint: [min, max].
    pub m_diagonal_range: Vec<[f64; 2]>,
    /// Torque limit per joint.
    pub torque_limit: Vec<f64>,
    /// The suggestion.
    pub suggested: MBarSuggestion,
}

/// The samples without their configurations.
#[derive(Clone, Debug, Serialize)]
pub struct TdeSamplesInfo {
    /// Count.
    pub count: usize,
    /// `"joint_reference"` or `"task_reference"`.
    pub reference: String,
    /// How they were taken.
    pub description: String,
    /// Of which along the task hierarchy's kinematic path (0 for a joint reference).
    pub path: usize,
    /// Their interval, s (`None` for a joint reference).
    pub path_interval: Option<f64>,
    /// Of which near the start pose (0 for a joint reference).
    pub near_start: usize,
    /// Of which random within the joint limits.
    pub random: usize,
}

/// The suggested M̄ for a TDE controller whose scenario gives none on a robot without the
/// dissertation's: computed the first time a builder asks (an omitted `m_bar`/`g_bar`), never
/// for a scenario that gives its M̄; `None` where no suggestion applies.
pub(crate) struct LazySuggestion<'a> {
    inputs: Option<&'a TuningInputs<'a>>,
    cell: std::cell::OnceCell<Result<MBarSuggestion, String>>,
}

impl<'a> LazySuggestion<'a> {
    /// Offered from `inputs`, or (`None`) not at all.
    pub(crate) fn new(inputs: Option<&'a TuningInputs<'a>>) -> Self {
        Self { inputs, cell: std::cell::OnceCell::new() }
    }

    /// The suggestion (the default budget, no random samples), or why there is none.
    pub(crate) fn get(&self) -> Option<&Result<MBarSuggestion, String>> {
        let inputs = self.inputs?;
        Some(self.cell.get_or_init(|| {
            inputs.suggest(0, DEFAULT_NOISE_BUDGET).map(|(_, _, m)| m).map_err(|e| e.to_string())
        }))
    }

    /// The suggestion, if a builder took it.
    pub(crate) fn taken(self) -> Option<MBarSuggestion> {
        self.cell.into_inner().and_then(Result::ok)
    }
}

/// The inputs of the tuning a scenario gives (built and checked as for a run).
pub(crate) struct TuningInputs<'a> {
    pub(crate) model: &'a Model,
    pub(crate) reference: &'a dyn tdectl_sim::reference::Reference,
    pub(crate) q0: &'a [f64],
    pub(crate) duration: f64,
    pub(crate) seed: u64,
    pub(crate) position_limits: &'a [(f64, f64)],
    pub(crate) torque_limit: &'a [f64],
    pub(crate) sensors: &'a SensorSettings,
    pub(crate) sample_time: f64,
}

impl TuningInputs<'_> {
    /// The samples, their inertias and the suggestion.
    pub(crate) fn suggest(
        &self,
        random: usize,
        budget: f64,
    ) -> ExperimentResult<(TdeSamples, Vec<DMatrix<f64>>, MBarSuggestion)> {
        let samples = sample_configurations(
            self.model,
            self.reference,
            self.q0,
            self.duration,
            self.position_limits,
            random,
            self.seed,
        );
        let m = inertias(self.model, &samples.configurations)?;
        let sigma = qdd_noise_std(self.sensors, self.sample_time)?;
        let mut suggestion = suggest_m_bar(&m, &sigma, self.torque_limit, budget)?;
        suggestion.method = format!("{}; the configurations: {}", suggestion.method, samples.description);
        Ok((samples, m, suggestion))
    }
}

/// The robots whose TDE controllers have the dissertation's M̄ (ḡ) by default, with their joint
/// count.
pub fn has_dissertation_m_bar(robot: &str, n: usize) -> bool {
    matches!((robot, n), ("planar3" | "planar3_vertical", 3) | ("iiwa14", 7))
}

/// The configurations `tdectl tde` evaluates for a scenario (its rule, module docs), with `random`
/// more within the joint limits: the model, reference, start pose and limits built as for a run.
pub fn scenario_samples(loaded: &crate::LoadedScenario, random: usize) -> ExperimentResult<TdeSamples> {
    crate::build::with_tuning_inputs(loaded, |inputs, _| {
        Ok(sample_configurations(
            inputs.model,
            inputs.reference,
            inputs.q0,
            inputs.duration,
            inputs.position_limits,
            random,
            inputs.seed,
        ))
    })
}

/// The report of `tdectl tde`: the condition of `m_bar` (else the controller's own M̄, if it uses
/// TDE) and the suggestion, over the scenario's configurations plus `random` within the limits.
pub fn tde_tuning(
    loaded: &crate::LoadedScenario,
    m_bar: Option<Vec<f64>>,
    random: usize,
    budget: f64,
) -> ExperimentResult<TdeTuning> {
    crate::build::with_tuning_inputs(loaded, |inputs, controller_m_bar| {
        let n = inputs.model.nv();
        if let Some(m) = &m_bar {
            check_m_bar("--m-bar", m, n)?;
        }
        let (samples, m, suggested) = inputs.suggest(random, budget)?;
        let (source, given) = match (m_bar, controller_m_bar) {
            (Some(m), _) => (Some("--m-bar".to_string()), Some(m)),
            (None, Some(m)) => (Some("controller".to_string()), Some(m)),
            (None, None) => (None, None),
        };
        let condition_given = given.as_ref().map(|g| condition_over(&m, g)).transpose()?;
        let range = (0..n)
            .map(|i| {
                let d = m.iter().map(|m| m[(i, i)]);
                [d.clone().fold(f64::INFINITY, f64::min), d.fold(f64::NEG_INFINITY, f64::max)]
            })
            .collect();
        Ok(TdeTuning {
            scenario: loaded.name.clone(),
            robot: loaded.scenario.robot.clone(),
            joint_names: inputs.model.joint_names().map(str::to_string).collect(),
            samples: TdeSamplesInfo {
                count: samples.configurations.len(),
                reference: samples.reference,
                description: samples.description,
                path: samples.path,
                path_interval: samples.path_interval,
                near_start: samples.near_start,
                random: samples.random,
            },
            m_bar_given_source: source,
            m_bar_given: given,
            condition_given,
            m_diagonal_range: range,
            torque_limit: inputs.torque_limit.to_vec(),
            suggested,
        })
    })
}
