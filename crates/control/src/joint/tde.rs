//! Time-delay estimation (App. A, (A.4)–(A.7); written out for tasks in (4.5)–(4.12)).
//!
//! The unknown dynamics H(q, q̇, q̈) = (M − M̄)q̈ + C q̇ + g + F of M̄ q̈ + H = τ are taken from the
//! previous sample: Ĥ = τ₀ − M̄ q̈₀. The plant then reads as the incremental system
//! q̈ = q̈₀ + ḡ Δτ + ε, with Δτ = τ − τ₀ and ḡ = M̄⁻¹ the only tuned quantity; a desired
//! acceleration v is met by τ = τ₀ + M̄ (v − q̈₀).

use crate::common::check_positive;
use crate::error::ControlResult;
use crate::interface::Measurement;
use nalgebra::DVector;

/// The TDE gain ḡ = M̄⁻¹ (diagonal), shared by every TDE controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Tde {
    /// ḡ, 1/(kg·m²) per joint.
    g_bar: DVector<f64>,
    /// M̄ = ḡ⁻¹.
    m_bar: DVector<f64>,
}

impl Tde {
    /// From the diagonal of ḡ (all > 0).
    pub fn new(g_bar: &[f64]) -> ControlResult<Self> {
        check_positive("g_bar", g_bar, g_bar.len(), false)?;
        let g = DVector::from_column_slice(g_bar);
        let m = g.map(|x| 1.0 / x);
        Ok(Self { g_bar: g, m_bar: m })
    }

    /// ḡ.
    pub fn g_bar(&self) -> &DVector<f64> {
        &self.g_bar
    }

    /// M̄ = ḡ⁻¹.
    pub fn m_bar(&self) -> &DVector<f64> {
        &self.m_bar
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.g_bar.len()
    }

    /// Δτ_d = ḡ⁻¹ (v − q̈₀) for joint `i`: the increment that yields acceleration `v` (2.3).
    #[inline]
    pub fn increment(&self, i: usize, v: f64, meas: &Measurement) -> f64 {
        self.m_bar[i] * (v - meas.a[i])
    }

    /// The TDE of the lumped dynamics, Ĥ = τ₀ − M̄ q̈₀, into `out` (for diagnostics and tests).
    pub fn estimate(&self, meas: &Measurement, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = meas.tau_prev[i] - self.m_bar[i] * meas.a[i];
        }
    }
}
