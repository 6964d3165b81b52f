//! Algebraic Riccati equations: the continuous one (CARE) for the LQR part of AISMC and the
//! discrete one (DARE) for an MPC terminal cost.
//!
//! ```text
//! CARE  AᵀP + PA − PBR⁻¹BᵀP + Q = 0,                K = R⁻¹BᵀP,               A − BK Hurwitz
//! DARE  AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0,    K = (R + BᵀPB)⁻¹BᵀPA,     ρ(A − BK) < 1
//! ```
//!
//! with A n×n, B n×m, Q n×n symmetric positive semi-definite, R m×m symmetric positive definite.
//! Both solvers return the *stabilizing* solution P (symmetric PSD) and the gain K, or an error;
//! a returned solution has always been checked: relative residual ≤ [`RiccatiSettings::tolerance`],
//! P symmetric PSD, closed loop stable.
//!
//! # Method
//!
//! Both problems are first balanced: with G = BR⁻¹Bᵀ and β = √(‖Q‖/‖G‖), the solver works on
//! P̃ = P/β, i.e. on G̃ = βG and Q̃ = Q/β (same K, same closed loop), so that the two constant
//! terms have the same size however large the input gains are (the AISMC 7-DoF case has
//! ‖G‖ ≈ 10⁷ against ‖Q‖ ≈ 75).
//!
//! - **CARE**: the matrix sign function W = sign(H) of the Hamiltonian H = [[A, −G̃], [−Q̃, −Aᵀ]]
//!   by Newton's iteration Z ← (cZ + (cZ)⁻¹)/2 with determinant scaling c = |det Z|^(−1/2n)
//!   (switched off once the iteration is in its quadratic phase), each iterate projected back
//!   onto the Hamiltonian matrices. The stable invariant subspace is the null space of W + I,
//!   so P̃ is the least-squares (QR) solution of [W₁₂; W₂₂ + I] P̃ = −[W₁₁ + I; W₂₁]. Then
//!   Newton–Kleinman steps in defect-correction form, (A − G̃P̃)ᵀΔ + Δ(A − G̃P̃) = −Res(P̃), with
//!   Benner & Byers' exact line search, bring the residual to rounding level. The sign function
//!   needs no detectability: Q = 0 with A unstable is fine.
//! - **DARE**: the structured doubling algorithm (SDA; Chu, Fan & Lin 2005) from A₀ = A,
//!   G₀ = G̃, H₀ = Q̃: Aₖ₊₁ = Aₖ(I + GₖHₖ)⁻¹Aₖ, Gₖ₊₁ = Gₖ + Aₖ(I + GₖHₖ)⁻¹GₖAₖᵀ,
//!   Hₖ₊₁ = Hₖ + AₖᵀHₖ(I + GₖHₖ)⁻¹Aₖ → P̃ (quadratic convergence; A may be singular). Then Hewer
//!   (Newton) steps in defect-correction form, (A − BK)ᵀΔ(A − BK) − Δ = −Res(P̃). SDA converges
//!   to the smallest PSD solution, the stabilizing one only if (Q, A) is detectable; if its
//!   limit does not stabilize, the solver restarts SDA from Q̃ + 10⁻⁸·I (detectable) and lets
//!   Hewer's iteration, which converges monotonically from any stabilizing start, take it to
//!   the stabilizing solution of the original problem. If that convergence is only linear (six
//!   steady steps), the closed loop is heading for the unit circle: no stabilizing solution.
//! - **Lyapunov / Stein equations** (Newton steps, stability certificate): Kronecker
//!   vectorisation restricted to the n(n+1)/2 unknowns of a symmetric X, solved by LU with
//!   partial pivoting. Exact and robust for small systems and independent of any Schur form,
//!   but O(n⁶) time and O(n⁴) memory, hence the limit [`MAX_STATES`] = 40 states (an
//!   820-unknown system; a 40-state problem takes ~0.2 s in release, a 14-state one < 1 ms).
//! - **Closed-loop check**, both robust and independent of the iteration: (1) the eigenvalues of
//!   A − BK from nalgebra's real Schur form, when it converges (its QR iteration has no
//!   exceptional shifts and stalls, e.g., on the AISMC closed loops, so attempts are capped and
//!   repeated on the balanced matrix and transposes) must lie in the open left half-plane / unit
//!   disc; (2) always, a Lyapunov certificate X ≻ 0 for the balanced closed loop
//!   (A_clᵀX + XA_cl = −I, or A_clᵀXA_cl − X = −I) must prove stability for every perturbation
//!   the size of the rounding of A − BK, which rejects gains whose closed loop is stable only
//!   within rounding.
//!
//! # Errors
//!
//! Inputs are checked first (sizes, finiteness, symmetry of Q and R to 10⁻¹⁰ relative, R positive
//! definite, Q positive semi-definite), each error naming the argument. Problems without a
//! stabilizing solution — (A, B) not stabilizable, Hamiltonian eigenvalues on the imaginary axis,
//! symplectic-pencil eigenvalues on the unit circle — give
//! [`RiccatiError::NoStabilizingSolution`] with the reason (so does a sign or doubling iteration
//! that fails to converge in 50 or more iterations with a last iterate that does not stabilize).
//! Running out of a lower iteration limit, or missing the residual tolerance, gives
//! [`RiccatiError::NotConverged`]. No input makes these functions panic (or loop forever).

// Comparisons are written so that NaN fails them (`!(x <= tol)` rejects a NaN residual).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::linalg::{Cholesky, Schur, SymmetricEigen};
use nalgebra::{DMatrix, DVector, Dyn};

/// Largest number of states n accepted (the dense Kronecker Lyapunov solver is O(n⁶)).
pub const MAX_STATES: usize = 40;

