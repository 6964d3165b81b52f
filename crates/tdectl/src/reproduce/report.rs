//! The report's parts and its writers: a section per experiment, its tables of rows each with a
//! verdict, the rule it follows and what the check found, the number formats the tables share, the
//! health table every section ends with, and the Markdown and HTML pages (the index opens with the
//! headline claims of `claims`).
//!
//! One vocabulary for every verdict of the report, rows and headline claims alike ([`VOCABULARY`]):
//! **holds**, **holds partly**, **does not hold here**; rows of measurements with nothing to compare
//! are **measured**, and a row whose run gave no result is **not evaluated**.

// Report lines are written with their newline in the format string, like the HTML they build.
#![allow(clippy::write_with_newline)]

use super::claims::ClaimResult;
use super::docs;
use crate::batch::{Done, Job};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write as _;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Verdict {
    /// Every check of the rule passes.
    Holds,
    /// Some pass and some do not, or the check passes only with a measured excess inside its
    /// band (e.g. the ranking is the dissertation's but a value is beyond its band; a limit is
    /// exceeded, slightly).
    HoldsPartly,
    /// The rule's check fails.
    DoesNotHoldHere,
    /// Measurements with nothing to compare against.
    Measured,
    /// A run the row needs gave no summary.
    NotEvaluated,
}

/// Every verdict word and what it means, as the index and docs/report.md state them.
pub(super) const VOCABULARY: [(Verdict, &str); 5] = [
    (Verdict::Holds, "every check of the row's rule passes (for a claim: every row it rests on holds)"),
    (
        Verdict::HoldsPartly,
        "some checks pass and some do not — e.g. the ranking is the dissertation's but a value lies outside its band (\"ranking agrees, value differs\"), a limit is exceeded inside its tolerance, a property holds with a measured excess (for a claim: its rows are mixed)",
    ),
    (Verdict::DoesNotHoldHere, "the rule's check fails in this simulation (for a claim: no row it rests on holds, even partly)"),
    (Verdict::Measured, "a measurement with nothing to compare against (not counted in any claim)"),
    (Verdict::NotEvaluated, "a run the row needs gave no result"),
];

impl Verdict {
    pub(super) fn word(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::HoldsPartly => "holds partly",
            Verdict::DoesNotHoldHere => "does not hold here",
            Verdict::Measured => "measured",
            Verdict::NotEvaluated => "not evaluated",
        }
    }

    /// The CSS class of its cell.
    fn class(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::HoldsPartly => "partly",
            Verdict::DoesNotHoldHere => "nothold",
            Verdict::Measured => "measured",
            Verdict::NotEvaluated => "noteval",
        }
    }

    /// Holds when `held` of `of` checks pass and that is all of them, does not hold when none
    /// does, holds partly in between.
    pub(super) fn of_count(held: usize, of: usize) -> Verdict {
        if held == of {
            Verdict::Holds
        } else if held == 0 {
            Verdict::DoesNotHoldHere
        } else {
            Verdict::HoldsPartly
        }
    }

    /// Whether it judges something (holds, holds partly or does not hold here).
    pub(super) fn judges(self) -> bool {
        matches!(self, Verdict::Holds | Verdict::HoldsPartly | Verdict::DoesNotHoldHere)
    }
}

#[derive(Debug, Serialize)]
pub(super) struct Row {
    pub(super) cells: Vec<String>,
    pub(super) verdict: Verdict,
    /// The rule the verdict follows, stated on the row.
    pub(super) rule: String,
    /// What the check found, computed: a short statement, then after "; " the details
    /// ("ranking agrees, value differs (IMPC outside ×2); values TDC ×0.57, …"). A headline claim
    /// quotes the short part.
    pub(super) finding: String,
    /// Why a row that does not fully hold differs: the data file's reason, pointing at the
    /// analysis (docs/results-ch*.md).
    pub(super) reason: String,
}

#[derive(Debug, Serialize)]
pub(super) struct Table {
    /// Its name within the section, by which a headline claim names the rows it rests on.
    pub(super) key: &'static str,
    pub(super) caption: String,
    pub(super) header: Vec<String>,
    pub(super) rows: Vec<Row>,
    /// How many leading cells name a row (in a claim's reason).
    pub(super) label_cells: usize,
    /// Whether the rows carry a rule and a verdict (the health table does not).
    pub(super) judged: bool,
}

