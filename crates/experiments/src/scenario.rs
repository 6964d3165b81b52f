//! Scenario files (TOML): everything one run needs, with the dissertation's defaults.
//! The format is documented in docs/scenarios.md. Unknown keys and wrong types are errors that
//! name the key; `--set key.path=value` overrides any key before the file is checked.

use crate::error::{ExperimentError, ExperimentResult};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::controllers::{
    AbsSpec, AismcSpec, AsmcSpec, ComputedTorqueSpec, ControllerSpec, HimpcSpec, IbsSpec, ImpcSpec, PdSpec,
    TaskBaselineSpec, TdcSpec,
};

/// A scenario.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name of the run (default: the file name without extension).
    #[serde(default)]
    pub name: Option<String>,
    /// One line of description.
    #[serde(default)]
    pub description: Option<String>,
    /// Built-in robot name or a URDF path (relative to the scenario file).
    pub robot: String,
    /// Joints of `robot` fixed at these positions, rad or m (docs/scenarios.md, `lock`): the run's
    /// model, plant and controller see the reduced robot.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub lock: std::collections::BTreeMap<String, f64>,
    /// Run length, s.
    pub duration: f64,
    /// Sampling period T_s, s.
    #[serde(default = "default_sample_time")]
    pub sample_time: f64,
    /// Seed of every random draw of the run.
    #[serde(default)]
    pub seed: u64,
    /// Initial joint positions (default: the reference's start).
    #[serde(default)]
    pub initial_q: Option<Vec<f64>>,
    /// Plant options.
    #[serde(default)]
    pub plant: PlantSpec,
    /// Sensor options.
    #[serde(default)]
    pub sensors: SensorSpec,
    /// The reference (omitted with `[[tasks]]`, whose entries carry their own).
    #[serde(default = "ReferenceSpec::tasks")]
    pub reference: ReferenceSpec,
    /// A task hierarchy with a reference per task (docs/scenarios.md, "Task hierarchies").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tasks: Vec<crate::tasks::TaskEntry>,
    /// The controller.
    pub controller: ControllerSpec,
    /// Limits given to constrained controllers and checked in the summary (default: URDF).
    #[serde(default)]
    pub limits: LimitsSpec,
    /// Metric weights.
    #[serde(default)]
    pub metrics: MetricsSpec,
    /// Divergence bounds.
    #[serde(default)]
    pub divergence: DivergenceSpec,
    /// Faults injected into the loop (docs/scenarios.md, "Faults").
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// The safe action when the controller fails (none: such a run ends `failed`).
    #[serde(default)]
    pub watchdog: Option<WatchdogSpec>,
    /// Thresholds of the run's health checks (status `limits_violated`, warnings).
    #[serde(default)]
    pub health: HealthSpec,
}

fn default_sample_time() -> f64 {
    1e-3
}

