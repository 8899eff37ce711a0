//! One plausibility rule for every calibration that enters (a JSON file, an import from
//! another tool, a conversion): what no working sensor's calibration holds is refused,
//! naming the field, before it corrects a single sample.

use nalgebra::Matrix3;

use crate::{Error, SolveError};

/// Checks a scale-and-misalignment matrix named `name` (`K`, `K_g`): every entry
/// finite; each diagonal entry positive (a negative one mirrors its axis: a sign belongs
/// in the axis mapping, not in a calibration); each row's diagonal entry larger than the
/// sum of the row's other entries' magnitudes (otherwise the matrix swaps or mixes axes:
/// columns in the wrong order, not a misalignment of a few degrees). Such a matrix is
/// non-singular and well conditioned.
///
/// # Errors
/// [`SolveError::Implausible`] naming the entry.
///
/// # Example
/// ```
/// use twelve_pos::{nalgebra::Matrix3, plausible::check_matrix};
/// assert!(check_matrix("K", &Matrix3::new(1.01, 0.002, 0.0, -0.003, 0.99, 0.001, 0.0, 0.0, 1.0)).is_ok());
/// let swapped = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
/// assert!(check_matrix("K", &swapped).unwrap_err().to_string().contains("K[0][0]"));
/// ```
pub fn check_matrix(name: &str, m: &Matrix3<f64>) -> Result<(), Error> {
    if let Some((i, j)) = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .find(|&(i, j)| !m[(i, j)].is_finite())
    {
        return Err(Error::Solve(SolveError::Implausible {
            reason: format!("{name}[{i}][{j}] = {} is not a finite number", m[(i, j)]),
        }));
    }
    for i in 0..3 {
        let d = m[(i, i)];
        let off: f64 = (0..3).filter(|&j| j != i).map(|j| m[(i, j)].abs()).sum();
        if off >= d.abs() {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "{name}[{i}][{i}] = {d:e} is not larger than the rest of row {i} ({off:e} together): the matrix swaps or mixes axes (columns in another order?), not a misalignment"
                ),
            }));
        }
        if d <= 0.0 {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "{name}[{i}][{i}] = {d:e}: a scale factor is positive (a negative one mirrors the axis: fix the axis mapping or the columns' sign, not the calibration)"
                ),
            }));
        }
    }
    Ok(())
}

/// Checks a gravity magnitude for exports and conversions, m/s^2: 1..=30 (the Moon's 1.6
/// to beyond Jupiter's 24.8; Earth 9.78-9.83).
///
/// # Errors
/// [`Error::InvalidSetting`] outside that range.
pub fn check_gravity(g: f64) -> Result<(), Error> {
    if !(1.0..=30.0).contains(&g) {
        return Err(Error::InvalidSetting {
            name: "gravity",
            value: g,
            reason: "a gravity magnitude in m/s^2 is within 1..30 (Earth: 9.78-9.83)".into(),
        });
    }
    Ok(())
}
