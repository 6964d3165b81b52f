//! Parameter checks and output clamping shared by the controllers.

use crate::error::{ControlError, ControlResult};
use nalgebra::DVector;

/// `x` has `n` finite entries, each > 0 (or ≥ 0 with `allow_zero`).
pub(crate) fn check_positive(field: &str, x: &[f64], n: usize, allow_zero: bool) -> ControlResult<()> {
    if x.len() != n {
        return Err(ControlError::Parameter {
            field: field.to_string(),
            value: format!("{x:?}"),
            reason: format!("needs {n} entries, one per joint"),
        });
    }
    for (i, &v) in x.iter().enumerate() {
        let ok = v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0));
        if !ok {
            return Err(ControlError::Parameter {
                field: format!("{field}[{i}]"),
                value: format!("{v}"),
                reason: if allow_zero {
                    "must be finite and ≥ 0".into()
                } else {
                    "must be finite and > 0".into()
                },
            });
        }
    }
    Ok(())
}

/// A finite scalar > 0.
pub(crate) fn check_scalar(field: &str, v: f64) -> ControlResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ControlError::Parameter {
            field: field.to_string(),
            value: format!("{v}"),
            reason: "must be finite and > 0".into(),
        })
    }
}

/// Clamp each entry to ±limit; a non-finite entry becomes the previous torque `fallback`
/// (never a non-finite command). Returns whether anything was clamped or replaced.
pub(crate) fn clamp_torque(tau: &mut DVector<f64>, limit: &[f64], fallback: &DVector<f64>) -> bool {
    let mut touched = false;
    for i in 0..tau.len() {
        let t = tau[i];
        let c =
            if t.is_finite() { t.clamp(-limit[i], limit[i]) } else { fallback[i].clamp(-limit[i], limit[i]) };
        touched |= c != t;
        tau[i] = c;
    }
    touched
}

/// sgn with sgn(0) = 0 (`f64::signum` gives ±1 at ±0): the switching function of the SMCs.
#[inline]
pub(crate) fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The joint target of a reference, checked.
pub(crate) fn joint_target<'a>(
    reference: &'a crate::ReferenceSample,
    n: usize,
    who: &str,
) -> ControlResult<&'a crate::JointTarget> {
    let t = reference.joint.as_ref().ok_or_else(|| ControlError::Input {
        field: "reference.joint",
        reason: format!("{who} needs a joint-space reference"),
    })?;
    for (name, x) in [("q", &t.q), ("v", &t.v), ("a", &t.a)] {
        if x.len() != n {
            return Err(ControlError::Input {
                field: "reference.joint",
                reason: format!("{name} has length {}, expected {n}", x.len()),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(ControlError::Input {
                field: "reference.joint",
                reason: format!("{name}[{i}] = {} is not finite", x[i]),
            });
        }
    }
    Ok(t)
}
