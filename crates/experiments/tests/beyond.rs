//! The extensions beyond the dissertation (docs/beyond.md): configuration-aware TDE with a
//! perturbed nominal model (full M̂(q) or its diagonal), and HIMPC's joint damping in every
//! level. Each is labelled in the summary; the literal method stays the default.

use std::path::PathBuf;
use tdectl_experiments::controllers::{perturbed_model, PERTURBED_COM, PERTURBED_INERTIA, PERTURBED_MASS};
use tdectl_experiments::*;
use tdectl_model::robots;

fn run(file: &str, overrides: &[&str]) -> Summary {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(file);
    let loaded = load_scenario(&path, &o).unwrap_or_else(|e| panic!("{file}: {e}"));
    run_scenario_unwritten(&loaded).unwrap_or_else(|e| panic!("{file}: {e}"))
}

#[test]
fn a_perturbed_model_is_physical_within_its_bounds_and_drawn_from_its_seed() {
    let model = robots::load("iiwa14").unwrap();
    let a = perturbed_model(&model, 1).unwrap();
    assert_eq!(a.nv(), model.nv());
    let again = perturbed_model(&model, 1).unwrap();
    let other = perturbed_model(&model, 2).unwrap();
    let mut moved = 0;
    for b in 0..model.joints().len() {
        let (i, p) = (model.body_inertia(b), a.body_inertia(b));
        assert_eq!(p, again.body_inertia(b), "body {b}: the same seed, the same model");
        if i.mass <= 0.0 {
            assert_eq!(p, i);
            continue;
        }
        assert_ne!(p, other.body_inertia(b), "body {b}: another seed, another model");
        let r = p.mass / i.mass - 1.0;
        assert!(r.abs() <= PERTURBED_MASS + 1e-12, "body {b}: mass ×{}", 1.0 + r);
        let dc = p.com() - i.com();
        assert!(dc.iter().all(|d| d.abs() <= PERTURBED_COM + 1e-12), "body {b}: com moved {dc:?}");
        // About the centre of mass: positive definite, the triangle inequality, each principal
        // moment within ±20 % of the URDF's (the axes kept).
        let ic = |x: &tdectl_model::spatial::Inertia| {
            let sc = tdectl_model::spatial::skew(&x.com());
            x.rotational + sc * sc * x.mass
        };
        let (e0, e1) = (
            nalgebra::SymmetricEigen::new(ic(i)).eigenvalues,
            nalgebra::SymmetricEigen::new(ic(p)).eigenvalues,
        );
        let (mut l0, mut l1) = (e0.as_slice().to_vec(), e1.as_slice().to_vec());
        l0.sort_by(f64::total_cmp);
        l1.sort_by(f64::total_cmp);
        assert!(l1[0] > 0.0 && l1[2] <= l1[0] + l1[1] + 1e-12, "body {b}: {l1:?}");
        let (sum0, sum1): (f64, f64) = (l0.iter().sum(), l1.iter().sum());
        assert!((sum1 / sum0 - 1.0).abs() <= PERTURBED_INERTIA + 1e-9, "body {b}: {l0:?} → {l1:?}");
        moved += 1;
    }
    assert_eq!(moved, 7);
    // Not a uniform scaling: M̂(q)⁻¹M(q) is not a multiple of I.
    let q = [0.1, 1.0, 0.2, 1.0, 0.3, 0.4, 0.5];
    let (mut d0, mut d1) = (tdectl_model::Data::new(&model), tdectl_model::Data::new(&a));
    let m0 = tdectl_model::crba(&model, &mut d0, &q).unwrap().clone();
    let m1 = tdectl_model::crba(&a, &mut d1, &q).unwrap().clone();
    let ratio: Vec<f64> = (0..7).map(|i| m1[(i, i)] / m0[(i, i)]).collect();
    let spread = ratio.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - ratio.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.05, "{ratio:?}");
}

