//! URDF reading: the XML document into a checked, flat description (links, joints, armature).
//!
//! Parsed with `roxmltree` rather than `urdf-rs` so that every error can name the element, the
//! attribute, its value and the line (see docs/DEPENDENCIES.md). Supported: `revolute`,
//! `continuous`, `prismatic` and `fixed` joints; Drake's `<drake:rotor_inertia>` and
//! `<drake:gear_ratio>` inside `<transmission><actuator>` for rotor (armature) inertia.
//! `<mimic>` is read here and resolved by [`lock_joints`]: a follower becomes a fixed joint at
//! `multiplier · q_leader + offset` (docs/robots.md, "URDF support"). xacro sources are refused
//! with the command that expands them.
//! Finite but implausible numbers are rejected at their element (origins beyond ±1e3 m or
//! ±1e3 rad, masses above 1e6 kg) rather than as NaN far downstream.

use crate::error::{ModelError, Result};
use crate::spatial::{Mat3, Placement, Vec3};
use roxmltree::Node;

/// Kind of a URDF joint this crate supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UrdfJointKind {
    /// Revolute with position limits.
    Revolute,
    /// Revolute without position limits.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// Rigid connection.
    Fixed,
}

/// An `<inertial>` element, checked to be a physical rigid body.
#[derive(Clone, Debug)]
pub struct UrdfInertial {
    /// Frame of the centre of mass in the link frame.
    pub origin: Placement,
    /// Mass, kg.
    pub mass: f64,
    /// Rotational inertia about the COM in the `origin` frame, kg·m².
    pub inertia: Mat3,
}

/// A `<link>`.
#[derive(Clone, Debug)]
pub struct UrdfLink {
    /// Unique name.
    pub name: String,
    /// Inertial data, if the link has an `<inertial>` element.
    pub inertial: Option<UrdfInertial>,
    /// Line in the document.
    pub line: u32,
}

/// `<limit>` values (infinite where absent).
#[derive(Clone, Copy, Debug)]
pub struct UrdfLimits {
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit.
    pub velocity: f64,
    /// Effort limit.
    pub effort: f64,
}

/// A `<joint>`.
#[derive(Clone, Debug)]
pub struct UrdfJoint {
    /// Unique name.
    pub name: String,
    /// Kind.
    pub kind: UrdfJointKind,
    /// Joint frame in the parent link frame.
    pub origin: Placement,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Limits.
    pub limits: UrdfLimits,
    /// `<dynamics damping>`: viscous friction, N·m·s/rad or N·s/m.
    pub damping: f64,
    /// `<dynamics friction>`: Coulomb friction, N·m or N.
    pub friction: f64,
    /// `<mimic>`: this joint follows another one.
    pub mimic: Option<UrdfMimic>,
    /// Line in the document.
    pub line: u32,
}

/// A `<mimic joint multiplier offset>` element: q = multiplier · q_joint + offset.
#[derive(Clone, Debug)]
pub struct UrdfMimic {
    /// The leader joint's name.
    pub joint: String,
    /// Multiplier (default 1).
    pub multiplier: f64,
    /// Offset, rad or m (default 0).
    pub offset: f64,
}

/// A parsed URDF document.
#[derive(Clone, Debug)]
pub struct UrdfRobot {
    /// `<robot name>`.
    pub name: String,
    /// Links in document order.
    pub links: Vec<UrdfLink>,
    /// Joints in document order.
    pub joints: Vec<UrdfJoint>,
    /// (joint name, reflected rotor inertia) from transmissions.
    pub armature: Vec<(String, f64)>,
    /// Inertias accepted although they fail a physical-consistency check (zero mass with a
    /// nonzero inertia, a rotational inertia that is not positive definite or misses the triangle
    /// inequality): kept exactly as written, as Pinocchio keeps them. [`parse_strict`] refuses them.
    pub warnings: Vec<UrdfWarning>,
}

/// Something accepted that a stricter reader would refuse: the element, its line and the check.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfWarning {
    /// The element, e.g. `link 'head' <inertia ...>`.
    pub element: String,
    /// 1-based line of the element (0 when not tied to one element).
    pub line: u32,
    /// The check it fails and what was done.
    pub reason: String,
}

impl std::fmt::Display for UrdfWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (line {}): {}", self.element, self.line, self.reason)
    }
}

