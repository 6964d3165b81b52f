//! HIMPC's null-space form of the priority equalities (4.33g) against the full form, side by
//! side on the same measurements: the commanded torques and every level's plan agree to 1e-8, on
//! a moving iiwa14 with RT4's three levels (with and without the joint damping of the lower
//! levels), on planar3 with RT2's two conflicting levels (through softened levels beyond the
//! velocity limits), and at the straight planar arm, where the rows of level 1 lose rank and
//! level 2 takes the full form.

use nalgebra::DVector;
use tdectl_control::himpc::{Himpc, HimpcConfig, JointDamping};
use tdectl_control::impc::QpMode;
use tdectl_control::margin::TdeMarginConfig;
use tdectl_control::task::Tasks;
use tdectl_control::{Controller, Measurement, ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::{aba, rnea, robots, Data, Model};
use tdectl_testkit::allocations_in;

const TS: f64 = 1e-3;

/// The rigid-body model as the plant, the last command held over the period.
struct Arm {
    model: Model,
    data: Data,
    meas: Measurement,
}

impl Arm {
    fn new(name: &str, q0: &[f64]) -> Self {
        let model = robots::load(name).unwrap();
        let mut data = Data::new(&model);
        let n = model.nv();
        let mut meas = Measurement::zeros(n);
        meas.q.copy_from_slice(q0);
        let g = rnea(&model, &mut data, q0, &vec![0.0; n], &vec![0.0; n]).unwrap().clone();
        meas.tau_prev.copy_from(&g);
        Self { model, data, meas }
    }

    fn step(&mut self, tau: &DVector<f64>) {
        let n = self.model.nv();
        let h = TS / 10.0;
        let v0 = self.meas.v.clone();
        for _ in 0..10 {
            let a = aba(
                &self.model,
                &mut self.data,
                self.meas.q.as_slice(),
                self.meas.v.as_slice(),
                tau.as_slice(),
            )
            .unwrap()
            .clone();
            for i in 0..n {
                self.meas.v[i] += h * a[i];
                self.meas.q[i] += h * self.meas.v[i];
            }
        }
        self.meas.a = (&self.meas.v - v0) / TS;
        self.meas.tau_prev.copy_from(tau);
        self.meas.time += TS;
    }

    /// The position of `frame`.
    fn position(&mut self, frame: &str) -> [f64; 3] {
        tdectl_model::forward_kinematics(&self.model, &mut self.data, self.meas.q.as_slice()).unwrap();
        let id = self.model.frame_id(frame).unwrap();
        let p = tdectl_model::frame_placement(&self.model, &self.data, id).unwrap().translation;
        [p[0], p[1], p[2]]
    }
}

fn target(name: &str, kind: TaskKind, level: usize, x: Vec<f64>, v: Vec<f64>, a: Vec<f64>) -> TaskTarget {
    TaskTarget {
        name: name.into(),
        kind,
        level,
        x: DVector::from_vec(x),
        v: DVector::from_vec(v),
        a: DVector::from_vec(a),
    }
}

/// RT4's hierarchy about `centre`: a TCP circle (1), the orientation `rot` held (2), q1 (3).
fn rt4_sample(t: f64, centre: [f64; 3], rot: [f64; 3]) -> ReferenceSample {
    let w = 2.0 * std::f64::consts::PI / 2.0;
    let (s, co) = (w * t).sin_cos();
    ReferenceSample::tasks(
        t,
        vec![
            target(
                "tcp",
                TaskKind::Position { frame: "tcp".into(), axes: vec![0, 1, 2] },
                1,
                vec![centre[0] + 0.1 * (co - 1.0), centre[1] + 0.1 * s, centre[2]],
                vec![-0.1 * w * s, 0.1 * w * co, 0.0],
                vec![-0.1 * w * w * co, -0.1 * w * w * s, 0.0],
            ),
            target(
                "rot",
                TaskKind::Orientation { frame: "tcp".into() },
                2,
                rot.to_vec(),
                vec![0.0; 3],
                vec![0.0; 3],
            ),
            target(
                "q1",
                TaskKind::Joint { joints: vec![0] },
                3,
                vec![0.8 * s],
                vec![0.8 * w * co],
                vec![-0.8 * w * w * s],
            ),
        ],
    )
}

/// RT2's hierarchy: the ee point on a circle through `start` (1), q1 far off (2, conflicting).
fn rt2_sample(t: f64, start: [f64; 3]) -> ReferenceSample {
    let w = 2.0 * std::f64::consts::PI / 2.0;
    let (s, co) = (w * t).sin_cos();
    ReferenceSample::tasks(
        t,
        vec![
            target(
                "ee",
                TaskKind::Position { frame: "ee".into(), axes: vec![0, 1] },
                1,
                vec![start[0] + 0.1 * (co - 1.0), start[1] + 0.1 * s],
                vec![-0.1 * w * s, 0.1 * w * co],
                vec![-0.1 * w * w * co, -0.1 * w * w * s],
            ),
            target(
                "q1",
                TaskKind::Joint { joints: vec![0] },
                2,
                vec![-1.2 * s],
                vec![-1.2 * w * co],
                vec![1.2 * w * w * s],
            ),
        ],
    )
}

/// `sample` at t with its preview of `nh` steps.
fn with_preview(sample: &dyn Fn(f64) -> ReferenceSample, t: f64, nh: usize) -> ReferenceSample {
    let mut r = sample(t);
    r.preview = (1..=nh).map(|i| sample(t + i as f64 * TS)).collect();
    r
}

/// |a − b| ≤ 1e-8 max(1, ‖a‖∞) entry by entry; the largest |a − b| / max(1, ‖a‖∞).
fn assert_agree(a: &DVector<f64>, b: &DVector<f64>, what: &str) -> f64 {
    let scale = a.amax().max(1.0);
    let mut worst = 0.0f64;
    for (i, (x, y)) in a.iter().zip(b.iter()).enumerate() {
        let d = (x - y).abs() / scale;
        assert!(d <= 1e-8, "{what}[{i}]: null space {x}, full {y}");
        worst = worst.max(d);
    }
    worst
}

/// Both forms on the same measurements (the plant driven by the null-space form's torque);
/// per level, how many steps it was solved in the null-space form.
fn side_by_side(
    arm: &mut Arm,
    cfg: &HimpcConfig,
    sample: &dyn Fn(f64) -> ReferenceSample,
    steps: usize,
    disturb: &dyn Fn(usize, &mut Measurement),
) -> Vec<usize> {
    let mut reduced = Himpc::new(HimpcConfig { null_space: true, ..cfg.clone() }).unwrap();
    let mut full = Himpc::new(HimpcConfig { null_space: false, ..cfg.clone() }).unwrap();
    let levels = cfg.tasks.levels();
    let mut in_null_space = vec![0; levels];
    let mut worst = 0.0f64;
    for k in 0..steps {
        let r = with_preview(sample, k as f64 * TS, cfg.horizon);
        let mut meas = arm.meas.clone();
        disturb(k, &mut meas);
        let tau = reduced.step(&meas, &r).unwrap().clone();
        let tau_full = full.step(&meas, &r).unwrap().clone();
        assert_eq!(reduced.mode(), full.mode(), "step {k}");
        worst = worst.max(assert_agree(&tau, &tau_full, &format!("step {k} τ")));
        for (l, count) in in_null_space.iter_mut().enumerate() {
            let d =
                assert_agree(reduced.level_plan(l), full.level_plan(l), &format!("step {k} level {}", l + 1));
            worst = worst.max(d);
            *count += reduced.level_in_null_space(l) as usize;
        }
        arm.step(&tau);
    }
    assert_eq!(full.full_form_levels(), 0);
    eprintln!("largest relative difference {worst:.1e}");
    in_null_space
}

fn iiwa_config(arm: &mut Arm) -> (HimpcConfig, [f64; 3], [f64; 3]) {
    let centre = arm.position("tcp");
    tdectl_model::forward_kinematics(&arm.model, &mut arm.data, arm.meas.q.as_slice()).unwrap();
    let id = arm.model.frame_id("tcp").unwrap();
    let pose = tdectl_model::frame_placement(&arm.model, &arm.data, id).unwrap();
    let w = tdectl_model::spatial::rotation_log(&pose.rotation);
    let rot = [w[0], w[1], w[2]];
    let tasks = Tasks::from_reference(
        &arm.model,
        &rt4_sample(0.0, centre, rot),
        &[200.0, 50.0, 50.0],
        &[10.0, 5.0, 5.0],
    )
    .unwrap();
    let cfg = HimpcConfig::dissertation(
        tasks,
        vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003],
        TS,
        arm.model.effort_limits().collect(),
        arm.model.position_limits().collect(),
        arm.model.velocity_limits().collect(),
    );
    (cfg, centre, rot)
}

