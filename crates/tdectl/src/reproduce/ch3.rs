//! Chapter 3: IMPC on the planar arm — Scenario 1 against TDC and TSMC (Table 3.2), Scenarios
//! 2–5 with tightened limits (Table 3.1), the horizon (Scenario 6) and the sampling period
//! (Fig. 3.10).

use super::report::{d2, e, failed_row, NoneOr as _, Row, Section, Table, Verdict};
use super::{with, Ctx};
use crate::batch::Job;
use tdectl_experiments::Summary;

/// Scenario 1's controllers, in Table 3.2's order.
const S1_CONTROLLERS: [&str; 3] = ["tdc", "tsmc", "impc"];

/// TDC, TSMC and IMPC on the joint sinusoids.
pub(super) fn scenario1_jobs(o: &[String]) -> Vec<Job> {
    vec![
        Job::new("ch3-s1-tdc", crate::scenario_file!("ch3/s1-tdc"), o),
        Job::new("ch3-s1-tsmc", crate::scenario_file!("ch3/s1-tsmc"), o),
        Job::new("ch3-s1-impc", crate::scenario_file!("ch3/s1-impc"), o),
    ]
}

/// Table 3.2: IMPC tracks better than TDC and TSMC at a far lower cost (3.63); the table, the
/// errors (Fig. 3.1), the torques (Fig. 3.2) and IMPC's time per step (Fig. 3.3).
pub(super) fn scenario1(c: &Ctx) -> Section {
    let mut sec = c.section();
    sec.claim = Some(format!(
        "{}: IMPC tracks better than TDC and TSMC with a far lower cost (3.63)",
        c.data.str("table_3_2", "source")
    ));
    sec.tables.push(scenario1_table(c));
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
    sec
}

/// Table 3.2: the RMS per joint (the ranking of the three is the dissertation's) and the cost.
fn scenario1_table(c: &Ctx) -> Table {
    let d = c.data;
    let runs: Vec<Result<&Summary, String>> =
        S1_CONTROLLERS.iter().map(|cn| c.get(&format!("ch3-s1-{cn}"))).collect();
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
        let diss: Vec<f64> = S1_CONTROLLERS
            .iter()
            .map(|cn| d.nums("table_3_2", cn).get(j).copied().unwrap_or(f64::NAN))
            .collect();
        match runs.iter().map(|r| r.as_ref().map(|s| d2(s.rms[j]))).collect::<Result<Vec<f64>, _>>() {
            Ok(sim) => {
                let cells = std::iter::once(format!("{}", j + 1))
                    .chain(sim.iter().zip(&diss).map(|(s, d)| format!("{s:.2} ({d})")))
                    .collect();
                t.rows.push(Row::judged(cells, rank(&sim) == rank(&diss), || d.reason("ch3-s1.rms")));
            }
            Err(e) => t.rows.push(failed_row(vec![format!("{}", j + 1)], e.clone())),
        }
    }
    t.rows.push(scenario1_cost(c, &runs));
    t
}

/// The cost (3.63) row: IMPC's far lowest (under half the others'); the values themselves differ,
/// which the reason says whatever the verdict.
fn scenario1_cost(c: &Ctx, runs: &[Result<&Summary, String>]) -> Row {
    let d = c.data;
    let diss = d.nums("table_3_2", "cost");
    match runs
        .iter()
        .map(|r| r.as_ref().map(|s| s.cost.joint.unwrap_or(f64::NAN)))
        .collect::<Result<Vec<f64>, _>>()
    {
        Ok(sim) => {
            let ok = sim[2] < 0.5 * sim[0].min(sim[1]);
            Row {
                cells: std::iter::once("cost (3.63)".to_string())
                    .chain(sim.iter().zip(&diss).map(|(s, d)| format!("{} ({d})", e(*s))))
                    .collect(),
                verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                reason: format!(
                    "IMPC's cost far lowest: {}; the values differ: {}",
                    if ok { "yes" } else { "no" },
                    d.reason("ch3-s1.cost")
                ),
            }
        }
        Err(e) => failed_row(vec!["cost (3.63)".into()], e.clone()),
    }
}