#[test]
fn configuration_aware_tde_is_labelled_an_extension_and_the_diagonal_is_an_option() {
    let file = "scenarios/ch2/table2.1-aismc.toml";
    let literal = run(file, &["duration=1.0"]);
    assert!(literal.diagnostic_options.is_empty());
    let full =
        run(file, &["duration=1.0", "controller.tde_inertia=\"model\"", "controller.model=\"perturbed\""]);
    assert_eq!(full.controller, format!("{}+mhat_perturbed", literal.controller));
    assert!(full.diagnostic_options[0].contains("an extension (ours"), "{:?}", full.diagnostic_options);
    let diag = run(
        file,
        &["duration=1.0", "controller.tde_inertia=\"model_diagonal\"", "controller.model=\"perturbed\""],
    );
    assert_eq!(diag.controller, format!("{}+mhat_perturbed_diagonal", literal.controller));
    assert!(diag.diagnostic_options[0].contains("its diagonal"), "{:?}", diag.diagnostic_options);
    for s in [&full, &diag] {
        assert!(s.ran_to_end() && s.torque_finite && s.max_torque_ratio <= 1.0, "{s:?}");
    }
    assert_ne!(full.rms, diag.rms);
    assert_ne!(full.rms, literal.rms);
    // The scenario's seed draws the model.
    let seed2 = run(
        file,
        &["duration=1.0", "seed=2", "controller.tde_inertia=\"model\"", "controller.model=\"perturbed\""],
    );
    assert_ne!(seed2.rms, full.rms);
    // The exact model stays the diagnostic it was.
    let exact =
        run(file, &["duration=1.0", "controller.tde_inertia=\"model\"", "controller.model=\"exact\""]);
    assert!(exact.diagnostic_options[0].contains("a diagnostic"), "{:?}", exact.diagnostic_options);
}

#[test]
fn joint_damping_in_every_level_restrains_rt4s_wrist_where_the_literal_himpc_runs_away() {
    let file = "scenarios/ch4/rt4-himpc.toml";
    let exact = ["duration=3.0", "controller.tde_inertia=\"model\"", "controller.model=\"exact\""];
    let without = run(file, &exact);
    let with = run(file, &[&exact[..], &["controller.joint_damping=0.1"]].concat());
    let (v0, v1) = (without.violations.velocity.max_excess, with.violations.velocity.max_excess);
    eprintln!("RT4 3 s, exact M̂: velocity excess {v0:.4} → {v1:.4} rad/s with joint damping");
    assert!(v0 > 0.3, "{v0}");
    assert!(v1 < 0.1 * v0, "{v1} vs {v0}");
    let tcp = |s: &Summary| s.rms[..3].iter().cloned().fold(0.0, f64::max);
    assert!(tcp(&with) < 1e-4, "{:?}", with.rms);
    // The literal HIMPC is the default, unchanged.
    let default = run(file, &["duration=0.5"]);
    let off =
        run(file, &["duration=0.5", "controller.joint_damping_kv=10.0", "controller.joint_damping=0.1"]);
    assert_ne!(default.rms, off.rms);
}

#[test]
fn joint_damping_from_level_2_leaves_level_1_as_the_literal_method_tracks_it() {
    // planar3 RT3 starts at the straight arm's singularity, where level 1 needs fast joint
    // motion: damping it in level 1 costs its x error a factor 4; from level 2 on the term
    // moves only what the priority equalities leave free.
    let file = "scenarios/ch4/rt3-himpc.toml";
    let literal = run(file, &["duration=2.0"]);
    let every = run(file, &["duration=2.0", "controller.joint_damping=0.1"]);
    let below =
        run(file, &["duration=2.0", "controller.joint_damping=0.1", "controller.joint_damping_from=2"]);
    eprintln!(
        "RT3 2 s RMS: literal {:?}, every level {:?}, from level 2 {:?}",
        literal.rms, every.rms, below.rms
    );
    assert!(every.rms[0] > 2.0 * literal.rms[0], "{:?} vs {:?}", every.rms, literal.rms);
    for (k, (b, l)) in below.rms[..2].iter().zip(&literal.rms[..2]).enumerate() {
        assert!((b - l).abs() <= 0.02 * l, "level 1 coordinate {k}: {b} vs the literal {l}");
    }
    assert_ne!(below.rms[2], literal.rms[2]);
    // Labelled in the summary; the literal run carries no label.
    assert!(literal.diagnostic_options.is_empty(), "{:?}", literal.diagnostic_options);
    assert!(
        below.diagnostic_options.iter().any(|o| o.contains("from level 2 on") && o.contains("ours")),
        "{:?}",
        below.diagnostic_options
    );
}

