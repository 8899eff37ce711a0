//! Cross-validation over poses: what a session's poses support, scored on poses the fit
//! did not see.
//!
//! **Rule.** With `folds` folds, fold `k` holds out the poses `i` (0-based) with
//! `i mod folds == k`, except the first pose, which is always kept (a log's first pose is
//! often its longest and anchors the fit; the convention of issue 17's figures). The solver
//! is fitted to the other poses and each held-out pose is scored by its **norm error**
//! `|K^-1 (A - b)| - 1 g`, in **mg**: a calibrated sensor at rest reads 1 g in every
//! direction, whatever its orientation, so no reference is needed.
//!
//! **Stated error.** When the fit reports its quality ([`FitQuality`]), the error it
//! states for the held-out pose is the predicted norm error in that pose's direction
//! combined with the pose's own standard error propagated to the norm and the fit's
//! extra per-pose error ([`FitQuality::extra_pose_sd_mg`]); `z = error /
//! stated` should then have an rms near 1 (below: the fit is too modest; above: it is too
//! confident).
//!
//! # Example
//! ```
//! use accel_model::sim::random_rotations;
//! use nalgebra::Vector3;
//! use rand::{SeedableRng, rngs::StdRng};
//! use twelve_pos::{Level, solver::OrientationFree, validate::cross_validate};
//! let levels: Vec<Level> = random_rotations(20, &mut StdRng::seed_from_u64(3)).iter()
//!     .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 400))
//!     .collect();
//! let cv = cross_validate(&OrientationFree::default(), &levels, 5)?;
//! assert_eq!(cv.held_out.len(), 19); // every pose but the first
//! assert!(cv.rms_mg < 0.1);          // an ideal sensor: rounding only
//! # Ok::<(), twelve_pos::Error>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::{Error, Level, SolveError, prefilter::rms, quality::FitQuality, solver::Solver};

/// One held-out pose's score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct HeldOutPose {
    /// The pose (0-based index into the levels).
    pub pose: usize,
    /// The fold that held it out.
    pub fold: usize,
    /// Its norm error under the fit to the other poses, `|K^-1 (A - b)| - 1`, mg.
    pub error_mg: f64,
    /// The error that fit states for it (predicted norm error in its direction, its own
    /// standard error and the fit's extra per-pose error, combined), mg; `None` when the
    /// solver reports no quality.
    pub stated_mg: Option<f64>,
}

/// The result of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct CrossValidation {
    /// The solver's name.
    pub solver: String,
    /// Number of folds.
    pub folds: usize,
    /// Every held-out pose, in pose order.
    pub held_out: Vec<HeldOutPose>,
    /// Root mean square of the held-out norm errors, mg.
    pub rms_mg: f64,
    /// Root mean square of `error / stated` (1 for an honest stated error), when every
    /// held-out pose has a stated error.
    pub z_rms: Option<f64>,
}

/// Norm error (mg) of level `lv` under a calibration, and the error stated for it (mg).
fn score(cal: &crate::Calibration, lv: &Level) -> (f64, Option<f64>) {
    let f = cal.model.correct(&lv.mean);
    let norm = f.norm();
    // d|f|/dA = f^T K^-1 / |f|: the pose's own standard error through the norm.
    let grad = cal.model.inverse().transpose() * (f / norm);
    // As the fit weighs its poses (`Level::norm_std_error`).
    let own = lv.norm_std_error(&grad);
    // A new pose carries the fit's extra per-pose error too (what its own scatter does
    // not show: settling, temperature, the hand), not only its own standard error.
    let stated = cal.quality.as_ref().map(|q: &FitQuality| {
        (q.norm_error_std(&(f / norm)).hypot(own) * 1e3).hypot(q.extra_pose_sd_mg)
    });
    ((norm - 1.0) * 1e3, stated)
}

/// K-fold cross-validation over poses of `solver` (see the module docs for the folds and
/// the scores). Norm errors assume a solver whose `K` maps g to sensor units (every solver
/// of this crate).
///
/// # Errors
/// [`Error::InvalidSetting`] for fewer than 2 folds or more folds than poses after the
/// first; the solver's own error for a fold it cannot fit, prefixed by the fold.
pub fn cross_validate(
    solver: &dyn Solver,
    levels: &[Level],
    folds: usize,
) -> Result<CrossValidation, Error> {
    if folds < 2 || folds >= levels.len() {
        return Err(Error::InvalidSetting {
            name: "folds",
            value: folds as f64,
            reason: format!(
                "needs at least 2 folds and fewer folds than poses ({})",
                levels.len()
            ),
        });
    }
    let mut held_out = Vec::with_capacity(levels.len());
    for fold in 0..folds {
        let out = |i: usize| i != 0 && i % folds == fold;
        let train: Vec<Level> = (0..levels.len())
            .filter(|&i| !out(i))
            .map(|i| levels[i].clone())
            .collect();
        let cal = solver.solve(&train).map_err(|e| {
            Error::Solve(SolveError::SolverFailed {
                solver: "cross-validation",
                reason: format!("fold {} of {folds} ({} poses): {e}", fold + 1, train.len()),
            })
        })?;
        for i in (0..levels.len()).filter(|&i| out(i)) {
            let (error_mg, stated_mg) = score(&cal, &levels[i]);
            held_out.push(HeldOutPose {
                pose: i,
                fold,
                error_mg,
                stated_mg,
            });
        }
    }
    held_out.sort_by_key(|h| h.pose);
    let rms_mg = rms(held_out.iter().map(|h| h.error_mg)).unwrap_or(0.0);
    let z_rms = held_out
        .iter()
        .map(|h| h.stated_mg.map(|s| h.error_mg / s))
        .collect::<Option<Vec<f64>>>()
        .and_then(rms);
    Ok(CrossValidation {
        solver: solver.name().to_string(),
        folds,
        held_out,
        rms_mg,
        z_rms,
    })
}
