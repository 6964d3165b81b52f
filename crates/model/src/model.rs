//! The immutable robot `Model`: a kinematic tree of one-degree-of-freedom joints.
//!
//! Links joined by `fixed` joints are merged into the moving body they hang from (their inertia
//! added, their frame kept), as Pinocchio does. The joint order — the order of q, v, τ — is the
//! document order of the movable `<joint>` elements; the algorithms walk the tree in a separate
//! topological order, so a URDF may list joints in any order.

use crate::error::{ModelError, Result};
use crate::spatial::{Inertia, Mat3, Motion, Placement, Vec3};
use crate::urdf::{self, UrdfJointKind, UrdfRobot, UrdfWarning};
use nalgebra::Matrix6;
use std::path::Path;

/// Kind of a movable joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, with position limits.
    Revolute,
    /// Rotation about the axis, unbounded.
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

/// Position, velocity and effort limits of one joint (infinite where the URDF gives none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad or m.
    pub lower: f64,
    /// Upper position limit, rad or m.
    pub upper: f64,
    /// Velocity limit (symmetric), rad/s or m/s.
    pub velocity: f64,
    /// Effort limit (symmetric), N·m or N.
    pub effort: f64,
}

/// One movable joint and the rigid body it moves.
#[derive(Clone, Debug)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Body this joint is attached to (`None`: the fixed base).
    pub parent: Option<usize>,
    /// Joint frame at q = 0 in the parent body frame.
    pub placement: Placement,
    /// Unit axis in the joint (= body) frame.
    pub axis: Vec3,
    /// Motion subspace S in the body frame.
    pub subspace: Motion,
    /// `Some((e_k, ±1))` for a revolute joint about ±e_k of its body frame (most URDF joints): S
    /// is then a signed unit vector, and the algorithms select a component instead of a dot
    /// product.
    pub(crate) unit_axis: Option<(Axis, f64)>,
    /// Inertia of the body (with fixed-joint children merged) from the URDF, body frame.
    pub urdf_inertia: Inertia,
    /// Reflected rotor inertia added to M(q)'s diagonal, kg·m² (or kg).
    pub armature: f64,
    /// Limits.
    pub limits: JointLimits,
    /// Viscous friction coefficient from `<dynamics damping>` (used by the simulator only).
    pub damping: f64,
    /// Coulomb friction from `<dynamics friction>` (used by the simulator only).
    pub friction: f64,
}

/// A coordinate axis e_k of a body frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// k.
    #[inline]
    pub(crate) fn index(self) -> usize {
        self as usize
    }

    /// (k, a, b), cyclic: e_k × e_a = e_b.
    #[inline]
    pub(crate) fn cyclic(self) -> (usize, usize, usize) {
        match self {
            Axis::X => (0, 1, 2),
            Axis::Y => (1, 2, 0),
            Axis::Z => (2, 0, 1),
        }
    }
}

/// Index of a frame in [`Model::frames`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrameId(usize);

impl FrameId {
    /// Position in [`Model::frames`].
    pub fn index(self) -> usize {
        self.0
    }
}

/// A named frame: every URDF link is one.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Link name.
    pub name: String,
    /// Body the frame moves with (`None`: the fixed base, whose frame is the world frame).
    pub body: Option<usize>,
    /// Frame placement in the body frame.
    pub placement: Placement,
}

/// A payload: a rigid body attached to a frame, given in that frame's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Payload {
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Centre of mass in the frame, m.
    pub com: Vec3,
    /// Rotational inertia about the centre of mass in frame axes, kg·m² (zero for a point mass).
    pub inertia: Mat3,
}

impl Payload {
    /// A point mass at the frame origin.
    pub fn point_mass(mass: f64) -> Result<Self> {
        Self::new(mass, Vec3::zeros(), Mat3::zeros())
    }

