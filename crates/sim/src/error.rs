//! Errors of the simulator: each names the field and the value.

/// Errors from building or stepping the plant.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The robot model rejected an input.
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
    /// An input vector of the wrong length.
    #[error("{field} has length {found}, expected {expected}")]
    Dimension {
        /// Which input.
        field: &'static str,
        /// The robot's number of joints.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A NaN or infinite entry in an input.
    #[error("{field}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which input.
        field: &'static str,
        /// The entry.
        index: usize,
        /// Its value.
        value: f64,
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

pub(crate) fn check_vector(field: &'static str, x: &[f64], n: usize) -> SimResult<()> {
    if x.len() != n {
        return Err(SimError::Dimension { field, expected: n, found: x.len() });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NonFinite { field, index, value: x[index] }),
        None => Ok(()),
    }
}
