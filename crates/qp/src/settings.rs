//! [`Settings`]: the iteration cap and the tolerances, with their defaults.

/// Iteration cap and tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Most active-set iterations per `solve` (each adds or removes one constraint; default 5000 —
    /// a cold solve needs about 1–3 per active constraint, a warm one far fewer).
    pub max_iterations: usize,
    /// Largest accepted constraint violation, relative to 1 + |bound| (default 1e-10).
    pub primal_tolerance: f64,
    /// A multiplier of an inequality above −dual_tolerance counts as non-negative (default 1e-12).
    pub dual_tolerance: f64,
    /// A new row with LDLᵀ pivot ≤ this × ‖row‖² is linearly dependent on the working set
    /// (default 1e-12).
    pub dependency_tolerance: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: 5000,
            primal_tolerance: 1e-10,
            dual_tolerance: 1e-12,
            dependency_tolerance: 1e-12,
        }
    }
}
