//! `tdectl reproduce`: every experiment of the dissertation (the experiment table of docs/ARCHITECTURE.md) from the scenario
//! files, in parallel, into one report — `index.html`, `index.md`, `results.json`, figures and
//! the runs' directories. Every number in the report comes from this invocation's runs; the
//! dissertation's numbers come from `data/dissertation.toml` (quoted with their table or figure).
//!
//! Every verdict is one of one vocabulary (`report::VOCABULARY`): holds, holds partly, does not
//! hold here (measured and not evaluated for rows with nothing to judge). A row's verdict is
//! computed by the rule stated on the row; a row that does not fully hold carries the reason from
//! the data file (the analysis is in docs/results-ch*.md, carried into the report by `docs`). The
//! index opens with the dissertation's headline claims (`claims`), each with a verdict computed
//! from the rows it rests on.
//!
//! Each experiment is one entry of [`EXPERIMENTS`]: its id, title and place in the dissertation,
//! the function giving its runs and the one evaluating them into a section of the report. Those
//! functions live in one module per chapter (`ch2`, `ch3`, `ch4`); the report's parts and writers
//! in `report`. Adding an experiment is adding its two functions and its entry.

mod beyond;
mod ch2;
mod ch3;
mod ch4;
mod claims;
mod docs;
mod hardware;
mod report;

use crate::batch::{self, Done, Job};
use crate::compare::{overlay, Overlay};
use crate::dissertation::Data;
use crate::CliError;
use report::{health_table, write_html, write_md, DocLink, Page, Section, Verdict};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tdectl_experiments::Summary;

#[derive(clap::Args)]
pub struct Args {
    /// Report directory (index.html, index.md, results.json, img/, runs/): created, or replaced
    /// when the report is complete if it is a previous report; anything else there is refused.
    #[arg(long, default_value = "report")]
    out: PathBuf,
    /// Shortened runs (1 s each) for smoke tests; every page says so.
    #[arg(long)]
    quick: bool,
    /// Only these experiment ids (repeatable); see --list.
    #[arg(long = "only", value_name = "ID")]
    only: Vec<String>,
    /// Parallel runs (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// List the experiment ids and exit.
    #[arg(long)]
    list: bool,
}

/// One experiment of the report: its id (`--only`, the section's anchor), title and place in the
/// dissertation, its runs (given the overrides every run gets) and its evaluation.
struct Experiment {
    id: &'static str,
    title: &'static str,
    source: &'static str,
    /// Its analysis: a doc of docs/ and a phrase of the heading of its part there.
    analysis: (&'static str, &'static str),
    /// The runs it needs; a name shared with another experiment is run once.
    jobs: fn(&[String]) -> Vec<Job>,
    /// Its section of the report, from the runs of the batch.
    evaluate: fn(&Ctx) -> Section,
}

