//! `tdectl-experiments`: scenarios, runner, metrics, plots, reproduction (issues 3 and 8).
//!
//! Not implemented yet; the crate exists so that the workspace layout of DESIGN.md is in place.
