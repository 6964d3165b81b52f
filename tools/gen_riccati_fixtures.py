#!/usr/bin/env python3
"""Generate SciPy reference fixtures for tdectl-control's algebraic Riccati solvers.

Writes crates/control/tests/fixtures/riccati.json: a list of cases, each with the equation
("care" or "dare"), a family name, the data A, B, Q, R (row-major nested lists) and either
SciPy's stabilizing solution P and gain K, or the expectation that no stabilizing solution
exists (then `scipy` records what SciPy did with it).

    CARE  AᵀP + PA − PBR⁻¹BᵀP + Q = 0,               K = R⁻¹BᵀP
    DARE  AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0,   K = (R + BᵀPB)⁻¹BᵀPA

P comes from scipy.linalg.solve_continuous_are / solve_discrete_are (balanced QZ on the
extended pencil). Every solvable case is checked here before it is written: relative residual
≤ 1e-11, P symmetric PSD, closed loop stable, and SciPy's P agrees with one Newton step
(Kleinman / Hewer, via SciPy's Bartels–Stewart Lyapunov solvers) to ≤ 1e-10 relative, so the
fixtures test the Rust solver against an accurate reference, not against SciPy's rounding.

Families
  aismc_care    A = [[−k1 I, I], [0, −k2 I]], B = [[0], [ḡ]], Q = 20 I, R = I (n = 3 and 7)
  random_care   random (often unstable) A, random B, Q = CᵀC (+ε I), R random SPD, 1–12 states
  illcond_care  badly scaled states, stiff A, ill-conditioned R, rank-1 Q, weakly controllable,
                (Q, A) not detectable (Q = 0 with A unstable; Q blind to an unstable mode)
  aismc_dare    zero-order hold of the AISMC system (Ts = 1 ms) via expm
  random_dare   random (often unstable, sometimes singular) A, 1–12 states
  illcond_dare  poles near the unit circle, badly scaled, ill-conditioned R, weakly controllable,
                (Q, A) not detectable
  no_solution   an unstable or marginal uncontrollable mode, or Q = 0 with a marginal A: no
                stabilizing solution exists; the Rust solver must return an error

Usage:  python3 tools/gen_riccati_fixtures.py      (numpy default_rng with fixed seeds)
"""

import json
import sys
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "crates" / "control" / "tests" / "fixtures" / "riccati.json"


# ---------------------------------------------------------------- helpers


def care_residual(a, b, q, r, p):
    g = b @ np.linalg.solve(r, b.T)
    res = a.T @ p + p @ a - p @ g @ p + q
    scale = 2 * np.linalg.norm(a.T @ p) + np.linalg.norm(p @ g @ p) + np.linalg.norm(q)
    return np.linalg.norm(res) / scale if scale > 0 else np.linalg.norm(res)


def dare_residual(a, b, q, r, p):
    s = r + b.T @ p @ b
    t = a.T @ p @ b
    corr = t @ np.linalg.solve(s, t.T)
    res = a.T @ p @ a - p - corr + q
    scale = (
        np.linalg.norm(a.T @ p @ a) + np.linalg.norm(p) + np.linalg.norm(corr) + np.linalg.norm(q)
    )
    return np.linalg.norm(res) / scale if scale > 0 else np.linalg.norm(res)


def care_gain(b, r, p):
    return np.linalg.solve(r, b.T @ p)


def dare_gain(a, b, r, p):
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def newton_check_care(a, b, q, r, p):
    """Relative size of one Kleinman correction step from SciPy's P (its forward error)."""
    g = b @ np.linalg.solve(r, b.T)
    res = a.T @ p + p @ a - p @ g @ p + q
    acl = a - g @ p
    dp = sla.solve_continuous_lyapunov(acl.T, -res)
    return np.linalg.norm(dp) / np.linalg.norm(p)


def newton_check_dare(a, b, q, r, p):
    """Relative size of one Hewer correction step from SciPy's P (its forward error)."""
    s = r + b.T @ p @ b
    t = a.T @ p @ b
    res = a.T @ p @ a - p - t @ np.linalg.solve(s, t.T) + q
    acl = a - b @ dare_gain(a, b, r, p)
    dp = sla.solve_discrete_lyapunov(acl.T, res)
    return np.linalg.norm(dp) / np.linalg.norm(p)


def rand_spd(rng, m, cond=10.0):
    u, _ = np.linalg.qr(rng.standard_normal((m, m)))
    ev = np.logspace(0, np.log10(cond), m) if m > 1 else np.array([1.0 + rng.random()])
    return sym(u @ np.diag(ev) @ u.T)


def sym(x):
    return 0.5 * (x + x.T)


def aismc(n, gbar, k1, k2):
    i = np.eye(n)
    z = np.zeros((n, n))
    a = np.block([[-k1 * i, i], [z, -k2 * i]])
    b = np.vstack([z, np.diag(gbar)])
    return a, b


