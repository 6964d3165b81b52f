//! Task hierarchies in scenario files (`[[tasks]]`): the Chapter 4 files written this way run
//! exactly as the built-in references did, every segment kind and task kind builds and runs, and
//! bad entries are errors naming the task, key and value (or time).

use std::path::PathBuf;
use tdectl_experiments::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-tasks-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `text` (a scenario read from `base`) into a scratch folder: the summary and the log.
fn run_text(text: &str, overrides: &[&str], name: &str) -> (Summary, RunLog) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scenario = parse_scenario(text, &o, name).unwrap_or_else(|e| panic!("{name}: {e}"));
    let loaded = LoadedScenario { scenario, name: name.into(), base_dir: root().join("scenarios/ch4") };
    let out = scratch(name).join("run");
    let s = run_scenario(&loaded, &RunOptions::new(&out, false)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let log = RunLog::read_csv(&out.join("log.csv")).unwrap();
    (s, log)
}

fn err_text(text: &str) -> String {
    let scenario = match parse_scenario(text, &[], "t.toml") {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    let loaded = LoadedScenario { scenario, name: "t".into(), base_dir: root().join("scenarios/ch4") };
    check_scenario(&loaded).expect_err("expected an error").to_string()
}

/// The file with its `[[tasks]]` replaced by the built-in reference `builtin`.
fn as_builtin(text: &str, builtin: &str) -> String {
    let cut = text.find("\n# The tasks of").expect("the file's tasks");
    let head: String =
        text[..cut].lines().filter(|l| !l.starts_with("initial_q")).collect::<Vec<_>>().join("\n");
    format!("{head}\n\n[reference]\n{builtin}\n")
}

#[test]
fn chapter4_files_written_as_tasks_run_exactly_as_the_builtin_references() {
    for (file, builtin) in [
        ("rt1-himpc", "kind = \"rt1\""),
        ("rt2-hqp", "kind = \"rt2\""),
        ("rt2-tdeosf", "kind = \"rt2\""),
        ("rt4-himpc", "kind = \"rt4\""),
        ("rt4-levels12-himpc", "kind = \"rt4\"\nlevels = 2"),
    ] {
        let text = std::fs::read_to_string(root().join(format!("scenarios/ch4/{file}.toml"))).unwrap();
        assert!(text.contains("[[tasks]]") && !text.contains("[reference]"), "{file}");
        let (a, la) = run_text(&text, &["duration=1.0"], &format!("{file}-tasks"));
        let (b, lb) = run_text(&as_builtin(&text, builtin), &["duration=1.0"], &format!("{file}-builtin"));
        assert_eq!(la.columns(), lb.columns(), "{file}");
        for c in la.columns().iter().filter(|c| *c != "step_time_us") {
            assert_eq!(la.column(c), lb.column(c), "{file}: column {c}");
        }
        assert_eq!((&a.status, &a.rms), (&b.status, &b.rms), "{file}");
        assert_eq!(serde_json::to_value(&a.cost).unwrap(), serde_json::to_value(&b.cost).unwrap(), "{file}");
    }
}

/// iiwa14 from a non-singular pose: a 3-level hierarchy with every task and segment kind.
const IIWA_HIERARCHY: &str = r#"
robot = "iiwa14"
duration = 3.0
initial_q = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0]
[plant]
friction = "none"
initial_torque = "gravity"
[sensors]
quantization = 0.0
[controller]
kind = "himpc"

[[tasks]]
name = "tcp"
kind = "position"
frame = "tcp"
level = 1
segments = [
  { kind = "move", by = [0.0, 0.05, -0.03], duration = 1.0 },
  { kind = "arc", centre_offset = [-0.04, 0.0, 0.0], turns = 0.5, duration = 1.0 },
  { kind = "waypoints", times = [0.5, 1.0], points = [[0.01, 0.0, 0.0], [0.0, 0.0, 0.0]], relative = true, profile = "quintic" },
]

[[tasks]]
name = "tool"
kind = "pointing"
frame = "tcp"
axis = [0.0, 0.0, 1.0]
level = 2
weight = 2.0
reference = { kind = "hold" }

[[tasks]]
name = "posture"
kind = "joint"
joints = ["joint1", 6]
level = 3
kp = 20.0
kv = 4.0
reference = { kind = "sinusoid", amplitude = [0.1, 0.1], period = 2.0 }
"#;