/// Every experiment, in the report's order.
const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        id: "ch2-table2.1",
        title: "IBS, AISMC, ASMC, ABS with payloads",
        source: "Sec. 2.4.1, Table 2.1",
        analysis: ("results-ch2.md", "Table 2.1"),
        jobs: ch2::table21_jobs,
        evaluate: ch2::table21,
    },
    Experiment {
        id: "ch2-lqr",
        title: "AISMC with and without its LQR term",
        source: "Fig. 2.9",
        analysis: ("results-ch2.md", "Fig. 2.9"),
        jobs: ch2::lqr_jobs,
        evaluate: ch2::lqr,
    },
    Experiment {
        id: "ch2-barrier",
        title: "The PSDBF of [88] against the proposed one",
        source: "Sec. 2.4.2, Figs. 2.10–2.12",
        analysis: ("results-ch2.md", "barrier"),
        jobs: ch2::barrier_jobs,
        evaluate: ch2::barrier,
    },
    Experiment {
        id: "ch3-s1",
        title: "Scenario 1: TDC, TSMC, IMPC",
        source: "Sec. 3.4, Table 3.2",
        analysis: ("results-ch3.md", "Scenario 1"),
        jobs: ch3::scenario1_jobs,
        evaluate: ch3::scenario1,
    },
    Experiment {
        id: "ch3-s2",
        title: "Scenario 2: torque limit 2 N·m",
        source: "Table 3.1, Fig. 3.4",
        analysis: ("results-ch3.md", "Scenarios 2–5"),
        jobs: ch3::scenario2_jobs,
        evaluate: ch3::scenario2,
    },
    Experiment {
        id: "ch3-s3",
        title: "Scenario 3: position limit 1.1 rad",
        source: "Table 3.1, Fig. 3.5",
        analysis: ("results-ch3.md", "Scenarios 2–5"),
        jobs: ch3::scenario3_jobs,
        evaluate: ch3::scenario3,
    },
    Experiment {
        id: "ch3-s4",
        title: "Scenario 4: velocity limit 0.8 rad/s",
        source: "Table 3.1, Fig. 3.6",
        analysis: ("results-ch3.md", "Scenarios 2–5"),
        jobs: ch3::scenario4_jobs,
        evaluate: ch3::scenario4,
    },
    Experiment {
        id: "ch3-s5",
        title: "Scenario 5: 1.1 rad and 2 N·m",
        source: "Table 3.1, Fig. 3.7",
        analysis: ("results-ch3.md", "Scenarios 2–5"),
        jobs: ch3::scenario5_jobs,
        evaluate: ch3::scenario5,
    },
    Experiment {
        id: "ch3-s6",
        title: "Scenario 6: prediction horizons N = 8, 12, 15",
        source: "Figs. 3.8–3.9",
        analysis: ("results-ch3.md", "Scenario 6"),
        jobs: ch3::horizons_jobs,
        evaluate: ch3::horizons,
    },
    Experiment {
        id: "ch3-ts",
        title: "Sampling periods 1, 5, 10, 20 ms",
        source: "Fig. 3.10",
        analysis: ("results-ch3.md", "Sampling period"),
        jobs: ch3::sampling_periods_jobs,
        evaluate: ch3::sampling_periods,
    },
    Experiment {
        id: "ch4-s1",
        title: "Scenario 1 (RT1): OSF, TDEOSF, HQP, HIQP, HIMPC",
        source: "Sec. 4.5.2, Table 4.3",
        analysis: ("results-ch4.md", "Table 4.3"),
        jobs: ch4::table43_jobs,
        evaluate: ch4::table43,
    },
    Experiment {
        id: "ch4-s2",
        title: "Scenario 2: RT2 (conflicting levels), RT3 (straight arm)",
        source: "Sec. 4.5.3, Figs. 4.9–4.14",
        analysis: ("results-ch4.md", "Scenario 2"),
        jobs: ch4::scenario2_jobs,
        evaluate: ch4::scenario2,
    },
    Experiment {
        id: "ch4-iiwa",
        title: "iiwa14 on RT4 from a rank-deficient start",
        source: "Sec. 4.6, Fig. 4.17",
        analysis: ("results-ch4.md", "iiwa14"),
        jobs: ch4::iiwa_jobs,
        evaluate: ch4::iiwa,
    },
    Experiment {
        id: "table4.4",
        title: "The property matrix",
        source: "Table 4.4",
        analysis: ("results-ch4.md", "Table 4.4"),
        jobs: ch4::table44_jobs,
        evaluate: ch4::table44,
    },
    Experiment {
        id: "hardware",
        title: "The experiments on a plant with a real arm's effects (ours, not the dissertation's)",
        source: "Table 2.1, Table 3.1 S1 and S3, RT1–RT4 on docs/plant.md's hardware preset",
        analysis: ("plant.md", "The dissertation's experiments"),
        jobs: hardware::jobs,
        evaluate: hardware::evaluate,
    },
    Experiment {
        id: "beyond",
        title:
            "Beyond the dissertation: the extensions beside the literal method (ours, not the dissertation's)",
        source: "Sec. 5.2's outlook: RT4, Ch. 3 S1 and S4, Table 2.1",
        analysis: ("beyond.md", "Beyond the dissertation"),
        jobs: beyond::jobs,
        evaluate: beyond::evaluate,
    },
];

