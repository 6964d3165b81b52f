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
        // A full 2×2 case against its closed-form eigenvalues.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let a = DMatrix::identity(2, 2)
            - m.clone().try_inverse().unwrap() * DMatrix::from_diagonal(&DVector::from_vec(vec![0.5, 0.8]));
        let (tr, det): (f64, f64) = (a.trace(), a.determinant());
        let disc = (tr * tr / 4.0 - det).sqrt();
        let expect = (tr / 2.0 + disc).abs().max((tr / 2.0 - disc).abs());
        assert!((tde_spectral_radius(&m, &[0.5, 0.8]) - expect).abs() < 1e-14);
    }
}
