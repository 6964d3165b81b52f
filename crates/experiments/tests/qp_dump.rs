//! `--dump-qp`: the dumped QPs of an IMPC run replay to the same solutions in a fresh tdectl
//! solver (cold start) and in Clarabel, and the first input of each plan is the logged command.

use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::collections::HashMap;
use std::path::PathBuf;
use tdectl_experiments::*;
use tdectl_qp::{Settings, Solver, Status};
use tdectl_testkit::{clarabel_solve, QpRef};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-dump-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `null` is −∞ in lower bounds and +∞ in upper bounds.
fn vector(v: &Value, missing: f64) -> DVector<f64> {
    let a = v.as_array().expect("array");
    DVector::from_iterator(a.len(), a.iter().map(|x| x.as_f64().unwrap_or(missing)))
}

fn matrix(v: &Value, cols: usize) -> DMatrix<f64> {
    let rows = v.as_array().expect("rows");
    let mut m = DMatrix::zeros(rows.len(), cols);
    for (i, r) in rows.iter().enumerate() {
        for (j, x) in r.as_array().unwrap().iter().enumerate() {
            m[(i, j)] = x.as_f64().unwrap();
        }
    }
    m
}

/// H, Aeq and C of one QP name.
type Matrices = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

struct Replay {
    lines: usize,
    by_name: HashMap<String, usize>,
    active_rows: usize,
}

/// Run `file` with overrides, dump `steps`, replay every line; returns counts.
fn run_and_replay(file: &str, overrides: &[&str], steps: &str, name: &str) -> Replay {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = load_scenario(&root().join(file), &o).unwrap();
    let dir = scratch(name);
    let dump = dir.join("qp.jsonl");
    let opts = RunOptions {
        out_dir: dir.join("run"),
        plots: false,
        dump_qp: Some(QpDump { path: dump.clone(), steps: StepRange::parse(steps).unwrap() }),
    };
    let summary = run_scenario(&loaded, &opts).unwrap();
    // The run completes (a start outside a tightened limit ends it limits_violated).
    assert!(matches!(summary.status.as_str(), "ok" | "limits_violated"), "{}", summary.status);
    let log = RunLog::read_csv(&dir.join("run/log.csv")).unwrap();
    let text = std::fs::read_to_string(&dump).unwrap();
    let mut matrices: HashMap<String, Matrices> = HashMap::new();
    let mut replay = Replay { lines: 0, by_name: HashMap::new(), active_rows: 0 };
    for (i, line) in text.lines().enumerate() {
        let v: Value = serde_json::from_str(line).unwrap();
        let qp = v["qp"].as_str().unwrap().to_string();
        let f = vector(&v["f"], f64::NAN);
        let n = f.len();
        if v.get("H").is_some() {
            let h = matrix(&v["H"], n);
            let a_eq = matrix(&v["Aeq"], n);
            let c = matrix(&v["C"], n);
            matrices.insert(qp.clone(), (h, a_eq, c));
        }
        let (h, a_eq, c) = matrices.get(&qp).expect("H, Aeq, C given on the first line of each QP");
        let (b_eq, l, u) =
            (vector(&v["beq"], f64::NAN), vector(&v["l"], f64::NEG_INFINITY), vector(&v["u"], f64::INFINITY));
        let (lb, ub) = (vector(&v["lb"], f64::NEG_INFINITY), vector(&v["ub"], f64::INFINITY));
        let x = vector(&v["x"], f64::NAN);
        let status = v["status"].as_str().unwrap();
        if status != "solved" {
            continue; // an infeasible hard QP: its softened twin is the next line
        }
        // A fresh solver, cold.
        let mut s = Solver::new(h, a_eq, c, Settings::default()).unwrap();
        assert_eq!(s.solve_with_bounds(&f, &b_eq, &l, &u, &lb, &ub), Status::Solved, "line {i}");
        let scale = 1.0 + x.amax();
        assert!((s.x() - &x).amax() <= 1e-8 * scale, "line {i} ({qp}): tdectl cold {} vs dumped {x}", s.x());
        replay.active_rows +=
            s.active_set().iter().filter(|a| matches!(a, tdectl_qp::Active::Row(..))).count();
        // Clarabel on every 7th line (interior point: slower, less exact).
        if i % 7 == 0 {
            let xr = clarabel_solve(QpRef { h, f: &f, a_eq, b_eq: &b_eq, c, l: &l, u: &u, lb: &lb, ub: &ub })
                .unwrap_or_else(|| panic!("line {i}: Clarabel did not solve it"));
            assert!((&xr - &x).amax() <= 1e-5 * scale, "line {i} ({qp}): Clarabel {xr} vs dumped {x}");
        }
        // The applied torque of joint j is the first input of its plan (hard or softened).
        let step = v["step"].as_u64().unwrap() as usize;
        if let Some(j) = qp.strip_prefix("impc_joint").and_then(|s| s.split('_').next()) {
            let j: usize = j.parse().unwrap();
            let tau = log.column(&format!("tau{j}_cmd")).unwrap()[step];
            assert!(
                (tau - x[0]).abs() <= 1e-9 * (1.0 + tau.abs()),
                "step {step} joint {j}: {tau} vs {}",
                x[0]
            );
        }
        replay.lines += 1;
        *replay.by_name.entry(qp).or_default() += 1;
    }
    replay
}

