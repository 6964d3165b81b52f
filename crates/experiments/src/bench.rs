//! Controller timing: run a scenario's closed loop (nothing written) and report the time of
//! `Controller::step` per step and, for controllers that solve QPs, the iterations per step.

use crate::build::{build, Parts};
use crate::error::{ExperimentError, ExperimentResult};
use crate::metrics::StepTimes;
use crate::scenario::LoadedScenario;
use crate::summary::{deadline_misses, step_time_budget_us};
use serde::Serialize;
use std::time::Instant;
use tdectl_sim::{LoopStatus, StepRecord};

/// [`BenchReport::status`] when every repeat ran to its end.
pub const COMPLETED: &str = "completed";

/// The machine a benchmark ran on.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Machine {
    /// CPU model (`model name` of /proc/cpuinfo), or `unknown`.
    pub cpu: String,
    /// Logical cores available to this process.
    pub cores: usize,
}

impl Machine {
    /// The machine this process runs on.
    pub fn detect() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .filter_map(|l| l.split_once(':'))
                    .find(|(k, _)| k.trim() == "model name")
                    .map(|(_, v)| v.trim().to_string())
            })
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "unknown".into());
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self { cpu, cores }
    }
}

/// QP iterations per step (all QPs of a step summed, as the `qp_iterations` diagnostic has it).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct IterationStats {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl IterationStats {
    /// From per-step counts (sorted in place).
    fn from_counts(counts: &mut [f64]) -> Self {
        if counts.is_empty() {
            return Self::default();
        }
        counts.sort_unstable_by(f64::total_cmp);
        let at = |p: f64| counts[((counts.len() - 1) as f64 * p).round() as usize];
        Self { p50: at(0.5), p99: at(0.99), max: counts[counts.len() - 1] }
    }
}

/// What `tdectl bench` reports.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Robot name.
    pub robot: String,
    /// Number of joints.
    pub joints: usize,
    /// Sampling period, s.
    pub sample_time: f64,
    /// Steps run, all repeats together.
    pub steps: usize,
    /// Closed-loop runs (each with a fresh plant and controller).
    pub repeats: usize,
    /// `completed` (every repeat ran to its end), or how the first repeat that did not end
    /// (`diverged: …`, `failed: …`); the statistics are then over the steps that ran. This says
    /// what the timings cover, not whether the run was healthy: `tdectl run` judges that (limits,
    /// health warnings).
    pub status: String,
    /// Time of `Controller::step` per step over all steps of all repeats, µs (`max`: the
    /// longest of all of them).
    pub step_time_us: StepTimes,
    /// The budget a step is measured against, µs (`limits.step_time_us`, default half the
    /// sampling period).
    pub step_time_budget_us: f64,
    /// Steps over that budget, all repeats together.
    pub deadline_misses: usize,
    /// For a controller with a budget per step: steps whose budget ran out (the fallback was
    /// used), all repeats together.
    pub budget_fallback_steps: Option<usize>,
    /// The median step time of each repeat, µs (its spread is the run-to-run jitter).
    pub repeat_p50_us: Vec<f64>,
    /// QP iterations per step, for controllers with a `qp_iterations` diagnostic.
    pub qp_iterations: Option<IterationStats>,
    /// Wall time of all closed loops (plant and sensors included), s.
    pub wall_time_s: f64,
    /// `release` or `debug` (timings of a debug build mean nothing).
    pub profile: String,
    /// Where it ran.
    pub machine: Machine,
}

