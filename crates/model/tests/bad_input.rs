//! Bad input: every malformed robot description or algorithm argument must give an `Err` of the
//! right `ModelError` variant whose message names the offending element or field and its value,
//! and never a panic (or a hang).
//!
//! The URDF cases start from one valid two-link revolute robot (`VALID`) and change it in one
//! place with [`with`], so each test isolates one defect.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc;
use std::time::Duration;
use tdectl_model::*;

/// A valid robot: base -j1(revolute)-> link1 -j2(revolute)-> link2 -tool_joint(fixed)-> tool,
/// with a massless tool frame and a rotor inertia on j1 only.
const VALID: &str = r#"<?xml version="1.0"?>
<robot name="two_link" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="3" effort="10"/>
    <dynamics damping="0.1" friction="0.2"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="3" effort="5"/>
    <dynamics damping="0.05" friction="0.1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
  <transmission name="j1_trans">
    <joint name="j1"/>
    <actuator name="j1_motor">
      <drake:rotor_inertia value="0.01"/>
      <drake:gear_ratio value="2"/>
    </actuator>
  </transmission>
</robot>
"#;

const LINK2_INERTIAL: &str = r#"    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
"#;
const LINK2_MASS: &str = r#"<mass value="0.8"/>"#;
const LINK2_INERTIA: &str = r#"<inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>"#;
const J2_LIMIT: &str = r#"<limit lower="-1.5" upper="1.5" velocity="3" effort="5"/>"#;
const J2_AXIS: &str = r#"<axis xyz="0 1 0"/>"#;
const J2_OPEN: &str = r#"<joint name="j2" type="revolute">"#;
const J2_DYNAMICS: &str = r#"<dynamics damping="0.05" friction="0.1"/>"#;
const J2_CHILD: &str = r#"<child link="link2"/>"#;
const TOOL_LINK: &str = r#"<link name="tool"/>"#;
const END: &str = "</robot>";

/// `VALID` with the one occurrence of `from` replaced by `to` (fails if `from` is not unique, so
/// a test cannot silently stop testing what it says).
fn with(from: &str, to: &str) -> String {
    assert_eq!(VALID.matches(from).count(), 1, "{from:?} must occur exactly once in VALID");
    VALID.replacen(from, to, 1)
}

/// `VALID` with `extra` inserted just before `</robot>`.
fn with_extra(extra: &str) -> String {
    with(END, &format!("{extra}\n{END}"))
}

/// Call `f`, failing the test (with a clear message) if it panics.
fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(x) => x,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            panic!("{what} panicked instead of returning an error: {msg}")
        }
    }
}

/// Run `f` on another thread, failing the test if it does not finish within `secs` (a hang).
fn within<T: Send + 'static>(secs: u64, what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(catch_unwind(AssertUnwindSafe(f)));
    });
    match rx.recv_timeout(Duration::from_secs(secs)) {
        Ok(Ok(x)) => x,
        Ok(Err(_)) => panic!("{what} panicked"),
        Err(_) => panic!("{what} did not return within {secs} s (hang)"),
    }
}

/// The error of loading `text`; fails if it loads or panics.
fn load_err(text: &str) -> ModelError {
    match no_panic("Model::from_urdf_str", || Model::from_urdf_str(text)) {
        Ok(m) => panic!("expected an error, but the document loaded ({} joints):\n{text}", m.nv()),
        Err(e) => e,
    }
}

/// Assert the `Display` of `e` contains every needle.
fn assert_names(e: &ModelError, needles: &[&str]) {
    let s = e.to_string();
    for n in needles {
        assert!(s.contains(n), "error message {s:?} should contain {n:?}");
    }
}

/// Load `text`, expect `ModelError::Urdf`, and check its message contains `needles`.
fn urdf_err(text: &str, needles: &[&str]) -> ModelError {
    let e = load_err(text);
    assert!(matches!(e, ModelError::Urdf { .. }), "expected ModelError::Urdf, got {e:?}");
    assert_names(&e, needles);
    e
}

// ---------------------------------------------------------------------------------------------
// The valid document

#[test]
fn valid_document_loads() {
    let m = Model::from_urdf_str(VALID).expect("VALID must load");
    assert_eq!(m.name(), "two_link");
    assert_eq!(m.nv(), 2);
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["j1", "j2"]);
    assert_eq!(m.frames().len(), 4);
    // Reflected rotor inertia = rotor · gear².
    assert!((m.joints()[0].armature - 0.04).abs() < 1e-15);
    assert_eq!(m.joints()[1].armature, 0.0);
    let l = m.joints()[1].limits;
    assert_eq!((l.lower, l.upper, l.velocity, l.effort), (-1.5, 1.5, 3.0, 5.0));
    assert_eq!(m.joints()[1].damping, 0.05);
    m.frame_id("tool").expect("tool frame");
}

