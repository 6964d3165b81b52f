//! `tdectl drive`: a scenario's controller and reference on a Franka robot over its network
//! protocol (crates/franka), with the loop's own safety around the controller: the start
//! checks (at rest, at the scenario's start), the torque limits and the FR3's 1000 N·m/s torque
//! rate, a watchdog on the robot's states, a bound on the commands the robot did not apply, and
//! a clean stop (the torque ramped to zero, then `torque_command_finished`). The log and
//! `summary.json` are `run`'s, with the robot's measurements in place of the plant's truth, and
//! a `drive` section on the connection.

use crate::build::{build, input_files};
use crate::error::{ExperimentError, ExperimentResult};
use crate::outputs::write_outputs;
use crate::record::Recorder;
use crate::runner::conclude;
use crate::scenario::LoadedScenario;
use crate::summary::Summary;
use serde::Serialize;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tdectl_control::{Measurement, ReferenceSample};
use tdectl_files::OutputDir;
use tdectl_franka::{ClientSettings, CollisionBehavior, FrankaError, Robot, RobotMode, RobotState};
use tdectl_sim::{LoopStatus, StepRecord};

/// Where q̇ and q̈ come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocitySource {
    /// q̇ the robot's `dq`, q̈ its backward difference.
    Robot,
    /// Both from the measured q by the backward differences of Sec. 2.4.1 (2.42).
    Difference,
}

/// The loop's settings on a robot (the `tdectl drive` options), with defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveSettings {
    /// No state for this long ends the run (the watchdog), ms.
    pub state_timeout_ms: f64,
    /// The robot's q may differ from the scenario's start by this much per joint, rad.
    pub start_tolerance: f64,
    /// "At rest": every |q̇| below this over the pre-start states, rad/s.
    pub rest_velocity: f64,
    /// |τ(k) − τ_J_d(k−1)| ≤ this · T_s, N·m/s (the FR3's limit; libfranka's `kMaxTorqueRate`).
    pub torque_rate: f64,
    /// The clean stop's ramp of the torque to zero, s.
    pub ramp_time: f64,
    /// This many consecutive commands the robot did not apply ends the run.
    pub max_missed_commands: usize,
    /// Where q̇ and q̈ come from.
    pub velocity: VelocitySource,
    /// Run the robot's automatic error recovery before starting (a reflex pending).
    pub recover: bool,
}

impl Default for DriveSettings {
    fn default() -> Self {
        Self {
            state_timeout_ms: 20.0,
            start_tolerance: 0.05,
            rest_velocity: 0.02,
            torque_rate: 1000.0,
            ramp_time: 0.1,
            max_missed_commands: 20,
            velocity: VelocitySource::Robot,
            recover: false,
        }
    }
}

/// A drive: the robot's address, the output, the settings.
#[derive(Clone, Debug)]
pub struct DriveOptions {
    /// The robot: a host name or address, or `HOST:PORT` (the command port, 1337 by default).
    pub host: String,
    /// Output directory (as `run`'s).
    pub out_dir: PathBuf,
    /// Render PNG plots.
    pub plots: bool,
    /// The loop's settings.
    pub settings: DriveSettings,
}

/// What the connection did: the `drive` section of `summary.json`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DriveStats {
    /// The robot's address.
    pub host: String,
    /// Its research-interface version.
    pub server_version: u16,
    /// Where q̇ came from (`robot` or `difference`); τ₀ is always the robot's `tau_J_d`.
    pub velocity: String,
    /// States answered.
    pub states: usize,
    /// Robot cycles with no state received, or passed over for a newer one.
    pub states_skipped: u64,
    /// States whose `tau_J_d` was not the command sent for the state before (dropped or late
    /// on the way to the robot), and the longest run of them.
    pub commands_not_applied: usize,
    /// The longest run of consecutive commands not applied.
    pub max_consecutive_not_applied: usize,
    /// The lowest `control_command_success_rate` the robot reported.
    pub min_success_rate: f64,
    /// Steps whose command the torque-rate limit changed, and those the torque limit clamped.
    pub rate_limited_steps: usize,
    /// Steps clamped at the torque limit.
    pub torque_clamped_steps: usize,
    /// Time between consecutive states, µs (the robot's cycle as this machine saw it).
    pub cycle_us: crate::metrics::StepTimes,
    /// Time from a state's arrival to its command's departure, µs.
    pub response_us: crate::metrics::StepTimes,
    /// How the run ended: `finished` (the ramp and `torque_command_finished`), or why not.
    pub stop: String,
    /// max |q̇| at the last state, rad/s.
    pub final_speed: f64,
}

