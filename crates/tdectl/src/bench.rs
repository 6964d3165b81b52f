//! `tdectl bench`: a scenario's closed loop, timed around `Controller::step`; nothing written.

use crate::run::to_cli;
use crate::CliError;
use std::path::PathBuf;
use tdectl_experiments::{bench_scenario, load_scenario, BenchReport};

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML; see docs/scenarios.md).
    scenario: PathBuf,
    /// Override a scenario key, e.g. --set controller.horizon=8 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Run the closed loop R times (fresh plant and controller each time); statistics over all.
    #[arg(long, value_name = "R", default_value_t = 1)]
    repeat: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Text lines of a report.
pub fn describe(r: &BenchReport) -> String {
    let mut s = format!(
        "{}: {} on {} ({} joints), {} steps of {} ms in {} run{}\n",
        r.scenario,
        r.controller,
        r.robot,
        r.joints,
        r.steps,
        r.sample_time * 1e3,
        r.repeats,
        if r.repeats == 1 { "" } else { "s" }
    );
    s += &format!("  machine: {}, {} logical cores; {} build\n", r.machine.cpu, r.machine.cores, r.profile);
    if r.status != tdectl_experiments::BENCH_COMPLETED {
        s += &format!("  status: {} (statistics over the steps that ran)\n", r.status);
    }
    let t = &r.step_time_us;
    s += &format!(
        "  controller step: p50 {:.2} µs, p99 {:.2} µs, p99.9 {:.2} µs, max {:.2} µs (of all {} steps)\n",
        t.p50, t.p99, t.p999, t.max, r.steps
    );
    s += &format!(
        "  deadline misses: {} steps over {:.0} µs ({:.3} %)\n",
        r.deadline_misses,
        r.step_time_budget_us,
        100.0 * r.deadline_misses as f64 / r.steps.max(1) as f64
    );
    if let Some(b) = r.budget_fallback_steps {
        s += &format!("  budget fallbacks: {b} steps (the controller's budget per step ran out)\n");
    }
    if r.repeats > 1 {
        let p50: Vec<String> = r.repeat_p50_us.iter().map(|p| format!("{p:.2}")).collect();
        s += &format!("  p50 per run: {} µs\n", p50.join(", "));
    }
    match &r.qp_iterations {
        Some(q) => s += &format!("  QP iterations per step: p50 {} / p99 {} / max {}\n", q.p50, q.p99, q.max),
        None => s += "  QP iterations: none (the controller reports no qp_iterations)\n",
    }
    s += &format!("  closed-loop wall time {:.3} s (plant and sensors included)\n", r.wall_time_s);
    s
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.repeat == 0 {
        return Err(CliError::input("--repeat 0: need at least one run"));
    }
    let loaded = load_scenario(&args.scenario, &args.set).map_err(to_cli)?;
    let debug_warning = "WARNING: this is a DEBUG build: its timings mean nothing. \
                         Build with `cargo build --release -p tdectl` and run target/release/tdectl.";
    if cfg!(debug_assertions) {
        errln!("{debug_warning}");
    }
    let report = bench_scenario(&loaded, args.repeat).map_err(to_cli)?;
    if report.profile == "debug" && !cfg!(debug_assertions) {
        errln!("{debug_warning} (the library crates were built with debug assertions)");
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report).expect("report serializes"));
    } else {
        out!("{}", describe(&report));
    }
    Ok(crate::Outcome::Healthy)
}