#[test]
fn the_null_space_form_gives_the_full_forms_solutions_on_a_moving_iiwa14() {
    let q0 = [0.1, 0.9, -0.2, 1.1, 0.3, -0.4, 0.2];
    let damping = JointDamping { kv: 10.0, weight: 10.0, first_level: 1 };
    let margin = TdeMarginConfig { factor: 2.0, window: 100 };
    for (joint_damping, tde_margin) in [(None, None), (Some(damping), Some(margin))] {
        let mut arm = Arm::new("iiwa14", &q0);
        let (cfg, centre, rot) = iiwa_config(&mut arm);
        let cfg = HimpcConfig { joint_damping, tde_margin, ..cfg };
        let counts = side_by_side(&mut arm, &cfg, &|t| rt4_sample(t, centre, rot), 400, &|_, _| {});
        eprintln!("iiwa14, damping {joint_damping:?}: null-space steps per level {counts:?}");
        assert_eq!(counts, vec![0, 400, 400]);
    }
}

fn planar_config(model: &Model, template: &ReferenceSample) -> HimpcConfig {
    let tasks = Tasks::from_reference(model, template, &[200.0, 50.0], &[10.0, 5.0]).unwrap();
    HimpcConfig::dissertation(
        tasks,
        vec![0.033; 3],
        TS,
        vec![4.0; 3],
        model.position_limits().collect(),
        model.velocity_limits().collect(),
    )
}

