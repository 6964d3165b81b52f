//! Sensors, disturbances and the closed loop.

use nalgebra::DVector;
use tdectl_control::pd::{Pd, PdConfig};
use tdectl_control::{ControlResult, Controller, JointTarget, Measurement, ReferenceSample};
use tdectl_model::{robots, Payload};
use tdectl_sim::reference::Reference;
use tdectl_sim::*;
use tdectl_testkit::allocations_in;

#[test]
fn encoder_quantization_rounds_to_the_nearest_count() {
    let step = 1.25e-3_f64.to_radians();
    let mut s = Sensors::new(SensorSettings::dissertation(1), 1).unwrap();
    for q in [0.0, 0.3, -1.234567, 2.0 * step + 0.49 * step, 2.0 * step + 0.51 * step] {
        let m = s.measure(0.0, &[q], &[0.0], 1e-3).unwrap();
        let counts = m.q[0] / step;
        assert!((counts - counts.round()).abs() < 1e-6, "not on a count: {counts}");
        assert!((m.q[0] - q).abs() <= 0.5 * step + 1e-15);
    }
}

#[test]
fn backward_differences_are_the_dissertations() {
    // q = c t²: (q_k − q_{k−1})/T = c(2k − 1)T, (q_k − 2q_{k−1} + q_{k−2})/T² = 2c.
    let (c, dt) = (0.7, 1e-3);
    let mut s = Sensors::new(SensorSettings::ideal(1), 1).unwrap();
    for k in 0..10 {
        let t = k as f64 * dt;
        let m = s.measure(t, &[c * t * t], &[0.0], dt).unwrap();
        match k {
            0 => assert_eq!((m.v[0], m.a[0]), (0.0, 0.0), "at rest before the first sample"),
            1 => assert!((m.v[0] - c * dt).abs() < 1e-12),
            _ => {
                assert!((m.v[0] - c * (2 * k - 1) as f64 * dt).abs() < 1e-10, "k {k}: v {}", m.v[0]);
                assert!((m.a[0] - 2.0 * c).abs() < 1e-6, "k {k}: a {}", m.a[0]);
            }
        }
        assert_eq!(m.time, t);
    }
}

#[test]
fn quantization_makes_the_acceleration_estimate_noisy_and_low_pass_tames_it() {
    // Slow sinusoid through 1.25e-3 deg encoders: the raw q̈ estimate jumps by ±step/T² = ±21.8 rad/s².
    let run = |diff: Differentiation| {
        let mut settings = SensorSettings::dissertation(1);
        settings.differentiation = diff;
        let mut s = Sensors::new(settings, 1).unwrap();
        let mut worst = 0.0f64;
        for k in 0..5000 {
            let t = k as f64 * 1e-3;
            let m = s.measure(t, &[0.5 * (t).sin()], &[0.0], 1e-3).unwrap();
            if k > 500 {
                worst = worst.max((m.a[0] + 0.5 * t.sin()).abs());
            }
        }
        worst
    };
    let raw = run(Differentiation::BackwardDifference);
    let filtered = run(Differentiation::LowPass { cutoff_hz: 20.0 });
    assert!(raw > 10.0, "raw q̈ error {raw}");
    assert!(filtered < raw / 5.0, "filtered {filtered} vs raw {raw}");
}

#[test]
fn position_noise_has_the_requested_spread_and_is_seeded() {
    let mut settings = SensorSettings::ideal(1);
    settings.noise_std = vec![1e-3];
    settings.seed = 42;
    let sample = |settings: &SensorSettings| {
        let mut s = Sensors::new(settings.clone(), 1).unwrap();
        (0..20000).map(|_| s.measure(0.0, &[0.0], &[0.0], 1e-3).unwrap().q[0]).collect::<Vec<f64>>()
    };
    let a = sample(&settings);
    assert_eq!(a, sample(&settings), "same seed, same noise");
    let std = (a.iter().map(|x| x * x).sum::<f64>() / a.len() as f64).sqrt();
    assert!((std - 1e-3).abs() < 5e-5, "std {std}");
    settings.seed = 43;
    assert_ne!(a, sample(&settings));
}

