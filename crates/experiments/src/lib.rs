//! `tdectl-experiments`: scenario files, the runner, metrics, logs and plots.
//!
//! A scenario (TOML, docs/scenarios.md) names a robot, a plant, sensors, a reference and a
//! controller; [`run_scenario`] builds them (every input error surfaces before any output),
//! runs the closed loop and writes `summary.json`, `log.csv` and PNG plots atomically.
//! The reproduction of every experiment (`tdectl reproduce`) is built on these in the `tdectl` crate.

#![warn(missing_docs)]

mod bench;
mod build;
mod error;
mod health;
pub mod log;
pub mod metrics;
pub mod plot;
pub mod qp_dump;
mod runner;
pub mod scenario;

pub use bench::{bench_scenario, BenchReport};
pub use build::input_files;
pub use error::{ExperimentError, ExperimentResult};
pub use health::{HealthThresholds, Warning};
pub use log::{write_atomically, LogError, RunLog};
pub use plot::{is_tdectl_png, plot_panels, plot_xy, Panel, PlotError, Series};
pub use qp_dump::{QpDump, StepRange};
pub use runner::{check_scenario, run_scenario, Costs, RunOptions, Summary, Violations, WatchdogStats};
pub use scenario::{load_scenario, parse_scenario, LoadedScenario, Scenario};
