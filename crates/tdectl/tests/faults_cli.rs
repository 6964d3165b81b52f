//! `tdectl faults --json`: every fault against every controller (3 s runs, watchdog holding):
//! no command is ever non-finite or beyond its limit, and every cell has an outcome.

use crate::common::tdectl;
use serde_json::Value;

#[test]
fn no_fault_makes_any_controller_command_an_unsafe_torque() {
    let out = std::env::temp_dir().join(format!("tdectl-faults-{}", std::process::id()));
    let o = tdectl(&["faults", "--json", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 12 * 11, "12 controllers × 11 faults");
    let mut ran = 0;
    for r in runs {
        let res = &r["result"];
        if res.is_null() {
            continue; // not applicable (a QP cap for a controller without QPs)
        }
        ran += 1;
        let who = format!("{} × {}", r["controller"], r["fault"]);
        assert!(res.get("error").is_none(), "{who}: {res}");
        assert_eq!(res["torque_finite"], true, "{who}");
        assert!(res["max_torque_ratio"].as_f64().unwrap() <= 1.0 + 1e-9, "{who}: {res}");
        let outcome = res["outcome"].as_str().unwrap();
        assert!(["recovered", "degraded", "stopped safely"].contains(&outcome), "{who}: {outcome}");
        if r["fault"] == "none" {
            assert_eq!(outcome, "recovered", "{who}: the baseline");
        }
        if r["fault"] == "nan_q" {
            assert_eq!(res["watchdog_periods"], 5, "{who}: the watchdog covered the 5 NaN periods");
        }
    }
    assert!(ran >= 120, "{ran}");
    let _ = std::fs::remove_dir_all(&out);
}
