//! `tdectl reproduce`: every experiment of the dissertation (the experiment table of docs/ARCHITECTURE.md) from the scenario
//! files, in parallel, into one report — `index.html`, `index.md`, `results.json`, figures and
//! the runs' directories. Every number in the report comes from this invocation's runs; the
//! dissertation's numbers come from `data/dissertation.toml` (quoted with their table or figure).
//!
//! A row's verdict is computed by the rule stated in its table's caption; a row that differs
//! carries the reason from the data file (the analysis is in docs/results-ch*.md).

/// A compiled-in scenario file, (repository path, text), as `crate::scenario_file!` gives it. That
/// one includes its text relative to the file naming it, which only works from `src/`; this one
/// includes it from the crate's manifest directory, so it works from this folder too.
macro_rules! scenario {
    ($path:literal) => {
        (
            concat!("scenarios/", $path, ".toml"),
            include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/", $path, ".toml")),
        )
    };
}

mod report;

use crate::batch::{self, Done, Job};
use crate::compare::overlay;
use crate::dissertation::Data;
use crate::table44;
use crate::CliError;
use report::{
    d2, e, failed_row, health_table, ratio_ok, write_html, write_md, NoneOr, Row, Section, Table, Verdict,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tdectl_experiments::Summary;

#[derive(clap::Args)]
pub struct Args {
    /// Report directory (index.html, index.md, results.json, img/, runs/): created, or replaced
    /// when the report is complete if it is a previous report; anything else there is refused.
    #[arg(long, default_value = "report")]
    out: PathBuf,
    /// Shortened runs (2 s each) for smoke tests; every page says so.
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

/// Experiment ids with titles and the dissertation's place.
const EXPERIMENTS: [(&str, &str, &str); 14] = [
    ("ch2-table2.1", "IBS, AISMC, ASMC, ABS with payloads", "Sec. 2.4.1, Table 2.1"),
    ("ch2-lqr", "AISMC with and without its LQR term", "Fig. 2.9"),
    ("ch2-barrier", "The PSDBF of [88] against the proposed one", "Sec. 2.4.2, Figs. 2.10–2.12"),
    ("ch3-s1", "Scenario 1: TDC, TSMC, IMPC", "Sec. 3.4, Table 3.2"),
    ("ch3-s2", "Scenario 2: torque limit 2 N·m", "Table 3.1, Fig. 3.4"),
    ("ch3-s3", "Scenario 3: position limit 1.1 rad", "Table 3.1, Fig. 3.5"),
    ("ch3-s4", "Scenario 4: velocity limit 0.8 rad/s", "Table 3.1, Fig. 3.6"),
    ("ch3-s5", "Scenario 5: 1.1 rad and 2 N·m", "Table 3.1, Fig. 3.7"),
    ("ch3-s6", "Scenario 6: prediction horizons N = 8, 12, 15", "Figs. 3.8–3.9"),
    ("ch3-ts", "Sampling periods 1, 5, 10, 20 ms", "Fig. 3.10"),
    ("ch4-s1", "Scenario 1 (RT1): OSF, TDEOSF, HQP, HIQP, HIMPC", "Sec. 4.5.2, Table 4.3"),
    ("ch4-s2", "Scenario 2: RT2 (conflicting levels), RT3 (straight arm)", "Sec. 4.5.3, Figs. 4.9–4.14"),
    ("ch4-iiwa", "iiwa14 on RT4 from a rank-deficient start", "Sec. 4.6, Fig. 4.17"),
    ("table4.4", "The property matrix", "Table 4.4"),
];

/// The jobs of one experiment (names shared between experiments run once).
fn jobs_for(id: &str, o: &[String]) -> Vec<Job> {
    let with = |extra: &[&str]| -> Vec<String> {
        let mut v = o.to_vec();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    match id {
        "ch2-table2.1" => {
            let files = [
                ("abs", scenario!("ch2/table2.1-abs")),
                ("asmc", scenario!("ch2/table2.1-asmc")),
                ("ibs", scenario!("ch2/table2.1-ibs")),
                ("aismc", scenario!("ch2/table2.1-aismc")),
            ];
            let mut v = Vec::new();
            for (c, f) in files {
                for g in [0, 200, 500, 1000] {
                    let p = if g == 0 {
                        "plant.payload=[]".to_string()
                    } else {
                        format!("plant.payload=[{{frame = \"ee\", mass = {}}}]", g as f64 / 1000.0)
                    };
                    v.push(Job::new(format!("ch2-table2.1-{c}-{g}g"), f, &with(&[&p])));
                }
            }
            v
        }
        "ch2-lqr" => {
            let f = scenario!("ch2/lqr");
            let mut v = Vec::new();
            for lqr in [true, false] {
                for k in [3, 8] {
                    let (a, b, c) = (
                        format!("controller.lqr={lqr}"),
                        format!("controller.k1={k}"),
                        format!("controller.k2={k}"),
                    );
                    v.push(Job::new(
                        format!("ch2-lqr-{}-k{k}", if lqr { "lqr" } else { "nolqr" }),
                        f,
                        &with(&[&a, &b, &c]),
                    ));
                }
            }
            v
        }
        "ch2-barrier" => {
            let f = scenario!("ch2/barrier-proposed");
            let mut v: Vec<Job> = ["0.5", "0.0004", "0.0002"]
                .iter()
                .map(|b| {
                    Job::new(
                        format!("ch2-barrier-proposed-{b}"),
                        f,
                        &with(&[&format!("controller.setting_bound={b}")]),
                    )
                })
                .collect();
            v.push(Job::new("ch2-barrier-psdbf88-0.02", scenario!("ch2/barrier-psdbf88"), o));
            v
        }
        "ch3-s1" => vec![
            Job::new("ch3-s1-tdc", scenario!("ch3/s1-tdc"), o),
            Job::new("ch3-s1-tsmc", scenario!("ch3/s1-tsmc"), o),
            Job::new("ch3-s1-impc", scenario!("ch3/s1-impc"), o),
        ],
        "ch3-s2" | "ch3-s3" | "ch3-s4" | "ch3-s5" => {
            let f = match id {
                "ch3-s2" => scenario!("ch3/s2-impc"),
                "ch3-s3" => scenario!("ch3/s3-impc"),
                "ch3-s4" => scenario!("ch3/s4-impc"),
                _ => scenario!("ch3/s5-impc"),
            };
            vec![Job::new("ch3-s1-impc", scenario!("ch3/s1-impc"), o), Job::new(format!("{id}-impc"), f, o)]
        }
        "ch3-s6" => {
            let mut v = Vec::new();
            for (s, f) in [("s1", scenario!("ch3/s1-impc")), ("s3", scenario!("ch3/s3-impc"))] {
                for n in [8, 12, 15] {
                    v.push(Job::new(
                        format!("ch3-s6-{s}-n{n}"),
                        f,
                        &with(&[&format!("controller.horizon={n}")]),
                    ));
                }
            }
            v
        }
        "ch3-ts" => [1, 5, 10, 20]
            .iter()
            .map(|ms| {
                let t = format!("sample_time={}", *ms as f64 / 1000.0);
                Job::new(format!("ch3-ts-{ms}ms"), scenario!("ch3/s1-impc"), &with(&[&t]))
            })
            .collect(),
        "ch4-s1" => ["rt1-osf", "rt1-tdeosf", "rt1-hqp", "rt1-hiqp", "rt1-himpc"]
            .map(|n| table44::ch4_job(n, o))
            .to_vec(),
        "ch4-s2" => {
            let mut names: Vec<String> = vec!["rt1-hqp".into(), "rt1-himpc".into()];
            for rt in ["rt2", "rt3"] {
                names.extend(["osf", "tdeosf", "hqp", "hiqp", "himpc"].map(|c| format!("{rt}-{c}")));
            }
            names.iter().map(|n| table44::ch4_job(n, o)).collect()
        }
        "ch4-iiwa" => [
            "rt4-osf",
            "rt4-tdeosf",
            "rt4-hqp",
            "rt4-himpc",
            "rt4-levels12-himpc",
            "rt4-levels12-himpc-null-damping",
        ]
        .map(|n| table44::ch4_job(n, o))
        .to_vec(),
        _ => table44::jobs(o),
    }
}

/// Evaluation context.
struct Ctx<'a> {
    done: &'a HashMap<String, Done>,
    data: &'a Data,
    img: &'a Path,
    quick: bool,
}

impl Ctx<'_> {
    fn get(&self, name: &str) -> Result<&Summary, String> {
        match self.done.get(name) {
            Some(Done { summary: Some(s), .. }) => Ok(s),
            Some(Done { error: Some(e), .. }) => Err(e.clone()),
            _ => Err(format!("run {name} missing")),
        }
    }
    fn dir(&self, name: &str) -> PathBuf {
        self.done.get(name).map(|d| d.dir.clone()).unwrap_or_default()
    }
    /// One figure from runs' columns; its failure is a note, not the experiment's.
    #[allow(clippy::too_many_arguments)]
    fn figure(
        &self,
        sec: &mut Section,
        file: &str,
        caption: &str,
        runs: &[&str],
        labels: &[&str],
        columns: &[&str],
        hlines: &[(usize, f64)],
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
        let cols: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
        let hl: Vec<(usize, f64, String)> = hlines.iter().map(|(c, v)| (*c, *v, format!("{v}"))).collect();
        let (from, to) = match window {
            Some((a, b)) if !self.quick => (a, Some(b)),
            _ => (0.0, None),
        };
        let path = self.img.join(file);
        match overlay(&ok_runs, &ok_labels, &cols, &hl, from, to, caption, &path) {
            Ok(()) => sec.figures.push((format!("img/{file}"), caption.to_string())),
            Err(err) => sec.failed_runs.push(format!("figure {file}: {}", err.message)),
        }
    }
}

fn section(id: &str) -> Section {
    let (_, title, source) = EXPERIMENTS.iter().find(|(i, _, _)| *i == id).copied().unwrap_or((id, id, ""));
    Section {
        id: id.into(),
        title: title.into(),
        source: source.into(),
        claim: None,
        tables: vec![],
        figures: vec![],
        failed_runs: vec![],
    }
}

fn evaluate(id: &str, c: &Ctx) -> Section {
    let mut sec = section(id);
    let d = c.data;
    match id {
        "ch2-table2.1" => {
            sec.claim = Some(format!(
                "{}: AISMC ≪ ASMC < IBS ≪ ABS, AISMC flat in payload",
                d.str("table_2_1", "source")
            ));
            let ctrl = ["abs", "asmc", "ibs", "aismc"];
            let grams = [0, 200, 500, 1000];
            let mut t = Table {
                caption: "RMS tracking error (10⁻² deg), simulation (dissertation). Verdict: every payload within a factor 2 of the dissertation's value.".into(),
                header: vec!["joint".into(), "controller".into(), "0 g".into(), "200 g".into(), "500 g".into(), "1000 g".into()],
                rows: vec![],
            };
            for j in 0..3 {
                for cn in ctrl {
                    let diss = d.rows("table_2_1", cn);
                    let mut cells = vec![format!("{}", j + 1), cn.to_uppercase()];
                    let mut ok = true;
                    let mut fail = None;
                    for (p, g) in grams.iter().enumerate() {
                        match c.get(&format!("ch2-table2.1-{cn}-{g}g")) {
                            Ok(s) => {
                                let v = d2(s.rms[j]);
                                let dv = diss.get(j).and_then(|r| r.get(p)).copied().unwrap_or(f64::NAN);
                                ok &= ratio_ok(v, dv);
                                cells.push(format!("{v:.2} ({dv})"));
                            }
                            Err(e) => {
                                fail = Some(e);
                                cells.push("—".into());
                            }
                        }
                    }
                    t.rows.push(match fail {
                        Some(e) => failed_row(cells, e),
                        None if ok => Row { cells, verdict: Verdict::Agrees, reason: String::new() },
                        None => Row {
                            cells,
                            verdict: Verdict::Differs,
                            reason: d.reason(&format!("ch2-table2.1.{cn}")),
                        },
                    });
                }
            }
            // The ordering claim, per joint and payload.
            let mut o = Table {
                caption: "The ordering AISMC < ASMC < IBS < ABS at every payload (computed).".into(),
                header: vec!["joint".into(), "holds at".into()],
                rows: vec![],
            };
            for j in 0..3 {
                let mut holds = 0;
                for g in grams {
                    let v: Option<Vec<f64>> = ctrl
                        .iter()
                        .map(|cn| c.get(&format!("ch2-table2.1-{cn}-{g}g")).ok().map(|s| s.rms[j]))
                        .collect();
                    if let Some(v) = v {
                        if v[3] < v[1] && v[1] < v[2] && v[2] < v[0] {
                            holds += 1;
                        }
                    }
                }
                let verdict = if holds == 4 { Verdict::Agrees } else { Verdict::Differs };
                o.rows.push(Row {
                    cells: vec![format!("{}", j + 1), format!("{holds} of 4 payloads")],
                    verdict,
                    reason: if holds == 4 { String::new() } else { d.reason("ch2-table2.1.asmc") },
                });
            }
            sec.tables.push(t);
            sec.tables.push(o);
            let runs = [
                "ch2-table2.1-abs-0g",
                "ch2-table2.1-asmc-0g",
                "ch2-table2.1-ibs-0g",
                "ch2-table2.1-aismc-0g",
            ];
            c.figure(
                &mut sec,
                "fig2.4.png",
                "Tracking errors, 0 g (Fig. 2.4)",
                &runs,
                &["ABS", "ASMC", "IBS", "AISMC"],
                &["e0", "e1", "e2"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig2.4-tde.png",
                "Tracking errors of the TDE controllers, 0 g (Fig. 2.4)",
                &runs[1..],
                &["ASMC", "IBS", "AISMC"],
                &["e0", "e1", "e2"],
                &[],
                None,
            );
        }
        "ch2-lqr" => {
            sec.claim = Some(format!("{}: {}", d.str("ch2_lqr", "source"), d.str("ch2_lqr", "claim")));
            let names = ["ch2-lqr-lqr-k3", "ch2-lqr-lqr-k8", "ch2-lqr-nolqr-k3", "ch2-lqr-nolqr-k8"];
            let mut t = Table {
                caption: "RMS tracking error (10⁻² deg). Verdicts: with LQR the two gains within 1.5× of each other on every joint; without LQR, k = 3 worse than k = 8; LQR better than no LQR at k = 3.".into(),
                header: vec!["scheme".into(), "joint 1".into(), "joint 2".into(), "joint 3".into()],
                rows: vec![],
            };
            let mut rms: HashMap<&str, Vec<f64>> = HashMap::new();
            for n in names {
                match c.get(n) {
                    Ok(s) => {
                        rms.insert(n, s.rms.clone());
                        t.rows.push(Row {
                            cells: std::iter::once(n.trim_start_matches("ch2-lqr-").to_string())
                                .chain(s.rms.iter().map(|x| format!("{:.2}", d2(*x))))
                                .collect(),
                            verdict: Verdict::Data,
                            reason: String::new(),
                        });
                    }
                    Err(e) => t.rows.push(failed_row(vec![n.into()], e)),
                }
            }
            let mut claims = Table {
                caption: "The claims of Fig. 2.9 (computed).".into(),
                header: vec!["claim".into(), "measured".into()],
                rows: vec![],
            };
            if let (Some(a), Some(b), Some(x), Some(y)) =
                (rms.get(names[0]), rms.get(names[1]), rms.get(names[2]), rms.get(names[3]))
            {
                let same = (0..3).all(|j| a[j].max(b[j]) / a[j].min(b[j]) <= 1.5);
                let worse = (0..3).all(|j| x[j] > y[j]);
                let better = (0..3).all(|j| a[j] < x[j]);
                for (claim, ok, m) in [
                    (
                        "with LQR, k = 3 and 8 alike",
                        same,
                        (0..3)
                            .map(|j| format!("{:.2}×", a[j].max(b[j]) / a[j].min(b[j])))
                            .collect::<Vec<_>>()
                            .join(", "),
                    ),
                    (
                        "without LQR, k = 3 worse than k = 8",
                        worse,
                        (0..3)
                            .map(|j| format!("{:.2} vs {:.2}", d2(x[j]), d2(y[j])))
                            .collect::<Vec<_>>()
                            .join("; "),
                    ),
                    (
                        "LQR better at k = 3",
                        better,
                        (0..3)
                            .map(|j| format!("{:.2} vs {:.2}", d2(a[j]), d2(x[j])))
                            .collect::<Vec<_>>()
                            .join("; "),
                    ),
                ] {
                    claims.rows.push(Row {
                        cells: vec![claim.into(), m],
                        verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                        reason: if ok { String::new() } else { d.reason("ch2-lqr") },
                    });
                }
            }
            sec.tables.push(t);
            sec.tables.push(claims);
            c.figure(
                &mut sec,
                "fig2.9.png",
                "AISMC with and without LQR (Fig. 2.9)",
                &names,
                &["LQR k=3", "LQR k=8", "no LQR k=3", "no LQR k=8"],
                &["e0", "e1", "e2"],
                &[],
                None,
            );
        }
        "ch2-barrier" => {
            sec.claim = Some(format!(
                "{}: {}; {}",
                d.str("ch2_barrier", "source"),
                d.str("ch2_barrier", "psdbf88"),
                d.str("ch2_barrier", "proposed")
            ));
            let mut t = Table {
                caption: "Runs of 30 s. Verdict: [88] at ϖ = 0.02 unstable (diverged or failed) as in Fig. 2.10; the proposed PSDBF stable (the run ends ok).".into(),
                header: vec!["barrier".into(), "ϖ".into(), "status".into(), "RMS joints 1–3 (10⁻² deg)".into()],
                rows: vec![],
            };
            for (n, bar, w, expect_ok) in [
                ("ch2-barrier-proposed-0.5", "proposed", "0.5", true),
                ("ch2-barrier-proposed-0.0004", "proposed", "0.0004", true),
                ("ch2-barrier-proposed-0.0002", "proposed", "0.0002", true),
                ("ch2-barrier-psdbf88-0.02", "[88]", "0.02", false),
            ] {
                match c.get(n) {
                    Ok(s) => {
                        // Stable: the run ends ok; unstable: it diverges or fails.
                        let ok = if expect_ok { s.status == "ok" } else { s.stopped() };
                        t.rows.push(Row {
                            cells: vec![
                                bar.into(),
                                w.into(),
                                s.status.clone(),
                                s.rms.iter().map(|x| format!("{:.2}", d2(*x))).collect::<Vec<_>>().join(", "),
                            ],
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ok { String::new() } else { d.reason("ch2-barrier.psdbf88") },
                        });
                    }
                    Err(e) => t.rows.push(failed_row(vec![bar.into(), w.into()], e)),
                }
            }
            sec.tables.push(t);
            c.figure(
                &mut sec,
                "fig2.12.png",
                "Sliding variables, proposed PSDBF (Fig. 2.12)",
                &["ch2-barrier-proposed-0.5", "ch2-barrier-proposed-0.0004", "ch2-barrier-proposed-0.0002"],
                &["ϖ=0.5", "ϖ=0.0004", "ϖ=0.0002"],
                &["s0", "s1", "s2"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig2.10.png",
                "The PSDBF of [88] at ϖ = 0.02 (Fig. 2.10)",
                &["ch2-barrier-psdbf88-0.02"],
                &["[88]"],
                &["s0", "s1", "s2"],
                &[],
                None,
            );
        }
        "ch3-s1" => {
            sec.claim = Some(format!(
                "{}: IMPC tracks better than TDC and TSMC with a far lower cost (3.63)",
                d.str("table_3_2", "source")
            ));
            let ctrl = ["tdc", "tsmc", "impc"];
            let runs: Vec<Result<&Summary, String>> =
                ctrl.iter().map(|cn| c.get(&format!("ch3-s1-{cn}"))).collect();
            let mut t = Table {
                caption: "RMS tracking error (10⁻² deg), simulation (dissertation). Verdict: the ranking of the three controllers on the row is the dissertation's.".into(),
                header: vec!["joint".into(), "TDC".into(), "TSMC".into(), "IMPC".into()],
                rows: vec![],
            };
            let rank = |v: &[f64]| {
                let mut i: Vec<usize> = (0..v.len()).collect();
                i.sort_by(|a, b| v[*a].total_cmp(&v[*b]));
                i
            };
            for j in 0..3 {
                let diss: Vec<f64> = ctrl
                    .iter()
                    .map(|cn| d.nums("table_3_2", cn).get(j).copied().unwrap_or(f64::NAN))
                    .collect();
                match runs.iter().map(|r| r.as_ref().map(|s| d2(s.rms[j]))).collect::<Result<Vec<f64>, _>>() {
                    Ok(sim) => {
                        let ok = rank(&sim) == rank(&diss);
                        t.rows.push(Row {
                            cells: std::iter::once(format!("{}", j + 1))
                                .chain(sim.iter().zip(&diss).map(|(s, d)| format!("{s:.2} ({d})")))
                                .collect(),
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ok { String::new() } else { d.reason("ch3-s1.rms") },
                        });
                    }
                    Err(e) => t.rows.push(failed_row(vec![format!("{}", j + 1)], e.clone())),
                }
            }
            let diss = d.nums("table_3_2", "cost");
            match runs
                .iter()
                .map(|r| r.as_ref().map(|s| s.cost.joint.unwrap_or(f64::NAN)))
                .collect::<Result<Vec<f64>, _>>()
            {
                Ok(sim) => {
                    let ok = sim[2] < 0.5 * sim[0].min(sim[1]);
                    t.rows.push(Row {
                        cells: std::iter::once("cost (3.63)".to_string())
                            .chain(sim.iter().zip(&diss).map(|(s, d)| format!("{} ({d})", e(*s))))
                            .collect(),
                        verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                        reason: format!(
                            "IMPC's cost far lowest: {}; the values differ: {}",
                            if ok { "yes" } else { "no" },
                            d.reason("ch3-s1.cost")
                        ),
                    });
                }
                Err(e) => t.rows.push(failed_row(vec!["cost (3.63)".into()], e.clone())),
            }
            sec.tables.push(t);
            let r = ["ch3-s1-tdc", "ch3-s1-tsmc", "ch3-s1-impc"];
            let l = ["TDC", "TSMC", "IMPC"];
            c.figure(
                &mut sec,
                "fig3.1.png",
                "Scenario 1: tracking errors (Fig. 3.1)",
                &r,
                &l,
                &["e0", "e1", "e2"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig3.2.png",
                "Scenario 1: torques, 4–6 s (Fig. 3.2)",
                &r,
                &l,
                &["tau0_cmd", "tau1_cmd", "tau2_cmd"],
                &[],
                Some((4.0, 6.0)),
            );
            c.figure(
                &mut sec,
                "fig3.3.png",
                "IMPC computation time per step (Fig. 3.3)",
                &r[2..],
                &l[2..],
                &["step_time_us", "qp_iterations"],
                &[],
                None,
            );
        }
        "ch3-s2" | "ch3-s3" | "ch3-s4" | "ch3-s5" => {
            sec.claim = Some(format!("{}: {}", d.str("ch3_limits", "source"), d.str("ch3_limits", "claim")));
            let name = format!("{id}-impc");
            let (q, v, tau) = match id {
                "ch3-s2" => (2.0, 2.0, 2.0),
                "ch3-s3" => (1.1, 2.0, 4.0),
                "ch3-s4" => (2.0, 0.8, 4.0),
                _ => (1.1, 2.0, 2.0),
            };
            let mut t = Table {
                caption: format!("IMPC with |q| ≤ {q} rad, |q̇| ≤ {v} rad/s, |τ| ≤ {tau} N·m. Verdicts: torque never beyond its limit; position and velocity beyond theirs by at most 5 %."),
                header: vec!["quantity".into(), "simulation".into()],
                rows: vec![],
            };
            match c.get(&name) {
                Ok(s) => {
                    let vi = &s.violations;
                    t.rows.push(Row {
                        cells: vec![
                            "RMS joints 1–3 (10⁻² deg)".into(),
                            s.rms.iter().map(|x| format!("{:.2}", d2(*x))).collect::<Vec<_>>().join(", "),
                        ],
                        verdict: Verdict::Data,
                        reason: String::new(),
                    });
                    let rows = [
                        (
                            "torque excess (N·m), time (s)",
                            vi.torque.max_excess,
                            vi.torque.time_beyond,
                            vi.torque.max_excess == 0.0,
                        ),
                        (
                            "position excess (rad), time (s)",
                            vi.position.max_excess,
                            vi.position.time_beyond,
                            vi.position.max_excess <= 0.05 * q,
                        ),
                        (
                            "velocity excess (rad/s), time (s)",
                            vi.velocity.max_excess,
                            vi.velocity.time_beyond,
                            vi.velocity.max_excess <= 0.05 * v,
                        ),
                    ];
                    for (label, x, time, ok) in rows {
                        t.rows.push(Row {
                            cells: vec![label.into(), format!("{}, {time:.3}", e(x))],
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ok { String::new() } else { d.reason("ch3-limits") },
                        });
                    }
                    if s.stopped() {
                        t.rows.push(failed_row(
                            vec!["status".into(), s.status.clone()],
                            s.status_detail.clone().unwrap_or_default(),
                        ));
                    } else if s.status != "ok" {
                        // Ran to the end beyond its limits: measured, and said.
                        t.rows.push(Row {
                            cells: vec!["status".into(), s.status.clone()],
                            verdict: Verdict::Data,
                            reason: s.status_detail.clone().unwrap_or_default(),
                        });
                    }
                }
                Err(e) => t.rows.push(failed_row(vec![name.clone()], e)),
            }
            sec.tables.push(t);
            let cols: Vec<&str> = match id {
                "ch3-s2" => vec!["e0", "e1", "e2", "tau0_cmd"],
                "ch3-s4" => vec!["e2", "v2", "tau2_cmd"],
                _ => vec!["e0", "e2", "q2", "tau2_cmd"],
            };
            let hl: Vec<(usize, f64)> = match id {
                "ch3-s2" => vec![(3, 2.0), (3, -2.0)],
                "ch3-s4" => vec![(1, 0.8), (1, -0.8)],
                _ => vec![(2, 1.1)],
            };
            let caption = format!("{} beside Scenario 1 ({})", sec.title, sec.source);
            let short = id[4..].to_uppercase();
            c.figure(
                &mut sec,
                &format!("{id}.png"),
                &caption,
                &["ch3-s1-impc", &name],
                &["S1", &short],
                &cols,
                &hl,
                None,
            );
        }
        "ch3-s6" => {
            sec.claim = Some(format!("{}: {}", d.str("ch3_s6", "source"), d.str("ch3_s6", "claim")));
            for s in ["s1", "s3"] {
                let mut t = Table {
                    caption: format!("Scenario {} with N = 8, 12, 15: RMS (10⁻² deg). Verdict: no joint's error grows by more than 5 % with N.", &s[1..]),
                    header: vec!["N".into(), "joint 1".into(), "joint 2".into(), "joint 3".into()],
                    rows: vec![],
                };
                let mut prev: Option<Vec<f64>> = None;
                for n in [8, 12, 15] {
                    match c.get(&format!("ch3-s6-{s}-n{n}")) {
                        Ok(r) => {
                            let ok =
                                prev.as_ref().is_none_or_compat(|p| (0..3).all(|j| r.rms[j] <= 1.05 * p[j]));
                            t.rows.push(Row {
                                cells: std::iter::once(n.to_string())
                                    .chain(r.rms.iter().map(|x| format!("{:.2}", d2(*x))))
                                    .collect(),
                                verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                                reason: String::new(),
                            });
                            prev = Some(r.rms.clone());
                        }
                        Err(e) => t.rows.push(failed_row(vec![n.to_string()], e)),
                    }
                }
                sec.tables.push(t);
            }
            let l = ["N=8", "N=12", "N=15"];
            c.figure(
                &mut sec,
                "fig3.8.png",
                "Scenario 1 with N = 8, 12, 15 (Fig. 3.8)",
                &["ch3-s6-s1-n8", "ch3-s6-s1-n12", "ch3-s6-s1-n15"],
                &l,
                &["e0", "e1", "e2"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig3.9.png",
                "Scenario 3 with N = 8, 12, 15 (Fig. 3.9)",
                &["ch3-s6-s3-n8", "ch3-s6-s3-n12", "ch3-s6-s3-n15"],
                &l,
                &["e0", "e2", "q2"],
                &[(2, 1.1)],
                None,
            );
        }
        "ch3-ts" => {
            sec.claim = Some(format!("{}: {}", d.str("ch3_ts", "source"), d.str("ch3_ts", "claim")));
            let mut t = Table {
                caption: "Scenario 1 (IMPC) at each T_s: status and RMS (10⁻² deg). Verdicts: ok up to 10 ms with the error growing with T_s; at 20 ms more than twice the 10 ms error (the oscillation of Fig. 3.10).".into(),
                header: vec!["T_s".into(), "status".into(), "joint 1".into(), "joint 2".into(), "joint 3".into()],
                rows: vec![],
            };
            let mut prev: Option<f64> = None;
            for ms in [1, 5, 10, 20] {
                match c.get(&format!("ch3-ts-{ms}ms")) {
                    Ok(s) => {
                        let grows = prev.map_or(true, |p| s.rms[0] > p);
                        let ok = if ms == 20 {
                            prev.is_some_and(|p| s.rms[0] > 2.0 * p)
                        } else {
                            s.ran_to_end() && grows
                        };
                        t.rows.push(Row {
                            cells: [format!("{ms} ms"), s.status.clone()]
                                .into_iter()
                                .chain(s.rms.iter().map(|x| format!("{:.2}", d2(*x))))
                                .collect(),
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ms == 20 && s.ran_to_end() {
                                d.reason("ch3-ts")
                            } else {
                                String::new()
                            },
                        });
                        prev = Some(s.rms[0]);
                    }
                    Err(e) => t.rows.push(failed_row(vec![format!("{ms} ms")], e)),
                }
            }
            sec.tables.push(t);
            c.figure(
                &mut sec,
                "fig3.10.png",
                "Scenario 1 with T_s = 1, 5, 10, 20 ms (Fig. 3.10)",
                &["ch3-ts-1ms", "ch3-ts-5ms", "ch3-ts-10ms", "ch3-ts-20ms"],
                &["1 ms", "5 ms", "10 ms", "20 ms"],
                &["e0", "tau0_cmd"],
                &[],
                None,
            );
        }
        "ch4-s1" => {
            sec.claim = Some(format!("{}: the TDE-based methods (TDEOSF, HIMPC) are far more accurate than the model-based ones (OSF, HQP)", d.str("table_4_3", "source")));
            let ctrl = ["osf", "tdeosf", "hqp", "hiqp", "himpc"];
            let mut t = Table {
                caption: "RT1 RMSE, simulation (dissertation). Verdict: both TDE-based methods at least 10× more accurate than both model-based ones on the row.".into(),
                header: std::iter::once("task".to_string()).chain(ctrl.iter().map(|x| x.to_uppercase())).collect(),
                rows: vec![],
            };
            for (k, label) in ["L1 x_EE (m)", "L1 y_EE (m)", "L2 q1 (deg)"].iter().enumerate() {
                let vals: Result<Vec<f64>, String> = ctrl
                    .iter()
                    .map(|cn| {
                        c.get(&format!("ch4-rt1-{cn}")).map(|s| {
                            if k == 2 {
                                s.rms[2].to_degrees()
                            } else {
                                s.rms[k]
                            }
                        })
                    })
                    .collect();
                match vals {
                    Ok(v) => {
                        let ok = v[1].max(v[4]) * 10.0 < v[0].min(v[2]);
                        let cells = std::iter::once(label.to_string())
                            .chain(ctrl.iter().zip(&v).map(|(cn, x)| {
                                let dv = d.nums("table_4_3", cn).get(k).copied();
                                match dv {
                                    Some(dv) => format!("{} ({})", e(*x), e(dv)),
                                    None => e(*x),
                                }
                            }))
                            .collect();
                        t.rows.push(Row {
                            cells,
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ok { String::new() } else { d.reason("ch4-s1") },
                        });
                    }
                    Err(er) => t.rows.push(failed_row(vec![label.to_string()], er)),
                }
            }
            if let Ok(v) =
                ctrl.iter().map(|cn| c.get(&format!("ch4-rt1-{cn}"))).collect::<Result<Vec<_>, _>>()
            {
                let dtau: Vec<String> = v
                    .iter()
                    .map(|s| {
                        format!(
                            "{:.3}",
                            s.delta_tau_rms.iter().sum::<f64>() / s.delta_tau_rms.len().max(1) as f64
                        )
                    })
                    .collect();
                t.rows.push(Row {
                    cells: std::iter::once("mean RMS Δτ (N·m)".to_string()).chain(dtau).collect(),
                    verdict: Verdict::Data,
                    reason: "Figs. 4.5–4.6 call HIMPC smoothest; see docs/results-ch4.md".into(),
                });
                let cost: Vec<String> = v
                    .iter()
                    .map(|s| {
                        s.cost.tasks.iter().map(|(_, x)| format!("{x:.0}")).collect::<Vec<_>>().join(" / ")
                    })
                    .collect();
                t.rows.push(Row { cells: std::iter::once("costs (4.36) L1 / L2".to_string()).chain(cost).collect(), verdict: Verdict::Data, reason: "Fig. 4.7 has HIMPC lowest; here the encoder noise in ẍ dominates (docs/results-ch4.md)".into() });
            }
            sec.tables.push(t);
            let r = ["ch4-rt1-osf", "ch4-rt1-hqp", "ch4-rt1-tdeosf", "ch4-rt1-himpc"];
            c.figure(
                &mut sec,
                "fig4.3.png",
                "RT1 task errors (Fig. 4.3)",
                &r,
                &["OSF", "HQP", "TDEOSF", "HIMPC"],
                &["ee_xy.x_err", "ee_xy.y_err", "q1.q0_err"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.4.png",
                "RT1, TDE-based methods (Fig. 4.4)",
                &["ch4-rt1-tdeosf", "ch4-rt1-hiqp", "ch4-rt1-himpc"],
                &["TDEOSF", "HIQP", "HIMPC"],
                &["ee_xy.x_err", "ee_xy.y_err", "q1.q0_err"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.5.png",
                "RT1 torques, 2–4 s (Figs. 4.5, 4.6)",
                &["ch4-rt1-tdeosf", "ch4-rt1-hiqp", "ch4-rt1-himpc"],
                &["TDEOSF", "HIQP", "HIMPC"],
                &["tau0_cmd", "tau1_cmd", "tau2_cmd"],
                &[],
                Some((2.0, 4.0)),
            );
        }
        "ch4-s2" => {
            sec.claim = Some(format!(
                "{}: RT2 — {}; RT3 — {}",
                d.str("ch4_s2", "source"),
                d.str("ch4_s2", "rt2"),
                d.str("ch4_s2", "rt3")
            ));
            let mut t = Table {
                caption: "Status of each run against the dissertation's outcome (null-space methods fail on RT2; only HIMPC/HIQP start RT3).".into(),
                header: vec!["run".into(), "expected".into(), "simulation".into(), "L1 RMS x, y (m)".into(), "velocity excess (rad/s)".into()],
                rows: vec![],
            };
            for (rt, cn, expect_ok) in [
                ("rt2", "osf", false),
                ("rt2", "tdeosf", false),
                ("rt2", "hqp", true),
                ("rt2", "hiqp", true),
                ("rt2", "himpc", true),
                ("rt3", "osf", false),
                ("rt3", "tdeosf", false),
                ("rt3", "hqp", false),
                ("rt3", "hiqp", true),
                ("rt3", "himpc", true),
            ] {
                let n = format!("ch4-{rt}-{cn}");
                match c.get(&n) {
                    Ok(s) => {
                        // Runs: runs to the end (the dissertation's claim; an excess of the
                        // limits is in its own column and said below); fails: diverges or fails.
                        let ok = if expect_ok { s.ran_to_end() } else { s.stopped() };
                        t.rows.push(Row {
                            cells: vec![
                                format!("{} {}", rt.to_uppercase(), cn.to_uppercase()),
                                if expect_ok { "runs".into() } else { "fails".into() },
                                s.status.clone(),
                                if s.simulated_time > 0.0 {
                                    format!("{}, {}", e(s.rms[0]), e(s.rms[1]))
                                } else {
                                    "—".into()
                                },
                                if s.simulated_time > 0.0 {
                                    e(s.violations.velocity.max_excess)
                                } else {
                                    "—".into()
                                },
                            ],
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: match (ok, s.status.as_str()) {
                                (_, "limits_violated") => format!(
                                    "ran to the end, beyond the health tolerance of its limits: {}",
                                    s.status_detail.clone().unwrap_or_default()
                                ),
                                (true, _) => String::new(),
                                _ => d.reason("ch4-s2"),
                            },
                        });
                    }
                    Err(er) => t.rows.push(failed_row(vec![n], er)),
                }
            }
            let mut h = Table {
                caption: "Dynamic consistency: level-1 RMS under RT2 over RT1 (the dissertation: HIMPC's level 1 nearly unaffected, HQP's degraded). Verdict: HIMPC ≤ 2×, HQP > 2×.".into(),
                header: vec!["controller".into(), "RT2 / RT1 level-1 RMS".into()],
                rows: vec![],
            };
            for (cn, expect_small) in [("hqp", false), ("himpc", true)] {
                match (c.get(&format!("ch4-rt1-{cn}")), c.get(&format!("ch4-rt2-{cn}"))) {
                    (Ok(a), Ok(b)) => {
                        let r = (b.rms[0] / a.rms[0]).max(b.rms[1] / a.rms[1]);
                        let ok = (r <= 2.0) == expect_small;
                        h.rows.push(Row {
                            cells: vec![cn.to_uppercase(), format!("×{r:.2}")],
                            verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                            reason: if ok { String::new() } else { d.reason("ch4-s2") },
                        });
                    }
                    (Err(er), _) | (_, Err(er)) => h.rows.push(failed_row(vec![cn.to_uppercase()], er)),
                }
            }
            sec.tables.push(t);
            sec.tables.push(h);
            let l2 = ["HQP", "HIMPC"];
            c.figure(
                &mut sec,
                "fig4.9.png",
                "RT2 task errors (Fig. 4.9)",
                &["ch4-rt2-hqp", "ch4-rt2-himpc"],
                &l2,
                &["ee_xy.x_err", "ee_xy.y_err", "q1.q0_err"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.10.png",
                "Level 1 under RT1 and RT2 (Fig. 4.10)",
                &["ch4-rt1-himpc", "ch4-rt2-himpc", "ch4-rt1-hqp", "ch4-rt2-hqp"],
                &["HIMPC RT1", "HIMPC RT2", "HQP RT1", "HQP RT2"],
                &["ee_xy.x_err", "ee_xy.y_err"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.11.png",
                "RT2 torques and bounds (Fig. 4.11)",
                &["ch4-rt2-hqp", "ch4-rt2-himpc"],
                &l2,
                &["tau0_cmd", "tau1_cmd", "tau2_cmd"],
                &[(0, 4.0), (0, -4.0), (1, 4.0), (1, -4.0), (2, 4.0), (2, -4.0)],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.12.png",
                "RT2 joint velocities and bounds (Fig. 4.12)",
                &["ch4-rt2-hqp", "ch4-rt2-himpc"],
                &l2,
                &["v0", "v1", "v2"],
                &[(0, 1.745), (0, -1.745), (1, 1.745), (1, -1.745), (2, 1.745), (2, -1.745)],
                None,
            );
            c.figure(
                &mut sec,
                "fig4.14.png",
                "RT3 from the straight arm (Figs. 4.13–4.14)",
                &["ch4-rt3-himpc", "ch4-rt3-hiqp"],
                &["HIMPC", "HIQP"],
                &["ee_xy.x_err", "ee_xy.y_err", "q1.q0_err"],
                &[],
                None,
            );
        }
        "ch4-iiwa" => {
            sec.claim = Some(format!("{}: {}", d.str("ch4_iiwa", "source"), d.str("ch4_iiwa", "claim")));
            let mut t = Table {
                caption: "iiwa14 on RT4. Verdicts: OSF, TDEOSF, HQP unstable or unable to run (status not ok); HIMPC runs with level-1 RMS below 1 mm. The last two rows are an analysis run and a labelled variant, not the dissertation's.".into(),
                header: vec!["controller".into(), "status".into(), "TCP RMS x, y, z (m)".into(), "velocity excess (rad/s)".into()],
                rows: vec![],
            };
            for (n, label, rule) in [
                ("ch4-rt4-osf", "OSF", 0),
                ("ch4-rt4-tdeosf", "TDEOSF", 0),
                ("ch4-rt4-hqp", "HQP", 0),
                ("ch4-rt4-himpc", "HIMPC", 1),
                ("ch4-rt4-levels12-himpc", "HIMPC, levels 1–2 (analysis)", 2),
                ("ch4-rt4-levels12-himpc-null-damping", "levels 1–2 + null damping (variant)", 2),
            ] {
                match c.get(n) {
                    Ok(s) => {
                        let l1 = s.rms.iter().take(3).fold(0.0f64, |m, x| m.max(*x));
                        let (verdict, reason) = match rule {
                            0 if s.stopped() => (Verdict::Agrees, String::new()),
                            1 if s.status == "ok" && l1 < 1e-3 => (Verdict::Agrees, String::new()),
                            2 => (Verdict::Data, "not in the dissertation".into()),
                            _ => (Verdict::Differs, d.reason("ch4-iiwa")),
                        };
                        t.rows.push(Row {
                            cells: vec![
                                label.into(),
                                s.status.clone(),
                                if s.simulated_time > 0.0 {
                                    s.rms.iter().take(3).map(|x| e(*x)).collect::<Vec<_>>().join(", ")
                                } else {
                                    "—".into()
                                },
                                if s.simulated_time > 0.0 {
                                    e(s.violations.velocity.max_excess)
                                } else {
                                    "—".into()
                                },
                            ],
                            verdict,
                            reason,
                        });
                    }
                    Err(er) => t.rows.push(failed_row(vec![label.into()], er)),
                }
            }
            sec.tables.push(t);
            c.figure(
                &mut sec,
                "fig4.17.png",
                "iiwa14, RT4 task errors (Fig. 4.17)",
                &["ch4-rt4-himpc", "ch4-rt4-levels12-himpc", "ch4-rt4-levels12-himpc-null-damping"],
                &["HIMPC 3 levels", "levels 1-2", "levels 1-2 + null damping (variant)"],
                &["tcp_xyz.x_err", "tcp_xyz.y_err", "tcp_xyz.z_err", "tcp_rot.oz_err"],
                &[],
                None,
            );
            c.figure(
                &mut sec,
                "rt4-wrist.png",
                "iiwa14, RT4: wrist joint velocities and their limits",
                &["ch4-rt4-himpc", "ch4-rt4-hqp"],
                &["HIMPC", "HQP"],
                &["v4", "v6"],
                &[(0, 2.269), (0, -2.269), (1, 2.356), (1, -2.356)],
                Some((0.0, 3.0)),
            );
        }
        _ => {
            sec.claim = Some(format!(
                "{}: computed with the criteria of `tdectl table44 --help`",
                d.str("table_4_4", "source")
            ));
            let props = table44::evaluate(c.done);
            let names = table44::CONTROLLERS;
            let mut t = Table {
                caption: "✓/× from the runs (dissertation in brackets); evidence per cell in results.json. Verdict: the row equals the dissertation's.".into(),
                header: std::iter::once("property".to_string()).chain(names.iter().map(|x| x.to_uppercase())).collect(),
                rows: vec![],
            };
            for (p, row) in props.iter().zip(table44::dissertation()) {
                let mark = |b: bool| if b { "✓" } else { "×" };
                let same = (0..4).all(|i| p.values[i] == row[i]);
                t.rows.push(Row {
                    cells: std::iter::once(p.name.to_string())
                        .chain(
                            (0..4).map(|i| {
                                format!("{} ({}) — {}", mark(p.values[i]), mark(row[i]), p.evidence[i])
                            }),
                        )
                        .collect(),
                    verdict: if same { Verdict::Agrees } else { Verdict::Differs },
                    reason: if same { String::new() } else { d.reason("table4.4") },
                });
            }
            sec.tables.push(t);
        }
    }
    for (name, done) in c.done.iter().filter(|(n, _)| jobs_for(id, &[]).iter().any(|j| &j.name == *n)) {
        if let Some(err) = &done.error {
            sec.failed_runs.push(format!("{name}: {err}"));
        }
    }
    sec.failed_runs.sort();
    sec
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.list {
        for (id, title, source) in EXPERIMENTS {
            outln!("{id:<14} {title} ({source})");
        }
        return Ok(crate::Outcome::Healthy);
    }
    for id in &args.only {
        if !EXPERIMENTS.iter().any(|(i, _, _)| i == id) {
            let ids: Vec<&str> = EXPERIMENTS.iter().map(|(i, _, _)| *i).collect();
            return Err(CliError::input(format!(
                "--only {id}: no such experiment (ids: {})",
                ids.join(", ")
            )));
        }
    }
    if args.jobs == Some(0) {
        return Err(CliError::input("--jobs 0: need at least one"));
    }
    let ids: Vec<&str> = EXPERIMENTS
        .iter()
        .map(|(i, _, _)| *i)
        .filter(|i| args.only.is_empty() || args.only.iter().any(|o| o == i))
        .collect();
    let data = Data::load()?;
    let overrides: Vec<String> = if args.quick { vec!["duration=2.0".into()] } else { vec![] };
    // Every job of every selected experiment, each once.
    let mut jobs: Vec<Job> = Vec::new();
    for id in &ids {
        for j in jobs_for(id, &overrides) {
            if !jobs.iter().any(|k| k.name == j.name) {
                jobs.push(j);
            }
        }
    }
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
        ids.len(),
        jobs.len(),
        if args.quick { " (quick: 2 s each)" } else { "" }
    );
    let done = batch::run(&jobs, loaded, &out.join("runs"), args.jobs, true, true)?;
    let img = out.join("img");
    let ctx = Ctx { done: &done, data: &data, img: &img, quick: args.quick };
    let mut sections: Vec<Section> = ids.iter().map(|id| evaluate(id, &ctx)).collect();
    for (sec, id) in sections.iter_mut().zip(&ids) {
        sec.tables.push(health_table(&jobs_for(id, &overrides), &done));
    }
    let count = |v: Verdict| {
        sections.iter().flat_map(|s| &s.tables).flat_map(|t| &t.rows).filter(|r| r.verdict == v).count()
    };
    let stats = format!(
        "{} experiments, {} runs in {:.0} s on {} cores: {} rows agree, {} differ, {} failed.",
        ids.len(),
        jobs.len(),
        started.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        count(Verdict::Agrees),
        count(Verdict::Differs),
        count(Verdict::Failed)
    );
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
    let results =
        serde_json::json!({"quick": args.quick, "summary": stats, "experiments": sections, "runs": runs});
    let write = |name: &str, text: String| {
        tdectl_experiments::write_atomically(&out.join(name), text.as_bytes())
            .map_err(|e| CliError { code: 1, message: format!("{}: {e}", out.join(name).display()) })
    };
    write("results.json", serde_json::to_string_pretty(&results).expect("finite"))?;
    write("index.md", write_md(&sections, args.quick, &stats))?;
    write("index.html", write_html(&sections, args.quick, &stats, "experiments/"))?;
    // One page per experiment too (shorter to read, and to screenshot).
    std::fs::create_dir_all(out.join("experiments"))
        .map_err(|e| CliError { code: 1, message: format!("{}: {e}", out.join("experiments").display()) })?;
    for sec in &sections {
        let page = write_html(std::slice::from_ref(sec), args.quick, &stats, "").replace(
            &format!("<a href=\"{0}.html\">{0}</a>", sec.id),
            "<a href=\"../index.html\">all experiments</a>",
        );
        write(&format!("experiments/{}.html", sec.id), page)?;
    }
    report.commit()?;
    outln!("{stats}");
    outln!("wrote {}/index.html, index.md, results.json", args.out.display());
    // Every experiment evaluated is a result, whatever it found; a run that could not be
    // evaluated (no summary, or a row marked failed) is not.
    Ok(crate::Outcome::all(done.values().map(|d| d.summary.is_some()).chain([count(Verdict::Failed) == 0])))
}