#[test]
fn the_null_space_form_gives_the_full_forms_solutions_on_planar3_rt2_and_its_softened_levels() {
    let d = std::f64::consts::FRAC_PI_2;
    let q0 = [0.0, d, -d];
    let mut arm = Arm::new("planar3", &q0);
    let start = arm.position("ee");
    let cfg = planar_config(&arm.model, &rt2_sample(0.0, start));
    // From step 300 on, every 50th measurement is beyond joint 3's velocity limit (100°/s):
    // level 1 is softened, and level 2's hard QP about its solution is infeasible too.
    let beyond = |k: usize, m: &mut Measurement| {
        if k >= 300 && k % 50 == 0 {
            m.v[2] = 2.5;
        }
    };
    let counts = side_by_side(&mut arm, &cfg, &|t| rt2_sample(t, start), 800, &beyond);
    eprintln!("planar3 RT2: null-space steps per level {counts:?}");
    assert_eq!(counts[0], 0);
    assert!(counts[1] >= 780, "{counts:?}");
    // The softened steps: both forms end in the same mode (checked step by step) and it is softened.
    let mut c = Himpc::new(cfg.clone()).unwrap();
    let mut m = arm.meas.clone();
    m.v[2] = 2.5;
    c.step(&m, &with_preview(&|t| rt2_sample(t, start), 0.0, 5)).unwrap();
    assert_eq!(c.mode(), QpMode::Softened);
}

#[test]
fn at_the_straight_planar_arm_level_2_takes_the_full_form() {
    // q = 0: the ee Jacobian's rows (level 1, x and y) have rank 1 < 2.
    let mut arm = Arm::new("planar3", &[0.0; 3]);
    let start = arm.position("ee");
    let cfg = planar_config(&arm.model, &rt2_sample(0.0, start));
    let mut c = Himpc::new(cfg.clone()).unwrap();
    let r = with_preview(&|t| rt2_sample(t, start), 0.0, 5);
    c.step(&arm.meas, &r).unwrap();
    assert!(!c.level_in_null_space(1));
    assert_eq!(c.full_form_levels(), 1);
    let names = c.diagnostic_names();
    let mut diag = vec![0.0; names.len()];
    c.diagnostics(&mut diag);
    let at = names.iter().position(|n| n == "qp_full_levels").unwrap();
    assert_eq!(diag[at], 1.0);
    // And the forms agree through the singularity and out of it.
    let counts = side_by_side(&mut arm, &cfg, &|t| rt2_sample(t, start), 200, &|_, _| {});
    eprintln!("planar3 from the straight arm: null-space steps per level {counts:?}");
    assert!(counts[1] < 200 && counts[1] > 0, "{counts:?}");
}

#[test]
fn a_null_space_step_allocates_nothing() {
    let mut arm = Arm::new("iiwa14", &[0.1, 0.9, -0.2, 1.1, 0.3, -0.4, 0.2]);
    let (cfg, centre, rot) = iiwa_config(&mut arm);
    let samples: Vec<ReferenceSample> =
        (0..50).map(|k| with_preview(&|t| rt4_sample(t, centre, rot), k as f64 * TS, 5)).collect();
    let mut c = Himpc::new(cfg).unwrap();
    c.step(&arm.meas, &samples[0]).unwrap();
    let n = allocations_in(|| {
        for s in &samples {
            c.step(&arm.meas, s).unwrap();
        }
    });
    assert_eq!(n, 0);
    assert!(c.level_in_null_space(1) && c.level_in_null_space(2));
}