/// `overrides` followed by `extra`: the overrides of one run of an experiment.
fn with(overrides: &[String], extra: &[&str]) -> Vec<String> {
    let mut v = overrides.to_vec();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// What an experiment's evaluation sees: the experiment, every run of the batch, the
/// dissertation's data and where figures go.
struct Ctx<'a> {
    experiment: &'a Experiment,
    done: &'a HashMap<String, Done>,
    data: &'a Data,
    img: &'a Path,
    quick: bool,
}

impl Ctx<'_> {
    /// The experiment's section, empty: id, title, source and analysis from its registry entry.
    fn section(&self) -> Section {
        let x = self.experiment;
        Section {
            id: x.id.into(),
            title: x.title.into(),
            source: x.source.into(),
            claim: None,
            analysis: Some(analysis_link(x)),
            tables: vec![],
            figures: vec![],
            failed_runs: vec![],
        }
    }
    /// The summary of the run `name`, or why there is none.
    fn get(&self, name: &str) -> Result<&Summary, String> {
        match self.done.get(name) {
            Some(Done { summary: Some(s), .. }) => Ok(s),
            Some(Done { error: Some(e), .. }) => Err(e.clone()),
            _ => Err(format!("run {name} missing")),
        }
    }
    /// The directory of the run `name`.
    fn dir(&self, name: &str) -> PathBuf {
        self.done.get(name).map(|d| d.dir.clone()).unwrap_or_default()
    }
    /// One figure from runs' columns; its failure is a note, not the experiment's. A column may
    /// be `COLUMN=LABEL` to give its panel a label of its own (a controller's diagnostic, which
    /// `tdectl_experiments::columns` does not know); every other panel says its quantity and unit.
    /// `limits` are (column index, value): lines labelled with the limit they mark. A label of
    /// `labels` that begins with a controller's name gives the line that controller's colour.
    #[allow(clippy::too_many_arguments)]
    fn figure(
        &self,
        sec: &mut Section,
        file: &str,
        caption: &str,
        runs: &[&str],
        labels: &[&str],
        columns: &[&str],
        limits: &[(usize, f64)],
        window: Option<(f64, f64)>,
    ) {
        let ok_runs: Vec<PathBuf> =
            runs.iter().filter(|r| self.get(r).is_ok()).map(|r| self.dir(r)).collect();
        let ok_labels: Vec<String> = runs
            .iter()
            .zip(labels)
            .filter(|(r, _)| self.get(r).is_ok())
            .map(|(_, l)| l.to_string())
            .collect();
        if ok_runs.is_empty() {
            return;
        }
        let (cols, y_labels): (Vec<String>, Vec<String>) = columns
            .iter()
            .map(|c| match c.split_once('=') {
                Some((c, l)) => (c.to_string(), l.to_string()),
                None => (c.to_string(), String::new()),
            })
            .unzip();
        let (from, to) = match window {
            Some((a, b)) if !self.quick => (a, Some(b)),
            _ => (0.0, None),
        };
        let path = self.img.join(file);
        let fig = Overlay {
            labels: &ok_labels,
            columns: &cols,
            y_labels: &y_labels,
            hlines: limits,
            from,
            to,
            title: caption,
        };
        match overlay(&ok_runs, &fig, &path) {
            Ok(()) => sec.figures.push((format!("img/{file}"), caption.to_string())),
            Err(err) => sec.failed_runs.push(format!("figure {file}: {}", err.message)),
        }
    }
}

