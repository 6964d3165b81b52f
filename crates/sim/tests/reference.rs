//! References: analytic velocity and acceleration against finite differences, start at rest,
//! continuity across ramp and segment boundaries, no allocation in `sample`, bad input for every
//! constructor, start points against forward kinematics, the RT1/RT2 conflict, the rotation log
//! map and the joint-limit check.

use nalgebra::{Rotation3, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};
use tdectl_control::{ReferenceSample, TaskKind};
use tdectl_model::spatial::rotation_log;
use tdectl_model::{forward_kinematics, frame_placement, robots, Data, Model};
use tdectl_sim::reference::{
    check_joint_limits, CartesianWaypoints, CsvTrajectory, JointSinusoid, JointWaypoints, PlanarCircle,
    PlanarCircleParams, Reference, ReferenceError, Rt1, Rt2, Rt3, Rt3Params, Rt4, Rt4Params, SetPoint,
    WaypointProfile,
};
use tdectl_testkit::allocations_in;

/// Finite-difference step.
const H: f64 = 1e-5;
/// Relative tolerance of the finite-difference and continuity checks.
const TOL: f64 = 1e-6;

/// Positions, velocities and accelerations of a sample, flattened: joint target, then tasks.
fn flat(s: &ReferenceSample) -> [Vec<f64>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    if let Some(j) = &s.joint {
        out[0].extend(j.q.iter());
        out[1].extend(j.v.iter());
        out[2].extend(j.a.iter());
    }
    for task in &s.tasks {
        out[0].extend(task.x.iter());
        out[1].extend(task.v.iter());
        out[2].extend(task.a.iter());
    }
    out
}

fn eval(r: &dyn Reference, t: f64) -> [Vec<f64>; 3] {
    let mut s = r.template();
    r.sample(t, &mut s);
    assert_eq!(s.time, t);
    flat(&s)
}

/// One reference under test.
struct Case {
    name: &'static str,
    reference: Box<dyn Reference>,
    /// Checked over [0, duration + 0.5].
    duration: f64,
    /// Times where the jerk may jump (segment ends, ramp ends, start of a hold): no central
    /// difference straddles them; one-sided differences are used there instead.
    kinks: Vec<f64>,
    /// Boundaries where q, v and a must be continuous.
    continuous_at: Vec<f64>,
    /// Where the velocity jumps (the end of a CSV that does not end at rest): the analytic value
    /// there is the left limit, so only the backward difference applies.
    jumps: Vec<f64>,
    /// Zero velocity and acceleration at t = 0 (false only for a CSV of positions without a
    /// resting start: then only the acceleration is zero).
    rest_at_start: bool,
}

fn sinusoid_csv(columns: &str) -> String {
    // Samples of the dissertation sinusoid (joint 1 and 3), which starts at rest; 0.1 s apart.
    let r = JointSinusoid::dissertation_default();
    let mut text = format!("# sampled from the dissertation sinusoid\nt,{columns}\n");
    for k in 0..=30 {
        let t = k as f64 * 0.1;
        let [q, v, a] = eval(&r, t);
        let row = match columns.split(',').count() {
            2 => format!("{t},{},{}", q[0], q[2]),
            4 => format!("{t},{},{},{},{}", q[0], q[2], v[0], v[2]),
            _ => format!("{t},{},{},{},{},{},{}", q[0], q[2], v[0], v[2], a[0], a[2]),
        };
        text.push_str(&row);
        text.push('\n');
    }
    text
}

fn waypoints(profile: WaypointProfile, t0: f64) -> JointWaypoints {
    let times = [t0, t0 + 1.0, t0 + 2.5, t0 + 3.0];
    let q = [vec![0.0, 0.5, -0.2], vec![0.4, 0.1, 0.3], vec![-0.3, 0.2, 0.9], vec![0.1, 0.1, 0.1]];
    JointWaypoints::new(&times, &q, profile).unwrap()
}

