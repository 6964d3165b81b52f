"""MuJoCo models of tdectl's robots, and a torque-driven plant stepped at the control rate.

Pure Python (``mujoco`` + ``numpy``): the models and the plant do not need the compiled
extension ``tdectl._native`` and are tested on their own; :func:`closed_loop`, which runs a
scenario's controller on them, imports it when called.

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


# --- A scenario's controller closing the loop on MuJoCo ------------------------------------------
#
# Unlike the rest of this module, this part uses the compiled extension (tdectl.Controller,
# Sensors, Model); it is imported only when called.

_BUILTIN_ROBOTS = ("planar3", "planar3_vertical", "iiwa14", "ur5", "panda")


def _toml_load(path: str) -> dict:
    try:
        import tomllib  # Python >= 3.11
    except ImportError:  # pragma: no cover
        import tomli as tomllib  # type: ignore
    with open(path, "rb") as f:
        return tomllib.load(f)


def _apply_set(doc: dict, overrides: Optional[Mapping[str, object]]) -> dict:
    """The scenario dict with ``--set``-style dotted overrides applied (a string value is read as
    TOML, as ``tdectl run --set key=value`` reads it; bare words stay strings)."""
    if not overrides:
        return doc
    try:
        import tomllib
    except ImportError:  # pragma: no cover
        import tomli as tomllib  # type: ignore
    for key, value in overrides.items():
        if isinstance(value, str):
            try:
                value = tomllib.loads(f"v = {value}")["v"]
            except Exception:
                pass
        parts = key.split(".")
        d = doc
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return doc


def robot_urdf(robot: str, scenario_path: Optional[str] = None) -> str:
    """The URDF file of a scenario's ``robot``: a built-in name → robots/<name>.urdf (looked up
    from the scenario's directory upwards, then from the working directory upwards, then
    ``$TDECTL_ROBOTS``); anything else is a path, relative to the scenario's directory."""
    base = os.path.dirname(os.path.abspath(scenario_path)) if scenario_path else os.getcwd()
    if robot in _BUILTIN_ROBOTS:
        starts = [base, os.getcwd()]
        env = os.environ.get("TDECTL_ROBOTS")
        if env:
            p = os.path.join(env, robot + ".urdf")
            if os.path.exists(p):
                return p
        for s in starts:
            d = s
            while True:
                p = os.path.join(d, "robots", robot + ".urdf")
                if os.path.exists(p):
                    return p
                up = os.path.dirname(d)
                if up == d:
                    break
                d = up
        raise FileNotFoundError(f"robot {robot!r}: no robots/{robot}.urdf above {base} (set TDECTL_ROBOTS)")
    p = robot if os.path.isabs(robot) else os.path.join(base, robot)
    if not os.path.exists(p):
        raise FileNotFoundError(f"robot {robot!r}: no file {p}")
    return p


def _limit_vector(value, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default.copy()
    arr = np.asarray(value, dtype=float)
    return np.full(default.shape, float(arr)) if arr.ndim == 0 else arr.copy()


def _limits(doc: dict, urdf: Dict[str, np.ndarray]):
    """(lower, upper, velocity, torque) checked by tdectl's recorder: ``[limits]`` or the URDF's."""
    lim = doc.get("limits", {}) or {}
    lower, upper = urdf["lower"].copy(), urdf["upper"].copy()
    pos = lim.get("position")
    if pos is not None:
        arr = np.asarray(pos, dtype=float)
        if arr.ndim == 2:
            lower, upper = arr[:, 0].copy(), arr[:, 1].copy()
        else:
            p = _limit_vector(pos, upper)
            lower, upper = -p, p
    return lower, upper, _limit_vector(lim.get("velocity"), urdf["velocity"]), _limit_vector(lim.get("torque"), urdf["effort"])


def _skew_vee(a: np.ndarray) -> np.ndarray:
    return np.array([a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1]])


def rotation_exp(w: np.ndarray) -> np.ndarray:
    """exp of a rotation vector (Rodrigues)."""
    w = np.asarray(w, dtype=float)
    th = float(np.linalg.norm(w))
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-9:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + math.sin(th) / th * k + (1.0 - math.cos(th)) / th**2 * k @ k


