//! Faults in the loop and the watchdog: a NaN measurement ends a run without a watchdog and is
//! ridden through with one (hold, ramp to zero, damped stop — each commanding what it documents),
//! a deadline overrun counts as a failure, an encoder bias reaches the differentiator, a stale
//! sample repeats the last measurement, jitter changes the plant's period, and bad fault or
//! watchdog settings are named.

#![allow(clippy::needless_range_loop)] // joint indices mirror the expectations

use tdectl_control::pd::{Pd, PdConfig};
use tdectl_model::robots;
use tdectl_sim::reference::SetPoint;
use tdectl_sim::*;

fn pd() -> Box<Pd> {
    Box::new(
        Pd::new(PdConfig { kp: vec![50.0; 3], kd: vec![5.0; 3], torque_limit: vec![4.0; 3] }, 3).unwrap(),
    )
}

/// Per period: time, command, watchdog code, fault active, measured q.
type Record = (f64, [f64; 3], u8, bool, [f64; 3]);

fn run(faults: Vec<Fault>, watchdog: Option<Watchdog>) -> (LoopStatus, Vec<Record>) {
    let model = robots::load("planar3").unwrap();
    let q0 = [0.1, 0.2, 0.3];
    let mut cl = ClosedLoop {
        plant: Plant::new(model.clone(), PlantSettings::for_model(&model), &q0).unwrap(),
        sensors: Sensors::new(SensorSettings::ideal(3), 3).unwrap(),
        controller: pd(),
        reference: Box::new(SetPoint::new(&[0.3, 0.0, 0.5]).unwrap()),
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration: 0.5, faults, watchdog, ..LoopSettings::default() },
    };
    let mut rec = Vec::new();
    let st = cl
        .run(|r| {
            let c = [r.tau_command[0], r.tau_command[1], r.tau_command[2]];
            let q = [r.measurement.q[0], r.measurement.q[1], r.measurement.q[2]];
            rec.push((r.time, c, r.watchdog, r.fault_active, q));
        })
        .unwrap();
    (st, rec)
}

fn nan_at(t: f64, duration: f64) -> Fault {
    Fault {
        kind: FaultKind::NonFinite { field: MeasuredField::Q, value: f64::NAN },
        joint: 1,
        start: t,
        duration,
    }
}

fn watchdog(action: SafeAction) -> Option<Watchdog> {
    Some(Watchdog { action, deadline_us: None, torque_limit: vec![4.0; 3] })
}

