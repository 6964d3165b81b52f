"""Pinocchio reference ("oracle") shared by gen_fixtures.py and check_urdf_with_pinocchio.py.

Loads a URDF with Pinocchio and evaluates rigid-body dynamics and frame kinematics in the
*tdectl joint convention*:

* joint order = document order of the movable (revolute, continuous, prismatic) ``<joint>``
  elements of the URDF, not Pinocchio's depth-first internal order;
* one coordinate per joint: an angle (rad) or a displacement (m).  Pinocchio represents a
  ``continuous`` joint by (cos q, sin q) with nq = 2, nv = 1; this module converts;
* armature = Drake ``<drake:rotor_inertia>`` * ``<drake:gear_ratio>``^2 read from the URDF
  transmissions (Pinocchio's URDF parser ignores them) and stored in ``model.armature``;
* an optional payload (rigid body) is lumped into the body that carries a frame.

Quantities (see ``Oracle.evaluate``): tau = RNEA(q, v, a), M (full symmetric, incl. armature),
h = C(q, v) v + g(q), g, C (Pinocchio's Christoffel-consistent Coriolis matrix),
qdd = ABA(q, v, tau_in), pose of the frame in the world, frame Jacobian (LOCAL_WORLD_ALIGNED,
rows linear then angular), jdot_qdot = classical frame-origin acceleration at qdd = 0.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
DRAKE_NS = "http://drake.mit.edu"

# Ranges of the random states (see random_state).
ACC_RANGE_REVOLUTE = 5.0  # rad/s^2
ACC_RANGE_PRISMATIC = 1.0  # m/s^2
DEFAULT_TAU_RANGE = 10.0  # used when the effort limit is 0 or missing
DEFAULT_VEL_RANGE = 1.0  # used when the velocity limit is 0 or missing (not in the brief)


@dataclass
class JointInfo:
    """A movable URDF joint as written in the document."""

    name: str
    type: str
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    armature: float = 0.0


@dataclass
class Payload:
    """Rigid-body payload attached to a frame: mass, com and inertia (about com) in frame axes."""

    frame: str
    mass: float
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    @classmethod
    def point_mass(cls, frame: str, mass: float) -> "Payload":
        return cls(frame=frame, mass=float(mass))

    def to_json(self) -> dict:
        return {
            "frame": self.frame,
            "mass": float(self.mass),
            "com": [float(x) for x in self.com],
            "inertia": [[float(x) for x in row] for row in self.inertia],
        }


def _float_attr(elem, attr):
    if elem is None or elem.get(attr) is None:
        return None
    return float(elem.get(attr))


def read_urdf_joints(urdf_path) -> list[JointInfo]:
    """Movable joints in URDF document order, with limits and Drake-transmission armature."""
    root = ET.parse(str(urdf_path)).getroot()
    joints = []
    for j in root.findall("joint"):
        jtype = j.get("type")
        if jtype == "fixed":
            continue
        if jtype not in MOVABLE_TYPES:
            raise NotImplementedError(f"joint {j.get('name')!r}: type {jtype!r} not supported")
        if j.find("mimic") is not None:
            raise NotImplementedError(f"joint {j.get('name')!r}: mimic joints not supported")
        lim = j.find("limit")
        joints.append(
            JointInfo(
                name=j.get("name"),
                type=jtype,
                lower=_float_attr(lim, "lower") if jtype != "continuous" else None,
                upper=_float_attr(lim, "upper") if jtype != "continuous" else None,
                velocity=_float_attr(lim, "velocity"),
                effort=_float_attr(lim, "effort"),
            )
        )

    by_name = {j.name: j for j in joints}
    ns = {"drake": DRAKE_NS}
    for tr in root.findall("transmission"):
        tj = tr.find("joint")
        act = tr.find("actuator")
        if tj is None or act is None:
            continue
        rotor = act.find("drake:rotor_inertia", ns)
        if rotor is None:
            continue
        gear = act.find("drake:gear_ratio", ns)
        ratio = float(gear.get("value")) if gear is not None else 1.0
        name = tj.get("name")
        if name not in by_name:
            raise ValueError(f"transmission {tr.get('name')!r} refers to unknown movable joint {name!r}")
        by_name[name].armature += float(rotor.get("value")) * ratio * ratio
    return joints


def _sym_from_upper(m: np.ndarray) -> np.ndarray:
    """Full symmetric matrix from the upper triangle (crba may leave the lower one unset)."""
    u = np.triu(m)
    return u + np.triu(m, 1).T


class Oracle:
    """Pinocchio model of one URDF + frame (+ payload), evaluated in tdectl joint order."""

    def __init__(self, urdf_path, frame: str, payload: Payload | None = None):
        self.urdf_path = Path(urdf_path)
        self.frame = frame
        self.payload = payload
        self.joints = read_urdf_joints(self.urdf_path)
        self.model = pin.buildModelFromUrdf(str(self.urdf_path))
        model = self.model

        pin_names = [model.names[j] for j in range(1, model.njoints)]
        doc_names = [j.name for j in self.joints]
        if sorted(pin_names) != sorted(doc_names):
            raise ValueError(f"Pinocchio joints {pin_names} != URDF movable joints {doc_names}")
        self.n = len(self.joints)
        if model.nv != self.n:
            raise ValueError(f"model.nv = {model.nv}, expected one dof per joint ({self.n})")

        self.jids = [model.getJointId(j.name) for j in self.joints]
        self.iv = np.array([model.idx_vs[jid] for jid in self.jids])  # project i -> pin v index
        self.iq = np.array([model.idx_qs[jid] for jid in self.jids])  # project i -> pin q index
        self.nq_j = [model.nqs[jid] for jid in self.jids]
        for j, nq, jid in zip(self.joints, self.nq_j, self.jids):
            expected = 2 if j.type == "continuous" else 1
            if nq != expected or model.nvs[jid] != 1:
                raise ValueError(f"joint {j.name}: unexpected nq={nq}, nv={model.nvs[jid]}")

        # Armature: Pinocchio's URDF parser does not read Drake's rotor_inertia.
        for i, j in enumerate(self.joints):
            model.armature[self.iv[i]] = j.armature
        self._verify_armature_support()

        if not model.existFrame(frame):
            raise ValueError(f"frame {frame!r} not in model")
        self.fid = model.getFrameId(frame)

        if payload is not None:
            pfid = model.getFrameId(payload.frame)
            jid = model.frames[pfid].parentJoint
            body = pin.Inertia(
                float(payload.mass),
                np.asarray(payload.com, dtype=float),
                np.asarray(payload.inertia, dtype=float),
            )
            model.inertias[jid] = model.inertias[jid] + model.frames[pfid].placement.act(body)

        self.data = model.createData()

    # ----------------------------------------------------------------- conversions
    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def armature(self) -> list[float]:
        return [float(j.armature) for j in self.joints]

    @property
    def pinocchio_joint_order(self) -> list[str]:
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    def q_to_pin(self, q) -> np.ndarray:
        qp = np.zeros(self.model.nq)
        for i, x in enumerate(q):
            if self.nq_j[i] == 2:  # continuous: (cos, sin)
                qp[self.iq[i]] = math.cos(x)
                qp[self.iq[i] + 1] = math.sin(x)
            else:
                qp[self.iq[i]] = x
        return qp

    def q_from_pin(self, qp) -> np.ndarray:
        q = np.zeros(self.n)
        for i in range(self.n):
            k = self.iq[i]
            q[i] = math.atan2(qp[k + 1], qp[k]) if self.nq_j[i] == 2 else qp[k]
        return q

    def v_to_pin(self, x) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.iv] = np.asarray(x, dtype=float)
        return out

    def v_from_pin(self, x) -> np.ndarray:
        return np.asarray(x)[self.iv].copy()

    def mat_from_pin(self, m) -> np.ndarray:
        """nv x nv matrix in Pinocchio order -> project order (rows and columns)."""
        return np.asarray(m)[np.ix_(self.iv, self.iv)].copy()

    # ----------------------------------------------------------------- random states
    def random_state(self, rng: np.random.Generator):
        """q in the position limits (+-pi for continuous), v in +-velocity limit,
        a in +-5 rad/s^2 (+-1 m/s^2 prismatic), tau_in in +-0.5*effort (+-10 if none)."""
        q, v, a, tau = (np.zeros(self.n) for _ in range(4))
        for i, j in enumerate(self.joints):
            if j.type == "continuous":
                lo, hi = -math.pi, math.pi
            else:
                lo, hi = j.lower, j.upper
            q[i] = rng.uniform(lo, hi)
            vmax = j.velocity if j.velocity else DEFAULT_VEL_RANGE
            v[i] = rng.uniform(-vmax, vmax)
            amax = ACC_RANGE_PRISMATIC if j.type == "prismatic" else ACC_RANGE_REVOLUTE
            a[i] = rng.uniform(-amax, amax)
            tmax = 0.5 * j.effort if j.effort else DEFAULT_TAU_RANGE
            tau[i] = rng.uniform(-tmax, tmax)
        return q, v, a, tau

    def zero_state(self):
        """q = 0 (clipped into the position limits), v = a = tau_in = 0."""
        q = np.zeros(self.n)
        for i, j in enumerate(self.joints):
            if j.type != "continuous":
                q[i] = min(max(0.0, j.lower), j.upper)
        z = np.zeros(self.n)
        return q, z.copy(), z.copy(), z.copy()

    # ----------------------------------------------------------------- evaluation
    def _mass_matrix_pin(self, qp) -> np.ndarray:
        return _sym_from_upper(pin.crba(self.model, self.data, qp))

    def evaluate(self, q, v, a, tau_in) -> dict:
        """All reference quantities (numpy arrays) in project joint order."""
        model, data = self.model, self.data
        qp = self.q_to_pin(q)
        vp, ap, taup = self.v_to_pin(v), self.v_to_pin(a), self.v_to_pin(tau_in)

        # Pinocchio 4.1 includes model.armature in rnea, crba and aba (checked once in
        # _verify_armature_support); nonLinearEffects/gravity/Coriolis are velocity- or
        # configuration-only terms to which a constant armature does not contribute.
        tau = pin.rnea(model, data, qp, vp, ap).copy()
        mass = self._mass_matrix_pin(qp)
        h = pin.nonLinearEffects(model, data, qp, vp).copy()
        g = pin.computeGeneralizedGravity(model, data, qp).copy()
        cor = pin.computeCoriolisMatrix(model, data, qp, vp).copy()
        qdd = pin.aba(model, data, qp, vp, taup).copy()

        pin.framesForwardKinematics(model, data, qp)
        placement = data.oMf[self.fid]
        translation = placement.translation.copy()
        rotation = placement.rotation.copy()

        jac = pin.computeFrameJacobian(model, data, qp, self.fid, pin.LOCAL_WORLD_ALIGNED).copy()

        pin.forwardKinematics(model, data, qp, vp, np.zeros(model.nv))
        jdot_qdot = pin.getFrameClassicalAcceleration(
            model, data, self.fid, pin.LOCAL_WORLD_ALIGNED
        ).vector.copy()

        return {
            "tau": self.v_from_pin(tau),
            "M": self.mat_from_pin(mass),
            "h": self.v_from_pin(h),
            "g": self.v_from_pin(g),
            "C": self.mat_from_pin(cor),
            "qdd": self.v_from_pin(qdd),
            "pose": {"translation": translation, "rotation": rotation},
            "jacobian": jac[:, self.iv].copy(),
            "jdot_qdot": jdot_qdot,
        }

    # ----------------------------------------------------------------- self-checks
    def _verify_armature_support(self):
        """Fail loudly if this Pinocchio's rnea/crba/aba ignore model.armature.

        (Pinocchio 4.1.0 does include it in all three, so no manual fix-up is needed.)"""
        if not np.any(self.model.armature):
            return
        model = self.model
        bare = model.copy()
        bare.armature[:] = 0.0
        d, db = model.createData(), bare.createData()
        rng = np.random.default_rng(0)
        qp = pin.neutral(model)
        vp, ap = rng.standard_normal(model.nv), rng.standard_normal(model.nv)
        arm = np.diag(model.armature)
        m1 = _sym_from_upper(pin.crba(model, d, qp))
        m0 = _sym_from_upper(pin.crba(bare, db, qp))
        assert np.allclose(m1 - m0, arm, atol=1e-12), "crba ignores armature"
        t1, t0 = pin.rnea(model, d, qp, vp, ap), pin.rnea(bare, db, qp, vp, ap)
        assert np.allclose(t1 - t0, arm @ ap, atol=1e-12), "rnea ignores armature"
        qdd = pin.aba(model, d, qp, vp, t1)
        assert np.allclose(qdd, ap, atol=1e-10), "aba ignores armature"

    def check_identities(self, q, v, a, tau_in, res: dict, fd_eps: float = 1e-6):
        """Assert the dynamic identities that tie the reference quantities together."""

        def inf(x):
            return float(np.max(np.abs(x))) if np.size(x) else 0.0

        mass, h, g, cor = res["M"], res["h"], res["g"], res["C"]
        tau, qdd = res["tau"], res["qdd"]
        v = np.asarray(v, dtype=float)

        assert np.array_equal(mass, mass.T), "M not symmetric"
        e = inf(tau - (mass @ a + h))
        assert e <= 1e-10 * max(1.0, inf(tau)), f"tau != M a + h ({e:.3e})"
        e = inf(mass @ qdd + h - tau_in)
        assert e <= 1e-10 * max(1.0, inf(tau_in)), f"M qdd + h != tau_in ({e:.3e})"
        e = inf(cor @ v + g - h)
        assert e <= 1e-10 * max(1.0, inf(h)), f"C v + g != h ({e:.3e})"

        # Mdot - 2C skew-symmetric; Mdot by central differences of M along v.
        qp, vp = self.q_to_pin(q), self.v_to_pin(v)
        m_plus = self._mass_matrix_pin(pin.integrate(self.model, qp, fd_eps * vp))
        m_minus = self._mass_matrix_pin(pin.integrate(self.model, qp, -fd_eps * vp))
        mdot = self.mat_from_pin((m_plus - m_minus) / (2.0 * fd_eps))
        skew = mdot - 2.0 * cor
        e = inf(skew + skew.T)
        assert e <= 1e-6 * max(1.0, inf(mdot)), f"Mdot - 2C not skew-symmetric ({e:.3e})"

        # Frame kinematics consistency: classical acceleration is J a + jdot_qdot.
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, qp, vp, self.v_to_pin(a))
        acc = pin.getFrameClassicalAcceleration(model, data, self.fid, pin.LOCAL_WORLD_ALIGNED).vector
        e = inf(res["jacobian"] @ a + res["jdot_qdot"] - acc)
        assert e <= 1e-10 * max(1.0, inf(acc)), f"J a + Jdot qdot != frame acceleration ({e:.3e})"
        vel = pin.getFrameVelocity(model, data, self.fid, pin.LOCAL_WORLD_ALIGNED).vector
        e = inf(res["jacobian"] @ v - vel)
        assert e <= 1e-10 * max(1.0, inf(vel)), f"J v != frame velocity ({e:.3e})"

        # Round trip of the continuous-joint coordinate conversion.
        qq = self.q_from_pin(qp)
        dq = np.array([
            math.remainder(x - y, 2 * math.pi) if jt.type == "continuous" else x - y
            for x, y, jt in zip(qq, q, self.joints)
        ])
        assert inf(dq) <= 1e-12, "q conversion round trip failed"


def to_jsonable(x):
    """numpy arrays / nested dicts -> plain lists of Python floats (full precision)."""
    if isinstance(x, dict):
        return {k: to_jsonable(val) for k, val in x.items()}
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (list, tuple)):
        return [to_jsonable(val) for val in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x