/// Plant options.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// RK4 sub-steps per sampling period.
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Clamp commands at the URDF effort limits.
    #[serde(default = "yes")]
    pub saturate: bool,
    /// Friction: `"urdf"` (default), `"none"`, or a table.
    #[serde(default)]
    pub friction: FrictionSpec,
    /// Payload schedule.
    #[serde(default)]
    pub payload: Vec<PayloadSpec>,
    /// External torque disturbances.
    #[serde(default)]
    pub disturbance: Vec<DisturbanceSpec>,
    /// Gravity vector, m/s² (default [0, 0, −9.81]).
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Torque applied before t = 0: `"zero"` (default; the arm is released at q0) or
    /// `"gravity"` (held at rest at q0 by g(q0), as by a previous controller).
    #[serde(default)]
    pub initial_torque: Option<String>,
    /// `"hardware"`: every effect below on, with the built-in robot's documented values
    /// (docs/plant.md), and the `[sensors]` defaults of `quantization`, `latency`, `torque`;
    /// any key given overrides the preset's. None (default): the dissertation's ideal plant.
    #[serde(default)]
    pub preset: Option<String>,
    /// Actuation delay d, periods: the command of sample k acts from period k + d (0).
    #[serde(default)]
    pub actuation_delay: Option<usize>,
    /// The plant's sampling jitter, always on: each period lasts T_s·(1 + u), |u| ≤ this (0).
    #[serde(default)]
    pub jitter: Option<f64>,
    /// Torque-rate limit of the actuators, N·m/s, one or per joint (`inf`: none, the default).
    #[serde(default)]
    pub torque_rate_limit: Option<ScalarOrVec>,
    /// Standard deviation of the Gaussian motor-torque noise, N·m, drawn per period (0).
    #[serde(default)]
    pub torque_noise_std: Option<ScalarOrVec>,
    /// Position-periodic torque ripple A·sin(2πx/P): `amplitude` (N·m), `period` (rad).
    #[serde(default)]
    pub torque_ripple: Option<RippleSpec>,
    /// The plant's rotor inertia, kg·m², replacing the URDF's in the plant only: one or per
    /// joint, or `"urdf"` (the default).
    #[serde(default)]
    pub armature: Option<ArmatureSpec>,
    /// Rotor inertia added to the URDF's (or to `armature`) in the plant only, kg·m².
    #[serde(default)]
    pub extra_armature: Option<ScalarOrVec>,
    /// Series-elastic joints: `"none"` (the default) or `{ stiffness, damping, motor_inertia }`.
    #[serde(default)]
    pub elasticity: Option<ElasticitySpec>,
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            substeps: default_substeps(),
            saturate: true,
            friction: FrictionSpec::default(),
            payload: vec![],
            disturbance: vec![],
            gravity: None,
            initial_torque: None,
            preset: None,
            actuation_delay: None,
            jitter: None,
            torque_rate_limit: None,
            torque_noise_std: None,
            torque_ripple: None,
            armature: None,
            extra_armature: None,
            elasticity: None,
        }
    }
}

/// Torque ripple A·sin(2πx/P) per joint (x: the joint, or an elastic joint's motor, position).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RippleSpec {
    /// A, N·m, one or per joint.
    #[serde(default)]
    pub amplitude: Option<ScalarOrVec>,
    /// P, rad, one or per joint.
    #[serde(default)]
    pub period: Option<ScalarOrVec>,
}

/// The plant's rotor inertia: `"urdf"` or values.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ArmatureSpec {
    /// `"urdf"`.
    Named(String),
    /// kg·m², one or per joint.
    Values(ScalarOrVec),
}

/// Series-elastic joints: `"none"` or the table.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ElasticitySpec {
    /// `"none"`.
    Named(String),
    /// K, D, B.
    Table(ElasticityTable),
}

/// K, D, B of series-elastic joints (omitted: the preset's; D 0; B the plant's rotor inertia).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ElasticityTable {
    /// K, N·m/rad, one or per joint.
    #[serde(default)]
    pub stiffness: Option<ScalarOrVec>,
    /// D, N·m·s/rad, one or per joint.
    #[serde(default)]
    pub damping: Option<ScalarOrVec>,
    /// B, kg·m², one or per joint.
    #[serde(default)]
    pub motor_inertia: Option<ScalarOrVec>,
    /// The drive's joint-torque feedback gain K_T (dimensionless), one or per joint (0: none).
    #[serde(default)]
    pub torque_gain: Option<ScalarOrVec>,
    /// Its damping D_T on the joint-torque rate, s, one or per joint (0).
    #[serde(default)]
    pub torque_damping: Option<ScalarOrVec>,
}

fn default_substeps() -> usize {
    10
}

fn yes() -> bool {
    true
}

/// Friction of the plant.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum FrictionSpec {
    /// `"urdf"` or `"none"`.
    Named(String),
    /// Explicit values.
    Table(FrictionTable),
}

impl Default for FrictionSpec {
    fn default() -> Self {
        FrictionSpec::Named("urdf".into())
    }
}

/// Explicit friction values (defaults: the URDF's viscous and Coulomb values).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrictionTable {
    /// Viscous coefficients, N·m·s/rad.
    #[serde(default)]
    pub viscous: Option<Vec<f64>>,
    /// Coulomb levels, N·m.
    #[serde(default)]
    pub coulomb: Option<Vec<f64>>,
    /// Smooth-sign velocity scale, rad/s.
    #[serde(default)]
    pub coulomb_velocity: Option<f64>,
    /// Stribeck excess, N·m.
    #[serde(default)]
    pub stribeck: Option<Vec<f64>>,
    /// Stribeck velocity, rad/s.
    #[serde(default)]
    pub stribeck_velocity: Option<f64>,
}

