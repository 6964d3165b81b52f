//! `tdectl demo`: what the project can show before the reproduction lands — the built-in robots,
//! the TDE stability margin ρ(I − M⁻¹M̄) of the dissertation's M̄ over each workspace, the speed
//! of the dynamics, and Tables 2.1 and 3.2 (with Scenarios 2–5) beside the dissertation's.

use crate::dissertation::Data as Dissertation;
use crate::run::{describe, to_cli};
use crate::CliError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tdectl_experiments::{parse_scenario, run_scenario, LoadedScenario, RunOptions, Summary};
use tdectl_model::analysis::tde_condition;
use tdectl_model::{aba, crba, frame_jacobian, rnea, robots, Data, Payload};

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Random configurations per TDE check.
    #[arg(long, default_value_t = 2000)]
    samples: usize,
    /// Seed of the random configurations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where the example closed-loop runs are written.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// Skip the example closed-loop runs and the Chapter 2 table.
    #[arg(long)]
    no_runs: bool,
    /// Skip the Chapter 2–4 tables (43 runs).
    #[arg(long)]
    no_table: bool,
}

/// The example scenarios, compiled in so the demo runs from any directory.
const EXAMPLES: [(&str, &str); 3] = [
    ("planar3-pd-sinusoid", include_str!("../../../scenarios/planar3-pd-sinusoid.toml")),
    ("planar3-pd-setpoint", include_str!("../../../scenarios/planar3-pd-setpoint.toml")),
    ("iiwa14-pd-waypoints", include_str!("../../../scenarios/iiwa14-pd-waypoints.toml")),
];

/// Table 2.1's scenarios (compiled in), run for each payload of the table.
const TABLE_2_1: [(&str, &str); 4] = [
    ("abs", include_str!("../../../scenarios/ch2/table2.1-abs.toml")),
    ("asmc", include_str!("../../../scenarios/ch2/table2.1-asmc.toml")),
    ("ibs", include_str!("../../../scenarios/ch2/table2.1-ibs.toml")),
    ("aismc", include_str!("../../../scenarios/ch2/table2.1-aismc.toml")),
];

const PAYLOADS_G: [u32; 4] = [0, 200, 500, 1000];

/// Chapter 3's scenarios (compiled in): Scenario 1 for the three controllers, 2–5 for IMPC.
const CHAPTER_3: [(&str, &str); 7] = [
    ("s1-tdc", include_str!("../../../scenarios/ch3/s1-tdc.toml")),
    ("s1-tsmc", include_str!("../../../scenarios/ch3/s1-tsmc.toml")),
    ("s1-impc", include_str!("../../../scenarios/ch3/s1-impc.toml")),
    ("s2-impc", include_str!("../../../scenarios/ch3/s2-impc.toml")),
    ("s3-impc", include_str!("../../../scenarios/ch3/s3-impc.toml")),
    ("s4-impc", include_str!("../../../scenarios/ch3/s4-impc.toml")),
    ("s5-impc", include_str!("../../../scenarios/ch3/s5-impc.toml")),
];

fn print_chapter_4(props: &[crate::table44::Property], runs: &[(String, Summary)], data: &Dissertation) {
    outln!("== Table 4.3 in simulation: RT1 (planar3), RMSE, simulation (dissertation)");
    outln!("   {:<8} {:>24} {:>24} {:>22}", "", "x_EE (m)", "y_EE (m)", "q1 (deg)");
    for c in ["osf", "tdeosf", "hqp", "himpc"].iter() {
        let Some((_, s)) = runs.iter().find(|(n, _)| *n == format!("ch4-rt1-{c}")) else { continue };
        let d = data.nums("table_4_3", c);
        let d = [
            d.first().copied().unwrap_or(f64::NAN),
            d.get(1).copied().unwrap_or(f64::NAN),
            d.get(2).copied().unwrap_or(f64::NAN),
        ];
        let q1 = s.rms.get(2).copied().unwrap_or(f64::NAN).to_degrees();
        outln!(
            "   {:<8} {:>11.2e} ({:>9.2e}) {:>11.2e} ({:>9.2e}) {:>9.3} ({:>9.3})",
            c.to_uppercase(),
            s.rms[0],
            d[0],
            s.rms[1],
            d[1],
            q1,
            d[2]
        );
    }
    for rt in ["rt2", "rt3", "rt4"] {
        let line: Vec<String> = ["osf", "tdeosf", "hqp", "himpc"]
            .iter()
            .filter_map(|c| runs.iter().find(|(n, _)| *n == format!("ch4-{rt}-{c}")))
            .map(|(n, s)| format!("{}: {}", n.trim_start_matches("ch4-"), s.status))
            .collect();
        outln!("   {}", line.join("; "));
    }
    crate::table44::print(props);
    outln!("   (docs/results-ch4.md explains every difference, and what HIMPC does on RT4)\n");
}