impl UrdfWarning {
    /// The same finding as the error [`parse_strict`] gives.
    pub fn to_error(&self) -> ModelError {
        ModelError::Urdf { element: self.element.clone(), line: self.line, reason: self.reason.clone() }
    }
}

/// Largest magnitude accepted for an `<origin xyz>` entry: (value, unit, what it is).
const MAX_LENGTH: (f64, &str, &str) = (1e3, "m", "length");
/// Largest magnitude accepted for an `<origin rpy>` entry.
const MAX_ANGLE: (f64, &str, &str) = (1e3, "rad", "angle");
/// Largest accepted `<mass value>`.
const MAX_MASS: (f64, &str, &str) = (1e6, "kg", "link mass");
/// Largest accepted magnitude of an `<inertia>` entry.
const MAX_INERTIA: (f64, &str, &str) = (1e6, "kg m²", "link inertia");

fn line_of(doc: &roxmltree::Document, node: Node) -> u32 {
    doc.text_pos_at(node.range().start).row
}

struct Ctx<'a, 'i> {
    doc: &'a roxmltree::Document<'i>,
    warnings: std::cell::RefCell<Vec<UrdfWarning>>,
}

impl<'a, 'i> Ctx<'a, 'i> {
    fn err(&self, node: Node, element: String, reason: impl Into<String>) -> ModelError {
        ModelError::Urdf { element, line: line_of(self.doc, node), reason: reason.into() }
    }

    fn warn(&self, node: Node, element: String, reason: impl Into<String>) {
        let w = UrdfWarning { element, line: line_of(self.doc, node), reason: reason.into() };
        self.warnings.borrow_mut().push(w);
    }

    fn numbers<const N: usize>(
        &self,
        node: Node,
        what: &str,
        attr: &str,
        default: Option<[f64; N]>,
    ) -> Result<[f64; N]> {
        let Some(text) = node.attribute(attr) else {
            return default
                .ok_or_else(|| self.err(node, what.to_string(), format!("attribute '{attr}' is required")));
        };
        let mut out = [0.0; N];
        let mut count = 0;
        for tok in text.split_whitespace() {
            let bad = || {
                self.err(node, format!("{what} {attr}=\"{text}\""), format!("'{tok}' is not a finite number"))
            };
            let v: f64 = tok.parse().map_err(|_| bad())?;
            if !v.is_finite() {
                return Err(bad());
            }
            if count < N {
                out[count] = v;
            }
            count += 1;
        }
        if count != N {
            return Err(self.err(
                node,
                format!("{what} {attr}=\"{text}\""),
                format!("expected {N} number(s), found {count}"),
            ));
        }
        Ok(out)
    }

    fn number(&self, node: Node, what: &str, attr: &str, default: Option<f64>) -> Result<f64> {
        Ok(self.numbers::<1>(node, what, attr, default.map(|d| [d]))?[0])
    }

    fn name(&self, node: Node, what: &str) -> Result<String> {
        match node.attribute("name") {
            Some(n) if !n.trim().is_empty() => Ok(n.to_string()),
            _ => Err(self.err(node, format!("<{what}>"), "attribute 'name' is required")),
        }
    }

    /// `numbers`, each also at most `max` in magnitude: finite but absurd values (1e300) would
    /// overflow in the kinematics and surface far from the element that caused them.
    fn bounded<const N: usize>(
        &self,
        node: Node,
        what: &str,
        attr: &str,
        default: Option<[f64; N]>,
        (max, unit, quantity): (f64, &str, &str),
    ) -> Result<[f64; N]> {
        let out = self.numbers::<N>(node, what, attr, default)?;
        if let Some(k) = out.iter().position(|x| x.abs() > max) {
            let text = node.attribute(attr).unwrap_or("");
            let tok = text.split_whitespace().nth(k).unwrap_or("");
            return Err(self.err(
                node,
                format!("{what} {attr}=\"{text}\""),
                format!("'{tok}' is beyond ±{max:e} {unit}, not a plausible {quantity}"),
            ));
        }
        Ok(out)
    }

    fn origin(&self, parent: Node, what: &str) -> Result<Placement> {
        match child(parent, "origin") {
            None => Ok(Placement::identity()),
            Some(o) => {
                let w = format!("{what} <origin>");
                let xyz = self.bounded::<3>(o, &w, "xyz", Some([0.0; 3]), MAX_LENGTH)?;
                let rpy = self.bounded::<3>(o, &w, "rpy", Some([0.0; 3]), MAX_ANGLE)?;
                Ok(Placement::from_xyz_rpy(xyz, rpy))
            }
        }
    }

