//! The closed loop: each period, apply due payload events, measure, sample the reference, step
//! the controller (timed), apply disturbances, hold the command over the period on the plant.

use crate::disturbance::Disturbances;
use crate::error::{SimError, SimResult};
use crate::fault::{Fault, FaultKind, MeasuredField, Watchdog};
use crate::plant::Plant;
use crate::reference::Reference;
use crate::sensor::Sensors;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use tdectl_control::{Controller, Measurement, ReferenceSample};
use tdectl_model::{FrameId, Payload, PayloadId};

/// A payload attached or dropped at a given time.
#[derive(Clone, Debug, PartialEq)]
pub struct PayloadEvent {
    /// Time, s.
    pub time: f64,
    /// What happens.
    pub action: PayloadAction,
}

/// Attach a payload, or drop the one attached by an earlier event.
#[derive(Clone, Debug, PartialEq)]
pub enum PayloadAction {
    /// Attach `payload` at `frame`.
    Attach {
        /// Frame.
        frame: FrameId,
        /// The load.
        payload: Payload,
    },
    /// Drop the payload attached by event number `event` (index into the event list).
    Drop {
        /// Index of the attach event.
        event: usize,
    },
}

/// Loop settings.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Sampling period T_s, s.
    pub dt: f64,
    /// Run length, s.
    pub duration: f64,
    /// A run is `diverged` when a joint leaves its position limits by more than this, rad or m.
    pub position_margin: f64,
    /// … or moves faster than this many times its velocity limit.
    pub velocity_factor: f64,
    /// Faults to inject (none by default).
    pub faults: Vec<Fault>,
    /// The safe action when the controller fails (None: the run ends `failed`).
    pub watchdog: Option<Watchdog>,
    /// Seed of the sampling jitter.
    pub seed: u64,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: 10.0,
            position_margin: 0.5,
            velocity_factor: 10.0,
            faults: Vec::new(),
            watchdog: None,
            seed: 0,
        }
    }
}

/// What one period looked like, handed to the observer.
pub struct StepRecord<'a> {
    /// Period index.
    pub k: usize,
    /// Time at the start of the period, s.
    pub time: f64,
    /// True joint positions at `time`.
    pub q_true: &'a [f64],
    /// True joint velocities at `time`.
    pub v_true: &'a [f64],
    /// What the controller saw.
    pub measurement: &'a Measurement,
    /// The reference it was given.
    pub reference: &'a ReferenceSample,
    /// Its command.
    pub tau_command: &'a [f64],
    /// The torque the actuators applied this period (after saturation).
    pub tau_applied: &'a [f64],
    /// External torque this period.
    pub tau_external: &'a [f64],
    /// Wall time of `Controller::step`, ns.
    pub step_time_ns: u64,
    /// The controller's diagnostics.
    pub diagnostics: &'a [f64],
    /// The controller, after its step (e.g. to look at the QPs it solved).
    pub controller: &'a dyn Controller,
    /// Whether an injected fault acted in this period.
    pub fault_active: bool,
    /// What the watchdog did: 0 nothing, 1 replaced a failed step (error or non-finite torque),
    /// 2 replaced an overrun step.
    pub watchdog: u8,
    /// The controller's error of this period, if it failed.
    pub controller_error: Option<&'a str>,
}

impl std::fmt::Debug for StepRecord<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StepRecord")
            .field("k", &self.k)
            .field("time", &self.time)
            .field("q_true", &self.q_true)
            .field("tau_command", &self.tau_command)
            .field("controller", &self.controller.name())
            .finish_non_exhaustive()
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum LoopStatus {
    /// Ran to the end.
    Ok,
    /// The state blew up or left the documented bounds.
    Diverged {
        /// When, s.
        time: f64,
        /// Why.
        reason: String,
    },
    /// The controller (or another component) failed.
    Failed {
        /// When, s.
        time: f64,
        /// Why.
        reason: String,
    },
}

/// The parts of one closed-loop run.
pub struct ClosedLoop<'a> {
    /// The plant (owns the true model).
    pub plant: Plant,
    /// The sensors.
    pub sensors: Sensors,
    /// The controller.
    pub controller: Box<dyn Controller + 'a>,
    /// The reference.
    pub reference: Box<dyn Reference + 'a>,
    /// Disturbances.
    pub disturbances: Disturbances,
    /// Payload schedule.
    pub payload_events: Vec<PayloadEvent>,
    /// Settings.
    pub settings: LoopSettings,
}