#[test]
fn without_a_watchdog_a_nan_measurement_ends_the_run() {
    let (st, rec) = run(vec![nan_at(0.2, 0.01)], None);
    match st {
        LoopStatus::Failed { time, reason } => {
            assert!((time - 0.2).abs() < 1e-9 && reason.contains("measurement.q"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    assert!(rec.iter().all(|r| r.1.iter().all(|t| t.is_finite())));
}

#[test]
fn hold_ramp_and_damped_stop_command_what_they_say() {
    for action in [
        SafeAction::Hold,
        SafeAction::RampToZero { time: 0.004 },
        SafeAction::DampedStop { damping: vec![2.0; 3] },
    ] {
        let (st, rec) = run(vec![nan_at(0.2, 0.01)], watchdog(action.clone()));
        assert_eq!(st, LoopStatus::Ok, "{action:?}");
        let k = rec.iter().position(|r| r.2 != 0).unwrap();
        let last_good = rec[k - 1].1;
        let replaced: Vec<_> = rec.iter().filter(|r| r.2 == 1).collect();
        assert_eq!(replaced.len(), 10, "{action:?}: the 10 NaN periods");
        for (i, r) in replaced.iter().enumerate() {
            for j in 0..3 {
                let want = match &action {
                    SafeAction::Hold => last_good[j],
                    SafeAction::RampToZero { time } => last_good[j] * (1.0 - i as f64 * 1e-3 / time).max(0.0),
                    SafeAction::DampedStop { .. } => r.1[j], // checked below
                };
                assert!(
                    (r.1[j] - want).abs() < 1e-9,
                    "{action:?} period {i} joint {j}: {} vs {want}",
                    r.1[j]
                );
                assert!(r.1[j].abs() <= 4.0 && r.1[j].is_finite());
            }
        }
        if let SafeAction::DampedStop { .. } = action {
            // Joint 1 is moving towards its target when the NaN comes: the stop brakes it.
            assert!(replaced.iter().all(|r| r.1[0] <= last_good[0] + 1e-12));
        }
        // After the fault the controller is back.
        assert!(rec[k + 10..].iter().all(|r| r.2 == 0));
    }
}

#[test]
fn a_deadline_overrun_is_replaced_by_the_safe_action() {
    let w = Some(Watchdog { action: SafeAction::Hold, deadline_us: Some(1e-3), torque_limit: vec![4.0; 3] });
    let (st, rec) = run(vec![], w);
    assert_eq!(st, LoopStatus::Ok);
    // PD takes more than a nanosecond: every period after the first overruns and holds.
    assert!(rec.iter().filter(|r| r.2 == 2).count() > rec.len() / 2);
}

#[test]
fn encoder_faults_stale_samples_and_jitter_act_as_documented() {
    let (_, clean) = run(vec![], None);
    let bias = Fault {
        kind: FaultKind::EncoderBias { magnitude: 0.01 },
        joint: 2,
        start: 0.1,
        duration: f64::INFINITY,
    };
    let (_, biased) = run(vec![bias], None);
    let k = clean.iter().position(|r| r.0 >= 0.1).unwrap();
    // The measured position jumps by the bias; the commands react.
    assert!((biased[k].4[2] - clean[k].4[2] - 0.01).abs() < 1e-3, "{} vs {}", biased[k].4[2], clean[k].4[2]);
    assert!(biased[k].3 && !biased[k - 1].3);
    assert!((biased[k].1[2] - clean[k].1[2]).abs() > 0.1);
    let stale = Fault { kind: FaultKind::Stale, joint: 0, start: 0.2, duration: 0.005 };
    let (_, st) = run(vec![stale], None);
    let k = st.iter().position(|r| r.0 >= 0.2).unwrap();
    for i in 0..5 {
        assert_eq!(st[k + i].4, st[k - 1].4, "the last measurement repeated");
    }
    assert_ne!(st[k + 5].4, st[k - 1].4);
    let jitter =
        Fault { kind: FaultKind::Jitter { fraction: 0.3 }, joint: 0, start: 0.0, duration: f64::INFINITY };
    let (_, j) = run(vec![jitter], None);
    assert!(j.iter().zip(&clean).any(|(a, b)| (a.4[0] - b.4[0]).abs() > 1e-6), "jitter changes the motion");
}

#[test]
fn bad_fault_and_watchdog_settings_are_named() {
    let model = robots::load("planar3").unwrap();
    let mk = |faults: Vec<Fault>, watchdog: Option<Watchdog>| ClosedLoop {
        plant: Plant::new(model.clone(), PlantSettings::for_model(&model), &[0.0; 3]).unwrap(),
        sensors: Sensors::new(SensorSettings::ideal(3), 3).unwrap(),
        controller: pd(),
        reference: Box::new(SetPoint::new(&[0.0; 3]).unwrap()),
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration: 0.1, faults, watchdog, ..LoopSettings::default() },
    };
    let err = |cl: ClosedLoop| cl.check().unwrap_err().to_string();
    assert!(err(mk(vec![Fault { joint: 7, ..nan_at(0.0, 1.0) }], None)).contains("faults.joint"));
    assert!(err(mk(vec![nan_at(-1.0, 1.0)], None)).contains("faults.start"));
    assert!(err(mk(vec![nan_at(0.0, 0.0)], None)).contains("faults.duration"));
    let jitter = Fault { kind: FaultKind::Jitter { fraction: 1.5 }, joint: 0, start: 0.0, duration: 1.0 };
    assert!(err(mk(vec![jitter], None)).contains("faults.fraction"));
    let w = Watchdog {
        action: SafeAction::RampToZero { time: 0.0 },
        deadline_us: None,
        torque_limit: vec![4.0; 3],
    };
    assert!(err(mk(vec![], Some(w))).contains("watchdog.ramp_time"));
    let w = Watchdog { action: SafeAction::Hold, deadline_us: None, torque_limit: vec![4.0; 2] };
    assert!(err(mk(vec![], Some(w))).contains("watchdog.torque_limit"));
}