    fn inertial(&self, node: Node, link: &str) -> Result<UrdfInertial> {
        let what = format!("link '{link}' <inertial>");
        let origin = self.origin(node, &what)?;
        let mass_node = child(node, "mass").ok_or_else(|| self.err(node, what.clone(), "missing <mass>"))?;
        let mass = self.number(mass_node, &format!("link '{link}' <mass>"), "value", None)?;
        let inode =
            child(node, "inertia").ok_or_else(|| self.err(node, what.clone(), "missing <inertia>"))?;
        let iw = format!("link '{link}' <inertia>");
        let mut c = [0.0; 6];
        for (k, a) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"].iter().enumerate() {
            c[k] = self.number(inode, &iw, a, None)?;
        }
        let inertia = Mat3::new(c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5]);
        let all_zero = c.iter().all(|&x| x == 0.0);
        if mass < 0.0 {
            return Err(self.err(
                mass_node,
                format!("link '{link}' {}", written(mass_node)),
                "mass must be positive (a massless link has mass 0 and zero inertia, or no <inertial>)",
            ));
        }
        if mass > MAX_MASS.0 {
            return Err(self.err(
                mass_node,
                format!("link '{link}' {}", written(mass_node)),
                format!("mass beyond {:e} {}, not a plausible {}", MAX_MASS.0, MAX_MASS.1, MAX_MASS.2),
            ));
        }
        if c.iter().any(|x| x.abs() > MAX_INERTIA.0) {
            return Err(self.err(
                inode,
                format!("link '{link}' {}", written(inode)),
                format!(
                    "an entry beyond {:e} {}, not a plausible {}",
                    MAX_INERTIA.0, MAX_INERTIA.1, MAX_INERTIA.2
                ),
            ));
        }
        if mass == 0.0 && !all_zero {
            self.warn(
                mass_node,
                format!("link '{link}' {}", written(mass_node)),
                "zero mass with a nonzero <inertia>: accepted, its rotational inertia kept as written",
            );
        }
        if !all_zero {
            if let Err(reason) = check_inertia(&inertia) {
                if !inertia.symmetric_eigenvalues().iter().all(|e| e.is_finite()) {
                    return Err(self.err(inode, format!("link '{link}' {}", written(inode)), reason));
                }
                self.warn(
                    inode,
                    format!("link '{link}' {}", written(inode)),
                    format!("{reason}: accepted as written"),
                );
            }
        }
        Ok(UrdfInertial { origin, mass, inertia })
    }

    fn joint(&self, node: Node) -> Result<UrdfJoint> {
        let name = self.name(node, "joint")?;
        let what = format!("joint '{name}'");
        let (ty, kind) = self.joint_kind(node, &what)?;
        let parent = self.link_ref(node, &what, "parent")?;
        let child_link = self.link_ref(node, &what, "child")?;
        let origin = self.origin(node, &what)?;
        let axis = self.axis(node, &what, kind)?;
        let limits = self.limits(node, &what, ty, kind)?;
        let (damping, friction) = self.dynamics(node, &what)?;
        let mimic = match child(node, "mimic") {
            Some(m) => Some(self.mimic(m, &what, kind)?),
            None => None,
        };
        Ok(UrdfJoint {
            name,
            kind,
            origin,
            parent,
            child: child_link,
            axis,
            limits,
            damping,
            friction,
            mimic,
            line: line_of(self.doc, node),
        })
    }

    fn mimic(&self, m: Node, what: &str, kind: UrdfJointKind) -> Result<UrdfMimic> {
        let element = format!("{what} {}", written(m));
        let joint = match m.attribute("joint") {
            Some(j) if !j.is_empty() => j.to_string(),
            _ => return Err(self.err(m, element, "attribute 'joint' is required")),
        };
        if kind == UrdfJointKind::Fixed {
            return Err(self.err(m, element, "a fixed joint cannot mimic another joint"));
        }
        let multiplier = self.number(m, what, "multiplier", Some(1.0))?;
        let offset = self.number(m, what, "offset", Some(0.0))?;
        Ok(UrdfMimic { joint, multiplier, offset })
    }

    /// The joint's `type` attribute as written, and its kind; floating and planar joints are
    /// refused.
    fn joint_kind<'n>(&self, node: Node<'n, '_>, what: &str) -> Result<(&'n str, UrdfJointKind)> {
        let ty = node
            .attribute("type")
            .ok_or_else(|| self.err(node, what.to_string(), "attribute 'type' is required"))?;
        let kind = match ty {
            "revolute" => UrdfJointKind::Revolute,
            "continuous" => UrdfJointKind::Continuous,
            "prismatic" => UrdfJointKind::Prismatic,
            "fixed" => UrdfJointKind::Fixed,
            "floating" | "planar" => {
                return Err(self.err(
                    node,
                    format!("{what} type=\"{ty}\""),
                    "unsupported joint type (supported: revolute, continuous, prismatic, fixed)",
                ))
            }
            _ => {
                return Err(self.err(
                    node,
                    format!("{what} type=\"{ty}\""),
                    "unknown joint type (supported: revolute, continuous, prismatic, fixed)",
                ))
            }
        };
        Ok((ty, kind))
    }

    /// The `link` attribute of the joint's `<parent>` or `<child>` (`tag`).
    fn link_ref(&self, node: Node, what: &str, tag: &str) -> Result<String> {
        let n =
            child(node, tag).ok_or_else(|| self.err(node, what.to_string(), format!("missing <{tag}>")))?;
        match n.attribute("link") {
            Some(l) if !l.is_empty() => Ok(l.to_string()),
            _ => Err(self.err(n, format!("{what} <{tag}>"), "attribute 'link' is required")),
        }
    }

    /// The unit `<axis>` (x when absent; a zero axis only on a fixed joint, read as x).
    fn axis(&self, node: Node, what: &str, kind: UrdfJointKind) -> Result<Vec3> {
        Ok(match child(node, "axis") {
            None => Vec3::x(),
            Some(a) => {
                let xyz = self.numbers::<3>(a, &format!("{what} <axis>"), "xyz", None)?;
                let v = Vec3::from(xyz);
                let n = v.norm();
                if kind != UrdfJointKind::Fixed && n < 1e-12 {
                    return Err(self.err(
                        a,
                        format!("{what} {}", written(a)),
                        "the axis must be a non-zero vector",
                    ));
                }
                if n > 0.0 {
                    v / n
                } else {
                    Vec3::x()
                }
            }
        })
    }

    /// The `<limit>`: position limits for revolute and prismatic joints (required there),
    /// velocity and effort for movable ones (0 or absent: unlimited).
    fn limits(&self, node: Node, what: &str, ty: &str, kind: UrdfJointKind) -> Result<UrdfLimits> {
        let inf = f64::INFINITY;
        let mut limits = UrdfLimits { lower: -inf, upper: inf, velocity: inf, effort: inf };
        match child(node, "limit") {
            Some(l) => {
                let lw = format!("{what} <limit>");
                if matches!(kind, UrdfJointKind::Revolute | UrdfJointKind::Prismatic) {
                    limits.lower = self.number(l, &lw, "lower", Some(0.0))?;
                    limits.upper = self.number(l, &lw, "upper", Some(0.0))?;
                    if limits.lower > limits.upper {
                        return Err(self.err(
                            l,
                            format!("{what} {}", written(l)),
                            "lower limit is above the upper limit",
                        ));
                    }
                }
                if kind != UrdfJointKind::Fixed {
                    for (attr, slot) in [("velocity", &mut limits.velocity), ("effort", &mut limits.effort)] {
                        let v = self.number(l, &lw, attr, None)?;
                        if v < 0.0 {
                            return Err(self.err(
                                l,
                                format!("{what} {}", written(l)),
                                "a velocity or effort limit cannot be negative",
                            ));
                        }
                        // URDF convention: 0 means "not given"; treat as unlimited.
                        *slot = if v == 0.0 { inf } else { v };
                    }
                }
            }
            None => {
                if matches!(kind, UrdfJointKind::Revolute | UrdfJointKind::Prismatic) {
                    return Err(self.err(
                        node,
                        what.to_string(),
                        format!("a {ty} joint needs a <limit> element (URDF specification)"),
                    ));
                }
            }
        }
        Ok(limits)
    }

    /// `<dynamics damping friction>` (0 when absent), both ≥ 0.
    fn dynamics(&self, node: Node, what: &str) -> Result<(f64, f64)> {
        let (mut damping, mut friction) = (0.0, 0.0);
        if let Some(d) = child(node, "dynamics") {
            let dw = format!("{what} <dynamics>");
            damping = self.number(d, &dw, "damping", Some(0.0))?;
            friction = self.number(d, &dw, "friction", Some(0.0))?;
            if damping < 0.0 || friction < 0.0 {
                return Err(self.err(
                    d,
                    format!("{what} {}", written(d)),
                    "damping and friction cannot be negative",
                ));
            }
        }
        Ok((damping, friction))
    }

    fn transmission(&self, node: Node, out: &mut Vec<(String, f64)>) -> Result<()> {
        let tname = node.attribute("name").unwrap_or("");
        let what = format!("transmission '{tname}'");
        let mut rotor = None;
        let mut gear = 1.0;
        for act in node.children().filter(|n| n.has_tag_name("actuator")) {
            for e in act.children().filter(|n| n.is_element()) {
                match e.tag_name().name() {
                    "rotor_inertia" => {
                        let v = self.number(e, &format!("{what} <rotor_inertia>"), "value", None)?;
                        if v < 0.0 {
                            return Err(self.err(
                                e,
                                format!("{what} {}", written(e)),
                                "rotor inertia cannot be negative",
                            ));
                        }
                        rotor = Some(v);
                    }
                    "gear_ratio" => {
                        gear = self.number(e, &format!("{what} <gear_ratio>"), "value", None)?;
                    }
                    _ => {}
                }
            }
        }
        if let Some(r) = rotor {
            let joints: Vec<Node> = node.children().filter(|n| n.has_tag_name("joint")).collect();
            if joints.len() != 1 {
                return Err(self.err(
                    node,
                    what,
                    format!("a rotor inertia needs exactly one <joint>, found {}", joints.len()),
                ));
            }
            let jn = self.name(joints[0], "joint")?;
            out.push((jn, r * gear * gear));
        }
        Ok(())
    }
}

