//! `tdectl-qp`: dense strictly convex QP for real-time MPC,
//!
//! ```text
//! min ½xᵀHx + fᵀx   s.t.   Aₑx = bₑ,   l ≤ Cx ≤ u      (H symmetric positive definite)
//! ```
//!
//! with two-sided rows (`l[i] = −∞` or `u[i] = +∞` allowed; `l[i] = u[i]` is an equality row).
//!
//! # Method
//!
//! A dual active-set method of the Goldfarb–Idnani / DAQP family (Arnström, Bemporad & Axehill,
//! 2022). [`Solver::new`] factorizes H = LLᵀ once (Cholesky) and forms M = [Aₑ; C]L⁻ᵀ (in the
//! row-span mode of [`Solver::use_row_spans`], after an update, only the rows that enter the
//! working set); with
//! v = Lᵀx + L⁻¹f the problem becomes the least-distance problem min ½‖v‖² s.t. bounds on Mv.
//! Starting from a dual-feasible λ (zero, or the previous active set with zero multipliers — the
//! warm start), each iteration solves (M_W M_Wᵀ)λ* = −b_W on the working set W with an LDLᵀ
//! factorization that is updated when a constraint is added and refactored from the removed
//! position when one leaves. If λ* is dual feasible the primal iterate moves to v = −M_Wᵀλ* and the
//! most violated constraint joins W; otherwise λ moves towards λ* until an inequality multiplier
//! reaches zero and that constraint leaves W.
//!
//! **Degeneracy.** A constraint whose row is (numerically) in the span of the working rows — LDLᵀ
//! pivot ≤ `dependency_tolerance`·‖row‖² — is never factorized (no division by ~0). Instead the
//! multipliers move along the null direction of M_Wᵀ (which leaves v unchanged) until an
//! inequality multiplier reaches zero; that constraint leaves and the new one enters in its
//! place. If no multiplier can reach zero, the dual is unbounded: the problem is `Infeasible`.
//! Redundant but consistent equalities are never violated, so they never enter W. Duplicate rows
//! behave the same way.
//!
//! `solve` allocates nothing: all workspace is sized for n active constraints. The work of one
//! `solve` is bounded by [`Settings::max_iterations`], or per solve by less with
//! [`Solver::set_work_limits`] (an iteration count and an optional deadline — what a real-time
//! step hands each QP from its budget; [`Status::TimeLimit`] when the deadline stops it); one
//! iteration costs
//! O(n·(mₑ + m) + k·n + k²) for k active constraints (plus n²/2 with simple bounds, and O(k²·n)
//! to refactor after [`Solver::update_constraints`]).
//!
//! **Iteration limit.** When [`Settings::max_iterations`] (or the cap or deadline of
//! [`Solver::set_work_limits`]) is reached, [`Solver::x`] is the best
//! primal iterate of that solve — the one with the smallest largest constraint violation — and
//! [`Solver::violation`] is its violation (the multipliers and active set are those of the last
//! working set). The best iterate is kept in a preallocated buffer.
//!
//! # Simple bounds
//!
//! [`Solver::solve_with_bounds`] takes variable bounds lb ≤ x ≤ ub (n each; `lb[i] = −∞`,
//! `ub[i] = +∞` and `lb[i] = ub[i]` allowed) separately from C; [`Solver::solve`] is the same
//! with no bounds. Bounds are cheaper than the same bounds written as identity rows of C: their
//! rows of M are the rows of L⁻ᵀ (precomputed once in [`Solver::new`], unchanged by
//! [`Solver::update_constraints`]), whose transposes L⁻¹eᵢ vanish above entry i, so products with
//! them skip the leading zeros; and their values are checked through x = L⁻ᵀ(v − L⁻¹f), one
//! triangular solve of O(n²/2) per iteration for all n bounds and O(n) to test them, instead of n
//! row products. Their multipliers are [`Solver::bound_multipliers`], active ones appear as
//! [`Active::Bound`].
//!
//! Multipliers: Hx + f + Aₑᵀy_eq + Cᵀy_row + y_bound = 0 with `y_row[i]` ≥ 0 when Cᵢx = uᵢ is
//! active, ≤ 0 when Cᵢx = lᵢ is active, and 0 for inactive rows; `y_bound[i]` likewise ≥ 0 when
//! xᵢ = ubᵢ is active and ≤ 0 when xᵢ = lbᵢ is active.
//!
//! # Example
//!
//! ```
//! use nalgebra::{dmatrix, dvector, DMatrix, DVector};
//! use tdectl_qp::{Settings, Solver, Status};
//!
//! // min ½(x₀² + x₁²) − x₀ − x₁  s.t.  x₀ + x₁ = 1,  0 ≤ x₀ ≤ 0.2
//! let h = DMatrix::<f64>::identity(2, 2);
//! let a_eq = dmatrix![1.0, 1.0];
//! let c = dmatrix![1.0, 0.0];
//! let mut solver = Solver::new(&h, &a_eq, &c, Settings::default()).unwrap();
//! let status = solver.solve(&dvector![-1.0, -1.0], &dvector![1.0], &dvector![0.0], &dvector![0.2]);
//! assert_eq!(status, Status::Solved);
//! assert!((solver.x()[0] - 0.2).abs() < 1e-12 && (solver.x()[1] - 0.8).abs() < 1e-12);
//! assert!(solver.row_multipliers()[0] > 0.0); // upper side active: positive multiplier
//! let _: &DVector<f64> = solver.eq_multipliers();
//!
//! // The same bound on x₀ as a simple bound (no rows of C).
//! let mut solver = Solver::new(&h, &a_eq, &DMatrix::zeros(0, 2), Settings::default()).unwrap();
//! let none = DVector::zeros(0);
//! let (lb, ub) = (dvector![0.0, f64::NEG_INFINITY], dvector![0.2, f64::INFINITY]);
//! let status = solver.solve_with_bounds(&dvector![-1.0, -1.0], &dvector![1.0], &none, &none, &lb, &ub);
//! assert_eq!(status, Status::Solved);
//! assert!((solver.x()[0] - 0.2).abs() < 1e-12 && solver.bound_multipliers()[0] > 0.0);
//! ```
//!
//! # Source layout
//!
//! - `settings.rs` — [`Settings`] with their defaults;
//! - `status.rs` — [`Status`], [`InputError`], the active set ([`Active`], [`Side`]);
//! - `check.rs` — the input checks (shapes, finite entries, lower ≤ upper);
//! - `solver.rs` — [`Solver`]: workspace, set-up, updates of H, Aₑ and C, the solve entry points
//!   with the shift to the least-distance problem, the results;
//! - `factor.rs` — H = LLᵀ, the columns of M = [Aₑ; C; I]L⁻ᵀ, triangular solves with L;
//! - `working_set.rs` — the working set and the LDLᵀ factor of its Gram matrix;
//! - `iteration.rs` — the dual active-set iteration (warm start, steps, adding and removing).

// Comparisons are written so that NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod check;
mod factor;
mod iteration;
mod settings;
mod solver;
mod status;
mod working_set;

pub use settings::Settings;
pub use solver::Solver;
pub use status::{Active, InputError, Side, Status};