/// One of Scenarios 2–5 (Table 3.1): IMPC on Scenario 1's reference with tightened limits, shown
/// beside Scenario 1.
struct Limits {
    /// The run and its scenario file.
    run: &'static str,
    file: (&'static str, &'static str),
    /// Its label in the figure, and the figure's file.
    label: &'static str,
    figure: &'static str,
    /// |q| ≤ q rad, |q̇| ≤ v rad/s, |τ| ≤ tau N·m.
    q: f64,
    v: f64,
    tau: f64,
    /// The figure's columns, and its lines (column, value) at the limit that scenario tightens.
    columns: &'static [&'static str],
    hlines: &'static [(usize, f64)],
}

/// Scenario 2: the torque limit 2 N·m (Fig. 3.4).
const S2: Limits = Limits {
    run: "ch3-s2-impc",
    file: crate::scenario_file!("ch3/s2-impc"),
    label: "S2",
    figure: "ch3-s2.png",
    q: 2.0,
    v: 2.0,
    tau: 2.0,
    columns: &["e0", "e1", "e2", "tau0_cmd"],
    hlines: &[(3, 2.0), (3, -2.0)],
};

/// Scenario 3: the position limit 1.1 rad (Fig. 3.5).
const S3: Limits = Limits {
    run: "ch3-s3-impc",
    file: crate::scenario_file!("ch3/s3-impc"),
    label: "S3",
    figure: "ch3-s3.png",
    q: 1.1,
    v: 2.0,
    tau: 4.0,
    columns: &["e0", "e2", "q2", "tau2_cmd"],
    hlines: &[(2, 1.1)],
};

/// Scenario 4: the velocity limit 0.8 rad/s (Fig. 3.6).
const S4: Limits = Limits {
    run: "ch3-s4-impc",
    file: crate::scenario_file!("ch3/s4-impc"),
    label: "S4",
    figure: "ch3-s4.png",
    q: 2.0,
    v: 0.8,
    tau: 4.0,
    columns: &["e2", "v2", "tau2_cmd"],
    hlines: &[(1, 0.8), (1, -0.8)],
};

/// Scenario 5: 1.1 rad and 2 N·m at once (Fig. 3.7).
const S5: Limits = Limits {
    run: "ch3-s5-impc",
    file: crate::scenario_file!("ch3/s5-impc"),
    label: "S5",
    figure: "ch3-s5.png",
    q: 1.1,
    v: 2.0,
    tau: 2.0,
    columns: &["e0", "e2", "q2", "tau2_cmd"],
    hlines: &[(2, 1.1)],
};

pub(super) fn scenario2_jobs(o: &[String]) -> Vec<Job> {
    limits_jobs(&S2, o)
}

pub(super) fn scenario2(c: &Ctx) -> Section {
    limits(&S2, c)
}

pub(super) fn scenario3_jobs(o: &[String]) -> Vec<Job> {
    limits_jobs(&S3, o)
}

pub(super) fn scenario3(c: &Ctx) -> Section {
    limits(&S3, c)
}

pub(super) fn scenario4_jobs(o: &[String]) -> Vec<Job> {
    limits_jobs(&S4, o)
}

pub(super) fn scenario4(c: &Ctx) -> Section {
    limits(&S4, c)
}

pub(super) fn scenario5_jobs(o: &[String]) -> Vec<Job> {
    limits_jobs(&S5, o)
}

pub(super) fn scenario5(c: &Ctx) -> Section {
    limits(&S5, c)
}

/// Scenario 1's IMPC (the figure's reference) and the scenario's.
fn limits_jobs(l: &Limits, o: &[String]) -> Vec<Job> {
    vec![Job::new("ch3-s1-impc", crate::scenario_file!("ch3/s1-impc"), o), Job::new(l.run, l.file, o)]
}

/// Table 3.1: IMPC keeps the tightened limits; the excess beyond each, and the scenario beside
/// Scenario 1 (Figs. 3.4–3.7).
fn limits(l: &Limits, c: &Ctx) -> Section {
    let mut sec = c.section();
    sec.claim =
        Some(format!("{}: {}", c.data.str("ch3_limits", "source"), c.data.str("ch3_limits", "claim")));
    sec.tables.push(limits_table(l, c));
    let caption = format!("{} beside Scenario 1 ({})", sec.title, sec.source);
    c.figure(
        &mut sec,
        l.figure,
        &caption,
        &["ch3-s1-impc", l.run],
        &["S1", l.label],
        l.columns,
        l.hlines,
        None,
    );
    sec
}