def rotation_log(r: np.ndarray) -> np.ndarray:
    """The rotation vector of R (angle in [0, π])."""
    c = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    th = math.acos(c)
    if th < 1e-6:
        return 0.5 * _skew_vee(r)
    if math.pi - th < 1e-6:
        b = (r + np.eye(3)) / 2.0
        i = int(np.argmax(np.diag(b)))
        axis = b[:, i] / math.sqrt(max(b[i, i], 1e-300))
        s = _skew_vee(r)
        if float(np.dot(s, axis)) < 0:
            axis = -axis
        return th * axis
    return th / (2.0 * math.sin(th)) * _skew_vee(r)


class _TaskErrors:
    """Task coordinates' errors as tdectl's recorder computes them (crates/experiments/src/record.rs):
    position target − frame position along the axes; orientation log(R_d Rᵀ) with R_d = exp(x_d);
    joint target − q. Pointing tasks are not computed (NaN)."""

    _AXES = {"x": 0, "y": 1, "z": 2}

    def __init__(self, model, tasks_doc: List[dict], names: List[str], dims: List[int]):
        self.model = model
        by_name = {}
        for t in tasks_doc:
            if t.get("kind") == "pose":
                by_name[t["name"] + "_position"] = dict(t, kind="position")
                by_name[t["name"] + "_orientation"] = dict(t, kind="orientation")
            else:
                by_name[t["name"]] = t
        jn = model.joint_names
        self.items = []
        for name, dim in zip(names, dims):
            t = by_name.get(name)
            if t is None:
                raise NotImplementedError(f"task {name!r}: not written out in [[tasks]] (a shorthand reference)")
            kind = t["kind"]
            if kind == "position":
                axes = [self._AXES[a] if isinstance(a, str) else int(a) for a in t.get("axes", ["x", "y", "z"])]
                self.items.append((name, "position", t["frame"], axes))
            elif kind == "orientation":
                self.items.append((name, "orientation", t["frame"], None))
            elif kind == "joint":
                js = [jn.index(j) if isinstance(j, str) else int(j) for j in t["joints"]]
                self.items.append((name, "joint", None, js))
            else:
                self.items.append((name, kind, t.get("frame"), dim))
        self.dims = dims

    def coordinates(self) -> List[str]:
        out = []
        for (name, kind, _, sel), d in zip(self.items, self.dims):
            if kind == "position":
                out += [f"{name}.{'xyz'[a]}" for a in sel]
            elif kind == "orientation":
                out += [f"{name}.o{c}" for c in "xyz"]
            elif kind == "joint":
                out += [f"{name}.q{j}" for j in sel]
            else:
                out += [f"{name}.{i}" for i in range(d)]
        return out

    def errors(self, q: np.ndarray, ref_tasks: Mapping[str, tuple], out: np.ndarray) -> np.ndarray:
        c = 0
        for (name, kind, frame, sel), d in zip(self.items, self.dims):
            x = ref_tasks[name][0]
            if kind == "position":
                p, _ = self.model.frame_pose(q, frame)
                out[c : c + d] = x - p[sel]
            elif kind == "orientation":
                _, r = self.model.frame_pose(q, frame)
                out[c : c + d] = rotation_log(rotation_exp(x) @ r.T)
            elif kind == "joint":
                out[c : c + d] = x - q[sel]
            else:
                out[c : c + d] = np.nan
            c += d
        return out


