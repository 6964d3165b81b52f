//! Model-level checks that the controllers rely on.
//!
//! **The TDE condition**, stated once: time-delay estimation with a constant M̄ is stable at q
//! when every eigenvalue of M(q)⁻¹M̄ lies in (0, 2) — equivalently ρ(I − M⁻¹M̄) < 1, or
//! 0 ≺ M̄ ≺ 2M (App. A.2's eigenvalue argument; Remark 23). [`tde_condition`] reports it with both
//! margins (the smallest eigenvalue's distance from 0 and the largest's from 2) and, beside it, the
//! dissertation's sufficient bound of Sec. 4.4.3, ‖I − M⁻¹M̄‖₂ < 1, which depends on the basis and
//! can fail where the eigenvalue condition holds. Every check, warning and document of the
//! project uses the eigenvalue condition.

use nalgebra::{DMatrix, DVector};

/// The TDE condition at one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TdeCondition {
    /// Smallest eigenvalue of M⁻¹M̄ (real: M⁻¹M̄ is similar to the symmetric M̄^½M⁻¹M̄^½).
    pub eigenvalue_min: f64,
    /// Largest eigenvalue of M⁻¹M̄.
    pub eigenvalue_max: f64,
    /// ρ(I − M⁻¹M̄) = max(|1 − λ_min|, |1 − λ_max|).
    pub spectral_radius: f64,
    /// ‖I − M⁻¹M̄‖₂, the dissertation's sufficient bound (Sec. 4.4.3).
    pub two_norm: f64,
}

impl TdeCondition {
    /// Every eigenvalue of M⁻¹M̄ in (0, 2).
    pub fn holds(&self) -> bool {
        self.eigenvalue_min > 0.0 && self.eigenvalue_max < 2.0
    }

    /// Margin below: λ_min − 0.
    pub fn margin_low(&self) -> f64 {
        self.eigenvalue_min
    }

    /// Margin above: 2 − λ_max.
    pub fn margin_high(&self) -> f64 {
        2.0 - self.eigenvalue_max
    }
}

/// The TDE condition for M = `m` (symmetric positive definite) and a positive diagonal M̄ (given
/// by its diagonal); `None` if `m` is not positive definite or M̄ not positive. Allocates: a
/// design-time and after-the-run check, not for a control step.
pub fn tde_condition(m: &DMatrix<f64>, m_bar_diagonal: &[f64]) -> Option<TdeCondition> {
    let n = m.nrows();
    if m_bar_diagonal.len() != n || m_bar_diagonal.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return None;
    }
    let m_inv = m.clone().cholesky()?.inverse();
    let s = DVector::from_iterator(n, m_bar_diagonal.iter().map(|x| x.sqrt()));
    let sym = DMatrix::from_fn(n, n, |i, j| s[i] * m_inv[(i, j)] * s[j]);
    let eig = sym.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    let a = DMatrix::identity(n, n)
        - &m_inv * DMatrix::from_diagonal(&DVector::from_column_slice(m_bar_diagonal));
    Some(TdeCondition {
        eigenvalue_min: lo,
        eigenvalue_max: hi,
        spectral_radius: (1.0 - lo).abs().max((1.0 - hi).abs()),
        two_norm: a.singular_values().max(),
    })
}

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

/// The reach of a frame: the world position of its chain's first joint and an upper bound on the
/// frame's distance from it (the lengths of the joint offsets along the chain, plus each prismatic
/// joint's largest travel). A target farther away can never be reached; `None` when the bound is
/// not finite (an unlimited prismatic joint).
pub fn frame_reach(model: &crate::Model, frame: crate::FrameId) -> Option<(crate::spatial::Vec3, f64)> {
    let f = model.frame(frame).ok()?;
    let mut r = f.placement.translation.norm();
    let mut body = f.body;
    let mut center = crate::spatial::Vec3::zeros();
    while let Some(i) = body {
        let j = &model.joints()[i];
        if j.kind == crate::JointKind::Prismatic {
            r += j.limits.lower.abs().max(j.limits.upper.abs());
        }
        match j.parent {
            Some(_) => r += j.placement.translation.norm(),
            None => center = j.placement.translation,
        }
        body = j.parent;
    }
    r.is_finite().then_some((center, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_condition_reports_both_margins_and_the_seeds_bound() {
        // M = 2: M⁻¹M̄ = M̄/2.
        let m = DMatrix::from_element(1, 1, 2.0);
        let c = tde_condition(&m, &[1.0]).unwrap();
        assert!((c.eigenvalue_min - 0.5).abs() < 1e-15 && (c.spectral_radius - 0.5).abs() < 1e-15);
        assert!(c.holds() && (c.margin_high() - 1.5).abs() < 1e-15);
        assert!(!tde_condition(&m, &[5.0]).unwrap().holds());
        assert!(tde_condition(&DMatrix::zeros(1, 1), &[1.0]).is_none());
        assert!(tde_condition(&m, &[-1.0]).is_none());
        // A full 2×2 case: the spectral radius is the one of the general routine, and the
        // 2-norm bound can exceed 1 where the eigenvalue condition holds.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 1.9, 1.9, 2.0]);
        let mb = [0.5, 3.0];
        let c = tde_condition(&m, &mb).unwrap();
        assert!((c.spectral_radius - tde_spectral_radius(&m, &mb)).abs() < 1e-12);
        assert!(c.holds() == (c.spectral_radius < 1.0));
        assert!(c.two_norm >= c.spectral_radius - 1e-12);
    }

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