/// Relative tolerance of the symmetry check of Q and R (entrywise, against the largest entry).
const SYMMETRY_TOLERANCE: f64 = 1e-10;
/// Newton refinement steps after the sign function / doubling iteration, at most.
const MAX_REFINEMENT_STEPS: usize = 20;
/// Iterations after which a sign / doubling iteration that has not converged is evidence of
/// eigenvalues on the imaginary axis / unit circle (rather than of too low a limit).
const CONCLUSIVE_ITERATIONS: usize = 50;
/// A relative residual at rounding level: below it, refinement stops once progress is slow.
const REFINED: f64 = 1e-13;
/// Regularization Q + εI (ε relative to the balanced ‖Q̃‖, ‖G̃‖) of the DARE fallback start.
const DARE_REGULARIZATION: f64 = 1e-8;
/// Closed-loop eigenvalues must have real part < −margin·‖A − BK‖_F (CARE) or modulus
/// < 1 − margin (DARE): rounding must not pass a marginal eigenvalue as stable.
const STABILITY_MARGIN: f64 = 1e-12;

/// Iteration limits and acceptance tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiccatiSettings {
    /// Most sign-function (CARE) or doubling (DARE) iterations (≥ 1; default 100). Both converge
    /// quadratically, typically in 5–15 iterations; up to 20 Newton refinement steps follow
    /// (60 on the DARE's non-detectable fallback), typically 1–3.
    pub max_iterations: usize,
    /// Largest accepted relative residual ‖Res(P)‖_F / (sum of the Frobenius norms of the terms
    /// of the equation), in (0, 1) (default 1e-9). Also the tolerance for negative eigenvalues of
    /// P, relative to its largest.
    pub tolerance: f64,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        Self { max_iterations: 100, tolerance: 1e-9 }
    }
}

/// The stabilizing solution of a Riccati equation.
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSolution {
    /// The stabilizing solution P (n×n, symmetric positive semi-definite).
    pub p: DMatrix<f64>,
    /// The gain K (m×n): the closed loop is A − BK.
    pub k: DMatrix<f64>,
    /// Relative Frobenius norm of the residual: CARE ‖AᵀP + PA − PGP + Q‖ / (2‖AᵀP‖ + ‖PGP‖ +
    /// ‖Q‖) with G = BR⁻¹Bᵀ; DARE ‖AᵀPA − P − AᵀPBK + Q‖ / (‖AᵀPA‖ + ‖P‖ + ‖AᵀPBK‖ + ‖Q‖).
    /// Zero when every term is zero.
    pub residual: f64,
    /// Sign-function or doubling iterations plus Newton refinement steps.
    pub iterations: usize,
}

/// Why a Riccati equation was not solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// An argument of the wrong shape.
    #[error("{field}: expected {expected}, found {found}")]
    Dimension {
        /// `a`, `b`, `q` or `r`.
        field: &'static str,
        /// The shape expected, e.g. `6×6`.
        expected: String,
        /// The shape given, e.g. `6×5`.
        found: String,
    },
    /// A NaN or infinite entry.
    #[error("{field}[{row}, {col}] is not finite")]
    NonFinite {
        /// `a`, `b`, `q` or `r`.
        field: &'static str,
        /// Row of the first non-finite entry (row-major scan).
        row: usize,
        /// Its column.
        col: usize,
    },
    /// Q or R not symmetric (to 1e-10 relative to its largest entry).
    #[error("{field} is not symmetric")]
    NotSymmetric {
        /// `q` or `r`.
        field: &'static str,
    },
    /// R not positive definite, or Q not positive semi-definite.
    #[error("{field} is not positive {}", if *field == "q" { "semi-definite" } else { "definite" })]
    NotPositiveDefinite {
        /// `q` (must be PSD) or `r` (must be PD).
        field: &'static str,
    },
    /// The equation has no stabilizing solution, or none could be found.
    #[error("no stabilizing solution: {reason}")]
    NoStabilizingSolution {
        /// What was found, e.g. a closed-loop eigenvalue and its real part.
        reason: String,
    },
    /// The iteration limit was reached (with a limit below 50, or a last iterate that does
    /// stabilize), or the residual of a stabilizing candidate exceeds the tolerance.
    #[error("not converged after {iterations} iterations: relative residual {residual:e}")]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// The relative residual reached.
        residual: f64,
    },
    /// A [`RiccatiSettings`] field outside its domain.
    #[error("invalid Riccati setting {field} = {value}: {reason}")]
    InvalidSetting {
        /// `max_iterations` or `tolerance`.
        field: &'static str,
        /// Its value, formatted.
        value: String,
        /// The domain.
        reason: &'static str,
    },
}

/// Solves the CARE AᵀP + PA − PBR⁻¹BᵀP + Q = 0 for its stabilizing solution, with the default
/// [`RiccatiSettings`]. See [`solve_care_with`].
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    solve_care_with(a, b, q, r, &RiccatiSettings::default())
}

