//! `tdectl reproduce --quick`: the whole report is written (index.html, index.md, results.json,
//! a page and figures per experiment, the docs it links to), the index opens with the headline
//! claims, every verdict is a word of the one vocabulary, every judged row states its rule, and
//! every link of every page resolves to a file of the report (and its anchor); bad input stops
//! before any run.

use crate::common::{assert_bad_input, tdectl};
use serde_json::Value;
use std::path::Path;

/// The verdicts of results.json: the claims' and the judged rows' words.
const JUDGING: [&str; 3] = ["holds", "holds_partly", "does_not_hold_here"];

/// Every `attr="…"` value of an HTML page.
fn attributes<'a>(html: &'a str, attr: &str) -> Vec<&'a str> {
    let key = format!("{attr}=\"");
    html.match_indices(&key)
        .filter_map(|(i, _)| {
            let rest = &html[i + key.len()..];
            rest.find('"').map(|end| &rest[..end])
        })
        .collect()
}

/// Every link target `](…)` of a Markdown text.
fn md_targets(md: &str) -> Vec<&str> {
    md.match_indices("](")
        .filter_map(|(i, _)| {
            let rest = &md[i + 2..];
            rest.find(')').map(|end| &rest[..end])
        })
        .collect()
}

/// `target` (a relative link of the page `page`) names an existing file of the report, and its
/// `#anchor`, if any, an `id` in the HTML file (or, for a Markdown file, its HTML rendering or an
/// `<a id>` of the Markdown).
fn assert_resolves(report: &Path, page: &Path, target: &str) {
    assert!(
        !target.contains("://") && !target.starts_with('/'),
        "{}: {target} leaves the report",
        page.display()
    );
    let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
    let path = if file.is_empty() { page.to_path_buf() } else { page.parent().unwrap().join(file) };
    let path = std::fs::canonicalize(&path)
        .unwrap_or_else(|_| panic!("{}: {target} → {} does not exist", page.display(), path.display()));
    assert!(
        path.starts_with(std::fs::canonicalize(report).unwrap()),
        "{}: {target} leaves the report",
        page.display()
    );
    if anchor.is_empty() {
        return;
    }
    let ids = |p: &Path| std::fs::read_to_string(p).map(|t| attributes(&t, "id").contains(&anchor));
    let found = if path.extension().is_some_and(|e| e == "md") {
        ids(&path).unwrap_or(false) || ids(&path.with_extension("html")).unwrap_or(false)
    } else {
        ids(&path).unwrap()
    };
    assert!(found, "{}: {target}: no id {anchor} in {}", page.display(), path.display());
}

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
    assert_eq!(exps.len(), 16);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(html.contains("Quick mode") && md.contains("Quick mode"), "quick mode said on the pages");
    for e in exps {
        let id = e["id"].as_str().unwrap();
        assert!(md.contains(&format!("## {id}")), "{id} in index.md");
        let page = std::fs::read_to_string(out.join(format!("experiments/{id}.html"))).unwrap();
        assert!(page.contains("Quick mode"), "{id}: quick mode on its page");
        let tables = e["tables"].as_array().unwrap();
        // Every experiment of the dissertation is judged; `hardware` (ours) only measures.
        if id == "hardware" {
            assert!(tables.iter().all(|t| t["judged"] == false), "hardware judges nothing");
            let rows = |key: &str| {
                tables.iter().find(|t| t["key"] == key).map_or(0, |t| t["rows"].as_array().unwrap().len())
            };
            assert_eq!(
                (rows("runs"), rows("orderings")),
                (14, 6),
                "hardware: a row per base run and per group"
            );
            assert!(md.contains("IMPC keeps its position limit"), "hardware: Scenario 3's limit row");
        } else if id == "beyond" {
            // Ours too: each extension beside the literal method, measured.
            assert!(tables.iter().all(|t| t["judged"] == false), "beyond judges nothing");
            let rows =
                tables.iter().find(|t| t["key"] == "runs").map_or(0, |t| t["rows"].as_array().unwrap().len());
            assert_eq!(rows, 11, "beyond: a row per run");
            assert!(md.contains("IMPC + terminal cost (ours)"), "beyond: labelled ours");
        } else {
            assert!(tables.iter().any(|t| t["judged"] == true), "{id} has a judged table");
        }
        for t in tables {
            for r in t["rows"].as_array().unwrap() {
                let v = r["verdict"].as_str().unwrap();
                let what = format!("{id}/{}: {} ({})", t["key"], r["cells"][0], r["finding"]);
                assert!(JUDGING.contains(&v) || v == "measured", "{what}: verdict {v}");
                if JUDGING.contains(&v) {
                    assert!(t["judged"] == true, "{what}: a verdict in a table of measurements");
                    assert!(!r["rule"].as_str().unwrap().is_empty(), "{what}: the rule is stated on the row");
                    assert!(!r["finding"].as_str().unwrap().is_empty(), "{what}: what the check found");
                }
                if v != "holds" && v != "measured" {
                    assert!(
                        !r["reason"].as_str().unwrap().is_empty(),
                        "{what}: a row that does not hold says why"
                    );
                }
            }
        }
        if id != "hardware" && id != "beyond" {
            assert!(page.contains("<th>rule</th><th>verdict</th>"), "{id}: rule and verdict columns");
        }
        assert!(!page.contains(">agrees<") && !page.contains(">differs<"), "{id}: the old vocabulary");
        for f in e["figures"].as_array().unwrap() {
            assert!(out.join(f[0].as_str().unwrap()).is_file(), "{id}: {f}");
        }
    }
    // The index opens with the headline claims, each with a verdict of the vocabulary computed
    // from rows, a reason, and links to its experiments and the analysis.
    let claims = results["claims"].as_array().unwrap();
    assert!(claims.len() >= 12, "{} headline claims", claims.len());
    let first_section = html.find("<h2 id=\"ch2-table2.1\"").expect("the first experiment");
    let what_holds = html.find("<h2 id=\"what-holds\"").expect("the claims section");
    assert!(what_holds < first_section, "the claims come first");
    assert!(md.find("## What holds") < md.find("## ch2-table2.1"), "the claims come first in index.md");
    for c in claims {
        let (claim, verdict) = (c["claim"].as_str().unwrap(), c["verdict"].as_str().unwrap());
        assert!(JUDGING.contains(&verdict), "{claim}: verdict {verdict}");
        assert!(!c["reason"].as_str().unwrap().is_empty(), "{claim}: a reason");
        let id = c["id"].as_str().unwrap();
        let row =
            &html[html.find(&format!("<tr id=\"{id}\">")).unwrap_or_else(|| panic!("{id} in index.html"))..];
        let row = &row[..row.find("</tr>").unwrap()];
        assert!(row.contains(&format!("<b>{}</b>", verdict.replace('_', " "))), "{id}: {verdict} shown");
        assert!(
            row.contains("analysis</a>") && row.contains("href=\"docs/results-ch"),
            "{id}: links to the analysis"
        );
        for x in c["experiments"].as_array().unwrap() {
            assert!(row.contains(&format!("href=\"#{}\"", x.as_str().unwrap())), "{id}: links to {x}");
        }
        assert!(md.contains(&format!("<a id=\"{id}\"></a>{claim}")), "{id} in index.md");
    }
    for want in [
        "AISMC tracks better than",
        "IMPC tracks better than TDC and TSMC",
        "IMPC's cost (3.63)",
        "IMPC never exceeds its torque limit",
        "HIMPC keeps the hierarchy on the planar arm",
        "On the 7-DoF iiwa14",
        "Only HIMPC has all five properties",
    ] {
        assert!(claims.iter().any(|c| c["claim"].as_str().unwrap().starts_with(want)), "claim {want}");
    }
    // Every link and image of every page resolves inside the report, anchors included.
    let mut pages: Vec<std::path::PathBuf> = vec![out.join("index.html")];
    for dir in ["experiments", "docs"] {
        for f in std::fs::read_dir(out.join(dir)).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "html") {
                pages.push(p);
            }
        }
    }
    assert!(pages.iter().any(|p| p.ends_with("docs/results-ch3.html")), "the analysis is carried");
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for target in attributes(&text, "href").into_iter().chain(attributes(&text, "src")) {
            assert_resolves(&out, page, target);
        }
    }
    for target in md_targets(&md) {
        assert_resolves(&out, &out.join("index.md"), target);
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