#[test]
fn a_three_level_hierarchy_with_every_segment_kind_runs_on_iiwa14() {
    let (s, log) = run_text(IIWA_HIERARCHY, &[], "iiwa-hierarchy");
    assert_eq!(s.status, "ok", "{:?}", s.warnings);
    for c in [
        "tcp.x_ref",
        "tcp.y_ref",
        "tcp.z_ref",
        "tool.b1_ref",
        "tool.b2_ref",
        "posture.q0_ref",
        "posture.q6_ref",
    ] {
        assert!(log.column(c).is_some(), "no column {c}");
    }
    // The TCP moved by (0, 0.05, −0.03) in the first second, then half a turn about a centre
    // 0.04 m towards −x: its target ends 0.08 m along −x from there, and returns by the waypoints.
    let t = log.column("t").unwrap();
    let y = log.column("tcp.y_ref").unwrap();
    let x = log.column("tcp.x_ref").unwrap();
    let k1 = t.iter().position(|&v| v >= 1.0).unwrap();
    let k2 = t.iter().position(|&v| v >= 2.0).unwrap();
    assert!((y[k1] - y[0] - 0.05).abs() < 1e-12);
    assert!((x[k2] - x[k1] + 0.08).abs() < 1e-9, "{} {}", x[k2], x[k1]);
    // The pointing target is the start direction: coordinates 0 throughout.
    assert!(log.column("tool.b1_ref").unwrap().iter().all(|v| v.abs() < 1e-12));
    // Every task is tracked (TCP in m, pointing coordinates, posture in rad); measured 4.0e-4 /
    // 2.3e-3 / 3.4e-4, 4.2e-3 / 9.0e-3 and 2.0e-3 / 8.0e-4 rad, no warning.
    let bounds = [1e-3, 5e-3, 1e-3, 1e-2, 2e-2, 5e-3, 2e-3];
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    for (i, (rms, b)) in s.rms.iter().zip(bounds).enumerate() {
        assert!(*rms < b, "task coordinate {i}: RMS {rms} (bound {b})");
    }
}

#[test]
fn pose_orientation_moves_and_set_points_build_for_every_task_controller() {
    let text = r#"
robot = "iiwa14"
duration = 1.0
initial_q = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0]
[plant]
friction = "none"
initial_torque = "gravity"
[sensors]
quantization = 0.0
[controller]
kind = "osf"
[[tasks]]
name = "hand"
kind = "pose"
frame = "tcp"
level = 1
segments = [{ kind = "move", by = [0.0, 0.0, 0.02, 0.0, 0.0, 0.1], duration = 0.5 }, { kind = "hold" }]
[[tasks]]
name = "q4"
kind = "joint"
joints = [3]
level = 2
reference = { kind = "set_point", by = [0.0] }
"#;
    for kind in ["osf", "tdeosf", "hqp", "hiqp", "himpc"] {
        let (s, log) = run_text(text, &[&format!("controller.kind={kind}")], &format!("pose-{kind}"));
        assert!(
            log.column("hand_position.z_ref").is_some() && log.column("hand_orientation.oz_ref").is_some()
        );
        assert_ne!(s.status, "failed", "{kind}");
    }
}