/// The link to an experiment's analysis: its doc and the first heading there with its phrase
/// (the doc's top if none has it).
fn analysis_link(x: &Experiment) -> DocLink {
    let (doc, phrase) = x.analysis;
    let (anchor, heading) = docs::heading(doc, phrase).unwrap_or_default();
    DocLink { doc: doc.into(), anchor, heading }
}

/// An experiment's section: its evaluation, then every run of it that gave no summary.
fn evaluate(c: &Ctx) -> Section {
    let mut sec = (c.experiment.evaluate)(c);
    let jobs = (c.experiment.jobs)(&[]);
    for (name, done) in c.done.iter().filter(|(n, _)| jobs.iter().any(|j| &j.name == *n)) {
        if let Some(err) = &done.error {
            sec.failed_runs.push(format!("{name}: {err}"));
        }
    }
    sec.failed_runs.sort();
    sec
}

/// The experiments `--only` names (all without it), in the report's order; an unknown id is an
/// input error listing the ids.
fn select(only: &[String]) -> Result<Vec<&'static Experiment>, CliError> {
    for id in only {
        if !EXPERIMENTS.iter().any(|x| x.id == id) {
            let ids: Vec<&str> = EXPERIMENTS.iter().map(|x| x.id).collect();
            return Err(CliError::input(format!(
                "--only {id}: no such experiment (ids: {})",
                ids.join(", ")
            )));
        }
    }
    Ok(EXPERIMENTS.iter().filter(|x| only.is_empty() || only.iter().any(|o| o == x.id)).collect())
}

/// Every job of every selected experiment, each once (in the order they are first named).
fn batch_jobs(selected: &[&Experiment], overrides: &[String]) -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    for x in selected {
        for j in (x.jobs)(overrides) {
            if !jobs.iter().any(|k| k.name == j.name) {
                jobs.push(j);
            }
        }
    }
    jobs
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.list {
        for x in EXPERIMENTS {
            outln!("{:<14} {} ({})", x.id, x.title, x.source);
        }
        return Ok(crate::Outcome::Healthy);
    }
    let selected = select(&args.only)?;
    if args.jobs == Some(0) {
        return Err(CliError::input("--jobs 0: need at least one"));
    }
    let data = Data::load()?;
    let overrides: Vec<String> = if args.quick { vec!["duration=1.0".into()] } else { vec![] };
    let jobs = batch_jobs(&selected, &overrides);
    let loaded = batch::check(&jobs)?;
    // The report is written beside its target and swapped in when complete; a target that is not a
    // previous report is refused before anything runs.
    let report = tdectl_files::OutputDir::create(&args.out, "reproduce", &[])?;
    let out = report.path();
    std::fs::create_dir_all(out.join("img"))
        .map_err(|e| CliError { code: 1, message: format!("{}: {e}", out.join("img").display()) })?;
    let started = std::time::Instant::now();
    errln!(
        "reproduce: {} experiments, {} runs{}",
        selected.len(),
        jobs.len(),
        if args.quick { " (quick: 1 s each)" } else { "" }
    );
    let done = batch::run(&jobs, loaded, &out.join("runs"), args.jobs, true, true)?;
    let img = out.join("img");
    let mut sections: Vec<Section> = selected
        .iter()
        .map(|experiment| {
            evaluate(&Ctx { experiment, done: &done, data: &data, img: &img, quick: args.quick })
        })
        .collect();
    for (sec, x) in sections.iter_mut().zip(&selected) {
        sec.tables.push(health_table(&(x.jobs)(&overrides), &done));
    }
    let claims = claims::evaluate(&data, &sections);
    // Rows of the judged tables (the health tables are measurements).
    let count = |v: Verdict| {
        let rows = sections.iter().flat_map(|s| &s.tables).filter(|t| t.judged).flat_map(|t| &t.rows);
        rows.filter(|r| r.verdict == v).count()
    };
    let claim_count = |v: Verdict| claims.iter().filter(|c| c.verdict == v).count();
    let stats = format!(
        "{} experiments, {} runs in {:.0} s on {} cores. Headline claims: {} hold, {} hold partly, {} do not hold here{}. Rows: {} hold, {} hold partly, {} do not hold here, {} measured, {} not evaluated.",
        selected.len(),
        jobs.len(),
        started.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        claim_count(Verdict::Holds),
        claim_count(Verdict::HoldsPartly),
        claim_count(Verdict::DoesNotHoldHere),
        match claim_count(Verdict::NotEvaluated) {
            0 => String::new(),
            k => format!(", {k} not evaluated"),
        },
        count(Verdict::Holds),
        count(Verdict::HoldsPartly),
        count(Verdict::DoesNotHoldHere),
        count(Verdict::Measured),
        count(Verdict::NotEvaluated)
    );
    write_report(&report, &sections, &claims, &done, args.quick, &stats)?;
    report.commit()?;
    outln!("{stats}");
    outln!("wrote {}/index.html, index.md, results.json", args.out.display());
    // Every experiment evaluated is a result, whatever it found; a run that could not be
    // evaluated (no summary, or a row not evaluated) is not.
    Ok(crate::Outcome::all(
        done.values().map(|d| d.summary.is_some()).chain([count(Verdict::NotEvaluated) == 0]),
    ))
}

