//! `tdectl-qp`: dense strictly convex QP, min ½xᵀHx + fᵀx s.t. Aₑx = bₑ, l ≤ Cx ≤ u.
//!
//! Scope (issue 5): a dual active-set solver with warm start and explicit statuses. Nothing is
//! implemented yet; the crate exists so that the workspace layout of DESIGN.md is in place.
