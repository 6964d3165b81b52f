//! `tdectl run`: one scenario file → summary.json, log.csv and plots in an output directory.

use crate::{CliError, Outcome};
use std::path::{Path, PathBuf};
use tdectl_experiments::{
    load_scenario, run_scenario, ExperimentError, QpDump, RunOptions, StepRange, Summary,
};

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML; see docs/scenarios.md).
    scenario: PathBuf,
    /// Output directory (default runs/<scenario name>/). Created, or replaced when the run completes
    /// if it is a previous run's output; anything else there is refused (exit code 2).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    flags: RunFlags,
    /// Write the QPs the controller solves to FILE, one JSON object per line (format in
    /// docs/scenarios.md, "QP dump").
    #[arg(long, value_name = "FILE")]
    dump_qp: Option<PathBuf>,
    /// Steps to dump: A..B (B exclusive), A.. or ..B (default: all).
    #[arg(long, value_name = "A..B", requires = "dump_qp")]
    dump_steps: Option<String>,
}

/// The flags of one scenario's run, on tdectl's plant (`run`) or on a robot (`drive`).
#[derive(clap::Args)]
pub struct RunFlags {
    /// Override a scenario key, e.g. --set controller.kp=80 --set plant.payload=[] (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Exit with code 1 when the run has any warning (not only when its status is not ok).
    #[arg(long)]
    pub strict: bool,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
}

impl RunFlags {
    /// Print `summary` (JSON, or the text of [`describe`] followed by `more`) and say how it went.
    pub fn report(&self, summary: &Summary, out: &Path, more: &str) -> Outcome {
        if self.json {
            outln!("{}", serde_json::to_string_pretty(summary).expect("summary serializes"));
        } else {
            out!("{}{more}", describe(summary, out));
        }
        Outcome::all([healthy(summary, self.strict)])
    }
}

pub fn to_cli(e: ExperimentError) -> CliError {
    let code = if e.is_bad_input() { 2 } else { 1 };
    match e {
        ExperimentError::Destination(e) => CliError::from(e),
        e => CliError { code, message: e.to_string() },
    }
}

/// Whether a run counts as ok for the exit code: status ok, and with `strict` no warning.
pub fn healthy(summary: &Summary, strict: bool) -> bool {
    summary.status == "ok" && (!strict || summary.warnings.is_empty())
}

/// Text lines of a summary.
pub fn describe(summary: &Summary, out: &Path) -> String {
    let warned = match summary.warnings.len() {
        0 => String::new(),
        1 => ", 1 warning".into(),
        k => format!(", {k} warnings"),
    };
    let mut s = format!(
        "{}: {} on {} — status {}{}{warned}\n",
        summary.scenario,
        summary.controller,
        summary.robot,
        summary.status,
        summary.status_detail.as_ref().map_or(String::new(), |d| format!(" ({d})"))
    );
    for d in &summary.diagnostic_options {
        s += &format!("  diagnostic option {d}\n");
    }
    if let Some(m) = &summary.m_bar_suggested {
        let v: Vec<String> = m.m_bar.iter().map(|x| format!("{x:.4e}")).collect();
        s += &format!(
            "  M̄ suggested (no m_bar/g_bar given, no dissertation default for this robot): [{}]; eigenvalues of M⁻¹M̄ in [{:.4}, {:.4}] over {} configurations (see tdectl tde)\n",
            v.join(", "),
            m.condition.eigenvalue_min,
            m.condition.eigenvalue_max,
            m.samples
        );
    }
    for w in &summary.model_warnings {
        s += &format!("  URDF accepted with a warning: {w}\n");
    }
    for d in &summary.limits_beyond_urdf {
        s += &format!("  limit beyond the URDF's: {d}\n");
    }
    for w in &summary.warnings {
        s += &format!("  warning {} ({}): {}\n", w.code, w.subject, w.message);
    }
    s += &format!("  simulated {:.3} s in {:.3} s wall\n", summary.simulated_time, summary.wall_time_s);
    s += "  coordinate        RMS error       max |error|   (measured; SI units)\n";
    for (i, c) in summary.coordinates.iter().enumerate() {
        s += &format!("  {:<14} {:>12.4e}   {:>12.4e}\n", c, summary.rms[i], summary.max_abs[i]);
    }
    if let Some(j) = summary.cost.joint {
        s += &format!("  average cost (3.63): {j:.4}\n");
    }
    for (name, c) in &summary.cost.tasks {
        s += &format!("  average cost (4.36) of {name}: {c:.4}\n");
    }
    let v = &summary.violations;
    s += &format!(
        "  limit excess (max / time): position {:.3e} / {:.3} s, velocity {:.3e} / {:.3} s, torque {:.3e} / {:.3} s\n",
        v.position.max_excess, v.position.time_beyond, v.velocity.max_excess, v.velocity.time_beyond,
        v.torque.max_excess, v.torque.time_beyond
    );
    let t = &summary.step_time_us;
    s += &format!(
        "  controller step: p50 {:.2} µs, p99 {:.2} µs, p99.9 {:.2} µs, max {:.2} µs; {} over {:.0} µs\n",
        t.p50, t.p99, t.p999, t.max, summary.deadline_misses, summary.step_time_budget_us
    );
    if let Some(q) = &summary.qp {
        s += &format!(
            "  QP: iterations per step p50 {} / p99 {} / max {}; softened {} steps{}, fallback {} steps{}\n",
            q.iterations_p50,
            q.iterations_p99,
            q.iterations_max,
            q.softened_steps,
            q.first_softened.map_or(String::new(), |t| format!(" (first at {t:.3} s)")),
            q.fallback_steps,
            q.first_fallback.map_or(String::new(), |t| format!(" (first at {t:.3} s)")),
        );
        if let Some(b) = q.budget_fallback_steps {
            s += &format!(
                "  budget per step ran out in {b} steps{}\n",
                q.first_budget_fallback.map_or(String::new(), |t| format!(" (first at {t:.3} s)"))
            );
        }
    }
    s += &format!("  wrote {}\n", out.display());
    s
}

pub fn run(args: &Args) -> Result<Outcome, CliError> {
    let loaded = load_scenario(&args.scenario, &args.flags.set).map_err(to_cli)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&loaded.name));
    let steps = match &args.dump_steps {
        Some(text) => StepRange::parse(text).map_err(to_cli)?,
        None => StepRange::ALL,
    };
    let dump_qp = args.dump_qp.clone().map(|path| QpDump { path, steps });
    let opts = RunOptions { out_dir: out.clone(), plots: !args.flags.no_plots, dump_qp };
    let summary = run_scenario(&loaded, &opts).map_err(|e| match e {
        ExperimentError::Destination(d) if Some(d.path()) == args.dump_qp.as_deref() => {
            CliError { code: if d.is_bad_input() { 2 } else { 1 }, message: format!("--dump-qp {d}") }
        }
        e => to_cli(e),
    })?;
    Ok(args.flags.report(&summary, &out, ""))
}
