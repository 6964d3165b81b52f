//! Chapter 2: AISMC on the planar arm — Table 2.1 (four controllers, four payloads), its LQR term
//! (Fig. 2.9) and its barrier function against the one of [88] (Figs. 2.10–2.12).

use super::report::{d2, failed_row, ratio_ok, Row, Section, Table, Verdict};
use super::{with, Ctx};
use crate::batch::Job;
use std::collections::HashMap;

/// Table 2.1's controllers, in its order, and their scenario files.
const TABLE21_CONTROLLERS: [&str; 4] = ["abs", "asmc", "ibs", "aismc"];

/// Table 2.1's payloads (g).
const TABLE21_GRAMS: [u32; 4] = [0, 200, 500, 1000];

/// The run of controller `cn` with `g` grams at the end effector.
fn table21_run(cn: &str, g: u32) -> String {
    format!("ch2-table2.1-{cn}-{g}g")
}

/// Every controller of Table 2.1 at every payload.
pub(super) fn table21_jobs(o: &[String]) -> Vec<Job> {
    let files = [
        crate::scenario_file!("ch2/table2.1-abs"),
        crate::scenario_file!("ch2/table2.1-asmc"),
        crate::scenario_file!("ch2/table2.1-ibs"),
        crate::scenario_file!("ch2/table2.1-aismc"),
    ];
    let mut v = Vec::new();
    for (c, f) in TABLE21_CONTROLLERS.into_iter().zip(files) {
        for g in TABLE21_GRAMS {
            let p = if g == 0 {
                "plant.payload=[]".to_string()
            } else {
                format!("plant.payload=[{{frame = \"ee\", mass = {}}}]", g as f64 / 1000.0)
            };
            v.push(Job::new(table21_run(c, g), f, &with(o, &[&p])));
        }
    }
    v
}

/// Table 2.1: AISMC ≪ ASMC < IBS ≪ ABS, AISMC flat in payload; the RMS table, the ordering, and
/// the tracking errors of Fig. 2.4.
pub(super) fn table21(c: &Ctx) -> Section {
    let mut sec = c.section();
    let d = c.data;
    sec.claim =
        Some(format!("{}: AISMC ≪ ASMC < IBS ≪ ABS, AISMC flat in payload", d.str("table_2_1", "source")));
    let rms = table21_rms(c);
    let ordering = table21_ordering(c);
    sec.tables.push(rms);
    sec.tables.push(ordering);
    let runs = TABLE21_CONTROLLERS.map(|cn| table21_run(cn, 0));
    let runs = runs.each_ref().map(|r| r.as_str());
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
    sec
}

/// Table 2.1 itself: a row per joint and controller, every payload within a factor 2.
fn table21_rms(c: &Ctx) -> Table {
    let d = c.data;
    let mut t = Table {
        caption: "RMS tracking error (10⁻² deg), simulation (dissertation). Verdict: every payload within a factor 2 of the dissertation's value.".into(),
        header: vec!["joint".into(), "controller".into(), "0 g".into(), "200 g".into(), "500 g".into(), "1000 g".into()],
        rows: vec![],
    };
    for j in 0..3 {
        for cn in TABLE21_CONTROLLERS {
            let diss = d.rows("table_2_1", cn);
            let mut cells = vec![format!("{}", j + 1), cn.to_uppercase()];
            let mut ok = true;
            let mut fail = None;
            for (p, g) in TABLE21_GRAMS.iter().enumerate() {
                match c.get(&table21_run(cn, *g)) {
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
                None => {
                    Row { cells, verdict: Verdict::Differs, reason: d.reason(&format!("ch2-table2.1.{cn}")) }
                }
            });
        }
    }
    t
}

/// The ordering claim, per joint and payload.
fn table21_ordering(c: &Ctx) -> Table {
    let mut o = Table {
        caption: "The ordering AISMC < ASMC < IBS < ABS at every payload (computed).".into(),
        header: vec!["joint".into(), "holds at".into()],
        rows: vec![],
    };
    for j in 0..3 {
        let mut holds = 0;
        for g in TABLE21_GRAMS {
            let v: Option<Vec<f64>> = TABLE21_CONTROLLERS
                .iter()
                .map(|cn| c.get(&table21_run(cn, g)).ok().map(|s| s.rms[j]))
                .collect();
            if let Some(v) = v {
                if v[3] < v[1] && v[1] < v[2] && v[2] < v[0] {
                    holds += 1;
                }
            }
        }
        o.rows.push(Row::judged(
            vec![format!("{}", j + 1), format!("{holds} of 4 payloads")],
            holds == 4,
            || c.data.reason("ch2-table2.1.asmc"),
        ));
    }
    o
}

/// Fig. 2.9's runs: with and without the LQR term, gains k = 3 and 8, in the table's order.
const LQR_RUNS: [&str; 4] = ["ch2-lqr-lqr-k3", "ch2-lqr-lqr-k8", "ch2-lqr-nolqr-k3", "ch2-lqr-nolqr-k8"];