/// A payload attached at `time` and optionally dropped at `drop_at`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Frame (link) name.
    pub frame: String,
    /// Mass, kg.
    pub mass: f64,
    /// Attach time, s.
    #[serde(default)]
    pub time: f64,
    /// Drop time, s.
    #[serde(default)]
    pub drop_at: Option<f64>,
    /// Centre of mass in the frame, m.
    #[serde(default)]
    pub com: Option<[f64; 3]>,
    /// Inertia about the COM in frame axes, rows, kg·m².
    #[serde(default)]
    pub inertia: Option<[[f64; 3]; 3]>,
}

/// An external torque disturbance on one joint.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// Step.
    Step {
        /// Joint index (0-based).
        joint: usize,
        /// Onset, s.
        #[serde(default)]
        start: f64,
        /// N·m.
        magnitude: f64,
    },
    /// Rectangular pulse.
    Impulse {
        /// Joint index.
        joint: usize,
        /// Onset, s.
        start: f64,
        /// N·m.
        magnitude: f64,
        /// s.
        width: f64,
    },
    /// Sinusoid.
    Sinusoid {
        /// Joint index.
        joint: usize,
        /// Onset, s.
        #[serde(default)]
        start: f64,
        /// N·m.
        amplitude: f64,
        /// Hz.
        frequency_hz: f64,
        /// rad.
        #[serde(default)]
        phase: f64,
    },
    /// Band-limited Gaussian noise.
    Noise {
        /// Joint index.
        joint: usize,
        /// Onset, s.
        #[serde(default)]
        start: f64,
        /// Standard deviation, N·m.
        std: f64,
        /// Hz.
        bandwidth_hz: f64,
    },
}

/// Sensor options.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Encoder resolution, rad per count (one value for all joints, or one per joint; default
    /// the dissertation's 1.25×10⁻³ deg, or the robot's under `plant.preset = "hardware"`).
    #[serde(default)]
    pub quantization: Option<ScalarOrVec>,
    /// Gaussian position noise standard deviation, rad.
    #[serde(default = "zero")]
    pub noise_std: ScalarOrVec,
    /// `"backward_difference"` (Sec. 2.4.1, default) or `"low_pass"` (labelled filtered).
    #[serde(default = "default_differentiation")]
    pub differentiation: String,
    /// Cut-off of the low-pass estimate, Hz.
    #[serde(default)]
    pub cutoff_hz: Option<f64>,
    /// Measurement latency l, periods: the measurement delivered at k is the reading of k − l (0).
    #[serde(default)]
    pub latency: Option<usize>,
    /// The torque reported as τ₀: `"applied"` (default), `"commanded"` or `"joint_sensor"`.
    #[serde(default)]
    pub torque: Option<String>,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self {
            quantization: None,
            noise_std: zero(),
            differentiation: default_differentiation(),
            cutoff_hz: None,
            latency: None,
            torque: None,
        }
    }
}

/// The dissertation's encoder resolution (Sec. 2.4): 1.25×10⁻³ deg per count.
pub(crate) fn default_quantization() -> ScalarOrVec {
    ScalarOrVec::Scalar(1.25e-3_f64.to_radians())
}

fn zero() -> ScalarOrVec {
    ScalarOrVec::Scalar(0.0)
}

fn default_differentiation() -> String {
    "backward_difference".into()
}

/// One value for every joint, or one per joint.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ScalarOrVec {
    /// Same for all joints.
    Scalar(f64),
    /// Per joint.
    Vec(Vec<f64>),
}

impl ScalarOrVec {
    /// Expand to `n` values; an error names `field` when the length is wrong.
    pub fn expand(&self, field: &str, n: usize) -> ExperimentResult<Vec<f64>> {
        match self {
            ScalarOrVec::Scalar(v) => Ok(vec![*v; n]),
            ScalarOrVec::Vec(v) if v.len() == n => Ok(v.clone()),
            ScalarOrVec::Vec(v) => Err(ExperimentError::Scenario {
                key: field.to_string(),
                value: format!("{v:?}"),
                reason: format!("needs {n} entries (one per joint) or a single number"),
            }),
        }
    }
}