#[test]
fn bad_task_entries_name_the_task_the_key_and_the_value() {
    let base = r#"
robot = "planar3"
duration = 2.0
initial_q = [0.0, 1.5707963267948966, -1.5707963267948966]
[controller]
kind = "himpc"
"#;
    let with = |tasks: &str| format!("{base}{tasks}");
    let one = |body: &str| with(&format!("[[tasks]]\nname = \"ee\"\nlevel = 1\n{body}\n"));
    let cases: [(String, &[&str]); 12] = [
        (one("kind = \"position\"\nframe = \"ee\"\naxes = [\"x\", \"w\"]"), &["tasks[0].axes", "\"w\""]),
        (one("kind = \"position\"\nframe = \"nope\""), &["tasks[0].frame", "nope"]),
        (one("kind = \"spiral\"\nframe = \"ee\""), &["tasks[0].kind", "spiral"]),
        (one("kind = \"joint\"\njoints = [\"elbow_x\"]"), &["tasks[0].joints", "elbow_x", "j1, j2, j3"]),
        (
            one("kind = \"position\"\nframe = \"ee\"\naxes = [\"x\", \"y\"]\nreference = { kind = \"move\", to = [2.0, 0.0, 0.0], duration = 1.0 }"),
            &["tasks.ee", "t = 0.320 s", "beyond the arm's reach"],
        ),
        (
            one("kind = \"joint\"\njoints = [1]\nreference = { kind = \"move\", to = [3.0], duration = 1.0 }"),
            &["tasks.ee", "j2", "t = ", "limits"],
        ),
        (
            one("kind = \"position\"\nframe = \"ee\"\nreference = { kind = \"move\", to = [0.5, 0.3, 0.0], by = [0.0, 0.0, 0.0], duration = 1.0 }"),
            &["segments[0]", "exactly one of `to`"],
        ),
        (
            one("kind = \"position\"\nframe = \"ee\"\nsegments = [{ kind = \"sinusoid\", amplitude = [0.01, 0.0, 0.0], period = 1.0 }, { kind = \"hold\" }]"),
            &["tasks.ee.segments[1]", "to the end of the run"],
        ),
        (one("kind = \"orientation\"\nframe = \"ee\"\nreference = { kind = \"arc\", centre_offset = [0.1, 0.0, 0.0], duration = 1.0 }"), &["segments[0].kind", "only for position tasks"]),
        (one("kind = \"position\"\nframe = \"ee\"\nweight = 2.0").replace("himpc", "osf"), &["tasks.weight", "osf", "himpc and hiqp"]),
        (one("kind = \"position\"\nframe = \"ee\"\nreference = { kind = \"hold\" }").replace("initial_q", "# initial_q"), &["initial_q", "[[tasks]]"]),
        (format!("{}\n[reference]\nkind = \"rt1\"\n", one("kind = \"position\"\nframe = \"ee\"")), &["reference", "not both"]),
    ];
    for (text, needles) in cases.iter() {
        let e = err_text(text);
        for n in *needles {
            assert!(e.contains(n), "expected `{n}` in: {e}");
        }
    }
}

/// iiwa14: level 1 the TCP moved 0.1 m down with a floor 4.9 cm below its start (an inequality
/// task of level 1), level 2 its orientation, level 3 a posture sinusoid of ±0.3 rad on joint 1
/// with joint 1 bounded above at 0.1 rad (an inequality task of level 3).
const BOUNDED: &str = r#"
robot = "iiwa14"
duration = 3.0
initial_q = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0]
[plant]
friction = "none"
initial_torque = "gravity"
[sensors]
quantization = 0.0
[controller]
kind = "himpc"

[[tasks]]
name = "floor"
kind = "position"
frame = "tcp"
axes = ["z"]
level = 1
lower = [0.52]

[[tasks]]
name = "tcp"
kind = "position"
frame = "tcp"
level = 1
reference = { kind = "move", by = [0.0, 0.0, -0.1], duration = 1.5 }

[[tasks]]
name = "tcp_rot"
kind = "orientation"
frame = "tcp"
level = 2

[[tasks]]
name = "q1max"
kind = "joint"
joints = [0]
level = 3
upper = [0.1]

[[tasks]]
name = "posture"
kind = "joint"
joints = [0]
level = 3
reference = { kind = "sinusoid", amplitude = [0.3], period = 3.0 }
"#;

#[test]
fn inequality_tasks_hold_their_bounds_in_himpc_hiqp_and_hqp() {
    let column_extreme = |log: &RunLog, c: &str, max: bool| {
        let v = log.column(c).unwrap().iter().copied();
        if max {
            v.fold(f64::NEG_INFINITY, f64::max)
        } else {
            v.fold(f64::INFINITY, f64::min)
        }
    };
    for kind in ["himpc", "hiqp", "hqp"] {
        // 2 s: both targets cross their bounds by then (the TCP at 0.73 s, joint 1 at 0.6 s).
        let (s, log) = run_text(
            BOUNDED,
            &[&format!("controller.kind={kind}"), "duration=2.0"],
            &format!("bounded-{kind}"),
        );
        // Measured: min z 0.52055 / 0.52056 / 0.51978 m, max q1 0.09998 / 0.10001 / 0.10005 rad.
        let (z, q1) = (column_extreme(&log, "tcp.z", false), column_extreme(&log, "q0", true));
        assert!(z > 0.52 - 5e-4, "{kind}: TCP z down to {z}");
        assert!(q1 < 0.1 + 5e-4, "{kind}: q1 up to {q1}");
        if kind != "hqp" {
            // HQP has no joint velocity limits; the MPCs end ok, the conflicts named.
            assert_eq!(s.status, "ok", "{kind}: {:?}", s.warnings);
        }
    }
    // Without the bounds the targets take the arm through both.
    let free =
        BOUNDED.replace("lower = [0.52]", "lower = [-10.0]").replace("upper = [0.1]", "upper = [10.0]");
    let (_, log) = run_text(&free, &["duration=2.0"], "unbounded");
    assert!(column_extreme(&log, "tcp.z", false) < 0.48 && column_extreme(&log, "q0", true) > 0.29);
}