    /// A rigid body; checks that it is physical.
    pub fn new(mass: f64, com: Vec3, inertia: Mat3) -> Result<Self> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(ModelError::Payload {
                field: "mass",
                value: format!("{mass}"),
                reason: "must be positive and finite".into(),
            });
        }
        if !com.iter().all(|x| x.is_finite()) {
            return Err(ModelError::Payload {
                field: "com",
                value: format!("{:?}", com.as_slice()),
                reason: "must be finite".into(),
            });
        }
        let sym = (inertia - inertia.transpose()).abs().max();
        let eig = inertia.symmetric_eigenvalues();
        let scale = eig.abs().max();
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-9 * scale;
        let bad = !inertia.iter().all(|x| x.is_finite())
            || sym > tol
            || eig.iter().any(|&e| e < -tol)
            || a + b < c - tol
            || b + c < a - tol
            || a + c < b - tol;
        if bad {
            return Err(ModelError::Payload {
                field: "inertia",
                value: format!("{:?}", inertia.transpose().as_slice()),
                reason: "must be symmetric, positive semi-definite and satisfy the triangle inequality"
                    .into(),
            });
        }
        Ok(Self { mass, com, inertia })
    }
}

/// Handle of an attached payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PayloadId(usize);

/// Room for this many payloads at once without allocating (more still works, but allocates).
const PAYLOAD_SLOTS: usize = 8;

/// An immutable robot model (only payloads and gravity can change after loading).
#[derive(Clone, Debug)]
pub struct Model {
    name: String,
    joints: Vec<Joint>,
    /// Body inertias in use: URDF inertia plus attached payloads.
    inertias: Vec<Inertia>,
    /// The same as 6×6 matrices (ABA's starting articulated inertias).
    inertia_matrices: Vec<Matrix6<f64>>,
    /// Processing order, parents before children.
    topo: Vec<usize>,
    frames: Vec<Frame>,
    gravity: Vec3,
    payloads: Vec<Option<(FrameId, Payload)>>,
    warnings: Vec<UrdfWarning>,
}