impl ClosedLoop<'_> {
    /// Check the settings and the payload schedule.
    pub fn check(&self) -> SimResult<()> {
        let s = &self.settings;
        for (field, v) in [
            ("dt", s.dt),
            ("duration", s.duration),
            ("position_margin", s.position_margin),
            ("velocity_factor", s.velocity_factor),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::Setting {
                    field,
                    value: format!("{v}"),
                    reason: "must be positive and finite",
                });
            }
        }
        let n = self.plant.model().nv();
        for f in &s.faults {
            f.check(n)?;
        }
        if let Some(w) = &s.watchdog {
            w.check(n)?;
        }
        if self.controller.nv() != self.plant.model().nv() {
            return Err(SimError::Setting {
                field: "controller",
                value: format!("{} joints", self.controller.nv()),
                reason: "does not match the robot",
            });
        }
        for (i, e) in self.payload_events.iter().enumerate() {
            if !(e.time.is_finite() && e.time >= 0.0) {
                return Err(SimError::Setting {
                    field: "payload.time",
                    value: format!("{}", e.time),
                    reason: "must be finite and ≥ 0",
                });
            }
            if let PayloadAction::Drop { event } = e.action {
                let ok = self.payload_events.get(event).is_some_and(|a| {
                    matches!(a.action, PayloadAction::Attach { .. }) && a.time <= e.time && event != i
                });
                if !ok {
                    return Err(SimError::Setting {
                        field: "payload.drop",
                        value: format!("{event}"),
                        reason: "must name an earlier attach event",
                    });
                }
            }
        }
        Ok(())
    }

    /// Run to the end (or until divergence/failure), calling `observer` once per period.
    /// Nothing allocates inside the loop except what the observer does.
    pub fn run(&mut self, mut observer: impl FnMut(&StepRecord)) -> SimResult<LoopStatus> {
        self.check()?;
        let n = self.plant.model().nv();
        let dt = self.settings.dt;
        let steps = (self.settings.duration / dt).round() as usize;
        let mut sample = self.reference.template();
        // Predictive controllers get their preview in the sample, refilled every period.
        let template = self.reference.template();
        sample.preview = vec![template; self.controller.preview()];
        let mut external = vec![0.0; n];
        let mut command = vec![0.0; n];
        let (mut q_now, mut v_now) = (vec![0.0; n], vec![0.0; n]);
        let mut diagnostics = vec![0.0; self.controller.diagnostic_names().len()];
        let mut attached: Vec<Option<PayloadId>> = vec![None; self.payload_events.len()];
        let mut done = vec![false; self.payload_events.len()];
        let limits: Vec<(f64, f64, f64)> = self
            .plant
            .model()
            .joints()
            .iter()
            .map(|j| (j.limits.lower, j.limits.upper, j.limits.velocity))
            .collect();
        let mut delivered = Measurement::zeros(n);
        let mut last_safe = vec![0.0; n];
        last_safe.copy_from_slice(self.plant.applied_torque());
        let mut last_v = vec![0.0; n];
        let mut failing_since: Option<f64> = None;
        let mut error_text = String::with_capacity(256);
        let mut jitter_rng = ChaCha8Rng::seed_from_u64(self.settings.seed ^ 0x6a17);
        self.controller.reset();
        self.sensors.reset();
        for k in 0..steps {
            let t = k as f64 * dt;
            for (i, e) in self.payload_events.iter().enumerate() {
                if !done[i] && e.time <= t + 1e-12 {
                    done[i] = true;
                    match &e.action {
                        PayloadAction::Attach { frame, payload } => {
                            attached[i] = Some(self.plant.model_mut().attach_payload(*frame, *payload)?);
                        }
                        PayloadAction::Drop { event } => {
                            if let Some(id) = attached[*event].take() {
                                self.plant.model_mut().detach_payload(id)?;
                            }
                        }
                    }
                }
            }
            // Divergence checks on the true state.
            for (i, &(lo, hi, vmax)) in limits.iter().enumerate() {
                let (q, v) = (self.plant.q()[i], self.plant.v()[i]);
                let m = self.settings.position_margin;
                if q < lo - m || q > hi + m {
                    return Ok(LoopStatus::Diverged {
                        time: t,
                        reason: format!(
                            "joint {i} at {q:.4} left its limits [{lo:.4}, {hi:.4}] by more than {m}"
                        ),
                    });
                }
                if v.abs() > self.settings.velocity_factor * vmax {
                    return Ok(LoopStatus::Diverged {
                        time: t,
                        reason: format!(
                            "joint {i} velocity {v:.4} exceeds {} × its limit {vmax:.4}",
                            self.settings.velocity_factor
                        ),
                    });
                }
            }
            // Encoder faults act before the sensors (the differentiator sees them).
            let mut fault_active = false;
            for j in 0..n {
                let mut bias = 0.0;
                for f in self.settings.faults.iter().filter(|f| f.joint == j && f.active(t)) {
                    if let FaultKind::EncoderBias { magnitude } = f.kind {
                        bias += magnitude;
                        fault_active = true;
                    }
                }
                self.sensors.set_bias(j, bias);
            }
            let meas = self.sensors.measure(t, self.plant.q(), self.plant.applied_torque(), dt)?;
            let stale = self.settings.faults.iter().any(|f| f.kind == FaultKind::Stale && f.active(t));
            if !stale || k == 0 {
                // Field by field: a derived clone_from would allocate.
                delivered.time = meas.time;
                delivered.q.copy_from(&meas.q);
                delivered.v.copy_from(&meas.v);
                delivered.a.copy_from(&meas.a);
                delivered.tau_prev.copy_from(&meas.tau_prev);
            }
            fault_active |= stale;
            for f in self.settings.faults.iter().filter(|f| f.active(t)) {
                if let FaultKind::NonFinite { field, value } = f.kind {
                    let target = match field {
                        MeasuredField::Q => &mut delivered.q,
                        MeasuredField::V => &mut delivered.v,
                        MeasuredField::A => &mut delivered.a,
                        MeasuredField::TauPrev => &mut delivered.tau_prev,
                    };
                    target[f.joint] = value;
                    fault_active = true;
                }
            }
            if delivered.v.iter().all(|x| x.is_finite()) {
                last_v.copy_from_slice(delivered.v.as_slice());
            }
            self.reference.sample(t, &mut sample);
            for (i, p) in sample.preview.iter_mut().enumerate() {
                self.reference.sample(t + (i + 1) as f64 * dt, p);
            }
            let start = Instant::now();
            let result = self.controller.step(&delivered, &sample);
            let step_time_ns = start.elapsed().as_nanos() as u64;
            error_text.clear();
            let mut failed = match result {
                Ok(tau) => {
                    command.copy_from_slice(tau.as_slice());
                    match command.iter().position(|x| !x.is_finite()) {
                        Some(i) => {
                            use std::fmt::Write as _;
                            // Into the preallocated buffer: no allocation on this path either.
                            let _ =
                                write!(error_text, "controller commanded a non-finite torque on joint {i}");
                            1
                        }
                        None => 0,
                    }
                }
                Err(e) => {
                    use std::fmt::Write as _;
                    let _ = write!(error_text, "controller: {e}");
                    1
                }
            };
            if failed == 0 {
                if let Some(d) = self.settings.watchdog.as_ref().and_then(|w| w.deadline_us) {
                    if step_time_ns as f64 / 1000.0 > d {
                        failed = 2;
                    }
                }
            }
            let watchdog_action = match (&self.settings.watchdog, failed) {
                (_, 0) => {
                    last_safe.copy_from_slice(&command);
                    failing_since = None;
                    0
                }
                (None, _) => return Ok(LoopStatus::Failed { time: t, reason: error_text.clone() }),
                (Some(w), code) => {
                    let since = t - *failing_since.get_or_insert(t);
                    w.command(&last_safe, &last_v, since, &mut command);
                    code
                }
            };
            self.controller.diagnostics(&mut diagnostics);
            self.disturbances.evaluate(t, dt, &mut external);
            self.plant.set_external_torque(&external)?;
            // The record shows the state at t, before the period is simulated.
            q_now.copy_from_slice(self.plant.q());
            v_now.copy_from_slice(self.plant.v());
            let mut period = dt;
            for f in self.settings.faults.iter().filter(|f| f.active(t)) {
                if let FaultKind::Jitter { fraction } = f.kind {
                    period = dt * (1.0 + fraction * (2.0 * jitter_rng.gen::<f64>() - 1.0));
                    fault_active = true;
                }
            }
            match self.plant.step(&command, period) {
                Ok(()) => {}
                Err(SimError::Diverged { time, joint }) => {
                    return Ok(LoopStatus::Diverged {
                        time,
                        reason: format!("joint {joint} state is not finite"),
                    })
                }
                Err(e) => return Err(e),
            }
            observer(&StepRecord {
                k,
                time: t,
                q_true: &q_now,
                v_true: &v_now,
                measurement: &delivered,
                reference: &sample,
                tau_command: &command,
                tau_applied: self.plant.applied_torque(),
                tau_external: &external,
                step_time_ns,
                diagnostics: &diagnostics,
                controller: self.controller.as_ref(),
                fault_active,
                watchdog: watchdog_action,
                controller_error: (watchdog_action != 0).then_some(error_text.as_str()),
            });
        }
        Ok(LoopStatus::Ok)
    }
}