/// Drive one scenario on a robot, and write its outputs (also when the run failed: the log up to
/// the failure is what explains it). Errors before the start (bad input, the connection, the
/// start checks) write nothing.
pub fn drive_scenario(loaded: &LoadedScenario, opts: &DriveOptions) -> ExperimentResult<Summary> {
    let s = &loaded.scenario;
    let mut parts = build(loaded)?;
    let n = parts.model.nv();
    if n != 7 {
        return Err(ExperimentError::Scenario {
            key: "robot".into(),
            value: s.robot.clone(),
            reason: format!("has {n} joints; a Franka arm has 7"),
        });
    }
    if (s.sample_time - 1e-3).abs() > 1e-12 {
        return Err(ExperimentError::Scenario {
            key: "sample_time".into(),
            value: format!("{}", s.sample_time),
            reason: "a Franka robot runs at 1 kHz: must be 0.001".into(),
        });
    }
    let set = &opts.settings;
    check_settings(set)?;
    let out = OutputDir::create(&opts.out_dir, "run", &input_files(loaded))?;
    let mut rec = Recorder::new(
        s,
        &parts.model,
        &parts.limits,
        &parts.template,
        &parts.infos,
        parts.cost_tasks.as_ref(),
        &parts.diag_names,
    );

    let mut robot = Robot::connect(&opts.host, &ClientSettings::default())?;
    let mut stats = DriveStats {
        host: opts.host.clone(),
        server_version: robot.server_version(),
        velocity: format!("{:?}", set.velocity).to_lowercase(),
        min_success_rate: 1.0,
        ..DriveStats::default()
    };
    if set.recover {
        robot.automatic_error_recovery()?;
    }
    // libfranka's setDefaultBehavior thresholds (examples_common.cpp), lower and upper alike.
    robot.set_collision_behavior(&CollisionBehavior {
        lower_torque_acceleration: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0],
        upper_torque_acceleration: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0],
        lower_torque_nominal: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0],
        upper_torque_nominal: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0],
        lower_force_acceleration: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0],
        upper_force_acceleration: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0],
        lower_force_nominal: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0],
        upper_force_nominal: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0],
    })?;
    let mut state = RobotState::default();
    check_start(
        &mut robot,
        &mut state,
        parts.cl.plant.q(),
        parts.cl.reference.as_ref(),
        &parts.template,
        set,
    )?;

    let mut lp = Loop::new(n, &parts.template, parts.cl.controller.preview(), set, s.duration);
    parts.cl.controller.reset();
    robot.start_torque_control()?;
    let wall = Instant::now();
    let status =
        lp.run(&mut robot, &mut state, &mut parts.cl, &parts.limits.2, s.duration, &mut rec, &mut stats);
    let wall_time_s = wall.elapsed().as_secs_f64();
    let status = status?;
    stats.final_speed = state.dq.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    stats.cycle_us = crate::metrics::StepTimes::from_ns(&mut lp.cycles);
    stats.response_us = crate::metrics::StepTimes::from_ns(&mut lp.responses);
    let (mut summary, log) = conclude(loaded, &parts, rec, status, wall_time_s);
    summary.drive = Some(stats);
    write_outputs(&summary, &log, &parts.template, &parts.diag_names, opts.plots, out)?;
    Ok(summary)
}

fn check_settings(set: &DriveSettings) -> ExperimentResult<()> {
    for (key, v) in [
        ("--state-timeout-ms", set.state_timeout_ms),
        ("--start-tolerance", set.start_tolerance),
        ("--rest-velocity", set.rest_velocity),
        ("--torque-rate", set.torque_rate),
        ("--ramp-time", set.ramp_time),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ExperimentError::Option {
                key: key.into(),
                value: format!("{v}"),
                reason: "must be positive and finite".into(),
            });
        }
    }
    Ok(())
}