/// An element as written, e.g. `<mass value="1e300">` — the user's text, not a reformatted number.
fn written(node: Node) -> String {
    let attrs: String = node.attributes().map(|a| format!(" {}=\"{}\"", a.name(), a.value())).collect();
    format!("<{}{attrs}>", node.tag_name().name())
}

fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    node.children().find(|n| n.is_element() && n.tag_name().name() == tag)
}

/// Positive definite and physically realizable (triangle inequality on principal moments).
fn check_inertia(i: &Mat3) -> std::result::Result<(), String> {
    let eig = i.symmetric_eigenvalues();
    let scale = eig.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let tol = 1e-9 * scale;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if eig.iter().any(|&e| e <= 0.0) {
        return Err(format!("not positive definite (principal moments {a:.6e}, {b:.6e}, {c:.6e})"));
    }
    if a + b < c - tol || b + c < a - tol || a + c < b - tol {
        return Err(format!("principal moments {a:.6e}, {b:.6e}, {c:.6e} violate the triangle inequality"));
    }
    Ok(())
}

/// The first sign that `text` is a xacro source rather than URDF, checked before parsing (an
/// undeclared `xacro:` prefix is not well-formed XML): a `<xacro:…>` element, as written, and its
/// line. A namespace declaration alone is not one: expanded files keep it.
pub fn xacro_marker(text: &str) -> Option<(u32, String)> {
    let at = text.find("<xacro:")?;
    let tag: String =
        text[at..].chars().take_while(|c| !c.is_whitespace() && *c != '/' && *c != '>').collect();
    Some((text[..at].matches('\n').count() as u32 + 1, format!("{tag}>")))
}