/// `limits.position`: one value (±v), one per joint (±vᵢ), or one `[lower, upper]` pair per joint.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum PositionLimitSpec {
    /// ±v for all joints.
    Scalar(f64),
    /// ±vᵢ per joint.
    Vec(Vec<f64>),
    /// [lowerᵢ, upperᵢ] per joint.
    Pairs(Vec<Vec<f64>>),
}

/// The reference (see docs/scenarios.md for each kind's keys).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// q_c + A sin(2π φ(t)/T), started at rest.
    JointSinusoid {
        /// q_c, rad (default docs/ARCHITECTURE.md's [0, 0, 0.6]).
        #[serde(default)]
        center: Option<Vec<f64>>,
        /// A, rad (default [0.5, 0.2, 0.8]).
        #[serde(default)]
        amplitude: Option<Vec<f64>>,
        /// T, s (default 5).
        #[serde(default)]
        period: Option<f64>,
        /// Start-up ramp, s (default 1).
        #[serde(default)]
        ramp: Option<f64>,
    },
    /// Constant joint target.
    SetPoint {
        /// rad.
        q: Vec<f64>,
    },
    /// Joint waypoints.
    JointWaypoints {
        /// s, strictly increasing.
        times: Vec<f64>,
        /// One row per time, rad.
        positions: Vec<Vec<f64>>,
        /// `"minimum_jerk"` (default) or `"quintic"`.
        #[serde(default)]
        profile: Option<String>,
    },
    /// Cartesian waypoints of a frame origin.
    CartesianWaypoints {
        /// Frame name.
        frame: String,
        /// s.
        times: Vec<f64>,
        /// World positions, m.
        positions: Vec<[f64; 3]>,
        /// Axes to control (default all: [0, 1, 2]).
        #[serde(default)]
        axes: Option<Vec<usize>>,
    },
    /// A CSV trajectory file.
    Csv {
        /// Path (relative to the scenario file).
        path: PathBuf,
    },
    /// RT1 (planar3): ee circle + small q1 reference.
    Rt1,
    /// RT2 (planar3): ee circle + large, conflicting q1 reference.
    Rt2,
    /// RT3 (planar3): two tangent circles through the straight arm.
    Rt3,
    /// RT4 (iiwa14): TCP circle, orientation hold, q1 sweep.
    Rt4 {
        /// Keep only levels 1 … `levels` (all three by default): for analysis.
        #[serde(default)]
        levels: Option<usize>,
    },
    /// The scenario's `[[tasks]]` (the default when `[reference]` is omitted).
    Tasks,
}

impl ReferenceSpec {
    /// `[reference]` omitted: the `[[tasks]]` entries are the reference.
    pub fn tasks() -> Self {
        Self::Tasks
    }
}

/// One injected fault.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// NaN in a measured quantity of a joint (`field`: `q`, `v`, `a`, `tau_prev`).
    Nan {
        /// Which quantity.
        field: String,
        /// Joint, 0-based.
        joint: usize,
        /// Start, s.
        start: f64,
        /// Duration, s (one sample by default).
        #[serde(default)]
        duration: Option<f64>,
    },
    /// +∞ in a measured quantity of a joint.
    Inf {
        /// Which quantity.
        field: String,
        /// Joint.
        joint: usize,
        /// Start, s.
        start: f64,
        /// Duration, s (one sample).
        #[serde(default)]
        duration: Option<f64>,
    },
    /// The joint's encoder reads `magnitude` too much for `duration` (one sample by default).
    Spike {
        /// Joint.
        joint: usize,
        /// Start, s.
        start: f64,
        /// Bias, rad or m.
        magnitude: f64,
        /// Duration, s.
        #[serde(default)]
        duration: Option<f64>,
    },
    /// The joint's encoder jumps by `magnitude` at `start` and stays off.
    Offset {
        /// Joint.
        joint: usize,
        /// Start, s.
        start: f64,
        /// Offset, rad or m.
        magnitude: f64,
    },
    /// Samples dropped: the last measurement is repeated for `duration` (one sample by default).
    Drop {
        /// Start, s.
        start: f64,
        /// Duration, s.
        #[serde(default)]
        duration: Option<f64>,
    },
    /// Sampling jitter: each period lasts T_s·(1 + u), |u| ≤ `fraction`.
    Jitter {
        /// Largest relative deviation, in (0, 1).
        fraction: f64,
        /// Start, s (0).
        #[serde(default)]
        start: f64,
        /// Duration, s (to the end).
        #[serde(default)]
        duration: Option<f64>,
    },
}