impl Model {
    /// Load a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_urdf_file_locked(path, &[])
    }

    /// Load a URDF file with the joints `locks` names fixed at the given positions
    /// ([`Model::from_urdf_locked`]).
    pub fn from_urdf_file_locked(path: impl AsRef<Path>, locks: &[(&str, f64)]) -> Result<Self> {
        let path = path.as_ref();
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("xacro")) {
            return Err(urdf::xacro_error(&path.display().to_string(), None));
        }
        let text = tdectl_files::read_to_string(path, tdectl_files::Limit::Urdf)
            .map_err(|source| ModelError::Io { path: path.to_path_buf(), source })?;
        urdf::parse(&text)
            .map_err(|e| urdf::xacro_error_for_file(e, &path.display().to_string()))
            .and_then(|robot| Self::from_urdf_locked(&robot, locks))
    }

    /// The reduced model of `robot` with the joints `locks` names fixed at the given positions
    /// (rad or m): their links merge into the parent body as a fixed joint's do, and q, v, τ keep
    /// the remaining movable joints in document order ([`urdf::lock_joints`]).
    pub fn from_urdf_locked(robot: &UrdfRobot, locks: &[(&str, f64)]) -> Result<Self> {
        Self::build(&urdf::lock_joints(robot, locks)?)
    }

    /// Load a URDF document held in memory.
    pub fn from_urdf_str(text: &str) -> Result<Self> {
        Self::from_urdf(&urdf::parse(text)?)
    }

    /// [`Model::from_urdf_str`] with the strictness of earlier versions: anything accepted with a
    /// warning ([`Model::warnings`]: an inertia failing a physical check, a joint moving no
    /// inertia) is an error instead.
    pub fn from_urdf_str_strict(text: &str) -> Result<Self> {
        Self::from_urdf(&urdf::parse_strict(text)?)?.strict()
    }

    /// The model, or the error of its first warning.
    pub fn strict(self) -> Result<Self> {
        match self.warnings.first() {
            Some(w) => Err(w.to_error()),
            None => Ok(self),
        }
    }

    /// What was accepted although a stricter reader would refuse it, in document order of the
    /// links, then the joints that move no inertia (forward dynamics fails naming them).
    pub fn warnings(&self) -> &[UrdfWarning] {
        &self.warnings
    }

    /// Build from a parsed URDF: check the tree, merge fixed joints, order the joints. Mimic
    /// followers are fixed at their offset (`Model::from_urdf_locked` with no locks).
    pub fn from_urdf(robot: &UrdfRobot) -> Result<Self> {
        Self::from_urdf_locked(robot, &[])
    }

    fn build(robot: &UrdfRobot) -> Result<Self> {
        let tree = LinkTree::new(robot)?;
        let root = tree.root(robot)?;
        let order = tree.breadth_first(robot, root)?;
        let (body_of_joint, nb) = movable_bodies(robot);
        let bodies = Bodies::build(robot, &tree, &order, &body_of_joint, nb);
        let mut joints = bodies.joints;
        merge_link_inertias(robot, &bodies.link_body, &bodies.link_place, &mut joints);
        add_rotor_inertias(robot, &body_of_joint, &mut joints)?;

        let nl = robot.links.len();
        let frames = (0..nl)
            .map(|l| Frame {
                name: robot.links[l].name.clone(),
                body: bodies.link_body[l],
                placement: bodies.link_place[l],
            })
            .collect();
        let inertias: Vec<Inertia> = joints.iter().map(|j| j.urdf_inertia).collect();
        let model = Model {
            name: robot.name.clone(),
            joints,
            inertia_matrices: inertias.iter().map(Inertia::to_matrix).collect(),
            inertias,
            topo: bodies.topo,
            frames,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            payloads: Vec::with_capacity(PAYLOAD_SLOTS),
            warnings: robot.warnings.clone(),
        };
        let mut model = model;
        model.check_moves_mass(robot)?;
        Ok(model)
    }

    /// A joint that moves no inertia makes M(q) singular: accepted with a warning (M(q), RNEA and
    /// the kinematics are still defined); forward dynamics fails naming the joint.
    fn check_moves_mass(&mut self, robot: &UrdfRobot) -> Result<()> {
        let mut data = crate::Data::new(self);
        let zeros = vec![0.0; self.nv()];
        let m = crate::crba(self, &mut data, &zeros)?;
        let scale = m.diagonal().abs().max().max(1e-300);
        for (i, j) in self.joints.iter().enumerate() {
            if m[(i, i)] <= 1e-12 * scale {
                let line = robot.joints.iter().find(|u| u.name == j.name).map_or(0, |u| u.line);
                self.warnings.push(UrdfWarning {
                    element: format!("joint '{}'", j.name),
                    line,
                    reason: "it moves no inertia (the links it carries have no <inertial> or zero mass \
                             and it has no rotor inertia): the joint-space inertia matrix is singular, \
                             forward dynamics will fail naming this joint"
                        .into(),
                });
            }
        }
        Ok(())
    }

    /// `<robot name>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of movable joints (= dimension of q, v, τ).
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints in q order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Joint names in q order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The same model with every joint on the general path of the algorithms (S's dot products
    /// in full), to check the coordinate-axis fast paths against.
    #[cfg(test)]
    pub(crate) fn without_unit_axes(&self) -> Model {
        let mut m = self.clone();
        for j in &mut m.joints {
            j.unit_axis = None;
        }
        m
    }

    /// Bodies in an order where every parent comes before its children.
    pub fn topological_order(&self) -> &[usize] {
        &self.topo
    }

    /// Inertia of body `i` in use (URDF inertia plus payloads), in the body frame.
    pub fn body_inertia(&self, i: usize) -> &Inertia {
        &self.inertias[i]
    }

    /// [`Model::body_inertia`] as a 6×6 matrix on `[linear; angular]` motions.
    pub fn body_inertia_matrix(&self, i: usize) -> &Matrix6<f64> {
        &self.inertia_matrices[i]
    }

    /// All frames (one per URDF link).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// A frame by its link name (or by a joint name, meaning the joint's child link).
    pub fn frame_id(&self, name: &str) -> Result<FrameId> {
        if let Some(i) = self.frames.iter().position(|f| f.name == name) {
            return Ok(FrameId(i));
        }
        if let Some(b) = self.joints.iter().position(|j| j.name == name) {
            // A movable joint's frame is its child link's frame, which is the body frame.
            if let Some(i) =
                self.frames.iter().position(|f| f.body == Some(b) && f.placement == Placement::identity())
            {
                return Ok(FrameId(i));
            }
        }
        Err(ModelError::UnknownFrame {
            name: name.to_string(),
            known: self.frames.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "),
        })
    }

    /// A frame; an error for a handle that came from another model.
    pub fn frame(&self, id: FrameId) -> Result<&Frame> {
        self.frames.get(id.0).ok_or_else(|| ModelError::UnknownFrame {
            name: format!("#{}", id.0),
            known: format!("{} frames", self.frames.len()),
        })
    }

    /// Gravity acceleration in the world frame (default `[0, 0, −9.81]` m/s²).
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }

    /// Set gravity (e.g. a wall or ceiling mount).
    pub fn set_gravity(&mut self, g: Vec3) -> Result<()> {
        if !g.iter().all(|x| x.is_finite()) {
            return Err(ModelError::Gravity { value: [g.x, g.y, g.z] });
        }
        self.gravity = g;
        Ok(())
    }

    /// Position limits `(lower, upper)` per joint.
    pub fn position_limits(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.joints.iter().map(|j| (j.limits.lower, j.limits.upper))
    }

    /// Velocity limits per joint.
    pub fn velocity_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.limits.velocity)
    }

    /// Effort limits per joint.
    pub fn effort_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.limits.effort)
    }

    /// Attach a payload to a frame. Changes the dynamics from the next call on; no allocation
    /// while fewer than eight payloads are attached. A payload on a fixed-base frame is
    /// accepted and has no effect on the dynamics.
    pub fn attach_payload(&mut self, frame: FrameId, payload: Payload) -> Result<PayloadId> {
        self.frame(frame)?;
        let slot = match self.payloads.iter().position(Option::is_none) {
            Some(s) => {
                self.payloads[s] = Some((frame, payload));
                s
            }
            None => {
                self.payloads.push(Some((frame, payload)));
                self.payloads.len() - 1
            }
        };
        if let Some(b) = self.frames[frame.0].body {
            self.refresh_inertia(b);
        }
        Ok(PayloadId(slot))
    }

    /// Remove a payload; returns it.
    pub fn detach_payload(&mut self, id: PayloadId) -> Result<Payload> {
        let taken = self.payloads.get_mut(id.0).and_then(Option::take);
        let (frame, payload) = taken.ok_or_else(|| ModelError::Payload {
            field: "id",
            value: format!("{}", id.0),
            reason: "no payload attached under this handle".into(),
        })?;
        if let Some(b) = self.frames[frame.0].body {
            self.refresh_inertia(b);
        }
        Ok(payload)
    }

    /// Payloads attached now.
    pub fn payloads(&self) -> impl Iterator<Item = (PayloadId, FrameId, &Payload)> {
        self.payloads.iter().enumerate().filter_map(|(i, p)| p.as_ref().map(|(f, pl)| (PayloadId(i), *f, pl)))
    }

    /// A copy with every body's URDF inertia (mass, first moment, rotational inertia) scaled by
    /// `inertia`, rotor inertia by `armature`, viscous friction by `viscous` and Coulomb friction
    /// by `coulomb`, and no payloads: an "identified" model with systematic errors, as given to
    /// model-based baselines (docs/ARCHITECTURE.md: 0.85, 0.8, 0.5, 0).
    pub fn scaled(&self, inertia: f64, armature: f64, viscous: f64, coulomb: f64) -> Result<Model> {
        for (field, v) in
            [("inertia", inertia), ("armature", armature), ("viscous", viscous), ("coulomb", coulomb)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::Payload {
                    field,
                    value: format!("{v}"),
                    reason: "a model scale factor must be finite and ≥ 0".into(),
                });
            }
        }
        let mut m = self.clone();
        m.payloads.clear();
        for (b, j) in m.joints.iter_mut().enumerate() {
            let i = &mut j.urdf_inertia;
            i.mass *= inertia;
            i.first_moment *= inertia;
            i.rotational *= inertia;
            j.armature *= armature;
            j.damping *= viscous;
            j.friction *= coulomb;
            m.inertias[b] = *i;
            m.inertia_matrices[b] = i.to_matrix();
        }
        Ok(m)
    }

    /// Replace body `i`'s URDF inertia (payloads stay attached on top). For regressors and
    /// identification; the inertia is not checked for physical consistency.
    pub fn set_body_inertia(&mut self, i: usize, inertia: Inertia) -> Result<()> {
        if i >= self.joints.len() {
            return Err(ModelError::Payload {
                field: "body",
                value: format!("{i}"),
                reason: format!("the model has {} bodies", self.joints.len()),
            });
        }
        let finite = inertia.mass.is_finite()
            && inertia.first_moment.iter().all(|x| x.is_finite())
            && inertia.rotational.iter().all(|x| x.is_finite());
        if !finite {
            return Err(ModelError::Payload {
                field: "inertia",
                value: format!("{inertia:?}"),
                reason: "must be finite".into(),
            });
        }
        self.joints[i].urdf_inertia = inertia;
        self.refresh_inertia(i);
        Ok(())
    }

    /// Set joint `i`'s rotor inertia (≥ 0).
    pub fn set_armature(&mut self, i: usize, armature: f64) -> Result<()> {
        if i >= self.joints.len() || !(armature.is_finite() && armature >= 0.0) {
            return Err(ModelError::Payload {
                field: "armature",
                value: format!("joint {i}: {armature}"),
                reason: "needs an existing joint and a finite value ≥ 0".into(),
            });
        }
        self.joints[i].armature = armature;
        Ok(())
    }

    /// Recompute a body's inertia from its URDF inertia and its payloads (no drift from
    /// repeated attach/detach).
    fn refresh_inertia(&mut self, body: usize) {
        let mut total = self.joints[body].urdf_inertia;
        for (frame, p) in self.payloads.iter().flatten() {
            let f = &self.frames[frame.0];
            if f.body == Some(body) {
                total += f.placement.act_inertia(&Inertia::from_com(p.mass, p.com, p.inertia));
            }
        }
        self.inertias[body] = total;
        self.inertia_matrices[body] = total.to_matrix();
    }
}

