//! What a run reports: `summary.json`.

use crate::health::Warning;
use crate::metrics::{QpStats, StepTimes, Violation};
use serde::Serialize;

/// Violations per limit kind.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Violations {
    /// Joint position limits (true state).
    pub position: Violation,
    /// Joint velocity limits (true state).
    pub velocity: Violation,
    /// Torque limits (the controller's command).
    pub torque: Violation,
}

/// Average costs.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Costs {
    /// (3.63) for a joint-space reference.
    pub joint: Option<f64>,
    /// Its input term ‖Δτ‖²_R alone (the rest is the tracking term ‖E‖²_Q).
    pub joint_input: Option<f64>,
    /// (4.36) per task, in priority order, for a task-space reference.
    pub tasks: Vec<(String, f64)>,
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Robot name.
    pub robot: String,
    /// `ok`, `limits_violated` (an ok run whose true state left a position or velocity limit
    /// beyond the `[health]` tolerance), `diverged`, or `failed: <why>`.
    pub status: String,
    /// Why it diverged, which limit was violated, or when it failed.
    pub status_detail: Option<String>,
    /// Simulated time reached, s.
    pub simulated_time: f64,
    /// Sampling period, s.
    pub sample_time: f64,
    /// Tracked coordinates (joints `q0…`, or task coordinates `ee.x`…).
    pub coordinates: Vec<String>,
    /// Unit of each coordinate (`rad` or `m`).
    pub units: Vec<String>,
    /// RMS tracking error from the measurements (what the dissertation reports), per coordinate.
    pub rms: Vec<f64>,
    /// Max |error| from the measurements.
    pub max_abs: Vec<f64>,
    /// RMS tracking error of the true state.
    pub rms_true: Vec<f64>,
    /// Max |error| of the true state.
    pub max_abs_true: Vec<f64>,
    /// Average costs.
    pub cost: Costs,
    /// Constraint violations.
    pub violations: Violations,
    /// Smoothness of the command: RMS of τ(k) − τ(k−1) per joint, N·m.
    pub delta_tau_rms: Vec<f64>,
    /// Controller time per step, µs.
    pub step_time_us: StepTimes,
    /// The budget a step is measured against, µs: `limits.step_time_us`, default half the
    /// sampling period.
    pub step_time_budget_us: f64,
    /// Steps whose `Controller::step` took longer than `step_time_budget_us` (wall time: varies
    /// from run to run and machine to machine).
    pub deadline_misses: usize,
    /// For controllers that solve QPs (diagnostics `qp_mode`, `qp_iterations`): iterations,
    /// softened and fallback steps.
    pub qp: Option<QpStats>,
    /// The injected faults.
    pub faults: Vec<String>,
    /// What the watchdog did (when the scenario has one).
    pub watchdog: Option<WatchdogStats>,
    /// Largest |τ command| / limit over the run (≤ 1 for every controller).
    pub max_torque_ratio: f64,
    /// Every torque command was finite.
    pub torque_finite: bool,
    /// Wall time of the closed loop, s.
    pub wall_time_s: f64,
    /// What the health checks found below a change of status (docs/scenarios.md, `[health]`).
    pub warnings: Vec<Warning>,
    /// The labelled diagnostic options the scenario turned on (exact differentiation, the TDE
    /// inertia from a model, the plant's hardware effects): a run with any is not the
    /// dissertation's method.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diagnostic_options: Vec<String>,
    /// The scenario's limits looser than the URDF's, allowed by `limits.allow_beyond_urdf`, one
    /// line each (Chapter 3's Table 3.1 velocity of 2 rad/s on planar3's 1.745 rad/s, for one).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub limits_beyond_urdf: Vec<String>,
    /// The M̄ a TDE controller took because the scenario gives no `m_bar`/`g_bar` and the robot
    /// has no dissertation default: the value and how it was found (`tdectl tde`'s suggestion;
    /// docs/scenarios.md, "TDE tuning").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_bar_suggested: Option<crate::tde_tuning::MBarSuggestion>,
    /// What the robot's URDF was accepted with although a check failed (a zero-mass link with
    /// inertia, a placeholder inertia, …; docs/robots.md), one line each: the model is
    /// Pinocchio's reading of the file, and these are worth a look.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub model_warnings: Vec<String>,
    /// On a robot (`tdectl drive`): the connection, the commands the robot did not apply, the
    /// safety limits' work, the robot's cycle as seen here, and how the run stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<crate::drive::DriveStats>,
}

impl Summary {
    /// The closed loop ran to the end (status `ok` or `limits_violated`), as opposed to having
    /// diverged or failed.
    pub fn ran_to_end(&self) -> bool {
        self.status == "ok" || self.status == "limits_violated"
    }

    /// It diverged or failed.
    pub fn stopped(&self) -> bool {
        !self.ran_to_end()
    }
}

/// The budget a controller step is measured against, µs: `limits.step_time_us`, or half the
/// sampling period.
pub(crate) fn step_time_budget_us(s: &crate::scenario::Scenario) -> f64 {
    s.limits.step_time_us.unwrap_or(0.5 * s.sample_time * 1e6)
}

/// How many of `times` (ns) are longer than `budget_us`.
pub(crate) fn deadline_misses(times: &[u64], budget_us: f64) -> usize {
    times.iter().filter(|&&t| t as f64 > budget_us * 1e3).count()
}

/// The watchdog's periods.
#[derive(Clone, Debug, Default, Serialize)]
pub struct WatchdogStats {
    /// Periods in which the controller failed (error or non-finite torque) and the safe action
    /// was commanded.
    pub failed_periods: usize,
    /// Periods over the deadline.
    pub overrun_periods: usize,
    /// First such period, s.
    pub first_at: Option<f64>,
    /// The controller's first error.
    pub first_error: Option<String>,
    /// Periods in which an injected fault acted.
    pub fault_periods: usize,
}
