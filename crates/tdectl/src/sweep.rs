//! `tdectl sweep`: several scenarios and/or parameter variations, run in parallel, collected in
//! one table (sweep.csv and sweep.json).

use crate::run::to_cli;
use crate::CliError;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use tdectl_experiments::{
    check_scenario, input_files, load_scenario, run_scenario, write_atomically, LoadedScenario, RunOptions,
};
use tdectl_files::OutputDir;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario files.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Override applied to every run (repeatable), KEY=VALUE.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Vary a key over values (repeatable; runs the Cartesian product): KEY=V1,V2,… Values
    /// containing commas (arrays) are separated with ';' instead: KEY=[1,2];[3,4].
    #[arg(long = "vary", value_name = "KEY=V1,V2")]
    vary: Vec<String>,
    /// Output directory (default runs/sweep/): created, or replaced when the sweep completes if it
    /// is a previous sweep's output; anything else there is refused (exit code 2).
    #[arg(long, default_value = "runs/sweep")]
    out: PathBuf,
    /// Parallel runs (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Print the table as JSON.
    #[arg(long)]
    json: bool,
    /// Exit with code 1 when any run has a warning (not only when a status is not ok).
    #[arg(long)]
    strict: bool,
    /// Skip the PNG plots of each run.
    #[arg(long)]
    no_plots: bool,
}

/// The Cartesian product of the --vary lists, each element a list of KEY=VALUE overrides.
fn combinations(vary: &[String]) -> Result<Vec<Vec<String>>, CliError> {
    let mut combos: Vec<Vec<String>> = vec![vec![]];
    for v in vary {
        let (key, values) =
            v.split_once('=').ok_or_else(|| CliError::input(format!("--vary {v}: expected KEY=V1,V2,…")))?;
        let sep = if values.contains(';') { ';' } else { ',' };
        let values: Vec<&str> = values.split(sep).map(str::trim).filter(|s| !s.is_empty()).collect();
        if values.is_empty() {
            return Err(CliError::input(format!("--vary {v}: no values")));
        }
        combos = combos
            .into_iter()
            .flat_map(|c| {
                values.iter().map(move |val| {
                    let mut c = c.clone();
                    c.push(format!("{key}={val}"));
                    c
                })
            })
            .collect();
    }
    Ok(combos)
}

fn run_dir_name(name: &str, overrides: &[String]) -> String {
    let mut s = name.to_string();
    for o in overrides {
        s.push_str("__");
        s.extend(o.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.=".contains(c) { c } else { '_' }));
    }
    s
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.jobs == Some(0) {
        return Err(CliError::input("--jobs 0: need at least one"));
    }
    let runs = load_all(args)?;
    let inputs: Vec<PathBuf> = runs.iter().flat_map(|(l, _)| input_files(l)).collect();
    let out = OutputDir::create(&args.out, "sweep", &inputs)?;
    let results = run_all(args, &runs, &out)?;
    let csv = table_csv(&results);
    let table = json!({ "runs": results });
    let out_err = |e: tdectl_experiments::LogError| CliError { code: 1, message: e.to_string() };
    write_atomically(&out.path().join("sweep.csv"), csv.as_bytes()).map_err(out_err)?;
    write_atomically(
        &out.path().join("sweep.json"),
        serde_json::to_string_pretty(&table).expect("json").as_bytes(),
    )
    .map_err(out_err)?;
    out.commit()?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&table).expect("json"));
    } else {
        out!("{csv}");
        errln!("wrote {} and sweep.json", args.out.join("sweep.csv").display());
    }
    Ok(crate::Outcome::all(results.iter().map(|r| r["healthy"] == true)))
}

