//! Controller errors: each names the parameter or input and its value.

/// Errors from building or stepping a controller.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A parameter outside its domain (reported at construction, never during a run).
    #[error("invalid controller parameter {field} = {value}: {reason}")]
    Parameter {
        /// The parameter, e.g. `kp`.
        field: String,
        /// Its value, formatted.
        value: String,
        /// The domain.
        reason: String,
    },
    /// A measurement or reference that cannot be used (wrong size, non-finite, missing part).
    #[error("invalid input {field}: {reason}")]
    Input {
        /// Which input, e.g. `measurement.q`.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A matrix the control law must invert is singular (a kinematic or algorithmic singularity
    /// of a null-space or Cartesian-force based controller): the controller stops rather than
    /// command huge or non-finite torques.
    #[error("{matrix} singular at t = {time:.3} s")]
    Singular {
        /// Which matrix, e.g. `Λ₂|p = (J₂|p M̂⁻¹ J₂|pᵀ)⁻¹`.
        matrix: String,
        /// Measurement time, s.
        time: f64,
    },
    /// The robot model rejected an input.
    #[error(transparent)]
    Model(#[from] tdectl_model::ModelError),
}

/// Result alias of this crate.
pub type ControlResult<T> = std::result::Result<T, ControlError>;