#[test]
fn dumped_impc_qps_replay_to_the_same_solutions() {
    // Scenario 3: joint 3's reference leaves the 1.1 rad set from about 0.9 s on.
    let r = run_and_replay("scenarios/ch3/s3-impc.toml", &["duration=2.5"], "600..2400", "s3");
    assert_eq!(r.lines, 3 * 1800, "{:?}", r.by_name);
    assert!(r.active_rows > 100, "state constraints were active ({})", r.active_rows);
}

#[test]
fn softened_qps_are_dumped_and_replay() {
    // Start outside the position limit (q3(0) = 0.6 rad > 0.5 rad): infeasible, softened.
    let r = run_and_replay(
        "scenarios/ch3/s3-impc.toml",
        &["duration=0.3", "limits.position=0.5"],
        "0..50",
        "soft",
    );
    assert!(r.by_name.get("impc_joint2_soft").copied().unwrap_or(0) > 0, "{:?}", r.by_name);
}

#[test]
fn the_single_dense_qp_is_dumped_too() {
    let r = run_and_replay(
        "scenarios/ch3/s1-impc.toml",
        &["duration=0.2", "controller.split_joints=false"],
        "100..150",
        "dense",
    );
    assert_eq!(r.by_name.get("impc").copied(), Some(50));
}

#[test]
fn bad_dump_requests_are_errors_without_output() {
    let loaded =
        load_scenario(&root().join("scenarios/planar3-pd-sinusoid.toml"), &["duration=0.1".into()]).unwrap();
    let dir = scratch("bad");
    let opts = RunOptions {
        out_dir: dir.join("run"),
        plots: false,
        dump_qp: Some(QpDump { path: dir.join("qp.jsonl"), steps: StepRange::ALL }),
    };
    let e = run_scenario(&loaded, &opts).unwrap_err().to_string();
    assert!(e.contains("solved no QP"), "{e}");
    assert!(!dir.join("run").exists() && !dir.join("qp.jsonl").exists());
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "no temporary file left");
    for bad in ["5..2", "a..3", "7", "3..3"] {
        assert!(StepRange::parse(bad).unwrap_err().to_string().contains("--dump-steps"), "{bad}");
    }
    assert_eq!(StepRange::parse("..10").unwrap(), StepRange { start: 0, end: Some(10) });
    assert_eq!(StepRange::parse("4..").unwrap(), StepRange { start: 4, end: None });
}