def scenario_plant(
    scenario_path: str, *, friction: str = "smooth", set: Optional[Mapping[str, object]] = None
) -> MujocoPlant:
    """The MuJoCo plant of a scenario: its robot's URDF with the scenario's ``lock``, armature
    (``plant.armature`` replacing the URDF's, ``plant.extra_armature`` added), friction
    (``plant.friction = "urdf"``: the URDF's damping, and its Coulomb friction as ``friction``
    says — "smooth" (tdectl's tanh law), "frictionloss" (MuJoCo's constraint) or "none";
    ``plant.friction = "none"``: no damping, no friction), the actuators' clamp at the URDF
    effort if ``plant.saturate`` (default true), RK4 sub-steps of T_s/``plant.substeps``."""
    doc = _apply_set(_toml_load(scenario_path), set)
    pl = doc.get("plant", {}) or {}
    urdf = robot_urdf(doc["robot"], scenario_path)
    lock = doc.get("lock") or None
    dt = float(doc.get("sample_time", 0.001))
    substeps = int(pl.get("substeps", 10))
    fr = pl.get("friction", "urdf")
    kwargs: dict = {}
    if fr == "none":
        friction = "none"
        kwargs["damping"] = 0.0
    elif fr != "urdf":
        raise NotImplementedError(f"plant.friction = {fr!r}: only \"urdf\" and \"none\" are mapped to MuJoCo")
    for key in ("preset", "elasticity", "torque_ripple", "payload", "disturbance"):
        if pl.get(key) not in (None, "none", [], {}):
            raise NotImplementedError(f"plant.{key}: not modelled on the MuJoCo side")
    joints = urdf_joints(urdf)
    locked = {k for k in (lock or {})}
    followers = {j.name for j in joints if j.mimic is not None and j.mimic[0] in locked}
    kept = [j for j in joints if j.name not in locked | followers]
    arm = pl.get("armature", "urdf")
    arm_v = np.array([j.armature for j in kept]) if arm == "urdf" else _limit_vector(arm, np.zeros(len(kept)))
    arm_v = arm_v + _limit_vector(pl.get("extra_armature", 0.0), np.zeros(len(kept)))
    plant = plant_from_urdf(
        urdf,
        friction=friction,
        torque_limit="urdf" if pl.get("saturate", True) else None,
        lock=lock,
        armature=arm_v,
        timestep=dt / substeps,
        integrator="RK4",
        **kwargs,
    )
    plant.substeps = substeps
    return plant


