//! Task coordinates and Jacobians (4.1)–(4.2) against finite differences of the task error, on
//! iiwa14 (position, orientation, joint tasks) and planar3; bad task definitions are named.

use nalgebra::DVector;
use tdectl_control::task::{TaskSpec, Tasks};
use tdectl_control::{ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::robots;

fn target(name: &str, kind: TaskKind, level: usize, x: &[f64]) -> TaskTarget {
    let m = x.len();
    TaskTarget {
        name: name.into(),
        kind,
        level,
        x: DVector::from_column_slice(x),
        v: DVector::zeros(m),
        a: DVector::zeros(m),
    }
}

fn spec(t: &TaskTarget) -> TaskSpec {
    TaskSpec {
        name: t.name.clone(),
        kind: t.kind.clone(),
        level: t.level,
        stiffness: 200.0,
        damping: 10.0,
        weight: 1.0,
    }
}

#[test]
fn jacobians_match_finite_differences_of_the_task_errors() {
    let model = robots::load("iiwa14").unwrap();
    let reference = ReferenceSample::tasks(
        0.0,
        vec![
            target(
                "tcp_xyz",
                TaskKind::Position { frame: "tcp".into(), axes: vec![0, 1, 2] },
                1,
                &[0.4, 0.1, 0.9],
            ),
            target("tcp_rot", TaskKind::Orientation { frame: "tcp".into() }, 2, &[0.1, -0.2, 0.3]),
            target("q1", TaskKind::Joint { joints: vec![0] }, 3, &[0.5]),
        ],
    );
    let specs: Vec<TaskSpec> = reference.tasks.iter().map(spec).collect();
    let tasks = Tasks::new(&model, &specs).unwrap();
    assert_eq!((tasks.levels(), tasks.rows()), (3, 7));
    let (mut a, mut b) = (tasks.state(), tasks.state());
    for case in 0..20 {
        let c = case as f64;
        let q: Vec<f64> = (0..7).map(|i| 0.9 * ((i as f64 + 1.0) * 0.7 + c).sin()).collect();
        let v: Vec<f64> = (0..7).map(|i| ((i as f64) * 1.3 - c).cos()).collect();
        tasks.evaluate(&q, &v, &reference, &mut a).unwrap();
        let h = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q + h * v).collect();
        let qm: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q - h * v).collect();
        tasks.evaluate(&qp, &v, &reference, &mut b).unwrap();
        let ep = b.error.clone();
        tasks.evaluate(&qm, &v, &reference, &mut b).unwrap();
        let fd = (ep - &b.error) / (2.0 * h);
        // Position and joint rows: d x̃/dt = J q̇ exactly. Orientation rows: d log(R R_dᵀ)/dt is
        // J_ω q̇ up to terms of order |x̃| (the error here is up to ~1 rad, so compare through
        // the left Jacobian of SO(3): d x̃ = J_l(x̃)⁻¹ ω dt).
        for r in [0, 1, 2, 6] {
            assert!(
                (fd[r] - a.velocity[r]).abs() < 1e-6 * (1.0 + a.velocity[r].abs()),
                "case {case} row {r}"
            );
        }
        let e = nalgebra::Vector3::new(a.error[3], a.error[4], a.error[5]);
        let w = nalgebra::Vector3::new(a.velocity[3], a.velocity[4], a.velocity[5]);
        let de = nalgebra::Vector3::new(fd[3], fd[4], fd[5]);
        let th = e.norm();
        let k = e / th;
        let kx = nalgebra::Matrix3::new(0.0, -k[2], k[1], k[2], 0.0, -k[0], -k[1], k[0], 0.0);
        // J_l(θk) = I + (1 − cos θ)/θ [k]× + (1 − sin θ/θ) [k]×².
        let jl =
            nalgebra::Matrix3::identity() + kx * ((1.0 - th.cos()) / th) + kx * kx * (1.0 - th.sin() / th);
        let w_fd = jl * de;
        assert!((w_fd - w).norm() < 1e-6 * (1.0 + w.norm()), "case {case}: ω {w} vs {w_fd}");
    }
}

#[test]
fn orientation_error_rate_is_the_angular_velocity_near_the_target() {
    let model = robots::load("iiwa14").unwrap();
    let q = [0.1, 0.9, -0.2, 1.1, 0.3, -0.4, 0.2];
    // The target is the current orientation: x̃ = 0, and d x̃/dt = ω exactly there.
    let rot = {
        let mut data = tdectl_model::Data::new(&model);
        tdectl_model::forward_kinematics(&model, &mut data, &q).unwrap();
        let id = model.frame_id("tcp").unwrap();
        tdectl_model::spatial::rotation_log(
            &tdectl_model::frame_placement(&model, &data, id).unwrap().rotation,
        )
    };
    let reference = ReferenceSample::tasks(
        0.0,
        vec![target("o", TaskKind::Orientation { frame: "tcp".into() }, 1, &[rot[0], rot[1], rot[2]])],
    );
    let tasks = Tasks::new(&model, &[spec(&reference.tasks[0])]).unwrap();
    let mut s = tasks.state();
    let v = [0.3, -0.2, 0.5, 0.1, -0.4, 0.6, 0.2];
    tasks.evaluate(&q, &v, &reference, &mut s).unwrap();
    assert!(s.error.amax() < 1e-12);
    let h = 1e-7;
    let qp: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q + h * v).collect();
    let mut s2 = tasks.state();
    tasks.evaluate(&qp, &v, &reference, &mut s2).unwrap();
    let fd = &s2.error / h;
    assert!((fd - &s.velocity).amax() < 1e-5, "{} vs {}", s2.error / h, s.velocity);
}