/// The watchdog: what to command when the controller fails.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogSpec {
    /// `"hold"` (the last good torque), `"ramp_to_zero"` or `"damped_stop"`.
    pub action: String,
    /// Ramp time of `ramp_to_zero`, s (0.5).
    #[serde(default)]
    pub ramp_time: Option<f64>,
    /// D of `damped_stop`, N·m·s/rad, per joint or one (1).
    #[serde(default)]
    pub damping: Option<ScalarOrVec>,
    /// A step longer than this counts as failed, µs (none).
    #[serde(default)]
    pub deadline_us: Option<f64>,
}

/// Limits given to constrained controllers and checked in the summary.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Position limit, rad or m: one value (±v), one per joint (±vᵢ) or one `[lower, upper]`
    /// pair per joint (default: the URDF's lower/upper). Must lie inside the URDF's.
    #[serde(default)]
    pub position: Option<PositionLimitSpec>,
    /// Velocity limit, rad/s or m/s, one or per joint (default: URDF; at most the URDF's).
    #[serde(default)]
    pub velocity: Option<ScalarOrVec>,
    /// Torque limit, N·m or N, one or per joint (default: URDF effort; at most the URDF's).
    #[serde(default)]
    pub torque: Option<ScalarOrVec>,
    /// Accept position, velocity and torque limits looser than the URDF's (default false: an
    /// error); each such limit is then named in the summary's `limits_beyond_urdf`.
    #[serde(default)]
    pub allow_beyond_urdf: bool,
    /// Torque-rate limit of the commands, N·m/s, one or per joint (default: none).
    #[serde(default)]
    pub torque_rate: Option<ScalarOrVec>,
    /// A controller step longer than this counts as a deadline miss, µs (default: half of
    /// `sample_time`).
    #[serde(default)]
    pub step_time_us: Option<f64>,
}

/// Weights of the average costs.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Block weights of E = [e(k), ė(k), e(k−1), ė(k−1)] in (3.63) (Sec. 3.4.1: 500, 10, 50, 1).
    #[serde(default = "default_cost_q")]
    pub cost_q: [f64; 4],
    /// Weight of ‖Δτ‖² in (3.63) (Sec. 3.4.1: 5).
    #[serde(default = "default_cost_r")]
    pub cost_r: f64,
    /// Weight of ‖e(xᵢ)‖² in (4.36) (Sec. 4.5.1: 200).
    #[serde(default = "default_task_q")]
    pub task_q: f64,
    /// Weight of ‖Δτ‖² in (4.36) (Sec. 4.5.1: 10).
    #[serde(default = "default_task_r")]
    pub task_r: f64,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        Self {
            cost_q: default_cost_q(),
            cost_r: default_cost_r(),
            task_q: default_task_q(),
            task_r: default_task_r(),
        }
    }
}

fn default_cost_q() -> [f64; 4] {
    [500.0, 10.0, 50.0, 1.0]
}
fn default_cost_r() -> f64 {
    5.0
}
fn default_task_q() -> f64 {
    200.0
}
fn default_task_r() -> f64 {
    10.0
}

/// When a run counts as diverged.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceSpec {
    /// Joint beyond its position limits by more than this, rad.
    #[serde(default = "default_margin")]
    pub position_margin: f64,
    /// Joint faster than this many times its velocity limit.
    #[serde(default = "default_velocity_factor")]
    pub velocity_factor: f64,
}

impl Default for DivergenceSpec {
    fn default() -> Self {
        Self { position_margin: default_margin(), velocity_factor: default_velocity_factor() }
    }
}

fn default_margin() -> f64 {
    0.5
}
fn default_velocity_factor() -> f64 {
    10.0
}

