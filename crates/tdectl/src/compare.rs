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
    /// Output PNG (a new file, or a figure tdectl wrote; anything else is refused).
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
    /// Plot only up to this time, s (default: the end).
    #[arg(long)]
    to: Option<f64>,
    /// A horizontal line in a column's panel, e.g. a limit: COLUMN=VALUE (repeatable).
    #[arg(long = "hline", value_name = "COLUMN=VALUE")]
    hlines: Vec<String>,
}

/// The --hline values per column: (column index, value, legend).
fn parse_hlines(args: &Args) -> Result<Vec<(usize, f64, String)>, CliError> {
    let mut out = Vec::new();
    for h in &args.hlines {
        let bad = |why: &str| CliError::input(format!("--hline {h}: {why}"));
        let (col, value) = h.split_once('=').ok_or_else(|| bad("expected COLUMN=VALUE"))?;
        let j = args
            .columns
            .iter()
            .position(|c| c == col.trim())
            .ok_or_else(|| bad("the column is not one of --columns"))?;
        let v: f64 = value.trim().parse().map_err(|_| bad("the value is not a number"))?;
        if !v.is_finite() {
            return Err(bad("the value is not finite"));
        }
        out.push((j, v, format!("{v}")));
    }
    Ok(out)
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    let hlines = parse_hlines(args)?;
    let inputs: Vec<PathBuf> =
        args.runs.iter().flat_map(|r| [r.clone(), r.join("log.csv"), r.join("summary.json")]).collect();
    tdectl_files::check_output_file(&args.out, tdectl_experiments::is_tdectl_png, &inputs)
        .map_err(|e| CliError::input(format!("--out {e}")))?;
    overlay(&args.runs, &args.labels, &args.columns, &hlines, args.from, args.to, &args.title, &args.out)?;
    errln!("wrote {}", args.out.display());
    Ok(crate::Outcome::Healthy)
}

/// The columns of several runs (directories with log.csv and summary.json, or log.csv files) in
/// one PNG, one panel per column, with horizontal lines (column index, value, legend).
#[allow(clippy::too_many_arguments)]
pub fn overlay(
    runs: &[PathBuf],
    labels: &[String],
    columns: &[String],
    hlines: &[(usize, f64, String)],
    from: f64,
    to: Option<f64>,
    title: &str,
    out: &std::path::Path,
) -> Result<(), CliError> {
    if !labels.is_empty() && labels.len() != runs.len() {
        return Err(CliError::input(format!("--label given {} times for {} runs", labels.len(), runs.len())));
    }
    let (logs, names) = load_runs(runs, labels, columns)?;
    // Runs may differ in length (a diverged run stops early) and in sampling period: plot all on
    // the time base of the longest log.
    let longest = logs.iter().enumerate().max_by_key(|(_, l)| l.len()).map(|(i, _)| i).unwrap_or(0);
    let t_full = logs[longest].column("t").unwrap_or(&[]).to_vec();
    let start = t_full.iter().position(|t| *t >= from).unwrap_or(0);
    let end = to.map_or(t_full.len(), |to| t_full.partition_point(|t| *t <= to));
    if end <= start {
        return Err(CliError::input(format!(
            "--from {from} --to {}: no samples in that window",
            to.unwrap_or(f64::NAN)
        )));
    }
    let t = &t_full[start..end];
    let padded: Vec<Vec<Vec<f64>>> = logs.iter().map(|l| resample(l, columns, t)).collect();
    let lines: Vec<Vec<f64>> = hlines.iter().map(|(_, v, _)| vec![*v; t.len()]).collect();
    let panels: Vec<Panel> = columns
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let mut series: Vec<Series> =
                padded.iter().zip(&names).map(|(cols, n)| Series { name: n, values: &cols[j] }).collect();
            for ((_, _, name), values) in hlines.iter().zip(&lines).filter(|((k, _, _), _)| *k == j) {
                series.push(Series { name, values });
            }
            Panel { y_label: c, series }
        })
        .collect();
    plot_panels(out, title, t, &panels).map_err(|e| CliError { code: 1, message: e.to_string() })?;
    Ok(())
}

/// Each run's log (every column must be there) and its legend label: the given one, or the
/// controller and scenario of its summary.json.
fn load_runs(
    runs: &[PathBuf],
    labels: &[String],
    columns: &[String],
) -> Result<(Vec<RunLog>, Vec<String>), CliError> {
    let mut logs = Vec::new();
    let mut names = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let (csv, summary) =
            if r.is_dir() { (r.join("log.csv"), Some(r.join("summary.json"))) } else { (r.clone(), None) };
        let log = RunLog::read_csv(&csv).map_err(CliError::input)?;
        let label = match labels.get(k) {
            Some(l) => l.clone(),
            None => summary
                .and_then(|p| tdectl_files::read_to_string(&p, tdectl_files::Limit::State).ok())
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
        for c in columns {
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
    Ok((logs, names))
}

/// A log's columns on the time base `t`: each sample is the last of the log's own at or before
/// that time (zero-order hold, as the controller held it), NaN (a gap) past its end.
fn resample(l: &RunLog, columns: &[String], t: &[f64]) -> Vec<Vec<f64>> {
    let own_t = l.column("t").unwrap_or(&[]);
    let period = if own_t.len() > 1 { own_t[1] - own_t[0] } else { 0.0 };
    columns
        .iter()
        .map(|c| {
            let v = l.column(c).unwrap_or(&[]);
            t.iter()
                .map(|&tt| {
                    let k = own_t.partition_point(|&x| x <= tt + 1e-9);
                    let past_end = own_t.last().map_or(true, |&e| tt > e + period);
                    if k == 0 || past_end {
                        f64::NAN
                    } else {
                        v.get(k - 1).copied().unwrap_or(f64::NAN)
                    }
                })
                .collect()
        })
        .collect()
}