#[test]
fn massless_tool_frame_on_fixed_joint_is_fine() {
    // A massless link hanging off a fixed joint, even with an explicit zero <inertial>.
    let text = with(
        TOOL_LINK,
        r#"<link name="tool"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#,
    );
    let m = Model::from_urdf_str(&text).expect("massless tool frame must load");
    assert_eq!(m.nv(), 2);
    let f = m.frame(m.frame_id("tool").unwrap()).unwrap();
    assert_eq!(f.body, Some(1));
}

// ---------------------------------------------------------------------------------------------
// Files and names

#[test]
fn missing_file_is_io_error_naming_the_path() {
    let e = no_panic("from_urdf_file", || Model::from_urdf_file("/nonexistent/x.urdf")).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e:?}");
    assert_names(&e, &["/nonexistent/x.urdf"]);
    // Through load_robot too (a .urdf path is taken as a path even if it does not exist).
    let e = robots::load_robot("/nonexistent/x.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e:?}");
    assert_names(&e, &["/nonexistent/x.urdf"]);
}

#[test]
fn unknown_robot_lists_builtins() {
    let e = no_panic("load_robot", || robots::load_robot("no_such_robot")).unwrap_err();
    assert!(matches!(e, ModelError::UnknownRobot { .. }), "{e:?}");
    let mut needles = vec!["no_such_robot"];
    needles.extend(robots::BUILTIN);
    assert_names(&e, &needles);
    let e = robots::load("no_such_robot").unwrap_err();
    assert!(matches!(e, ModelError::UnknownRobot { .. }), "{e:?}");
}

// ---------------------------------------------------------------------------------------------
// XML

#[test]
fn malformed_xml_reports_line() {
    // link1's <inertial> is never closed.
    let text = with("    </inertial>\n  </link>\n  <joint name=\"j2\"", "\n  </link>\n  <joint name=\"j2\"");
    let e = load_err(&text);
    match &e {
        ModelError::Xml { line, column, message } => {
            assert!(*line > 1, "line {line}");
            assert!(*column >= 1);
            assert!(!message.is_empty());
            assert_names(&e, &[&format!("line {line}")]);
        }
        other => panic!("expected ModelError::Xml, got {other:?}"),
    }
    // Truncated document.
    let e = load_err(&VALID[..VALID.len() / 2]);
    assert!(matches!(e, ModelError::Xml { .. }), "{e:?}");
}

#[test]
fn root_element_must_be_robot() {
    let text = with("<robot name=\"two_link\"", "<model name=\"two_link\"").replace("</robot>", "</model>");
    urdf_err(&text, &["<model>", "<robot>"]);
}

// ---------------------------------------------------------------------------------------------
// Attribute values