/// Where the analysis of an experiment is: a doc of docs/ and the anchor of its heading.
#[derive(Clone, Debug, Serialize)]
pub(super) struct DocLink {
    pub(super) doc: String,
    pub(super) anchor: String,
    pub(super) heading: String,
}

impl DocLink {
    /// The link from a page `root` below the report's directory ("" or "../"), to the rendered
    /// copy in the report (`docs/<name>.html`) or, for Markdown, to the copy of the source.
    pub(super) fn href(&self, root: &str, markdown: bool) -> String {
        let file = if markdown { self.doc.clone() } else { docs::html_name(&self.doc) };
        if self.anchor.is_empty() {
            format!("{root}docs/{file}")
        } else {
            format!("{root}docs/{file}#{}", self.anchor)
        }
    }
}

#[derive(Debug, Serialize)]
pub(super) struct Section {
    pub(super) id: String,
    pub(super) title: String,
    pub(super) source: String,
    pub(super) claim: Option<String>,
    /// The analysis of this experiment (docs/results-ch*.md, the heading of its part).
    pub(super) analysis: Option<DocLink>,
    pub(super) tables: Vec<Table>,
    pub(super) figures: Vec<(String, String)>,
    pub(super) failed_runs: Vec<String>,
}

impl Table {
    /// An empty table whose rows are judged.
    pub(super) fn new(key: &'static str, caption: impl Into<String>, header: &[&str]) -> Table {
        Table {
            key,
            caption: caption.into(),
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: vec![],
            label_cells: 1,
            judged: true,
        }
    }

    /// What names `row` in a claim's reason: its leading cells.
    pub(super) fn row_label(&self, row: &Row) -> String {
        row.cells.iter().take(self.label_cells).cloned().collect::<Vec<_>>().join(" ")
    }
}

impl Row {
    /// A row judged by `rule` with `verdict` and what the check found; a row that does not fully
    /// hold carries the reason `why` gives (the data file's pointer to the analysis).
    pub(super) fn judged(
        cells: Vec<String>,
        verdict: Verdict,
        rule: impl Into<String>,
        finding: impl Into<String>,
        why: impl FnOnce() -> String,
    ) -> Row {
        let reason = if verdict == Verdict::Holds { String::new() } else { why() };
        Row { cells, verdict, rule: rule.into(), finding: finding.into(), reason }
    }

    /// A row of measurements with nothing to compare against, with a note.
    pub(super) fn measured(cells: Vec<String>, note: impl Into<String>) -> Row {
        Row {
            cells,
            verdict: Verdict::Measured,
            rule: String::new(),
            finding: note.into(),
            reason: String::new(),
        }
    }
}