#[test]
fn rotor_inertia_in_the_nominal_model_is_what_a_plant_with_armature_needs() {
    // A plant whose rotor inertia (0.1 kg·m² per joint) the URDF model lacks: the exact
    // kinematic model without it leaves RT4's orientation, with `model_armature` it tracks.
    let file = "scenarios/ch4/rt4-himpc.toml";
    let common = [
        "duration=2.0",
        "plant.armature=0.1",
        "controller.tde_inertia=\"model\"",
        "controller.model=\"exact\"",
        "controller.joint_damping=0.1",
        "controller.joint_damping_from=2",
        "controller.tde_margin=2.0",
    ];
    let without = run(file, &common);
    let with = run(file, &[&common[..], &["controller.model_armature=0.1"]].concat());
    let worst = |s: &Summary| s.rms[..6].iter().cloned().fold(0.0, f64::max);
    eprintln!("RT4 2 s, armature 0.1: worst TCP/orientation RMS {} → {}", worst(&without), worst(&with));
    assert!(with.ran_to_end() && with.violations.velocity.max_excess < 1e-3, "{with:?}");
    assert!(worst(&with) < 0.2 * worst(&without), "{:?} vs {:?}", with.rms, without.rms);
    assert!(with.controller.ends_with("_armature"), "{}", with.controller);
    // The key is read only with a nominal model, and checked.
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(file);
    for (over, needle) in [
        (vec!["controller.model_armature=0.1"], "controller.model_armature"),
        (
            vec!["controller.tde_inertia=\"model\"", "controller.model_armature=-0.1"],
            "controller.model_armature[0]",
        ),
        (vec!["controller.tde_inertia=\"model\"", "controller.model_armature=[0.1, 0.1]"], "needs 7 entries"),
        (vec!["controller.tde_inertia=\"adaptive\"", "controller.model_armature=0.1"], "model_armature"),
    ] {
        let over: Vec<String> = over.iter().map(|s| s.to_string()).collect();
        let e = match load_scenario(&path, &over) {
            Ok(l) => check_scenario(&l).err().map(|e| e.to_string()).unwrap_or_default(),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(needle), "{over:?}: {e}");
    }
}

#[test]
fn joint_damping_bad_values_name_the_key() {
    let o = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ch4/rt1-himpc.toml");
    for (over, needle) in [
        (o(&["controller.joint_damping_kv=5.0"]), "controller.joint_damping_kv"),
        (o(&["controller.joint_damping=0.0"]), "joint_damping.weight"),
        (o(&["controller.joint_damping=1.0", "controller.null_damping=10.0"]), "null_damping"),
        (o(&["controller.joint_damping=1.0", "controller.joint_damping_kv=-1.0"]), "joint_damping.kv"),
        (o(&["controller.joint_damping_from=2"]), "controller.joint_damping_from"),
        (o(&["controller.joint_damping=0.1", "controller.joint_damping_from=0"]), "levels count from 1"),
        (
            o(&["controller.joint_damping=0.1", "controller.joint_damping_from=3"]),
            "controller.joint_damping_from = 3: must be a level of the hierarchy, 1 … 2",
        ),
    ] {
        let e = match load_scenario(&path, &over) {
            Ok(l) => check_scenario(&l).err().map(|e| e.to_string()).unwrap_or_default(),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(needle), "{over:?}: {e}");
    }
}

