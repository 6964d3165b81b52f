//! Input checks: shapes, finite entries, lower ≤ upper. Each returns the first violation as an
//! [`InputError`] naming the argument.

use crate::InputError;
use nalgebra::{DMatrix, DVector};

pub(crate) fn check_finite(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), InputError> {
    if m.as_slice().iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    // The first offending entry in row-major order, as the error names it.
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(InputError::NonFinite { matrix, row: i, col: j, value });
            }
        }
    }
    Ok(())
}

pub(crate) fn check_dims(
    matrix: &'static str,
    (rows, cols): (usize, usize),
    expected_rows: usize,
    expected_cols: usize,
) -> Result<(), InputError> {
    if rows != expected_rows || cols != expected_cols {
        return Err(InputError::Dimension { matrix, expected_rows, expected_cols, rows, cols });
    }
    Ok(())
}

/// Lower/upper bound vectors are usable: no NaN, no lower = +∞ or upper = −∞, lower ≤ upper
/// (`crossed` builds the error for the last case, which differs for rows and variables).
pub(crate) fn check_interval(
    names: (&'static str, &'static str),
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    crossed: impl Fn(usize, f64, f64) -> InputError,
) -> Result<(), InputError> {
    // One cheap pass for the usual case (l ≤ u is false with a NaN); the loop below names the
    // first violation only when there is one.
    let ok = lo
        .as_slice()
        .iter()
        .zip(hi.as_slice())
        .all(|(&l, &u)| l <= u && l < f64::INFINITY && u > f64::NEG_INFINITY);
    if ok {
        return Ok(());
    }
    for (i, (&l, &u)) in lo.iter().zip(hi.iter()).enumerate() {
        if l.is_nan() || l == f64::INFINITY {
            return Err(InputError::NonFinite { matrix: names.0, row: i, col: 0, value: l });
        }
        if u.is_nan() || u == f64::NEG_INFINITY {
            return Err(InputError::NonFinite { matrix: names.1, row: i, col: 0, value: u });
        }
        if l > u {
            return Err(crossed(i, l, u));
        }
    }
    Ok(())
}
