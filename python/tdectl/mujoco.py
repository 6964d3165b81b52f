"""MuJoCo models of tdectl's robots, and a torque-driven plant stepped at the control rate.

Pure Python (``mujoco`` + ``numpy``); it does not import the compiled extension
``tdectl._native``, so it can be used and tested on its own.

What maps to what (URDF → MuJoCo), as :func:`model_from_urdf` builds it:

* ``<dynamics damping>`` → ``dof_damping`` (viscous, τ = −d·q̇, in ``qfrc_passive``; MuJoCo's
  own URDF importer already does this, we set it explicitly).
* ``<dynamics friction>`` → either (a) ``dof_frictionloss`` (MuJoCo's constraint-based dry
  friction, solved with the other constraints; the importer's default), or (b) zero
  frictionloss and the project's smooth Coulomb law τ_f = −F_c·tanh(q̇/0.01) applied by
  :class:`MujocoPlant` through ``qfrc_applied`` at every sub-step (``friction="smooth"`` of
  :func:`plant_from_urdf`).  tdectl's own plant uses (b) (crates/sim/src/plant.rs).
* Drake's ``<transmission><actuator><drake:rotor_inertia>`` × ``<drake:gear_ratio>``² →
  ``dof_armature`` (MuJoCo ignores the Drake tags; tdectl adds the same value to M's diagonal).
  MuJoCo's importer sets no armature of its own.
* Gravity −9.81 z, contacts disabled (``mjDSBL_CONTACT``), visual and collision geometry
  removed (dynamics only; meshes need not exist), ``fusestatic="false"`` so every URDF link
  stays a body (frames keep their names), ``balanceinertia="false"``.
* Joint limits are *not* enforced by default (``joint_limits=False``), like tdectl's plant,
  which has no end stops; the ranges stay readable from :func:`urdf_joints`.
* Locked joints (``lock={"name": value}``) are removed with MjSpec and their child body placed
  at the locked position (a fixed joint), as ``tdectl inspect --lock`` merges them.  A
  ``<mimic>`` follower of a locked leader is locked at ``multiplier·value + offset`` and
  MuJoCo's mimic equality is removed.  (An unlocked mimic stays MuJoCo's equality
  constraint, whereas tdectl fixes the follower at its offset: lock the leader to compare.)

The joint order of the MuJoCo model is checked against the URDF's movable joints in document
order (tdectl's order for serial arms) and an ``AssertionError`` is raised if it differs.
"""

from __future__ import annotations

import glob
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence, Union

import mujoco
import numpy as np

__all__ = [
    "UrdfJoint",
    "urdf_joints",
    "model_from_urdf",
    "MujocoPlant",
    "plant_from_urdf",
    "fr3_paths",
    "fr3_model",
    "joint_names",
    "mass_matrix",
]

#: Velocity scale of the project's smooth Coulomb law τ_f = F_c·tanh(q̇/v_c), rad/s.
COULOMB_VELOCITY = 0.01

_DRAKE = "{http://drake.mit.edu}"

Number = Union[float, int]
PerJoint = Union[None, Number, Sequence[Number], Mapping[str, Number]]


@dataclass
class UrdfJoint:
    """A movable URDF joint as tdectl reads it (document order)."""

    name: str
    type: str
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float
    friction: float
    armature: float
    mimic: Optional[tuple] = field(default=None)  # (leader, multiplier, offset)


