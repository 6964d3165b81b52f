//! Many scenario runs at once for `reproduce` and `table44`: every scenario is parsed before the
//! first run starts (a bad file stops everything, nothing written), then the runs go in parallel
//! with a progress bar; one run failing does not lose the others.

use crate::run::to_cli;
use crate::CliError;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tdectl_experiments::{parse_scenario, run_scenario, LoadedScenario, RunLog, RunOptions, Summary};

/// One run: a compiled-in scenario file with overrides, written to `<out>/<name>`.
#[derive(Clone, Debug)]
pub struct Job {
    /// Run name (unique in a batch; the run directory's name).
    pub name: String,
    /// The scenario file's path in the repository (for messages).
    pub file: &'static str,
    /// Its text.
    pub text: &'static str,
    /// `KEY=VALUE` overrides.
    pub overrides: Vec<String>,
}

impl Job {
    pub fn new(
        name: impl Into<String>,
        (file, text): (&'static str, &'static str),
        overrides: &[String],
    ) -> Self {
        Self { name: name.into(), file, text, overrides: overrides.to_vec() }
    }
}

/// What a run gave.
#[derive(Clone, Debug)]
pub struct Done {
    /// The summary, if the run produced one (a diverged or failed closed loop still does).
    pub summary: Option<Summary>,
    /// Why there is no summary.
    pub error: Option<String>,
    /// Where its outputs are.
    pub dir: PathBuf,
    /// Steps in which the controller reported clamping its command (diagnostic `clamped`).
    pub clamped: usize,
}

/// A compiled-in scenario file: (repository path, text).
#[macro_export]
macro_rules! scenario_file {
    ($path:literal) => {
        (
            concat!("scenarios/", $path, ".toml"),
            // From the manifest directory, so that it works in any module of the crate.
            include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/", $path, ".toml")),
        )
    };
}

/// Parse every job (with its overrides); the first bad one is the error.
pub fn check(jobs: &[Job]) -> Result<Vec<LoadedScenario>, CliError> {
    let mut seen = std::collections::HashSet::new();
    jobs.iter()
        .map(|j| {
            if !seen.insert(j.name.clone()) {
                return Err(CliError { code: 1, message: format!("internal: run name {} twice", j.name) });
            }
            let scenario = parse_scenario(j.text, &j.overrides, j.file).map_err(to_cli)?;
            Ok(LoadedScenario { scenario, name: j.name.clone(), base_dir: PathBuf::from(".") })
        })
        .collect()
}

/// Run the (checked) jobs into `out`, `threads` at a time (None: all cores).
pub fn run(
    jobs: &[Job],
    loaded: Vec<LoadedScenario>,
    out: &Path,
    threads: Option<usize>,
    progress: bool,
    plots: bool,
) -> Result<HashMap<String, Done>, CliError> {
    let bar = if progress { ProgressBar::new(jobs.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} ({msg})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| CliError { code: 1, message: format!("thread pool: {e}") })?;
    let results: Vec<(String, Done)> = pool.install(|| {
        loaded
            .into_par_iter()
            .map(|l| {
                let dir = out.join(&l.name);
                let r = run_scenario(&l, &RunOptions::new(dir.clone(), plots));
                bar.set_message(l.name.clone());
                bar.inc(1);
                let clamped = RunLog::read_csv(&dir.join("log.csv"))
                    .ok()
                    .and_then(|log| log.column("clamped").map(|c| c.iter().filter(|v| **v != 0.0).count()))
                    .unwrap_or(0);
                let done = match r {
                    Ok(s) => Done { summary: Some(s), error: None, dir, clamped },
                    Err(e) => Done { summary: None, error: Some(e.to_string()), dir, clamped },
                };
                (l.name, done)
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(results.into_iter().collect())
}