/// Chapter 3's runs, in `CHAPTER_3` order.
fn chapter_3(out: &Path) -> Result<Vec<Summary>, CliError> {
    let results: Vec<Result<Summary, CliError>> = CHAPTER_3
        .par_iter()
        .map(|(name, text)| {
            let scenario =
                parse_scenario(text, &[], &format!("scenarios/ch3/{name}.toml")).map_err(to_cli)?;
            let run_name = format!("ch3-{name}");
            let loaded = LoadedScenario { scenario, name: run_name.clone(), base_dir: PathBuf::from(".") };
            run_scenario(&loaded, &RunOptions::new(out.join(run_name), false)).map_err(to_cli)
        })
        .collect();
    let runs = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    if let Some(s) = runs.iter().find(|s| s.stopped()) {
        return Err(CliError { code: 1, message: format!("{}: {}", s.scenario, s.status) });
    }
    Ok(runs)
}

fn print_chapter_3(runs: &[Summary], data: &Dissertation) {
    outln!(
        "== Table 3.2 in simulation: Scenario 1, RMS tracking error (10⁻² deg), simulation (dissertation)"
    );
    outln!("   {:>8} {:>18} {:>18} {:>18}", "", "TDC", "TSMC", "IMPC");
    let ctrl = ["tdc", "tsmc", "impc"];
    let diss: Vec<Vec<f64>> = (0..3)
        .map(|j| ctrl.iter().map(|c| data.nums("table_3_2", c).get(j).copied().unwrap_or(f64::NAN)).collect())
        .collect();
    let cost = data.nums("table_3_2", "cost");
    for (j, row) in diss.iter().enumerate() {
        let cells: Vec<String> = (0..3)
            .map(|c| format!("{:>7.2} ({:>7.2})", runs[c].rms[j].to_degrees() * 100.0, row[c]))
            .collect();
        outln!("   joint {}  {}", j + 1, cells.join("  "));
    }
    let costs: Vec<String> = (0..3)
        .map(|c| {
            format!(
                "{:>7.3} ({:>7.3})",
                runs[c].cost.joint.unwrap_or(f64::NAN),
                cost.get(c).copied().unwrap_or(f64::NAN)
            )
        })
        .collect();
    outln!("   cost (3.63) {}", costs.join("  "));
    outln!("== Scenarios 1–5 (Table 3.1 limits), IMPC: RMS (10⁻² deg) and the largest limit excess");
    for s in &runs[2..] {
        let v = &s.violations;
        let rms: Vec<String> = s.rms.iter().map(|e| format!("{:>7.2}", e.to_degrees() * 100.0)).collect();
        outln!(
            "   {:<13} RMS {}   excess q {:.1e} rad, q̇ {:.1e} rad/s, τ {:.1e} N·m   step p50 {:.1} µs",
            s.scenario,
            rms.join(" "),
            v.position.max_excess,
            v.velocity.max_excess,
            v.torque.max_excess,
            s.step_time_us.p50
        );
    }
    outln!("   (docs/results-ch3.md explains every difference)\n");
}

