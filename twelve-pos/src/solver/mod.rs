//! Solvers: from levels to a [`Calibration`].
//!
//! | solver | needs | uncertainty |
//! |---|---|---|
//! | [`Paper`] | the paper's two groups of six (+-x, +-y, +-z each) | propagated from level std errors |
//! | [`Ferraris`] | +-x, +-y, +-z (more are averaged) | propagated |
//! | [`LeastSquares`] | >= 4 non-coplanar known positions | full covariance, Cramer-Rao efficient for white noise |
//! | [`OrientationFree`] | >= 7 (scale model) or 10 (full) still poses, orientations unknown; better 12+ well spread | from the Jacobian and the within-pose scatter; [`FitQuality`](crate::quality::FitQuality) |
//! | [`Faces`] | poses of unknown orientation, those within 5 deg of a box's faces (all three axes) as known positions, the others by their norm | from the Jacobian, each face's tilt included; [`FaceSummary`](crate::faces::FaceSummary) |
//! | [`Auto`] | what a log gives: [`Faces`] for a six-face session, else [`OrientationFree`] | the chosen solver's |
//!
//! The first three assume the positions are exactly known; placement error goes straight
//! into `K` (about 1.7 % of 1 g per degree). [`OrientationFree`] uses only `|f| = 1 g`.

mod axis_pairs;
mod faces;
mod ferraris;
mod least_squares;
mod lstsq;
mod orientation_free;
mod paper;
mod plausible;

pub use faces::{Auto, FACE_TILT_SD_DEG, FACE_TOLERANCE_DEG, Faces};
pub use ferraris::Ferraris;
pub use least_squares::{LeastSquares, Weighting};
pub use orientation_free::{
    EVIDENCE_TIE, LOO_SWITCH, MAX_JACOBIAN_CONDITION, MAX_PARAMETER_STD, ModelSelection,
    OrientationFree, geometry_condition,
};
pub use paper::Paper;
pub use plausible::{MAX_RESIDUAL_FRACTION, MIN_SCALE_SIGMAS, check_plausible};

use crate::{Calibration, Error, Level};

/// Computes a calibration from levels.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::{Level, PositionTable, solver::{Ferraris, Solver}};
/// // Ideal sensor in g: each level equals its reference force.
/// let levels: Vec<Level> = PositionTable::classic_six().forces().iter()
///     .map(|f| Level::from_mean(Some(*f), *f, Vector3::repeat(1e-4), 100))
///     .collect();
/// let cal = Ferraris.solve(&levels)?;
/// assert!((cal.model.matrix() - nalgebra::Matrix3::identity()).norm() < 1e-12);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub trait Solver {
    /// Short name (`"paper"`, `"least-squares"`, `"ferraris"`, `"orientation-free"`).
    fn name(&self) -> &'static str;

    /// Solves for the error model.
    ///
    /// # Errors
    /// Typed errors for missing references, too few or degenerate positions, a singular
    /// estimated `K`, or non-convergence. A solver never returns an unconverged result.
    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error>;
}

/// A borrowed solver is one (see the [`Prefilter`](crate::prefilter::Prefilter) impl of
/// the same kind).
impl<S: Solver + ?Sized> Solver for &S {
    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        (**self).solve(levels)
    }
}

/// Residuals `mean - (b + K f_ref)` for levels that have a reference.
pub(crate) fn reference_residuals(
    model: &accel_model::ErrorModel,
    levels: &[Level],
) -> Vec<nalgebra::Vector3<f64>> {
    levels
        .iter()
        .filter_map(|l| l.reference.map(|f| l.mean - model.measure(&f)))
        .collect()
}

/// Condition number of a design `X` from its Gram matrix `X^T X`: the square root of the
/// eigenvalue ratio; infinite when singular or not finite. The one conditioning measure
/// of the solvers (least squares on `[1, f^T]`, the norm fit's rows).
pub(crate) fn gram_condition<const N: usize>(gram: &nalgebra::SMatrix<f64, N, N>) -> f64 {
    // Through a dynamic matrix: the static eigen-solver needs dimension bounds that a
    // const generic cannot state; N is 4 or 9, so the copy costs nothing.
    let eig = nalgebra::DMatrix::from_column_slice(N, N, gram.as_slice()).symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo > 0.0 && hi.is_finite() {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}