/// The URDF's links and joints as a graph: which links each joint connects, which joint each link
/// hangs from, which joints leave each link. Checks that every joint names existing links and
/// that no link is the child of two joints.
struct LinkTree {
    /// Per joint: parent and child link indices.
    joint_links: Vec<(usize, usize)>,
    /// parent_joint[link] = index into robot.joints of the joint whose child is the link.
    parent_joint: Vec<Option<usize>>,
    /// children[link] = indices into robot.joints of the joints whose parent is the link.
    children: Vec<Vec<usize>>,
}

impl LinkTree {
    fn new(robot: &UrdfRobot) -> Result<Self> {
        let nl = robot.links.len();
        let link_index = |name: &str, joint: &urdf::UrdfJoint, role: &str| {
            robot.links.iter().position(|l| l.name == name).ok_or_else(|| ModelError::Urdf {
                element: format!("joint '{}' <{role} link=\"{name}\">", joint.name),
                line: joint.line,
                reason: "no link of that name".into(),
            })
        };
        let mut joint_links = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            joint_links.push((link_index(&j.parent, j, "parent")?, link_index(&j.child, j, "child")?));
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; nl];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nl];
        for (k, (j, &(p, c))) in robot.joints.iter().zip(&joint_links).enumerate() {
            if let Some(other) = parent_joint[c] {
                return Err(ModelError::Urdf {
                    element: format!("link '{}'", j.child),
                    line: robot.links[c].line,
                    reason: format!(
                        "it is the child of two joints, '{}' and '{}'",
                        robot.joints[other].name, j.name
                    ),
                });
            }
            parent_joint[c] = Some(k);
            children[p].push(k);
        }
        Ok(Self { joint_links, parent_joint, children })
    }

    /// The one link without a parent joint; an error naming the roots, or the cycle, otherwise.
    fn root(&self, robot: &UrdfRobot) -> Result<usize> {
        let nl = robot.links.len();
        let roots: Vec<usize> = (0..nl).filter(|&l| self.parent_joint[l].is_none()).collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(ModelError::Urdf {
                element: format!("robot '{}'", robot.name),
                line: 0,
                reason: if nl == 0 {
                    "no links".into()
                } else if roots.is_empty() {
                    self.cycle_message(robot)
                } else {
                    format!("several root links ({}): the links must form one tree", names.join(", "))
                },
            });
        }
        Ok(roots[0])
    }

    /// When every link has a parent joint: walk up from a link until one repeats; the joints
    /// walked since its first visit form the cycle.
    fn cycle_message(&self, robot: &UrdfRobot) -> String {
        let mut walked: Vec<(usize, usize)> = Vec::new();
        let mut l = 0;
        while let Some(k) = self.parent_joint[l].filter(|_| walked.iter().all(|&(s, _)| s != l)) {
            walked.push((l, k));
            l = self.joint_links[k].0;
        }
        let start = walked.iter().position(|&(s, _)| s == l).unwrap_or(0);
        let cycle: Vec<&str> =
            walked[start..].iter().rev().map(|&(_, k)| robot.joints[k].name.as_str()).collect();
        format!("no root link: the joints {} form a cycle", cycle.join(", "))
    }

    /// Breadth-first from the root: a topological order of links; an error naming the links not
    /// reached.
    fn breadth_first(&self, robot: &UrdfRobot, root: usize) -> Result<Vec<usize>> {
        let nl = robot.links.len();
        let mut order = vec![root];
        let mut head = 0;
        while head < order.len() {
            let l = order[head];
            head += 1;
            order.extend(self.children[l].iter().map(|&k| self.joint_links[k].1));
        }
        if order.len() != nl {
            let stray: Vec<&str> =
                (0..nl).filter(|l| !order.contains(l)).map(|l| robot.links[l].name.as_str()).collect();
            return Err(ModelError::Urdf {
                element: format!("links {}", stray.join(", ")),
                line: 0,
                reason: "joint cycle: these links are not reachable from the root link".into(),
            });
        }
        Ok(order)
    }
}

