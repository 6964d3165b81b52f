//! Torque-rate limits and the budget per step of IMPC and HIMPC, and the rate wrapper of the
//! other controllers, in closed loops on the rigid-body model (`tdectl_model::aba`, 10
//! semi-implicit Euler sub-steps per period; no friction, exact measurements):
//!
//! - the rate bound holds in every step of runs where it binds, the final clamp never has to act,
//!   and the QP each step solves has the solution of the same problem written with the rate
//!   limits as general constraints (Clarabel, through the QP snapshots);
//! - the fallback engages exactly when the step would need more QP iterations than the budget
//!   (against a clone of the controller without a budget, stepped on the same input), applies
//!   what the module docs say (IMPC: the last plan shifted by one step; HIMPC: the last finished
//!   level's solution, or the last plan shifted when level 1 did not finish) and stays within the
//!   torque and rate limits;
//! - none of it allocates in a step.

use nalgebra::{DMatrix, DVector};
use tdectl_control::himpc::{Himpc, HimpcConfig};
use tdectl_control::impc::{Budget, Impc, ImpcConfig};
use tdectl_control::pd::{Pd, PdConfig};
use tdectl_control::rate_limit::{RateLimitConfig, RateLimited};
use tdectl_control::task::Tasks;
use tdectl_control::{
    Controller, JointTarget, Measurement, QpSnapshot, ReferenceSample, TaskKind, TaskTarget,
};
use tdectl_model::{aba, rnea, robots, Data, Model};
use tdectl_testkit::{allocations_in, clarabel_solve, QpRef};

const TS: f64 = 1e-3;

/// The rigid-body model as the plant, the last command held over the period.
struct Plant {
    model: Model,
    data: Data,
    meas: Measurement,
}