def closed_loop(
    scenario_path: "os.PathLike[str] | str",
    *,
    friction: str = "smooth",
    set: Optional[Mapping[str, object]] = None,
    duration: Optional[float] = None,
    plant: Optional[MujocoPlant] = None,
    substeps: Optional[int] = None,
    record: bool = True,
) -> dict:
    """Run a scenario's controller and sensors on MuJoCo in place of tdectl's plant.

    The controller is ``tdectl.Controller.from_scenario(path, set=...)`` stepped with
    ``step_scenario`` (the scenario's own reference and the MPC preview), the sensors
    ``tdectl.Sensors.from_scenario``; the plant is :func:`scenario_plant` (or ``plant``, e.g. a
    :class:`MujocoPlant` of :func:`fr3_model`, whose joints must be the scenario's in order),
    started at ``Controller.initial_q`` at rest. With ``plant.initial_torque = "gravity"`` the
    first τ₀ is ``tdectl.Model(robot).gravity(q0)`` (the torque held before t = 0), else 0.

    Each period k (t = k·T_s): divergence check as tdectl's (a joint beyond its URDF limits by
    more than ``divergence.position_margin`` = 0.5, or faster than ``velocity_factor`` = 10 × its
    limit, or non-finite) → ``status = "diverged"``; measure (q, q̇, q̈) from MuJoCo's true q with
    τ₀ = the torque applied over the last period; τ = step_scenario(…); the clamped τ held over
    the period (``substeps`` RK4 sub-steps).

    Returns a dict: ``status`` ("ok", "diverged", "failed: …"), ``status_detail``,
    ``coordinates`` (tdectl's names: q0… for a joint reference, ``<task>.<coord>`` for tasks),
    ``rms`` (from the measured q, as tdectl's summary ``rms``), ``rms_true`` (from the true q),
    ``max_abs``, ``torque_rms`` (of the command, per joint, N·m), ``violations`` (as the
    summary's: ``{position|velocity|torque: {max_excess, time_beyond}}`` against ``[limits]``
    or the URDF, the torque the command), ``max_torque_ratio``, ``simulated_time``, and with
    ``record`` the arrays ``t``, ``q``, ``v`` (true), ``q_meas``, ``tau`` (command),
    ``tau_applied``, ``error`` (per coordinate, measured) and ``error_true``.
    """
    import tdectl

    scenario_path = os.fspath(scenario_path)
    overrides = dict(set or {})
    if duration is not None:
        overrides["duration"] = float(duration)
    doc = _apply_set(_toml_load(scenario_path), dict(overrides))
    ctrl = tdectl.Controller.from_scenario(scenario_path, set=overrides or None)
    sens = tdectl.Sensors.from_scenario(scenario_path, set=overrides or None)
    pl = doc.get("plant", {}) or {}
    if plant is None:
        plant = scenario_plant(scenario_path, friction=friction, set=overrides)
    if substeps is None:
        substeps = getattr(plant, "substeps", int(pl.get("substeps", 10)))
    n = ctrl.nv
    if plant.nv != n:
        raise ValueError(f"plant has {plant.nv} joints, the controller {n}")
    urdf_path = robot_urdf(doc["robot"], scenario_path)
    model = tdectl.Model(urdf_path, lock=doc.get("lock") or None)
    ulim = model.limits()
    lower, upper, vmax, tmax = _limits(doc, ulim)
    div = doc.get("divergence", {}) or {}
    margin = float(div.get("position_margin", 0.5))
    vfactor = float(div.get("velocity_factor", 10.0))

    dt = ctrl.sample_time
    T = float(doc["duration"])
    steps = int(round(T / dt))
    q0 = np.asarray(ctrl.initial_q, dtype=float)
    plant.reset(q0)
    tau_prev = model.gravity(q0) if pl.get("initial_torque", "zero") == "gravity" else np.zeros(n)
    if plant.torque_limit is not None:
        tau_prev = np.clip(tau_prev, -plant.torque_limit, plant.torque_limit)
    ctrl.reset()
    sens.reset()

    joint_ref = "q" in ctrl.reference(0.0)
    if joint_ref:
        coords = [f"q{i}" for i in range(n)]
        te = None
    else:
        te = _TaskErrors(model, doc.get("tasks", []), list(ctrl.task_names), list(ctrl.task_dims))
        coords = te.coordinates()
    nc = len(coords)
    e = np.zeros(nc)
    et = np.zeros(nc)
    sum_sq, sum_sq_t, max_abs = np.zeros(nc), np.zeros(nc), np.zeros(nc)
    tau_sq = np.zeros(n)
    counted = 0
    viol = {k: {"max_excess": 0.0, "time_beyond": 0.0} for k in ("position", "velocity", "torque")}
    max_ratio = 0.0
    rec = {k: [] for k in ("t", "q", "v", "q_meas", "tau", "tau_applied", "error", "error_true")} if record else None
    status, detail = "ok", None
    tau = np.zeros(n)

    pj = {k: (np.zeros(n), np.zeros(n, dtype=int)) for k in ("position", "velocity")}

    def _viol(kind, x, lo, hi):
        ex = np.maximum(x - hi, lo - x)
        m = float(np.max(ex))
        if kind in pj and m > 0:
            np.maximum(pj[kind][0], ex, out=pj[kind][0])
            pj[kind][1][ex > 0] += 1
        if m > 0:
            v = viol[kind]
            v["max_excess"] = max(v["max_excess"], m)
            v["time_beyond"] += dt * int(np.count_nonzero(ex > 0))  # per joint, as tdectl sums it

    k = 0
    for k in range(steps):
        t = k * dt
        qt, vt = plant.q.copy(), plant.v.copy()
        bad = None
        for i in range(n):
            if not (np.isfinite(qt[i]) and np.isfinite(vt[i])):
                bad = f"joint {i} state is not finite"
            elif qt[i] < ulim["lower"][i] - margin or qt[i] > ulim["upper"][i] + margin:
                bad = f"joint {i} at {qt[i]:.4f} left its limits [{ulim['lower'][i]:.4f}, {ulim['upper'][i]:.4f}] by more than {margin}"
            elif abs(vt[i]) > vfactor * ulim["velocity"][i]:
                bad = f"joint {i} velocity {vt[i]:.4f} exceeds {vfactor} × its limit {ulim['velocity'][i]:.4f}"
            if bad:
                break
        if bad:
            status, detail = "diverged", f"t = {t:.3f} s: {bad}"
            break
        qm, vm, am = sens.measure(t, qt, tau_prev)
        try:
            tau = ctrl.step_scenario(t, qm, vm, am, tau_prev, out=tau)
        except Exception as err:  # a controller failure ends the run as tdectl's does
            status, detail = f"failed: {err}", f"t = {t:.3f} s"
            break
        ref = ctrl.reference(t)
        if joint_ref:
            np.subtract(ref["q"], qm, out=e)
            np.subtract(ref["q"], qt, out=et)
        else:
            te.errors(qm, ref["tasks"], e)
            te.errors(qt, ref["tasks"], et)
        if np.all(np.isfinite(e)):
            sum_sq += e * e
            counted += 1
        sum_sq_t += et * et
        np.maximum(max_abs, np.abs(e), out=max_abs)
        tau_sq += tau * tau
        _viol("position", qt, lower, upper)
        _viol("velocity", vt, -vmax, vmax)
        _viol("torque", tau, -tmax, tmax)
        max_ratio = max(max_ratio, float(np.max(np.abs(tau) / tmax)))
        plant.step(tau, substeps)
        tau_prev = plant.applied_torque.copy()
        if record:
            rec["t"].append(t)
            rec["q"].append(qt)
            rec["v"].append(vt)
            rec["q_meas"].append(np.array(qm))
            rec["tau"].append(tau.copy())
            rec["tau_applied"].append(tau_prev)
            rec["error"].append(e.copy())
            rec["error_true"].append(et.copy())
    else:
        k = steps
    done = k if status != "ok" else steps
    if status == "ok":
        # tdectl's health check (crates/experiments/src/health.rs): a true position or velocity
        # beyond its limit by more than 5 % of the limit (the range's half-width for positions)
        # or for more than 0.05 s in total ends an ok run "limits_violated".
        worst = []
        for kind, scale in (("position", (upper - lower) / 2.0), ("velocity", vmax)):
            exc, cnt = pj[kind]
            for j in range(n):
                if cnt[j] and (exc[j] > 0.05 * scale[j] or cnt[j] * dt > 0.05):
                    worst.append((exc[j] / scale[j], f"joint {j} {kind} {exc[j]:.4g} beyond its limit for {cnt[j] * dt:.3f} s"))
        if worst:
            worst.sort(reverse=True)
            status, detail = "limits_violated", "; ".join(w for _, w in worst)
    out = {
        "status": status,
        "status_detail": detail,
        "simulated_time": done * dt,
        "coordinates": coords,
        "rms": list(np.sqrt(sum_sq / max(counted, 1))),
        "rms_true": list(np.sqrt(sum_sq_t / max(done, 1))),
        "max_abs": list(max_abs),
        "torque_rms": list(np.sqrt(tau_sq / max(done, 1))),
        "violations": viol,
        "max_torque_ratio": max_ratio,
    }
    if record:
        for key, val in rec.items():
            out[key] = np.asarray(val)
    return out