/// AISMC with and without LQR at k₁ = k₂ = 3 and 8.
pub(super) fn lqr_jobs(o: &[String]) -> Vec<Job> {
    let f = crate::scenario_file!("ch2/lqr");
    let mut v = Vec::new();
    for lqr in [true, false] {
        for k in [3, 8] {
            let (a, b, c) =
                (format!("controller.lqr={lqr}"), format!("controller.k1={k}"), format!("controller.k2={k}"));
            v.push(Job::new(
                format!("ch2-lqr-{}-k{k}", if lqr { "lqr" } else { "nolqr" }),
                f,
                &with(o, &[&a, &b, &c]),
            ));
        }
    }
    v
}

/// Fig. 2.9: with its LQR term AISMC hardly depends on the gains; the RMS of each run, the three
/// claims computed from them, the errors.
pub(super) fn lqr(c: &Ctx) -> Section {
    let mut sec = c.section();
    let d = c.data;
    sec.claim = Some(format!("{}: {}", d.str("ch2_lqr", "source"), d.str("ch2_lqr", "claim")));
    let mut t = Table {
        caption: "RMS tracking error (10⁻² deg). Verdicts: with LQR the two gains within 1.5× of each other on every joint; without LQR, k = 3 worse than k = 8; LQR better than no LQR at k = 3.".into(),
        header: vec!["scheme".into(), "joint 1".into(), "joint 2".into(), "joint 3".into()],
        rows: vec![],
    };
    let mut rms: HashMap<&str, Vec<f64>> = HashMap::new();
    for n in LQR_RUNS {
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
    let claims = lqr_claims(c, &rms);
    sec.tables.push(t);
    sec.tables.push(claims);
    c.figure(
        &mut sec,
        "fig2.9.png",
        "AISMC with and without LQR (Fig. 2.9)",
        &LQR_RUNS,
        &["LQR k=3", "LQR k=8", "no LQR k=3", "no LQR k=8"],
        &["e0", "e1", "e2"],
        &[],
        None,
    );
    sec
}

/// The claims of Fig. 2.9 from the runs' RMS (no row when a run is missing).
fn lqr_claims(c: &Ctx, rms: &HashMap<&str, Vec<f64>>) -> Table {
    let mut claims = Table {
        caption: "The claims of Fig. 2.9 (computed).".into(),
        header: vec!["claim".into(), "measured".into()],
        rows: vec![],
    };
    let [lqr3, lqr8, nolqr3, nolqr8] = LQR_RUNS.map(|n| rms.get(n));
    let (Some(a), Some(b), Some(x), Some(y)) = (lqr3, lqr8, nolqr3, nolqr8) else { return claims };
    let same = (0..3).all(|j| a[j].max(b[j]) / a[j].min(b[j]) <= 1.5);
    let worse = (0..3).all(|j| x[j] > y[j]);
    let better = (0..3).all(|j| a[j] < x[j]);
    let joined = |f: &dyn Fn(usize) -> String, sep: &str| (0..3).map(f).collect::<Vec<_>>().join(sep);
    for (claim, ok, m) in [
        (
            "with LQR, k = 3 and 8 alike",
            same,
            joined(&|j| format!("{:.2}×", a[j].max(b[j]) / a[j].min(b[j])), ", "),
        ),
        (
            "without LQR, k = 3 worse than k = 8",
            worse,
            joined(&|j| format!("{:.2} vs {:.2}", d2(x[j]), d2(y[j])), "; "),
        ),
        ("LQR better at k = 3", better, joined(&|j| format!("{:.2} vs {:.2}", d2(a[j]), d2(x[j])), "; ")),
    ] {
        claims.rows.push(Row::judged(vec![claim.into(), m], ok, || c.data.reason("ch2-lqr")));
    }
    claims
}

/// The proposed PSDBF at ϖ = 0.5, 0.0004, 0.0002 and the one of [88] at ϖ = 0.02.
pub(super) fn barrier_jobs(o: &[String]) -> Vec<Job> {
    let f = crate::scenario_file!("ch2/barrier-proposed");
    let mut v: Vec<Job> = ["0.5", "0.0004", "0.0002"]
        .iter()
        .map(|b| {
            Job::new(
                format!("ch2-barrier-proposed-{b}"),
                f,
                &with(o, &[&format!("controller.setting_bound={b}")]),
            )
        })
        .collect();
    v.push(Job::new("ch2-barrier-psdbf88-0.02", crate::scenario_file!("ch2/barrier-psdbf88"), o));
    v
}

/// Sec. 2.4.2: the PSDBF of [88] goes unstable at ϖ = 0.02 (Fig. 2.10), the proposed one stays
/// stable at every ϖ (Fig. 2.12); the status of each run, the sliding variables.
pub(super) fn barrier(c: &Ctx) -> Section {
    let mut sec = c.section();
    let d = c.data;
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
                let rms = s.rms.iter().map(|x| format!("{:.2}", d2(*x))).collect::<Vec<_>>().join(", ");
                t.rows.push(Row::judged(vec![bar.into(), w.into(), s.status.clone(), rms], ok, || {
                    d.reason("ch2-barrier.psdbf88")
                }));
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
    sec
}