impl Plant {
    fn new(name: &str, q0: &[f64], hold_gravity: bool) -> Self {
        let model = robots::load(name).unwrap();
        let mut data = Data::new(&model);
        let n = model.nv();
        let mut meas = Measurement::zeros(n);
        meas.q.copy_from_slice(q0);
        if hold_gravity {
            let g = rnea(&model, &mut data, q0, &vec![0.0; n], &vec![0.0; n]).unwrap().clone();
            meas.tau_prev.copy_from(&g);
        }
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
}

fn diag(c: &dyn Controller, name: &str) -> f64 {
    let names = c.diagnostic_names();
    let mut d = vec![0.0; names.len()];
    c.diagnostics(&mut d);
    d[names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no diagnostic {name}"))]
}

/// Every command finite, within ±limit and within rate·T_s of the previous one.
fn check_command(tau: &DVector<f64>, prev: &DVector<f64>, limit: &[f64], rate: &[f64], k: usize) -> bool {
    let mut binds = false;
    for i in 0..tau.len() {
        assert!(tau[i].is_finite() && tau[i].abs() <= limit[i], "step {k} joint {i}: {}", tau[i]);
        let d = (tau[i] - prev[i]).abs();
        assert!(d <= rate[i] * TS * (1.0 + 1e-12), "step {k} joint {i}: |Δτ| = {d} > {}", rate[i] * TS);
        binds |= d >= rate[i] * TS * (1.0 - 1e-9);
    }
    binds
}

/// Checks that the snapshot's solution solves the snapshot's problem written with the torque-rate
/// limits as general rows of our own — |U_0 − τ(k−1)| ≤ rT_s, |U_i − U_{i−1}| ≤ rT_s — in place of
/// the controller's rate rows (the last `n·(N−1)` rows of C) and of the window in its first move's
/// bounds, which become the torque limits again: it is feasible there, and its objective is that
/// of Clarabel's solution of that problem. (The objective, not x: HIMPC's Hessians span many
/// orders of magnitude, where an interior-point x is accurate to its tolerance only.)
fn assert_reference_solution(
    qp: &QpSnapshot,
    n: usize,
    prev: &[f64],
    step: &[f64],
    limit: &[f64],
    what: &str,
) {
    let nx = qp.h.nrows();
    let nh = nx / n;
    let n_state = qp.c.nrows() - n * (nh - 1);
    let rows = n_state + n * nh;
    let mut c = DMatrix::zeros(rows, nx);
    let (mut l, mut u) = (DVector::zeros(rows), DVector::zeros(rows));
    c.view_mut((0, 0), (n_state, nx)).copy_from(&qp.c.rows(0, n_state));
    l.rows_mut(0, n_state).copy_from(&qp.l.rows(0, n_state));
    u.rows_mut(0, n_state).copy_from(&qp.u.rows(0, n_state));
    for i in 0..nh {
        for a in 0..n {
            let row = n_state + i * n + a;
            c[(row, i * n + a)] = 1.0;
            let centre = if i == 0 { prev[a] } else { 0.0 };
            if i > 0 {
                c[(row, (i - 1) * n + a)] = -1.0;
            }
            (l[row], u[row]) = (centre - step[a], centre + step[a]);
        }
    }
    let lb = DVector::from_fn(nx, |k, _| -limit[k % n]);
    let ub = DVector::from_fn(nx, |k, _| limit[k % n]);
    let qref =
        QpRef { h: qp.h, f: qp.f, a_eq: qp.a_eq, b_eq: qp.b_eq, c: &c, l: &l, u: &u, lb: &lb, ub: &ub };
    let x_ref =
        clarabel_solve(qref).unwrap_or_else(|| panic!("{what}: Clarabel solves the reference problem"));
    let x = qp.x;
    let cx = &c * x;
    for r in 0..rows {
        let tol = 1e-9 * (1.0 + l[r].abs().max(u[r].abs()).min(1e12));
        assert!(
            cx[r] >= l[r] - tol && cx[r] <= u[r] + tol,
            "{what}: row {r} {} not in [{}, {}]",
            cx[r],
            l[r],
            u[r]
        );
    }
    for k in 0..nx {
        assert!(x[k].abs() <= ub[k] * (1.0 + 1e-12), "{what}: x[{k}] = {}", x[k]);
    }
    let ax = qp.a_eq * x - qp.b_eq;
    assert!(ax.amax() <= 1e-8 * (1.0 + qp.b_eq.amax()), "{what}: equalities off by {}", ax.amax());
    let obj = |x: &DVector<f64>| 0.5 * x.dot(&(qp.h * x)) + qp.f.dot(x);
    let (ours, theirs) = (obj(x), obj(&x_ref));
    assert!(
        ours <= theirs + 1e-7 * (1.0 + theirs.abs()),
        "{what}: objective {ours} against Clarabel's {theirs}"
    );
}

fn assert_close(a: &DVector<f64>, b: &DVector<f64>, tol: f64, what: &str) {
    let d = (a - b).amax();
    assert!(d <= tol * (1.0 + b.amax()), "{what}: max difference {d:e}\n{a}\n{b}");
}

// ---- IMPC on planar3 ----

fn joint_target(t: f64) -> JointTarget {
    let mut j = JointTarget::zeros(3);
    let w = 2.0 * std::f64::consts::PI / 2.0;
    for i in 0..3 {
        let a = [0.8, 0.6, 1.0][i];
        j.q[i] = a * (w * t).sin();
        j.v[i] = a * w * (w * t).cos();
        j.a[i] = -a * w * w * (w * t).sin();
    }
    j
}

fn joint_reference(t: f64, preview: usize) -> ReferenceSample {
    let mut r = ReferenceSample::joint(t, joint_target(t));
    r.preview = (1..=preview).map(|i| ReferenceSample::joint(t, joint_target(t + i as f64 * TS))).collect();
    r
}

const IMPC_LIMIT: [f64; 3] = [4.0; 3];

fn impc_config(split: bool) -> ImpcConfig {
    ImpcConfig {
        split_joints: split,
        ..ImpcConfig::dissertation(TS, IMPC_LIMIT.to_vec(), vec![(-1.1, 1.1); 3], vec![2.5; 3])
    }
}

#[test]
fn impc_rate_bounds_hold_in_every_step_and_the_qp_is_the_reference_solution() {
    let rate = [40.0, 40.0, 60.0];
    let step: Vec<f64> = rate.iter().map(|r| r * TS).collect();
    let mut split = Impc::new(ImpcConfig { torque_rate: Some(rate.to_vec()), ..impc_config(true) }).unwrap();
    let mut dense = Impc::new(ImpcConfig { torque_rate: Some(rate.to_vec()), ..impc_config(false) }).unwrap();
    assert!(split.diagnostic_names().contains(&"rate_clamped".to_string()));
    let mut plant = Plant::new("planar3", &[0.0; 3], false);
    let (mut binding, mut compared) = (0, 0);
    let mut prev = plant.meas.tau_prev.clone();
    for k in 0..800 {
        let r = joint_reference(k as f64 * TS, 15);
        let tau = split.step(&plant.meas, &r).unwrap().clone();
        let tau_dense = dense.step(&plant.meas, &r).unwrap().clone();
        binding += check_command(&tau, &prev, &IMPC_LIMIT, &rate, k) as usize;
        assert_eq!(diag(&split, "rate_clamped"), 0.0, "step {k}: the plan met the bounds itself");
        assert_close(&tau_dense, &tau, 1e-7, &format!("step {k}: one dense QP and one per joint"));
        if k % 40 == 0 {
            split.visit_qps(&mut |qp| {
                let j = qp.name.trim_start_matches("impc_joint").parse::<usize>().unwrap_or(usize::MAX);
                if j > 2 || qp.status != tdectl_qp::Status::Solved {
                    return; // a softened QP (its hard one infeasible): not this comparison
                }
                assert_eq!(qp.c.nrows(), 27 + 14, "{}: 27 state rows, then 14 rate rows", qp.name);
                let what = format!("step {k} {}", qp.name);
                assert_reference_solution(qp, 1, &[prev[j]], &[step[j]], &[IMPC_LIMIT[j]], &what);
                compared += 1;
            });
        }
        prev.copy_from(&tau);
        plant.step(&tau);
    }
    assert!(binding > 100, "the rate limit bound in {binding} steps only");
    assert!(compared >= 50, "{compared} QPs compared");
}

#[test]
fn impc_budget_fallback_engages_exactly_when_a_step_needs_more_and_uses_the_shifted_plan() {
    let rate = [200.0; 3];
    for split in [true, false] {
        // A budget that changes from step to step (set_budget), so that a run has steps well
        // within it, steps just over it and steps far over it.
        let budgets = [3, 12, 30, 45, 500];
        let cfg = ImpcConfig {
            torque_rate: Some(rate.to_vec()),
            budget: Budget { iterations: Some(budgets[0]), time_us: None },
            ..impc_config(split)
        };
        let mut c = Impc::new(cfg).unwrap();
        let mut plant = Plant::new("planar3", &[0.0; 3], false);
        let mut prev = plant.meas.tau_prev.clone();
        let (mut fallbacks, mut shifted_checked, mut ok_steps) = (0, 0, 0);
        let mut last_fell_back = true;
        for k in 0..600 {
            let r = joint_reference(k as f64 * TS, 15);
            let budget = budgets[(k / 7) % budgets.len()];
            c.set_budget(Budget { iterations: Some(budget), time_us: None }).unwrap();
            let mut free = c.clone();
            free.set_budget(Budget::default()).unwrap();
            let want = free.step(&plant.meas, &r).unwrap().clone();
            let needed = diag(&free, "qp_iterations") as usize;
            let plan_before = c.plan().clone();
            let tau = c.step(&plant.meas, &r).unwrap().clone();
            let stopped = diag(&c, "budget_fallback");
            assert!(diag(&c, "qp_iterations") as usize <= budget, "step {k}");
            assert_eq!(
                stopped > 0.0,
                needed > budget,
                "step {k} (split {split}): {needed} iterations needed"
            );
            check_command(&tau, &prev, &IMPC_LIMIT, &rate, k);
            if stopped > 0.0 {
                fallbacks += 1;
                if !split && !last_fell_back {
                    // One QP for all joints: every joint applies the last plan's next input.
                    assert_close(&tau, &plan_before.rows(3, 3).into_owned(), 1e-12, &format!("step {k}"));
                    shifted_checked += 1;
                }
            } else {
                ok_steps += 1;
                assert_eq!(tau, want, "step {k}: within the budget the step is the unbudgeted one");
            }
            last_fell_back = stopped > 0.0;
            prev.copy_from(&tau);
            plant.step(&tau);
        }
        assert_eq!(c.budget_fallback_steps(), fallbacks);
        assert!(
            fallbacks > 5 && ok_steps > 100,
            "split {split}: {fallbacks} fallbacks, {ok_steps} steps within"
        );
        if !split {
            assert!(shifted_checked > 0);
        }
    }
}

// ---- HIMPC on iiwa14, RT4's three levels ----

fn deg(x: [f64; 7]) -> Vec<f64> {
    x.iter().map(|d| d.to_radians()).collect()
}

/// RT4's kind of hierarchy: a TCP circle (1), the start orientation held (2), q1 sweeping (3).
fn task_sample(t: f64, centre: [f64; 3], rot: [f64; 3]) -> ReferenceSample {
    let w = 2.0 * std::f64::consts::PI / 4.0;
    let (s, co) = (w * t).sin_cos();
    let target = |name: &str, kind: TaskKind, level, x: Vec<f64>, v: Vec<f64>, a: Vec<f64>| TaskTarget {
        name: name.into(),
        kind,
        level,
        x: DVector::from_vec(x),
        v: DVector::from_vec(v),
        a: DVector::from_vec(a),
    };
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
                vec![0.5 * s],
                vec![0.5 * w * co],
                vec![-0.5 * w * w * s],
            ),
        ],
    )
}