/// Table 2.1 in simulation: RMS in 10⁻² deg, [joint][controller][payload].
fn table_2_1(out: &Path) -> Result<[[[f64; 4]; 4]; 3], CliError> {
    let jobs: Vec<(usize, usize)> = (0..4).flat_map(|c| (0..4).map(move |p| (c, p))).collect();
    let results: Vec<Result<Summary, CliError>> = jobs
        .par_iter()
        .map(|&(c, p)| {
            let (name, text) = TABLE_2_1[c];
            let payload = match PAYLOADS_G[p] {
                0 => "plant.payload=[]".to_string(),
                g => format!("plant.payload=[{{frame = \"ee\", mass = {}}}]", f64::from(g) / 1000.0),
            };
            let scenario = parse_scenario(text, &[payload], &format!("scenarios/ch2/table2.1-{name}.toml"))
                .map_err(to_cli)?;
            let run_name = format!("ch2-table2.1-{name}-{}g", PAYLOADS_G[p]);
            let loaded = LoadedScenario { scenario, name: run_name.clone(), base_dir: PathBuf::from(".") };
            run_scenario(&loaded, &RunOptions::new(out.join(run_name), false)).map_err(to_cli)
        })
        .collect();
    let mut table = [[[0.0; 4]; 4]; 3];
    for (&(c, p), r) in jobs.iter().zip(results) {
        let s = r?;
        if s.stopped() {
            return Err(CliError { code: 1, message: format!("{}: {}", s.scenario, s.status) });
        }
        for (joint, rms) in table.iter_mut().zip(&s.rms) {
            joint[c][p] = rms.to_degrees() * 100.0;
        }
    }
    Ok(table)
}

fn print_table_2_1(t: &[[[f64; 4]; 4]; 3], data: &Dissertation) {
    outln!("== Table 2.1 in simulation: RMS tracking error (10⁻² deg), simulation (dissertation)");
    for (j, joint) in t.iter().enumerate() {
        outln!("   joint {}   {:>18} {:>18} {:>18} {:>18}", j + 1, "ABS", "ASMC", "IBS", "AISMC");
        for (p, g) in PAYLOADS_G.iter().enumerate() {
            let cells: Vec<String> = (0..4)
                .map(|c| {
                    format!(
                        "{:>7.2} ({:>7.2})",
                        joint[c][p],
                        data.rows("table_2_1", TABLE_2_1[c].0)
                            .get(j)
                            .and_then(|r| r.get(p))
                            .copied()
                            .unwrap_or(f64::NAN)
                    )
                })
                .collect();
            outln!("   {:>5} g  {}", g, cells.join("  "));
        }
    }
    outln!("   (docs/results-ch2.md explains every difference)\n");
}

/// Run the example scenarios; summaries as JSON values.
fn example_runs(out: &Path) -> Result<Vec<(Summary, PathBuf)>, CliError> {
    EXAMPLES
        .iter()
        .map(|(name, text)| {
            let scenario = parse_scenario(text, &[], &format!("scenarios/{name}.toml")).map_err(to_cli)?;
            let loaded = LoadedScenario { scenario, name: name.to_string(), base_dir: PathBuf::from(".") };
            let dir = out.join(name);
            let summary = run_scenario(&loaded, &RunOptions::new(dir.clone(), true)).map_err(to_cli)?;
            Ok((summary, dir))
        })
        .collect()
}

/// (label, M̄ diagonal) choices of the dissertation for each robot.
fn m_bar_choices(robot: &str) -> Vec<(&'static str, Vec<f64>)> {
    match robot {
        "iiwa14" => vec![(
            "Sec. 4.6: M̄ = diag(0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003)",
            vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003],
        )],
        _ => vec![
            ("Ch. 2-3: ḡ = diag(14, 32, 80)", vec![1.0 / 14.0, 1.0 / 32.0, 1.0 / 80.0]),
            ("Ch. 4: M̄ = 0.033 I", vec![0.033; 3]),
        ],
    }
}

fn payloads(robot: &str) -> &'static [f64] {
    match robot {
        "iiwa14" => &[0.0],
        _ => &[0.0, 0.2, 0.5, 1.0], // Table 2.1
    }
}

/// Mean wall time per call of `f` over about 20 ms, ns (a demo figure; BENCHMARKS.md has the
/// criterion numbers).
fn time_ns(mut f: impl FnMut()) -> f64 {
    f();
    let t = Instant::now();
    let mut n = 0u64;
    while t.elapsed().as_millis() < 20 {
        for _ in 0..100 {
            f();
        }
        n += 100;
    }
    t.elapsed().as_nanos() as f64 / n as f64
}

