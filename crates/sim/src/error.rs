//! Errors of the simulator: each names the field and the value.

/// Errors from building or stepping the plant.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// An input rejected by the model crate's checks (wrong length, non-finite entry, …).
    #[error(transparent)]
    Model(#[from] tdectl_model::ModelError),
    /// A setting outside its domain.
    #[error("invalid setting {field} = {value}: {reason}")]
    Setting {
        /// The setting, e.g. `substeps`.
        field: &'static str,
        /// Its value, formatted.
        value: String,
        /// The domain.
        reason: &'static str,
    },
    /// The state became non-finite: the simulation diverged.
    #[error("the simulation diverged at t = {time} s (joint {joint} state is not finite)")]
    Diverged {
        /// Simulated time of the step that failed.
        time: f64,
        /// First joint with a non-finite position or velocity.
        joint: usize,
    },
}

/// Result alias of this crate.
pub type SimResult<T> = std::result::Result<T, SimError>;
