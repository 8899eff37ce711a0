//! Honest figures of a gyroscope calibration on one log: the later moves predicted by a
//! fit of the earlier poses ([`hold_out_last`]) and cross-validation over moves
//! ([`cross_validate`]). Angles in degrees, rates in rad/s, conventions as [`calibrate`](super::calibrate).

use nalgebra::{Matrix3, Vector3};

use super::{
    Fitted, MIN_MOVES, angle_deg, choose_ridge, fit_chosen_ridge, from_params, gyro_still,
    held_out_deg, integrate, moves_between, plain_start, prepare,
};
use crate::{Error, detect::StillInterval};

/// What [`hold_out_last`] measured: the later moves predicted by a calibration of the
/// earlier part of the log, and by its bias alone.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct LaterMoves {
    /// The poses the calibration was fitted on (the first ones).
    pub trained_poses: usize,
    /// Each held-out move's residual angle with the fitted `K_g`, degrees.
    pub calibrated_deg: Vec<f64>,
    /// The same with the bias alone (the nominal scale, no cross-axis terms), degrees.
    pub bias_only_deg: Vec<f64>,
    /// Root mean square of `calibrated_deg`, degrees.
    pub calibrated_rms_deg: f64,
    /// Root mean square of `bias_only_deg`, degrees.
    pub bias_only_rms_deg: f64,
}

/// The honest test of a gyroscope calibration on one log: fit on the log cut at a still
/// pose (its first poses, all but the last `fraction` of them; bias and `K_g` from those
/// poses only), then carry each later pose's gravity direction over the moves that follow
/// and compare with the next pose's, for the fitted `K_g` and for the bias alone. Inputs
/// as [`calibrate`](super::calibrate) (`correct` should itself come from the first poses for a fully
/// held-out figure).
///
/// # Errors
/// [`Error::InvalidSetting`] for a `fraction` outside (0, 1) or one that leaves no move
/// to hold out or fewer than [`MIN_MOVES`] to fit; the errors of [`calibrate`](super::calibrate).
pub fn hold_out_last(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    units_per_rad_s: f64,
    fraction: f64,
) -> Result<LaterMoves, Error> {
    let n = intervals.len();
    let trained = ((1.0 - fraction) * n as f64).ceil() as usize;
    if !(fraction > 0.0 && fraction < 1.0) || trained < MIN_MOVES + 1 || trained >= n {
        return Err(Error::InvalidSetting {
            name: "fraction",
            value: fraction,
            reason: format!(
                "must leave {} poses to fit and one move to hold out ({n} poses)",
                MIN_MOVES + 1
            ),
        });
    }
    let (bias, _, train) = prepare(t, gyro, &intervals[..trained], &correct, units_per_rad_s)?;
    let start = Matrix3::identity() / units_per_rad_s;
    // The ridge too is chosen on the first poses only.
    let (_, Fitted { p, .. }) = fit_chosen_ridge(&train, &start)?;
    let t_inv = from_params(&p);
    let later_poses = &intervals[trained - 1..];
    let later = moves_between(
        t,
        gyro,
        later_poses,
        &gyro_still(t, gyro, later_poses),
        &correct,
        &bias,
        trained - 1,
    )
    .into_iter()
    .filter(|m| !m.intra)
    .collect::<Vec<_>>();
    let residual = |k: &Matrix3<f64>| -> Vec<f64> {
        later
            .iter()
            .map(|m| angle_deg(&(integrate(k, m).inverse() * m.u0), &m.u1))
            .collect()
    };
    let (calibrated_deg, bias_only_deg) = (residual(&t_inv), residual(&start));
    let rms = |v: &[f64]| crate::prefilter::rms(v.iter().copied()).unwrap_or(f64::NAN);
    Ok(LaterMoves {
        trained_poses: trained,
        calibrated_rms_deg: rms(&calibrated_deg),
        bias_only_rms_deg: rms(&bias_only_deg),
        calibrated_deg,
        bias_only_deg,
    })
}

/// Held-out residuals of [`cross_validate`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct HeldOut {
    /// Each move's held-out residual angle, degrees, in move order.
    pub per_move_deg: Vec<f64>,
    /// Their root mean square, degrees.
    pub rms_deg: f64,
}

/// Cross-validation over moves: `folds` fits, each leaving out the moves `i` with
/// `i % folds == fold`; returns each move's held-out residual angle and their rms, the
/// figure a new session would see. Inputs as [`calibrate`](super::calibrate).
///
/// # Errors
/// As [`calibrate`](super::calibrate), and [`Error::InvalidSetting`] for fewer than 2 folds or a fold that
/// leaves fewer than [`MIN_MOVES`] moves to fit.
pub fn cross_validate(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    units_per_rad_s: f64,
    folds: usize,
) -> Result<HeldOut, Error> {
    let (_, _, moves) = prepare(t, gyro, intervals, correct, units_per_rad_s)?;
    let train_size = moves.len() - moves.len().div_ceil(folds.max(1));
    if folds < 2 || train_size < MIN_MOVES {
        return Err(Error::InvalidSetting {
            name: "folds",
            value: folds as f64,
            reason: format!(
                "needs 2 or more folds that leave {MIN_MOVES} moves to fit ({} moves)",
                moves.len()
            ),
        });
    }
    let start = Matrix3::identity() / units_per_rad_s;
    // The ridge of the whole session's fit (choosing it again inside each fold would cost
    // 5x; the figure is slightly optimistic for it).
    let init = plain_start(&moves, &start);
    let ridge = choose_ridge(&moves, &start, &init);
    let out = held_out_deg(&moves, &start, ridge, folds, &init)?;
    let rms_deg = crate::prefilter::rms(out.iter().copied()).unwrap_or(f64::NAN);
    Ok(HeldOut {
        per_move_deg: out,
        rms_deg,
    })
}
