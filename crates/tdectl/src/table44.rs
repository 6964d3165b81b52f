//! `tdectl table44`: Table 4.4 (the property matrix of OSF, TDEOSF, HQP, HIMPC) computed from
//! closed-loop runs of the Chapter 4 scenarios with stated criteria — not typed in.
//!
//! Runs (compiled-in scenario files, 1 kHz, 10 s; RT3 16 s): RT1, RT2, RT3 on planar3, RT4 on
//! iiwa14, and RT2 again with the velocity limit tightened to 60°/s. Criteria:
//! - **robust**: level-1 RMS error on RT1 below 1 mm on every coordinate (the nominal model of the
//!   model-based controllers is DESIGN.md's, wrong by 15–50 %, with unmodelled Coulomb friction);
//! - **dynamically consistent**: RT2 runs to the end and its level-1 RMS is at most twice that
//!   of RT1 (a conflicting lower level does not degrade the higher one);
//! - **singularity-free**: RT2 (algorithmic singularity of null-space methods), RT3 (straight
//!   arm) and RT4 (rank-deficient start) all run to the end;
//! - **input constraints**: in every run, the torque limit is never exceeded and the command
//!   never had to be clamped afterwards (the limit is part of the control law);
//! - **state constraints**: on RT2 with |q̇| ≤ 60°/s, the velocity excess stays below 10 % of
//!   the limit.

use crate::run::to_cli;
use crate::CliError;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use tdectl_experiments::{parse_scenario, run_scenario, LoadedScenario, RunLog, RunOptions, Summary};

#[derive(clap::Args)]
pub struct Args {
    /// Where the runs are written.
    #[arg(long, default_value = "runs/table44")]
    out: PathBuf,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

const CONTROLLERS: [&str; 4] = ["osf", "tdeosf", "hqp", "himpc"];

macro_rules! scenarios {
    ($($rt:literal),*) => {
        [$(
            (concat!($rt, "-osf"), include_str!(concat!("../../../scenarios/ch4/", $rt, "-osf.toml"))),
            (concat!($rt, "-tdeosf"), include_str!(concat!("../../../scenarios/ch4/", $rt, "-tdeosf.toml"))),
            (concat!($rt, "-hqp"), include_str!(concat!("../../../scenarios/ch4/", $rt, "-hqp.toml"))),
            (concat!($rt, "-himpc"), include_str!(concat!("../../../scenarios/ch4/", $rt, "-himpc.toml"))),
        )*]
    };
}

const SCENARIOS: [(&str, &str); 16] = scenarios!("rt1", "rt2", "rt3", "rt4");

/// Every run's summary, by run name.
pub type Runs = Vec<(String, Summary)>;

/// The property, its value per controller (OSF, TDEOSF, HQP, HIMPC), and the evidence.
pub struct Property {
    pub name: &'static str,
    pub values: [bool; 4],
    pub evidence: [String; 4],
}

fn level1_rms(s: &Summary) -> Vec<f64> {
    // Level 1 is the first task: its coordinates are the first ones of the summary.
    let first = s.coordinates.first().and_then(|c| c.split('.').next()).unwrap_or("");
    s.coordinates.iter().zip(&s.rms).filter(|(c, _)| c.starts_with(first)).map(|(_, r)| *r).collect()
}

fn clamped_steps(dir: &Path) -> usize {
    RunLog::read_csv(&dir.join("log.csv"))
        .ok()
        .and_then(|log| log.column("clamped").map(|c| c.iter().filter(|v| **v != 0.0).count()))
        .unwrap_or(0)
}

/// Run everything and evaluate the criteria; also returns every run's summary by run name.
pub fn compute(out: &Path) -> Result<(Vec<Property>, Runs), CliError> {
    let mut jobs: Vec<(String, &str, Vec<String>)> =
        SCENARIOS.iter().map(|(name, text)| (format!("ch4-{name}"), *text, vec![])).collect();
    for c in CONTROLLERS {
        let text = SCENARIOS.iter().find(|(n, _)| *n == format!("rt2-{c}")).map(|(_, t)| *t).unwrap_or("");
        jobs.push((format!("ch4-rt2-vlim-{c}"), text, vec!["limits.velocity=1.0471975511965976".into()]));
    }
    let runs: Vec<Result<(String, Summary, usize), CliError>> = jobs
        .par_iter()
        .map(|(name, text, set)| {
            let scenario =
                parse_scenario(text, set, &format!("scenarios/ch4/{name}.toml")).map_err(to_cli)?;
            let loaded = LoadedScenario { scenario, name: name.clone(), base_dir: PathBuf::from(".") };
            let dir = out.join(name);
            let s = run_scenario(&loaded, &RunOptions::new(dir.clone(), false)).map_err(to_cli)?;
            Ok((name.clone(), s, clamped_steps(&dir)))
        })
        .collect();
    let runs = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
    let get = |name: String| runs.iter().find(|(n, _, _)| *n == name).expect("every job ran");
    let mut props: Vec<Property> = Vec::new();
    let mut push = |name: &'static str, f: &dyn Fn(&str) -> (bool, String)| {
        let mut values = [false; 4];
        let mut evidence: [String; 4] = Default::default();
        for (i, c) in CONTROLLERS.iter().enumerate() {
            (values[i], evidence[i]) = f(c);
        }
        props.push(Property { name, values, evidence });
    };
    push("Robust", &|c| {
        let (_, s, _) = get(format!("ch4-rt1-{c}"));
        let rms = level1_rms(s);
        let worst = rms.iter().fold(0.0f64, |m, r| m.max(*r));
        (s.status == "ok" && worst < 1e-3, format!("RT1 level-1 RMS {:.2e} m", worst))
    });
    push("Dynamic consistency", &|c| {
        let (_, a, _) = get(format!("ch4-rt1-{c}"));
        let (_, b, _) = get(format!("ch4-rt2-{c}"));
        let (ra, rb) = (level1_rms(a), level1_rms(b));
        let ratio = rb.iter().zip(&ra).map(|(x, y)| x / y.max(1e-12)).fold(0.0f64, f64::max);
        let ok = b.status == "ok" && ratio <= 2.0;
        let why =
            if b.status == "ok" { format!("RT2/RT1 level-1 RMS ×{ratio:.2}") } else { "RT2 failed".into() };
        (ok, why)
    });
    push("Singularity-free", &|c| {
        let failed: Vec<String> = ["rt2", "rt3", "rt4"]
            .iter()
            .filter_map(|rt| {
                let (_, s, _) = get(format!("ch4-{rt}-{c}"));
                (s.status != "ok").then(|| rt.to_uppercase())
            })
            .collect();
        (
            failed.is_empty(),
            if failed.is_empty() { "RT2–RT4 ran".into() } else { format!("failed {}", failed.join(", ")) },
        )
    });
    push("Input constraints", &|c| {
        let mut excess = 0.0f64;
        let mut clamped = 0;
        for rt in ["rt1", "rt2", "rt3", "rt4"] {
            let (_, s, k) = get(format!("ch4-{rt}-{c}"));
            excess = excess.max(s.violations.torque.max_excess);
            clamped += k;
        }
        (excess == 0.0 && clamped == 0, format!("excess {excess:.1e} N·m, {clamped} clamped steps"))
    });
    push("State constraints", &|c| {
        let (_, s, _) = get(format!("ch4-rt2-vlim-{c}"));
        let e = s.violations.velocity.max_excess;
        (
            e <= 0.1 * 1.0471975511965976,
            format!(
                "|q̇| ≤ 60°/s on RT2: excess {e:.3} rad/s{}",
                if s.status == "ok" { "" } else { " (run failed)" }
            ),
        )
    });
    Ok((props, runs.into_iter().map(|(n, s, _)| (n, s)).collect()))
}