/// Thresholds of the health checks (docs/scenarios.md, `[health]`); omitted: the defaults of
/// `HealthThresholds` in the health module. A value looser than the default is used, and the run
/// gets a `health_loosened` warning naming it.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HealthSpec {
    /// `limits_violated` when a joint's largest excess of a position or velocity limit is more
    /// than this fraction of the limit (position: of the range's half-width) (0.05).
    #[serde(default)]
    pub limit_excess: Option<f64>,
    /// … or when it is beyond that limit for more than this in total, s (0.05).
    #[serde(default)]
    pub limit_time: Option<f64>,
    /// `position_excess` / `velocity_excess` when a smaller excess is more than this fraction of
    /// the limit (0: any excess).
    #[serde(default)]
    pub excess_warning: Option<f64>,
    /// `torque_chatter` when the RMS of τ(k) − τ(k−1) is more than this fraction of the joint's
    /// torque limit.
    #[serde(default)]
    pub torque_chatter: Option<f64>,
    /// `at_velocity_limit` when a joint is within 1 % of its velocity limit for more than this
    /// fraction of the run.
    #[serde(default)]
    pub at_velocity_limit: Option<f64>,
    /// `at_torque_limit` when a joint's command is at its torque limit for more than this
    /// fraction of the run.
    #[serde(default)]
    pub at_torque_limit: Option<f64>,
    /// `null_space_drift` when the RMS joint velocity in the null space of the stacked task
    /// Jacobians is more than this, rad/s.
    #[serde(default)]
    pub null_space_drift: Option<f64>,
    /// `qp_softened` when more steps than this softened their state constraints (0).
    #[serde(default)]
    pub qp_softened: Option<f64>,
    /// `qp_fallback` when more steps than this fell back on the last plan (0).
    #[serde(default)]
    pub qp_fallback: Option<f64>,
    /// `tde_unstable` when an eigenvalue of M(q)⁻¹M̄ exceeds this (2, the TDE stability bound).
    #[serde(default)]
    pub tde_eigenvalue: Option<f64>,
    /// `task_unreachable` when a position task's error stays above this over the second half of
    /// the run, m.
    #[serde(default)]
    pub task_error_position: Option<f64>,
    /// … an orientation or joint task's, rad.
    #[serde(default)]
    pub task_error_angle: Option<f64>,
}

impl HealthSpec {
    /// Every key with its value, in the documented order.
    pub fn entries(&self) -> [(&'static str, Option<f64>); 12] {
        [
            ("limit_excess", self.limit_excess),
            ("limit_time", self.limit_time),
            ("excess_warning", self.excess_warning),
            ("torque_chatter", self.torque_chatter),
            ("at_velocity_limit", self.at_velocity_limit),
            ("at_torque_limit", self.at_torque_limit),
            ("null_space_drift", self.null_space_drift),
            ("qp_softened", self.qp_softened),
            ("qp_fallback", self.qp_fallback),
            ("tde_eigenvalue", self.tde_eigenvalue),
            ("task_error_position", self.task_error_position),
            ("task_error_angle", self.task_error_angle),
        ]
    }
}

/// A scenario read from a file, with the directory relative paths start from.
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    /// The checked scenario.
    pub scenario: Scenario,
    /// Name (explicit, or the file stem).
    pub name: String,
    /// Directory of the file.
    pub base_dir: PathBuf,
}

/// Apply `key.path=value` overrides to a TOML document.
pub fn apply_overrides(doc: &mut toml::Table, overrides: &[String]) -> ExperimentResult<()> {
    for o in overrides {
        let (path, raw) = o.split_once('=').ok_or_else(|| ExperimentError::Scenario {
            key: "--set".into(),
            value: o.clone(),
            reason: "expected key.path=value".into(),
        })?;
        let path = path.trim();
        if path.is_empty() || path.split('.').any(str::is_empty) {
            return Err(ExperimentError::Scenario {
                key: "--set".into(),
                value: o.clone(),
                reason: "empty key".into(),
            });
        }
        // A TOML value if it parses as one (numbers, arrays, booleans, quoted strings), else a string.
        let value: toml::Value = match format!("v = {raw}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").expect("parsed key"),
            Err(_) => toml::Value::String(raw.trim().to_string()),
        };
        let mut table = &mut *doc;
        let keys: Vec<&str> = path.split('.').collect();
        for (i, k) in keys.iter().enumerate() {
            if i + 1 == keys.len() {
                table.insert(k.to_string(), value.clone());
                break;
            }
            let entry = table.entry(k.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry.as_table_mut().ok_or_else(|| ExperimentError::Scenario {
                key: keys[..=i].join("."),
                value: o.clone(),
                reason: "is not a table, cannot set a key inside it".into(),
            })?;
        }
    }
    Ok(())
}

