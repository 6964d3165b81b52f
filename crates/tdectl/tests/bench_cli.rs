//! `tdectl bench`: JSON fields, QP iterations for IMPC and none for PD, bad input exits with 2
//! and a message naming the field and value, nothing written.

use crate::common::{assert_bad_input, root, tdectl};
use serde_json::Value;
use std::process::Command;

fn scenario(rel: &str) -> String {
    root().join(rel).to_str().unwrap().to_string()
}

fn bench_json(args: &[&str]) -> Value {
    let out = tdectl(args);
    assert!(out.status.success(), "args {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} not a number in {v}"))
}

#[test]
fn impc_bench_reports_times_and_qp_iterations() {
    let s = scenario("scenarios/ch3/s1-impc.toml");
    let v = bench_json(&["bench", &s, "--set", "duration=0.2", "--repeat", "2", "--json"]);
    assert_eq!(v["scenario"], "ch3-s1-impc");
    assert_eq!(v["controller"], "impc");
    assert_eq!(v["robot"], "planar3");
    assert_eq!(v["joints"], 3);
    assert_eq!(v["repeats"], 2);
    assert_eq!(v["steps"], 400);
    assert_eq!(v["status"], "completed");
    assert!(["release", "debug"].contains(&v["profile"].as_str().unwrap()));
    assert!(!v["machine"]["cpu"].as_str().unwrap().is_empty());
    assert!(v["machine"]["cores"].as_u64().unwrap() >= 1);
    let t = &v["step_time_us"];
    let (p50, p99, p999, max) = (f(t, "p50"), f(t, "p99"), f(t, "p999"), f(t, "max"));
    assert!(0.0 < p50 && p50 <= p99 && p99 <= p999 && p999 <= max, "{t}");
    let per_run = v["repeat_p50_us"].as_array().unwrap();
    assert_eq!(per_run.len(), 2);
    assert!(per_run.iter().all(|p| p.as_f64().unwrap() > 0.0));
    let q = &v["qp_iterations"];
    assert!(q.is_object(), "IMPC has qp_iterations: {v}");
    let (i50, i99, imax) = (f(q, "p50"), f(q, "p99"), f(q, "max"));
    assert!(0.0 <= i50 && i50 <= i99 && i99 <= imax && imax >= 1.0, "{q}");
}

#[test]
fn pd_bench_has_no_qp_iterations_and_text_names_the_machine() {
    let s = scenario("scenarios/planar3-pd-sinusoid.toml");
    let v = bench_json(&["bench", &s, "--set", "duration=0.2", "--json"]);
    assert_eq!(v["controller"], "pd");
    assert!(v["qp_iterations"].is_null(), "{v}");
    assert_eq!(v["steps"], 200);
    let out = tdectl(&["bench", &s, "--set", "duration=0.1"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for word in ["planar3-pd-sinusoid", "pd", "planar3", "3 joints", "100 steps", "logical cores", "p99.9"] {
        assert!(text.contains(word), "'{word}' not in: {text}");
    }
    if cfg!(debug_assertions) {
        assert!(String::from_utf8_lossy(&out.stderr).contains("DEBUG build"));
    }
}

#[test]
fn bench_rejects_bad_input_with_exit_code_2() {
    let s = scenario("scenarios/ch3/s1-impc.toml");
    assert_bad_input(&["bench", "/nonexistent/x.toml"], &["/nonexistent/x.toml"]);
    assert_bad_input(&["bench", &s, "--set", "controller.horizon=1"], &["horizon", "1"]);
    assert_bad_input(&["bench", &s, "--set", "controller.horizonn=8"], &["horizonn"]);
    assert_bad_input(&["bench", &s, "--set", "duration=0"], &["duration", "0"]);
    assert_bad_input(&["bench", &s, "--set", "nonsense"], &["nonsense"]);
    assert_bad_input(&["bench", &s, "--repeat", "0"], &["--repeat", "0"]);
    assert_bad_input(&["bench", &s, "--repeat", "x"], &["--repeat", "x"]);
}

#[test]
fn bench_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("tdectl-bench-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let s = scenario("scenarios/planar3-pd-setpoint.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_tdectl"))
        .args(["bench", &s, "--set", "duration=0.05"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "bench wrote into the working directory");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bench_reports_deadline_misses_and_budget_fallbacks() {
    let s = scenario("scenarios/ch3/s1-impc.toml");
    let v = bench_json(&["bench", &s, "--set", "duration=0.2", "--json"]);
    assert_eq!(f(&v, "step_time_budget_us"), 500.0, "half of 1 ms by default");
    assert!(v["deadline_misses"].as_u64().unwrap() <= 200);
    assert!(v["budget_fallback_steps"].is_null(), "no budget, no count: {v}");
    // A budget every step exceeds (1 iteration for three joints' QPs) and a deadline every step
    // misses (1 ns).
    let set = [
        "--set",
        "duration=0.2",
        "--set",
        "controller.budget_iterations=1",
        "--set",
        "limits.step_time_us=0.001",
    ];
    let args: Vec<&str> = ["bench", s.as_str()].into_iter().chain(set).chain(["--json"]).collect();
    let v = bench_json(&args);
    assert_eq!(v["deadline_misses"], 200);
    assert_eq!(v["budget_fallback_steps"], 200);
    assert!(f(&v["qp_iterations"], "max") <= 1.0);
    let args: Vec<&str> = ["bench", s.as_str()].into_iter().chain(set).collect();
    let out = tdectl(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for words in ["of all 200 steps", "deadline misses: 200 steps over 0 µs", "budget fallbacks: 200 steps"]
    {
        assert!(text.contains(words), "'{words}' not in: {text}");
    }
}