/// The build profile of this crate: `debug` when debug assertions are on.
fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// Run `loaded`'s closed loop `repeats` times (fresh plant and controller each time; no output
/// written) and collect the controller's step times and QP iterations.
pub fn bench_scenario(loaded: &LoadedScenario, repeats: usize) -> ExperimentResult<BenchReport> {
    if repeats == 0 {
        return Err(ExperimentError::Scenario {
            key: "repeat".into(),
            value: "0".into(),
            reason: "need at least one run".into(),
        });
    }
    let s = &loaded.scenario;
    let steps_per_run = (s.duration / s.sample_time).round() as usize;
    let capacity = steps_per_run.checked_mul(repeats).ok_or_else(|| ExperimentError::Scenario {
        key: "repeat".into(),
        value: repeats.to_string(),
        reason: format!("{repeats} runs of {steps_per_run} steps are too many"),
    })?;
    let reserve_error = |what: &str| {
        ExperimentError::Output(format!("cannot reserve memory for {capacity} {what} ({repeats} runs)"))
    };
    let mut times: Vec<u64> = Vec::new();
    times.try_reserve_exact(capacity).map_err(|_| reserve_error("step times"))?;
    let mut iterations: Vec<f64> = Vec::new();
    let mut repeat_p50_us = Vec::with_capacity(repeats);
    let mut status = COMPLETED.to_string();
    let mut first: Option<(String, String, usize)> = None;
    let mut has_iterations = false;
    let mut budget_fallbacks: Option<usize> = None;
    let mut wall_time_s = 0.0;

    for r in 0..repeats {
        // Everything built afresh: the first repeat surfaces every input error.
        let Parts { model, mut cl, controller_name, diag_names, .. } = build(loaded)?;
        let iter_col = diag_names.iter().position(|n| n == "qp_iterations");
        let budget_col = diag_names.iter().position(|n| n == "budget_fallback");
        if r == 0 {
            has_iterations = iter_col.is_some();
            if has_iterations {
                iterations.try_reserve_exact(capacity).map_err(|_| reserve_error("iteration counts"))?;
            }
            first = Some((controller_name, s.robot.clone(), model.nv()));
        }
        let start = times.len();
        let wall = Instant::now();
        let mut fallbacks = 0;
        let end = cl.run(|rec: &StepRecord| {
            times.push(rec.step_time_ns);
            if let Some(c) = iter_col {
                iterations.push(rec.diagnostics[c]);
            }
            if let Some(c) = budget_col {
                fallbacks += usize::from(rec.diagnostics[c] > 0.0);
            }
        })?;
        if budget_col.is_some() {
            budget_fallbacks = Some(budget_fallbacks.unwrap_or(0) + fallbacks);
        }
        wall_time_s += wall.elapsed().as_secs_f64();
        if status == COMPLETED {
            match end {
                LoopStatus::Ok => {}
                LoopStatus::Diverged { time, reason } => {
                    status = format!("diverged in run {} at t = {time:.3} s: {reason}", r + 1)
                }
                LoopStatus::Failed { time, reason } => {
                    status = format!("failed in run {} at t = {time:.3} s: {reason}", r + 1)
                }
            }
        }
        // Sorting this run's part in place leaves the whole for the overall statistics.
        repeat_p50_us.push(StepTimes::from_ns(&mut times[start..]).p50);
    }
    let (controller, robot, joints) = first.unwrap_or_default();
    let budget_us = step_time_budget_us(s);
    let misses = deadline_misses(&times, budget_us);
    Ok(BenchReport {
        scenario: loaded.name.clone(),
        controller,
        robot,
        joints,
        sample_time: s.sample_time,
        steps: times.len(),
        repeats,
        status,
        step_time_us: StepTimes::from_ns(&mut times),
        step_time_budget_us: budget_us,
        deadline_misses: misses,
        budget_fallback_steps: budget_fallbacks,
        repeat_p50_us,
        qp_iterations: has_iterations.then(|| IterationStats::from_counts(&mut iterations)),
        wall_time_s,
        profile: build_profile().into(),
        machine: Machine::detect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iteration_percentiles() {
        let mut c: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let s = IterationStats::from_counts(&mut c);
        assert_eq!((s.p50, s.p99, s.max), (51.0, 99.0, 100.0));
        assert_eq!(IterationStats::from_counts(&mut []), IterationStats::default());
    }

    #[test]
    fn machine_has_cores() {
        let m = Machine::detect();
        assert!(m.cores >= 1 && !m.cpu.is_empty());
    }
}
