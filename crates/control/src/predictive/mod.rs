//! Predictive controllers on the TDE model: IMPC in joint space and HIMPC (with HIQP, its N = 1
//! configuration) on a task hierarchy, each solving QPs with `tdectl_qp`. Re-exported at the
//! crate root (`tdectl_control::impc`, `tdectl_control::himpc`).

pub mod himpc;
pub mod impc;
pub mod margin;
