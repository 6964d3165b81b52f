//! `tdectl-sim`: the simulated plant, sensors, references and the closed loop (issue 3).
//!
//! Not implemented yet; the crate exists so that the workspace layout of DESIGN.md is in place.