/// Solves the CARE AᵀP + PA − PBR⁻¹BᵀP + Q = 0 for its stabilizing solution P and the gain
/// K = R⁻¹BᵀP (A n×n, B n×m, Q n×n PSD, R m×m PD; 1 ≤ n ≤ [`MAX_STATES`], m ≥ 1).
///
/// Matrix sign function of the Hamiltonian, then Newton–Kleinman refinement (module docs).
pub fn solve_care_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    settings: &RiccatiSettings,
) -> Result<RiccatiSolution, RiccatiError> {
    check_settings(settings)?;
    let pb = Problem::new(a, b, q, r)?;
    let n = pb.n;

    // G = B R⁻¹ Bᵀ, and the balancing P = β P̃.
    let rinv_bt = pb.r_chol.solve(&pb.b.transpose());
    let g = symmetrize(&(&pb.b * &rinv_bt));
    ensure_finite(&g, "B R⁻¹ Bᵀ")?;
    let beta = balancing(&pb.q, &g);
    let gs = &g * beta;
    let qs = &pb.q / beta;

    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(&pb.a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&gs));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&qs));
    h.view_mut((n, n), (n, n)).copy_from(&(-pb.a.transpose()));
    let (w, sign_iterations, converged) = hamiltonian_sign(h, settings.max_iterations)?;
    if !converged {
        let last = stable_graph(&w, n).ok();
        let residual = last.as_ref().map_or(f64::INFINITY, |p| care_residual(&pb.a, &gs, &qs, p));
        let stabilizing = last.is_some_and(|p| {
            let k = pb.r_chol.solve(&(pb.b.transpose() * p));
            closed_loop_stability(Kind::Continuous, &pb.a, &pb.b, &k).is_ok()
        });
        return Err(out_of_iterations(Kind::Continuous, sign_iterations, residual, stabilizing));
    }
    let p0 = stable_graph(&w, n)?;
    let (ps, steps, _) = refine(
        p0,
        |p| care_newton_step(&pb.a, &gs, &qs, p),
        |p| care_residual(&pb.a, &gs, &qs, p),
        MAX_REFINEMENT_STEPS,
    );

    let p = symmetrize(&(&ps * beta));
    let k = pb.r_chol.solve(&(pb.b.transpose() * &p));
    let residual = care_residual(&pb.a, &g, &pb.q, &p);
    finish(Kind::Continuous, &pb.a, &pb.b, p, k, residual, sign_iterations + steps, settings)
}

/// Solves the DARE AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0 for its stabilizing solution, with
/// the default [`RiccatiSettings`]. See [`solve_dare_with`].
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    solve_dare_with(a, b, q, r, &RiccatiSettings::default())
}

/// Solves the DARE AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0 for its stabilizing solution P and
/// the gain K = (R + BᵀPB)⁻¹BᵀPA (A n×n, possibly singular; B n×m; Q n×n PSD; R m×m PD;
/// 1 ≤ n ≤ [`MAX_STATES`], m ≥ 1).
///
/// Structured doubling, then Hewer (Newton) refinement (module docs).
pub fn solve_dare_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    settings: &RiccatiSettings,
) -> Result<RiccatiSolution, RiccatiError> {
    check_settings(settings)?;
    let pb = Problem::new(a, b, q, r)?;

    let rinv_bt = pb.r_chol.solve(&pb.b.transpose());
    let g = symmetrize(&(&pb.b * &rinv_bt));
    ensure_finite(&g, "B R⁻¹ Bᵀ")?;
    let beta = balancing(&pb.q, &g);
    // Scaled problem: R̃ = R/β (so G̃ = βG), Q̃ = Q/β; the gain is unchanged.
    let rs = &pb.r / beta;
    let qs = &pb.q / beta;
    let gs = &g * beta;
    let residual_of =
        |p: &DMatrix<f64>| dare_residual(&pb.a, &pb.b, &qs, &rs, p).map_or(f64::INFINITY, |(res, _)| res);
    let (mut p0, mut iterations, converged) = doubling(&pb.a, &gs, &qs, settings.max_iterations)?;
    let stabilizes = |p: &DMatrix<f64>| {
        dare_residual(&pb.a, &pb.b, &qs, &rs, p)
            .is_some_and(|(_, k)| closed_loop_stability(Kind::Discrete, &pb.a, &pb.b, &k).is_ok())
    };
    if !converged {
        let (residual, stabilizing) = (residual_of(&p0), stabilizes(&p0));
        return Err(out_of_iterations(Kind::Discrete, iterations, residual, stabilizing));
    }
    // Doubling from H₀ = Q converges to the smallest PSD solution, which is the stabilizing one
    // only if (Q, A) is detectable. Otherwise (e.g. Q = 0 with A unstable) restart from the
    // stabilizing solution of the regularized Q + εI, from which Hewer's iteration converges
    // (monotonically) to the stabilizing solution of the original problem — quadratically, if
    // one exists; linearly if the closed loop tends to the unit circle.
    let mut regularized = false;
    if !stabilizes(&p0) {
        let eps = DARE_REGULARIZATION * qs.norm().max(gs.norm()).max(f64::MIN_POSITIVE);
        let q_reg = &qs + DMatrix::identity(pb.n, pb.n) * eps;
        let (p_reg, more, converged) = doubling(&pb.a, &gs, &q_reg, settings.max_iterations)?;
        iterations += more;
        if !converged {
            let (residual, stabilizing) = (residual_of(&p_reg), stabilizes(&p_reg));
            return Err(out_of_iterations(Kind::Discrete, iterations, residual, stabilizing));
        }
        p0 = p_reg;
        regularized = true;
    }
    let max_steps = if regularized { 3 * MAX_REFINEMENT_STEPS } else { MAX_REFINEMENT_STEPS };
    let (ps, steps, history) =
        refine(p0, |p| dare_newton_step(&pb.a, &pb.b, &qs, &rs, p), residual_of, max_steps);
    if regularized && converges_linearly(&history) {
        return Err(no_solution(
            "Hewer's iteration converges only linearly: closed-loop eigenvalues tend to the unit \
             circle ((Q, A) has unobservable modes on it, or (A, B) is not stabilizable)"
                .into(),
        ));
    }

    let p = symmetrize(&(&ps * beta));
    let Some((residual, k)) = dare_residual(&pb.a, &pb.b, &pb.q, &pb.r, &p) else {
        return Err(no_solution("R + BᵀPB is not positive definite for the computed P".into()));
    };
    finish(Kind::Discrete, &pb.a, &pb.b, p, k, residual, iterations + steps, settings)
}

// ------------------------------------------------------------------------------------ inputs

/// Checked, symmetrized data.
struct Problem {
    n: usize,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    r_chol: Cholesky<f64, Dyn>,
}