/// Body index of each movable joint = its rank among movable joints in document order (`None`
/// for a fixed joint), and the number of bodies.
fn movable_bodies(robot: &UrdfRobot) -> (Vec<Option<usize>>, usize) {
    let mut body_of_joint: Vec<Option<usize>> = vec![None; robot.joints.len()];
    let mut nb = 0;
    for (k, j) in robot.joints.iter().enumerate() {
        if j.kind != UrdfJointKind::Fixed {
            body_of_joint[k] = Some(nb);
            nb += 1;
        }
    }
    (body_of_joint, nb)
}

/// The moving bodies and where every link sits on them.
struct Bodies {
    /// The body each link moves with (`None`: the base).
    link_body: Vec<Option<usize>>,
    /// Each link's placement in its body's frame.
    link_place: Vec<Placement>,
    /// The movable joints by body index, inertia and armature not yet added.
    joints: Vec<Joint>,
    /// Body processing order, parents before children.
    topo: Vec<usize>,
}

impl Bodies {
    /// Walk the links in topological `order`: a fixed joint's child joins its parent's body at the
    /// composed placement, a movable joint's child starts a body.
    fn build(
        robot: &UrdfRobot,
        tree: &LinkTree,
        order: &[usize],
        body_of_joint: &[Option<usize>],
        nb: usize,
    ) -> Self {
        let nl = robot.links.len();
        let mut link_body: Vec<Option<usize>> = vec![None; nl];
        let mut link_place: Vec<Placement> = vec![Placement::identity(); nl];
        let mut joints: Vec<Option<Joint>> = vec![None; nb];
        let mut topo = Vec::with_capacity(nb);
        for &l in &order[1..] {
            let k = tree.parent_joint[l].expect("non-root link has a parent joint");
            let j = &robot.joints[k];
            let p = tree.joint_links[k].0;
            let in_parent_body = link_place[p].compose(&j.origin);
            match body_of_joint[k] {
                None => {
                    link_body[l] = link_body[p];
                    link_place[l] = in_parent_body;
                }
                Some(b) => {
                    link_body[l] = Some(b);
                    link_place[l] = Placement::identity();
                    topo.push(b);
                    joints[b] = Some(movable_joint(j, link_body[p], in_parent_body));
                }
            }
        }
        let joints = joints.into_iter().map(|j| j.expect("every body built")).collect();
        Self { link_body, link_place, joints, topo }
    }
}

