//! Plausibility of a result: what a solver's arithmetic cannot see. A least-squares fit
//! to twelve identical levels returns scale factors of 1e-4 with a reduced chi-square of
//! 1, and a fit to positions mislabelled by one returns a negative scale factor; both are
//! the data's fault, and a calibration flashed into firmware must never come from them.

use crate::{Calibration, Error, SolveError};

/// Largest rms residual accepted, as a fraction of the sensor's response to 1 g (the
/// mean column norm of `K`): 0.1, the effect of a 6 deg placement error. Hand-held
/// sessions on nominal positions stay far below it (imucal's real recording: 0.5-2.5 %);
/// a mislabelled position leaves about 1 g, twelve identical levels 100 %.
pub const MAX_RESIDUAL_FRACTION: f64 = 0.1;

/// Smallest scale factor accepted, in its own standard deviations: a response the data
/// cannot tell from zero is no calibration.
pub const MIN_SCALE_SIGMAS: f64 = 5.0;

/// Checks that `cal` can be a calibration of a sensor: every scale factor (diagonal of
/// `K`) positive and significant, and the residuals (sensor units for known positions;
/// norm residuals in g for orientation-free fits) small against the response to 1 g.
/// The programs call it after every solver and refuse the result unless the user forces
/// it; a library user decides the same way.
///
/// # Errors
/// [`SolveError::Implausible`] naming the axis or the residual and the likely cause (positions
/// mislabelled or not distinct, a wrong table or sign convention, swapped columns).
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::{Level, PositionTable, solver::{LeastSquares, Solver, check_plausible}};
/// let table = PositionTable::classic_six();
/// // The sensor never moved: six levels of one orientation (and its noise), labelled
/// // as six positions.
/// let lv: Vec<Level> = table.forces().iter().enumerate()
///     .map(|(k, f)| {
///         let k = k as f64;
///         let noise = Vector3::new(k.sin(), (2.0 * k).cos(), (3.0 * k).sin()) * 1e-3;
///         Level::from_mean(Some(*f), Vector3::new(0.01, -0.02, 1.0) + noise, Vector3::repeat(1e-3), 200)
///     })
///     .collect();
/// let cal = LeastSquares::default().solve(&lv)?;
/// assert!(check_plausible(&cal).is_err());
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn check_plausible(cal: &Calibration) -> Result<(), Error> {
    let k = cal.model.matrix();
    let response = (0..3).map(|j| k.column(j).norm()).sum::<f64>() / 3.0;
    let names = ['x', 'y', 'z'];
    for j in 0..3 {
        let kjj = k[(j, j)];
        // Significance first: a scale factor consistent with zero means the sensor did not
        // respond, whatever the sign of its noise.
        if let Some(sd) = cal.matrix_std.map(|s| s[(j, j)])
            && kjj.abs() < MIN_SCALE_SIGMAS * sd
        {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "scale factor {} is {kjj:.4e} +- {sd:.1e}: the sensor did not respond to the positions; were they recorded in different orientations, and labelled in order?",
                    names[j]
                ),
            }));
        }
        if kjj.is_nan() || kjj <= 0.0 {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "scale factor {} is {kjj:.4e}: the {} axis reads less at +1 g than at -1 g; are the positions labelled as in the table, the table's forces the specific force (+1 g on the axis that points up), and the columns ax, ay, az in order?",
                    names[j], names[j]
                ),
            }));
        }
    }
    use crate::prefilter::rms;
    let fraction = rms(cal.residuals.iter().map(|r| r.norm()))
        .map(|r| r / response)
        .or_else(|| rms(cal.norm_residuals.iter().copied()));
    if let Some(f) = fraction
        && (f.is_nan() || f > MAX_RESIDUAL_FRACTION)
    {
        return Err(Error::Solve(SolveError::Implausible {
            reason: format!(
                "the levels do not fit the model: rms residual {:.1} % of the response to 1 g (at most {:.0} % is placement error); are the positions labelled as in the table (a label off by one leaves about 100 %), the table the one recorded, and every position a distinct orientation?",
                f * 100.0,
                MAX_RESIDUAL_FRACTION * 100.0
            ),
        }));
    }
    Ok(())
}

/// The fitted model `A = b + K f`; a singular `K` is the data's fault (levels that do not
/// differ with the orientation), so it is refused as implausible with that cause rather
/// than as a bare "singular matrix".
///
/// # Errors
/// [`SolveError::Implausible`] for a singular or ill-conditioned `K`; [`Error::Model`] for
/// non-finite entries.
pub(crate) fn fitted_model(
    bias: nalgebra::Vector3<f64>,
    k: nalgebra::Matrix3<f64>,
) -> Result<accel_model::ErrorModel, Error> {
    accel_model::ErrorModel::new(bias, k).map_err(|e| match e {
        accel_model::Error::SingularMatrix { condition, .. } => Error::Solve(SolveError::Implausible {
            reason: format!(
                "the fitted K is singular (condition number {condition:.3e}): the levels do not change with the positions as a sensor's do; the sensor did not respond to the positions, or were they all recorded in one orientation, or labelled wrongly?"
            ),
        }),
        e => Error::Model(e),
    })
}