impl Problem {
    fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<Self, RiccatiError> {
        let (n, nc) = a.shape();
        if n == 0 || n != nc {
            return Err(dimension("a", "a square n×n matrix with n ≥ 1".into(), a));
        }
        if n > MAX_STATES {
            return Err(dimension(
                "a",
                format!("at most {MAX_STATES}×{MAX_STATES} (n ≤ {MAX_STATES} states)"),
                a,
            ));
        }
        let m = b.ncols();
        if b.nrows() != n || m == 0 {
            return Err(dimension("b", format!("{n}×m with m ≥ 1 (A is {n}×{n})"), b));
        }
        if q.shape() != (n, n) {
            return Err(dimension("q", format!("{n}×{n} (A is {n}×{n})"), q));
        }
        if r.shape() != (m, m) {
            return Err(dimension("r", format!("{m}×{m} (B has {m} columns)"), r));
        }
        for (field, x) in [("a", a), ("b", b), ("q", q), ("r", r)] {
            check_finite(field, x)?;
        }
        check_symmetric("q", q)?;
        check_symmetric("r", r)?;
        let q = symmetrize(q);
        let r = symmetrize(r);

        // R positive definite: eigenvalues clearly positive (relative to the largest), and a
        // Cholesky factor (used for every solve with R).
        let r_ok = match symmetric_eigenvalues(&r) {
            Some(ev) => {
                let (lo, hi) = min_max(&ev);
                hi > 0.0 && lo > (m as f64) * f64::EPSILON * hi
            }
            None => true, // decided by the Cholesky factorization alone
        };
        let r_chol = match Cholesky::new(r.clone()) {
            Some(c) if r_ok => c,
            _ => return Err(RiccatiError::NotPositiveDefinite { field: "r" }),
        };
        // Q positive semi-definite, up to rounding.
        let q_ok = match symmetric_eigenvalues(&q) {
            Some(ev) => {
                let (lo, hi) = min_max(&ev);
                lo >= -100.0 * (n as f64) * f64::EPSILON * hi.abs().max(lo.abs())
            }
            None => {
                let shift = 1e-12 * q.amax().max(f64::MIN_POSITIVE);
                Cholesky::new(&q + DMatrix::identity(n, n) * shift).is_some()
            }
        };
        if !q_ok {
            return Err(RiccatiError::NotPositiveDefinite { field: "q" });
        }
        Ok(Self { n, a: a.clone(), b: b.clone(), q, r, r_chol })
    }
}

fn check_settings(s: &RiccatiSettings) -> Result<(), RiccatiError> {
    if s.max_iterations == 0 {
        return Err(RiccatiError::InvalidSetting {
            field: "max_iterations",
            value: "0".into(),
            reason: "must be at least 1",
        });
    }
    if !(s.tolerance > 0.0 && s.tolerance < 1.0) {
        return Err(RiccatiError::InvalidSetting {
            field: "tolerance",
            value: format!("{}", s.tolerance),
            reason: "must be in (0, 1)",
        });
    }
    Ok(())
}

fn dimension(field: &'static str, expected: String, x: &DMatrix<f64>) -> RiccatiError {
    RiccatiError::Dimension { field, expected, found: format!("{}×{}", x.nrows(), x.ncols()) }
}

fn check_finite(field: &'static str, x: &DMatrix<f64>) -> Result<(), RiccatiError> {
    for row in 0..x.nrows() {
        for col in 0..x.ncols() {
            if !x[(row, col)].is_finite() {
                return Err(RiccatiError::NonFinite { field, row, col });
            }
        }
    }
    Ok(())
}

fn check_symmetric(field: &'static str, x: &DMatrix<f64>) -> Result<(), RiccatiError> {
    let tol = SYMMETRY_TOLERANCE * x.amax();
    for j in 0..x.ncols() {
        for i in 0..j {
            if (x[(i, j)] - x[(j, i)]).abs() > tol {
                return Err(RiccatiError::NotSymmetric { field });
            }
        }
    }
    Ok(())
}

// ------------------------------------------------------------------------------------ CARE

/// sign(H) of a Hamiltonian H by the scaled Newton iteration, the iterations and whether it
/// converged; errors if an iterate is singular or overflows, or the limit is not a sign matrix
/// (eigenvalues on or near the imaginary axis).
fn hamiltonian_sign(
    h: DMatrix<f64>,
    max_iterations: usize,
) -> Result<(DMatrix<f64>, usize, bool), RiccatiError> {
    let dim = h.nrows();
    let mut z = h;
    let mut scaling = true;
    let mut previous = f64::INFINITY;
    for it in 1..=max_iterations {
        let lu = z.clone().lu();
        let Some(z_inv) = lu.try_inverse().filter(all_finite) else {
            return Err(no_solution(format!(
                "the Hamiltonian has an eigenvalue on the imaginary axis (sign iterate {it} is singular)"
            )));
        };
        let mut c = 1.0;
        if scaling {
            let u = lu.u();
            let log_det: f64 = (0..dim).map(|i| u[(i, i)].abs().ln()).sum();
            let candidate = (-log_det / dim as f64).exp();
            if candidate.is_finite() && candidate > 0.0 {
                c = candidate;
            }
        }
        let mut next = (&z * c + z_inv * (1.0 / c)) * 0.5;
        project_hamiltonian(&mut next);
        if !all_finite(&next) {
            return Err(no_solution("the sign iteration of the Hamiltonian overflowed".into()));
        }
        let change = norm1(&(&next - &z)) / norm1(&next);
        z = next;
        if change < 1e-2 {
            scaling = false;
        }
        if change <= 1e-13 || (change <= 1e-6 && change >= 0.5 * previous) {
            // A sign matrix: W² = I, and trace W = 0 (n eigenvalues +1, n eigenvalues −1).
            let sq = &z * &z - DMatrix::identity(dim, dim);
            let z1 = norm1(&z);
            let trace = z.trace();
            if !(norm1(&sq) <= 1e-6 * z1 * z1 && trace.abs() < 0.5) {
                return Err(no_solution(format!(
                    "the Hamiltonian has eigenvalues on or near the imaginary axis (sign iteration \
                     ended at ‖W² − I‖₁ = {:.1e}, trace W = {trace:.3})",
                    norm1(&sq)
                )));
            }
            return Ok((z, it, true));
        }
        previous = change;
    }
    Ok((z, max_iterations, false))
}

