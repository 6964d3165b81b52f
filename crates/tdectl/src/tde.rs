//! `tdectl tde`: the TDE stability condition of a constant diagonal M̄ over a scenario's
//! configurations (the eigenvalues of M(q)⁻¹M̄ in (0, 2): both margins, ρ(I − M⁻¹M̄) and the
//! sufficient bound ‖I − M⁻¹M̄‖₂, all from `tdectl_model::analysis::tde_condition`), and a
//! suggested M̄ that maximizes the margin within a torque-noise budget. The computation is
//! `tdectl_experiments::tde_tuning` (the same that gives a TDE controller its M̄ on a robot
//! without dissertation defaults); `--check` runs the scenario with the suggestion.

use crate::run::to_cli;
use crate::CliError;
use serde_json::{json, Value};
use std::path::PathBuf;
use tdectl_experiments::tde_tuning::{tde_tuning, SampledCondition, TdeTuning, DEFAULT_NOISE_BUDGET};
use tdectl_experiments::{load_scenario, run_scenario, run_scenario_unwritten, RunOptions, Summary};

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML; see docs/scenarios.md).
    scenario: PathBuf,
    /// Override a scenario key, e.g. --set sensors.quantization=0 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// M̄ to check (diagonal, comma-separated, one per joint); default the controller's own.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    m_bar: Option<Vec<f64>>,
    /// Random configurations within the joint limits added to the reference's (seeded by the
    /// scenario's seed).
    #[arg(long, default_value_t = 0)]
    samples: usize,
    /// Torque-noise budget per joint, a fraction of its torque limit (RMS).
    #[arg(long, default_value_t = DEFAULT_NOISE_BUDGET, allow_negative_numbers = true)]
    noise_budget: f64,
    /// Run the scenario closed-loop with the suggested M̄ and report its status.
    #[arg(long)]
    check: bool,
    /// With --check: write the run's outputs (summary.json, log.csv, plots) into DIR.
    #[arg(long, value_name = "DIR", requires = "check")]
    out: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The scenario key that gives a TDE controller's M̄: `m_bar` (Chapter 4's) or `g_bar` = M̄⁻¹.
fn m_bar_override(kind: &str, m_bar: &[f64]) -> Option<String> {
    let list = |v: Vec<f64>| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ");
    match kind {
        "himpc" | "hiqp" | "tdeosf" => Some(format!("controller.m_bar=[{}]", list(m_bar.to_vec()))),
        "ibs" | "tdc" | "aismc" | "asmc" | "tsmc" | "impc" => {
            Some(format!("controller.g_bar=[{}]", list(m_bar.iter().map(|m| 1.0 / m).collect())))
        }
        _ => None,
    }
}

fn condition_json(c: &SampledCondition) -> Value {
    serde_json::to_value(c).expect("finite numbers")
}

fn condition_line(label: &str, c: &SampledCondition) -> String {
    format!(
        "  {label}: eigenvalues of M⁻¹M̄ in [{:.4}, {:.4}] — {}; margins {:.4} (λ_min), {:.4} (2 − λ_max); ρ(I − M⁻¹M̄) ≤ {:.4}; ‖I − M⁻¹M̄‖₂ ≤ {:.4}{}\n    at the start pose: λ in [{:.4}, {:.4}], ρ {:.4}, ‖·‖₂ {:.4}\n",
        c.eigenvalue_min,
        c.eigenvalue_max,
        if c.holds { "holds (0, 2)" } else { "FAILS (0, 2)" },
        c.margin_low,
        c.margin_high,
        c.spectral_radius_max,
        c.two_norm_max,
        if c.failing > 0 { format!("; fails at {} samples", c.failing) } else { String::new() },
        c.at_start.eigenvalue_min,
        c.at_start.eigenvalue_max,
        c.at_start.spectral_radius,
        c.at_start.two_norm,
    )
}

