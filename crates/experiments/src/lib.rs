//! `tdectl-experiments`: scenario files, the runner, metrics, logs and plots.
//!
//! A scenario (TOML, docs/scenarios.md) names a robot, a plant, sensors, a reference and a
//! controller; [`run_scenario`] builds them (every input error surfaces before any output),
//! runs the closed loop and writes `summary.json`, `log.csv` and PNG plots atomically.
//! The reproduction of every experiment (`tdectl reproduce`) is built on these in the `tdectl` crate.
//!
//! - `scenario`: the file format; `controllers`: the `[controller]` section, one module per
//!   family, every kind registered once;
//! - `build`: a scenario turned into its parts (robot, plant, sensors, reference, limits, faults,
//!   watchdog, controller), every input checked;
//! - `runner`: the closed loop with the `record`er on each period, then the `summary` and its
//!   `health`, written by `outputs`;
//! - `metrics`, `log`, `plot` (with `columns`: what a log column is, for axis labels),
//!   `qp_dump`, `bench`: the pieces they use.
//! - `tde_tuning`: the TDE condition of a constant M̄ over a scenario's configurations and the
//!   suggested M̄ (`tdectl tde`; the default M̄ on robots without the dissertation's);
//! - `analysis`: what is computed from a scenario's controller without a run (IMPC's
//!   unconstrained law; analysis, not the dissertation's method).

#![warn(missing_docs)]

pub mod analysis;
mod bench;
mod build;
pub mod columns;
pub mod controllers;
pub mod drive;
mod error;
mod health;
pub mod log;
pub mod metrics;
mod outputs;
pub mod plot;
pub mod qp_dump;
mod record;
mod runner;
pub mod scenario;
mod summary;
pub mod tasks;
pub mod tde_tuning;

pub use bench::{bench_scenario, BenchReport, COMPLETED as BENCH_COMPLETED};
pub use build::hardware_effects;
pub use build::input_files;
pub use build::{check_scenario, embed, Embedded};
pub use drive::{drive_scenario, DriveOptions, DriveSettings, DriveStats, VelocitySource};
pub use error::{ExperimentError, ExperimentResult};
pub use health::{HealthThresholds, Warning};
pub use log::{write_atomically, LogError, RunLog};
pub use plot::{is_tdectl_png, plot_panels, plot_xy, Limit, Panel, PlotError, Series};
pub use qp_dump::{QpDump, StepRange};
pub use runner::{run_scenario, run_scenario_unwritten, run_scenario_with_log, RunOptions};
pub use scenario::{load_scenario, parse_scenario, LoadedScenario, Scenario};
pub use summary::{Costs, Summary, Violations, WatchdogStats};