/// Every run of the sweep, loaded and checked first: a bad file or value starts nothing.
fn load_all(args: &Args) -> Result<Vec<(LoadedScenario, Vec<String>)>, CliError> {
    let mut runs: Vec<(LoadedScenario, Vec<String>)> = Vec::new();
    for path in &args.scenarios {
        for combo in combinations(&args.vary)? {
            let all: Vec<String> = args.set.iter().cloned().chain(combo.iter().cloned()).collect();
            let loaded = load_scenario(path, &all).map_err(to_cli)?;
            check_scenario(&loaded).map_err(|e| {
                let mut c = to_cli(e);
                c.message = format!("{} with {}: {}", path.display(), combo.join(" "), c.message);
                c
            })?;
            runs.push((loaded, combo));
        }
    }
    Ok(runs)
}

/// The runs in parallel, `--jobs` at a time, with a progress bar: one JSON row each.
fn run_all(
    args: &Args,
    runs: &[(LoadedScenario, Vec<String>)],
    out: &OutputDir,
) -> Result<Vec<serde_json::Value>, CliError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| CliError { code: 1, message: format!("thread pool: {e}") })?;
    let bar = ProgressBar::new(runs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {elapsed_precise}  {msg}")
            .expect("static template"),
    );
    let results: Vec<serde_json::Value> = pool.install(|| {
        runs.par_iter()
            .map(|(loaded, combo)| {
                let dir = out.path().join(run_dir_name(&loaded.name, combo));
                let r = run_scenario(loaded, &RunOptions::new(dir.clone(), !args.no_plots));
                let dir = out.final_path(&dir);
                bar.inc(1);
                bar.set_message(loaded.name.clone());
                match r {
                    Ok(s) => json!({
                        "scenario": s.scenario, "overrides": combo, "dir": dir, "controller": s.controller,
                        "status": s.status, "status_detail": s.status_detail, "warnings": s.warnings,
                        "healthy": crate::run::healthy(&s, args.strict),
                        "coordinates": s.coordinates, "rms": s.rms, "max_abs": s.max_abs,
                        "cost": s.cost, "violations": s.violations, "step_time_us": s.step_time_us,
                    }),
                    Err(e) => json!({ "scenario": loaded.name, "overrides": combo, "dir": dir, "status": format!("failed: {e}") }),
                }
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(results)
}

/// The table: one row per run, RMS per coordinate in columns.
fn table_csv(results: &[serde_json::Value]) -> String {
    let coords: Vec<String> = results
        .iter()
        .filter_map(|r| r["coordinates"].as_array())
        .flatten()
        .filter_map(|c| c.as_str().map(String::from))
        .fold(Vec::new(), |mut acc, c| {
            if !acc.contains(&c) {
                acc.push(c);
            }
            acc
        });
    let mut csv = String::from("scenario,overrides,controller,status,warnings,joint_cost");
    for c in &coords {
        csv += &format!(",rms_{c}");
    }
    csv += ",step_p50_us,step_p99_us\n";
    for r in results {
        let field = |v: &serde_json::Value| v.as_str().unwrap_or("").replace([',', '\n'], ";");
        let overrides: Vec<String> = r["overrides"].as_array().into_iter().flatten().map(field).collect();
        let warnings: Vec<String> =
            r["warnings"].as_array().into_iter().flatten().map(|w| field(&w["code"])).collect();
        csv += &format!(
            "{},{},{},{},{},{}",
            field(&r["scenario"]),
            overrides.join(" "),
            field(&r["controller"]),
            field(&r["status"]),
            warnings.join(" "),
            r["cost"]["joint"].as_f64().map_or(String::new(), |v| v.to_string())
        );
        let names: Vec<&str> =
            r["coordinates"].as_array().into_iter().flatten().filter_map(|c| c.as_str()).collect();
        for c in &coords {
            let v = names.iter().position(|n| n == c).and_then(|i| r["rms"][i].as_f64());
            csv += &format!(",{}", v.map_or(String::new(), |v| v.to_string()));
        }
        csv += &format!(
            ",{},{}\n",
            r["step_time_us"]["p50"].as_f64().map_or(String::new(), |v| v.to_string()),
            r["step_time_us"]["p99"].as_f64().map_or(String::new(), |v| v.to_string())
        );
    }
    csv
}
