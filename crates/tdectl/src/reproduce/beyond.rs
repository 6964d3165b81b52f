//! Beyond the dissertation — ours, not the dissertation's (docs/beyond.md): each extension beside
//! the literal method on the experiment it answers. RT4 from the singular start with an unmodelled
//! 0.5 kg payload (the literal HIMPC; configuration-aware TDE on three perturbed models with the
//! joint damping of the lowest level and the TDE-error margin), Ch. 3 S4 with the margin, S1 with IMPC's terminal
//! cost beside TDC, and Table 2.1's IBS with the adaptive TDE inertia on ideal encoders.

use super::report::{failed_row, Row, Section, Table};
use super::{with, Ctx};
use crate::batch::Job;
use tdectl_experiments::Summary;

const PAYLOAD: &str = "plant.payload=[{frame=\"tcp\",mass=0.5}]";
const EXTENDED: &[&str] = &[
    "controller.tde_inertia=\"model\"",
    "controller.model=\"perturbed\"",
    "controller.model_scale=0.6",
    "controller.joint_damping=10.0",
    "controller.joint_damping_from=3",
    "controller.tde_margin=2",
];
const SEEDS: [u64; 3] = [1, 2, 3];

/// (run name, row label, variant, scenario, overrides).
type Case = (String, &'static str, String, (&'static str, &'static str), Vec<String>);

fn cases() -> Vec<Case> {
    let rt4 = crate::scenario_file!("ch4/rt4-himpc");
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let mut v: Vec<Case> = vec![(
        "bd-rt4-literal".into(),
        "RT4 + 0.5 kg",
        "the dissertation's HIMPC".into(),
        rt4,
        s(&[PAYLOAD]),
    )];
    for seed in SEEDS {
        let mut o = s(&[PAYLOAD]);
        o.extend(s(EXTENDED));
        o.push(format!("seed={seed}"));
        v.push((
            format!("bd-rt4-ext-{seed}"),
            "RT4 + 0.5 kg",
            format!("0.6·M̂(q) perturbed (seed {seed}) + joint damping 10 in level 3 + margin (ours)"),
            rt4,
            o,
        ));
    }
    let s4 = crate::scenario_file!("ch3/s4-impc");
    v.push(("bd-s4-literal".into(), "Ch. 3 S4", "the dissertation's IMPC".into(), s4, vec![]));
    v.push((
        "bd-s4-margin".into(),
        "Ch. 3 S4",
        "IMPC + TDE-error margin (ours)".into(),
        s4,
        s(&["controller.tde_margin=1"]),
    ));
    v.push(("bd-s1-tdc".into(), "Ch. 3 S1", "TDC".into(), crate::scenario_file!("ch3/s1-tdc"), vec![]));
    let s1 = crate::scenario_file!("ch3/s1-impc");
    v.push(("bd-s1-impc".into(), "Ch. 3 S1", "the dissertation's IMPC".into(), s1, vec![]));
    v.push((
        "bd-s1-terminal".into(),
        "Ch. 3 S1",
        "IMPC + terminal cost (ours)".into(),
        s1,
        s(&["controller.terminal_cost=true"]),
    ));
    let ibs = crate::scenario_file!("ch2/table2.1-ibs");
    let ideal = "sensors.quantization=0.0";
    v.push((
        "bd-ibs-literal".into(),
        "Table 2.1 IBS, ideal encoders",
        "the dissertation's M̄".into(),
        ibs,
        s(&[ideal]),
    ));
    v.push((
        "bd-ibs-adaptive".into(),
        "Table 2.1 IBS, ideal encoders",
        "adaptive TDE inertia (ours)".into(),
        ibs,
        s(&[ideal, "controller.tde_inertia=\"adaptive\""]),
    ));
    v
}

pub(super) fn jobs(o: &[String]) -> Vec<Job> {
    cases()
        .into_iter()
        .map(|(name, _, _, file, extra)| {
            let e: Vec<&str> = extra.iter().map(|s| s.as_str()).collect();
            Job::new(name, file, &with(o, &e))
        })
        .collect()
}

/// RMS of the first three coordinates (level 1 for RT4, joints otherwise), in the run's units.
fn rms(s: &Summary) -> String {
    let v: Vec<String> = s.rms.iter().take(3).map(|r| format!("{r:.2e}")).collect();
    format!("{} {}", v.join(", "), s.units.first().map_or("", |u| u.as_str()))
}

pub(super) fn evaluate(c: &Ctx) -> Section {
    let mut sec = c.section();
    sec.claim = Some("not a claim of the dissertation: the extensions of docs/beyond.md (configuration-aware and adaptive TDE, joint damping in the lower HIMPC levels, state limits tightened by the measured TDE error, IMPC with a terminal cost) beside the literal method — ours".into());
    let mut t = Table::new(
        "runs",
        "Each extension beside the literal method: status, RMS of the first three coordinates (RT4: the TCP, m; otherwise the joints, rad), the worst velocity excess (rad/s, with its time beyond the limit), the average cost (3.63) where the scenario has one. Measured: the dissertation has no such numbers. RT4's three extended runs are three perturbed nominal models (seeds 1–3); tools/beyond_seeds.py runs twenty.",
        &["experiment", "variant", "status", "RMS", "velocity excess", "cost (3.63)"],
    );
    t.label_cells = 2;
    t.judged = false;
    for (name, label, variant, _, _) in cases() {
        let mut cells = vec![label.to_string(), variant];
        match c.get(&name) {
            Ok(s) => {
                let v = &s.violations.velocity;
                cells.push(s.status.split(' ').next().unwrap_or("").trim_end_matches(':').to_string());
                cells.push(rms(s));
                cells.push(format!("{:.3} ({:.3} s)", v.max_excess, v.time_beyond));
                cells.push(s.cost.joint.map_or("—".into(), |j| format!("{j:.3}")));
                let note = format!("{name}: {}", s.status);
                t.rows.push(Row::measured(cells, note));
            }
            Err(e) => {
                cells.extend(["—".to_string(), "—".into(), "—".into(), "—".into()]);
                t.rows.push(failed_row(cells, e));
            }
        }
    }
    sec.tables.push(t);
    sec
}