struct Rt4Like {
    plant: Plant,
    centre: [f64; 3],
    rot: [f64; 3],
    limit: Vec<f64>,
}

impl Rt4Like {
    fn new() -> Self {
        let q0 = deg([0.0, 60.0, 0.0, 60.0, 0.0, 0.0, 0.0]);
        let plant = Plant::new("iiwa14", &q0, true);
        let model = &plant.model;
        let mut data = Data::new(model);
        tdectl_model::forward_kinematics(model, &mut data, &q0).unwrap();
        let tcp = tdectl_model::frame_placement(model, &data, model.frame_id("tcp").unwrap()).unwrap();
        let p = tcp.translation;
        let w = tdectl_model::spatial::rotation_log(&tcp.rotation);
        let limit = model.effort_limits().collect();
        Self { centre: [p[0], p[1], p[2]], rot: [w[0], w[1], w[2]], plant, limit }
    }

    fn reference(&self, t: f64, preview: usize) -> ReferenceSample {
        let mut r = task_sample(t, self.centre, self.rot);
        r.preview = (1..=preview).map(|i| task_sample(t + i as f64 * TS, self.centre, self.rot)).collect();
        r
    }

    fn config(&self, rate: Option<Vec<f64>>, budget: Budget) -> HimpcConfig {
        let model = &self.plant.model;
        let template = task_sample(0.0, self.centre, self.rot);
        let tasks = Tasks::from_reference(model, &template, &[200.0, 50.0, 50.0], &[10.0, 5.0, 5.0]).unwrap();
        let m_bar = vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003];
        let pos = model.position_limits().collect();
        let vel = model.velocity_limits().collect();
        let d = HimpcConfig::dissertation(tasks, m_bar, TS, self.limit.clone(), pos, vel);
        HimpcConfig { torque_rate: rate, budget, ..d }
    }
}

