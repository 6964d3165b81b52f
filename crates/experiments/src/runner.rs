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
    let Parts {
        model,
        mut cl,
        controller_name,
        diag_names,
        template,
        infos,
        limits,
        cost_tasks,
        tde_m_bar,
        m_bar_suggested,
        diagnostic_options,
        limits_beyond_urdf,
        model_warnings,
    } = build(loaded)?;
    let mut rec = Recorder::new(s, &model, &limits, &template, &infos, cost_tasks.as_ref(), &diag_names);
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
    let status = cl.run(|r: &StepRecord| {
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
                "controller {controller_name} solved no QP in those steps (only QP-based controllers have QPs to dump)"
            ),
        });
    }
    let mut summary =
        summarize(loaded, controller_name, &mut rec, status, &cl.settings, &diag_names, wall_time_s);
    let log = rec.log;
    let health = HealthInputs {
        model: &model,
        payload_events: &cl.payload_events,
        position_limits: &limits.0,
        velocity_limits: &limits.1,
        torque_limits: &limits.2,
        m_bar: tde_m_bar.as_deref(),
        template: &template,
        log: &log,
        spec: &s.health,
    };
    assess(
        &mut summary,
        &health,
        BuildNotes { diagnostic_options, limits_beyond_urdf, m_bar_suggested, model_warnings },
    );
    if let Some((out, plots)) = out {
        write_outputs(&summary, &log, &template, &diag_names, plots, out)?;
    }
    if let Some(w) = dump {
        w.finish()?;
    }
    Ok((summary, log))
}

/// What the build found that a summary states as it is: the labelled diagnostic options, the
/// limits beyond the URDF's, the suggested M̄, the URDF's warnings.
pub(crate) struct BuildNotes {
    pub(crate) diagnostic_options: Vec<String>,
    pub(crate) limits_beyond_urdf: Vec<String>,
    pub(crate) m_bar_suggested: Option<crate::tde_tuning::MBarSuggestion>,
    pub(crate) model_warnings: Vec<String>,
}

/// Assess a finished run's summary on its log (`limits_violated` ends an ok run; the rest warns)
/// and add the build's notes.
pub(crate) fn assess(summary: &mut Summary, health: &HealthInputs, notes: BuildNotes) {
    let (violated, warnings) = crate::health::assess(summary, health);
    if let Some(detail) = violated {
        summary.status = "limits_violated".into();
        summary.status_detail = Some(detail);
    }
    summary.warnings = warnings;
    summary.diagnostic_options = notes.diagnostic_options;
    summary.limits_beyond_urdf = notes.limits_beyond_urdf;
    summary.m_bar_suggested = notes.m_bar_suggested;
    summary.model_warnings = notes.model_warnings;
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