/// The text report.
fn describe(t: &TdeTuning) -> String {
    let s = &t.suggested;
    let mut out = format!("{}: TDE condition on {} ({} joints)\n", t.scenario, t.robot, t.joint_names.len());
    out += &format!("  {} configurations: {}\n", t.samples.count, t.samples.description);
    out += &format!(
        "  q̈ noise from the sensors: σ_q̈ = {} rad/s² RMS; budget {} % of the torque limit (RMS)\n",
        s.qdd_noise.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", "),
        s.noise_budget * 100.0
    );
    let given_label = t.m_bar_given_source.as_deref().unwrap_or("none");
    out += &format!(
        "  {:<14} {:>11} {:>11} {:>11} {:>11} {:>9} {:>21}  binding\n",
        "joint", "M̄ given", "M̄ suggest", "τn given", "τn suggest", "τ budget", "M_ii range"
    );
    for i in 0..t.joint_names.len() {
        let given = t.m_bar_given.as_ref().map(|g| g[i]);
        let num = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.4e}"));
        out += &format!(
            "  {:<14} {:>11} {:>11.4e} {:>11} {:>11.4} {:>9.3} [{:.3e}, {:.3e}]  {}\n",
            t.joint_names[i],
            num(given),
            s.m_bar[i],
            given.map_or("-".to_string(), |g| format!("{:.4}", g * s.qdd_noise[i])),
            s.torque_noise[i],
            s.noise_budget * t.torque_limit[i],
            t.m_diagonal_range[i][0],
            t.m_diagonal_range[i][1],
            s.binding[i].replace('_', " "),
        );
    }
    out += "  (τn: torque noise M̄ᵢ·σ_q̈,i, N·m RMS)\n";
    match &t.condition_given {
        Some(c) => out += &condition_line(&format!("M̄ given ({given_label})"), c),
        None => out += "  M̄ given: none (the controller does not use TDE; pass --m-bar)\n",
    }
    out += &condition_line("M̄ suggested", &s.condition);
    out += &format!("  suggestion: {}\n", s.method);
    out
}

fn check_json(summary: &Summary) -> Value {
    json!({
        "status": summary.status,
        "status_detail": summary.status_detail,
        "warnings": summary.warnings.iter().map(|w| json!({"code": w.code, "subject": w.subject, "message": w.message})).collect::<Vec<_>>(),
        "coordinates": summary.coordinates,
        "rms": summary.rms,
        "max_abs": summary.max_abs,
        "max_torque_ratio": summary.max_torque_ratio,
    })
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    let loaded = load_scenario(&args.scenario, &args.set).map_err(to_cli)?;
    if !(args.noise_budget.is_finite() && args.noise_budget > 0.0) {
        return Err(CliError::input(format!(
            "--noise-budget {}: must be finite and > 0 (a fraction of the torque limit)",
            args.noise_budget
        )));
    }
    if let Some(m) = &args.m_bar {
        // Each entry finite and > 0, as `inspect --m-bar` checks; the library checks the length
        // against the robot's joints.
        crate::inspect::check_m_bar(m, m.len())?;
    }
    let tuning = tde_tuning(&loaded, args.m_bar.clone(), args.samples, args.noise_budget).map_err(to_cli)?;
    let mut outcome = crate::Outcome::Healthy;
    let check = if args.check {
        let kind = loaded.scenario.controller.kind();
        let set = m_bar_override(kind, &tuning.suggested.m_bar).ok_or_else(|| {
            CliError::input(format!("--check: controller kind \"{kind}\" does not use time-delay estimation"))
        })?;
        let mut overrides = args.set.clone();
        overrides.push(set);
        let with = load_scenario(&args.scenario, &overrides).map_err(to_cli)?;
        let summary = match &args.out {
            Some(dir) => run_scenario(&with, &RunOptions::new(dir.clone(), true)).map_err(to_cli)?,
            None => run_scenario_unwritten(&with).map_err(to_cli)?,
        };
        outcome = crate::Outcome::all([crate::run::healthy(&summary, false)]);
        Some(summary)
    } else {
        None
    };
    if args.json {
        let mut v = serde_json::to_value(&tuning).expect("finite numbers");
        if let Some(c) = &tuning.condition_given {
            v["condition_given"] = condition_json(c);
        }
        v["check"] = check.as_ref().map_or(Value::Null, check_json);
        if let (Some(dir), Some(_)) = (&args.out, &check) {
            v["check"]["out"] = json!(dir.display().to_string());
        }
        outln!("{}", serde_json::to_string_pretty(&v).expect("JSON of finite numbers"));
    } else {
        out!("{}", describe(&tuning));
        if let Some(s) = &check {
            out!(
                "  closed loop with M̄ suggested: status {}{}, {} warnings, max |τ|/limit {:.3}\n",
                s.status,
                s.status_detail.as_ref().map_or(String::new(), |d| format!(" ({d})")),
                s.warnings.len(),
                s.max_torque_ratio
            );
            for w in &s.warnings {
                out!("    warning {} ({}): {}\n", w.code, w.subject, w.message);
            }
            if let Some(dir) = &args.out {
                out!("  wrote {}\n", dir.display());
            }
        }
    }
    Ok(outcome)
}