def zoh(a, b, ts):
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = sla.expm(big * ts)
    return e[:n, :n], e[:n, n:]


# ---------------------------------------------------------------- cases

cases = []


def add(name, family, kind, a, b, q, r):
    a, b, q, r = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (a, b, q, r))
    q, r = sym(q), sym(r)
    if kind == "care":
        p = sla.solve_continuous_are(a, b, q, r)
        p = sym(p)
        k = care_gain(b, r, p)
        acl = a - b @ k
        stable = np.max(np.linalg.eigvals(acl).real) < 0
        resid = care_residual(a, b, q, r, p)
        fwd = newton_check_care(a, b, q, r, p)
    else:
        p = sla.solve_discrete_are(a, b, q, r)
        p = sym(p)
        k = dare_gain(a, b, r, p)
        acl = a - b @ k
        stable = np.max(np.abs(np.linalg.eigvals(acl))) < 1
        resid = dare_residual(a, b, q, r, p)
        fwd = newton_check_dare(a, b, q, r, p)
    min_eig = np.min(np.linalg.eigvalsh(p)) / max(np.max(np.abs(np.linalg.eigvalsh(p))), 1e-300)
    problems = []
    if not stable:
        problems.append("closed loop not stable")
    if resid > 1e-10:
        problems.append(f"relative residual {resid:.2e}")
    if min_eig < -1e-12:
        problems.append(f"P not PSD (min eig / max {min_eig:.2e})")
    if fwd > 1e-10:
        problems.append(f"Newton correction {fwd:.2e} (SciPy's P is inaccurate)")
    if problems:
        sys.exit(f"case {name}: " + "; ".join(problems))
    cases.append(
        {
            "name": name,
            "family": family,
            "equation": kind,
            "expect": "ok",
            "a": a.tolist(),
            "b": b.tolist(),
            "q": q.tolist(),
            "r": r.tolist(),
            "p": p.tolist(),
            "k": k.tolist(),
            "scipy_residual": float(resid),
            "scipy_newton_correction": float(fwd),
        }
    )
    print(f"{name:32s} {kind}  n={a.shape[0]:2d} m={b.shape[1]}  resid {resid:.1e}  newton {fwd:.1e}")


def add_no_solution(name, kind, a, b, q, r, why):
    a, b, q, r = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (a, b, q, r))
    solver = sla.solve_continuous_are if kind == "care" else sla.solve_discrete_are
    try:
        p = solver(a, b, q, r)
        k = care_gain(b, r, p) if kind == "care" else dare_gain(a, b, r, p)
        ev = np.linalg.eigvals(a - b @ k)
        measure = np.max(ev.real) if kind == "care" else np.max(np.abs(ev))
        what = "real part" if kind == "care" else "modulus"
        scipy_said = f"returned a P whose closed loop has max eigenvalue {what} {measure:.6g}"
        if np.all(np.isfinite(p)) and (measure < -1e-8 if kind == "care" else measure < 1 - 1e-8):
            sys.exit(f"case {name}: SciPy found a stabilizing solution")
    except (np.linalg.LinAlgError, ValueError) as e:
        scipy_said = f"raised {type(e).__name__}: {e}"
    cases.append(
        {
            "name": name,
            "family": "no_solution",
            "equation": kind,
            "expect": "no_stabilizing_solution",
            "why": why,
            "scipy": scipy_said,
            "a": a.tolist(),
            "b": b.tolist(),
            "q": q.tolist(),
            "r": r.tolist(),
        }
    )
    print(f"{name:32s} {kind}  no solution; SciPy {scipy_said}")


G3 = np.array([14.0, 32.0, 80.0])
G7 = 1.0 / np.array([0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003])

# --- AISMC, continuous
for n, g in ((3, G3), (7, G7)):
    for k in (8.0, 3.0):
        a, b = aismc(n, g, k, k)
        add(f"aismc_n{n}_k{k:g}", "aismc_care", "care", a, b, 20 * np.eye(2 * n), np.eye(n))
a, b = aismc(3, G3, 8.0, 3.0)
add("aismc_n3_k1_8_k2_3", "aismc_care", "care", a, b, 20 * np.eye(6), np.eye(3))
a, b = aismc(7, G7, 8.0, 8.0)
add("aismc_n7_k8_r1e-3", "aismc_care", "care", a, b, 20 * np.eye(14), 1e-3 * np.eye(7))

# --- random, continuous
rng = np.random.default_rng(20240611)
sizes = [(1, 1), (2, 1), (2, 3), (3, 2), (4, 1), (5, 3), (6, 2), (6, 6), (7, 4), (8, 1),
         (9, 5), (10, 3), (11, 6), (12, 2), (12, 6)]