/// The same on the parsed document: an element or attribute in the xacro namespace (or with the
/// `xacro` prefix), or a `$(…)` / `${…}` substitution in an attribute value.
fn xacro_in_tree(doc: &roxmltree::Document) -> Option<(u32, String)> {
    const NS: [&str; 2] = ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro"];
    for node in doc.descendants().filter(|n| n.is_element()) {
        let line = line_of(doc, node);
        if node.tag_name().namespace().is_some_and(|ns| NS.contains(&ns)) {
            return Some((line, format!("<xacro:{}>", node.tag_name().name())));
        }
        for a in node.attributes() {
            if a.namespace().is_some_and(|ns| NS.contains(&ns)) {
                return Some((line, format!("xacro:{}=", a.name())));
            }
            if a.value().contains("${") || a.value().contains("$(") {
                let value: String = a.value().chars().take(40).collect();
                return Some((line, format!("{}=\"{value}\"", a.name())));
            }
        }
    }
    None
}

/// The error for a xacro source named `what` (a path, or "the document"), with what gave it
/// away and its line when known.
pub fn xacro_error(what: &str, marker: Option<(u32, &str)>) -> ModelError {
    let command = if what == "the document" {
        "xacro FILE > FILE.urdf".to_string()
    } else {
        // Never suggest writing over the input: a `.urdf` holding xacro expands beside itself.
        let out = match what.strip_suffix(".xacro") {
            Some(stem) if stem.ends_with(".urdf") => stem.to_string(),
            Some(stem) => format!("{stem}.urdf"),
            None => format!("{}.expanded.urdf", what.strip_suffix(".urdf").unwrap_or(what)),
        };
        format!("xacro {what} > {out}")
    };
    ModelError::Xacro {
        what: what.to_string(),
        line: marker.map_or(0, |(l, _)| l),
        found: marker.map(|(_, m)| m.to_string()),
        command,
    }
}

