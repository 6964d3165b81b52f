//! `tdectl compare`: the same log columns of several runs in one figure (e.g. the tracking error
//! of joint 1 under four controllers, as in the dissertation's figures).

use crate::CliError;
use std::path::PathBuf;
use tdectl_experiments::{plot_panels, Panel, RunLog, Series};

#[derive(clap::Args)]
pub struct Args {
    /// Run directories (each with log.csv and summary.json), or log.csv files.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Columns to plot, one panel each (e.g. e0,e1,e2 or s0,rho0).
    #[arg(long, value_delimiter = ',', required = true)]
    columns: Vec<String>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Figure title.
    #[arg(long, default_value = "")]
    title: String,
    /// Legend label per run (default: controller name and scenario from summary.json).
    #[arg(long = "label")]
    labels: Vec<String>,
    /// Plot only from this time on, s.
    #[arg(long, default_value_t = 0.0)]
    from: f64,
}

pub fn run(args: &Args) -> Result<(), CliError> {
    if !args.labels.is_empty() && args.labels.len() != args.runs.len() {
        return Err(CliError::input(format!(
            "--label given {} times for {} runs",
            args.labels.len(),
            args.runs.len()
        )));
    }
    let mut logs = Vec::new();
    let mut names = Vec::new();
    for (k, r) in args.runs.iter().enumerate() {
        let (csv, summary) =
            if r.is_dir() { (r.join("log.csv"), Some(r.join("summary.json"))) } else { (r.clone(), None) };
        let log = RunLog::read_csv(&csv).map_err(CliError::input)?;
        let label = match args.labels.get(k) {
            Some(l) => l.clone(),
            None => summary
                .and_then(|p| std::fs::read_to_string(p).ok())
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .map(|v| {
                    format!(
                        "{} ({})",
                        v["controller"].as_str().unwrap_or("?"),
                        v["scenario"].as_str().unwrap_or("?")
                    )
                })
                .unwrap_or_else(|| r.display().to_string()),
        };
        for c in &args.columns {
            if log.column(c).is_none() {
                return Err(CliError::input(format!(
                    "--columns {c}: no such column in {} (has {})",
                    csv.display(),
                    log.columns().join(", ")
                )));
            }
        }
        logs.push(log);
        names.push(label);
    }
    // Runs may differ in length (a diverged run stops early): plot each on its own time base by
    // padding with NaN to the longest (NaN is drawn as a gap).
    let longest = logs.iter().enumerate().max_by_key(|(_, l)| l.len()).map(|(i, _)| i).unwrap_or(0);
    let t_full = logs[longest].column("t").unwrap_or(&[]).to_vec();
    let start = t_full.iter().position(|t| *t >= args.from).unwrap_or(0);
    let t = &t_full[start..];
    let padded: Vec<Vec<Vec<f64>>> = logs
        .iter()
        .map(|l| {
            args.columns
                .iter()
                .map(|c| {
                    let v = l.column(c).unwrap_or(&[]);
                    (start..t_full.len()).map(|i| v.get(i).copied().unwrap_or(f64::NAN)).collect()
                })
                .collect()
        })
        .collect();
    let panels: Vec<Panel> = args
        .columns
        .iter()
        .enumerate()
        .map(|(j, c)| Panel {
            y_label: c,
            series: padded.iter().zip(&names).map(|(cols, n)| Series { name: n, values: &cols[j] }).collect(),
        })
        .collect();
    plot_panels(&args.out, &args.title, t, &panels)
        .map_err(|e| CliError { code: 1, message: e.to_string() })?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