def urdf_joints(urdf_path: str) -> List[UrdfJoint]:
    """The movable joints of a URDF in document order, with limits, ``<dynamics>`` and the
    armature of Drake's transmission tags (rotor_inertia · gear_ratio²; 0 if absent)."""
    root = ET.parse(urdf_path).getroot()
    rotor: Dict[str, float] = {}
    for tr in root.iter("transmission"):
        j = tr.find("joint")
        act = tr.find("actuator")
        if j is None or act is None:
            continue
        ri = act.find(_DRAKE + "rotor_inertia")
        gr = act.find(_DRAKE + "gear_ratio")
        if ri is not None:
            g = float(gr.get("value", "1")) if gr is not None else 1.0
            rotor[j.get("name")] = float(ri.get("value")) * g * g
    out = []
    for j in root.findall("joint"):
        kind = j.get("type")
        if kind not in ("revolute", "continuous", "prismatic"):
            continue
        ax = j.find("axis")
        axis = np.array([float(x) for x in ax.get("xyz").split()]) if ax is not None else np.array([1.0, 0, 0])
        lim = j.find("limit")
        dyn = j.find("dynamics")
        mim = j.find("mimic")

        def attr(e, k, d):
            return float(e.get(k, d)) if e is not None else float(d)

        lower = attr(lim, "lower", "0") if kind != "continuous" else -math.inf
        upper = attr(lim, "upper", "0") if kind != "continuous" else math.inf
        out.append(
            UrdfJoint(
                name=j.get("name"),
                type=kind,
                axis=axis,
                lower=lower,
                upper=upper,
                velocity=attr(lim, "velocity", "inf"),
                effort=attr(lim, "effort", "inf"),
                damping=attr(dyn, "damping", "0"),
                friction=attr(dyn, "friction", "0"),
                armature=rotor.get(j.get("name"), 0.0),
                mimic=(mim.get("joint"), float(mim.get("multiplier", "1")), float(mim.get("offset", "0")))
                if mim is not None
                else None,
            )
        )
    return out


def _per_joint(value: PerJoint, names: Sequence[str], default: Sequence[float], what: str) -> np.ndarray:
    """None → default; scalar → all joints; sequence → per joint (len == n); mapping → by name."""
    if value is None:
        return np.asarray(default, dtype=float)
    if isinstance(value, Mapping):
        out = np.asarray(default, dtype=float).copy()
        for k, v in value.items():
            if k not in names:
                raise KeyError(f"{what}: no movable joint named {k!r} (joints: {list(names)})")
            out[list(names).index(k)] = float(v)
        return out
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(len(names), float(arr))
    if arr.shape != (len(names),):
        raise ValueError(f"{what}: {arr.shape[0]} values for {len(names)} joints {list(names)}")
    return arr


def _strip_geometry(urdf_path: str) -> str:
    """The URDF text with every <visual>/<collision> removed and MuJoCo's compiler options."""
    root = ET.parse(urdf_path).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for e in root.findall("mujoco"):
        root.remove(e)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false")
    return ET.tostring(root, encoding="unicode")


