//! The stock Franka Panda URDF (example-robot-data, `tests/data/panda/`): it loads (its finger
//! mimic joint resolved), and with both fingers locked its 7-joint arm matches Pinocchio's
//! `buildReducedModel` (fixture written by `tools/gen_panda_fixture.py`).
//!
//! Error measure: ‖x − y‖∞ / max(1, ‖y‖∞) per quantity and case, at most 1e-12.

use std::path::PathBuf;
use tdectl_model::*;

use crate::pinocchio_fixtures::repo_root;

fn panda_path() -> PathBuf {
    repo_root().join("crates/model/tests/data/panda/panda.urdf")
}

fn parsed() -> urdf::UrdfRobot {
    urdf::parse(&std::fs::read_to_string(panda_path()).unwrap()).unwrap()
}

#[test]
fn stock_panda_loads_with_its_mimic_finger_fixed() {
    let model = Model::from_urdf_file(panda_path()).unwrap();
    let names: Vec<&str> = model.joint_names().collect();
    assert_eq!(names.len(), 8, "{names:?}");
    assert_eq!(names[7], "panda_finger_joint1");
    assert!(!names.contains(&"panda_finger_joint2"));
    let robot = parsed();
    let m = robot.joints.iter().find(|j| j.name == "panda_finger_joint2").unwrap().mimic.clone().unwrap();
    assert_eq!((m.joint.as_str(), m.multiplier, m.offset), ("panda_finger_joint1", 1.0, 0.0));
}

#[test]
fn locked_panda_matches_pinocchio_reduced_model() {
    crate::example_robots::assert_agrees("panda_locked.json", "crates/model/tests/data/panda/panda.urdf");
}

#[test]
fn locking_the_leader_moves_the_mimic_follower_with_it() {
    // Both fingers at 0.04 m: locking only the leader gives the same model as locking both.
    let robot = parsed();
    let one = Model::from_urdf_locked(&robot, &[("panda_finger_joint1", 0.04)]).unwrap();
    let both =
        Model::from_urdf_locked(&robot, &[("panda_finger_joint1", 0.04), ("panda_finger_joint2", 0.04)])
            .unwrap();
    let apart = Model::from_urdf_locked(&robot, &[("panda_finger_joint1", 0.0)]).unwrap();
    let q = [0.1, -0.3, 0.2, -1.5, 0.1, 1.2, 0.4];
    let (mut d1, mut d2, mut d3) = (Data::new(&one), Data::new(&both), Data::new(&apart));
    let m1 = crba(&one, &mut d1, &q).unwrap().clone();
    let m2 = crba(&both, &mut d2, &q).unwrap().clone();
    let m3 = crba(&apart, &mut d3, &q).unwrap().clone();
    assert!((&m1 - &m2).abs().max() < 1e-15, "{m1} vs {m2}");
    assert!((&m1 - &m3).abs().max() > 1e-6, "moving the fingers changes M(q)");
}

/// Joints to lock and their positions.
type Locks<'a> = &'a [(&'a str, f64)];

#[test]
fn lock_errors_name_the_joint_and_the_value() {
    let robot = parsed();
    let cases: [(Locks, &[&str]); 5] = [
        (
            &[("panda_finger_joint9", 0.01)],
            &["panda_finger_joint9", "0.01", "no joint of that name", "panda_joint1"],
        ),
        (
            &[("panda_finger_joint1", 0.5)],
            &["panda_finger_joint1", "0.5", "outside the joint's limits [0, 0.04]"],
        ),
        (&[("panda_joint1", f64::NAN)], &["panda_joint1", "NaN", "not finite"]),
        (&[("panda_hand_joint", 0.0)], &["panda_hand_joint", "already fixed"]),
        (&[("panda_joint1", 0.1), ("panda_joint1", 0.2)], &["panda_joint1", "0.2", "twice"]),
    ];
    for (locks, needles) in cases {
        let e = Model::from_urdf_locked(&robot, locks).unwrap_err();
        assert!(matches!(e, ModelError::Lock { .. }), "{e:?}");
        let msg = e.to_string();
        for n in needles {
            assert!(msg.contains(n), "{msg:?} lacks {n:?}");
        }
    }
}

#[test]
fn locking_every_joint_of_a_serial_arm_but_one() {
    let robot = parsed();
    let locks = [
        ("panda_joint2", -0.1),
        ("panda_joint3", 0.2),
        ("panda_joint4", -1.0),
        ("panda_joint5", 0.3),
        ("panda_joint6", 1.5),
        ("panda_joint7", 0.7),
        ("panda_finger_joint1", 0.02),
    ];
    let model = Model::from_urdf_locked(&robot, &locks).unwrap();
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["panda_joint1"]);
    // Revolute about the vertical: gravity does no work on it.
    let mut data = Data::new(&model);
    assert!(gravity_torque(&model, &mut data, &[0.3]).unwrap()[0].abs() < 1e-12);
    assert!(crba(&model, &mut data, &[0.3]).unwrap()[(0, 0)] > 0.0);
}

#[test]
fn xacro_sources_are_refused_with_the_command_to_expand_them() {
    let dir = std::env::temp_dir().join(format!("tdectl-xacro-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("panda.urdf.xacro");
    std::fs::write(&file, "<robot name=\"p\"><link name=\"a\"/></robot>").unwrap();
    let msg = Model::from_urdf_file(&file).unwrap_err().to_string();
    assert!(msg.contains("is a xacro file") && msg.contains("> "), "{msg}");
    assert!(
        msg.contains(&format!("`xacro {} > {}.urdf`", file.display(), dir.join("panda").display())),
        "{msg}"
    );
    for text in [
        r#"<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="p"><xacro:arm/></robot>"#,
        r#"<robot name="p"><link name="a"/><xacro:include filename="b.xacro"/></robot>"#,
        r#"<robot name="p"><link name="${prefix}a"/></robot>"#,
        r#"<robot name="p"><link name="$(arg x)"/></robot>"#,
    ] {
        let plain = dir.join("robot.urdf");
        std::fs::write(&plain, text).unwrap();
        let msg = Model::from_urdf_file(&plain).unwrap_err().to_string();
        assert!(msg.contains(&format!("{} is a xacro file", plain.display())), "{text}: {msg}");
        assert!(msg.contains("expand it with `xacro"), "{msg}");
        let msg = Model::from_urdf_str(text).unwrap_err().to_string();
        assert!(msg.contains("is a xacro file") && msg.contains("`xacro FILE > FILE.urdf`"), "{msg}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