fn cases() -> Vec<Case> {
    let csv_times: Vec<f64> = (0..=30).map(|k| k as f64 * 0.1).collect();
    let csv_inner = csv_times[..30].to_vec();
    // A positions-only CSV starts with the spline's velocity: not continuous with the hold before.
    let csv_interior = csv_times[1..30].to_vec();
    vec![
        Case {
            name: "sinusoid (dissertation default)",
            reference: Box::new(JointSinusoid::dissertation_default()),
            duration: 12.0,
            kinks: vec![1.0],
            continuous_at: vec![1.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "sinusoid (short ramp)",
            reference: Box::new(JointSinusoid::new(&[0.1, -0.2], &[0.3, -0.4], 2.0, 0.35).unwrap()),
            duration: 4.0,
            kinks: vec![0.35],
            continuous_at: vec![0.35],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "set point",
            reference: Box::new(SetPoint::new(&[0.1, -0.2, 0.3]).unwrap()),
            duration: 1.0,
            kinks: vec![],
            continuous_at: vec![],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "joint waypoints, minimum jerk",
            reference: Box::new(waypoints(WaypointProfile::MinimumJerk, 0.0)),
            duration: 3.0,
            kinks: vec![1.0, 2.5, 3.0],
            continuous_at: vec![1.0, 2.5, 3.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "joint waypoints, quintic",
            reference: Box::new(waypoints(WaypointProfile::Quintic, 0.0)),
            duration: 3.0,
            kinks: vec![1.0, 2.5, 3.0],
            continuous_at: vec![1.0, 2.5, 3.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "joint waypoints, quintic, late start",
            reference: Box::new(waypoints(WaypointProfile::Quintic, 0.5)),
            duration: 3.5,
            kinks: vec![0.5, 1.5, 3.0, 3.5],
            continuous_at: vec![0.5, 1.5, 3.0, 3.5],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "Cartesian waypoints (ee, xy)",
            reference: Box::new(
                CartesianWaypoints::new(
                    "ee",
                    &[0.0, 2.0, 3.5],
                    &[[0.6, 0.3, 0.0], [0.5, 0.4, 0.0], [0.7, 0.1, 0.0]],
                    &[0, 1],
                )
                .unwrap(),
            ),
            duration: 3.5,
            kinks: vec![2.0, 3.5],
            continuous_at: vec![2.0, 3.5],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "Cartesian waypoints (tcp, zxy)",
            reference: Box::new(
                CartesianWaypoints::new(
                    "tcp",
                    &[0.0, 1.0, 1.5, 4.0],
                    &[
                        Vector3::new(0.36, 0.0, 1.1),
                        Vector3::new(0.3, 0.2, 1.0),
                        Vector3::new(0.3, 0.25, 0.9),
                        Vector3::new(0.4, -0.1, 1.0),
                    ],
                    &[2, 0, 1],
                )
                .unwrap(),
            ),
            duration: 4.0,
            kinks: vec![1.0, 1.5, 4.0],
            continuous_at: vec![1.0, 1.5, 4.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "CSV with velocities and accelerations",
            reference: Box::new(
                CsvTrajectory::from_str(&sinusoid_csv("j1,j3,v_j1,v_j3,a_j1,a_j3"), 2).unwrap(),
            ),
            duration: 3.0,
            kinks: csv_times.clone(),
            continuous_at: csv_inner.clone(),
            jumps: vec![3.0],
            rest_at_start: true,
        },
        Case {
            name: "CSV with velocities",
            reference: Box::new(CsvTrajectory::from_str(&sinusoid_csv("j1,j3,v_j1,v_j3"), 2).unwrap()),
            duration: 3.0,
            kinks: csv_times.clone(),
            continuous_at: csv_inner.clone(),
            jumps: vec![3.0],
            rest_at_start: true,
        },
        Case {
            name: "CSV of positions (natural spline)",
            reference: Box::new(CsvTrajectory::from_str(&sinusoid_csv("j1,j3"), 2).unwrap()),
            duration: 3.0,
            kinks: csv_times.clone(),
            continuous_at: csv_interior,
            jumps: vec![3.0],
            rest_at_start: false,
        },
        Case {
            name: "RT1",
            reference: Box::new(Rt1::new().unwrap()),
            duration: 10.0,
            kinks: vec![1.0, 10.0],
            continuous_at: vec![1.0, 10.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "RT2",
            reference: Box::new(Rt2::new().unwrap()),
            duration: 10.0,
            kinks: vec![1.0, 10.0],
            continuous_at: vec![1.0, 10.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "RT3",
            reference: Box::new(Rt3::new().unwrap()),
            duration: 16.0,
            kinks: vec![8.0, 16.0],
            continuous_at: vec![8.0, 16.0],
            jumps: vec![],
            rest_at_start: true,
        },
        Case {
            name: "RT4",
            reference: Box::new(Rt4::new().unwrap()),
            duration: 10.0,
            kinks: vec![1.0, 10.0],
            continuous_at: vec![1.0, 10.0],
            jumps: vec![],
            rest_at_start: true,
        },
    ]
}

fn close(found: f64, expected: f64) -> bool {
    (found - expected).abs() <= TOL * (1.0 + expected.abs())
}

/// Finite differences of `x` (index 0: positions, 1: velocities) at t with the given stencil,
/// compared with the analytic derivative (index + 1). Returns the number of comparisons.
fn check_stencil(case: &Case, t: f64, stencil: &[(f64, f64)], divisor: f64, label: &str) -> usize {
    let r = case.reference.as_ref();
    let at = eval(r, t);
    let mut fd = [vec![0.0; at[0].len()], vec![0.0; at[0].len()]];
    for &(offset, weight) in stencil {
        let s = eval(r, t + offset);
        for k in 0..2 {
            for (d, x) in fd[k].iter_mut().zip(&s[k]) {
                *d += weight * x / divisor;
            }
        }
    }
    for k in 0..2 {
        for (i, (&f, &exact)) in fd[k].iter().zip(&at[k + 1]).enumerate() {
            assert!(
                close(f, exact),
                "{}: {label} finite difference of {} [{i}] at t = {t}: {f} vs analytic {exact}",
                case.name,
                ["position", "velocity"][k],
            );
        }
    }
    fd[0].len() * 2
}

#[test]
fn analytic_derivatives_match_finite_differences() {
    let central = [(H, 1.0), (-H, -1.0)];
    let forward = [(0.0, -3.0), (H, 4.0), (2.0 * H, -1.0)];
    let backward = [(0.0, 3.0), (-H, -4.0), (-2.0 * H, 1.0)];
    for case in cases() {
        let end = case.duration + 0.5;
        let steps = (end / 2e-3).round() as usize;
        let mut times: Vec<f64> = (0..=steps).map(|k| end * k as f64 / steps as f64).collect();
        for &b in &case.kinks {
            times.extend([b, b - 1.5 * H, b + 1.5 * H, b - 3.0 * H, b + 3.0 * H, b - 1e-3, b + 1e-3]);
        }
        let crosses = |a: f64, b: f64| case.kinks.iter().chain(&[0.0]).any(|&k| k > a && k < b);
        let mut compared = 0;
        for &t in times.iter().filter(|&&t| t >= 0.0) {
            if !crosses(t - H, t + H) {
                compared += check_stencil(&case, t, &central, 2.0 * H, "central");
                continue;
            }
            let mut any = false;
            let jump = case.jumps.contains(&t);
            if !jump && !crosses(t, t + 2.0 * H) {
                compared += check_stencil(&case, t, &forward, 2.0 * H, "forward");
                any = true;
            }
            if t >= 2.0 * H && !crosses(t - 2.0 * H, t) {
                compared += check_stencil(&case, t, &backward, 2.0 * H, "backward");
                any = true;
            }
            assert!(any, "{}: no stencil at t = {t}", case.name);
        }
        assert!(compared > 1000, "{}: only {compared} comparisons", case.name);
    }
}

#[test]
fn finite_difference_check_can_fail() {
    // A reference whose velocity is off by 0.1 % must be caught by the same comparison.
    let r = JointSinusoid::dissertation_default();
    let t = 2.3;
    let [_, v, _] = eval(&r, t);
    let (qp, qm) = (eval(&r, t + H)[0][0], eval(&r, t - H)[0][0]);
    let fd = (qp - qm) / (2.0 * H);
    assert!(close(fd, v[0]));
    assert!(!close(fd, v[0] * 1.001));
}

#[test]
fn every_reference_starts_at_rest() {
    for case in cases() {
        let [q, v, a] = eval(case.reference.as_ref(), 0.0);
        assert!(q.iter().all(|x| x.is_finite()), "{}: {q:?}", case.name);
        assert!(a.iter().all(|x| x.abs() < 1e-12), "{}: a(0) = {a:?}", case.name);
        if case.rest_at_start {
            assert!(v.iter().all(|x| x.abs() < 1e-12), "{}: v(0) = {v:?}", case.name);
        }
        // Before the start: the start, at rest.
        let [qb, vb, ab] = eval(case.reference.as_ref(), -0.5);
        assert!(vb.iter().chain(&ab).all(|x| x.abs() < 1e-12), "{}", case.name);
        assert!(qb.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-12), "{}", case.name);
    }
}

#[test]
fn position_velocity_and_acceleration_are_continuous_at_boundaries() {
    let delta = 1e-9;
    for case in cases() {
        for &b in &case.continuous_at {
            let (before, after) =
                (eval(case.reference.as_ref(), b - delta), eval(case.reference.as_ref(), b + delta));
            for k in 0..3 {
                for (i, (x, y)) in before[k].iter().zip(&after[k]).enumerate() {
                    assert!(
                        (x - y).abs() <= TOL * (1.0 + x.abs()),
                        "{}: {} [{i}] jumps at t = {b}: {x} → {y}",
                        case.name,
                        ["position", "velocity", "acceleration"][k]
                    );
                }
            }
        }
    }
}

#[test]
fn a_positions_only_csv_jumps_to_rest_at_its_end() {
    // Documented: the natural spline does not end at rest, the hold does — and the continuity
    // check above would see it.
    let r = CsvTrajectory::from_str(&sinusoid_csv("j1,j3"), 2).unwrap();
    let (before, after) = (eval(&r, 3.0 - 1e-9), eval(&r, 3.0 + 1e-9));
    assert!((before[1][0] - after[1][0]).abs() > 1e-3);
    assert_eq!(after[1], vec![0.0, 0.0]);
}

#[test]
fn sample_does_not_allocate() {
    for case in cases() {
        let r = case.reference.as_ref();
        let mut out = r.template();
        for t in [0.0, 1e-4, 0.3, 1.0, 2.7, 5.0, 8.0, 9.99, 12.0, 100.0, -1.0] {
            assert_eq!(allocations_in(|| r.sample(t, &mut out)), 0, "{} at t = {t}", case.name);
        }
    }
}

#[test]
fn a_sample_of_the_wrong_shape_is_replaced_not_a_panic() {
    for case in cases() {
        let r = case.reference.as_ref();
        let mut wrong = SetPoint::new(&[1.0; 9]).unwrap().template();
        r.sample(0.5, &mut wrong);
        let mut right = r.template();
        r.sample(0.5, &mut right);
        assert_eq!(wrong, right, "{}", case.name);
    }
}

#[test]
fn shapes_joint_references_have_no_tasks_and_task_references_no_joint_target() {
    for case in cases() {
        let s = case.reference.template();
        assert!(s.joint.is_some() == s.tasks.is_empty(), "{}", case.name);
        assert!(!case.reference.describe().is_empty());
        for (k, task) in s.tasks.iter().enumerate() {
            assert_eq!(task.x.len(), task.v.len());
            assert_eq!(task.x.len(), task.a.len());
            if k > 0 {
                assert!(task.level >= s.tasks[k - 1].level, "{}: tasks in priority order", case.name);
            }
        }
    }
    let rt4 = Rt4::new().unwrap().template();
    let kinds: Vec<(&TaskKind, usize)> = rt4.tasks.iter().map(|t| (&t.kind, t.level)).collect();
    assert_eq!(
        kinds,
        vec![
            (&TaskKind::Position { frame: "tcp".into(), axes: vec![0, 1, 2] }, 1),
            (&TaskKind::Orientation { frame: "tcp".into() }, 2),
            (&TaskKind::Joint { joints: vec![0] }, 3),
        ]
    );
    for s in [Rt1::new().unwrap().template(), Rt2::new().unwrap().template(), Rt3::new().unwrap().template()]
    {
        let kinds: Vec<(&TaskKind, usize)> = s.tasks.iter().map(|t| (&t.kind, t.level)).collect();
        assert_eq!(
            kinds,
            vec![
                (&TaskKind::Position { frame: "ee".into(), axes: vec![0, 1] }, 1),
                (&TaskKind::Joint { joints: vec![0] }, 2)
            ]
        );
    }
}

// --- Individual references --------------------------------------------------------------------

#[test]
fn sinusoid_is_the_shifted_sinusoid_after_the_ramp() {
    let r = JointSinusoid::dissertation_default();
    assert_eq!(
        (r.center(), r.amplitude(), r.period(), r.ramp()),
        (&[0.0, 0.0, 0.6][..], &[0.5, 0.2, 0.8][..], 5.0, 1.0)
    );
    for t in [1.0, 1.7, 4.0, 29.0] {
        let [q, v, a] = eval(&r, t);
        let w = 2.0 * PI / 5.0;
        for i in 0..3 {
            let arg = w * (t - 0.5);
            assert!((q[i] - (r.center()[i] + r.amplitude()[i] * arg.sin())).abs() < 1e-12);
            assert!((v[i] - r.amplitude()[i] * w * arg.cos()).abs() < 1e-12);
            assert!((a[i] + r.amplitude()[i] * w * w * arg.sin()).abs() < 1e-12);
        }
    }
    assert_eq!(eval(&r, 0.0)[0], vec![0.0, 0.0, 0.6]);
}

#[test]
fn joint_waypoints_pass_through_their_waypoints() {
    let times = [0.0, 1.0, 2.5, 3.0];
    let q = [[0.0, 0.5, -0.2], [0.4, 0.1, 0.3], [-0.3, 0.2, 0.9], [0.1, 0.1, 0.1]];
    for profile in [WaypointProfile::MinimumJerk, WaypointProfile::Quintic] {
        let r = JointWaypoints::new(&times, &q, profile).unwrap();
        assert_eq!((r.duration(), r.profile()), (3.0, profile));
        for (i, &t) in times.iter().enumerate() {
            let [qs, vs, as_] = eval(&r, t);
            for j in 0..3 {
                assert!((qs[j] - q[i][j]).abs() < 1e-12);
                assert!(as_[j].abs() < 1e-9, "acceleration zero at every waypoint");
                let expected = match profile {
                    WaypointProfile::MinimumJerk => 0.0,
                    _ if i == 0 || i == 3 => 0.0,
                    _ => (q[i + 1][j] - q[i - 1][j]) / (times[i + 1] - times[i - 1]),
                };
                assert!(
                    (vs[j] - expected).abs() < 1e-9,
                    "{profile:?} v at waypoint {i}: {} vs {expected}",
                    vs[j]
                );
            }
        }
        assert_eq!(eval(&r, 7.0), [q[3].to_vec(), vec![0.0; 3], vec![0.0; 3]], "holds the last waypoint");
    }
    assert_eq!("quintic".parse::<WaypointProfile>().unwrap(), WaypointProfile::Quintic);
    assert_eq!("minimum_jerk".parse::<WaypointProfile>().unwrap(), WaypointProfile::MinimumJerk);
    let (field, value) = param_error("linear".parse::<WaypointProfile>());
    assert_eq!((field.as_str(), value.as_str()), ("profile", "\"linear\""));
}

#[test]
fn cartesian_waypoints_move_on_straight_lines() {
    let p = [Vector3::new(0.36, 0.0, 1.1), Vector3::new(0.3, 0.2, 1.0), Vector3::new(0.4, -0.1, 0.9)];
    let r = CartesianWaypoints::new("tcp", &[0.0, 1.0, 3.0], &p, &[0, 1, 2]).unwrap();
    assert_eq!((r.frame(), r.axes(), r.duration()), ("tcp", &[0, 1, 2][..], 3.0));
    for k in 0..=100 {
        let t = 3.0 * k as f64 / 100.0;
        let [x, v, _] = eval(&r, t);
        let (a, b) = if t <= 1.0 { (p[0], p[1]) } else { (p[1], p[2]) };
        let x = Vector3::new(x[0], x[1], x[2]);
        assert!((x - a).cross(&(b - a)).norm() < 1e-12, "off the segment at t = {t}");
        assert!(Vector3::new(v[0], v[1], v[2]).cross(&(b - a)).norm() < 1e-12, "velocity along the segment");
    }
    let sub = CartesianWaypoints::new("tcp", &[0.0, 1.0, 3.0], &p, &[2, 0]).unwrap();
    let s = sub.template();
    assert_eq!(s.tasks[0].name, "tcp_zx");
    let [x, _, _] = eval(&sub, 1.0);
    assert_eq!(x, vec![1.0, 0.3]);
}

#[test]
fn csv_natural_spline_interpolates_with_zero_end_curvature() {
    // (0, 0), (1, 1), (2, 0): M₁ = −3, S(x) = 1.5x − 0.5x³ on [0, 1].
    let r = CsvTrajectory::from_str("t,q0\n0,0\n1,1\n2,0\n", 1).unwrap();
    let [q, v, a] = eval(&r, 0.5);
    assert!((q[0] - 0.6875).abs() < 1e-12 && (v[0] - 1.125).abs() < 1e-12 && (a[0] + 1.5).abs() < 1e-12);
    assert!(eval(&r, 0.0)[2][0].abs() < 1e-12 && eval(&r, 2.0)[2][0].abs() < 1e-12);
    assert!((eval(&r, 1.0)[2][0] + 3.0).abs() < 1e-12);
    // Symmetric data, symmetric spline: the last segment mirrors the first.
    let [q, v, a] = eval(&r, 1.5);
    assert!((q[0] - 0.6875).abs() < 1e-12 && (v[0] + 1.125).abs() < 1e-12 && (a[0] + 1.5).abs() < 1e-12);
    assert!((eval(&r, 2.0)[1][0] + 1.5).abs() < 1e-12, "end slope of the natural spline");
    // A dense sampling of a smooth function is reproduced closely.
    let mut text = String::from("time,q0\n");
    for k in 0..=200 {
        let t = k as f64 * 0.01;
        text.push_str(&format!("{t},{}\n", (3.0 * t).sin()));
    }
    let r = CsvTrajectory::from_str(&text, 1).unwrap();
    let [q, v, _] = eval(&r, 1.234);
    assert!((q[0] - (3.0f64 * 1.234).sin()).abs() < 1e-6);
    assert!((v[0] - 3.0 * (3.0f64 * 1.234).cos()).abs() < 1e-4);
}

#[test]
fn csv_columns_map_to_joints_and_given_derivatives_are_kept() {
    let r = CsvTrajectory::from_str("t, q2, q0, q1\n0, 3, 1, 2\n1, 6, 4, 5\n", 3).unwrap();
    assert_eq!(r.joint_names(), ["q0", "q1", "q2"]);
    assert_eq!(eval(&r, 0.0)[0], vec![1.0, 2.0, 3.0]);
    assert_eq!(eval(&r, 1.0)[0], vec![4.0, 5.0, 6.0]);
    // Named joints: file order.
    let r = CsvTrajectory::from_str("t,shoulder,elbow\n0,1,2\n1,1,2\n", 2).unwrap();
    assert_eq!(r.joint_names(), ["shoulder", "elbow"]);
    // Given q, v, a are met at the samples.
    let text = "t,a,b,v_a,v_b,a_a,a_b\n0,0,1,0,0,0,0\n0.5,0.1,0.9,0.3,-0.2,1,-1\n2,1,0,0,0,0,0\n";
    let r = CsvTrajectory::from_str(text, 2).unwrap();
    let at = eval(&r, 0.5);
    let expected = [[0.1, 0.9], [0.3, -0.2], [1.0, -1.0]];
    for k in 0..3 {
        assert!(at[k].iter().zip(&expected[k]).all(|(a, b)| (a - b).abs() < 1e-12), "{at:?}");
    }
    assert_eq!(r.times(), [0.0, 0.5, 2.0]);
    // Velocities without accelerations: a from central differences of v, zero at the ends.
    let text = "t,a,v_a\n0,0,0\n0.5,0.1,0.3\n2,1,-0.1\n3,1.2,0\n";
    let rv = CsvTrajectory::from_str(text, 1).unwrap();
    let a_at = |t: f64| eval(&rv, t)[2][0];
    assert!((a_at(0.5) - (-0.1 - 0.0) / 2.0).abs() < 1e-12 && (a_at(2.0) - (0.0 - 0.3) / 2.5).abs() < 1e-12);
    assert!(a_at(0.0).abs() < 1e-12 && a_at(3.0).abs() < 1e-12);
    assert!((eval(&rv, 2.0)[1][0] + 0.1).abs() < 1e-12 && (eval(&rv, 2.0)[0][0] - 1.0).abs() < 1e-12);
    assert_eq!(eval(&r, 5.0), [vec![1.0, 0.0], vec![0.0, 0.0], vec![0.0, 0.0]]);
}

#[test]
fn csv_from_path_reads_a_file_and_names_it_in_errors() {
    let dir = std::env::temp_dir().join(format!("tdectl-reference-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.csv");
    std::fs::write(&good, sinusoid_csv("j1,j3")).unwrap();
    let r = CsvTrajectory::from_path(&good, 2).unwrap();
    assert_eq!(r.duration(), 3.0);
    assert!(r.describe().contains("good.csv"));
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "t,q0\n0,0\n1,oops\n").unwrap();
    match CsvTrajectory::from_path(&bad, 1) {
        Err(ReferenceError::Csv { origin, line, column, value, .. }) => {
            assert!(origin.ends_with("bad.csv"));
            assert_eq!((line, column.as_str(), value.as_str()), (3, "2 (q0)", "oops"));
        }
        other => panic!("{other:?}"),
    }
    match CsvTrajectory::from_path(dir.join("missing.csv"), 1) {
        Err(ReferenceError::Io { path, .. }) => assert!(path.ends_with("missing.csv")),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

// --- Bad input ----------------------------------------------------------------------------------

fn param_error<T: std::fmt::Debug>(r: Result<T, ReferenceError>) -> (String, String) {
    match r {
        Err(ReferenceError::Parameter { field, value, .. }) => (field, value),
        other => panic!("expected a parameter error, got {other:?}"),
    }
}

fn assert_param<T: std::fmt::Debug>(r: Result<T, ReferenceError>, field: &str, value: &str) {
    let (f, v) = param_error(r);
    assert_eq!(f, field);
    assert!(v.contains(value), "{field}: value {v:?} should contain {value:?}");
}

#[test]
fn bad_sinusoid_and_set_point_input_is_named() {
    assert_param(JointSinusoid::new(&[0.0, f64::NAN], &[1.0, 1.0], 5.0, 1.0), "center[1]", "NaN");
    assert_param(JointSinusoid::new(&[0.0, 0.0], &[1.0], 5.0, 1.0), "amplitude", "[1.0]");
    assert_param(JointSinusoid::new(&[0.0], &[f64::INFINITY], 5.0, 1.0), "amplitude[0]", "inf");
    assert_param(JointSinusoid::new(&[], &[], 5.0, 1.0), "center", "[]");
    assert_param(JointSinusoid::new(&[0.0], &[1.0], -5.0, 1.0), "period", "-5");
    assert_param(JointSinusoid::new(&[0.0], &[1.0], 5.0, 0.0), "ramp", "0");
    assert_param(JointSinusoid::new(&[0.0], &[1.0], 5.0, f64::NAN), "ramp", "NaN");
    assert_param(SetPoint::new(&[]), "q", "[]");
    assert_param(SetPoint::new(&[0.0, f64::NEG_INFINITY]), "q[1]", "-inf");
}

#[test]
fn bad_waypoints_are_named() {
    let q = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
    let p = WaypointProfile::MinimumJerk;
    assert_param(JointWaypoints::new(&[0.0, 1.0, 1.0], &q, p), "times[2]", "1.0");
    assert_param(JointWaypoints::new(&[0.0, 2.0, 1.0], &q, p), "times[2]", "1.0");
    assert_param(JointWaypoints::new(&[-1.0, 1.0, 2.0], &q, p), "times[0]", "-1");
    assert_param(JointWaypoints::new(&[0.0, f64::NAN, 2.0], &q, p), "times[1]", "NaN");
    assert_param(JointWaypoints::new(&[0.0], &q[..1], p), "times", "[0.0]");
    assert_param(JointWaypoints::new(&[0.0, 1.0], &q, p), "positions", "3 waypoints");
    let ragged: [&[f64]; 3] = [&[0.0, 0.0], &[1.0], &[2.0, 2.0]];
    assert_param(JointWaypoints::new(&[0.0, 1.0, 2.0], &ragged, p), "positions[1]", "[1.0]");
    let nan: [&[f64]; 2] = [&[0.0, 0.0], &[1.0, f64::NAN]];
    assert_param(JointWaypoints::new(&[0.0, 1.0], &nan, p), "positions[1][1]", "NaN");
    let empty: [&[f64]; 2] = [&[], &[]];
    assert_param(JointWaypoints::new(&[0.0, 1.0], &empty, p), "positions[0]", "[]");

    let xyz = [[0.6, 0.3, 0.0], [0.5, 0.4, 0.0]];
    assert_param(CartesianWaypoints::new("", &[0.0, 1.0], &xyz, &[0, 1]), "frame", "\"\"");
    assert_param(CartesianWaypoints::new("ee", &[0.0, 1.0], &xyz, &[0, 3]), "axes[1]", "3");
    assert_param(CartesianWaypoints::new("ee", &[0.0, 1.0], &xyz, &[1, 1]), "axes[1]", "1");
    assert_param(CartesianWaypoints::new("ee", &[0.0, 1.0], &xyz, &[]), "axes", "[]");
    assert_param(CartesianWaypoints::new("ee", &[1.0, 1.0], &xyz, &[0]), "times[1]", "1.0");
    assert_param(CartesianWaypoints::new("ee", &[0.0, 1.0, 2.0], &xyz, &[0]), "positions", "2 positions");
    let nan = [[0.6, 0.3, 0.0], [0.5, f64::NAN, 0.0]];
    assert_param(CartesianWaypoints::new("ee", &[0.0, 1.0], &nan, &[0]), "positions[1][1]", "NaN");
}

fn csv_error(text: &str, n: usize) -> (usize, String, String, String) {
    match CsvTrajectory::from_str(text, n) {
        Err(ReferenceError::Csv { origin, line, column, value, reason }) => {
            assert_eq!(origin, "<text>");
            (line, column, value, reason)
        }
        other => panic!("expected a CSV error for {text:?}, got {other:?}"),
    }
}

#[test]
fn bad_csv_is_named_by_line_column_and_value() {
    let check = |text: &str, n: usize, line: usize, column: &str, value: &str| {
        let (l, c, v, reason) = csv_error(text, n);
        assert_eq!((l, c.as_str(), v.as_str()), (line, column, value), "{text:?}: {reason}");
    };
    check("", 1, 1, "1", "");
    check("x,q0\n0,0\n1,1\n", 1, 1, "1", "x");
    check("t,q0\n0,0\n1,abc\n", 1, 3, "2 (q0)", "abc");
    check("# comment\n\nt,q0,q1\n0,0,0\n1,1,nan\n", 2, 5, "3 (q1)", "nan");
    check("t,q0\n0,0\n0,1\n", 1, 3, "1 (t)", "0");
    check("t,q0\n0,0\n2,1\n1,2\n", 1, 4, "1 (t)", "1");
    check("t,q0\n-1,0\n2,1\n", 1, 2, "1 (t)", "-1");
    check("t,q0\n0,0\n1\n", 1, 3, "1", "1");
    check("t,q0,q1\n0,0,0\n1,1,1\n", 3, 1, "header", "t,q0,q1");
    check("t,q0,q0\n0,0,0\n1,1,1\n", 2, 1, "3 (q0)", "q0");
    check("t,q0,\n0,0,0\n", 1, 1, "3", "");
    check("t,q0,v_zz\n0,0,0\n1,1,1\n", 1, 1, "3 (v_zz)", "v_zz");
    check("t,q0,a_q0\n0,0,0\n1,1,1\n", 1, 1, "3 (a_q0)", "a_q0");
    check("t,q0,q1,v_q0\n0,0,0,0\n1,1,1,1\n", 2, 1, "header", "t,q0,q1,v_q0");
    check("t,q0\n0,0\n", 1, 1, "1 (t)", "t,q0");
    assert_param(CsvTrajectory::from_str("t,q0\n0,0\n1,1\n", 0), "n", "0");
}

#[test]
fn bad_task_reference_parameters_are_named() {
    let rt1 = PlanarCircleParams::rt1();
    assert_param(Rt1::with_params(PlanarCircleParams { duration: 0.0, ..rt1 }), "duration", "0");
    assert_param(Rt1::with_params(PlanarCircleParams { q1_period: f64::NAN, ..rt1 }), "q1_period", "NaN");
    assert_param(Rt2::with_params(PlanarCircleParams { ramp: -1.0, ..rt1 }), "ramp", "-1");
    assert_param(
        PlanarCircle::new(PlanarCircleParams { centre_offset: [0.0, 0.0], ..rt1 }),
        "centre_offset",
        "0.0",
    );
    assert_param(
        PlanarCircle::new(PlanarCircleParams { centre_offset: [0.4, 0.0], ..rt1 }),
        "centre_offset",
        "0.4",
    );
    assert_param(PlanarCircle::new(PlanarCircleParams { q0: [0.0, 3.0, 0.0], ..rt1 }), "q0[1]", "3");
    assert_param(PlanarCircle::new(PlanarCircleParams { q0: [f64::NAN, 0.0, 0.0], ..rt1 }), "q0[0]", "NaN");
    assert_param(PlanarCircle::new(PlanarCircleParams { q1_amplitude: 3.0, ..rt1 }), "q1_amplitude", "3");
    let rt3 = Rt3Params::default();
    assert_param(Rt3::with_params(Rt3Params { radii: [0.1, 0.2], ..rt3 }), "radii[1]", "0.2");
    assert_param(Rt3::with_params(Rt3Params { radii: [0.5, 0.1], ..rt3 }), "radii[0]", "0.5");
    assert_param(Rt3::with_params(Rt3Params { radii: [0.2, -0.1], ..rt3 }), "radii[1]", "-0.1");
    assert_param(
        Rt3::with_params(Rt3Params { segment_duration: f64::INFINITY, ..rt3 }),
        "segment_duration",
        "inf",
    );
    let rt4 = Rt4Params::default();
    assert_param(Rt4::with_params(Rt4Params { radius: 0.0, ..rt4 }), "radius", "0");
    assert_param(Rt4::with_params(Rt4Params { duration: -10.0, ..rt4 }), "duration", "-10");
    assert_param(Rt4::with_params(Rt4Params { q1_amplitude: 3.5, ..rt4 }), "q1_amplitude", "3.5");
    assert_param(
        Rt4::with_params(Rt4Params { q0: [0.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0], ..rt4 }),
        "q0[3]",
        "2.5",
    );
    // Straight up: the TCP is on the base axis, no horizontal direction for the centre.
    assert_param(Rt4::with_params(Rt4Params { q0: [0.0; 7], ..rt4 }), "q0", "[0.0");
}

// --- Start points, RT geometry ------------------------------------------------------------------

fn fk(model: &Model, frame: &str, q: &[f64]) -> (Vector3<f64>, nalgebra::Matrix3<f64>) {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q).unwrap();
    let p = frame_placement(model, &data, model.frame_id(frame).unwrap()).unwrap();
    (p.translation, p.rotation)
}

#[test]
fn rt1_rt2_start_at_the_ee_position_at_q0() {
    let model = robots::load("planar3").unwrap();
    let q0 = [0.0, 90f64.to_radians(), -90f64.to_radians()];
    let (p0, _) = fk(&model, "ee", &q0);
    assert!((p0 - Vector3::new(0.6, 0.3, 0.0)).norm() < 1e-12);
    for r in [Rt1::new().unwrap(), Rt1(Rt2::new().unwrap())] {
        let s = eval(&r, 0.0);
        assert!((s[0][0] - p0.x).abs() < 1e-12 && (s[0][1] - p0.y).abs() < 1e-12, "{:?}", s[0]);
        assert!((s[0][2] - q0[0]).abs() < 1e-12, "q1 reference starts at q1(q0)");
        assert!((r.circle().start_point() - p0).norm() < 1e-12);
        assert!((r.circle().centre() - Vector3::new(0.5, 0.3, 0.0)).norm() < 1e-12);
        // The whole run is on the circle, and ends where it started.
        for k in 0..=1000 {
            let x = eval(&r, k as f64 * 0.01)[0].clone();
            assert!(((x[0] - 0.5).hypot(x[1] - 0.3) - 0.1).abs() < 1e-12);
        }
        let end = eval(&r, 10.0);
        assert!((end[0][0] - p0.x).abs() < 1e-12 && (end[0][1] - p0.y).abs() < 1e-12);
    }
}

// RT2 is a distinct type; reuse the RT1 checks through the shared circle.
#[allow(non_snake_case)]
fn Rt1(r: Rt2) -> Rt1 {
    Rt1::with_params(*r.circle().params()).unwrap()
}

/// Whether planar3 can put `ee` at p with joint 1 at q1 (within |q2|, |q3| ≤ limit).
fn reachable(p: (f64, f64), q1: f64, l: [f64; 3], limit: f64) -> bool {
    let e = (l[0] * q1.cos(), l[0] * q1.sin());
    let (dx, dy) = (p.0 - e.0, p.1 - e.1);
    let d = dx.hypot(dy);
    if d > l[1] + l[2] || d < (l[1] - l[2]).abs() {
        return false;
    }
    let c3 = ((d * d - l[1] * l[1] - l[2] * l[2]) / (2.0 * l[1] * l[2])).clamp(-1.0, 1.0);
    [1.0, -1.0].iter().any(|&sign: &f64| {
        let q3 = sign * c3.acos();
        let q2 = dy.atan2(dx) - (l[2] * q3.sin()).atan2(l[1] + l[2] * q3.cos()) - q1;
        let q2 = (q2 + PI).rem_euclid(2.0 * PI) - PI;
        q2.abs() <= limit && q3.abs() <= limit
    })
}

/// Times (10 ms grid) when the level-2 q1 target cannot be met with `ee` on the level-1 target.
fn conflict_times(r: &dyn Reference, duration: f64) -> Vec<f64> {
    let model = robots::load("planar3").unwrap();
    let zero = [0.0; 3];
    let (j2, j3, ee) =
        (fk(&model, "link2", &zero).0, fk(&model, "link3", &zero).0, fk(&model, "ee", &zero).0);
    let l = [j2.norm(), (j3 - j2).norm(), (ee - j3).norm()];
    let limit = model.position_limits().nth(1).unwrap().1;
    let steps = (duration * 100.0).round() as usize;
    (0..=steps)
        .map(|k| k as f64 * 0.01)
        .filter(|&t| {
            let [x, _, _] = eval(r, t);
            !reachable((x[0], x[1]), x[2], l, limit)
        })
        .collect()
}

#[test]
fn rt1_never_conflicts_and_rt2_conflicts_in_part_of_the_run() {
    let (rt1, rt2) = (Rt1::new().unwrap(), Rt2::new().unwrap());
    let (a1, a2) = (rt1.circle().params().q1_amplitude, rt2.circle().params().q1_amplitude);
    assert!(a2.abs() > a1.abs(), "RT2's q1 amplitude {a2} must exceed RT1's {a1}");
    assert!(conflict_times(&rt1, 10.0).is_empty());
    let c = conflict_times(&rt2, 10.0);
    let (first, last) = (c[0], c[c.len() - 1]);
    eprintln!("RT2 levels conflict for t in [{first:.2}, {last:.2}] s");
    assert!((c.len() - 1) as f64 * 0.01 - (last - first) < 1e-6, "one conflict interval");
    assert!(first > 1.0 && last < 5.0 && last - first > 1.5, "conflict [{first}, {last}]");
    // RT3's level 2 is always consistent with its level 1.
    assert!(conflict_times(&Rt3::new().unwrap(), 16.0).is_empty());
}

#[test]
fn rt3_is_the_straight_arm_at_rest_at_0_8_and_16_s() {
    let model = robots::load("planar3").unwrap();
    let (straight, _) = fk(&model, "ee", &[0.0; 3]);
    assert!((straight - Vector3::new(0.9, 0.0, 0.0)).norm() < 1e-12);
    let r = Rt3::new().unwrap();
    assert!((r.tangent_point() - straight).norm() < 1e-12);
    assert_eq!(r.duration(), 16.0);
    for t in [0.0, 8.0, 16.0, 20.0] {
        let [x, v, a] = eval(&r, t);
        assert!((x[0] - 0.9).abs() < 1e-12 && x[1].abs() < 1e-12 && x[2].abs() < 1e-12, "t = {t}: {x:?}");
        assert!(v.iter().chain(&a).all(|z| z.abs() < 1e-12), "at rest at t = {t}: {v:?} {a:?}");
    }
    // Two circles, internally tangent at the straight-arm point, inside the reach.
    let [c1, c2] = r.centres();
    for k in 0..=1600 {
        let t = k as f64 * 0.01;
        let [x, _, _] = eval(&r, t);
        let (c, radius) = if t < 8.0 { (c1, 0.2) } else { (c2, 0.1) };
        assert!(((x[0] - c.x).hypot(x[1] - c.y) - radius).abs() < 1e-12, "t = {t}");
        assert!(x[0].hypot(x[1]) <= 0.9 + 1e-12);
    }
    assert!(
        eval(&r, 2.0)[0][1] > 0.0 && eval(&r, 10.0)[0][1] < 0.0,
        "first circle upwards, second downwards"
    );
}

#[test]
fn rt4_starts_at_the_tcp_pose_at_q0_and_sweeps_q1_over_180_degrees() {
    let model = robots::load("iiwa14").unwrap();
    let d = 60f64.to_radians();
    let q0 = [0.0, d, 0.0, d, 0.0, 0.0, 0.0];
    let (p0, r0) = fk(&model, "tcp", &q0);
    let r = Rt4::new().unwrap();
    let [x, v, a] = eval(&r, 0.0);
    assert!((Vector3::new(x[0], x[1], x[2]) - p0).norm() < 1e-12, "{x:?} vs {p0:?}");
    assert!((r.start_point() - p0).norm() < 1e-12);
    let w = Vector3::new(x[3], x[4], x[5]);
    assert!((w - rotation_log(&r0)).norm() < 1e-15);
    assert!((Rotation3::from_scaled_axis(w).matrix() - r0).norm() < 1e-12, "orientation target is R(q0)");
    assert!(v.iter().chain(&a).all(|z| z.abs() < 1e-12));
    assert!((x[6] - q0[0]).abs() < 1e-12);
    let c = r.centre();
    assert!((c.z - p0.z).abs() < 1e-12 && ((p0 - c).norm() - 0.1).abs() < 1e-12);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..=1000 {
        let [x, v, a] = eval(&r, k as f64 * 0.01);
        let p = Vector3::new(x[0], x[1], x[2]);
        assert!(((p - c).norm() - 0.1).abs() < 1e-12 && (p.z - p0.z).abs() < 1e-12, "horizontal circle");
        assert!(
            x[3..6] == w.as_slice()[..] && v[3..6] == [0.0; 3] && a[3..6] == [0.0; 3],
            "orientation held"
        );
        lo = lo.min(x[6]);
        hi = hi.max(x[6]);
    }
    assert!(((hi - lo).to_degrees() - 180.0).abs() < 0.01, "q1 sweeps {}°", (hi - lo).to_degrees());
    let (qlo, qhi) = model.position_limits().next().unwrap();
    assert!(lo > qlo && hi < qhi);
}

#[test]
fn rotation_vector_inverts_the_exponential_map() {
    let axes =
        [Vector3::x(), Vector3::new(1.0, -2.0, 0.5).normalize(), Vector3::new(-0.3, 0.1, 0.9).normalize()];
    for axis in axes {
        for angle in
            [0.0, 1e-12, 1e-7, 1e-4, 0.3, FRAC_PI_2, 2.0, 3.0, PI - 1e-3, PI - 1e-4, PI - 1e-6, PI - 1e-9]
        {
            let w = axis * angle;
            let r = *Rotation3::from_scaled_axis(w).matrix();
            let back = rotation_log(&r);
            assert!((back - w).norm() < 1e-9 * (1.0 + angle), "{w:?} → {back:?}");
        }
        // At π both signs are the same rotation.
        let r = *Rotation3::from_scaled_axis(axis * PI).matrix();
        let back = rotation_log(&r);
        assert!((back.norm() - PI).abs() < 1e-9);
        assert!((Rotation3::from_scaled_axis(back).matrix() - r).norm() < 1e-9);
    }
}

// --- Joint limits --------------------------------------------------------------------------------

#[test]
fn joint_limit_check_passes_the_dissertation_sinusoid_and_names_violations() {
    let planar = robots::load("planar3").unwrap();
    check_joint_limits(&JointSinusoid::dissertation_default(), &planar, 30.0).unwrap();
    let slow = [[0.0, 0.5, -0.2], [0.4, 0.1, 0.3], [-0.3, 0.2, 0.9]];
    let slow = JointWaypoints::new(&[0.0, 2.0, 4.0], &slow, WaypointProfile::Quintic).unwrap();
    check_joint_limits(&slow, &planar, 5.0).unwrap();
    // The fast test waypoints ask for 3 rad/s on joint 3 in their last segment.
    match check_joint_limits(&waypoints(WaypointProfile::Quintic, 0.0), &planar, 4.0) {
        Err(ReferenceError::JointLimit { joint, quantity, time, .. }) => {
            assert_eq!((joint.as_str(), quantity), ("j3", "velocity"));
            assert!(time > 2.5 && time < 3.0);
        }
        other => panic!("{other:?}"),
    }

    let big = JointSinusoid::new(&[0.0, 0.0, 0.6], &[0.5, 0.2, 2.2], 20.0, 1.0).unwrap();
    match check_joint_limits(&big, &planar, 30.0) {
        Err(ReferenceError::JointLimit { joint, quantity, time, value, limit }) => {
            assert_eq!((joint.as_str(), quantity), ("j3", "position"));
            assert!(value > limit && (limit - 150f64.to_radians()).abs() < 1e-12);
            // The first millisecond past the limit.
            let before = eval(&big, time - 1e-3)[0][2];
            assert!(before <= limit && (eval(&big, time)[0][2] - value).abs() < 1e-15, "t = {time}");
        }
        other => panic!("{other:?}"),
    }
    let fast = JointSinusoid::new(&[0.0; 3], &[0.1, 0.5, 0.1], 1.0, 1.0).unwrap();
    match check_joint_limits(&fast, &planar, 5.0) {
        Err(ReferenceError::JointLimit { joint, quantity, value, limit, .. }) => {
            assert_eq!((joint.as_str(), quantity), ("j2", "velocity"));
            assert!(value.abs() > limit && (limit - 100f64.to_radians()).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    match check_joint_limits(&SetPoint::new(&[-3.0, 0.0, 0.0]).unwrap(), &planar, 1.0) {
        Err(ReferenceError::JointLimit { joint, time, value, .. }) => {
            assert_eq!((joint.as_str(), time, value), ("j1", 0.0, -3.0));
        }
        other => panic!("{other:?}"),
    }
    let iiwa = robots::load("iiwa14").unwrap();
    assert_param(
        check_joint_limits(&JointSinusoid::dissertation_default(), &iiwa, 1.0),
        "reference",
        "3 joints",
    );
    assert_param(check_joint_limits(&Rt1::new().unwrap(), &planar, 1.0), "reference", "RT1");
    assert_param(
        check_joint_limits(&JointSinusoid::dissertation_default(), &planar, f64::NAN),
        "duration",
        "NaN",
    );
    assert_param(check_joint_limits(&JointSinusoid::dissertation_default(), &planar, -1.0), "duration", "-1");
}

/// A task hierarchy described as data on iiwa14: every segment law's velocity and acceleration
/// are the time derivatives of its position (central differences; for an orientation the angular
/// velocity of the target rotation), the targets are continuous across segment boundaries, and
/// `sample` allocates nothing.
#[test]
fn task_reference_laws_are_consistent_and_sample_without_allocating() {
    use tdectl_sim::reference::{Centre, Goal, Segment, TaskDefinition, TaskReference};
    let model = robots::load("iiwa14").unwrap();
    let q0 = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
    let position = |axes: Vec<usize>| TaskKind::Position { frame: "tcp".into(), axes };
    let def = |name: &str, kind: TaskKind, level: usize, segments: Vec<Segment>| TaskDefinition {
        name: name.into(),
        kind,
        level,
        segments,
    };
    let tasks = vec![
        def(
            "tcp",
            position(vec![0, 1, 2]),
            1,
            vec![
                Segment::Move { goal: Goal::By(vec![0.0, 0.05, -0.03]), duration: 1.0 },
                Segment::Arc {
                    centre: Centre::Offset(vec![-0.04, 0.0, 0.0]),
                    normal: [0.0, 0.3, 1.0],
                    turns: -0.75,
                    duration: 1.0,
                },
                Segment::Waypoints {
                    times: vec![0.4, 1.0],
                    points: vec![vec![0.01, 0.0, 0.0], vec![0.0, 0.02, 0.0]],
                    relative: true,
                    stop: false,
                },
                Segment::Circle {
                    centre: Centre::Towards { point: [0.0, 0.0, 0.0], radius: 0.05 },
                    normal: [0.0, 0.0, 1.0],
                    period: 2.0,
                    direction: -1.0,
                    ramp: 0.5,
                },
            ],
        ),
        def(
            "rot",
            TaskKind::Orientation { frame: "tcp".into() },
            2,
            vec![
                Segment::Hold { duration: Some(0.5) },
                Segment::Move { goal: Goal::By(vec![0.2, -0.1, 0.3]), duration: 2.0 },
            ],
        ),
        def(
            "tool",
            TaskKind::Pointing {
                frame: "tcp".into(),
                axis: [0.0, 0.0, 1.0],
                basis: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            },
            2,
            vec![Segment::Move { goal: Goal::To(vec![0.3, 0.3, -0.9]), duration: 1.5 }],
        ),
        def(
            "q",
            TaskKind::Joint { joints: vec![0, 6] },
            3,
            vec![
                Segment::SetPoint { goal: Goal::By(vec![0.0, 0.0]), duration: Some(0.2) },
                Segment::Sinusoid { amplitude: vec![0.2, -0.1], period: 1.5, ramp: 0.7, center: None },
            ],
        ),
    ];
    let r = TaskReference::new(&model, &q0, &tasks).unwrap();
    let (mut a, mut b, mut c) = (r.template(), r.template(), r.template());
    let h = 1e-5;
    let mut t = 0.013;
    while t < 4.5 {
        r.sample(t - h, &mut a);
        r.sample(t, &mut b);
        r.sample(t + h, &mut c);
        for k in 0..b.tasks.len() {
            let (x0, x1, x2) = (&a.tasks[k], &b.tasks[k], &c.tasks[k]);
            if let TaskKind::Orientation { .. } = x1.kind {
                let rot = |x: &nalgebra::DVector<f64>| {
                    tdectl_model::spatial::rotation_exp(&Vector3::new(x[0], x[1], x[2]))
                };
                let w = rotation_log(&(rot(&x2.x) * rot(&x0.x).transpose())) / (2.0 * h);
                assert!((w - Vector3::new(x1.v[0], x1.v[1], x1.v[2])).norm() < 1e-6, "rot ω at t = {t}");
                continue;
            }
            for i in 0..x1.x.len() {
                let v = (x2.x[i] - x0.x[i]) / (2.0 * h);
                let acc = (x2.v[i] - x0.v[i]) / (2.0 * h);
                assert!(
                    (v - x1.v[i]).abs() < 1e-6 * (1.0 + v.abs()),
                    "{} v[{i}] at t = {t}: {v} vs {}",
                    x1.name,
                    x1.v[i]
                );
                assert!(
                    (acc - x1.a[i]).abs() < 1e-4 * (1.0 + acc.abs()),
                    "{} a[{i}] at t = {t}: {acc} vs {}",
                    x1.name,
                    x1.a[i]
                );
            }
        }
        t += 0.0371;
    }
    // Continuous across the boundaries (1.0, 2.0, 3.0 s for the TCP; 0.5, 2.5 s; 1.5 s; 0.2 s).
    for tb in [0.2, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0] {
        r.sample(tb - 1e-9, &mut a);
        r.sample(tb + 1e-9, &mut c);
        for (x0, x2) in a.tasks.iter().zip(&c.tasks) {
            assert!(
                (&x0.x - &x2.x).amax() < 1e-7 && (&x0.v - &x2.v).amax() < 1e-6,
                "{} jumps at {tb}",
                x0.name
            );
        }
    }
    let mut out = r.template();
    let n = allocations_in(|| {
        for k in 0..1000 {
            r.sample(k as f64 * 0.005, &mut out);
        }
    });
    assert_eq!(n, 0);
}