/// `results.json` (every section and every run's summary with its final directory), `index.md`,
/// `index.html` and one page per experiment, into the report being written.
fn write_report(
    report: &tdectl_files::OutputDir,
    sections: &[Section],
    claims: &[claims::ClaimResult],
    done: &HashMap<String, Done>,
    quick: bool,
    stats: &str,
) -> Result<(), CliError> {
    let out = report.path();
    let runs: serde_json::Map<String, serde_json::Value> = done
        .iter()
        .map(|(n, d)| {
            let v = match (&d.summary, &d.error) {
                (Some(s), _) => serde_json::json!({"dir": report.final_path(&d.dir), "summary": s}),
                (None, e) => serde_json::json!({"dir": report.final_path(&d.dir), "error": e}),
            };
            (n.clone(), v)
        })
        .collect();
    let results = serde_json::json!({
        "quick": quick,
        "summary": stats,
        "claims": claims,
        "experiments": sections,
        "runs": runs,
    });
    let write = |name: &str, text: String| {
        tdectl_experiments::write_atomically(&out.join(name), text.as_bytes())
            .map_err(|e| CliError { code: 1, message: format!("{}: {e}", out.join(name).display()) })
    };
    write("results.json", serde_json::to_string_pretty(&results).expect("finite"))?;
    write("index.md", write_md(sections, claims, quick, stats))?;
    write("index.html", write_html(sections, claims, quick, stats, Page::Index))?;
    // One page per experiment too (shorter to read, and to screenshot).
    std::fs::create_dir_all(out.join("experiments"))
        .map_err(|e| CliError { code: 1, message: format!("{}: {e}", out.join("experiments").display()) })?;
    for sec in sections {
        let page = write_html(std::slice::from_ref(sec), claims, quick, stats, Page::Experiment(&sec.id));
        write(&format!("experiments/{}.html", sec.id), page)?;
    }
    // The docs the pages link to, so that every link works offline, wherever the report is.
    docs::write(&out.join("docs")).map_err(|message| CliError { code: 1, message })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The experiments that are ours, not the dissertation's: they measure and make no claim of
    /// it (no headline claim rests on them).
    const OURS: &[&str] = &["hardware", "beyond"];

    #[test]
    fn every_experiment_is_registered_once_with_runs_of_its_own_names() {
        for (i, x) in EXPERIMENTS.iter().enumerate() {
            assert!(EXPERIMENTS[..i].iter().all(|y| y.id != x.id), "{} registered twice", x.id);
            let jobs = (x.jobs)(&[]);
            assert!(!jobs.is_empty(), "{} has no runs", x.id);
            for (k, j) in jobs.iter().enumerate() {
                assert!(jobs[..k].iter().all(|o| o.name != j.name), "{}: run {} twice", x.id, j.name);
            }
        }
        assert_eq!(EXPERIMENTS.len(), 16);
        assert!(OURS.iter().all(|id| EXPERIMENTS.iter().any(|x| x.id == *id)));
    }

    /// Every experiment's section evaluated with no run at all (every row not evaluated).
    fn empty_sections(data: &Data) -> Vec<Section> {
        let done = HashMap::new();
        let img = std::env::temp_dir();
        EXPERIMENTS
            .iter()
            .map(|experiment| evaluate(&Ctx { experiment, done: &done, data, img: &img, quick: false }))
            .collect()
    }

    #[test]
    fn every_headline_claim_rests_on_tables_the_experiments_give() {
        let Ok(data) = Data::load() else { panic!("data file") };
        let sections = empty_sections(&data);
        let headlines = data.headlines();
        assert!(headlines.len() >= EXPERIMENTS.len() - OURS.len() - 3, "{} headline claims", headlines.len());
        for h in &headlines {
            assert!(!h.claim.is_empty() && !h.source.is_empty() && (2..=4).contains(&h.chapter), "{h:?}");
            assert!(!h.rows.is_empty(), "{}: rests on no row", h.claim);
            for r in &h.rows {
                let sec = sections.iter().find(|s| s.id == r.experiment);
                let sec = sec.unwrap_or_else(|| panic!("{}: no experiment {}", h.claim, r.experiment));
                let t = sec.tables.iter().find(|t| t.key == r.table && t.judged);
                let t = t.unwrap_or_else(|| {
                    panic!("{}: {} has no judged table {}", h.claim, r.experiment, r.table)
                });
                if let Some(row) = &r.row {
                    assert!(
                        t.rows.iter().any(|x| t.row_label(x) == *row),
                        "{}: no row {row} in {}",
                        h.claim,
                        r.table
                    );
                }
            }
        }
        for x in EXPERIMENTS.iter().filter(|x| !OURS.contains(&x.id)) {
            assert!(
                headlines.iter().any(|h| h.rows.iter().any(|r| r.experiment == x.id)),
                "{}: no headline claim rests on it",
                x.id
            );
        }
        let claims = claims::evaluate(&data, &sections);
        assert_eq!(claims.len(), headlines.len());
        for (i, c) in claims.iter().enumerate() {
            assert!(claims[..i].iter().all(|o| o.id != c.id), "{} twice", c.id);
            assert_eq!(c.verdict, Verdict::NotEvaluated, "{}: no run, no verdict", c.claim);
        }
    }

    #[test]
    fn every_experiment_links_to_a_heading_of_its_analysis() {
        for x in EXPERIMENTS {
            let link = analysis_link(x);
            assert!(
                !link.anchor.is_empty(),
                "{}: no heading of docs/{} has {:?}",
                x.id,
                x.analysis.0,
                x.analysis.1
            );
            assert!(docs::anchors(&link.doc).contains(&link.anchor), "{}: {}", x.id, link.anchor);
        }
    }

    #[test]
    fn an_unknown_id_is_an_input_error_naming_the_ids() {
        let err = select(&["ch9-nope".to_string()]).err().expect("refused");
        assert_eq!(err.code, 2);
        assert!(err.message.starts_with("--only ch9-nope: no such experiment (ids: ch2-table2.1, "));
        let Ok(only) = select(&["ch3-s4".to_string(), "ch2-lqr".to_string()]) else {
            panic!("known ids refused")
        };
        assert_eq!(only.iter().map(|x| x.id).collect::<Vec<_>>(), ["ch2-lqr", "ch3-s4"]);
    }
}