#[test]
fn bad_inequality_tasks_are_named() {
    let with = |extra: &str, kind: &str| {
        BOUNDED
            .replace("kind = \"himpc\"", &format!("kind = \"{kind}\""))
            .replace("lower = [0.52]", &format!("lower = [0.52]\n{extra}"))
    };
    let only_bounds = BOUNDED.split("[[tasks]]").next().unwrap().to_string()
        + "[[tasks]]\nname = \"floor\"\nkind = \"position\"\nframe = \"tcp\"\naxes = [\"z\"]\nlevel = 1\nlower = [0.52]\n";
    let cases: [(String, &[&str]); 6] = [
        (only_bounds, &["tasks", "floor", "at least one task with a target"]),
        (with("", "osf"), &["tasks.floor", "osf takes no inequality tasks"]),
        (with("lookahead = -1.0", "himpc"), &["lookahead", "-1"]),
        (with("kp = 10.0", "himpc"), &["tasks[0].kp", "no target or gains"]),
        (with("upper = [0.4]", "himpc"), &["lower", "[0.52, 0.4]"]),
        (
            BOUNDED.replace(
                "axes = [\"z\"]\nlevel = 1\nlower = [0.52]",
                "axes = [\"z\"]\nlevel = 1\nlower = [0.52, 0.1]",
            ),
            &["tasks[0].lower", "one value per coordinate (1)"],
        ),
    ];
    for (text, needles) in cases.iter() {
        let e = err_text(text);
        for n in *needles {
            assert!(e.contains(n), "expected `{n}` in: {e}");
        }
    }
}

#[test]
fn a_run_states_what_its_urdf_was_accepted_with() {
    let text = r#"
robot = "../../crates/model/tests/data/example-robot-data/allegro_right.urdf"
duration = 0.05
initial_q = [0.0, 0.3, 0.3, 0.3, 0.0, 0.3, 0.3, 0.3, 0.0, 0.3, 0.3, 0.3, 0.5, 0.3, 0.3, 0.3]
[plant]
friction = "none"
[sensors]
quantization = 0.0
[reference]
kind = "set_point"
q = [0.0, 0.3, 0.3, 0.3, 0.0, 0.3, 0.3, 0.3, 0.0, 0.3, 0.3, 0.3, 0.5, 0.3, 0.3, 0.3]
[controller]
kind = "pd"
kp = 1.0
kd = 0.1
"#;
    let (s, _) = run_text(text, &[], "allegro-warnings");
    assert!(
        s.model_warnings.iter().any(|w| w.contains("link_3.0") && w.contains("triangle inequality")),
        "{:?}",
        s.model_warnings
    );
}

#[test]
fn the_example_hierarchies_run_clean_with_the_suggested_m_bar() {
    // The Panda and UR5 HIMPC examples without their M̄: the run takes `tdectl tde`'s suggestion
    // (sampled along the hierarchy's kinematic path), says so, and stays ok with no warning.
    for robot in ["panda", "ur5"] {
        let dir = root().join(format!("scenarios/{robot}"));
        let text = std::fs::read_to_string(dir.join("himpc-tasks.toml")).unwrap();
        let text: String =
            text.lines().filter(|l| !l.starts_with("m_bar =")).map(|l| format!("{l}\n")).collect();
        // The first 3 s (the TCP circle's start-up and most of a turn) keep the test short.
        let scenario = parse_scenario(&text, &["duration=3".to_string()], "himpc-tasks.toml").unwrap();
        let loaded = LoadedScenario { scenario, name: format!("{robot}-suggested"), base_dir: dir };
        let s = run_scenario_unwritten(&loaded).unwrap();
        let m = s.m_bar_suggested.as_ref().expect("the suggestion is stated");
        assert!(
            m.condition.eigenvalue_min > 0.05 && m.condition.eigenvalue_max < 1.95,
            "{robot}: {:?}",
            m.condition
        );
        assert_eq!(s.status, "ok", "{robot}");
        assert!(s.warnings.is_empty(), "{robot}: {:?}", s.warnings);
    }
}