/// Makes a 2n×2n matrix exactly Hamiltonian: Z₁₂, Z₂₁ symmetric, Z₂₂ = −Z₁₁ᵀ.
fn project_hamiltonian(z: &mut DMatrix<f64>) {
    let n = z.nrows() / 2;
    let z11 = (z.view((0, 0), (n, n)) - z.view((n, n), (n, n)).transpose()) * 0.5;
    let z12 = symmetrize(&z.view((0, n), (n, n)).into_owned());
    let z21 = symmetrize(&z.view((n, 0), (n, n)).into_owned());
    z.view_mut((n, n), (n, n)).copy_from(&(-z11.transpose()));
    z.view_mut((0, 0), (n, n)).copy_from(&z11);
    z.view_mut((0, n), (n, n)).copy_from(&z12);
    z.view_mut((n, 0), (n, n)).copy_from(&z21);
}

/// X with [I; X] spanning the null space of W + I: least squares of
/// [W₁₂; W₂₂ + I] X = −[W₁₁ + I; W₂₁].
fn stable_graph(w: &DMatrix<f64>, n: usize) -> Result<DMatrix<f64>, RiccatiError> {
    let mut m = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    m.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    m.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    let qr = m.qr();
    let r = qr.r();
    let diag: Vec<f64> = (0..n).map(|i| r[(i, i)].abs()).collect();
    let hi = diag.iter().cloned().fold(0.0, f64::max);
    let lo = diag.iter().cloned().fold(f64::INFINITY, f64::min);
    if !(lo > 1e-12 * hi) {
        return Err(no_solution(
            "the stable invariant subspace of the Hamiltonian is not the graph of a matrix: \
             (A, B) is not stabilizable, or (Q, A) has unobservable modes on the imaginary axis"
                .into(),
        ));
    }
    qr.q_tr_mul(&mut rhs);
    let top = rhs.rows(0, n).into_owned();
    match r.solve_upper_triangular(&top) {
        Some(x) if all_finite(&x) => Ok(symmetrize(&x)),
        _ => Err(no_solution("the stable invariant subspace of the Hamiltonian is singular".into())),
    }
}

/// Relative residual of AᵀP + PA − PGP + Q.
fn care_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let atp = a.transpose() * p;
    let pgp = p * g * p;
    let res = &atp + atp.transpose() - &pgp + q;
    relative(res.norm(), 2.0 * atp.norm() + pgp.norm() + q.norm())
}

/// One Newton–Kleinman step in defect-correction form with exact line search (Benner & Byers
/// 1998): Δ solves (A − GP)ᵀΔ + Δ(A − GP) = −Res(P), and since Res(P + tΔ) = (1 − t)Res(P) −
/// t²ΔGΔ, the step length t ∈ [0, 2] minimizes that quartic (t = 1 near convergence).
fn care_newton_step(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let atp = a.transpose() * p;
    let res = symmetrize(&(&atp + atp.transpose() - p * g * p + q));
    let acl = a - g * p;
    let delta = lyapunov(&acl, &(-&res))?;
    let v = &delta * g * &delta;
    let t = line_search(res.norm_squared(), res.dot(&v), v.norm_squared());
    Some(symmetrize(&(p + delta * t)))
}

/// argmin over [0, 2] of f(t) = α(1 − t)² − 2β(1 − t)t² + γt⁴ = ‖(1 − t)R − t²V‖²: a grid for
/// the basin, then Newton on f′.
fn line_search(alpha: f64, beta: f64, gamma: f64) -> f64 {
    if !(alpha.is_finite() && beta.is_finite() && gamma.is_finite()) {
        return 1.0;
    }
    let f = |t: f64| alpha * (1.0 - t).powi(2) - 2.0 * beta * (1.0 - t) * t * t + gamma * t.powi(4);
    let mut t = 1.0;
    for i in 0..=200 {
        let ti = i as f64 * 0.01;
        if f(ti) < f(t) {
            t = ti;
        }
    }
    for _ in 0..20 {
        let d1 = -2.0 * alpha * (1.0 - t) - 2.0 * beta * (2.0 * t - 3.0 * t * t) + 4.0 * gamma * t.powi(3);
        let d2 = 2.0 * alpha - 2.0 * beta * (2.0 - 6.0 * t) + 12.0 * gamma * t * t;
        if !(d2 > 0.0) {
            break;
        }
        let next = (t - d1 / d2).clamp(0.0, 2.0);
        if !(f(next) <= f(t)) || next == t {
            break;
        }
        t = next;
    }
    if t > 0.0 {
        t
    } else {
        1.0
    }
}

// ------------------------------------------------------------------------------------ DARE

