//! The report's parts and its writers: a section per experiment, its tables of rows with a
//! verdict and a reason, the number formats the tables share, the health table every section
//! ends with, and the Markdown and HTML pages.

// Report lines are written with their newline in the format string, like the HTML they build.
#![allow(clippy::write_with_newline)]

use crate::batch::{Done, Job};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write as _;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Verdict {
    Agrees,
    Differs,
    Failed,
    /// A row of measurements with nothing to compare against.
    Data,
}

impl Verdict {
    pub(super) fn word(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "differs",
            Verdict::Failed => "failed",
            Verdict::Data => "data",
        }
    }
}

#[derive(Debug, Serialize)]
pub(super) struct Row {
    pub(super) cells: Vec<String>,
    pub(super) verdict: Verdict,
    pub(super) reason: String,
}

#[derive(Debug, Serialize)]
pub(super) struct Table {
    pub(super) caption: String,
    pub(super) header: Vec<String>,
    pub(super) rows: Vec<Row>,
}

#[derive(Debug, Serialize)]
pub(super) struct Section {
    pub(super) id: String,
    pub(super) title: String,
    pub(super) source: String,
    pub(super) claim: Option<String>,
    pub(super) tables: Vec<Table>,
    pub(super) figures: Vec<(String, String)>,
    pub(super) failed_runs: Vec<String>,
}

impl Row {
    /// A row compared with the dissertation: agrees when `ok`, otherwise differs with the reason
    /// `why` gives (the data file's analysis).
    pub(super) fn judged(cells: Vec<String>, ok: bool, why: impl FnOnce() -> String) -> Row {
        if ok {
            Row { cells, verdict: Verdict::Agrees, reason: String::new() }
        } else {
            Row { cells, verdict: Verdict::Differs, reason: why() }
        }
    }

    /// A row of measurements with nothing to compare against.
    pub(super) fn data(cells: Vec<String>, reason: impl Into<String>) -> Row {
        Row { cells, verdict: Verdict::Data, reason: reason.into() }
    }
}

