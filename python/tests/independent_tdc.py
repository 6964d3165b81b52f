"""An independent time-delay controller (TDC) on a MuJoCo plant, written from the
dissertation's equations (not the project's code), for a like-for-like check of Table 2.1.

TDC (Sec. 2.2.2, Remark 2; App. A):  τ(k) = τ₀ + M̄ (q̈_d + K_D ė + K_P e − q̈₀),
e = q_d − q, τ₀ = the torque applied during the last period, q̈₀ = the measured acceleration,
M̄ = ḡ⁻¹ = diag(1/14, 1/32, 1/80), K_P = k₁k₂ = 64, K_D = k₁ + k₂ = 16 (S1–S2).

Measurement (Sec. 2.4.1): encoders quantize q to 1.25×10⁻³ deg (round to nearest),
v_k = (q_k − q_{k−1})/T_s, a_k = (v_k − v_{k−1})/T_s, the robot at rest before the first
sample (v_0 = a_0 = 0).  Reference: joint sinusoid q_c + A sin(2π φ(t)/T) with the start-up
time warp φ̇(t) = s(t/ramp), s the minimum-jerk law.  The run starts at q(0) = q_c at rest
with τ₀ = 0; the command is clamped to ±10 N·m.  RMS error: from the measured positions at
every sample k = 0 … N−1 (t = k·T_s), e_k = q_d(t_k) − q_meas,k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

#: One encoder count: 1.25e-3 deg in rad.
QUANTUM = 2.181661564992912e-5


def warp(t: float, ramp: float) -> Tuple[float, float, float]:
    """φ, φ̇, φ̈ of the start-up warp: φ̇ = s(t/ramp), s(u) = 10u³ − 15u⁴ + 6u⁵; φ = t − ramp/2
    after the ramp."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= ramp:
        return t - 0.5 * ramp, 1.0, 0.0
    u = t / ramp
    phi = ramp * (2.5 * u**4 - 3.0 * u**5 + u**6)  # ramp ∫₀ᵘ s
    dphi = 10 * u**3 - 15 * u**4 + 6 * u**5
    ddphi = (30 * u**2 - 60 * u**3 + 30 * u**4) / ramp
    return phi, dphi, ddphi


@dataclass
class Sinusoid:
    """q_d = c + A sin(ω φ(t)), ω = 2π/T, and its first two time derivatives."""

    center: np.ndarray
    amplitude: np.ndarray
    period: float = 5.0
    ramp: float = 1.0

    def __call__(self, t: float):
        phi, dphi, ddphi = warp(t, self.ramp)
        w = 2 * math.pi / self.period
        s, c = math.sin(w * phi), math.cos(w * phi)
        q = self.center + self.amplitude * s
        v = self.amplitude * w * c * dphi
        a = self.amplitude * (w * c * ddphi - w * w * s * dphi * dphi)
        return q, v, a


def run_tdc(
    plant,
    *,
    duration: float = 30.0,
    ts: float = 1e-3,
    substeps: int = 10,
    g_bar=(14.0, 32.0, 80.0),
    k1: float = 8.0,
    k2: float = 8.0,
    torque_limit: float = 10.0,
    quantum: float = QUANTUM,
    reference: Sinusoid | None = None,
):
    """Run the TDC on `plant` (a ``MujocoPlant``, sub-step ts/substeps) and return
    (rms of the measured error per joint in rad, rms of the true error, the log dict)."""
    if reference is None:
        reference = Sinusoid(np.array([0.0, 0.0, 0.6]), np.array([0.5, 0.2, 0.8]))
    assert abs(plant.timestep * substeps - ts) < 1e-12, "the plant's sub-step × substeps must be T_s"
    n = plant.nv
    m_bar = 1.0 / np.asarray(g_bar, dtype=float)
    kp, kd = k1 * k2, k1 + k2
    q0, _, _ = reference(0.0)
    plant.reset(q0)
    steps = int(round(duration / ts))
    tau0 = np.zeros(n)  # applied before t = 0: zero
    q_prev = v_prev = None
    sum_sq = np.zeros(n)
    sum_sq_true = np.zeros(n)
    for k in range(steps):
        t = k * ts
        q_true = plant.q
        qm = np.round(q_true / quantum) * quantum
        if q_prev is None:
            q_prev = qm.copy()
            v_prev = np.zeros(n)
        vm = (qm - q_prev) / ts
        am = (vm - v_prev) / ts
        qd, vd, ad = reference(t)
        e = qd - qm
        sum_sq += e * e
        et = qd - q_true
        sum_sq_true += et * et
        tau = tau0 + m_bar * (ad + kd * (vd - vm) + kp * e - am)
        np.clip(tau, -torque_limit, torque_limit, out=tau)
        plant.step(tau, substeps)
        tau0 = tau
        q_prev, v_prev = qm, vm
    return np.sqrt(sum_sq / steps), np.sqrt(sum_sq_true / steps)