/// The structured doubling algorithm: H_∞ = P, the iterations and whether it converged; errors
/// if a step is singular or overflows.
fn doubling(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    h: &DMatrix<f64>,
    max_iterations: usize,
) -> Result<(DMatrix<f64>, usize, bool), RiccatiError> {
    let n = a.nrows();
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), h.clone());
    let mut previous = f64::INFINITY;
    for it in 1..=max_iterations {
        let lu = (DMatrix::identity(n, n) + &gk * &hk).lu();
        let (Some(x1), Some(x2)) = (lu.solve(&ak), lu.solve(&gk)) else {
            return Err(no_solution(format!("I + GₖHₖ is singular in doubling step {it}")));
        };
        let h_next = symmetrize(&(&hk + ak.transpose() * &hk * &x1));
        let g_next = symmetrize(&(&gk + &ak * x2 * ak.transpose()));
        let a_next = &ak * x1;
        if !(all_finite(&h_next) && all_finite(&g_next) && all_finite(&a_next)) {
            return Err(no_solution(format!(
                "the doubling iteration diverged (overflow in step {it}): (A, B) is not \
                 stabilizable, or the symplectic pencil has eigenvalues on the unit circle"
            )));
        }
        let change = relative((&h_next - &hk).norm(), h_next.norm());
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if change <= 1e-14 || (change <= 1e-7 && change >= 0.5 * previous) {
            return Ok((hk, it, true));
        }
        previous = change;
    }
    Ok((hk, max_iterations, false))
}

/// Relative residual of AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q and the gain K; `None` if
/// R + BᵀPB is not positive definite.
fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<(f64, DMatrix<f64>)> {
    let (res, k, scale) = dare_residual_matrix(a, b, q, r, p)?;
    Some((relative(res.norm(), scale), k))
}

/// Residual matrix, gain and the sum of the term norms.
fn dare_residual_matrix(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>, f64)> {
    let pb = p * b;
    let s = symmetrize(&(r + b.transpose() * &pb));
    let chol = Cholesky::new(s)?;
    let k = chol.solve(&(pb.transpose() * a));
    let atpa = symmetrize(&(a.transpose() * p * a));
    let corr = symmetrize(&(a.transpose() * pb * &k));
    let res = &atpa - p - &corr + q;
    let scale = atpa.norm() + p.norm() + corr.norm() + q.norm();
    all_finite(&k).then_some((res, k, scale))
}

/// One Hewer step in defect-correction form: P + Δ with
/// (A − BK)ᵀΔ(A − BK) − Δ = −Res(P).
fn dare_newton_step(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let (res, k, _) = dare_residual_matrix(a, b, q, r, p)?;
    let acl = a - b * k;
    let delta = stein(&acl, &(-res))?;
    Some(symmetrize(&(p + delta)))
}

// ------------------------------------------------------------------------------------ shared

/// Newton refinement: at most `max_steps` steps, keeping the iterate with the smallest
/// residual; stops when a step does not reduce it, or reduces it less than twofold once it is
/// below [`REFINED`]. Returns the best iterate, the steps taken and the residual history (that of
/// `p0`, then of each accepted step).
fn refine(
    p0: DMatrix<f64>,
    step: impl Fn(&DMatrix<f64>) -> Option<DMatrix<f64>>,
    residual: impl Fn(&DMatrix<f64>) -> f64,
    max_steps: usize,
) -> (DMatrix<f64>, usize, Vec<f64>) {
    let mut history = vec![residual(&p0)];
    let mut best = p0;
    let mut steps = 0;
    while steps < max_steps {
        let best_res = history[history.len() - 1];
        if best_res == 0.0 {
            break;
        }
        let Some(candidate) = step(&best) else { break };
        steps += 1;
        let res = residual(&candidate);
        if !(res < best_res || (!best_res.is_finite() && res.is_finite())) {
            break;
        }
        best = candidate;
        history.push(res);
        if res <= REFINED && res > 0.5 * best_res {
            break;
        }
    }
    (best, steps, history)
}

/// The error when the sign or doubling iteration runs out of iterations: both converge
/// quadratically, so if [`CONCLUSIVE_ITERATIONS`] were allowed and the last iterate does not even
/// stabilize, the Hamiltonian (pencil) has eigenvalues on, or within rounding of, the imaginary
/// axis (unit circle); otherwise the limit was simply too low.
fn out_of_iterations(kind: Kind, iterations: usize, residual: f64, stabilizing: bool) -> RiccatiError {
    if iterations >= CONCLUSIVE_ITERATIONS && !stabilizing {
        let (what, where_) = match kind {
            Kind::Continuous => ("sign iteration of the Hamiltonian", "the imaginary axis"),
            Kind::Discrete => ("doubling iteration", "the unit circle"),
        };
        no_solution(format!(
            "the {what} did not converge in {iterations} iterations and its last iterate does not \
             stabilize: eigenvalues on or near {where_} ((A, B) not stabilizable, or (Q, A) with \
             unobservable modes there)"
        ))
    } else {
        RiccatiError::NotConverged { iterations, residual }
    }
}

/// Whether a residual history shows linear convergence — six consecutive steps each reducing
/// the residual less than tenfold, at a steady rate (no step more than twice as fast as the one
/// before), above [`REFINED`] — as Newton's method does at a double root (a marginal closed
/// loop), instead of the accelerating, quadratic convergence to a stabilizing solution.
fn converges_linearly(history: &[f64]) -> bool {
    let mut run = 0;
    let mut previous_ratio = f64::NAN;
    for w in history.windows(2) {
        let ratio = w[1] / w[0];
        let steady = ratio > 0.1 && !(ratio < 0.5 * previous_ratio) && w[1] > REFINED;
        run = if steady { run + 1 } else { 0 };
        if run >= 6 {
            return true;
        }
        previous_ratio = ratio;
    }
    false
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Continuous,
    Discrete,
}