/// The model's joint for a movable URDF joint `j` hanging from body `parent` at `placement`
/// (its parent body's frame); inertia and armature zero until merged.
fn movable_joint(j: &urdf::UrdfJoint, parent: Option<usize>, placement: Placement) -> Joint {
    let kind = match j.kind {
        UrdfJointKind::Revolute => JointKind::Revolute,
        UrdfJointKind::Continuous => JointKind::Continuous,
        UrdfJointKind::Prismatic => JointKind::Prismatic,
        UrdfJointKind::Fixed => unreachable!(),
    };
    let subspace = match kind {
        JointKind::Prismatic => Motion { linear: j.axis, angular: Vec3::zeros() },
        _ => Motion { linear: Vec3::zeros(), angular: j.axis },
    };
    let unit_axis = match kind {
        JointKind::Prismatic => None,
        _ => coordinate_axis(&j.axis),
    };
    Joint {
        name: j.name.clone(),
        kind,
        parent,
        placement,
        axis: j.axis,
        subspace,
        unit_axis,
        urdf_inertia: Inertia::zero(),
        armature: 0.0,
        limits: JointLimits {
            lower: j.limits.lower,
            upper: j.limits.upper,
            velocity: j.limits.velocity,
            effort: j.limits.effort,
        },
        damping: j.damping,
        friction: j.friction,
    }
}