fn robot_report(name: &str, args: &Args) -> Result<Value, CliError> {
    let model = robots::load(name)?;
    let tool = robots::tool_frame(name).expect("built-in robots have a tool frame");
    let tool_id = model.frame_id(tool)?;
    let joints: Vec<Value> = model
        .joints()
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "position_limits_deg": [j.limits.lower.to_degrees(), j.limits.upper.to_degrees()],
                "velocity_limit_deg_s": j.limits.velocity.to_degrees(),
                "effort_limit": j.limits.effort,
                "armature": j.armature,
                "viscous_friction": j.damping,
                "coulomb_friction": j.friction,
            })
        })
        .collect();
    let moving_mass: f64 = (0..model.nv()).map(|i| model.body_inertia(i).mass).sum();

    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut tde = Vec::new();
    for (label, m_bar) in m_bar_choices(name) {
        for &kg in payloads(name) {
            let mut m = model.clone();
            if kg > 0.0 {
                m.attach_payload(tool_id, Payload::point_mass(kg)?)?;
            }
            let mut data = Data::new(&m);
            let (mut worst, mut low, mut high, mut norm) = (0.0f64, f64::INFINITY, f64::INFINITY, 0.0f64);
            let mut violated = 0usize;
            for _ in 0..args.samples {
                let q: Vec<f64> =
                    m.joints().iter().map(|j| rng.gen_range(j.limits.lower..=j.limits.upper)).collect();
                let c = tde_condition(crba(&m, &mut data, &q)?, &m_bar).ok_or_else(|| CliError {
                    code: 1,
                    message: format!("{name}: M(q) not positive definite"),
                })?;
                worst = worst.max(c.spectral_radius);
                low = low.min(c.margin_low());
                high = high.min(c.margin_high());
                norm = norm.max(c.two_norm);
                violated += usize::from(!c.holds());
            }
            tde.push(json!({
                "m_bar": label,
                "payload_kg": kg,
                "max_spectral_radius": worst,
                "min_margin_low": low,
                "min_margin_high": high,
                "max_two_norm": norm,
                "fraction_violated": violated as f64 / args.samples as f64,
                "stable": violated == 0,
            }));
        }
    }

    let mut data = Data::new(&model);
    let n = model.nv();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
    let a = vec![0.5; n];
    let timing = json!({
        "rnea_ns": time_ns(|| { rnea(&model, &mut data, &q, &v, &a).unwrap(); }),
        "crba_ns": time_ns(|| { crba(&model, &mut data, &q).unwrap(); }),
        "aba_ns": time_ns(|| { aba(&model, &mut data, &q, &v, &a).unwrap(); }),
        "frame_jacobian_ns": time_ns(|| { frame_jacobian(&model, &mut data, &q, tool_id).unwrap(); }),
    });
    Ok(json!({
        "robot": name,
        "dof": n,
        "tool_frame": tool,
        "moving_mass_kg": moving_mass,
        "joints": joints,
        "tde_condition": tde,
        "timing": timing,
    }))
}

/// One robot of the tour: its joints, the TDE condition for the dissertation's M̄, the speed of
/// its dynamics.
fn print_robot(r: &Value, samples: usize) {
    outln!(
        "== {} ({} DoF, tool frame '{}', moving mass {:.2} kg)",
        r["robot"].as_str().unwrap(),
        r["dof"],
        r["tool_frame"].as_str().unwrap(),
        r["moving_mass_kg"].as_f64().unwrap()
    );
    outln!(
        "   {:<8} {:>18} {:>10} {:>8} {:>9} {:>7} {:>7}",
        "joint",
        "position (deg)",
        "vel (°/s)",
        "effort",
        "armature",
        "visc",
        "coul"
    );
    for j in r["joints"].as_array().unwrap() {
        let p = &j["position_limits_deg"];
        outln!(
            "   {:<8} {:>8.1} … {:>7.1} {:>10.1} {:>8.1} {:>9.3} {:>7.2} {:>7.2}",
            j["name"].as_str().unwrap(),
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            j["velocity_limit_deg_s"].as_f64().unwrap(),
            j["effort_limit"].as_f64().unwrap(),
            j["armature"].as_f64().unwrap(),
            j["viscous_friction"].as_f64().unwrap(),
            j["coulomb_friction"].as_f64().unwrap()
        );
    }
    outln!(
        "   TDE condition, eigenvalues of M(q)⁻¹M̄ in (0, 2) (ρ(I − M⁻¹M̄) < 1) over {samples} random configurations:\n   max ρ, smallest margins from 0 and from 2, max ‖I − M⁻¹M̄‖₂ (the seed's sufficient bound, Sec. 4.4.3)"
    );
    for t in r["tde_condition"].as_array().unwrap() {
        let verdict = if t["stable"].as_bool().unwrap() {
            "ok".to_string()
        } else {
            format!("VIOLATED in {:.1}% of them", 100.0 * t["fraction_violated"].as_f64().unwrap())
        };
        outln!(
            "     {:<70} payload {:.1} kg: ρ {:.3}, margins {:.3} / {:.3}, ‖·‖₂ {:.3} {verdict}",
            t["m_bar"].as_str().unwrap(),
            t["payload_kg"].as_f64().unwrap(),
            t["max_spectral_radius"].as_f64().unwrap(),
            t["min_margin_low"].as_f64().unwrap(),
            t["min_margin_high"].as_f64().unwrap(),
            t["max_two_norm"].as_f64().unwrap(),
        );
    }
    let tm = &r["timing"];
    outln!(
        "   dynamics per call: RNEA {:.0} ns, CRBA {:.0} ns, ABA {:.0} ns, frame Jacobian {:.0} ns\n",
        tm["rnea_ns"].as_f64().unwrap(),
        tm["crba_ns"].as_f64().unwrap(),
        tm["aba_ns"].as_f64().unwrap(),
        tm["frame_jacobian_ns"].as_f64().unwrap()
    );
}

