//! `tdectl drive` without a robot: bad input exits 2 naming the key before any connection, an
//! unreachable robot exits 1 and writes nothing, `--probe` says what it could not reach. The runs
//! on a robot are tested against franky-sim (python/tests/test_drive_franka.py).

use crate::common::{assert_bad_input, root, tdectl};
use std::net::TcpListener;

fn scenario(name: &str) -> String {
    root().join("scenarios").join(name).display().to_string()
}

/// An address where nothing listens: a port bound and released.
fn closed_port() -> String {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    format!("127.0.0.1:{}", l.local_addr().unwrap().port())
}

#[test]
fn a_scenario_a_franka_cannot_run_is_bad_input_before_connecting() {
    let host = closed_port();
    assert_bad_input(
        &["drive", &scenario("ch3/s1-impc.toml"), "--franka", &host],
        &["robot", "3 joints", "7"],
    );
    assert_bad_input(
        &["drive", &scenario("fr3/aismc-joint.toml"), "--franka", &host, "--set", "sample_time=0.002"],
        &["sample_time", "0.002", "1 kHz"],
    );
    assert_bad_input(
        &["drive", &scenario("fr3/aismc-joint.toml"), "--franka", &host, "--ramp-time=0"],
        &["option --ramp-time = 0", "positive"],
    );
}

#[test]
fn an_unreachable_robot_exits_1_and_writes_nothing() {
    let out = std::env::temp_dir().join(format!("tdectl-drive-cli-{}", std::process::id()));
    let o = tdectl(&[
        "drive",
        &scenario("fr3/aismc-joint.toml"),
        "--franka",
        &closed_port(),
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("robot: connecting to the robot at 127.0.0.1:"), "{err}");
    assert!(!out.exists(), "nothing written");
    let o = tdectl(&["drive", "--probe", "--franka", &closed_port()]);
    assert_eq!(o.status.code(), Some(1));
}
