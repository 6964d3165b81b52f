//! `limits.torque_rate`, the controllers' budget per step and `deadline_misses`, from scenario
//! files: the rate bound holds in every step of runs where it binds (IMPC and HIMPC by their QP
//! bounds, the others by the clamp after their law), a run without the keys is the run it was
//! (no new log column, the same commands), a budget on RT4 (Sec. 4.6) bounds every step's QP
//! iterations and is counted in summary.json, and bad values name their key.

use std::path::{Path, PathBuf};
use tdectl_experiments::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-rate-budget-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run a shipped scenario file with overrides; the summary, summary.json and the log's columns.
fn run(file: &str, overrides: &[&str], name: &str) -> (Summary, serde_json::Value, Log) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = load_scenario(&root().join(file), &o).unwrap_or_else(|e| panic!("{file}: {e}"));
    let out = scratch(name).join("run");
    let s = run_scenario(&loaded, &RunOptions::new(&out, false)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let json = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let log = Log::read(&out.join("log.csv"));
    (s, json, log)
}

struct Log {
    names: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Log {
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let names = lines.next().unwrap().split(',').map(str::to_string).collect();
        let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect()).collect();
        Self { names, rows }
    }

    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[c]).collect())
    }
}

/// Every command within ±limit and within rate·T_s of the one before (the first of the torque
/// held before t = 0, `tau0`); how many steps were at the rate bound.
fn check_rates(log: &Log, n: usize, rate: f64, dt: f64, limit: &[f64], tau0: &[f64], what: &str) -> usize {
    let mut binding = 0;
    for j in 0..n {
        let tau = log.column(&format!("tau{j}_cmd")).unwrap();
        let mut prev = tau0[j];
        for (k, &t) in tau.iter().enumerate() {
            assert!(t.is_finite() && t.abs() <= limit[j] * (1.0 + 1e-12), "{what}: step {k} joint {j}: {t}");
            let d = (t - prev).abs();
            // The log's own rounding (shortest round-trip decimal) is exact: no slack needed but
            // that of the floating-point subtraction.
            assert!(d <= rate * dt * (1.0 + 1e-9), "{what}: step {k} joint {j}: |Δτ| = {d} > {}", rate * dt);
            binding += usize::from(d >= rate * dt * (1.0 - 1e-9));
            prev = t;
        }
    }
    binding
}

#[test]
fn the_torque_rate_holds_in_every_step_of_every_kind_where_it_binds() {
    // (file, kind of limit, duration): the MPCs by their QPs, TDC (IBS) and TSMC by the clamp.
    for (file, native, duration) in [
        ("scenarios/ch3/s1-impc.toml", true, "3.0"),
        ("scenarios/ch3/s1-tdc.toml", false, "3.0"),
        ("scenarios/ch3/s1-tsmc.toml", false, "2.0"),
        ("scenarios/ch4/rt1-himpc.toml", true, "2.0"),
        ("scenarios/ch4/rt1-tdeosf.toml", false, "2.0"),
    ] {
        let d = format!("duration={duration}");
        let (s, json, log) = run(file, &[&d, "limits.torque_rate=100.0"], "rate");
        assert!(s.ran_to_end(), "{file}: {}", s.status);
        let n = log.names.iter().filter(|c| c.ends_with("_cmd")).count();
        // The scenario's torque limits, else the URDF's effort limits.
        let loaded = load_scenario(&root().join(file), &[]).unwrap();
        let limit: Vec<f64> = match &loaded.scenario.limits.torque {
            Some(_) => vec![4.0; n],
            None => tdectl_model::robots::load("planar3").unwrap().effort_limits().collect(),
        };
        assert!(json["max_torque_ratio"].as_f64().unwrap() <= 1.0);
        let binding = check_rates(&log, n, 100.0, 1e-3, &limit, &vec![0.0; n], file);
        assert!(binding > 20, "{file}: the limit bound in {binding} joint-steps only");
        let clamped = log.column("rate_clamped").unwrap_or_else(|| panic!("{file}: a rate_clamped column"));
        let acted = clamped.iter().filter(|&&c| c > 0.0).count();
        if native {
            assert_eq!(acted, 0, "{file}: the plans met the bounds themselves");
        } else {
            assert!(acted > 0, "{file}: the clamp after the law acted");
        }
    }
}