#[test]
fn the_tde_margin_keeps_ch3_s4s_velocity_limit_in_the_plant() {
    let file = "scenarios/ch3/s4-impc.toml";
    let literal = run(file, &[]);
    let margin = run(file, &["controller.tde_margin=1.0"]);
    eprintln!(
        "S4: velocity excess {:.4} rad/s for {:.3} s → {:.4} for {:.3} s; cost (3.63) {:.3} → {:.3}",
        literal.violations.velocity.max_excess,
        literal.violations.velocity.time_beyond,
        margin.violations.velocity.max_excess,
        margin.violations.velocity.time_beyond,
        literal.cost.joint.unwrap(),
        margin.cost.joint.unwrap()
    );
    assert_eq!(literal.status, "limits_violated");
    assert!(literal.violations.velocity.max_excess > 0.01);
    assert_eq!(margin.status, "ok", "{:?}", margin.status_detail);
    assert_eq!(margin.violations.velocity.max_excess, 0.0);
    assert!(margin.diagnostic_options.iter().any(|o| o.starts_with("controller.tde_margin = 1")));
    // The trade-off: joints 1–2 as before, joint 3 (the one at its limit) tracks less well.
    assert!(margin.rms[0] < 1.05 * literal.rms[0] && margin.rms[1] < 1.05 * literal.rms[1]);
    assert!(margin.rms[2] < 2.0 * literal.rms[2]);
    let e = load_scenario(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(file),
        &["controller.tde_margin_window=10".to_string()],
    )
    .map(|l| check_scenario(&l).err().map(|e| e.to_string()).unwrap_or_default())
    .unwrap_or_else(|e| e.to_string());
    assert!(e.contains("controller.tde_margin_window"), "{e}");
}

#[test]
fn rt4_without_velocity_limits_is_held_by_the_joint_damping_of_its_lowest_level() {
    // With the velocity limits removed nothing but the cost restrains the motion the levels
    // above leave free: ρ = 10 in level 3 alone holds it, ρ = 0.1 in every level lets it grow.
    let file = "scenarios/ch4/rt4-himpc.toml";
    let base = [
        "duration=3.0",
        "seed=13",
        "plant.payload=[{frame=\"tcp\",mass=0.5}]",
        "limits.velocity=1000.0",
        "limits.allow_beyond_urdf=true",
        "controller.tde_inertia=\"model\"",
        "controller.model=\"perturbed\"",
        "controller.model_scale=0.6",
        "controller.tde_margin=2.0",
    ];
    let lowest = run(
        file,
        &[&base[..], &["controller.joint_damping=10.0", "controller.joint_damping_from=3"]].concat(),
    );
    let every = run(file, &[&base[..], &["controller.joint_damping=0.1"]].concat());
    eprintln!(
        "RT4 3 s without velocity limits, TCP RMS: ρ = 10 in level 3 {:?}, ρ = 0.1 in every level {:?}",
        &lowest.rms[..3],
        &every.rms[..3]
    );
    assert_eq!(lowest.status, "ok", "{:?}", lowest.status_detail);
    assert!(lowest.warnings.is_empty(), "{:?}", lowest.warnings);
    for k in 0..3 {
        assert!(lowest.rms[k] < 2e-4, "{:?}", lowest.rms);
        assert!(every.rms[k] > 3.0 * lowest.rms[k], "axis {k}: {:?} vs {:?}", every.rms, lowest.rms);
    }
}

