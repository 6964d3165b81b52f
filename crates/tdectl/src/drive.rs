//! `tdectl drive`: a scenario's controller on a Franka robot over its network protocol
//! (docs/hardware.md). `--probe` connects, prints the robot's state and disconnects.

use crate::run::{to_cli, RunFlags};
use crate::{CliError, Outcome};
use std::path::PathBuf;
use std::time::Duration;
use tdectl_experiments::{
    drive_scenario, load_scenario, DriveOptions, DriveSettings, ExperimentError, Summary, VelocitySource,
};
use tdectl_franka::{ClientSettings, Robot, RobotState};

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML; a 7-joint robot at sample_time = 0.001).
    #[arg(required_unless_present = "probe")]
    scenario: Option<PathBuf>,
    /// The robot: host name or address (its TCP command port 1337), or HOST:PORT.
    #[arg(long, value_name = "HOST")]
    franka: String,
    /// Connect, print the robot's version, mode, errors and joint state, and disconnect.
    #[arg(long)]
    probe: bool,
    /// Output directory (default runs/<scenario name>-drive/), as `run`'s.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    flags: RunFlags,
    /// No robot state for this long ends the run (StopMove), ms.
    #[arg(long, default_value_t = DriveSettings::default().state_timeout_ms)]
    state_timeout_ms: f64,
    /// The robot's joints may be this far from the scenario's start, rad.
    #[arg(long, default_value_t = DriveSettings::default().start_tolerance)]
    start_tolerance: f64,
    /// "At rest" before the start: every |q̇| below this, rad/s.
    #[arg(long, default_value_t = DriveSettings::default().rest_velocity)]
    rest_velocity: f64,
    /// Torque-rate limit against the torque the robot applied last, N·m/s (the FR3's 1000).
    #[arg(long, default_value_t = DriveSettings::default().torque_rate)]
    torque_rate: f64,
    /// The clean stop's ramp of the torque to zero, s.
    #[arg(long, default_value_t = DriveSettings::default().ramp_time)]
    ramp_time: f64,
    /// This many consecutive commands the robot did not apply in time end the run.
    #[arg(long, default_value_t = DriveSettings::default().max_missed_commands)]
    max_missed_commands: usize,
    /// q̇ (and q̈ by its difference) from the robot's dq, or both from q by the backward
    /// differences of Sec. 2.4.1.
    #[arg(long, value_parser = ["robot", "difference"], default_value = "robot")]
    velocity: String,
    /// Run the robot's automatic error recovery first (after a reflex).
    #[arg(long)]
    recover: bool,
}

fn probe(host: &str) -> Result<Outcome, CliError> {
    let robot_err = |e: tdectl_franka::FrankaError| CliError { code: 1, message: format!("robot: {e}") };
    let mut robot = Robot::connect(host, &ClientSettings::default()).map_err(robot_err)?;
    let mut s = RobotState::default();
    robot.receive_state(Duration::from_secs(1), &mut s).map_err(robot_err)?;
    let f = |v: &[f64]| v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ");
    outln!("robot at {host}: research-interface version {}", robot.server_version());
    outln!(
        "  mode {:?}, controller {:?}, errors [{}]",
        s.robot_mode,
        s.controller_mode,
        RobotState::names(&s.errors)
    );
    outln!("  q = [{}] rad", f(&s.q));
    outln!("  dq = [{}] rad/s", f(&s.dq));
    outln!("  tau_J = [{}] N·m", f(&s.tau_j));
    Ok(Outcome::all([s.robot_mode == tdectl_franka::RobotMode::Idle && !s.has_errors()]))
}

fn describe_drive(summary: &Summary) -> String {
    let Some(d) = &summary.drive else { return String::new() };
    format!(
        "  robot {} (version {}): {} states answered, {} cycles skipped, {} commands not applied (longest run {}), lowest success rate {:.3}\n  torque-rate limit acted in {} steps, torque limit in {}; robot cycle p50 {:.0} µs / max {:.0} µs, state → command p50 {:.1} µs / p99 {:.1} µs / max {:.1} µs\n  stop: {}; max |q̇| at the end {:.4} rad/s\n",
        d.host, d.server_version, d.states, d.states_skipped, d.commands_not_applied, d.max_consecutive_not_applied,
        d.min_success_rate, d.rate_limited_steps, d.torque_clamped_steps, d.cycle_us.p50, d.cycle_us.max,
        d.response_us.p50, d.response_us.p99, d.response_us.max, d.stop, d.final_speed
    )
}

pub fn run(args: &Args) -> Result<Outcome, CliError> {
    if args.probe {
        return probe(&args.franka);
    }
    let scenario = args.scenario.as_ref().expect("clap requires it without --probe");
    let loaded = load_scenario(scenario, &args.flags.set).map_err(to_cli)?;
    let out =
        args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-drive", loaded.name)));
    let settings = DriveSettings {
        state_timeout_ms: args.state_timeout_ms,
        start_tolerance: args.start_tolerance,
        rest_velocity: args.rest_velocity,
        torque_rate: args.torque_rate,
        ramp_time: args.ramp_time,
        max_missed_commands: args.max_missed_commands,
        velocity: if args.velocity == "difference" {
            VelocitySource::Difference
        } else {
            VelocitySource::Robot
        },
        recover: args.recover,
    };
    let opts = DriveOptions {
        host: args.franka.clone(),
        out_dir: out.clone(),
        plots: !args.flags.no_plots,
        settings,
    };
    let summary = drive_scenario(&loaded, &opts).map_err(|e: ExperimentError| to_cli(e))?;
    Ok(args.flags.report(&summary, &out, &describe_drive(&summary)))
}