#[test]
fn sensor_and_disturbance_settings_are_checked() {
    let mut s = SensorSettings::ideal(2);
    s.quantization = vec![0.0, -1.0];
    assert!(Sensors::new(s, 2).unwrap_err().to_string().contains("sensors.quantization"));
    let mut s = SensorSettings::ideal(2);
    s.differentiation = Differentiation::LowPass { cutoff_hz: 0.0 };
    assert!(Sensors::new(s, 2).unwrap_err().to_string().contains("cutoff_hz"));
    assert!(Sensors::new(SensorSettings::ideal(2), 3).is_err());
    let bad = Disturbance { joint: 5, kind: DisturbanceKind::Step { start: 0.0, magnitude: 1.0 } };
    assert!(Disturbances::new(vec![bad], 3).unwrap_err().to_string().contains("disturbance.joint"));
    let bad =
        Disturbance { joint: 0, kind: DisturbanceKind::Impulse { start: 0.0, magnitude: 1.0, width: 0.0 } };
    assert!(Disturbances::new(vec![bad], 3).unwrap_err().to_string().contains("width"));
}

#[test]
fn disturbances_have_their_shapes() {
    let list = vec![
        Disturbance { joint: 0, kind: DisturbanceKind::Step { start: 1.0, magnitude: 2.0 } },
        Disturbance { joint: 1, kind: DisturbanceKind::Impulse { start: 0.5, magnitude: -3.0, width: 0.01 } },
        Disturbance {
            joint: 2,
            kind: DisturbanceKind::Sinusoid { start: 0.0, amplitude: 1.5, frequency_hz: 2.0, phase: 0.0 },
        },
    ];
    let mut d = Disturbances::new(list, 3).unwrap();
    let mut out = [0.0; 3];
    d.evaluate(0.999, 1e-3, &mut out);
    assert_eq!(out[0], 0.0);
    d.evaluate(1.0, 1e-3, &mut out);
    assert_eq!(out[0], 2.0);
    d.evaluate(0.505, 1e-3, &mut out);
    assert_eq!(out[1], -3.0);
    d.evaluate(0.511, 1e-3, &mut out);
    assert_eq!(out[1], 0.0);
    d.evaluate(0.125, 1e-3, &mut out);
    assert!((out[2] - 1.5).abs() < 1e-12, "quarter period of 2 Hz");
    // Band-limited noise: seeded, and smoother than white noise.
    let noise = |bw: f64| {
        let k = DisturbanceKind::BandLimitedNoise { start: 0.0, std: 1.0, bandwidth_hz: bw, seed: 3 };
        let mut d = Disturbances::new(vec![Disturbance { joint: 0, kind: k }], 1).unwrap();
        let mut out = [0.0];
        (0..5000)
            .map(|k| {
                d.evaluate(k as f64 * 1e-3, 1e-3, &mut out);
                out[0]
            })
            .collect::<Vec<f64>>()
    };
    let (slow, fast) = (noise(2.0), noise(200.0));
    assert_eq!(slow, noise(2.0));
    let roughness = |x: &[f64]| x.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>();
    assert!(roughness(&slow) < roughness(&fast) / 5.0);
}

/// A constant joint set-point (the reference module has richer ones; this keeps the test local).
struct Hold(Vec<f64>);

impl Reference for Hold {
    fn template(&self) -> ReferenceSample {
        ReferenceSample {
            time: 0.0,
            joint: Some(JointTarget::zeros(self.0.len())),
            tasks: vec![],
            preview: vec![],
        }
    }
    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        out.time = t;
        let j = out.joint.as_mut().unwrap();
        j.q.copy_from_slice(&self.0);
    }
    fn describe(&self) -> String {
        "hold".into()
    }
}

fn planar_loop<'a>(controller: Box<dyn Controller + 'a>, target: Vec<f64>, duration: f64) -> ClosedLoop<'a> {
    let model = robots::load("planar3").unwrap();
    let settings = PlantSettings::for_model(&model);
    ClosedLoop {
        plant: Plant::new(model, settings, &[0.0; 3]).unwrap(),
        sensors: Sensors::new(SensorSettings::dissertation(3), 3).unwrap(),
        controller,
        reference: Box::new(Hold(target)),
        disturbances: Disturbances::none(),
        payload_events: vec![],
        settings: LoopSettings { duration, ..LoopSettings::default() },
    }
}

