//! `tdectl-control`: the `Controller` trait and the controllers (issues 4, 6, 7).
//!
//! Not implemented yet; the crate exists so that the workspace layout of DESIGN.md is in place.