/// Refuse to start unless the robot is idle without errors, at rest over 50 states, and at the
/// scenario's start (`q0`, which every task reference starts from) and, for a joint reference,
/// at its first sample — each within the tolerance.
fn check_start(
    robot: &mut Robot,
    state: &mut RobotState,
    q0: &[f64],
    reference: &dyn tdectl_sim::reference::Reference,
    template: &ReferenceSample,
    set: &DriveSettings,
) -> ExperimentResult<()> {
    let timeout = Duration::from_secs_f64(set.state_timeout_ms * 1e-3).max(Duration::from_millis(100));
    let mut fastest = (0usize, 0.0f64);
    for _ in 0..50 {
        robot.receive_state(timeout, state)?;
        for (j, v) in state.dq.iter().enumerate() {
            if v.abs() > fastest.1 {
                fastest = (j, v.abs());
            }
        }
    }
    let refuse = |reason: String| Err(ExperimentError::Refused(reason));
    if state.robot_mode != RobotMode::Idle || state.has_errors() {
        return refuse(format!(
            "the robot is in mode {:?} with errors [{}] (reflex reason [{}]); clear it (--recover runs the automatic error recovery)",
            state.robot_mode,
            RobotState::names(&state.errors),
            RobotState::names(&state.reflex_reason)
        ));
    }
    if fastest.1 > set.rest_velocity {
        return refuse(format!(
            "the robot is not at rest: joint {} moves at {:.4} rad/s (more than --rest-velocity {} rad/s)",
            fastest.0, fastest.1, set.rest_velocity
        ));
    }
    let mut first = template.clone();
    reference.sample(0.0, &mut first);
    let joint_target = first.joint.as_ref().map(|j| &j.q);
    for j in 0..7 {
        for (what, want) in [
            ("the scenario's start (initial_q)", Some(q0[j])),
            ("the reference's first sample", joint_target.map(|q| q[j])),
        ] {
            if let Some(w) = want.filter(|w| (w - state.q[j]).abs() > set.start_tolerance) {
                return refuse(format!(
                    "joint {j} is at {:.4} rad, {what} at {w:.4} rad: {:.4} rad apart (more than --start-tolerance {} rad); move the robot there first",
                    state.q[j],
                    (w - state.q[j]).abs(),
                    set.start_tolerance
                ));
            }
        }
    }
    Ok(())
}

/// The loop's buffers, allocated before the start.
struct Loop {
    meas: Measurement,
    sample: ReferenceSample,
    command: [f64; 7],
    sent: [f64; 7],
    q_prev: [f64; 7],
    v_prev: [f64; 7],
    dq_prev: [f64; 7],
    q_now: Vec<f64>,
    v_now: Vec<f64>,
    zeros: Vec<f64>,
    diagnostics: Vec<f64>,
    cycles: Vec<u64>,
    responses: Vec<u64>,
    set: DriveSettings,
}

impl Loop {
    fn new(n: usize, template: &ReferenceSample, preview: usize, set: &DriveSettings, duration: f64) -> Self {
        // Room for every cycle of the run and its ramp: the loop pushes without reallocating.
        let cycles = (duration / 1e-3) as usize + (set.ramp_time / 1e-3) as usize + 100;
        let mut sample = template.clone();
        sample.preview = vec![template.clone(); preview];
        Self {
            meas: Measurement::zeros(n),
            sample,
            command: [0.0; 7],
            sent: [0.0; 7],
            q_prev: [0.0; 7],
            v_prev: [0.0; 7],
            dq_prev: [0.0; 7],
            q_now: vec![0.0; n],
            v_now: vec![0.0; n],
            zeros: vec![0.0; n],
            diagnostics: Vec::new(),
            cycles: Vec::with_capacity(cycles),
            responses: Vec::with_capacity(cycles),
            set: set.clone(),
        }
    }