#[test]
fn rt4_holds_on_perturbed_models_with_the_extensions_together() {
    // Seed 13's perturbed model puts an eigenvalue of M⁻¹M̂ at 2.26 at q0 (the light last link's
    // centre of mass moved): TDE with M̂ itself is unstable there; scaled by 0.6 it is not.
    let file = "scenarios/ch4/rt4-himpc.toml";
    let base = [
        "duration=3.0",
        "seed=13",
        "plant.payload=[{frame=\"tcp\",mass=0.5}]",
        "controller.tde_inertia=\"model\"",
        "controller.model=\"perturbed\"",
        "controller.joint_damping=0.1",
        "controller.tde_margin=2.0",
    ];
    let unscaled = run(file, &base);
    assert_eq!(unscaled.status.split(' ').next(), Some("diverged"), "{}", unscaled.status);
    let scaled = run(file, &[&base[..], &["controller.model_scale=0.6"]].concat());
    assert_eq!(scaled.status, "ok", "{:?}", scaled.status_detail);
    assert_eq!(scaled.controller, "himpc+mhat_perturbed_x0.6");
    assert!(
        scaled.diagnostic_options.iter().any(|o| o.contains("M̂(q) × 0.6")),
        "{:?}",
        scaled.diagnostic_options
    );
    assert!(scaled.rms[..3].iter().all(|r| *r < 1e-4), "{:?}", scaled.rms);
    assert_eq!(scaled.violations.velocity.max_excess, 0.0);
}

#[test]
fn impc_with_the_terminal_cost_beats_tdc_on_every_joint_of_s1_at_a_tenth_of_its_cost() {
    let tdc = run("scenarios/ch3/s1-tdc.toml", &[]);
    let literal = run("scenarios/ch3/s1-impc.toml", &[]);
    let terminal = run("scenarios/ch3/s1-impc.toml", &["controller.terminal_cost=true"]);
    let (cost, tdc_cost) = (terminal.cost.joint.unwrap(), tdc.cost.joint.unwrap());
    eprintln!(
        "S1 RMS: TDC {:?}, IMPC {:?}, IMPC + P {:?}; cost {tdc_cost:.3} / {:.3} / {cost:.3}",
        tdc.rms,
        literal.rms,
        terminal.rms,
        literal.cost.joint.unwrap()
    );
    assert!(terminal.diagnostic_options.iter().any(|o| o.starts_with("controller.terminal_cost")));
    for j in 0..3 {
        assert!(terminal.rms[j] < tdc.rms[j], "joint {j}: {} vs TDC {}", terminal.rms[j], tdc.rms[j]);
        assert!(terminal.rms[j] < literal.rms[j], "joint {j}");
    }
    assert!(cost <= tdc_cost / 10.0, "{cost} vs {tdc_cost}");
    let dense = run(
        "scenarios/ch3/s1-impc.toml",
        &["controller.terminal_cost=true", "controller.split_joints=false"],
    );
    for j in 0..3 {
        assert!((dense.rms[j] / terminal.rms[j] - 1.0).abs() < 0.02, "{:?} vs {:?}", dense.rms, terminal.rms);
    }
}

#[test]
fn the_adaptive_tde_inertia_learns_on_ideal_encoders_and_is_labelled() {
    let file = "scenarios/ch2/table2.1-ibs.toml";
    let ideal = ["sensors.quantization=0.0"];
    let literal = run(file, &ideal);
    let adaptive = run(file, &[&ideal[..], &["controller.tde_inertia=\"adaptive\""]].concat());
    eprintln!("Table 2.1 IBS, ideal encoders: RMS {:?} → {:?} adaptive", literal.rms, adaptive.rms);
    assert_eq!(adaptive.controller, format!("{}+mhat_adaptive", literal.controller));
    assert!(adaptive.diagnostic_options[0].contains("estimated online"), "{:?}", adaptive.diagnostic_options);
    assert_eq!(adaptive.status, "ok");
    for j in 0..3 {
        assert!(adaptive.rms[j] < 0.8 * literal.rms[j], "joint {j}: {:?} vs {:?}", adaptive.rms, literal.rms);
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(file);
    let o = vec!["controller.tde_inertia=\"adaptive\"".to_string(), "controller.model=\"exact\"".to_string()];
    let e = check_scenario(&load_scenario(&path, &o).unwrap()).unwrap_err().to_string();
    assert!(e.contains("controller.tde_inertia") && e.contains("uses no model"), "{e}");
}