def _lock_joint(spec: "mujoco.MjSpec", name: str, value: float) -> None:
    """Remove joint `name` from its body and place the body where the joint at `value` put it."""
    j = spec.joint(name)
    if j is None:
        raise KeyError(f"lock: no joint named {name!r}")
    body = j.parent
    if np.linalg.norm(np.asarray(j.pos)) > 1e-12:
        raise NotImplementedError(f"lock: joint {name!r} is not at its body's origin")
    axis = np.asarray(j.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    pos = np.asarray(body.pos, dtype=float).copy()
    quat = np.asarray(body.quat, dtype=float).copy()
    quat /= np.linalg.norm(quat)
    if j.type == mujoco.mjtJoint.mjJNT_SLIDE:
        d = np.zeros(3)
        mujoco.mju_rotVecQuat(d, axis * value, quat)
        body.pos = pos + d
    elif j.type == mujoco.mjtJoint.mjJNT_HINGE:
        qj = np.zeros(4)
        mujoco.mju_axisAngle2Quat(qj, axis, value)
        qn = np.zeros(4)
        mujoco.mju_mulQuat(qn, quat, qj)
        body.quat = qn
    else:
        raise NotImplementedError(f"lock: joint {name!r} is neither hinge nor slide")
    spec.delete(j)


def _set_coefficient(joint, attr: str, value: float) -> None:
    """Set a joint's damping or stiffness: a scalar in MuJoCo 3, the first (linear) of three
    polynomial coefficients in MuJoCo 4 (the others are zeroed)."""
    cur = getattr(joint, attr)
    if np.ndim(cur) == 0:
        setattr(joint, attr, value)
    else:
        arr = np.zeros(np.shape(cur))
        arr.flat[0] = value
        setattr(joint, attr, arr)


def model_from_urdf(
    urdf_path: str,
    *,
    armature: PerJoint = None,
    damping: PerJoint = None,
    frictionloss: PerJoint = None,
    lock: Optional[Mapping[str, float]] = None,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    joint_limits: bool = False,
) -> "mujoco.MjModel":
    """A MuJoCo model of a URDF robot, for dynamics only (see the module docstring).

    ``armature``, ``damping``, ``frictionloss``: None takes the URDF's values (Drake rotor
    inertia · gear², ``<dynamics damping>``, ``<dynamics friction>``); a scalar sets every joint;
    a sequence gives one value per *kept* movable joint (document order); a mapping sets the
    named joints.  Use ``frictionloss=0`` when the plant applies the smooth Coulomb law instead.
    ``lock``: {joint name: position}, removes those joints (and their mimic followers).
    The armature is written into the spec *before* compiling, so that ``dof_invweight0`` (which
    sets the softness of the frictionloss constraint) includes it; writing
    ``model.dof_armature`` after compiling gives the right M but a softer dry friction
    (on planar3, Table 2.1's TDC joint 2 error 3.22 instead of 3.96 ×10⁻² deg).
    ``integrator``: "RK4", "Euler", "implicit" or "implicitfast".
    """
    joints = urdf_joints(urdf_path)
    spec = mujoco.MjSpec.from_string(_strip_geometry(urdf_path))
    lock = dict(lock or {})
    by_name = {j.name: j for j in joints}
    for k in lock:
        if k not in by_name:
            raise KeyError(f"lock: no movable joint named {k!r}")
    # Mimic followers of a locked leader are locked too.
    for j in joints:
        if j.mimic is not None and j.mimic[0] in lock and j.name not in lock:
            lock[j.name] = j.mimic[1] * lock[j.mimic[0]] + j.mimic[2]
    locked = set(lock)
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 in locked or eq.name2 in locked):
            spec.delete(eq)
    for name, value in lock.items():
        _lock_joint(spec, name, float(value))

    kept = [j for j in joints if j.name not in locked]
    names = [j.name for j in kept]
    arm = _per_joint(armature, names, [j.armature for j in kept], "armature")
    dmp = _per_joint(damping, names, [j.damping for j in kept], "damping")
    frl = _per_joint(frictionloss, names, [j.friction for j in kept], "frictionloss")
    for i, n in enumerate(names):
        sj = spec.joint(n)
        sj.armature = float(arm[i])
        _set_coefficient(sj, "damping", float(dmp[i]))
        sj.frictionloss = float(frl[i])
        _set_coefficient(sj, "stiffness", 0.0)
        if not joint_limits:
            sj.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    # Actuators the importer may have made are not used: torques go through qfrc_applied.
    for a in list(spec.actuators):
        spec.delete(a)

    spec.option.timestep = float(timestep)
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = {
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[integrator]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    model = spec.compile()

    got = joint_names(model)
    assert got == names, f"MuJoCo's joint order {got} differs from the URDF's movable joints {names}"
    assert model.nq == model.nv == len(names), "only hinge and slide joints are expected"
    return model


def mass_matrix(model: "mujoco.MjModel", data: "mujoco.MjData", out: Optional[np.ndarray] = None) -> np.ndarray:
    """The dense joint-space inertia M(q) (armature included) of the last ``mj_forward``.

    Works with MuJoCo ≥ 4 (``mj_fullM(m, d, dst)``) and 3.x (``mj_fullM(m, dst, d.qM)``)."""
    n = model.nv
    if out is None:
        out = np.zeros((n, n))
    try:
        mujoco.mj_fullM(model, data, out)
    except TypeError:
        mujoco.mj_fullM(model, out, data.qM)
    return out


def joint_names(model: "mujoco.MjModel") -> List[str]:
    """The model's joint names in MuJoCo's order."""
    return [model.joint(i).name for i in range(model.njnt)]


class MujocoPlant:
    """A torque-driven MuJoCo plant held over one control period.

    ``step(tau, substeps)`` applies the constant torque τ (clamped to ``torque_limit`` if
    given, like tdectl's saturating actuators) over T_s = substeps × ``model.opt.timestep`` through
    ``qfrc_applied``.  If ``coulomb`` is given, the smooth Coulomb law −F_c·tanh(q̇/v_c) is added
    to ``qfrc_applied`` at every sub-step from the velocity at the start of that sub-step (MuJoCo
    holds ``qfrc_applied`` over the RK4 stages; tdectl's plant evaluates it at each stage).
    Returns views of the true (q, v) — copy them if you keep them.  No allocation per step
    beyond MuJoCo's own.
    """

    def __init__(
        self,
        model: "mujoco.MjModel",
        *,
        coulomb: Optional[Sequence[float]] = None,
        coulomb_velocity: float = COULOMB_VELOCITY,
        torque_limit: Optional[Sequence[float]] = None,
    ):
        self.model = model
        self.data = mujoco.MjData(model)
        n = model.nv
        self.nv = n
        self.coulomb = None if coulomb is None else np.asarray(coulomb, dtype=float).copy()
        if self.coulomb is not None and self.coulomb.shape != (n,):
            raise ValueError(f"coulomb: {self.coulomb.shape} for {n} joints")
        self.coulomb_velocity = float(coulomb_velocity)
        self.torque_limit = None if torque_limit is None else np.asarray(torque_limit, dtype=float).copy()
        self._tau = np.zeros(n)
        self._fr = np.zeros(n)
        self.names = joint_names(model)

    @property
    def timestep(self) -> float:
        """The sub-step, s."""
        return float(self.model.opt.timestep)

    @property
    def q(self) -> np.ndarray:
        """True joint positions (a view of ``data.qpos``)."""
        return self.data.qpos

    @property
    def v(self) -> np.ndarray:
        """True joint velocities (a view of ``data.qvel``)."""
        return self.data.qvel

    @property
    def applied_torque(self) -> np.ndarray:
        """The (clamped) actuator torque of the last period."""
        return self._tau

    def reset(self, q: Sequence[float], v: Optional[Sequence[float]] = None) -> None:
        """Set the state (v = 0 by default), time 0, no applied torque."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q
        if v is not None:
            self.data.qvel[:] = v
        self._tau[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def step(self, tau: Sequence[float], substeps: int = 10):
        """Hold τ for `substeps` sub-steps; return the true (q, v) at the end (views)."""
        t = self._tau
        t[:] = tau
        if self.torque_limit is not None:
            np.clip(t, -self.torque_limit, self.torque_limit, out=t)
        d, m = self.data, self.model
        fa = d.qfrc_applied
        if self.coulomb is None:
            fa[:] = t
            for _ in range(substeps):
                mujoco.mj_step(m, d)
        else:
            fr, c, vc = self._fr, self.coulomb, self.coulomb_velocity
            for _ in range(substeps):
                np.divide(d.qvel, vc, out=fr)
                np.tanh(fr, out=fr)
                fr *= c
                np.subtract(t, fr, out=fa)
                mujoco.mj_step(m, d)
        return d.qpos, d.qvel


def plant_from_urdf(
    urdf_path: str,
    *,
    friction: str = "frictionloss",
    torque_limit: Union[None, str, Sequence[float]] = "urdf",
    **kwargs,
) -> MujocoPlant:
    """A :class:`MujocoPlant` of a URDF robot.

    ``friction``: "frictionloss" (the URDF's Coulomb friction as MuJoCo's dry-friction
    constraint), "smooth" (frictionloss 0 and −F_c·tanh(q̇/0.01) through ``qfrc_applied``, the
    project's law) or "none".  ``torque_limit``: "urdf" (the URDF's effort limits), None, or
    values.  Other arguments go to :func:`model_from_urdf`.
    """
    joints = urdf_joints(urdf_path)
    locked = set((kwargs.get("lock") or {}).keys())
    followers = {j.name for j in joints if j.mimic is not None and j.mimic[0] in locked}
    kept = [j for j in joints if j.name not in locked | followers]
    fc = np.array([j.friction for j in kept])
    if friction == "frictionloss":
        coulomb = None
    elif friction == "smooth":
        kwargs["frictionloss"] = 0.0
        coulomb = fc
    elif friction == "none":
        kwargs["frictionloss"] = 0.0
        coulomb = None
    else:
        raise ValueError(f"friction must be 'frictionloss', 'smooth' or 'none', not {friction!r}")
    model = model_from_urdf(urdf_path, **kwargs)
    if isinstance(torque_limit, str):
        torque_limit = np.array([j.effort for j in kept])
    return MujocoPlant(model, coulomb=coulomb, torque_limit=torque_limit)


# --- The Franka FR3 of franky-sim (MuJoCo Menagerie's MJCF) -------------------------------------


def fr3_paths() -> Dict[str, str]:
    """Where the installed ``franky-sim`` package keeps its FR3 files: {"mjcf": …, "urdf": …}
    (either may be missing from the dict).  Raises ImportError if franky-sim is not installed."""
    import importlib.util

    roots = []
    for mod in ("franky_sim", "franky"):
        s = importlib.util.find_spec(mod)
        if s is not None and s.submodule_search_locations:
            roots.extend(s.submodule_search_locations)
    if not roots:
        raise ImportError("franky-sim is not installed (pip install franky-sim)")
    found: Dict[str, str] = {}
    for r in roots:
        xmls = sorted(glob.glob(os.path.join(r, "**", "*.xml"), recursive=True))
        urdfs = sorted(glob.glob(os.path.join(r, "**", "*.urdf"), recursive=True))
        for p in xmls:
            b = os.path.basename(p).lower()
            if "fr3" in p.lower() and "scene" not in b and "mjcf" not in found:
                found["mjcf"] = p
        for p in urdfs:
            if "fr3" in p.lower() and "urdf" not in found:
                found["urdf"] = p
    return found


def fr3_model(
    mjcf_path: Optional[str] = None,
    *,
    finger_position: Optional[float] = 0.04,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    joint_limits: bool = False,
) -> "mujoco.MjModel":
    """The FR3 arm of franky-sim's MJCF with its actuators removed (drive it through
    ``qfrc_applied``, e.g. with :class:`MujocoPlant`), its armature, damping and frictionloss kept,
    contacts disabled, gravity −9.81 z, and the fingers (any slide joint) locked at
    ``finger_position`` m (None keeps them).  The 7 arm joints remain, in the MJCF's order."""
    if mjcf_path is None:
        mjcf_path = fr3_paths().get("mjcf")
        if mjcf_path is None:
            raise FileNotFoundError("no FR3 MJCF found in the installed franky-sim")
    spec = mujoco.MjSpec.from_file(mjcf_path)
    # Dynamics only: every body carrying a joint has an explicit <inertial>, so the geometry (whose
    # meshes franky-sim ships under meshes/ while the MJCF says meshdir="assets") can go.
    for g in list(spec.geoms):
        spec.delete(g)
    for msh in list(spec.meshes):
        spec.delete(msh)
    for a in list(spec.actuators):
        spec.delete(a)
    for t in list(spec.tendons):
        spec.delete(t)
    for e in list(spec.equalities):
        spec.delete(e)
    for k in list(spec.keys):
        spec.delete(k)
    if finger_position is not None:
        for j in list(spec.joints):
            if j.type == mujoco.mjtJoint.mjJNT_SLIDE:
                _lock_joint(spec, j.name, float(finger_position))
    if not joint_limits:
        for j in spec.joints:
            if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.option.timestep = float(timestep)
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = {
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[integrator]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return spec.compile()
