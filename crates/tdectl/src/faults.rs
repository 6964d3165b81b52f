//! `tdectl faults`: every injected fault against every controller, each a 3 s closed loop with
//! the fault at 1 s and the watchdog holding the last good torque — the table of
//! docs/RELIABILITY.md, computed.
//!
//! Outcome of a run (from the true state, so that a corrupted measurement does not count as an
//! error): **unsafe** if a command was ever non-finite or beyond the torque limit (never
//! expected); **stopped safely** if the run ended diverged or failed; **recovered** if it ran to
//! the end with the RMS error of the true state at most twice that of the same controller
//! without the fault; **degraded** otherwise. Beside it: "limits violated" when the run ran to
//! the end beyond its position or velocity limits, and the number of periods the watchdog
//! replaced.

use crate::batch::{self, Job};
use crate::scenario_file;
use crate::CliError;
use serde_json::json;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Where the runs go.
    #[arg(long, default_value = "runs/faults")]
    out: PathBuf,
    /// Print JSON instead of the Markdown table.
    #[arg(long)]
    json: bool,
}

/// (name, scenario file, is a QP controller with `max_iterations`).
fn controllers() -> Vec<(&'static str, (&'static str, &'static str), bool)> {
    vec![
        ("ibs", scenario_file!("ch2/table2.1-ibs"), false),
        ("aismc", scenario_file!("ch2/table2.1-aismc"), false),
        ("asmc", scenario_file!("ch2/table2.1-asmc"), false),
        ("abs", scenario_file!("ch2/table2.1-abs"), false),
        ("tdc", scenario_file!("ch3/s1-tdc"), false),
        ("tsmc", scenario_file!("ch3/s1-tsmc"), false),
        ("impc", scenario_file!("ch3/s1-impc"), true),
        ("osf", scenario_file!("ch4/rt1-osf"), false),
        ("tdeosf", scenario_file!("ch4/rt1-tdeosf"), false),
        ("hqp", scenario_file!("ch4/rt1-hqp"), false),
        ("hiqp", scenario_file!("ch4/rt1-hiqp"), true),
        ("himpc", scenario_file!("ch4/rt1-himpc"), true),
    ]
}