#[test]
fn non_numeric_attribute() {
    urdf_err(&with(LINK2_MASS, r#"<mass value="abc"/>"#), &["link2", "mass", "abc"]);
}

#[test]
fn wrong_number_count() {
    let e = urdf_err(
        &with(
            r#"<origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis"#,
            r#"<origin xyz="1 2" rpy="0 0 0"/>
    <axis"#,
        ),
        &["j2", "xyz", "1 2", "expected 3", "found 2"],
    );
    let ModelError::Urdf { line, .. } = e else { unreachable!() };
    assert!(line > 0);
    // Too many is as bad as too few.
    urdf_err(&with(J2_AXIS, r#"<axis xyz="0 1 0 0"/>"#), &["j2", "axis", "0 1 0 0", "found 4"]);
}

#[test]
fn nan_and_inf_in_attributes() {
    urdf_err(&with(LINK2_MASS, r#"<mass value="NaN"/>"#), &["link2", "NaN", "not a finite number"]);
    urdf_err(&with(LINK2_MASS, r#"<mass value="inf"/>"#), &["link2", "inf", "not a finite number"]);
    urdf_err(&with(J2_AXIS, r#"<axis xyz="0 -inf 0"/>"#), &["j2", "axis", "-inf"]);
    urdf_err(
        &with(J2_LIMIT, r#"<limit lower="-1.5" upper="1.5" velocity="nan" effort="5"/>"#),
        &["j2", "velocity", "nan"],
    );
    // Overflowing literal: parses to infinity.
    urdf_err(
        &with(LINK2_INERTIA, r#"<inertia ixx="1e999" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>"#),
        &["link2", "ixx", "1e999"],
    );
}

// ---------------------------------------------------------------------------------------------
// Inertial data

/// Loads with the default reader, exactly one warning whose text names every needle; the strict
/// reader refuses it with the same text.
fn warns(text: &str, needles: &[&str]) -> Model {
    let model = no_panic("Model::from_urdf_str", || Model::from_urdf_str(text))
        .unwrap_or_else(|e| panic!("expected it to load with a warning, got {e}"));
    assert_eq!(model.warnings().len(), 1, "{:?}", model.warnings());
    let w = model.warnings()[0].to_string();
    for n in needles {
        assert!(w.contains(n), "warning {w:?} should contain {n:?}");
    }
    let e = Model::from_urdf_str_strict(text).expect_err("the strict reader refuses it");
    assert!(matches!(e, ModelError::Urdf { .. }), "{e:?}");
    assert_names(&e, needles);
    model
}

#[test]
fn revolute_joint_moving_no_inertia_loads_but_forward_dynamics_names_the_joint() {
    let model = warns(&with(LINK2_INERTIAL, ""), &["joint 'j2'", "no <inertial>", "moves no inertia"]);
    assert!(model.warnings()[0].line > 0, "the warning should point at j2's line");
    let mut data = Data::new(&model);
    let n = model.nv();
    let q = vec![0.3; n];
    // M(q) and RNEA stay defined.
    crba(&model, &mut data, &q).unwrap();
    rnea(&model, &mut data, &q, &vec![0.1; n], &vec![0.2; n]).unwrap();
    let e = aba(&model, &mut data, &q, &vec![0.0; n], &vec![0.0; n]).unwrap_err();
    assert!(matches!(&e, ModelError::SingularInertia { joint, .. } if joint == "j2"), "{e:?}");
    assert_names(&e, &["forward dynamics impossible", "singular", "joint 'j2'", "no mass"]);
}

#[test]
fn non_positive_mass() {
    urdf_err(&with(LINK2_MASS, r#"<mass value="-1"/>"#), &["link2", "-1", "positive"]);
    // The value is quoted as written, not re-printed as 300 digits.
    urdf_err(&with(LINK2_MASS, r#"<mass value="-1e300"/>"#), &["link2", "value=\"-1e300\"", "positive"]);
    // Zero mass with non-zero rotational inertia: a warning, the inertia kept.
    warns(&with(LINK2_MASS, r#"<mass value="0"/>"#), &["link 'link2'", "mass value=\"0\"", "zero mass"]);
}

#[test]
fn inertia_not_positive_definite_is_a_warning() {
    warns(
        &with(LINK2_INERTIA, r#"<inertia ixx="-0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>"#),
        &["link 'link2'", "ixx=\"-0.0008\"", "positive definite"],
    );
    // Positive diagonal, but the products of inertia make it indefinite.
    warns(
        &with(LINK2_INERTIA, r#"<inertia ixx="0.006" ixy="0.01" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>"#),
        &["link2", "ixy=\"0.01\"", "positive definite"],
    );
}

#[test]
fn placeholder_inertia_1e_6_is_a_warning() {
    // The placeholder of several example-robot-data robots (ANYmal, Go1, HyQ): every entry 1e-6,
    // a rank-one tensor.
    let text = with(
        LINK2_INERTIA,
        r#"<inertia ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"/>"#,
    );
    let model = warns(&text, &["link 'link2'", "ixx=\"1e-6\"", "not positive definite"]);
    assert!(model.warnings()[0].line > 0);
    let mut data = Data::new(&model);
    let q = vec![0.2; model.nv()];
    aba(&model, &mut data, &q, &vec![0.0; model.nv()], &vec![0.0; model.nv()]).unwrap();
}

#[test]
fn inertia_violating_triangle_inequality_is_a_warning() {
    warns(
        &with(LINK2_INERTIA, r#"<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="3"/>"#),
        &["link2", "izz=\"3\"", "triangle inequality"],
    );
}

#[test]
fn triangle_inequality_missed_by_rounding_is_a_warning() {
    // izz = ixx + iyy + 1e-12 relative: the rounding of a CAD export.
    let izz = 0.0008 + 0.006 + 1e-12 * 0.0068;
    let text = with(
        LINK2_INERTIA,
        &format!(r#"<inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="{izz:e}"/>"#),
    );
    // Within the 1e-9 relative tolerance: no warning at all.
    assert!(Model::from_urdf_str(&text).unwrap().warnings().is_empty());
    // 1e-6 relative beyond: a warning, the values kept.
    let izz = 0.0068 * (1.0 + 1e-6);
    let text = with(
        LINK2_INERTIA,
        &format!(r#"<inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="{izz:e}"/>"#),
    );
    warns(&text, &["link2", "triangle inequality"]);
}

#[test]
fn missing_mass_or_inertia() {
    urdf_err(&with(&format!("      {LINK2_MASS}\n"), ""), &["link2", "<inertial>", "missing <mass>"]);
    urdf_err(&with(&format!("      {LINK2_INERTIA}\n"), ""), &["link2", "<inertial>", "missing <inertia>"]);
    urdf_err(&with(LINK2_MASS, "<mass/>"), &["link2", "<mass>", "'value' is required"]);
    urdf_err(
        &with(LINK2_INERTIA, r#"<inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.006" iyz="0"/>"#),
        &["link2", "<inertia>", "'izz' is required"],
    );
}

// ---------------------------------------------------------------------------------------------
// Tree structure

#[test]
fn duplicate_link_name() {
    urdf_err(&with_extra(r#"  <link name="link1"/>"#), &["link 'link1'", "duplicate link"]);
}

#[test]
fn duplicate_joint_name() {
    urdf_err(
        &with(r#"<joint name="tool_joint" type="fixed">"#, r#"<joint name="j2" type="fixed">"#),
        &["joint 'j2'", "duplicate joint"],
    );
}

#[test]
fn link_child_of_two_joints() {
    urdf_err(
        &with_extra(r#"  <joint name="j3" type="fixed"><parent link="base"/><child link="link2"/></joint>"#),
        &["link 'link2'", "j2", "j3", "child of two joints"],
    );
}

#[test]
fn joint_refers_to_unknown_link() {
    urdf_err(&with(J2_CHILD, r#"<child link="nope"/>"#), &["joint 'j2'", "nope", "no link"]);
    urdf_err(
        &with(r#"<parent link="link1"/>"#, r#"<parent link="link9"/>"#),
        &["joint 'j2'", "parent", "link9", "no link"],
    );
}

#[test]
fn joint_cycle_without_root() {
    // link2 -> base closes the chain base -> link1 -> link2 into a loop: no link is a root.
    let e = urdf_err(
        &with_extra(
            r#"  <joint name="j_back" type="fixed"><parent link="link2"/><child link="base"/></joint>"#,
        ),
        &["cycle"],
    );
    // The message must say where the cycle is.
    assert_names(&e, &["j_back", "j1", "j2"]);
}

#[test]
fn joint_cycle_unreachable_from_root() {
    // A two-link loop a <-> b beside the valid tree (which keeps its root).
    let e = urdf_err(
        &with_extra(
            r#"  <link name="a"/><link name="b"/>
  <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
  <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>"#,
        ),
        &["cycle", "a", "b"],
    );
    assert_names(&e, &["links a, b"]);
}

#[test]
fn several_roots() {
    let e = urdf_err(
        &with_extra(
            r#"  <link name="other_base"/>
  <joint name="other_joint" type="fixed"><parent link="other_base"/><child link="other_tool"/></joint>
  <link name="other_tool"/>"#,
        ),
        &["several root links", "base", "other_base"],
    );
    let ModelError::Urdf { element, .. } = &e else { unreachable!() };
    assert!(element.contains("two_link"), "{element}");
}

#[test]
fn huge_inertia_values_error_without_hanging() {
    // 1e300 overflows inside the eigenvalue computation; it must still end in an error.
    let text = with(
        LINK2_INERTIA,
        r#"<inertia ixx="1e300" ixy="1e300" ixz="1e300" iyy="1e300" iyz="1e300" izz="1e300"/>"#,
    );
    let e = within(10, "loading a 1e300 inertia", move || Model::from_urdf_str(&text)).unwrap_err();
    assert!(matches!(e, ModelError::Urdf { .. }), "{e:?}");
    assert_names(&e, &["link2", "not a plausible link inertia"]);
}

// ---------------------------------------------------------------------------------------------
// Hand-built descriptions: `Model::from_urdf` takes a `UrdfRobot` whose fields are public, so
// it must not rely on `urdf::parse` having checked it.

#[test]
fn from_urdf_with_rotor_inertia_on_unknown_joint() {
    let mut robot = urdf::parse(VALID).unwrap();
    robot.armature.push(("ghost".into(), 0.1));
    let e = no_panic("Model::from_urdf", || Model::from_urdf(&robot)).unwrap_err();
    assert!(matches!(e, ModelError::Urdf { .. }), "{e:?}");
    assert_names(&e, &["ghost", "no joint"]);
}

#[test]
fn from_urdf_without_links() {
    let mut robot = urdf::parse(VALID).unwrap();
    robot.links.clear();
    robot.joints.clear();
    robot.armature.clear();
    let e = no_panic("Model::from_urdf", || Model::from_urdf(&robot)).unwrap_err();
    assert!(matches!(e, ModelError::Urdf { .. }), "{e:?}");
    assert_names(&e, &["two_link", "no links"]);
}

// ---------------------------------------------------------------------------------------------
// Joints

#[test]
fn unsupported_joint_types() {
    for ty in ["floating", "planar"] {
        urdf_err(
            &with(J2_OPEN, &format!(r#"<joint name="j2" type="{ty}">"#)),
            &["joint 'j2'", &format!("type=\"{ty}\""), "unsupported"],
        );
    }
}

#[test]
fn unknown_joint_type() {
    urdf_err(
        &with(J2_OPEN, r#"<joint name="j2" type="hinge">"#),
        &["joint 'j2'", "hinge", "unknown joint type"],
    );
    urdf_err(&with(J2_OPEN, r#"<joint name="j2">"#), &["joint 'j2'", "'type' is required"]);
}

#[test]
fn mimic_joint_is_fixed_at_its_offset() {
    let m = Model::from_urdf_str(&with(
        J2_DYNAMICS,
        &format!(r#"{J2_DYNAMICS}<mimic joint="j1" multiplier="2" offset="0.3"/>"#),
    ))
    .unwrap();
    assert!(!m.joint_names().any(|n| n == "j2"));
    // With its leader locked it sits at multiplier · q_leader + offset: the same model as both
    // joints locked explicitly, and a leader position that puts it beyond its limits is refused.
    let mimic = urdf::parse(&with(
        J2_DYNAMICS,
        &format!(r#"{J2_DYNAMICS}<mimic joint="j1" multiplier="2" offset="0.3"/>"#),
    ))
    .unwrap();
    let plain = urdf::parse(VALID).unwrap();
    let a = Model::from_urdf_locked(&mimic, &[("j1", 0.1)]).unwrap();
    let b = Model::from_urdf_locked(&plain, &[("j1", 0.1), ("j2", 0.5)]).unwrap();
    let c = Model::from_urdf_locked(&plain, &[("j1", 0.1), ("j2", 0.3)]).unwrap();
    let place = |m: &Model| {
        let mut d = Data::new(m);
        forward_kinematics(m, &mut d, &[]).unwrap();
        frame_placement(m, &d, m.frame_id("tool").unwrap()).unwrap().translation
    };
    assert!((place(&a) - place(&b)).norm() < 1e-15);
    assert!((place(&a) - place(&c)).norm() > 1e-3);
    let e = Model::from_urdf_locked(&mimic, &[("j1", 1.0)]).unwrap_err();
    assert!(matches!(e, ModelError::Lock { .. }), "{e:?}");
    assert_names(&e, &["'j1' at 1", "mimic joint 'j2'", "2.3", "[-1.5, 1.5]"]);
}

#[test]
fn bad_mimic() {
    // A mimic that cannot be followed leaves an independent joint (as Pinocchio, which ignores
    // <mimic>, reads it) with a warning naming it; the strict reading refuses it.
    let full = Model::from_urdf_str(VALID).unwrap().nv();
    for (leader, needles) in [
        ("nope", &["joint 'j2'", "mimic", "nope", "no joint of that name", "independent joint"][..]),
        ("j2", &["joint 'j2'", "mimic", "itself", "independent joint"][..]),
    ] {
        let text = with(J2_DYNAMICS, &format!(r#"{J2_DYNAMICS}<mimic joint="{leader}"/>"#));
        let m = Model::from_urdf_str(&text).unwrap();
        assert_eq!(m.nv(), full, "the follower stays a joint");
        let w: Vec<String> = m.warnings().iter().map(|w| w.to_string()).collect();
        assert!(needles.iter().all(|n| w.iter().any(|w| w.contains(n))), "{w:?}");
        let e = Model::from_urdf_str_strict(&text).unwrap_err();
        assert_names(&e, &needles[..needles.len() - 1]);
    }
    urdf_err(
        &with(J2_DYNAMICS, &format!(r#"{J2_DYNAMICS}<mimic joint="j1" multiplier="x"/>"#)),
        &["joint 'j2'", "multiplier", "x"],
    );
    urdf_err(
        &with(J2_DYNAMICS, &format!(r#"{J2_DYNAMICS}<mimic/>"#)),
        &["joint 'j2'", "'joint' is required"],
    );
}

#[test]
fn zero_axis() {
    urdf_err(&with(J2_AXIS, r#"<axis xyz="0 0 0"/>"#), &["joint 'j2'", "xyz=\"0 0 0\"", "non-zero"]);
}

#[test]
fn revolute_without_limit() {
    urdf_err(&with(&format!("    {J2_LIMIT}\n"), ""), &["joint 'j2'", "<limit>"]);
}

#[test]
fn lower_limit_above_upper() {
    urdf_err(
        &with(J2_LIMIT, r#"<limit lower="1" upper="-1" velocity="3" effort="5"/>"#),
        &["j2", "lower=\"1\"", "upper=\"-1\"", "above the upper"],
    );
}

#[test]
fn negative_velocity_or_effort_limit() {
    urdf_err(
        &with(J2_LIMIT, r#"<limit lower="-1.5" upper="1.5" velocity="-3" effort="5"/>"#),
        &["j2", "velocity=\"-3\"", "negative"],
    );
    urdf_err(
        &with(J2_LIMIT, r#"<limit lower="-1.5" upper="1.5" velocity="3" effort="-5"/>"#),
        &["j2", "effort=\"-5\"", "negative"],
    );
}

#[test]
fn negative_damping() {
    urdf_err(
        &with(J2_DYNAMICS, r#"<dynamics damping="-0.05" friction="0.1"/>"#),
        &["j2", "damping=\"-0.05\"", "negative"],
    );
}

// ---------------------------------------------------------------------------------------------
// Transmissions

#[test]
fn rotor_inertia_on_unknown_joint() {
    urdf_err(&with(r#"<joint name="j1"/>"#, r#"<joint name="j7"/>"#), &["j7", "no joint"]);
}

#[test]
fn negative_rotor_inertia() {
    urdf_err(
        &with(r#"<drake:rotor_inertia value="0.01"/>"#, r#"<drake:rotor_inertia value="-0.01"/>"#),
        &["j1_trans", "rotor_inertia", "-0.01", "negative"],
    );
}

// ---------------------------------------------------------------------------------------------
// Frames

#[test]
fn unknown_frame_lists_known_frames() {
    let model = robots::load("planar3").unwrap();
    let e = model.frame_id("nope").unwrap_err();
    assert!(matches!(e, ModelError::UnknownFrame { .. }), "{e:?}");
    let mut needles = vec!["nope"];
    let names: Vec<String> = model.frames().iter().map(|f| f.name.clone()).collect();
    needles.extend(names.iter().map(String::as_str));
    assert_names(&e, &needles);
}

// ---------------------------------------------------------------------------------------------
// Algorithm inputs

type Call = fn(&Model, &mut Data, &[Vec<f64>]) -> Result<()>;

/// An algorithm and the names of its vector arguments, in order.
struct Alg {
    name: &'static str,
    fields: &'static [&'static str],
    call: Call,
}

fn ee(m: &Model) -> FrameId {
    m.frame_id("ee").unwrap()
}

fn algorithms() -> Vec<Alg> {
    vec![
        Alg {
            name: "rnea",
            fields: &["q", "v", "a"],
            call: |m, d, x| rnea(m, d, &x[0], &x[1], &x[2]).map(drop),
        },
        Alg { name: "crba", fields: &["q"], call: |m, d, x| crba(m, d, &x[0]).map(drop) },
        Alg {
            name: "aba",
            fields: &["q", "v", "tau"],
            call: |m, d, x| aba(m, d, &x[0], &x[1], &x[2]).map(drop),
        },
        Alg {
            name: "coriolis_matrix",
            fields: &["q", "v"],
            call: |m, d, x| coriolis_matrix(m, d, &x[0], &x[1]).map(drop),
        },
        Alg {
            name: "frame_jacobian",
            fields: &["q"],
            call: |m, d, x| frame_jacobian(m, d, &x[0], ee(m)).map(drop),
        },
        Alg {
            name: "frame_jdot_qdot",
            fields: &["q", "v"],
            call: |m, d, x| frame_jdot_qdot(m, d, &x[0], &x[1], ee(m)).map(drop),
        },
        Alg { name: "forward_kinematics", fields: &["q"], call: |m, d, x| forward_kinematics(m, d, &x[0]) },
        Alg {
            name: "nonlinear_effects",
            fields: &["q", "v"],
            call: |m, d, x| nonlinear_effects(m, d, &x[0], &x[1]).map(drop),
        },
        Alg { name: "gravity_torque", fields: &["q"], call: |m, d, x| gravity_torque(m, d, &x[0]).map(drop) },
        Alg {
            name: "kinetic_energy",
            fields: &["q", "v"],
            call: |m, d, x| kinetic_energy(m, d, &x[0], &x[1]).map(drop),
        },
        Alg {
            name: "potential_energy",
            fields: &["q"],
            call: |m, d, x| potential_energy(m, d, &x[0]).map(drop),
        },
    ]
}

fn valid_args(n: usize, fields: usize) -> Vec<Vec<f64>> {
    (0..fields).map(|k| (0..n).map(|i| 0.1 * (i + k + 1) as f64).collect()).collect()
}

#[test]
fn algorithms_accept_valid_input() {
    let model = robots::load("planar3").unwrap();
    let mut data = Data::new(&model);
    for alg in algorithms() {
        let args = valid_args(model.nv(), alg.fields.len());
        (alg.call)(&model, &mut data, &args).unwrap_or_else(|e| panic!("{}: {e}", alg.name));
    }
}

#[test]
fn algorithms_reject_wrong_length() {
    let model = robots::load("planar3").unwrap();
    let n = model.nv();
    let mut data = Data::new(&model);
    for alg in algorithms() {
        for (k, &field) in alg.fields.iter().enumerate() {
            for len in [0, n - 1, n + 1] {
                let mut args = valid_args(n, alg.fields.len());
                args[k] = vec![0.0; len];
                let what = format!("{}({field} of length {len})", alg.name);
                let e = no_panic(&what, || (alg.call)(&model, &mut data, &args)).unwrap_err();
                match &e {
                    ModelError::Dimension { field: f, expected, found } => {
                        assert_eq!((*f, *expected, *found), (field, n, len), "{what}");
                    }
                    other => panic!("{what}: expected Dimension, got {other:?}"),
                }
                assert_names(&e, &[&format!("{field} has length {len}"), &format!("expected {n}")]);
            }
        }
    }
}

#[test]
fn algorithms_reject_non_finite_entries() {
    let model = robots::load("planar3").unwrap();
    let n = model.nv();
    let mut data = Data::new(&model);
    for alg in algorithms() {
        for (k, &field) in alg.fields.iter().enumerate() {
            for (index, bad) in [(1, f64::NAN), (2, f64::INFINITY), (0, f64::NEG_INFINITY)] {
                let mut args = valid_args(n, alg.fields.len());
                args[k][index] = bad;
                let what = format!("{}({field}[{index}] = {bad})", alg.name);
                let e = no_panic(&what, || (alg.call)(&model, &mut data, &args)).unwrap_err();
                match &e {
                    ModelError::NonFinite { field: f, index: i, value } => {
                        assert_eq!((*f, *i), (field, index), "{what}");
                        assert!(
                            value.to_bits() == bad.to_bits() || (value.is_nan() && bad.is_nan()),
                            "{what}"
                        );
                    }
                    other => panic!("{what}: expected NonFinite, got {other:?}"),
                }
                assert_names(&e, &[&format!("{field}[{index}] = {bad}")]);
            }
        }
        // The data stays usable after a rejected call.
        let args = valid_args(n, alg.fields.len());
        (alg.call)(&model, &mut data, &args).unwrap_or_else(|e| panic!("{}: {e}", alg.name));
    }
}

// ---------------------------------------------------------------------------------------------
// Payloads and gravity

fn payload_err(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>, field: &str, value: &str) {
    let e = within(10, "Payload::new", move || Payload::new(mass, com, inertia)).unwrap_err();
    match &e {
        ModelError::Payload { field: f, .. } => assert_eq!(*f, field, "{e}"),
        other => panic!("expected ModelError::Payload, got {other:?}"),
    }
    assert_names(&e, &[field, value]);
}

#[test]
fn payload_non_positive_or_nan_mass() {
    let (c, i) = (Vector3::zeros(), Matrix3::zeros());
    payload_err(0.0, c, i, "mass", "0");
    payload_err(-1.0, c, i, "mass", "-1");
    payload_err(f64::NAN, c, i, "mass", "NaN");
    payload_err(f64::INFINITY, c, i, "mass", "inf");
    assert!(Payload::point_mass(-1.0).is_err());
    assert!(Payload::point_mass(1.0).is_ok());
}

#[test]
fn payload_non_finite_com() {
    let i = Matrix3::zeros();
    payload_err(1.0, Vector3::new(0.0, f64::NAN, 0.0), i, "com", "NaN");
    payload_err(1.0, Vector3::new(f64::NEG_INFINITY, 0.0, 0.0), i, "com", "-inf");
}

#[test]
fn payload_bad_inertia() {
    let c = Vector3::new(0.0, 0.0, 0.05);
    // Non-symmetric.
    payload_err(1.0, c, Matrix3::new(0.01, 0.002, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01), "inertia", "0.002");
    // Indefinite.
    payload_err(1.0, c, Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, -0.005)), "inertia", "-0.005");
    // Triangle inequality.
    payload_err(1.0, c, Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0)), "inertia", "3.0");
    // Non-finite entries.
    payload_err(1.0, c, Matrix3::from_diagonal(&Vector3::new(0.01, f64::NAN, 0.01)), "inertia", "NaN");
    payload_err(1.0, c, Matrix3::from_diagonal(&Vector3::new(f64::INFINITY, 0.01, 0.01)), "inertia", "inf");
    // A valid one for contrast.
    Payload::new(1.0, c, Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.01))).unwrap();
}

#[test]
fn detach_payload_twice() {
    let mut model = robots::load("planar3").unwrap();
    let id = model.attach_payload(ee(&model), Payload::point_mass(0.5).unwrap()).unwrap();
    model.detach_payload(id).unwrap();
    let e = no_panic("detach_payload", || model.detach_payload(id)).unwrap_err();
    assert!(matches!(e, ModelError::Payload { field: "id", .. }), "{e:?}");
    assert_names(&e, &["id", "0", "no payload"]);
    assert_eq!(model.payloads().count(), 0);
}

#[test]
fn handles_from_another_model_are_errors_not_panics() {
    let mut planar = robots::load("planar3").unwrap();
    let iiwa = robots::load("iiwa14").unwrap();
    // iiwa14's tcp frame index is beyond planar3's frames.
    let foreign = iiwa.frame_id("tcp").unwrap();
    assert!(foreign.index() >= planar.frames().len());
    let mut data = Data::new(&planar);
    let q = [0.0; 3];
    let e = no_panic("attach_payload", || planar.attach_payload(foreign, Payload::point_mass(0.5).unwrap()))
        .unwrap_err();
    assert!(matches!(e, ModelError::UnknownFrame { .. }), "{e:?}");
    assert_names(&e, &[&format!("#{}", foreign.index())]);
    assert!(matches!(frame_jacobian(&planar, &mut data, &q, foreign), Err(ModelError::UnknownFrame { .. })));
    assert!(matches!(
        frame_jdot_qdot(&planar, &mut data, &q, &q, foreign),
        Err(ModelError::UnknownFrame { .. })
    ));
    assert!(matches!(frame_placement(&planar, &data, foreign), Err(ModelError::UnknownFrame { .. })));
    // A workspace made for another model.
    let mut wrong = Data::new(&iiwa);
    let e = rnea(&planar, &mut wrong, &q, &q, &q).unwrap_err();
    assert!(matches!(e, ModelError::Dimension { field: "data", expected: 3, found: 7 }), "{e:?}");
    assert!(crba(&planar, &mut wrong, &q).is_err());
    assert!(aba(&planar, &mut wrong, &q, &q, &q).is_err());
    assert!(frame_placement(&planar, &wrong, planar.frame_id("ee").unwrap()).is_err());
}

#[test]
fn set_gravity_nan() {
    let mut model = robots::load("planar3").unwrap();
    let before = model.gravity();
    let e = model.set_gravity(Vector3::new(0.0, f64::NAN, -9.81)).unwrap_err();
    assert!(matches!(e, ModelError::Gravity { .. }), "{e:?}");
    assert_names(&e, &["gravity", "NaN"]);
    let e = model.set_gravity(Vector3::new(f64::INFINITY, 0.0, 0.0)).unwrap_err();
    assert!(matches!(e, ModelError::Gravity { .. }), "{e:?}");
    assert_names(&e, &["inf"]);
    assert_eq!(model.gravity(), before, "a rejected gravity must not be applied");
}

// ---------------------------------------------------------------------------------------------
// Fuzzing: random byte mutations never panic

/// One random mutation of `doc`: overwrite, insert, delete or duplicate a few bytes, biased
/// towards characters that matter in URDF numbers and markup.
fn mutate(doc: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    const ALPHABET: &[u8] = b"0123456789-+.eE naNifINF<>/=\"'&;x!?\n\t\xff";
    let mut out = doc.to_vec();
    for _ in 0..rng.gen_range(1..=4) {
        if out.is_empty() {
            break;
        }
        let at = rng.gen_range(0..out.len());
        let byte = if rng.gen_bool(0.7) { ALPHABET[rng.gen_range(0..ALPHABET.len())] } else { rng.gen() };
        match rng.gen_range(0..4) {
            0 => out[at] = byte,
            1 => out.insert(at, byte),
            2 => {
                let end = (at + rng.gen_range(1..=16)).min(out.len());
                out.drain(at..end);
            }
            _ => {
                let end = (at + rng.gen_range(1..=32)).min(out.len());
                let chunk: Vec<u8> = out[at..end].to_vec();
                let to = rng.gen_range(0..=out.len());
                out.splice(to..to, chunk);
            }
        }
    }
    out
}

#[test]
fn random_mutations_never_panic() {
    within(120, "the mutation loop", || {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x7dec_7100);
        let (mut ok, mut err) = (0, 0);
        for case in 0..200 {
            let bytes = mutate(VALID.as_bytes(), &mut rng);
            let text = String::from_utf8_lossy(&bytes).into_owned();
            match catch_unwind(|| Model::from_urdf_str(&text)) {
                Ok(Ok(_)) => ok += 1,
                Ok(Err(e)) => {
                    assert!(!e.to_string().is_empty());
                    err += 1;
                }
                Err(_) => panic!("mutation {case} panicked on:\n{text}"),
            }
        }
        assert_eq!(ok + err, 200);
        // Sanity: the mutations are not all harmless, nor all fatal.
        assert!(err > 0 && ok > 0, "ok {ok}, err {err}");
    });
}