/// The coordinate axis ±e_k that `axis` is exactly, with its sign, or `None`.
fn coordinate_axis(axis: &Vec3) -> Option<(Axis, f64)> {
    let (x, y, z) = (axis.x, axis.y, axis.z);
    if y == 0.0 && z == 0.0 && x.abs() == 1.0 {
        Some((Axis::X, x))
    } else if x == 0.0 && z == 0.0 && y.abs() == 1.0 {
        Some((Axis::Y, y))
    } else if x == 0.0 && y == 0.0 && z.abs() == 1.0 {
        Some((Axis::Z, z))
    } else {
        None
    }
}

/// Merge each link's inertia into its body, moved to the body frame.
fn merge_link_inertias(
    robot: &UrdfRobot,
    link_body: &[Option<usize>],
    link_place: &[Placement],
    joints: &mut [Joint],
) {
    for l in 0..robot.links.len() {
        if let (Some(b), Some(inertial)) = (link_body[l], &robot.links[l].inertial) {
            let local = Inertia::from_com(
                inertial.mass,
                inertial.origin.translation,
                inertial.origin.rotation * inertial.inertia * inertial.origin.rotation.transpose(),
            );
            joints[b].urdf_inertia += link_place[l].act_inertia(&local);
        }
    }
}

/// Add the transmissions' rotor inertias to their joints' armature; errors for an unknown or a
/// fixed joint.
fn add_rotor_inertias(
    robot: &UrdfRobot,
    body_of_joint: &[Option<usize>],
    joints: &mut [Joint],
) -> Result<()> {
    for (jn, value) in &robot.armature {
        let Some(k) = robot.joints.iter().position(|j| &j.name == jn) else {
            return Err(ModelError::Urdf {
                element: format!("transmission for joint '{jn}'"),
                line: 0,
                reason: "no joint of that name".into(),
            });
        };
        match body_of_joint[k] {
            Some(b) => joints[b].armature += value,
            None => {
                return Err(ModelError::Urdf {
                    element: format!("transmission for joint '{jn}'"),
                    line: robot.joints[k].line,
                    reason: "a rotor inertia on a fixed joint".into(),
                })
            }
        }
    }
    Ok(())
}
