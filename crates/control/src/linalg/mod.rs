//! Linear algebra the controllers share beyond nalgebra: the algebraic Riccati equations.
//! Re-exported at the crate root (`tdectl_control::riccati`).

pub mod riccati;