#[test]
fn without_the_new_keys_a_run_is_the_run_it_was() {
    // No new column, and the budget's bookkeeping does not change a command it does not bind.
    let (_, json, plain) = run("scenarios/ch3/s1-impc.toml", &["duration=1.0"], "plain");
    for c in ["rate_clamped", "budget_fallback"] {
        assert!(plain.column(c).is_none(), "{c}");
    }
    assert!(json["qp"].get("budget_fallback_steps").is_none());
    let (_, json_b, roomy) =
        run("scenarios/ch3/s1-impc.toml", &["duration=1.0", "controller.budget_iterations=100000"], "roomy");
    assert_eq!(json_b["qp"]["budget_fallback_steps"], 0);
    for j in 0..3 {
        let c = format!("tau{j}_cmd");
        assert_eq!(plain.column(&c), roomy.column(&c), "{c}");
    }
}

#[test]
fn a_budget_on_rt4_bounds_every_steps_iterations_and_is_counted() {
    // 110 iterations: the unbudgeted run needs up to 615 in a step (after 9.2 s, where RT4 has
    // left its velocity limits; a budget of 60 makes that run diverge at 9.24 s). The run is
    // chaotic from there, so whether a given budget reaches the end moves with the last bits of
    // the QP data: with the rows of M formed on demand, 100 diverges at 9.975 s (23 fallbacks)
    // and 110 runs to its end (44 fallbacks; 100 did, with 17, before).
    let budget = 110;
    let b = format!("controller.budget_iterations={budget}");
    let (s, json, log) = run("scenarios/ch4/rt4-himpc.toml", &[&b], "rt4-budget");
    assert!(s.ran_to_end(), "{}", s.status);
    assert_eq!(s.simulated_time.round(), 10.0);
    let it = log.column("qp_iterations").unwrap();
    let over = it.iter().filter(|&&i| i > budget as f64).count();
    assert_eq!(over, 0, "steps over the budget in iterations");
    let fb = log.column("budget_fallback").unwrap();
    let level = log.column("budget_level").unwrap();
    let steps = fb.iter().filter(|&&f| f > 0.0).count();
    assert!(steps > 0, "the budget bound somewhere on RT4");
    assert!(fb.iter().zip(&level).all(|(f, l)| (*f > 0.0) == (*l > 0.0)));
    let qp = s.qp.as_ref().unwrap();
    assert_eq!(qp.budget_fallback_steps, Some(steps));
    assert!(qp.iterations_max <= budget as f64);
    assert!(qp.fallback_steps >= steps, "budget fallbacks are fallbacks too");
    assert_eq!(json["qp"]["budget_fallback_steps"], steps);
    assert!(json["qp"]["first_budget_fallback"].is_number());
    // Every command finite and within the torque limits, fallback or not.
    assert!(s.torque_finite && s.max_torque_ratio <= 1.0);
    // The deadline misses against the default budget, half of 1 ms.
    assert_eq!(json["step_time_budget_us"], 500.0);
    assert!(json["deadline_misses"].is_u64());
    let times = log.column("step_time_us").unwrap();
    assert_eq!(s.deadline_misses, times.iter().filter(|&&t| t > 500.0).count());
}

