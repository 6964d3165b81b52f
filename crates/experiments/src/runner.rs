//! One run: the scenario's parts (built by `build`, where every input error surfaces before any
//! output), the closed loop with the recorder on each period, the summary and its health, and
//! the outputs written into a temporary directory that replaces the output directory only when
//! complete.

use crate::build::{build, input_files, Parts};
use crate::error::{ExperimentError, ExperimentResult};
use crate::health::HealthInputs;
use crate::log::RunLog;
use crate::metrics::{QpStats, StepTimes};
use crate::outputs::write_outputs;
use crate::qp_dump::{QpDump, QpWriter};
use crate::record::Recorder;
use crate::scenario::LoadedScenario;
use crate::summary::{deadline_misses, step_time_budget_us, Summary};
use std::path::PathBuf;
use std::time::Instant;
use tdectl_files::{check_output_file, OutputDir};
use tdectl_sim::{LoopSettings, LoopStatus, StepRecord};

/// Where and what to write.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory: created, or replaced when the run completes if it is a previous run's
    /// output (anything else there is refused before the run starts).
    pub out_dir: PathBuf,
    /// Render PNG plots.
    pub plots: bool,
    /// Write the QPs the controller solved (JSON lines) for replay elsewhere.
    pub dump_qp: Option<QpDump>,
}

impl RunOptions {
    /// Output directory and plots, no QP dump.
    pub fn new(out_dir: impl Into<PathBuf>, plots: bool) -> Self {
        Self { out_dir: out_dir.into(), plots, dump_qp: None }
    }
}

/// Open the QP dump, if asked for: a new file, or a dump tdectl wrote, outside the run's own
/// output directory (which the run replaces).
fn open_dump(opts: &RunOptions, inputs: &[PathBuf], out: &OutputDir) -> ExperimentResult<Option<QpWriter>> {
    let Some(d) = &opts.dump_qp else { return Ok(None) };
    check_output_file(&d.path, QpWriter::is_dump, inputs)?;
    if tdectl_files::output::absolute(&d.path).is_ok_and(|p| p.starts_with(out.target_absolute())) {
        return Err(ExperimentError::Scenario {
            key: "--dump-qp".into(),
            value: d.path.display().to_string(),
            reason: "inside the run's output directory, which the run replaces; put it beside".into(),
        });
    }
    if let Some(dir) = d.path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| ExperimentError::Io { path: dir.to_path_buf(), message: e.to_string() })?;
    }
    Ok(Some(QpWriter::create(d)?))
}

/// Build, run, and write one scenario.
pub fn run_scenario(loaded: &LoadedScenario, opts: &RunOptions) -> ExperimentResult<Summary> {
    run(loaded, Some(opts)).map(|(s, _)| s)
}

/// Build and run one scenario, and assess it, writing nothing (no QP dump, no outputs).
pub fn run_scenario_unwritten(loaded: &LoadedScenario) -> ExperimentResult<Summary> {
    run(loaded, None).map(|(s, _)| s)
}

/// [`run_scenario_unwritten`], keeping the run's log (every column `log.csv` would hold).
pub fn run_scenario_with_log(loaded: &LoadedScenario) -> ExperimentResult<(Summary, RunLog)> {
    run(loaded, None)
}

fn run(loaded: &LoadedScenario, opts: Option<&RunOptions>) -> ExperimentResult<(Summary, RunLog)> {
    let s = &loaded.scenario;
    let mut parts = build(loaded)?;
    let mut rec = Recorder::new(
        s,
        &parts.model,
        &parts.limits,
        &parts.template,
        &parts.infos,
        parts.cost_tasks.as_ref(),
        &parts.diag_names,
    );
    // Refuse an output that would replace what tdectl did not write before anything runs.
    let inputs = input_files(loaded);
    let (out, mut dump) = match opts {
        Some(opts) => {
            let out = OutputDir::create(&opts.out_dir, "run", &inputs)?;
            let dump = open_dump(opts, &inputs, &out)?;
            (Some((out, opts.plots)), dump)
        }
        None => (None, None),
    };

    let mut failure: Option<ExperimentError> = None;
    let wall = Instant::now();
    let status = parts.cl.run(|r: &StepRecord| {
        if failure.is_some() {
            return;
        }
        if let Some(w) = dump.as_mut().filter(|w| w.wants(r.k)) {
            r.controller.visit_qps(&mut |qp| {
                if failure.is_none() {
                    failure = w.write(r.k, r.time, qp).err();
                }
            });
        }
        if let Err(e) = rec.record(r) {
            failure = Some(e);
        }
    });
    let wall_time_s = wall.elapsed().as_secs_f64();
    // A dropped dump removes its temporary file.
    let status = match (status, failure) {
        (Ok(status), None) => status,
        (Err(e), _) => return Err(e.into()),
        (_, Some(err)) => return Err(err),
    };
    if let Some(w) = dump.as_ref().filter(|w| w.lines() == 0) {
        return Err(ExperimentError::Scenario {
            key: "--dump-qp".into(),
            value: format!("steps {}", w.range()),
            reason: format!(
                "controller {} solved no QP in those steps (only QP-based controllers have QPs to dump)",
                parts.controller_name
            ),
        });
    }
    let (summary, log) = conclude(loaded, &parts, rec, status, wall_time_s);
    if let Some((out, plots)) = out {
        write_outputs(&summary, &log, &parts.template, &parts.diag_names, plots, out)?;
    }
    if let Some(w) = dump {
        w.finish()?;
    }
    Ok((summary, log))
}