#[test]
fn himpc_rate_bounds_hold_in_every_step_and_each_level_is_the_reference_solution() {
    let mut rt = Rt4Like::new();
    let rate = vec![400.0, 400.0, 200.0, 200.0, 100.0, 50.0, 50.0];
    let step: Vec<f64> = rate.iter().map(|r| r * TS).collect();
    let mut c = Himpc::new(rt.config(Some(rate.clone()), Budget::default())).unwrap();
    let mut prev = rt.plant.meas.tau_prev.clone();
    let (mut binding, mut compared) = (0, 0);
    for k in 0..300 {
        let r = rt.reference(k as f64 * TS, 5);
        let tau = c.step(&rt.plant.meas, &r).unwrap().clone();
        binding += check_command(&tau, &prev, &rt.limit, &rate, k) as usize;
        assert_eq!(diag(&c, "rate_clamped"), 0.0, "step {k}");
        if k % 30 == 0 {
            c.visit_qps(&mut |qp| {
                if qp.name.ends_with("_soft") || qp.status != tdectl_qp::Status::Solved {
                    return;
                }
                let what = format!("step {k} {}", qp.name);
                assert_reference_solution(qp, 7, prev.as_slice(), &step, &rt.limit, &what);
                compared += 1;
            });
        }
        prev.copy_from(&tau);
        rt.plant.step(&tau);
    }
    assert!(binding > 20, "the rate limit bound in {binding} steps only");
    assert!(compared >= 25, "{compared} QPs compared");
}