    /// The run: until `duration` of robot time, then the clean stop. The status, or an error of
    /// the recorder. On any failure the motion is stopped (StopMove) before returning.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        robot: &mut Robot,
        state: &mut RobotState,
        cl: &mut tdectl_sim::ClosedLoop<'static>,
        torque_limit: &[f64],
        duration: f64,
        rec: &mut Recorder,
        stats: &mut DriveStats,
    ) -> ExperimentResult<LoopStatus> {
        self.diagnostics = vec![0.0; cl.controller.diagnostic_names().len()];
        let dt = 1e-3;
        let timeout = Duration::from_secs_f64(self.set.state_timeout_ms * 1e-3);
        let mut first_id = None;
        let mut last_arrival: Option<Instant> = None;
        let mut consecutive_missed = 0usize;
        let mut stop_from: Option<f64> = None;
        let mut k = 0usize;
        loop {
            let received = match robot.receive_state(timeout, state) {
                Ok(r) => r,
                Err(e) => {
                    return Ok(self.abort(
                        robot,
                        stats,
                        elapsed(first_id, state, dt),
                        format!("watchdog: {e}"),
                    ))
                }
            };
            let arrival = Instant::now();
            if let Some(prev) = last_arrival {
                self.cycles.push((arrival - prev).as_nanos() as u64);
            }
            last_arrival = Some(arrival);
            let id0 = *first_id.get_or_insert(state.message_id);
            let t = (state.message_id - id0) as f64 * dt;
            stats.states_skipped += received.skipped;
            stats.min_success_rate = stats.min_success_rate.min(state.control_command_success_rate);
            if let Some(status) = match robot.poll_motion() {
                Ok(s) => s,
                Err(e) => return Ok(self.abort(robot, stats, t, format!("robot: {e}"))),
            } {
                let why =
                    FrankaError::MotionEnded { status, reflex: RobotState::names(&state.reflex_reason) };
                return Ok(self.abort(robot, stats, t, why.to_string()));
            }
            if state.robot_mode != RobotMode::Move || state.has_errors() {
                return Ok(self.abort(
                    robot,
                    stats,
                    t,
                    format!(
                        "the robot left the motion: mode {:?}, errors [{}], reflex reason [{}]",
                        state.robot_mode,
                        RobotState::names(&state.errors),
                        RobotState::names(&state.reflex_reason)
                    ),
                ));
            }
            if k > 0 {
                let applied = state
                    .tau_j_d
                    .iter()
                    .zip(&self.sent)
                    .all(|(a, s)| (a - s).abs() <= 1e-5 * s.abs().max(1.0));
                if applied {
                    consecutive_missed = 0;
                } else {
                    stats.commands_not_applied += 1;
                    consecutive_missed += 1;
                    stats.max_consecutive_not_applied =
                        stats.max_consecutive_not_applied.max(consecutive_missed);
                    if consecutive_missed > self.set.max_missed_commands {
                        return Ok(self.abort(robot, stats, t, format!(
                            "communication: {consecutive_missed} consecutive commands did not reach the robot in time (more than --max-missed-commands {})",
                            self.set.max_missed_commands
                        )));
                    }
                }
            }
            let gap = if k == 0 { dt } else { (received.skipped + 1) as f64 * dt };
            self.measure(state, t, gap, k == 0);
            // The end: the ramp of the torque to zero over ramp_time, the controller still running.
            if t >= duration - 1e-9 {
                let from = *stop_from.get_or_insert(t);
                let scale = 1.0 - (t - from) / self.set.ramp_time;
                if scale <= 0.0 {
                    stats.stop = match robot.finish_torque_control(&[0.0; 7]) {
                        Ok(()) => "finished".into(),
                        Err(e) => format!("the finish failed: {e}"),
                    };
                    return Ok(if stats.stop == "finished" {
                        LoopStatus::Ok
                    } else {
                        LoopStatus::Failed { time: t, reason: stats.stop.clone() }
                    });
                }
                self.sample_reference(cl, t);
                match cl.controller.step(&self.meas, &self.sample) {
                    Ok(tau) if tau.iter().all(|x| x.is_finite()) => {
                        for j in 0..7 {
                            self.command[j] = scale * tau[j];
                        }
                    }
                    _ => self.command.fill(0.0),
                }
                self.safety(state, torque_limit, stats);
                if let Err(e) = self.send(robot, state.message_id, arrival) {
                    return Ok(self.abort(robot, stats, t, format!("robot: {e}")));
                }
                continue;
            }
            self.sample_reference(cl, t);
            let start = Instant::now();
            let result = cl.controller.step(&self.meas, &self.sample);
            let step_time_ns = start.elapsed().as_nanos() as u64;
            let failure = match result {
                Ok(tau) => match tau.iter().position(|x| !x.is_finite()) {
                    None => {
                        self.command.copy_from_slice(tau.as_slice());
                        None
                    }
                    Some(j) => Some(format!("the controller commanded a non-finite torque on joint {j}")),
                },
                Err(e) => Some(format!("controller: {e}")),
            };
            if let Some(why) = failure {
                return Ok(self.abort(robot, stats, t, why));
            }
            self.safety(state, torque_limit, stats);
            if let Err(e) = self.send(robot, state.message_id, arrival) {
                return Ok(self.abort(robot, stats, t, format!("robot: {e}")));
            }
            stats.states += 1;
            cl.controller.diagnostics(&mut self.diagnostics);
            self.q_now.copy_from_slice(&state.q);
            self.v_now.copy_from_slice(&state.dq);
            rec.record(&StepRecord {
                k,
                time: t,
                q_true: &self.q_now,
                v_true: &self.v_now,
                measurement: &self.meas,
                reference: &self.sample,
                tau_command: &self.command,
                tau_applied: &self.command,
                tau_external: &self.zeros,
                step_time_ns,
                diagnostics: &self.diagnostics,
                controller: cl.controller.as_ref(),
                fault_active: false,
                watchdog: 0,
                controller_error: None,
            })?;
            k += 1;
        }
    }

    /// The measurement of `state` at `t`, `gap` s after the previous one: q; q̇ and q̈ by the
    /// chosen source; τ₀ the robot's `tau_J_d` (the command it applied, without gravity: what the
    /// acceleration since the last state answers, whatever was dropped on the way).
    fn measure(&mut self, state: &RobotState, t: f64, gap: f64, first: bool) {
        let m = &mut self.meas;
        m.time = t;
        for j in 0..7 {
            let q = state.q[j];
            let v = match self.set.velocity {
                VelocitySource::Robot => state.dq[j],
                VelocitySource::Difference if first => 0.0,
                VelocitySource::Difference => (q - self.q_prev[j]) / gap,
            };
            let a = match (self.set.velocity, first) {
                (_, true) => 0.0,
                (VelocitySource::Robot, false) => (state.dq[j] - self.dq_prev[j]) / gap,
                (VelocitySource::Difference, false) => (v - self.v_prev[j]) / gap,
            };
            m.q[j] = q;
            m.v[j] = v;
            m.a[j] = a;
            m.tau_prev[j] = state.tau_j_d[j];
            self.q_prev[j] = q;
            self.v_prev[j] = v;
            self.dq_prev[j] = state.dq[j];
        }
    }

    fn sample_reference(&mut self, cl: &tdectl_sim::ClosedLoop<'static>, t: f64) {
        cl.reference.sample(t, &mut self.sample);
        for (i, p) in self.sample.preview.iter_mut().enumerate() {
            cl.reference.sample(t + (i + 1) as f64 * 1e-3, p);
        }
    }

    /// The torque limit, then the torque rate against what the robot applied last (τ_J_d), as
    /// libfranka's `limitRate` does.
    fn safety(&mut self, state: &RobotState, torque_limit: &[f64], stats: &mut DriveStats) {
        let step = self.set.torque_rate * 1e-3;
        let (mut clamped, mut limited) = (false, false);
        for (j, &lim) in torque_limit.iter().enumerate().take(7) {
            let c = self.command[j].clamp(-lim, lim);
            clamped |= c != self.command[j];
            let r = c.clamp(state.tau_j_d[j] - step, state.tau_j_d[j] + step).clamp(-lim, lim);
            limited |= r != c;
            self.command[j] = r;
        }
        stats.torque_clamped_steps += clamped as usize;
        stats.rate_limited_steps += limited as usize;
    }

    fn send(&mut self, robot: &mut Robot, id: u64, arrival: Instant) -> Result<(), FrankaError> {
        robot.send_torque(id, &self.command, false)?;
        self.responses.push(arrival.elapsed().as_nanos() as u64);
        self.sent = self.command;
        Ok(())
    }

    /// Stop the motion after a failure (StopMove: the robot brakes and holds) and say why.
    fn abort(&mut self, robot: &mut Robot, stats: &mut DriveStats, t: f64, why: String) -> LoopStatus {
        let stopped = match robot.stop() {
            Ok(()) => "StopMove sent".to_string(),
            Err(e) => format!("StopMove failed: {e}"),
        };
        stats.stop = format!("{why}; {stopped}");
        LoopStatus::Failed { time: t, reason: stats.stop.clone() }
    }
}

fn elapsed(first_id: Option<u64>, state: &RobotState, dt: f64) -> f64 {
    first_id.map_or(0.0, |id0| (state.message_id.saturating_sub(id0)) as f64 * dt)
}