/// A document's [`xacro_error`] again, naming the file `path` it was read from.
pub fn xacro_error_for_file(e: ModelError, path: &str) -> ModelError {
    match e {
        ModelError::Xacro { what, line, found, .. } if what == "the document" => {
            xacro_error(path, found.as_deref().map(|m| (line, m)))
        }
        other => other,
    }
}

/// The robot with the joints `locks` names fixed at the given positions (rad or m), and every
/// `<mimic>` follower fixed at `multiplier · q_leader + offset`, with q_leader the leader's locked
/// position, or 0 when the leader stays free. A locked joint's origin absorbs its motion at that
/// position, so [`crate::Model::from_urdf`] merges its links into the parent body as for any
/// fixed joint; its rotor inertia is dropped. Errors name the joint and the value: an unknown or
/// fixed joint, a joint given twice, a non-finite value or one outside the joint's limits.
pub fn lock_joints(robot: &UrdfRobot, locks: &[(&str, f64)]) -> Result<UrdfRobot> {
    let err =
        |name: &str, value: f64, reason: String| ModelError::Lock { joint: name.to_string(), value, reason };
    let mut at: Vec<Option<f64>> = vec![None; robot.joints.len()];
    for (i, &(name, value)) in locks.iter().enumerate() {
        let Some(k) = robot.joints.iter().position(|j| j.name == name) else {
            let movable: Vec<&str> = robot
                .joints
                .iter()
                .filter(|j| j.kind != UrdfJointKind::Fixed)
                .map(|j| j.name.as_str())
                .collect();
            return Err(err(
                name,
                value,
                format!("no joint of that name (movable joints: {})", movable.join(", ")),
            ));
        };
        let j = &robot.joints[k];
        if j.kind == UrdfJointKind::Fixed {
            return Err(err(name, value, "the joint is already fixed".into()));
        }
        if locks[..i].iter().any(|(n, _)| *n == name) {
            return Err(err(name, value, "the joint is locked twice".into()));
        }
        if !value.is_finite() {
            return Err(err(name, value, "the position is not finite".into()));
        }
        if j.kind != UrdfJointKind::Continuous && !(j.limits.lower <= value && value <= j.limits.upper) {
            return Err(err(
                name,
                value,
                format!("outside the joint's limits [{}, {}]", j.limits.lower, j.limits.upper),
            ));
        }
        at[k] = Some(value);
    }
    for (k, j) in robot.joints.iter().enumerate() {
        if let (None, Some(m)) = (at[k], &j.mimic) {
            let leader = robot.joints.iter().position(|o| o.name == m.joint).and_then(|l| at[l]);
            let x = m.multiplier * leader.unwrap_or(0.0) + m.offset;
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if let Some(v) = leader.filter(|_| j.kind != UrdfJointKind::Continuous && !(lo <= x && x <= hi)) {
                return Err(err(
                    &m.joint,
                    v,
                    format!("its mimic joint '{}' would sit at {x}, outside its limits [{lo}, {hi}]", j.name),
                ));
            }
            at[k] = Some(x);
        }
    }
    let mut out = robot.clone();
    for (j, value) in out.joints.iter_mut().zip(&at) {
        if let Some(x) = *value {
            let motion = match j.kind {
                UrdfJointKind::Prismatic => Placement { rotation: Mat3::identity(), translation: j.axis * x },
                _ => {
                    Placement { rotation: crate::spatial::axis_angle(&j.axis, x), translation: Vec3::zeros() }
                }
            };
            j.origin = j.origin.compose(&motion);
            j.kind = UrdfJointKind::Fixed;
            j.mimic = None;
        }
    }
    let locked = |name: &str| robot.joints.iter().zip(&at).any(|(j, v)| j.name == name && v.is_some());
    out.armature.retain(|(name, _)| !locked(name));
    Ok(out)
}