/// A finished loop's summary over its `parts`, assessed on the recorder's log
/// (`limits_violated` ends an ok run; the rest warns), with what the build found that a summary
/// states as it is (the labelled diagnostic options, the limits beyond the URDF's, the suggested
/// M̄, the URDF's warnings); and the log. For a run and for a drive on a robot alike.
pub(crate) fn conclude(
    loaded: &LoadedScenario,
    parts: &Parts,
    mut rec: Recorder,
    status: LoopStatus,
    wall_time_s: f64,
) -> (Summary, RunLog) {
    let mut summary = summarize(
        loaded,
        parts.controller_name.clone(),
        &mut rec,
        status,
        &parts.cl.settings,
        &parts.diag_names,
        wall_time_s,
    );
    let log = rec.log;
    let health = HealthInputs {
        model: &parts.model,
        payload_events: &parts.cl.payload_events,
        position_limits: &parts.limits.0,
        velocity_limits: &parts.limits.1,
        torque_limits: &parts.limits.2,
        m_bar: parts.tde_m_bar.as_deref(),
        template: &parts.template,
        log: &log,
        spec: &loaded.scenario.health,
    };
    let (violated, warnings) = crate::health::assess(&summary, &health);
    if let Some(detail) = violated {
        summary.status = "limits_violated".into();
        summary.status_detail = Some(detail);
    }
    summary.warnings = warnings;
    summary.diagnostic_options = parts.diagnostic_options.clone();
    summary.limits_beyond_urdf = parts.limits_beyond_urdf.clone();
    summary.m_bar_suggested = parts.m_bar_suggested.clone();
    summary.model_warnings = parts.model_warnings.clone();
    (summary, log)
}

/// The summary of a finished closed loop, before its health is assessed.
pub(crate) fn summarize(
    loaded: &LoadedScenario,
    controller: String,
    rec: &mut Recorder,
    status: LoopStatus,
    settings: &LoopSettings,
    diagnostics: &[String],
    wall_time_s: f64,
) -> Summary {
    let s = &loaded.scenario;
    let (status, status_detail) = match status {
        LoopStatus::Ok => ("ok".to_string(), None),
        LoopStatus::Diverged { time, reason } => {
            ("diverged".to_string(), Some(format!("t = {time:.3} s: {reason}")))
        }
        LoopStatus::Failed { time, reason } => {
            (format!("failed: {reason}"), Some(format!("t = {time:.3} s")))
        }
    };
    Summary {
        scenario: loaded.name.clone(),
        controller,
        robot: s.robot.clone(),
        status,
        status_detail,
        simulated_time: rec.last_time,
        sample_time: s.sample_time,
        coordinates: rec.coords.clone(),
        units: rec.units.clone(),
        rms: rec.stats.rms(),
        max_abs: rec.stats.max_abs().to_vec(),
        rms_true: rec.stats_true.rms(),
        max_abs_true: rec.stats_true.max_abs().to_vec(),
        cost: rec.costs(),
        violations: rec.violations.clone(),
        delta_tau_rms: rec.delta_tau_rms(),
        step_time_budget_us: step_time_budget_us(s),
        deadline_misses: deadline_misses(&rec.times, step_time_budget_us(s)),
        step_time_us: StepTimes::from_ns(&mut rec.times),
        qp: qp_stats(&rec.log, diagnostics),
        faults: settings.faults.iter().map(|f| f.describe()).collect(),
        watchdog: settings.watchdog.is_some().then(|| rec.watchdog.clone()),
        max_torque_ratio: rec.max_torque_ratio,
        torque_finite: rec.torque_finite,
        wall_time_s,
        warnings: Vec::new(),
        diagnostic_options: Vec::new(),
        limits_beyond_urdf: Vec::new(),
        m_bar_suggested: None,
        model_warnings: Vec::new(),
        drive: None,
    }
}

/// QP statistics from the `qp_iterations` and `qp_mode` diagnostics columns, if there are any.
fn qp_stats(log: &RunLog, names: &[String]) -> Option<QpStats> {
    let col = |name: &str| names.iter().any(|n| n == name).then(|| log.column(name)).flatten();
    let mut iterations = col("qp_iterations")?.to_vec();
    let t = log.column("t")?;
    let modes: Vec<(f64, f64)> =
        col("qp_mode").map(|m| t.iter().copied().zip(m.iter().copied()).collect()).unwrap_or_default();
    let stats = QpStats::new(&mut iterations, &modes);
    Some(match col("budget_fallback") {
        Some(b) => stats.with_budget(t, b),
        None => stats,
    })
}