#[test]
fn himpc_budget_fallback_uses_the_last_finished_level_or_the_shifted_plan() {
    let mut rt = Rt4Like::new();
    let rate = vec![2000.0; 7];
    // Changing every step: after an unbudgeted step comes one with no budget at all (level 1
    // cannot start: the last plan shifted), and steps that stop at every level.
    let budgets = [500, 0, 15, 1, 30, 4, 45];
    let mut c =
        Himpc::new(rt.config(Some(rate.clone()), Budget { iterations: Some(4), time_us: None })).unwrap();
    let mut prev = rt.plant.meas.tau_prev.clone();
    let mut by_level = [0usize; 4];
    let (mut last_fell_back, mut shifted) = (true, 0);
    for k in 0..400 {
        let r = rt.reference(k as f64 * TS, 5);
        let budget = budgets[k % budgets.len()];
        c.set_budget(Budget { iterations: Some(budget), time_us: None }).unwrap();
        let mut free = c.clone();
        free.set_budget(Budget::default()).unwrap();
        let want = free.step(&rt.plant.meas, &r).unwrap().clone();
        let needed = diag(&free, "qp_iterations") as usize;
        let plan_before = c.plan().clone();
        let tau = c.step(&rt.plant.meas, &r).unwrap().clone();
        let level = diag(&c, "budget_level") as usize;
        assert!(diag(&c, "qp_iterations") as usize <= budget, "step {k}");
        assert_eq!(level > 0, needed > budget, "step {k}: {needed} iterations needed");
        assert_eq!(diag(&c, "budget_fallback"), if level > 0 { 1.0 } else { 0.0 });
        check_command(&tau, &prev, &rt.limit, &rate, k);
        by_level[level] += 1;
        match level {
            0 => assert_eq!(tau, want, "step {k}: within the budget the step is the unbudgeted one"),
            1 if !last_fell_back => {
                // Level 1 did not finish: the plan of the last step, shifted by one step.
                let shifted_plan = plan_before.rows(7, 7).into_owned();
                assert_close(&tau, &shifted_plan, 1e-12, &format!("step {k}: shifted plan"));
                shifted += 1;
            }
            1 => {}
            l => {
                // The levels above the stopped one are the unbudgeted controller's, and the last of
                // them gives the command.
                let above = free.level_plan(l - 2).rows(0, 7).into_owned();
                assert_close(
                    &c.level_plan(l - 2).rows(0, 7).into_owned(),
                    &above,
                    1e-12,
                    &format!("step {k}"),
                );
                let expect = above.zip_map(&DVector::from_vec(rt.limit.clone()), |t, lim| t.clamp(-lim, lim));
                assert_close(&tau, &expect, 1e-9, &format!("step {k}: level {}'s solution", l - 1));
            }
        }
        last_fell_back = level > 0;
        prev.copy_from(&tau);
        rt.plant.step(&tau);
    }
    assert_eq!(c.budget_fallback_steps(), by_level[1..].iter().sum::<usize>());
    assert!(
        by_level.iter().all(|&n| n > 3) && shifted > 10,
        "steps by stopped level {by_level:?}, {shifted}"
    );
}

