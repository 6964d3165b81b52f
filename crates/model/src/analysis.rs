//! Model-level checks that the controllers rely on.

use nalgebra::{DMatrix, DVector};

/// Spectral radius of I − M(q)⁻¹M̄ for a diagonal M̄ (given by its diagonal).
///
/// Time-delay estimation is stable when this stays below 1 over the workspace (the
/// dissertation's Remark 23; App. A). Returns `f64::INFINITY` for a singular `m`. Allocates: a
/// design-time check, not for a control step.
pub fn tde_spectral_radius(m: &DMatrix<f64>, m_bar_diagonal: &[f64]) -> f64 {
    let n = m.nrows();
    let Some(m_inv) = m.clone().try_inverse() else { return f64::INFINITY };
    let a =
        DMatrix::identity(n, n) - m_inv * DMatrix::from_diagonal(&DVector::from_column_slice(m_bar_diagonal));
    a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_case() {
        let m = DMatrix::from_element(1, 1, 2.0);
        assert!((tde_spectral_radius(&m, &[1.0]) - 0.5).abs() < 1e-15);
        assert!((tde_spectral_radius(&m, &[5.0]) - 1.5).abs() < 1e-15);
        assert_eq!(tde_spectral_radius(&DMatrix::zeros(1, 1), &[1.0]), f64::INFINITY);
    }
}