#[test]
fn deadline_misses_count_steps_over_the_configured_budget() {
    // A budget no step meets (1 ns) and one every step meets (10 s).
    let (tight, _, log) =
        run("scenarios/ch3/s1-impc.toml", &["duration=0.3", "limits.step_time_us=0.001"], "tight");
    assert_eq!(tight.deadline_misses, log.rows.len());
    let (roomy, json, _) =
        run("scenarios/ch3/s1-impc.toml", &["duration=0.3", "limits.step_time_us=1e7"], "roomy");
    assert_eq!((roomy.deadline_misses, roomy.step_time_budget_us), (0, 1e7));
    assert_eq!(json["deadline_misses"], 0);
}

#[test]
fn bad_rates_budgets_and_deadlines_name_their_key() {
    let file = root().join("scenarios/ch3/s1-impc.toml");
    let check = |set: &str, want: &[&str]| {
        let loaded = load_scenario(&file, &[set.to_string()]);
        let e = match loaded {
            Ok(l) => check_scenario(&l).expect_err(set).to_string(),
            Err(e) => e.to_string(),
        };
        assert!(want.iter().all(|w| e.contains(w)), "{set}: {e}");
    };
    check("limits.torque_rate=-1.0", &["limits.torque_rate", "-1"]);
    check("limits.torque_rate=[1.0, 2.0]", &["limits.torque_rate"]);
    check("limits.step_time_us=0.0", &["limits.step_time_us", "0"]);
    check("controller.budget_time_us=-5.0", &["budget_time_us", "-5"]);
    check("controller.budget_iterations=-1", &["controller", "-1"]);
}

const SETPOINT: &str = r#"
robot = "planar3"
duration = 0.4
initial_q = [0.0, 0.0, 0.0]
[sensors]
quantization = 0.0
[reference]
kind = "set_point"
q = [0.05, -0.03, 0.05]
[limits]
torque = 4.0
torque_rate = 50.0
[controller]
kind = "pd"
kp = 100.0
kd = 20.0
"#;

#[test]
fn every_kind_commands_within_the_rate_limit() {
    let dir = scratch("kinds");
    let mut texts: Vec<(String, Vec<String>)> = [
        "kind = \"pd\", kp = 100.0, kd = 20.0",
        "kind = \"ibs\"",
        "kind = \"tdc\"",
        "kind = \"aismc\"",
        "kind = \"asmc\"",
        "kind = \"tsmc\"",
        "kind = \"abs\"",
        "kind = \"computed_torque\"",
        "kind = \"impc\"",
        "kind = \"impc\", tde_inertia = \"model\", model = \"exact\"",
    ]
    .iter()
    .map(|c| (SETPOINT.to_string(), vec![format!("controller={{{c}}}")]))
    .collect();
    for kind in ["osf", "tdeosf", "hqp", "himpc", "hiqp"] {
        let text = std::fs::read_to_string(root().join(format!("scenarios/ch4/rt1-{kind}.toml"))).unwrap();
        texts.push((text, vec!["duration=0.4".into(), "limits.torque_rate=50.0".into()]));
    }
    let mut bound = 0;
    for (i, (text, overrides)) in texts.iter().enumerate() {
        let scenario = parse_scenario(text, overrides, "test.toml").unwrap();
        let loaded = LoadedScenario { scenario, name: "t".into(), base_dir: root().join("scenarios/ch4") };
        let out = dir.join(format!("{i}"));
        let what = format!("{overrides:?}");
        let s =
            run_scenario(&loaded, &RunOptions::new(&out, false)).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(s.ran_to_end(), "{what}: {}", s.status);
        let log = Log::read(&out.join("log.csv"));
        assert!(log.column("rate_clamped").is_some(), "{what}");
        assert_eq!(log.names.iter().filter(|c| *c == "rate_clamped").count(), 1, "{what}: one column");
        let binding = check_rates(&log, 3, 50.0, 1e-3, &[4.0; 3], &[0.0; 3], &what);
        bound += usize::from(binding > 0);
    }
    // IMPC's small set-point step need not reach it; most laws do within 0.4 s.
    assert!(bound >= 10, "the limit bound for {bound} of {} controllers", texts.len());
}