/// A row that could not be evaluated: a run it needs gave no summary (`why`).
pub(super) fn failed_row(cells: Vec<String>, why: String) -> Row {
    Row { cells, verdict: Verdict::NotEvaluated, rule: String::new(), finding: why, reason: String::new() }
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

/// The band values are compared in: within a factor 2 of the dissertation's.
pub(super) const BAND: &str = "within ×2 of the dissertation's value";

/// Within a factor 2 of the dissertation's value (both positive).
pub(super) fn ratio_ok(sim: f64, diss: f64) -> bool {
    sim > 0.0 && diss > 0.0 && (0.5..=2.0).contains(&(sim / diss))
}

/// The named values against [`BAND`]: the names outside it ("" if none) and every ratio to the
/// dissertation's ("values TDC ×0.57, TSMC ×0.58, IMPC ×0.10 the dissertation's").
pub(super) fn band(names: &[&str], sim: &[f64], diss: &[f64]) -> (String, String) {
    let ratios: Vec<String> = names
        .iter()
        .zip(sim.iter().zip(diss))
        .map(|(n, (s, d))| if *d > 0.0 { format!("{n} ×{:.2}", s / d) } else { format!("{n} (no value)") })
        .collect();
    let outside: Vec<&str> = names
        .iter()
        .zip(sim.iter().zip(diss))
        .filter(|(_, (s, d))| !ratio_ok(**s, **d))
        .map(|(n, _)| *n)
        .collect();
    (outside.join(", "), format!("values {} the dissertation's", ratios.join(", ")))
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
        rows.push(Row::measured(vec![j.name.clone(), status, warnings.join("; ")], ""));
    }
    let rest = match (rows.is_empty(), healthy) {
        (_, 0) => None,
        (true, 1) => Some("the run".to_string()),
        (true, k) => Some(format!("all {k} runs")),
        (false, 1) => Some("1 other run".to_string()),
        (false, k) => Some(format!("{k} other runs")),
    };
    if let Some(rest) = rest {
        rows.push(Row::measured(vec![rest, "ok".into(), "none".into()], ""));
    }
    Table {
        key: "health",
        caption: "Health of this experiment's runs: status other than ok, and warnings (thresholds in docs/scenarios.md, [health]). These messages number joints from 0, as tdectl prints them: their joint 0 is the tables' joint 1.".into(),
        header: vec!["run".into(), "status".into(), "warnings".into()],
        rows,
        label_cells: 1,
        judged: false,
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Escaped text with every mention of a doc the report carries (`docs/results-ch3.md`) a link to
/// its rendered copy under `root`.
fn html_text(s: &str, root: &str) -> String {
    docs::link_mentions_html(&html_escape(s), &format!("{root}docs/"))
}

/// `code` spans of escaped text as `<code>`.
fn code_spans(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in s.split('`').enumerate() {
        if i % 2 == 1 {
            out += &format!("<code>{part}</code>");
        } else {
            out += part;
        }
    }
    out
}

/// A Markdown table cell: `|` escaped, line breaks flattened, doc mentions linked.
fn md_cell(s: &str) -> String {
    docs::link_mentions_md(&s.replace('|', "\\|").replace('\n', " "), "docs/")
}

/// A Markdown paragraph with its doc mentions linked.
fn md_text(s: &str) -> String {
    docs::link_mentions_md(s, "docs/")
}

/// "holds partly — finding. Why: reason" for a row's verdict cell (plain text).
fn verdict_text(r: &Row) -> (String, String) {
    let mut rest = String::new();
    if !r.finding.is_empty() {
        rest += &format!(" — {}", r.finding);
    }
    if !r.reason.is_empty() {
        rest += &format!(". Why: {}", r.reason);
    }
    (r.verdict.word().to_string(), rest)
}

const INTRO: &str = "Every number here comes from this run of `tdectl reproduce`; the dissertation's from `data/dissertation.toml` (in the repository). The analysis of every difference is in docs/results-ch2.md, docs/results-ch3.md and docs/results-ch4.md, copied into this report's `docs/` with the rest of docs/ as they were when this tdectl was built; docs/report.md says how to read the report.";

const CLAIMS_RULE: &str = "A claim's verdict is computed from the verdicts of the rows it rests on (the tables named beside it; measured rows aside): holds when every one holds, does not hold here when none holds even partly, holds partly otherwise. A claim that cites a table holds only if the table's values are also within their bands — a ranking that agrees beside values that differ makes it hold partly.";

pub(super) fn write_md(sections: &[Section], claims: &[ClaimResult], quick: bool, stats: &str) -> String {
    let mut m = String::from("# tdectl: the dissertation's experiments in simulation\n\n");
    if quick {
        m += "> **Quick mode**: every run shortened to 1 s (a smoke test). The numbers and verdicts below are not the reproduction.\n\n";
    }
    if !claims.is_empty() {
        m += "<a id=\"what-holds\"></a>\n\n## What holds: the dissertation's headline claims\n\n";
        m += &format!("{CLAIMS_RULE}\n\n| ch. | the dissertation's claim | verdict | why | rows, analysis |\n|---|---|---|---|---|\n");
        for c in claims {
            let evidence: Vec<String> = c.experiments.iter().map(|x| format!("[{x}](#{x})")).collect();
            let analysis = c
                .analysis
                .as_ref()
                .map(|a| format!(" · [analysis]({})", a.href("", true)))
                .unwrap_or_default();
            let _ = writeln!(
                m,
                "| {} | <a id=\"{}\"></a>{} ({}) | **{}** | {} | {}{} |",
                c.chapter,
                c.id,
                md_cell(&c.claim),
                md_cell(&c.source),
                c.verdict.word(),
                md_cell(&c.reason),
                evidence.join(", "),
                analysis
            );
        }
        m += "\n";
    }
    m += "Verdicts, one vocabulary for rows and claims:\n\n";
    for (v, meaning) in VOCABULARY {
        let _ = writeln!(m, "- **{}**: {meaning}", v.word());
    }
    m += &format!("\n{stats}\n\n{}\n\n", md_text(INTRO));
    for s in sections {
        let _ = write!(m, "<a id=\"{}\"></a>\n\n## {} — {} ({})\n\n", s.id, s.id, s.title, s.source);
        if quick {
            m += "> Quick mode: 1 s runs.\n\n";
        }
        if let Some(c) = &s.claim {
            let _ = write!(m, "*Dissertation:* {c}\n\n");
        }
        for c in claims.iter().filter(|c| c.experiments.contains(&s.id)) {
            let _ = write!(m, "*Headline claim:* [{}](#{}) — **{}**\n\n", c.claim, c.id, c.verdict.word());
        }
        if let Some(a) = &s.analysis {
            let _ = write!(m, "*Analysis:* [docs/{} — {}]({})\n\n", a.doc, a.heading, a.href("", true));
        }
        for t in &s.tables {
            let mut header = t.header.clone();
            if t.judged {
                header.extend(["rule".to_string(), "verdict".to_string()]);
            }
            let _ = write!(
                m,
                "{}\n\n| {} |\n|{}\n",
                md_text(&t.caption),
                header.iter().map(|h| md_cell(h)).collect::<Vec<_>>().join(" | "),
                "---|".repeat(header.len())
            );
            for r in &t.rows {
                let mut cells: Vec<String> = r.cells.iter().map(|c| md_cell(c)).collect();
                cells.resize(t.header.len(), String::new());
                if t.judged {
                    let (word, rest) = verdict_text(r);
                    cells.push(if r.rule.is_empty() { "—".into() } else { md_cell(&r.rule) });
                    cells.push(format!("**{word}**{}", md_cell(&rest)));
                }
                let _ = writeln!(m, "| {} |", cells.join(" | "));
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

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.9em}th,td{border:1px solid #ccc;padding:4px 8px;vertical-align:top}\
th{background:#f3f3f3}.holds{background:#e6f4ea}.partly{background:#fff4e5}.nothold{background:#fde2e1}.measured{color:#666}.noteval{background:#eee;color:#900}\
td.rule{color:#555;font-size:0.85em;min-width:10em;max-width:20em}\
.quick{background:#fde8e8;padding:0.5em 1em;border-left:4px solid #c00}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}\
caption{caption-side:top;text-align:left;padding:0.3em 0;color:#444}nav a{margin-right:0.8em}table.vocab td:first-child{font-weight:bold;white-space:nowrap}code{font-size:0.92em}";

/// Which page is written: the index (everything, the claims first) or one experiment's page
/// (under `experiments/`, so its links go one directory up).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Page<'a> {
    Index,
    Experiment(&'a str),
}

pub(super) fn write_html(
    sections: &[Section],
    claims: &[ClaimResult],
    quick: bool,
    stats: &str,
    page: Page,
) -> String {
    let root = if page == Page::Index { "" } else { "../" };
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>tdectl reproduction</title>\n<style>{STYLE}</style></head><body>\n"
    );
    h += "<h1>tdectl: the dissertation's experiments in simulation</h1>\n";
    if quick {
        h += "<p class=\"quick\"><b>Quick mode</b>: every run shortened to 1 s (a smoke test). The numbers and verdicts below are not the reproduction.</p>\n";
    }
    if page == Page::Index && !claims.is_empty() {
        h += "<h2 id=\"what-holds\">What holds: the dissertation's headline claims</h2>\n";
        let _ = write!(h, "<p>{}</p>\n", html_escape(CLAIMS_RULE));
        h += "<table class=\"claims\"><tr><th>ch.</th><th>the dissertation's claim</th><th>verdict</th><th>why</th><th>rows, analysis</th></tr>\n";
        for c in claims {
            let evidence: Vec<String> =
                c.experiments.iter().map(|x| format!("<a href=\"#{0}\">{0}</a>", html_escape(x))).collect();
            let analysis = c
                .analysis
                .as_ref()
                .map(|a| format!(" · <a href=\"{}\">analysis</a>", html_escape(&a.href(root, false))))
                .unwrap_or_default();
            let _ = write!(
                h,
                "<tr id=\"{}\"><td>{}</td><td>{} <small>({})</small></td><td class=\"{}\"><b>{}</b></td><td>{}</td><td>{}{}</td></tr>\n",
                c.id,
                c.chapter,
                html_escape(&c.claim),
                html_escape(&c.source),
                c.verdict.class(),
                c.verdict.word(),
                html_text(&c.reason, root),
                evidence.join(", "),
                analysis
            );
        }
        h += "</table>\n";
    }
    h += "<table class=\"vocab\"><caption>Verdicts: one vocabulary for rows and claims. Each row states its rule.</caption>\n";
    for (v, meaning) in VOCABULARY {
        let _ = write!(
            h,
            "<tr><td class=\"{}\">{}</td><td>{}</td></tr>\n",
            v.class(),
            v.word(),
            html_escape(meaning)
        );
    }
    h += "</table>\n";
    let _ = write!(h, "<p>{}</p><p>{}</p>\n<nav>", html_escape(stats), code_spans(&html_text(INTRO, root)));
    match page {
        Page::Index => {
            for s in sections {
                let _ = write!(h, "<a href=\"experiments/{0}.html\">{0}</a>", s.id);
            }
        }
        Page::Experiment(_) => {
            h += "<a href=\"../index.html\">all experiments</a><a href=\"../index.html#what-holds\">what holds</a>";
        }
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
            h += "<p class=\"quick\">Quick mode: 1 s runs.</p>\n";
        }
        if let Some(c) = &s.claim {
            let _ = write!(h, "<p><i>Dissertation:</i> {}</p>\n", html_escape(c));
        }
        for c in claims.iter().filter(|c| c.experiments.contains(&s.id)) {
            let _ = write!(
                h,
                "<p><i>Headline claim:</i> <a href=\"{root}index.html#{}\">{}</a> — <span class=\"{}\"><b>{}</b></span></p>\n",
                c.id,
                html_escape(&c.claim),
                c.verdict.class(),
                c.verdict.word()
            );
        }
        if let Some(a) = &s.analysis {
            let _ = write!(
                h,
                "<p><i>Analysis:</i> <a href=\"{}\">docs/{} — {}</a></p>\n",
                html_escape(&a.href(root, false)),
                html_escape(&a.doc),
                html_escape(&a.heading)
            );
        }
        for t in &s.tables {
            let _ = write!(h, "<table><caption>{}</caption><tr>", html_text(&t.caption, root));
            for c in &t.header {
                let _ = write!(h, "<th>{}</th>", html_escape(c));
            }
            if t.judged {
                h += "<th>rule</th><th>verdict</th>";
            }
            h += "</tr>\n";
            for r in &t.rows {
                h += "<tr>";
                for i in 0..t.header.len() {
                    let _ =
                        write!(h, "<td>{}</td>", html_text(r.cells.get(i).map_or("", |s| s.as_str()), root));
                }
                if t.judged {
                    let (word, rest) = verdict_text(r);
                    let _ = write!(
                        h,
                        "<td class=\"rule\">{}</td><td class=\"{}\"><b>{}</b>{}</td>",
                        if r.rule.is_empty() { "—".to_string() } else { html_text(&r.rule, root) },
                        r.verdict.class(),
                        word,
                        html_text(&rest, root)
                    );
                }
                h += "</tr>\n";
            }
            h += "</table>\n";
        }
        for (f, cap) in &s.figures {
            let _ = write!(
                h,
                "<figure><img src=\"{root}{f}\" alt=\"{0}\"><figcaption>{0}</figcaption></figure>\n",
                html_escape(cap)
            );
        }
        for f in &s.failed_runs {
            let _ = write!(h, "<p class=\"noteval\">failed: {}</p>\n", html_escape(f));
        }
    }
    h += "</body></html>\n";
    h
}