/// A number for a table: three decimals in [10⁻², 10⁴), otherwise in scientific notation.
pub(super) fn e(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// Radians in 10⁻² deg, the unit of the dissertation's tables.
pub(super) fn d2(x: f64) -> f64 {
    x.to_degrees() * 100.0
}

/// Within a factor 2 of the dissertation's value (both positive).
pub(super) fn ratio_ok(sim: f64, diss: f64) -> bool {
    sim > 0.0 && diss > 0.0 && (0.5..=2.0).contains(&(sim / diss))
}

/// A row that could not be evaluated: a run it needs gave no summary (`why`).
pub(super) fn failed_row(cells: Vec<String>, why: String) -> Row {
    Row { cells, verdict: Verdict::Failed, reason: why }
}

/// The health of an experiment's runs: every run whose status is not ok or that has warnings
/// (docs/scenarios.md, `[health]`), so that a number in the tables above is never read without
/// knowing that its run misbehaved.
pub(super) fn health_table(jobs: &[Job], done: &HashMap<String, Done>) -> Table {
    let mut rows = Vec::new();
    let mut healthy = 0;
    for j in jobs {
        let Some(s) = done.get(&j.name).and_then(|d| d.summary.as_ref()) else { continue };
        if s.status == "ok" && s.warnings.is_empty() {
            healthy += 1;
            continue;
        }
        let mut status = s.status.clone();
        if let Some(d) = s.status_detail.as_ref().filter(|_| s.status == "limits_violated") {
            status = format!("{status}: {d}");
        }
        let warnings: Vec<String> = s.warnings.iter().map(|w| format!("{}: {}", w.code, w.message)).collect();
        rows.push(Row {
            cells: vec![j.name.clone(), status, warnings.join("; ")],
            verdict: Verdict::Data,
            reason: String::new(),
        });
    }
    let rest = match (rows.is_empty(), healthy) {
        (_, 0) => None,
        (true, 1) => Some("the run".to_string()),
        (true, k) => Some(format!("all {k} runs")),
        (false, 1) => Some("1 other run".to_string()),
        (false, k) => Some(format!("{k} other runs")),
    };
    if let Some(rest) = rest {
        rows.push(Row {
            cells: vec![rest, "ok".into(), "none".into()],
            verdict: Verdict::Data,
            reason: String::new(),
        });
    }
    Table {
        caption: "Health of this experiment's runs: status other than ok, and warnings (thresholds in docs/scenarios.md, [health]).".into(),
        header: vec!["run".into(), "status".into(), "warnings".into()],
        rows,
    }
}

/// `Option::is_none_or` for the MSRV.
pub(super) trait NoneOr<T> {
    fn is_none_or_compat(&self, f: impl FnOnce(&T) -> bool) -> bool;
}

impl<T> NoneOr<T> for Option<&T> {
    fn is_none_or_compat(&self, f: impl FnOnce(&T) -> bool) -> bool {
        match self {
            None => true,
            Some(x) => f(x),
        }
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

pub(super) fn write_md(sections: &[Section], quick: bool, stats: &str) -> String {
    let mut m = String::from("# tdectl: the dissertation's experiments in simulation\n\n");
    if quick {
        m += "> **Quick mode**: every run shortened to 2 s (a smoke test). The numbers below are not the reproduction.\n\n";
    }
    m += &format!("{stats}\n\nEvery number here comes from this run of `tdectl reproduce`; the dissertation's from `data/dissertation.toml`. The analysis of every difference is in docs/results-ch2.md, docs/results-ch3.md and docs/results-ch4.md.\n\n");
    for s in sections {
        let _ = write!(m, "## {} — {} ({})\n\n", s.id, s.title, s.source);
        if quick {
            m += "> Quick mode: 2 s runs.\n\n";
        }
        if let Some(c) = &s.claim {
            let _ = write!(m, "*Dissertation:* {c}\n\n");
        }
        for t in &s.tables {
            let _ = write!(
                m,
                "{}\n\n| {} | verdict |\n|{}---|\n",
                t.caption,
                t.header.join(" | "),
                "---|".repeat(t.header.len())
            );
            for r in &t.rows {
                let mut cells = r.cells.clone();
                cells.resize(t.header.len(), String::new());
                let v = if r.reason.is_empty() {
                    r.verdict.word().to_string()
                } else {
                    format!("{} — {}", r.verdict.word(), r.reason)
                };
                let _ = writeln!(m, "| {} | {} |", cells.join(" | "), v);
            }
            m += "\n";
        }
        for (f, cap) in &s.figures {
            let _ = write!(m, "![{cap}]({f})\n\n");
        }
        for f in &s.failed_runs {
            let _ = writeln!(m, "- failed: {f}");
        }
        m += "\n";
    }
    m
}

pub(super) fn write_html(sections: &[Section], quick: bool, stats: &str, prefix: &str) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>tdectl reproduction</title>\n<style>\
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.9em}th,td{border:1px solid #ccc;padding:4px 8px;vertical-align:top}\
th{background:#f3f3f3}.agrees{background:#e6f4ea}.data{color:#666}.differs{background:#fff4e5}.failed{background:#fde8e8}\
.quick{background:#fde8e8;padding:0.5em 1em;border-left:4px solid #c00}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}\
caption{caption-side:top;text-align:left;padding:0.3em 0;color:#444}nav a{margin-right:0.8em}</style></head><body>\n",
    );
    h += "<h1>tdectl: the dissertation's experiments in simulation</h1>\n";
    if quick {
        h += "<p class=\"quick\"><b>Quick mode</b>: every run shortened to 2 s (a smoke test). The numbers below are not the reproduction.</p>\n";
    }
    let _ = write!(h, "<p>{}</p><p>Every number here comes from this run of <code>tdectl reproduce</code>; the dissertation's from <code>data/dissertation.toml</code>. The analysis of every difference is in docs/results-ch2.md, docs/results-ch3.md and docs/results-ch4.md.</p>\n<nav>", html_escape(stats));
    for s in sections {
        let _ = write!(h, "<a href=\"{prefix}{0}.html\">{0}</a>", s.id);
    }
    h += "</nav>\n";
    for s in sections {
        let _ = write!(
            h,
            "<h2 id=\"{}\">{} — {} <small>({})</small></h2>\n",
            s.id,
            s.id,
            html_escape(&s.title),
            html_escape(&s.source)
        );
        if quick {
            h += "<p class=\"quick\">Quick mode: 2 s runs.</p>\n";
        }
        if let Some(c) = &s.claim {
            let _ = write!(h, "<p><i>Dissertation:</i> {}</p>\n", html_escape(c));
        }
        for t in &s.tables {
            let _ = write!(h, "<table><caption>{}</caption><tr>", html_escape(&t.caption));
            for c in &t.header {
                let _ = write!(h, "<th>{}</th>", html_escape(c));
            }
            h += "<th>verdict</th></tr>\n";
            for r in &t.rows {
                h += "<tr>";
                for i in 0..t.header.len() {
                    let _ = write!(h, "<td>{}</td>", html_escape(r.cells.get(i).map_or("", |s| s.as_str())));
                }
                let _ = write!(
                    h,
                    "<td class=\"{}\"><b>{}</b>{}</td></tr>\n",
                    r.verdict.word(),
                    r.verdict.word(),
                    if r.reason.is_empty() {
                        String::new()
                    } else {
                        format!(" — {}", html_escape(&r.reason))
                    }
                );
            }
            h += "</table>\n";
        }
        for (f, cap) in &s.figures {
            let _ = write!(
                h,
                "<figure><img src=\"{}{f}\" alt=\"{1}\"><figcaption>{1}</figcaption></figure>\n",
                if prefix.is_empty() { "../" } else { "" },
                html_escape(cap)
            );
        }
        for f in &s.failed_runs {
            let _ = write!(h, "<p class=\"failed\">failed: {}</p>\n", html_escape(f));
        }
    }
    h += "</body></html>\n";
    h
}