fn pd() -> Box<dyn Controller> {
    Box::new(
        Pd::new(PdConfig { kp: vec![60.0; 3], kd: vec![6.0; 3], torque_limit: vec![10.0; 3] }, 3).unwrap(),
    )
}

#[test]
fn pd_reaches_a_set_point_and_the_observer_sees_every_period() {
    let target = vec![0.4, -0.3, 0.2];
    let mut cl = planar_loop(pd(), target.clone(), 3.0);
    let mut count = 0;
    let mut saturated = false;
    let mut last_err = f64::INFINITY;
    let status = cl
        .run(|r| {
            assert_eq!(r.k, count);
            assert!((r.time - count as f64 * 1e-3).abs() < 1e-12);
            count += 1;
            saturated |= r.tau_command.iter().zip(r.tau_applied).any(|(c, a)| c != a);
            assert!(r.tau_applied.iter().all(|t| t.abs() <= 10.0));
            last_err = r.q_true.iter().zip(&target).map(|(q, t)| (q - t).abs()).fold(0.0, f64::max);
        })
        .unwrap();
    assert_eq!(status, LoopStatus::Ok);
    assert_eq!(count, 3000);
    // Coulomb friction leaves a small steady-state error under pure PD.
    assert!(last_err < 0.03, "final error {last_err}");
    assert!(!saturated, "PD clamps to the same 10 N·m as the actuators");
}

#[test]
fn a_payload_event_changes_the_plant_mid_run() {
    let run = |events: Vec<PayloadEvent>| {
        let mut cl = planar_loop(pd(), vec![1.0, 0.5, 0.5], 2.0);
        cl.payload_events = events;
        let mut q = vec![];
        cl.run(|r| q.push(r.q_true[0])).unwrap();
        q
    };
    let model = robots::load("planar3").unwrap();
    let ee = model.frame_id("ee").unwrap();
    let attach = PayloadEvent {
        time: 0.5,
        action: PayloadAction::Attach { frame: ee, payload: Payload::point_mass(1.0).unwrap() },
    };
    let drop = PayloadEvent { time: 1.0, action: PayloadAction::Drop { event: 0 } };
    let none = run(vec![]);
    let loaded = run(vec![attach.clone(), drop]);
    assert_eq!(none[..500], loaded[..500], "identical before the load arrives");
    assert!((none[800] - loaded[800]).abs() > 1e-4, "the load slows the arm");
    let mut cl = planar_loop(pd(), vec![0.0; 3], 1.0);
    cl.payload_events = vec![PayloadEvent { time: 0.5, action: PayloadAction::Drop { event: 0 } }];
    assert!(cl.run(|_| {}).unwrap_err().to_string().contains("payload.drop"));
}

/// Misbehaving controllers.
struct Bad {
    tau: DVector<f64>,
    mode: u8,
}

impl Controller for Bad {
    fn name(&self) -> &str {
        "bad"
    }
    fn nv(&self) -> usize {
        3
    }
    fn reset(&mut self) {}
    fn step(&mut self, meas: &Measurement, _r: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        match self.mode {
            0 => self.tau.fill(f64::NAN),
            // Positive feedback on velocity: the arm runs away.
            _ => {
                for i in 0..3 {
                    self.tau[i] = 50.0 * meas.v[i] + 1.0;
                }
            }
        }
        Ok(&self.tau)
    }
}