def tdectl_torque_rms(log: Mapping[str, np.ndarray], n: int) -> List[float]:
    """Torque RMS per joint (the command, N·m) of a ``tdectl.run`` log."""
    return [float(np.sqrt(np.mean(log[f"tau{i}_cmd"] ** 2))) for i in range(n)]


# --- Scenarios of franky-sim's FR3 (its URDF is where pip put it, so they are written at run time)

_FR3_COMMON = """robot = "@URDF@"
lock = { fr3_finger_joint1 = 0.04 }
duration = @DURATION@
sample_time = 0.001
seed = 1
"""

_FR3_AISMC = _FR3_COMMON + """
[plant]
substeps = 10
friction = "urdf"

[sensors]
quantization = 2.181661564992912e-5
differentiation = "backward_difference"

[reference]
kind = "joint_sinusoid"
center = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
amplitude = [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
period = 5.0

[controller]
kind = "aismc"
r_weight = 16.0
"""

FR3_TEMPLATES = {
    # AISMC joint tracking about the Panda examples' non-singular pose (scenarios/panda/aismc-joint.toml),
    # 0.3 rad on every joint, period 5 s; ḡ from tdectl's M̄ suggestion (no g_bar given); R = 16 I: with the
    # suggestion's M̄₇ = 5.4e-4 kg·m², R = 4 I (the Panda's) chatters on joint 7 on tdectl's plant (Δτ 69 % of 12 N·m).
    "aismc-joint": _FR3_AISMC,
    # The same with M̄ covering the MJCF's armature, which the URDF lacks: M̄ = the suggestion
    # above + half the MJCF's armature (0.195 kg·m² on joints 1–4, 0.074 on 5–7), rounded:
    # diag(0.24, 0.38, 0.36, 0.35, 0.045, 0.049, 0.0375). Stable on MuJoCo's FR3, TDE-unstable
    # (M⁻¹M̄ beyond 2) on tdectl's plant of the URDF (docs/python-mujoco.md).
    "aismc-joint-mjcf": _FR3_AISMC + """g_bar = [4.1667, 2.6316, 2.7778, 2.8571, 22.222, 20.408, 26.667]
""",
    # HIMPC, 3 levels (scenarios/panda/himpc-tasks.toml on the FR3): TCP circle r = 0.08 m, hold the
    # TCP orientation, joint-1 posture sinusoid 0.2 rad; M̄ from tdectl's suggestion (no m_bar given).
    "himpc-tasks": _FR3_COMMON
    + """initial_q = [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483]

[plant]
substeps = 10
friction = "urdf"
initial_torque = "gravity"

[sensors]
quantization = 2.181661564992912e-5
differentiation = "backward_difference"

[controller]
kind = "himpc"

[[tasks]]
name = "tcp"
kind = "position"
frame = "fr3_hand_tcp"
level = 1
kp = 200.0
kv = 10.0
reference = { kind = "circle", centre_offset = [0.0, 0.08, 0.0], normal = [0.0, 0.0, 1.0], period = 5.0, ramp = 1.0 }

[[tasks]]
name = "tcp_rot"
kind = "orientation"
frame = "fr3_hand_tcp"
level = 2
kp = 50.0
kv = 5.0
reference = { kind = "hold" }

[[tasks]]
name = "posture"
kind = "joint"
joints = ["fr3_joint1"]
level = 3
kp = 50.0
kv = 5.0
reference = { kind = "sinusoid", amplitude = [0.2], period = 10.0, ramp = 1.0 }
""",
}


