//! The accelerometer's share of the gyroscope's uncertainty: `K_g` refitted with the
//! accelerometer's parameters moved by their standard deviations.

use nalgebra::{Matrix3, Vector3};

use super::{GyroCalibration, checked_still, fit_params, from_params, prepare_moves};
use crate::{Error, SolveError, detect::StillInterval};

/// The standard deviation that the accelerometer calibration's own uncertainty adds to
/// each entry of `K_g` (sensor units per rad/s): the gravity directions the moves are
/// scored against come from the accelerometer's fit, so its parameter errors move `K_g`.
/// Propagated deterministically: the gyroscope is refitted with the accelerometer's
/// parameters moved by plus and minus one standard deviation along each eigenvector of
/// their covariance (central differences, linear in the errors; two fits per fitted
/// parameter). Add it in quadrature to [`GyroCalibration::matrix_std`]. Needs an
/// orientation-free accelerometer fit (its [`FitQuality`](crate::quality::FitQuality));
/// `None` otherwise. Inputs as [`calibrate`](super::calibrate), and `fitted` its result: the
/// refits start from its `K_g` and keep its ridge (the accelerometer's errors move `K_g`;
/// they do not change how strongly the moves pull it from the nominal).
///
/// # Errors
/// As [`calibrate`](super::calibrate), for a refit that fails.
pub fn accel_contribution(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    accel: &crate::Calibration,
    units_per_rad_s: f64,
    fitted: &GyroCalibration,
) -> Result<Option<Matrix3<f64>>, Error> {
    let Some(q) = accel.quality.as_ref() else {
        return Ok(None);
    };
    let theta = nalgebra::SVector::<f64, 9>::from_column_slice(&q.theta);
    let cov = nalgebra::SMatrix::<f64, 9, 9>::from_fn(|i, j| q.covariance[i][j]);
    let rotation = Matrix3::from_fn(|i, j| q.rotation[i][j]);
    let eigen = cov.symmetric_eigen();
    let start = Matrix3::identity() / units_per_rad_s;
    // Every refit starts from the fit itself: a step of one sd of the accelerometer moves
    // K_g^-1 by a fraction of its own sd.
    let (ridge, init) = (fitted.ridge, fitted.matrix.try_inverse().unwrap_or(start));
    // Each refit is the fit alone (moves and their gravity directions, then K_g^-1): the
    // covariance, the decomposition and the checks of `calibrate` are not needed here.
    // The input's checks and still runs depend on the gyroscope alone: once for every
    // refit.
    let still = checked_still(t, gyro, intervals, units_per_rad_s)?;
    let fit_at = |th: &nalgebra::SVector<f64, 9>| -> Result<Matrix3<f64>, Error> {
        let l = crate::quality::lower(th);
        let b = Vector3::new(th[0], th[1], th[2]);
        let correct = |a: &Vector3<f64>| rotation * l * (a - b);
        let (_, _, moves) =
            prepare_moves(t, gyro, intervals, &still, correct, units_per_rad_s, true)?;
        from_params(&fit_params(&moves.iter().collect::<Vec<_>>(), &start, ridge, &init)?.0)
            .try_inverse()
            .ok_or_else(|| {
                Error::Solve(SolveError::SolverFailed {
                    solver: "gyroscope",
                    reason: "a refit's K_g^-1 is singular".into(),
                })
            })
    };
    // The refits in parallel, summed in order (the same sum for any thread count).
    let directions: Vec<usize> = (0..9)
        .filter(|&k| eigen.eigenvalues[k] > 0.0 && eigen.eigenvalues[k].is_finite())
        .collect();
    let diffs: Vec<Result<Matrix3<f64>, Error>> = crate::par::map(directions, |k| {
        let step = eigen.eigenvectors.column(k) * eigen.eigenvalues[k].sqrt();
        Ok((fit_at(&(theta + step))? - fit_at(&(theta - step))?) / 2.0)
    });
    let mut var = Matrix3::zeros();
    for d in diffs {
        let d = d?;
        var += d.component_mul(&d);
    }
    Ok(Some(var.map(f64::sqrt)))
}