/// Parse a URDF document held in memory.
pub fn parse(text: &str) -> Result<UrdfRobot> {
    if let Some((line, m)) = xacro_marker(text) {
        return Err(xacro_error("the document", Some((line, &m))));
    }
    let opts = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
        let p = e.pos();
        ModelError::Xml { line: p.row, column: p.col, message: e.to_string() }
    })?;
    if let Some((line, m)) = xacro_in_tree(&doc) {
        return Err(xacro_error("the document", Some((line, &m))));
    }
    let ctx = Ctx { doc: &doc, warnings: Default::default() };
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(ctx.err(
            root,
            format!("<{}>", root.tag_name().name()),
            "the root element must be <robot>",
        ));
    }
    let name = root.attribute("name").unwrap_or("robot").to_string();
    let mut links = Vec::new();
    let mut joints: Vec<UrdfJoint> = Vec::new();
    let mut armature = Vec::new();
    for node in root.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => {
                let lname = ctx.name(node, "link")?;
                if links.iter().any(|l: &UrdfLink| l.name == lname) {
                    return Err(ctx.err(node, format!("link '{lname}'"), "duplicate link name"));
                }
                let inertial = match child(node, "inertial") {
                    Some(i) => Some(ctx.inertial(i, &lname)?),
                    None => None,
                };
                links.push(UrdfLink { name: lname, inertial, line: line_of(&doc, node) });
            }
            "joint" => {
                let j = ctx.joint(node)?;
                if joints.iter().any(|o| o.name == j.name) {
                    return Err(ctx.err(node, format!("joint '{}'", j.name), "duplicate joint name"));
                }
                joints.push(j);
            }
            "transmission" => ctx.transmission(node, &mut armature)?,
            _ => {}
        }
    }
    if links.is_empty() {
        return Err(ctx.err(root, format!("robot '{name}'"), "no <link> elements"));
    }
    // A mimic that cannot be followed (no such leader, itself, another follower, a fixed joint):
    // the joint is read as an independent joint, as Pinocchio's URDF reader (which ignores
    // <mimic>) reads it, with a warning.
    let mut dropped = Vec::new();
    for (k, j) in joints.iter().enumerate() {
        if let Some(m) = &j.mimic {
            let leader = joints.iter().find(|o| o.name == m.joint);
            let reason = match leader {
                None => Some("no joint of that name".to_string()),
                Some(l) if l.name == j.name => Some("a joint cannot mimic itself".into()),
                Some(l) if l.mimic.is_some() => Some(format!("'{}' is itself a mimic joint", l.name)),
                Some(l) if l.kind == UrdfJointKind::Fixed => Some(format!("'{}' is a fixed joint", l.name)),
                Some(_) => None,
            };
            if let Some(reason) = reason {
                ctx.warnings.borrow_mut().push(UrdfWarning {
                    element: format!("joint '{}' <mimic joint=\"{}\">", j.name, m.joint),
                    line: j.line,
                    reason: format!(
                        "{reason}: the <mimic> is ignored and '{}' is an independent joint",
                        j.name
                    ),
                });
                dropped.push(k);
            }
        }
    }
    for k in dropped {
        joints[k].mimic = None;
    }
    for (jn, _) in &armature {
        if !joints.iter().any(|j| &j.name == jn) {
            return Err(ModelError::Urdf {
                element: format!("transmission for joint '{jn}'"),
                line: 0,
                reason: "no joint of that name".into(),
            });
        }
    }
    Ok(UrdfRobot { name, links, joints, armature, warnings: ctx.warnings.into_inner() })
}

/// [`parse`], refusing what it accepts with a warning ([`UrdfRobot::warnings`]): the first
/// warning becomes the error (the strictness of earlier versions).
pub fn parse_strict(text: &str) -> Result<UrdfRobot> {
    let robot = parse(text)?;
    match robot.warnings.first() {
        Some(w) => Err(w.to_error()),
        None => Ok(robot),
    }
}