pub fn run(args: &Args) -> Result<crate::Outcome, CliError> {
    if args.samples == 0 {
        return Err(CliError::input("--samples 0: need at least one configuration"));
    }
    let data = Dissertation::load()?;
    let reports = robots::BUILTIN.iter().map(|r| robot_report(r, args)).collect::<Result<Vec<_>, _>>()?;
    // The runs go into one output directory (written only when there are runs).
    let out =
        if args.no_runs { None } else { Some(tdectl_files::OutputDir::create(&args.out, "demo", &[])?) };
    let dir = out.as_ref().map_or(args.out.clone(), |o| o.path().to_path_buf());
    let mut runs = if args.no_runs { Vec::new() } else { example_runs(&dir)? };
    let table = if args.no_runs || args.no_table { None } else { Some(table_2_1(&dir.join("ch2"))?) };
    let ch3 = if args.no_runs || args.no_table { None } else { Some(chapter_3(&dir.join("ch3"))?) };
    let ch4 =
        if args.no_runs || args.no_table { None } else { Some(crate::table44::compute(&dir.join("ch4"))?) };
    if let Some(out) = out {
        for (_, d) in runs.iter_mut() {
            *d = out.final_path(d);
        }
        out.commit()?;
    }
    if args.json {
        let runs: Vec<Value> = runs
            .iter()
            .map(|(s, d)| json!({"dir": d, "summary": serde_json::to_value(s).expect("summary")}))
            .collect();
        let ch3: Vec<Value> =
            ch3.iter().flatten().map(|s| serde_json::to_value(s).expect("summary")).collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "robots": reports,
                "runs": runs,
                "table_2_1_rms_1e-2_deg": table,
                "chapter_3": ch3,
                "table_4_4": ch4.as_ref().map(|(p, _)| crate::table44::to_json(p)),
                "chapter_4": ch4.iter().flat_map(|(_, r)| r.iter().map(|(_, s)| serde_json::to_value(s).expect("summary"))).collect::<Vec<_>>(),
            }))
            .expect("finite")
        );
        return Ok(crate::Outcome::Healthy);
    }
    outln!("tdectl demo — a short tour (`tdectl reproduce` runs every experiment): the robot models, example runs of the");
    outln!("simulator with a PD test controller, and Chapters 2–4 (Table 2.1; Table 3.2 and Scenarios 1–5;");
    outln!("Tables 4.3 and 4.4) reproduced in simulation beside the dissertation's numbers.\n");
    for r in &reports {
        print_robot(r, args.samples);
    }
    for (summary, dir) in &runs {
        out!("{}", describe(summary, dir));
    }
    if let Some(t) = &table {
        outln!();
        print_table_2_1(t, &data);
    }
    if let Some(c) = &ch3 {
        print_chapter_3(c, &data);
    }
    if let Some((props, runs)) = &ch4 {
        print_chapter_4(props, runs, &data);
    }
    Ok(crate::Outcome::Healthy)
}