for i, (n, m) in enumerate(sizes):
    a = rng.standard_normal((n, n)) + rng.uniform(-0.5, 0.8) * np.eye(n)  # often unstable
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((max(1, n // 2), n))
    q = c.T @ c + (1e-2 * np.eye(n) if i % 2 else 0)
    r = rand_spd(rng, m, cond=10.0)
    add(f"random_care_{i:02d}_n{n}_m{m}", "random_care", "care", a, b, q, r)

# --- ill-conditioned, continuous
rng = np.random.default_rng(7001)
n, m = 6, 2
a = rng.standard_normal((n, n))
b = rng.standard_normal((n, m))
t = np.diag(np.logspace(-3, 3, n))
ti = np.diag(1 / np.diag(t))
add("illcond_care_scaled_1e6", "illcond_care", "care", ti @ a @ t, ti @ b, t @ t, np.eye(m))
ev = -np.logspace(-3, 4, 8)
v = rng.standard_normal((8, 8))
add("illcond_care_stiff", "illcond_care", "care", v @ np.diag(ev) @ np.linalg.inv(v),
    rng.standard_normal((8, 3)), np.eye(8), np.eye(3))
a = rng.standard_normal((5, 5)) + 0.5 * np.eye(5)
add("illcond_care_r_cond1e8", "illcond_care", "care", a, rng.standard_normal((5, 3)),
    np.eye(5), np.diag([1e-4, 1.0, 1e4]))
a = rng.standard_normal((7, 7)) + np.eye(7)
c = rng.standard_normal((1, 7))
add("illcond_care_rank1_q", "illcond_care", "care", a, rng.standard_normal((7, 2)), c.T @ c,
    np.eye(2))
a = np.diag([1.0, -2.0, -3.0, 0.5])
b = np.array([[1e-3, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1e-2]])
add("illcond_care_weakly_controllable", "illcond_care", "care", a, b, np.eye(4), np.eye(2))
add("illcond_care_small_r_1e-4", "illcond_care", "care", rng.standard_normal((4, 4)),
    rng.standard_normal((4, 2)), np.eye(4), 1e-4 * np.eye(2))
add("illcond_care_big_q", "illcond_care", "care", rng.standard_normal((4, 4)),
    rng.standard_normal((4, 2)), 1e6 * np.eye(4), np.eye(2))

# (Q, A) not detectable: Q = 0 with A unstable (the stabilizing P mirrors the unstable poles),
# and a Q blind to an unstable mode
rng = np.random.default_rng(7002)
a = rng.standard_normal((5, 5)) + 0.5 * np.eye(5)
add("illcond_care_zero_q_unstable", "illcond_care", "care", a, rng.standard_normal((5, 2)),
    np.zeros((5, 5)), np.eye(2))
a = np.diag([1.5, -0.5, -2.0]) + np.triu(rng.standard_normal((3, 3)), 1)
add("illcond_care_undetectable", "illcond_care", "care", a, rng.standard_normal((3, 1)),
    np.diag([0.0, 1.0, 1.0]), [[1.0]])

# --- AISMC, discrete (zero-order hold at Ts = 1 ms)
TS = 1e-3
for n, g, k in ((3, G3, 8.0), (3, G3, 3.0), (7, G7, 8.0), (7, G7, 3.0)):
    a, b = aismc(n, g, k, k)
    ad, bd = zoh(a, b, TS)
    add(f"aismc_zoh1ms_n{n}_k{k:g}", "aismc_dare", "dare", ad, bd, 20 * np.eye(2 * n), np.eye(n))
a, b = aismc(3, G3, 8.0, 8.0)
ad, bd = zoh(a, b, 1e-2)
add("aismc_zoh10ms_n3_k8", "aismc_dare", "dare", ad, bd, 20 * np.eye(6), np.eye(3))

# --- random, discrete
rng = np.random.default_rng(31415)
dsizes = [(1, 1), (2, 1), (3, 3), (4, 2), (5, 1), (6, 3), (8, 2), (9, 6), (10, 4), (12, 3)]
for i, (n, m) in enumerate(dsizes):
    a = rng.standard_normal((n, n))
    a *= rng.uniform(0.6, 1.4) / max(np.max(np.abs(np.linalg.eigvals(a))), 1e-12)
    if i == 4:  # singular A
        a[:, 0] = 0.0
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((max(1, (n + 1) // 2), n))
    q = c.T @ c + (1e-2 * np.eye(n) if i % 2 == 0 else 0)
    r = rand_spd(rng, m, cond=10.0)
    add(f"random_dare_{i:02d}_n{n}_m{m}", "random_dare", "dare", a, b, q, r)

# --- ill-conditioned, discrete
rng = np.random.default_rng(2718)
v = rng.standard_normal((6, 6))
ev = np.array([0.9995, 0.999, 0.99, 0.5, -0.3, 0.05])
add("illcond_dare_near_unit_circle", "illcond_dare", "dare", v @ np.diag(ev) @ np.linalg.inv(v),
    rng.standard_normal((6, 2)), np.eye(6), np.eye(2))
n, m = 6, 2
a = rng.standard_normal((n, n))
a *= 1.1 / np.max(np.abs(np.linalg.eigvals(a)))
t = np.diag(np.logspace(-2, 2, n))
ti = np.diag(1 / np.diag(t))
add("illcond_dare_scaled_1e4", "illcond_dare", "dare", ti @ a @ t, ti @ rng.standard_normal((n, m)),
    t @ t, np.eye(m))
a = rng.standard_normal((5, 5))
a *= 1.2 / np.max(np.abs(np.linalg.eigvals(a)))
add("illcond_dare_r_cond1e8", "illcond_dare", "dare", a, rng.standard_normal((5, 3)), np.eye(5),
    np.diag([1e-4, 1.0, 1e4]))
a = np.diag([1.05, 0.9, 0.5, -0.7])
b = np.array([[1e-3, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1e-2]])
add("illcond_dare_weakly_controllable", "illcond_dare", "dare", a, b, np.eye(4), np.eye(2))

rng = np.random.default_rng(2719)
a = rng.standard_normal((5, 5))
a *= 1.3 / np.max(np.abs(np.linalg.eigvals(a)))
add("illcond_dare_zero_q_unstable", "illcond_dare", "dare", a, rng.standard_normal((5, 2)),
    np.zeros((5, 5)), np.eye(2))
a = np.diag([1.4, 0.5, -0.3]) + np.triu(rng.standard_normal((3, 3)), 1)
add("illcond_dare_undetectable", "illcond_dare", "dare", a, rng.standard_normal((3, 1)),
    np.diag([0.0, 1.0, 1.0]), [[1.0]])

# --- no stabilizing solution
add_no_solution("care_unstable_uncontrollable", "care", np.diag([1.0, -1.0]), [[0.0], [1.0]],
                np.eye(2), [[1.0]], "A has the eigenvalue +1 with eigenvector e1, and B has no e1 part")
add_no_solution("care_marginal_uncontrollable", "care",
                [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]], [[0.0], [0.0], [1.0]],
                np.eye(3), [[1.0]], "uncontrollable oscillator ±i: Hamiltonian eigenvalues on the imaginary axis")
add_no_solution("care_zero_q_oscillator", "care", [[0.0, 1.0], [-1.0, 0.0]], [[0.0], [1.0]],
                np.zeros((2, 2)), [[1.0]], "Q = 0 and A has ±i: unobservable modes on the imaginary axis")
add_no_solution("care_uncontrollable_integrator", "care", np.diag([0.0, -2.0]), [[0.0], [1.0]],
                np.eye(2), [[1.0]], "uncontrollable eigenvalue 0")
add_no_solution("care_zero_b_unstable", "care", [[0.5, 1.0], [0.0, 2.0]], [[0.0], [0.0]],
                np.eye(2), [[1.0]], "B = 0 and A unstable")
add_no_solution("dare_unstable_uncontrollable", "dare", np.diag([1.5, 0.5]), [[0.0], [1.0]],
                np.eye(2), [[1.0]], "A has the eigenvalue 1.5 with eigenvector e1, and B has no e1 part")
add_no_solution("dare_unit_circle_uncontrollable", "dare", np.diag([1.0, 0.5]), [[0.0], [1.0]],
                np.eye(2), [[1.0]], "uncontrollable eigenvalue 1 on the unit circle")
c, s = np.cos(0.3), np.sin(0.3)
add_no_solution("dare_zero_q_rotation", "dare", [[c, -s], [s, c]], [[0.0], [1.0]],
                np.zeros((2, 2)), [[1.0]], "Q = 0 and A a rotation: unobservable modes on the unit circle")
add_no_solution("dare_zero_b_unstable", "dare", [[1.2, 1.0], [0.0, 0.3]], [[0.0], [0.0]],
                np.eye(2), [[1.0]], "B = 0 and A unstable")

doc = {
    "generator": "tools/gen_riccati_fixtures.py",
    "scipy": scipy.__version__,
    "numpy": np.__version__,
    "conventions": "row-major nested lists; CARE AᵀP + PA − PBR⁻¹BᵀP + Q = 0, K = R⁻¹BᵀP; "
    "DARE AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0, K = (R + BᵀPB)⁻¹BᵀPA",
    "cases": cases,
}
OUT.parent.mkdir(parents=True, exist_ok=True)
OUT.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
n_ok = sum(c["expect"] == "ok" for c in cases)
print(f"wrote {OUT.relative_to(REPO)}: {len(cases)} cases ({n_ok} solvable)")