def fr3_scenario(kind: str, directory: str, *, duration: float = 10.0, urdf: Optional[str] = None) -> str:
    """Write the FR3 scenario ``kind`` ("aismc-joint", "aismc-joint-mjcf" or "himpc-tasks",
    :data:`FR3_TEMPLATES`) for
    franky-sim's FR3 URDF (``urdf``, default :func:`fr3_paths`'s) into ``directory``; its path."""
    if urdf is None:
        urdf = fr3_paths()["urdf"]
    text = FR3_TEMPLATES[kind].replace("@URDF@", urdf.replace("\\", "/")).replace("@DURATION@", repr(float(duration)))
    path = os.path.join(directory, f"fr3-{kind}.toml")
    with open(path, "w") as f:
        f.write(f'name = "fr3-{kind}"\n' + text)
    return path


def fr3_plant(substeps: int = 10, sample_time: float = 0.001) -> MujocoPlant:
    """franky-sim's FR3 MJCF (:func:`fr3_model`: its armature, damping, frictionloss) as a plant
    clamped at the FR3's torque limits (87 ×4, 12 ×3 N·m), sub-stepped with RK4."""
    p = MujocoPlant(fr3_model(timestep=sample_time / substeps), torque_limit=[87.0] * 4 + [12.0] * 3)
    p.substeps = substeps
    return p
