//! `tdectl`: the command-line bench. Thin over the library crates.
//!
//! Exit codes: 0 success, 2 bad input (the message names the field and value), 1 other failure.

mod batch;
mod bench;
mod compare;
mod demo;
mod dissertation;
mod faults;
mod inspect;
mod reproduce;
mod run;
mod sweep;
mod table44;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "tdectl", version, about = "Robust, constrained, model-free control of robot manipulators")]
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
    /// The best demonstration available until `reproduce` lands: the built-in robots, their
    /// TDE stability margins and the speed of the dynamics.
    Demo(demo::Args),
    /// Run one scenario file: summary.json, log.csv and plots.
    Run(run::Args),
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

impl From<tdectl_model::ModelError> for CliError {
    fn from(e: tdectl_model::ModelError) -> Self {
        // Everything the model crate rejects is something the user gave it.
        Self::input(e.to_string())
    }
}

fn main() -> ExitCode {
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
        Command::Sweep(a) => sweep::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Table44(a) => table44::run(&a),
        Command::Faults(a) => faults::run(&a),
        Command::Reproduce(a) => reproduce::run(&a),
        Command::Bench(a) => bench::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