/// The final checks: closed loop stable, P symmetric PSD, residual within the tolerance.
#[allow(clippy::too_many_arguments)]
fn finish(
    kind: Kind,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: DMatrix<f64>,
    k: DMatrix<f64>,
    residual: f64,
    iterations: usize,
    settings: &RiccatiSettings,
) -> Result<RiccatiSolution, RiccatiError> {
    if !(all_finite(&p) && all_finite(&k)) {
        return Err(no_solution("the computed solution is not finite".into()));
    }
    closed_loop_stability(kind, a, b, &k).map_err(no_solution)?;
    if let Some(ev) = symmetric_eigenvalues(&p) {
        let (lo, hi) = min_max(&ev);
        if lo < -settings.tolerance * hi.abs().max(lo.abs()) {
            return Err(no_solution(format!(
                "the computed P is not positive semi-definite (eigenvalues from {lo:e} to {hi:e})"
            )));
        }
    }
    if !(residual <= settings.tolerance) {
        return Err(RiccatiError::NotConverged { iterations, residual });
    }
    Ok(RiccatiSolution { p, k, residual, iterations })
}

/// `Err(why)` unless the closed loop A − BK is stable, robustly against its rounding:
/// 1. its eigenvalues (when nalgebra's Schur form converges) are in the open left half-plane
///    (CARE) or unit disc (DARE), by [`STABILITY_MARGIN`];
/// 2. a Lyapunov certificate X ≻ 0 with A_clᵀX + XA_cl = −I (CARE) or A_clᵀXA_cl − X = −I
///    (DARE) exists, for the balanced closed loop, and still proves stability of every
///    A_cl + E with E within the rounding of A − BK (‖E‖ ≤ δ after the same balancing):
///    2‖X‖δ < 1, or 2‖X‖‖A_cl‖δ + ‖X‖δ² < 1. This rejects closed loops whose eigenvalues are
///    too sensitive to be trusted.
fn closed_loop_stability(
    kind: Kind,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<(), String> {
    let acl = a - b * k;
    if !all_finite(&acl) {
        return Err("the closed loop A − BK is not finite".into());
    }
    let n = acl.nrows();
    match (kind, eigenvalues(&acl)) {
        (Kind::Continuous, Some(ev)) => {
            let margin = STABILITY_MARGIN * acl.norm();
            let (re, im) =
                ev.iter().cloned().fold((f64::NEG_INFINITY, 0.0), |acc, e| if e.0 > acc.0 { e } else { acc });
            if re >= -margin {
                return Err(format!(
                    "the closed loop A − BK has the eigenvalue {re:.3e} {} {:.3e}i in the closed \
                     right half-plane: (A, B) not stabilizable or Hamiltonian eigenvalues on the \
                     imaginary axis",
                    if im < 0.0 { '-' } else { '+' },
                    im.abs()
                ));
            }
        }
        (Kind::Discrete, Some(ev)) => {
            let rho = ev.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max);
            if rho >= 1.0 - STABILITY_MARGIN {
                return Err(format!(
                    "the closed loop A − BK has an eigenvalue of modulus {rho} on or outside the \
                     unit circle: (A, B) not stabilizable or pencil eigenvalues on the unit circle"
                ));
            }
        }
        (_, None) => {}
    }
    // The certificate is computed for the balanced D⁻¹A_clD (same stability), and the rounding
    // of A − BK, entrywise ≤ 2(m + 2)ε(|A| + |B||K|), is bounded after the same scaling.
    let mut balanced = acl.clone();
    let d = balance(&mut balanced);
    let bound_matrix = a.abs() + b.abs() * k.abs();
    let scaled = DMatrix::from_fn(n, n, |i, j| bound_matrix[(i, j)] * d[j] / d[i]);
    let delta = 2.0 * (b.ncols() + 2) as f64 * f64::EPSILON * scaled.norm();
    let minus_id = -DMatrix::identity(n, n);
    let x = match kind {
        Kind::Continuous => lyapunov(&balanced, &minus_id),
        Kind::Discrete => stein(&balanced, &minus_id),
    };
    let Some(x) = x.filter(|x| Cholesky::new(x.clone()).is_some()) else {
        return Err("the closed loop A − BK is not stable (no positive definite Lyapunov \
                    certificate)"
            .into());
    };
    let xn = x.norm();
    let bound = match kind {
        Kind::Continuous => 2.0 * xn * delta,
        Kind::Discrete => 2.0 * xn * balanced.norm() * delta + xn * delta * delta,
    };
    if !(bound < 1.0) {
        return Err(format!(
            "the stability of the closed loop A − BK cannot be certified: it is within rounding \
             of instability (Lyapunov certificate ‖X‖ = {xn:.1e}, rounding of A − BK {delta:.1e})"
        ));
    }
    Ok(())
}

/// Eigenvalues (re, im) of a square matrix from nalgebra's real Schur form: of the balanced
/// matrix (Parlett–Reinsch), its transpose, the matrix, its transpose, with deflation tolerance
/// ε then 4ε, until one converges. Each attempt's QR iteration is capped: nalgebra's has no
/// exceptional shifts and stalls on, e.g., the AISMC closed loops (seven equal eigenvalues).
/// `None` if all fail.
fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<(f64, f64)>> {
    if !all_finite(m) {
        return None;
    }
    let n = m.nrows();
    let scale = m.amax();
    if scale == 0.0 {
        return Some(vec![(0.0, 0.0); n]);
    }
    let unit = m / scale;
    let mut balanced = unit.clone();
    balance(&mut balanced);
    let candidates = [balanced.clone(), balanced.transpose(), unit.clone(), unit.transpose()];
    let eps = [f64::EPSILON, 4.0 * f64::EPSILON];
    let attempts = eps.iter().flat_map(|&e| candidates.iter().map(move |x| (e, x)));
    attempts.into_iter().find_map(|(e, x)| {
        Schur::try_new(x.clone(), e, 100 * n + 100)
            .map(|s| quasi_triangular_eigenvalues(&s.unpack().1))
            .map(|ev| ev.into_iter().map(|(re, im)| (re * scale, im * scale)).collect::<Vec<_>>())
            .filter(|ev| ev.iter().all(|(re, im)| re.is_finite() && im.is_finite()))
    })
}

