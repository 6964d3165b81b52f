//! Scenario parser: arbitrary bytes (valid UTF-8 only) → `parse_scenario` without overrides; a
//! scenario that parses is also checked (`check_scenario`) with an empty temporary directory as
//! its base, so relative file references fail cleanly.
#![no_main]

use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use tdectl_experiments::{check_scenario, parse_scenario, LoadedScenario};

fn base_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("tdectl-fuzz-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create the temporary base directory");
        dir
    })
}

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    let Ok(scenario) = parse_scenario(text, &[], "fuzz.toml") else { return };
    // A robot path outside the base directory (absolute, or through `..`) could name any file on
    // the machine, /dev/zero included: parse-only for those.
    let robot = Path::new(&scenario.robot);
    if robot.is_absolute() || robot.components().any(|c| matches!(c, Component::ParentDir)) {
        return;
    }
    let loaded = LoadedScenario { scenario, name: "fuzz".into(), base_dir: base_dir().clone() };
    let _ = check_scenario(&loaded);
});