#[test]
fn bad_task_definitions_are_named() {
    let model = robots::load("planar3").unwrap();
    let err = |specs: &[TaskSpec]| Tasks::new(&model, specs).unwrap_err().to_string();
    let pos = |frame: &str, axes: Vec<usize>, level: usize| TaskSpec {
        name: "p".into(),
        kind: TaskKind::Position { frame: frame.into(), axes },
        level,
        stiffness: 200.0,
        damping: 10.0,
        weight: 1.0,
    };
    assert!(err(&[pos("nope", vec![0], 1)]).contains("\"nope\""));
    assert!(err(&[pos("ee", vec![0, 0], 1)]).contains("axes"));
    assert!(err(&[pos("ee", vec![3], 1)]).contains("axes"));
    assert!(err(&[pos("ee", vec![], 1)]).contains("at least one coordinate"));
    assert!(err(&[pos("ee", vec![0], 2)]).contains("no task on this level"));
    assert!(err(&[pos("ee", vec![0], 0)]).contains("level"));
    assert!(err(&[]).contains("at least one task"));
    let mut bad_gain = pos("ee", vec![0], 1);
    bad_gain.stiffness = -1.0;
    assert!(err(&[bad_gain]).contains("stiffness = -1"));
    let joints = TaskSpec {
        name: "j".into(),
        kind: TaskKind::Joint { joints: vec![0, 1, 2, 0] },
        level: 1,
        stiffness: 1.0,
        damping: 1.0,
        weight: 1.0,
    };
    assert!(err(&[joints]).contains("joints"));
    let mut bad_weight = pos("ee", vec![0], 1);
    bad_weight.weight = 0.0;
    assert!(err(&[bad_weight]).contains("weight = 0"));
    let pointing = |axis: [f64; 3], basis: [[f64; 3]; 2]| TaskSpec {
        kind: TaskKind::Pointing { frame: "ee".into(), axis, basis },
        ..pos("ee", vec![0], 1)
    };
    assert!(err(&[pointing([1.0, 1.0, 0.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])]).contains("unit vector"));
    assert!(err(&[pointing([1.0, 0.0, 0.0], [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])]).contains("orthogonal"));
    // More rows on a level than joints: never met.
    let too_many = [
        pos("ee", vec![0, 1, 2], 1),
        TaskSpec { kind: TaskKind::Joint { joints: vec![0] }, ..pos("ee", vec![0], 1) },
    ];
    assert!(err(&too_many).contains("can never be met"));
    // A reference of the wrong shape is an input error at run time.
    let tasks = Tasks::new(&model, &[pos("ee", vec![0, 1], 1)]).unwrap();
    let mut s = tasks.state();
    let r = ReferenceSample::tasks(
        0.0,
        vec![target("p", TaskKind::Position { frame: "ee".into(), axes: vec![0] }, 1, &[0.1])],
    );
    assert!(tasks.evaluate(&[0.0; 3], &[0.0; 3], &r, &mut s).unwrap_err().to_string().contains("expected 2"));
}

#[test]
fn pointing_rows_match_finite_differences_in_velocity_and_drift() {
    // x = [b₁·a, b₂·a] with a = R·axis: J q̇ = dx/dt and J̇q̇ = d²x/dt² along q(t) = q + t q̇.
    let model = robots::load("iiwa14").unwrap();
    let s = 0.5f64.sqrt();
    let kind =
        TaskKind::Pointing { frame: "tcp".into(), axis: [0.0, s, s], basis: [[1.0, 0.0, 0.0], [0.0, s, -s]] };
    let reference = ReferenceSample::tasks(0.0, vec![target("point", kind, 1, &[0.1, -0.2])]);
    let tasks = Tasks::new(&model, &[spec(&reference.tasks[0])]).unwrap();
    assert_eq!(tasks.rows(), 2);
    let (mut a, mut b) = (tasks.state(), tasks.state());
    for case in 0..10 {
        let c = case as f64;
        let q: Vec<f64> = (0..7).map(|i| 0.8 * ((i as f64 + 1.0) * 0.9 + c).sin()).collect();
        let v: Vec<f64> = (0..7).map(|i| ((i as f64) * 1.1 - c).cos()).collect();
        tasks.evaluate(&q, &v, &reference, &mut a).unwrap();
        let h = 1e-4;
        let at = |t: f64, out: &mut tdectl_control::task::TaskState| {
            let qt: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q + t * v).collect();
            tasks.evaluate(&qt, &v, &reference, out).unwrap();
            out.error.clone()
        };
        let (ep, em, e0) = (at(h, &mut b), at(-h, &mut b), a.error.clone());
        for r in 0..2 {
            let vel = (ep[r] - em[r]) / (2.0 * h);
            let acc = (ep[r] - 2.0 * e0[r] + em[r]) / (h * h);
            assert!((vel - a.velocity[r]).abs() < 1e-6 * (1.0 + vel.abs()), "case {case} row {r}: J q̇");
            assert!((acc - a.jdot_qdot[r]).abs() < 1e-4 * (1.0 + acc.abs()), "case {case} row {r}: J̇ q̇");
        }
    }
}