#[test]
fn non_finite_commands_fail_and_runaways_diverge() {
    let mut cl = planar_loop(Box::new(Bad { tau: DVector::zeros(3), mode: 0 }), vec![0.0; 3], 1.0);
    let status = cl.run(|_| {}).unwrap();
    assert!(
        matches!(&status, LoopStatus::Failed { time, reason } if *time == 0.0 && reason.contains("non-finite")),
        "{status:?}"
    );
    let mut cl = planar_loop(Box::new(Bad { tau: DVector::zeros(3), mode: 1 }), vec![0.0; 3], 10.0);
    cl.plant = {
        let model = robots::load("planar3").unwrap();
        let mut s = PlantSettings::for_model(&model);
        s.saturate = false;
        s.friction = Friction::none(3);
        Plant::new(model, s, &[0.0; 3]).unwrap()
    };
    let mut steps = 0;
    let status = cl.run(|_| steps += 1).unwrap();
    assert!(matches!(&status, LoopStatus::Diverged { .. }), "{status:?}");
    assert!(steps < 10_000);
}

#[test]
fn the_loop_does_not_allocate_per_period() {
    let count = |duration: f64| {
        let mut cl = planar_loop(pd(), vec![0.3, 0.2, 0.1], duration);
        allocations_in(|| {
            cl.run(|_| {}).unwrap();
        })
    };
    let (short, long) = (count(0.1), count(1.0));
    assert_eq!(short, long, "allocations grow with the number of periods: {short} vs {long}");
}

#[test]
fn exact_differentiation_delivers_the_plants_own_velocity_and_acceleration() {
    let mut cl = planar_loop(pd(), vec![0.4, -0.3, 0.2], 0.5);
    cl.sensors = Sensors::new(
        SensorSettings { differentiation: Differentiation::Exact, ..SensorSettings::dissertation(3) },
        3,
    )
    .unwrap();
    // The acceleration the previous period's torque produces at the sample, from the plant's
    // model: compared against a finite difference of the true velocity over the next period.
    let (mut prev_v, mut prev_a): (Option<Vec<f64>>, Option<Vec<f64>>) = (None, None);
    let mut worst_a: f64 = 0.0;
    let status = cl
        .run(|r| {
            assert_eq!(r.measurement.v.as_slice(), r.v_true, "k {}", r.k);
            if let (Some(v0), Some(_)) = (&prev_v, &prev_a) {
                // q̈ at the end of a period against (v(k) − v(k−1))/T: close, not equal — q̈ changes
                // within a period (the smooth Coulomb friction turns over in 0.01 rad/s): 14 % here.
                for ((v, v_prev), a) in r.v_true.iter().zip(v0).zip(r.measurement.a.iter()) {
                    let fd = (v - v_prev) / 1e-3;
                    worst_a = worst_a.max((a - fd).abs() / (1.0 + fd.abs()));
                }
            }
            prev_v = Some(r.v_true.to_vec());
            prev_a = Some(r.measurement.a.as_slice().to_vec());
        })
        .unwrap();
    assert_eq!(status, LoopStatus::Ok);
    assert!(worst_a < 0.25, "exact q̈ far from the true state's: {worst_a}");
}

#[test]
fn sensors_started_on_a_moving_arm_measure_its_velocity_at_once() {
    let dt = 1e-3;
    let mut s = tdectl_sim::Sensors::new(tdectl_sim::SensorSettings::dissertation(3), 3).unwrap();
    let (q, v) = ([0.3, -0.2, 0.5], [0.8, -0.4, 0.1]);
    s.start_moving(&q, &v, dt).unwrap();
    // The first measurement, of the arm at q itself.
    let m = s.measure(0.0, &q, &[1.0, 2.0, 3.0], dt).unwrap();
    let res = 1.25e-3_f64.to_radians();
    for (i, vi) in v.iter().enumerate() {
        // One count of error on each of two readings, over dt.
        assert!((m.v[i] - vi).abs() <= 2.0 * res / dt + 1e-12, "joint {i}: v {} vs {vi}", m.v[i]);
        assert!(m.a[i].abs() <= 4.0 * res / (dt * dt), "joint {i}: a {}", m.a[i]);
    }
    // A fresh sensor would have seen the arm at rest.
    let mut fresh = tdectl_sim::Sensors::new(tdectl_sim::SensorSettings::dissertation(3), 3).unwrap();
    assert_eq!(fresh.measure(0.0, &q, &[0.0; 3], dt).unwrap().v.as_slice(), &[0.0; 3]);
    assert!(s.start_moving(&q[..2], &v, dt).is_err() && s.start_moving(&q, &v, 0.0).is_err());
}