/// Parse a scenario from TOML text with overrides; `origin` names the file in errors.
pub fn parse_scenario(text: &str, overrides: &[String], origin: &str) -> ExperimentResult<Scenario> {
    let mut doc: toml::Table = text.parse().map_err(|e: toml::de::Error| ExperimentError::Parse {
        file: origin.to_string(),
        message: e.to_string(),
    })?;
    apply_overrides(&mut doc, overrides)?;
    let scenario: Scenario = toml::Value::Table(doc).try_into().map_err(|e: toml::de::Error| {
        ExperimentError::Parse { file: origin.to_string(), message: e.to_string() }
    })?;
    check_numbers(&scenario)?;
    Ok(scenario)
}

/// Read a scenario file.
pub fn load_scenario(path: &Path, overrides: &[String]) -> ExperimentResult<LoadedScenario> {
    let text = tdectl_files::read_to_string(path, tdectl_files::Limit::Scenario)
        .map_err(|e| ExperimentError::Input { path: path.to_path_buf(), message: e.to_string() })?;
    let scenario = parse_scenario(&text, overrides, &path.display().to_string())?;
    let name = scenario
        .name
        .clone()
        .unwrap_or_else(|| path.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned()));
    let base_dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok(LoadedScenario { scenario, name, base_dir })
}

fn positive(key: &str, v: f64) -> ExperimentResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ExperimentError::Scenario {
            key: key.into(),
            value: format!("{v}"),
            reason: "must be positive".into(),
        })
    }
}

/// The checks that do not need the robot.
/// The most sampling periods one run may have (16.7 min at 1 kHz; the log of such a run is a few
/// hundred MB).
pub const MAX_STEPS: f64 = 1e6;

fn check_numbers(s: &Scenario) -> ExperimentResult<()> {
    positive("duration", s.duration)?;
    positive("sample_time", s.sample_time)?;
    if s.sample_time > s.duration {
        return Err(ExperimentError::Scenario {
            key: "sample_time".into(),
            value: format!("{}", s.sample_time),
            reason: format!("longer than the duration {}", s.duration),
        });
    }
    // Every period is logged (preallocated) and the reference is checked at every period:
    // bound the run so that a typo cannot ask for years of simulation or gigabytes of log.
    let steps = s.duration / s.sample_time;
    if steps > MAX_STEPS {
        return Err(ExperimentError::Scenario {
            key: "duration".into(),
            value: format!("{}", s.duration),
            reason: format!(
                "{steps:.3e} periods of {} s; at most {MAX_STEPS:.0e} per run (split it, or lengthen sample_time)",
                s.sample_time
            ),
        });
    }
    if s.plant.substeps > 10_000 {
        return Err(ExperimentError::Scenario {
            key: "plant.substeps".into(),
            value: format!("{}", s.plant.substeps),
            reason: "at most 10000 per period".into(),
        });
    }
    if s.plant.substeps == 0 {
        return Err(ExperimentError::Scenario {
            key: "plant.substeps".into(),
            value: "0".into(),
            reason: "at least 1".into(),
        });
    }
    for (key, periods) in
        [("plant.actuation_delay", s.plant.actuation_delay), ("sensors.latency", s.sensors.latency)]
    {
        if let Some(d) = periods.filter(|d| *d > 1000) {
            return Err(ExperimentError::Scenario {
                key: key.into(),
                value: format!("{d}"),
                reason: "at most 1000 periods".into(),
            });
        }
    }
    if let Some(j) = s.plant.jitter.filter(|j| !(*j >= 0.0 && *j < 1.0)) {
        return Err(ExperimentError::Scenario {
            key: "plant.jitter".into(),
            value: format!("{j}"),
            reason: "a fraction of the period in [0, 1)".into(),
        });
    }
    positive("divergence.position_margin", s.divergence.position_margin)?;
    positive("divergence.velocity_factor", s.divergence.velocity_factor)?;
    for (key, value) in s.health.entries() {
        if let Some(v) = value.filter(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(ExperimentError::Scenario {
                key: format!("health.{key}"),
                value: format!("{v}"),
                reason: "a threshold must be finite and not negative".into(),
            });
        }
    }
    Ok(())
}