/// The run's RMS, its excess beyond each limit (torque never; position and velocity by at most
/// 5 %), and its status when not ok.
fn limits_table(l: &Limits, c: &Ctx) -> Table {
    let (q, v, tau) = (l.q, l.v, l.tau);
    let mut t = Table {
        caption: format!("IMPC with |q| ≤ {q} rad, |q̇| ≤ {v} rad/s, |τ| ≤ {tau} N·m. Verdicts: torque never beyond its limit; position and velocity beyond theirs by at most 5 %."),
        header: vec!["quantity".into(), "simulation".into()],
        rows: vec![],
    };
    let s = match c.get(l.run) {
        Ok(s) => s,
        Err(e) => {
            t.rows.push(failed_row(vec![l.run.to_string()], e));
            return t;
        }
    };
    let vi = &s.violations;
    t.rows.push(Row::data(
        vec![
            "RMS joints 1–3 (10⁻² deg)".into(),
            s.rms.iter().map(|x| format!("{:.2}", d2(*x))).collect::<Vec<_>>().join(", "),
        ],
        "",
    ));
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
        t.rows.push(Row::judged(vec![label.into(), format!("{}, {time:.3}", e(x))], ok, || {
            c.data.reason("ch3-limits")
        }));
    }
    if s.stopped() {
        t.rows.push(failed_row(
            vec!["status".into(), s.status.clone()],
            s.status_detail.clone().unwrap_or_default(),
        ));
    } else if s.status != "ok" {
        // Ran to the end beyond its limits: measured, and said.
        t.rows.push(Row::data(
            vec!["status".into(), s.status.clone()],
            s.status_detail.clone().unwrap_or_default(),
        ));
    }
    t
}

/// Scenarios 1 and 3 with the horizons N = 8, 12, 15.
pub(super) fn horizons_jobs(o: &[String]) -> Vec<Job> {
    let mut v = Vec::new();
    for (s, f) in [("s1", crate::scenario_file!("ch3/s1-impc")), ("s3", crate::scenario_file!("ch3/s3-impc"))]
    {
        for n in [8, 12, 15] {
            v.push(Job::new(format!("ch3-s6-{s}-n{n}"), f, &with(o, &[&format!("controller.horizon={n}")])));
        }
    }
    v
}

/// Scenario 6 (Figs. 3.8–3.9): a longer horizon does not make IMPC worse; a table per scenario,
/// a figure per scenario.
pub(super) fn horizons(c: &Ctx) -> Section {
    let mut sec = c.section();
    sec.claim = Some(format!("{}: {}", c.data.str("ch3_s6", "source"), c.data.str("ch3_s6", "claim")));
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
                    let ok = prev.as_ref().is_none_or_compat(|p| (0..3).all(|j| r.rms[j] <= 1.05 * p[j]));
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
    sec
}

/// Scenario 1's IMPC with Tₛ = 1, 5, 10, 20 ms.
pub(super) fn sampling_periods_jobs(o: &[String]) -> Vec<Job> {
    [1, 5, 10, 20]
        .iter()
        .map(|ms| {
            let t = format!("sample_time={}", *ms as f64 / 1000.0);
            Job::new(format!("ch3-ts-{ms}ms"), crate::scenario_file!("ch3/s1-impc"), &with(o, &[&t]))
        })
        .collect()
}

/// Fig. 3.10: IMPC's error grows with Tₛ and oscillates at 20 ms; the status and RMS at each.
pub(super) fn sampling_periods(c: &Ctx) -> Section {
    let mut sec = c.section();
    let d = c.data;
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
                let ok =
                    if ms == 20 { prev.is_some_and(|p| s.rms[0] > 2.0 * p) } else { s.ran_to_end() && grows };
                t.rows.push(Row {
                    cells: [format!("{ms} ms"), s.status.clone()]
                        .into_iter()
                        .chain(s.rms.iter().map(|x| format!("{:.2}", d2(*x))))
                        .collect(),
                    verdict: if ok { Verdict::Agrees } else { Verdict::Differs },
                    // At 20 ms the dissertation's oscillation is analysed, whatever the verdict.
                    reason: if ms == 20 && s.ran_to_end() { d.reason("ch3-ts") } else { String::new() },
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
    sec
}