#[test]
fn rate_limits_and_budgets_allocate_nothing_in_a_step() {
    let rate = [50.0; 3];
    let budget = Budget { iterations: Some(6), time_us: Some(1e6) };
    let mut impc =
        Impc::new(ImpcConfig { torque_rate: Some(rate.to_vec()), budget, ..impc_config(true) }).unwrap();
    let mut dense =
        Impc::new(ImpcConfig { torque_rate: Some(rate.to_vec()), budget, ..impc_config(false) }).unwrap();
    // The dissertation's IMPC as it is: no rate limit, no budget, split and dense.
    let mut plain = [true, false].map(|split| Impc::new(impc_config(split)).unwrap());
    let pd = Pd::new(PdConfig { kp: vec![50.0; 3], kd: vec![5.0; 3], torque_limit: IMPC_LIMIT.to_vec() }, 3)
        .unwrap();
    let rcfg =
        RateLimitConfig { torque_rate: rate.to_vec(), sample_time: TS, torque_limit: IMPC_LIMIT.to_vec() };
    let mut wrapped = RateLimited::new(Box::new(pd), rcfg).unwrap();
    let mut plant = Plant::new("planar3", &[0.0; 3], false);
    let refs: Vec<ReferenceSample> = (0..200).map(|k| joint_reference(k as f64 * TS, 15)).collect();
    let mut out = DVector::zeros(3);
    for (k, r) in refs.iter().enumerate() {
        let m = plant.meas.clone();
        let allocs = allocations_in(|| {
            out.copy_from(impc.step(&m, r).unwrap());
            dense.step(&m, r).unwrap();
            for c in plain.iter_mut() {
                c.step(&m, r).unwrap();
            }
            wrapped.step(&m, r).unwrap();
        });
        // The first step may size nothing either, but warm-up is not the claim.
        assert!(k < 2 || allocs == 0, "step {k}: {allocs} allocations");
        plant.step(&out);
    }
    assert!(impc.budget_fallback_steps() > 0, "the fallback path was exercised");

    let mut rt = Rt4Like::new();
    let mut himpc =
        Himpc::new(rt.config(Some(vec![500.0; 7]), Budget { iterations: Some(15), time_us: Some(1e6) }))
            .unwrap();
    let refs: Vec<ReferenceSample> = (0..150).map(|k| rt.reference(k as f64 * TS, 5)).collect();
    let mut out = DVector::zeros(7);
    for (k, r) in refs.iter().enumerate() {
        let m = rt.plant.meas.clone();
        let allocs = allocations_in(|| out.copy_from(himpc.step(&m, r).unwrap()));
        assert!(k < 2 || allocs == 0, "himpc step {k}: {allocs} allocations");
        rt.plant.step(&out);
    }
    assert!(himpc.budget_fallback_steps() > 0, "the fallback path was exercised");
}

#[test]
fn impc_softened_qps_keep_the_rate_limits_hard() {
    // Joint 3 starts 0.02 rad beyond its 1.1 rad limit, moving out: the hard QP is infeasible.
    let rate = [40.0; 3];
    let mut c = Impc::new(ImpcConfig { torque_rate: Some(rate.to_vec()), ..impc_config(true) }).unwrap();
    let mut plant = Plant::new("planar3", &[0.0, 0.0, 1.12], false);
    plant.meas.v[2] = 0.5;
    let mut prev = plant.meas.tau_prev.clone();
    let mut soft_seen = 0;
    for k in 0..300 {
        let r = joint_reference(k as f64 * TS, 15);
        let tau = c.step(&plant.meas, &r).unwrap().clone();
        check_command(&tau, &prev, &IMPC_LIMIT, &rate, k);
        assert_eq!(diag(&c, "rate_clamped"), 0.0, "step {k}");
        c.visit_qps(&mut |qp| {
            if !qp.name.ends_with("_soft") {
                return;
            }
            soft_seen += 1;
            // x = (U (15), s_pos, s_vel); rows [C −S; C +S] with the 14 rate rows of each half
            // carrying no slack column.
            let rows = qp.c.nrows() / 2;
            for half in [0, rows] {
                for r in half + 27..half + rows {
                    assert_eq!(
                        qp.c.view((r, 15), (1, 2)).amax(),
                        0.0,
                        "{}: rate row {r} has a slack",
                        qp.name
                    );
                }
            }
        });
        prev.copy_from(&tau);
        plant.step(&tau);
    }
    assert!(c.softened_steps() > 0 && soft_seen > 0, "softened {} steps", c.softened_steps());
}
