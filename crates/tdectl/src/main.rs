//! `tdectl`: the command-line bench. Thin over the library crates.
//!
//! Exit codes ([`EXIT_CODES`]): 0 every run ended ok; 1 a run did not end ok (or the machine
//! failed); 2 bad input, including a refused output (the message names the field and value).

#[macro_use]
mod term;
mod batch;
mod bench;
mod compare;
mod demo;
mod dissertation;
mod drive;
mod faults;
mod impc_law;
mod inspect;
mod reproduce;
mod run;
mod sweep;
mod table44;
mod tde;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The exit codes, in `--help` and the README.
const EXIT_CODES: &str = "Exit codes:
  0  ran, and every run ended ok (for reproduce: every experiment was evaluated)
  1  ran, but a run did not end ok: diverged, failed, limits_violated (with --strict: any
     warning); reproduce: a run could not be evaluated; or the machine failed (disk full)
  2  bad input: an unknown or invalid option, key or value, an unreadable or non-regular input
     file, or a refused output (a folder, file or link tdectl did not write, a protected folder)

Outputs never replace what tdectl did not write: an output directory is replaced only by the
same command's next output, atomically, and only if it holds nothing but what tdectl wrote.";

#[derive(Parser)]
#[command(
    name = "tdectl",
    version,
    about = "Robust, constrained, model-free control of robot manipulators",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Every experiment of the dissertation in simulation, into one report (report/index.html).
    Reproduce(reproduce::Args),
    /// Evaluate a robot's kinematics and dynamics at one state and print them as JSON.
    Inspect(inspect::Args),
    /// A short tour on the terminal: the built-in robots, their TDE stability margins, the speed
    /// of the dynamics and the Chapter 2–4 tables.
    Demo(demo::Args),
    /// Run one scenario file: summary.json, log.csv and plots.
    Run(run::Args),
    /// Run a scenario's controller on a Franka robot over its network protocol (docs/hardware.md):
    /// summary.json, log.csv and plots as `run`'s.
    Drive(drive::Args),
    /// Run several scenarios and parameter variations in parallel into one table.
    Sweep(sweep::Args),
    /// Time a scenario's controller per step (p50/p99/p99.9/max, QP iterations); writes nothing.
    Bench(bench::Args),
    /// Overlay the same log columns of several runs in one PNG.
    Compare(compare::Args),
    /// Table 4.4 (properties of OSF, TDEOSF, HQP, HIMPC) computed from Chapter 4 runs.
    Table44(table44::Args),
    /// Every injected fault against every controller: the fault table of docs/RELIABILITY.md.
    Faults(faults::Args),
    /// A scenario's IMPC as the linear law it is when no limit binds — gains, closed-loop poles,
    /// time constants — beside the LQR with the same Q and R (analysis, not the dissertation's).
    ImpcLaw(impc_law::Args),
    /// The TDE stability condition of M̄ over a scenario's configurations, and a suggested M̄
    /// that maximizes its margin within a torque-noise budget (--check runs it).
    Tde(tde::Args),
}

/// How a command that ran to its end went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every run ended ok (exit code 0).
    Healthy,
    /// A run did not end ok (exit code 1); its outputs are written.
    NotOk,
}

impl Outcome {
    /// Healthy when every `ok` is true.
    pub fn all(ok: impl IntoIterator<Item = bool>) -> Self {
        if ok.into_iter().all(|b| b) {
            Outcome::Healthy
        } else {
            Outcome::NotOk
        }
    }
}

/// An error for the user, with the exit code it maps to.
pub struct CliError {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// The message (names the field and the value).
    pub message: String,
}

impl CliError {
    /// Bad input: exit code 2.
    pub fn input(message: impl Into<String>) -> Self {
        Self { code: 2, message: message.into() }
    }
}

impl From<tdectl_files::OutputError> for CliError {
    fn from(e: tdectl_files::OutputError) -> Self {
        Self { code: if e.is_bad_input() { 2 } else { 1 }, message: format!("--out {e}") }
    }
}

impl From<tdectl_model::ModelError> for CliError {
    fn from(e: tdectl_model::ModelError) -> Self {
        // Everything the model crate rejects is something the user gave it.
        Self::input(e.to_string())
    }
}

fn main() -> ExitCode {
    // Before any thread starts: a Ctrl-C removes the temporaries and leaves previous outputs whole.
    if let Err(e) = tdectl_files::temp::remove_on_signals() {
        errln!("warning: no cleanup on signals: {e}");
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Inspect(a) => inspect::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Run(a) => run::run(&a),
        Command::Drive(a) => drive::run(&a),
        Command::Sweep(a) => sweep::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Table44(a) => table44::run(&a),
        Command::Faults(a) => faults::run(&a),
        Command::Reproduce(a) => reproduce::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::ImpcLaw(a) => impc_law::run(&a),
        Command::Tde(a) => tde::run(&a),
    };
    match result {
        Ok(Outcome::Healthy) => ExitCode::SUCCESS,
        Ok(Outcome::NotOk) => ExitCode::from(1),
        Err(e) => {
            errln!("error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