/// Parlett–Reinsch balancing M ← D⁻¹MD by powers of 2, returning diag D (off-diagonal 2-norms, as LAPACK's gebal
/// without the permutations), with capped sweeps and factors. nalgebra's
/// `balance_parlett_reinsch` loops forever once a squared norm overflows.
fn balance(m: &mut DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut d = vec![1.0; n];
    for _ in 0..100 {
        let mut converged = true;
        for (i, di) in d.iter_mut().enumerate() {
            let off = |v: f64, k: usize| if k == i { 0.0 } else { v * v };
            let c = m.column(i).iter().enumerate().map(|(k, &v)| off(v, k)).sum::<f64>().sqrt();
            let r = m.row(i).iter().enumerate().map(|(k, &v)| off(v, k)).sum::<f64>().sqrt();
            if !(c > 0.0 && r > 0.0 && c.is_finite() && r.is_finite()) {
                continue;
            }
            let (mut cc, mut rr, mut f) = (c, r, 1.0);
            while cc < rr / 2.0 && f < 1e100 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc >= rr * 2.0 && f > 1e-100 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if cc * cc + rr * rr < 0.95 * (c * c + r * r) {
                converged = false;
                m.column_mut(i).scale_mut(f);
                m.row_mut(i).unscale_mut(f);
                *di *= f;
            }
        }
        if converged {
            break;
        }
    }
    d
}

/// Eigenvalues (re, im) of a real quasi-upper-triangular matrix (1×1 and 2×2 diagonal blocks).
fn quasi_triangular_eigenvalues(t: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let n = t.nrows();
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
            let half_trace = 0.5 * (a + d);
            let half_diff = 0.5 * (a - d);
            let disc = half_diff * half_diff + b * c;
            if disc >= 0.0 {
                let s = disc.sqrt();
                out.push((half_trace + s, 0.0));
                out.push((half_trace - s, 0.0));
            } else {
                let s = (-disc).sqrt();
                out.push((half_trace, s));
                out.push((half_trace, -s));
            }
            i += 2;
        } else {
            out.push((t[(i, i)], 0.0));
            i += 1;
        }
    }
    out
}

/// Index of X[i, j] among the n(n+1)/2 unknowns of a symmetric X (packed upper triangle).
fn packed(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    j * (j + 1) / 2 + i
}

fn unpack_symmetric(x: &DVector<f64>, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| x[packed(i, j)])
}

/// Solves the Lyapunov equation FᵀX + XF = C (C symmetric) for symmetric X by Kronecker
/// vectorisation over the n(n+1)/2 unknowns and LU; `None` if singular (λᵢ + λⱼ = 0).
fn lyapunov(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let size = n * (n + 1) / 2;
    let mut m = DMatrix::zeros(size, size);
    let mut rhs = DVector::zeros(size);
    for j in 0..n {
        for i in 0..=j {
            let row = packed(i, j);
            rhs[row] = c[(i, j)];
            for k in 0..n {
                m[(row, packed(k, j))] += f[(k, i)];
                m[(row, packed(i, k))] += f[(k, j)];
            }
        }
    }
    let x = m.lu().solve(&rhs).filter(|x| x.iter().all(|v| v.is_finite()))?;
    Some(unpack_symmetric(&x, n))
}

/// Solves the Stein equation FᵀXF − X = C (C symmetric) for symmetric X, as [`lyapunov`];
/// `None` if singular (λᵢλⱼ = 1).
fn stein(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let size = n * (n + 1) / 2;
    let mut m = DMatrix::zeros(size, size);
    let mut rhs = DVector::zeros(size);
    for j in 0..n {
        for i in 0..=j {
            let row = packed(i, j);
            rhs[row] = c[(i, j)];
            m[(row, row)] -= 1.0;
            for k in 0..n {
                let fki = f[(k, i)];
                if fki == 0.0 {
                    continue;
                }
                for l in 0..n {
                    m[(row, packed(k, l))] += fki * f[(l, j)];
                }
            }
        }
    }
    let x = m.lu().solve(&rhs).filter(|x| x.iter().all(|v| v.is_finite()))?;
    Some(unpack_symmetric(&x, n))
}

/// β = √(‖Q‖/‖G‖) (1 if either is zero), the scale that balances Q/β against βG.
fn balancing(q: &DMatrix<f64>, g: &DMatrix<f64>) -> f64 {
    let (qn, gn) = (q.norm(), g.norm());
    let beta = (qn / gn).sqrt();
    if qn > 0.0 && gn > 0.0 && beta.is_finite() && beta > 0.0 {
        beta
    } else {
        1.0
    }
}

fn symmetric_eigenvalues(x: &DMatrix<f64>) -> Option<DVector<f64>> {
    let n = x.nrows();
    SymmetricEigen::try_new(x.clone(), f64::EPSILON, 1000 * n + 1000)
        .map(|e| e.eigenvalues)
        .filter(|ev| ev.iter().all(|v| v.is_finite()))
}

fn min_max(v: &DVector<f64>) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

fn symmetrize(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

fn all_finite(x: &DMatrix<f64>) -> bool {
    x.iter().all(|v| v.is_finite())
}

fn ensure_finite(x: &DMatrix<f64>, what: &str) -> Result<(), RiccatiError> {
    if all_finite(x) {
        Ok(())
    } else {
        Err(no_solution(format!("{what} overflows: rescale the data")))
    }
}

/// The 1-norm (largest absolute column sum).
fn norm1(x: &DMatrix<f64>) -> f64 {
    x.column_iter().map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// num/den, 0 when both are 0.
fn relative(num: f64, den: f64) -> f64 {
    if num == 0.0 {
        0.0
    } else {
        num / den
    }
}

fn no_solution(reason: String) -> RiccatiError {
    RiccatiError::NoStabilizingSolution { reason }
}