/// The dissertation's Table 4.4, for the side-by-side.
const DISSERTATION: [[bool; 4]; 5] = [
    [false, true, false, true],
    [false, true, false, true],
    [false, false, false, true],
    [false, false, true, true],
    [false, false, false, true],
];

pub fn print(props: &[Property]) {
    println!("== Table 4.4 from the runs: simulation (dissertation); criteria in `tdectl table44 --help`");
    println!("   {:<22} {:>12} {:>12} {:>12} {:>12}", "", "OSF", "TDEOSF", "HQP", "HIMPC");
    let mark = |b: bool| if b { "✓" } else { "×" };
    for (p, d) in props.iter().zip(DISSERTATION) {
        let cells: Vec<String> =
            (0..4).map(|i| format!("{:>8} ({})", mark(p.values[i]), mark(d[i]))).collect();
        println!("   {:<22} {}", p.name, cells.join(" "));
    }
    println!("   evidence:");
    for p in props {
        println!(
            "   {}: {}",
            p.name,
            (0..4).map(|i| format!("{} — {}", CONTROLLERS[i], p.evidence[i])).collect::<Vec<_>>().join("; ")
        );
    }
}

pub fn to_json(props: &[Property]) -> Value {
    json!(props
        .iter()
        .zip(DISSERTATION)
        .map(|(p, d)| json!({
            "property": p.name,
            "simulation": CONTROLLERS.iter().zip(p.values).map(|(c, v)| (c.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "dissertation": CONTROLLERS.iter().zip(d).map(|(c, v)| (c.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "evidence": CONTROLLERS.iter().zip(&p.evidence).map(|(c, v)| (c.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        }))
        .collect::<Vec<_>>())
}

pub fn run(args: &Args) -> Result<(), CliError> {
    let (props, _) = compute(&args.out)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(&props)).expect("finite"));
    } else {
        print(&props);
    }
    Ok(())
}
