//! `tdectl reproduce --quick`: the whole report is written (index.html, index.md, results.json,
//! a page and figures per experiment), every experiment is there with tables whose rows carry a
//! verdict and numbers from the run; bad input stops before any run.

use crate::common::{assert_bad_input, tdectl};
use serde_json::Value;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tdectl-repro-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn quick_reproduction_writes_a_complete_report() {
    let out = scratch("quick");
    let o = tdectl(&["reproduce", "--quick", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["quick"], true);
    let exps = results["experiments"].as_array().unwrap();
    assert_eq!(exps.len(), 14);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(html.contains("Quick mode") && md.contains("Quick mode"), "quick mode said on the pages");
    for e in exps {
        let id = e["id"].as_str().unwrap();
        assert!(md.contains(&format!("## {id}")), "{id} in index.md");
        let page = std::fs::read_to_string(out.join(format!("experiments/{id}.html"))).unwrap();
        assert!(page.contains("Quick mode"), "{id}: quick mode on its page");
        let tables = e["tables"].as_array().unwrap();
        assert!(!tables.is_empty(), "{id} has a table");
        for t in tables {
            for r in t["rows"].as_array().unwrap() {
                let v = r["verdict"].as_str().unwrap();
                assert!(["agrees", "differs", "data"].contains(&v), "{id}: verdict {v} ({})", r["reason"]);
            }
        }
        for f in e["figures"].as_array().unwrap() {
            assert!(out.join(f[0].as_str().unwrap()).is_file(), "{id}: {f}");
        }
    }
    // Every run's summary is in results.json with its directory.
    let runs = results["runs"].as_object().unwrap();
    assert!(runs.len() >= 60, "{} runs", runs.len());
    assert!(runs.values().all(|r| r.get("summary").is_some()));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_input_stops_before_any_run() {
    let out = scratch("bad");
    let o = out.to_str().unwrap();
    assert_bad_input(
        &["reproduce", "--quick", "--only", "ch9-nope", "--out", o],
        &["--only ch9-nope", "ch3-s1"],
    );
    assert_bad_input(&["reproduce", "--quick", "--jobs", "0", "--out", o], &["--jobs 0"]);
    assert!(!out.exists(), "nothing written for bad input");
    // An output path under a file cannot be created.
    let file = std::env::temp_dir().join(format!("tdectl-repro-{}-file", std::process::id()));
    std::fs::write(&file, b"x").unwrap();
    let under = file.join("report");
    assert_bad_input(
        &["reproduce", "--quick", "--only", "ch3-s1", "--out", under.to_str().unwrap()],
        &["--out"],
    );
    let _ = std::fs::remove_file(&file);
    let list = tdectl(&["reproduce", "--list"]);
    assert!(String::from_utf8_lossy(&list.stdout).contains("table4.4"));
}