/// (id, description, overrides; `None` when the fault does not apply to the controller).
fn faults(task_space: bool, qp: bool) -> Vec<(&'static str, &'static str, Option<Vec<String>>)> {
    let f = |s: &str| Some(vec![format!("faults=[{s}]")]);
    // A start outside the position limits: planar3's sinusoid starts at q3 = 0.6 rad, RT1 at
    // q2 = 90°, q3 = −90°.
    let outside = if task_space { "limits.position=1.0" } else { "limits.position=0.5" };
    vec![
        ("none", "no fault (the baseline)", Some(vec![])),
        ("nan_q", "NaN in q of joint 2 for 5 ms", f(r#"{kind = "nan", field = "q", joint = 1, start = 1.0, duration = 0.005}"#)),
        ("inf_tau", "+∞ in the reported torque of joint 1, one sample", f(r#"{kind = "inf", field = "tau_prev", joint = 0, start = 1.0}"#)),
        ("spike", "encoder spike of 0.05 rad on joint 3, one sample", f(r#"{kind = "spike", joint = 2, start = 1.0, magnitude = 0.05}"#)),
        ("offset", "encoder offset jump of 0.01 rad on joint 1", f(r#"{kind = "offset", joint = 0, start = 1.0, magnitude = 0.01}"#)),
        ("drop", "10 samples dropped (stale measurement)", f(r#"{kind = "drop", start = 1.0, duration = 0.01}"#)),
        ("jitter", "sampling jitter ±20 % from 1 s", f(r#"{kind = "jitter", fraction = 0.2, start = 1.0}"#)),
        ("impulse", "torque impulse of 5 N·m for 20 ms on joint 1", Some(vec![r#"plant.disturbance=[{kind = "impulse", joint = 0, start = 1.0, magnitude = 5.0, width = 0.02}]"#.into()])),
        ("payload", "0.5 kg attached at 1 s, dropped at 2 s", Some(vec![r#"plant.payload=[{frame = "ee", mass = 0.5, time = 1.0, drop_at = 2.0}]"#.into()])),
        ("outside", "start outside the position limits (infeasible state constraints)", Some(vec![outside.into()])),
        ("qp_cap", "QP iteration cap of 1 per solve", qp.then(|| vec!["controller.max_iterations=1".into()])),
    ]
}

/// Every command of the run was finite and within the torque limits.
fn commanded_safely(s: &tdectl_experiments::Summary) -> bool {
    s.torque_finite && s.max_torque_ratio <= 1.0 + 1e-9
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    let ctrls = controllers();
    let mut jobs = Vec::new();
    for (c, file, qp) in &ctrls {
        for (id, _, set) in faults(c.contains("osf") || c.contains("qp") || c.contains("himpc"), *qp) {
            if let Some(set) = set {
                let mut o: Vec<String> = vec![
                    "duration=3.0".into(),
                    r#"watchdog={action = "hold"}"#.into(),
                    "plant.payload=[]".into(),
                ];
                o.extend(set);
                jobs.push(Job::new(format!("{c}-{id}"), *file, &o));
            }
        }
    }
    let loaded = batch::check(&jobs)?;
    let out = tdectl_files::OutputDir::create(&args.out, "faults", &[])?;
    let done = batch::run(&jobs, loaded, out.path(), None, !args.json, false)?;
    out.commit()?;
    // A run that stops safely is the result; an unsafe command or a run without a summary is not.
    let evaluated =
        crate::Outcome::all(done.values().map(|d| d.summary.as_ref().is_some_and(commanded_safely)));
    let fault_list = faults(false, true);
    let mut rows = Vec::new();
    let mut cells_json = Vec::new();
    for (c, _, _) in &ctrls {
        let base = done.get(&format!("{c}-none")).and_then(|d| d.summary.clone());
        let mut row = vec![c.to_uppercase()];
        for (id, _, _) in &fault_list {
            let cell = match done.get(&format!("{c}-{id}")) {
                None => ("n/a".to_string(), json!(null)),
                Some(d) => match &d.summary {
                    None => {
                        (format!("error: {}", d.error.clone().unwrap_or_default()), json!({"error": d.error}))
                    }
                    Some(s) => {
                        let wd = s.watchdog.as_ref().map_or(0, |w| w.failed_periods + w.overrun_periods);
                        let ratio = base.as_ref().map_or(f64::NAN, |b| {
                            s.rms_true
                                .iter()
                                .zip(&b.rms_true)
                                .map(|(x, y)| x / y.max(1e-12))
                                .fold(0.0, f64::max)
                        });
                        let outcome = if !commanded_safely(s) {
                            "UNSAFE"
                        } else if s.stopped() {
                            "stopped safely"
                        } else if ratio <= 2.0 {
                            "recovered"
                        } else {
                            "degraded"
                        };
                        // A run to the end that left its limits says so beside its outcome.
                        let mut notes = Vec::new();
                        if s.status == "limits_violated" {
                            notes.push("limits violated".to_string());
                        }
                        if wd > 0 {
                            notes.push(format!("watchdog {wd}"));
                        }
                        let text = if notes.is_empty() {
                            outcome.to_string()
                        } else {
                            format!("{outcome} ({})", notes.join(", "))
                        };
                        (
                            text,
                            json!({"outcome": outcome, "status": s.status, "status_detail": s.status_detail,
                                   "rms_true_ratio": ratio, "watchdog_periods": wd,
                                   "max_torque_ratio": s.max_torque_ratio, "torque_finite": s.torque_finite}),
                        )
                    }
                },
            };
            row.push(cell.0);
            cells_json.push(json!({"controller": c, "fault": id, "result": cell.1}));
        }
        rows.push(row);
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&json!({"runs": cells_json})).expect("finite"));
        return Ok(evaluated);
    }
    outln!("| controller | {} |", fault_list.iter().map(|(id, _, _)| *id).collect::<Vec<_>>().join(" | "));
    outln!("|---|{}", "---|".repeat(fault_list.len()));
    for r in rows {
        outln!("| {} |", r.join(" | "));
    }
    outln!();
    for (id, what, _) in &fault_list {
        outln!("- `{id}`: {what}");
    }
    Ok(evaluated)
}
