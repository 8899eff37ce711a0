//! The gyroscope from the same hand-held log: bias from the still poses, scale factors and
//! cross-axis terms from the moves between them, whose start and end attitudes the
//! calibrated accelerometer measures.
//!
//! **Model and conventions.** `G = b_g + K_g w`: `G` the raw gyroscope output (sensor
//! units), `w` the true angular rate in rad/s in the calibrated accelerometer's frame (the
//! frame of `f = K^-1 (A - b)`), `K_g` a full 3x3 (scale factors, cross-axis terms and the
//! rotation between the two triads; sensor units per rad/s). Correction:
//! `w = K_g^-1 (G - b_g)`. Rates are right-handed about each axis.
//!
//! **Estimate.**
//! - Bias: the mean of the gyroscope over every still pose (weighted by samples), with the
//!   standard deviation of the pose means over the square root of their number (drift
//!   between poses included). The Earth turns at 7.29e-5 rad/s (15 deg/h): a bias below that
//!   is not meaningful without the latitude and heading.
//! - `K_g^-1`: for each move between consecutive still poses, the corrected rate is
//!   integrated on the log's timestamps (quaternion exponential of the trapezoidal rate,
//!   second order; exact for a constant rate) to the rotation `Q` from the first pose's
//!   body frame to the next one's; the first pose's gravity direction `u_i` (calibrated
//!   accelerometer) is carried to `Q^T u_i` and compared with the next pose's `u_{i+1}`.
//!   Levenberg-Marquardt over all moves on the nine entries of `K_g^-1` (bias fixed), with
//!   a numerical Jacobian; covariance `s^2 (J^T J)^-1`, `s^2` the residuals' variance on
//!   `2 moves - 9` degrees of freedom (a direction has two), propagated to `K_g`.
//!   Rotations about gravity leave no trace in the direction, so each scale factor needs
//!   moves that turn about its axis while that axis is not vertical.
//!
//! # Full turns
//! A move that turns a whole number of revolutions about the vertical and comes back to
//! the same pose (imucal's Ferraris turns) adds three residuals: its integrated angle about
//! the vertical less the whole revolutions, which holds the vertical axis' scale that the
//! direction cannot see, and the rates integrated across the vertical (the cross-axis
//! terms of that column). Found without labels, weighted by how well a hand restores a
//! heading ([`TURN_SD_DEG`]); see [`TurnResidual`] and the `turns` module's notes.
//!
//! **Not yet included**: the accelerometer calibration's own uncertainty (taken as exact),
//! and a time offset between the two triads.
//!
//! # References
//! D. Tedaldi, A. Pretto, E. Menegatti, "A robust and easy to implement method for IMU
//! calibration without external equipments", ICRA 2014 (the gravity-direction cost).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::{Error, SolveError, detect::StillInterval, quality::Termination};

mod accel_share;
mod decompose;
mod fit;
mod record;
mod sensitivity;
mod turns;
pub mod turntable;
mod validate;
pub use accel_share::accel_contribution;
pub use decompose::GyroDecomposition;
use decompose::decomposition_std;
use fit::{
    Fitted, SCORE_STEP_TOLERANCE, STEP_TOLERANCE, central_jacobian, data_rows, fit_params,
    fit_params_to, fit_ridge, fit_ridge_from, from_params, integrate, residuals, ridge_mask,
};
pub use record::{
    DecompositionRecord, GyroRecord, MoveRecord, RECORD_DECOMPOSITION, RECORD_MODEL, TurnRecord,
};
pub use sensitivity::{COUNTS_PER_DPS_STEPS, SNAP_TOLERANCE, Sensitivity, TURN_SHARE, sensitivity};
pub use turns::{TURN_SD_DEG, TurnResidual};
use turns::{Turn, find_turns, turn_residual, turn_residuals};
pub use turntable::{TurntableCalibration, calibrate_turntable};
pub use validate::{HeldOut, LaterMoves, cross_validate, hold_out_last};

/// The Earth's rotation rate, rad/s (15.04 deg/h): the floor below which a gyroscope bias
/// cannot be told from the Earth's rate without the latitude and heading.
pub const EARTH_RATE: f64 = 7.292_115e-5;

/// Fewest moves accepted: nine parameters, two components per move, and spare moves.
pub const MIN_MOVES: usize = 6;

/// Largest accepted departure of a fitted scale factor from the nominal scale given
/// (0.2: 20 %; MEMS datasheets state 1-3 %). Beyond it the columns or the unit are wrong.
pub const MAX_SCALE_OFF: f64 = 0.2;

/// Largest accepted rms residual of the moves after the fit, degrees (5; the real
/// MPU-9150 sessions fit to 0.085-0.096 deg).
pub const MAX_RMS_DEG: f64 = 5.0;

/// A calibrated gyroscope: `G = bias + matrix w` (`w` in rad/s, in the calibrated
/// accelerometer's frame).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct GyroCalibration {
    /// `b_g`, sensor units.
    pub bias: Vector3<f64>,
    /// Standard deviation of the bias, sensor units.
    pub bias_std: Vector3<f64>,
    /// `K_g`, sensor units per rad/s.
    pub matrix: Matrix3<f64>,
    /// Standard deviation of each entry of `K_g`.
    pub matrix_std: Matrix3<f64>,
    /// Each move's residual angle between the carried and the measured gravity direction,
    /// degrees, before (nominal `K_g` = identity times the start scale, bias removed) and
    /// after the fit.
    pub moves: Vec<MoveResidual>,
    /// Root mean square of the moves' residual angles after the fit, degrees.
    pub rms_deg: f64,
    /// The same with the nominal scale (`before_deg`), degrees.
    pub nominal_rms_deg: f64,
    /// Total rotation angle about each body axis over all moves, degrees (how well each
    /// scale factor is determined: a scale factor needs turns about its axis).
    pub turned_deg: Vector3<f64>,
    /// Terms of `K_g` that the moves alone determine poorly, judged without the ridge's
    /// prior (which bounds every stated sd): scale factors whose relative sd exceeds
    /// [`WEAK_SCALE_STD`] and cross-axis terms beyond [`WEAK_CROSS_STD`], each with the
    /// rotations that would determine it (`"scale z: ... turn about z, with z not
    /// vertical, between poses"`, `"cross-axis x from y: ... turn about y ..."`).
    pub weak: Vec<String>,
    /// The ridge toward the nominal `K_g` chosen by cross-validation over the moves (one
    /// of [`RIDGES`]; 0 the plain fit).
    pub ridge: f64,
    /// The moves taken as full turns about the vertical ([full turns](self#full-turns)),
    /// whose known angle holds the vertical axis' scale.
    pub turns: Vec<TurnResidual>,
    /// Standard deviation of each term of [`decompose`](Self::decompose) (same units), from
    /// the fit's covariance of `K_g^-1` (first order, central differences); the
    /// accelerometer's share ([`accel_contribution`]) is not in it.
    pub decomposition_std: GyroDecomposition,
    /// Why the fit of the chosen ridge stopped (always a converged reason: a fit that
    /// does not converge is an error).
    pub termination: Termination,
    /// Levenberg-Marquardt iterations of that fit.
    pub iterations: usize,
}

/// Relative standard deviation above which a gyroscope scale factor is named weak (1 %:
/// MEMS datasheets state 1-3 % scale tolerance, so a poorer estimate adds nothing).
pub const WEAK_SCALE_STD: f64 = 0.01;

/// The narrowest prior the stated covariance of a ridge fit assumes, per relative term of
/// `K_g^-1` (2 %: MEMS datasheets state 1-3 % scale tolerance and 1-2 % cross-axis
/// sensitivity). A term the moves determine better than that keeps its sd from the moves;
/// one they barely determine is stated about this uncertain, not at the ridge's width.
pub const RIDGE_SD_FLOOR: f64 = 0.02;

/// Standard deviation, relative to its column's scale, above which a cross-axis term of
/// `K_g` (output of one axis per rate about another) is named weak: 1 %, 0.57 deg of
/// misalignment (MEMS datasheets state 1-2 % cross-axis sensitivity, and a triad rotation
/// of a degree is typical).
pub const WEAK_CROSS_STD: f64 = 0.01;

impl GyroCalibration {
    /// The angular rate (rad/s) of a raw reading `g`: `K_g^-1 (g - b_g)`.
    pub fn correct(&self, g: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.matrix.try_inverse().map(|t| t * (g - self.bias))
    }
}

/// One move between consecutive still poses.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MoveResidual {
    /// Index of the pose the move starts from (0-based, into the intervals given).
    pub from: usize,
    /// Rotation angle of the move, degrees.
    pub angle_deg: f64,
    /// Residual before the fit, degrees.
    pub before_deg: f64,
    /// Residual after the fit, degrees.
    pub after_deg: f64,
}

/// One move's data: the gravity directions before and after, and the rate samples
/// between them (time in s, bias removed).
struct Move {
    from: usize,
    u0: Vector3<f64>,
    u1: Vector3<f64>,
    t: Vec<f64>,
    g: Vec<Vector3<f64>>,
    /// A full turn about the vertical, back to the same pose: the known angle it adds.
    turn: Option<Turn>,
    /// Between two gyroscope-still runs of one still interval (a turn on a table, which
    /// the accelerometer does not see): kept only as a full turn.
    intra: bool,
}

/// What to check when the gyroscope does not measure the moves. Three scales that agree
/// with each other but not with the nominal one point at a common factor: the time base
/// or the unit, not the columns.
fn implausible_advice(scales: &[f64]) -> String {
    let common = scales.len() == 3 && scales.iter().all(|s| s.is_finite() && *s > 0.0) && {
        let (lo, hi) = scales
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &s| {
                (lo.min(s), hi.max(s))
            });
        hi / lo < 1.05
    };
    // Scales near +-1 with a sign pattern: a rate is a pseudovector, so an accelerometer
    // axis mirrored (a left-handed frame, which its norm fit cannot see) turns the two
    // other gyroscope scales negative, while a mirrored gyroscope axis turns its own.
    let unit = scales.len() == 3 && scales.iter().all(|s| (s.abs() - 1.0).abs() < 0.2);
    let negative: Vec<usize> = (0..scales.len()).filter(|&a| scales[a] < 0.0).collect();
    let name = |a: usize| ['x', 'y', 'z'][a];
    if unit && negative.len() == 2 {
        let kept = (0..3).find(|a| !negative.contains(a)).unwrap_or(0);
        return format!(
            "two scales are negative ({} and {}): the accelerometer's {} axis is likely mirrored (check the sign of its column: a left-handed accelerometer frame fits the norm as well, so its calibration is then mirrored too), else the gyroscope's {} and {} columns have the wrong sign",
            name(negative[0]),
            name(negative[1]),
            name(kept),
            name(negative[0]),
            name(negative[1])
        );
    }
    if unit && negative.len() == 1 {
        return format!(
            "the {} scale is negative: the gyroscope's {} axis is mirrored; check the sign of its column",
            name(negative[0]),
            name(negative[0])
        );
    }
    if unit && negative.len() == 3 {
        return "all three scales are negative: the gyroscope's columns have the opposite sign (a rate about each axis read as its negative); negate them".into();
    }
    if common {
        let m = scales.iter().sum::<f64>() / 3.0;
        format!(
            "all three scales are about {m:.3}x: {}, and {}",
            crate::hint::Hint::TimeBase,
            crate::hint::Hint::GyroUnit
        )
    } else {
        format!(
            "check the gyroscope columns (order and sign), and {}",
            crate::hint::Hint::GyroUnit
        )
    }
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.normalize()
        .dot(&b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// The bias, its standard deviation and the moves.
type Prepared = (Vector3<f64>, Vector3<f64>, Vec<Move>);

/// The still runs of each interval ([`gyro_still`]): they depend on the gyroscope alone,
/// so refits under other accelerometer calibrations share them.
type StillRuns = Vec<Vec<std::ops::Range<usize>>>;

/// Checks the input, then finds its still runs: what [`prepare_moves`] starts from.
fn checked_still(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    units_per_rad_s: f64,
) -> Result<StillRuns, Error> {
    check_input(t, gyro, intervals, units_per_rad_s)?;
    if intervals.len() < 2 {
        return Err(too_few_poses(intervals.len()));
    }
    Ok(gyro_still(t, gyro, intervals))
}

/// Fewer poses, or moves and turns, than the nine parameters need.
fn too_few_poses(got: usize) -> Error {
    Error::Solve(SolveError::TooFewPositions {
        solver: "gyroscope",
        needed: MIN_MOVES + 1,
        got,
        advice: "record still poses with turns about every axis between them (or a full turn about each axis, back to the same pose)",
    })
}

/// Checks the input; returns the bias, its sd and the moves, the full turns among them
/// marked ([`find_turns`]).
fn prepare(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    units_per_rad_s: f64,
) -> Result<Prepared, Error> {
    let still = checked_still(t, gyro, intervals, units_per_rad_s)?;
    prepare_moves(t, gyro, intervals, &still, correct, units_per_rad_s, true)
}

/// [`prepare`] from the still runs of [`checked_still`], the turns marked when `find`
/// (and then the count of moves and turns checked; without, the caller checks).
fn prepare_moves(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    still: &[Vec<std::ops::Range<usize>>],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    units_per_rad_s: f64,
    find: bool,
) -> Result<Prepared, Error> {
    let (bias, bias_std) = still_bias(gyro, still);
    let mut moves = moves_between(t, gyro, intervals, still, &correct, &bias, 0);
    if find {
        find_turns(&mut moves, units_per_rad_s);
        // A turn within an interval counts only as a full turn: a hand's wobble about
        // the vertical is not a move between poses.
        moves.retain(|m| !m.intra || m.turn.is_some());
    }
    // Enough for nine parameters with spares: MIN_MOVES moves (two components each), or
    // fewer with full turns (three each: imucal's annotated session is three turns).
    let turns = moves.iter().filter(|m| m.turn.is_some()).count();
    if find && 2 * moves.len() + 3 * turns < 2 * MIN_MOVES {
        return Err(too_few_poses(intervals.len()));
    }
    Ok((bias, bias_std, moves))
}

/// The gyroscope fit's input: a positive nominal scale, one finite reading per finite
/// time, intervals inside the log.
fn check_input(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    units_per_rad_s: f64,
) -> Result<(), Error> {
    crate::setting::positive("units_per_rad_s", units_per_rad_s)?;
    if t.len() != gyro.len() {
        return Err(Error::InvalidSetting {
            name: "gyro",
            value: gyro.len() as f64,
            reason: format!("{} gyroscope samples for {} times", gyro.len(), t.len()),
        });
    }
    if let Some(k) =
        (0..t.len()).find(|&k| !t[k].is_finite() || !gyro[k].iter().all(|v| v.is_finite()))
    {
        return Err(Error::InvalidSetting {
            name: "gyro",
            value: k as f64,
            reason: format!("sample {k}: time or gyroscope reading is not finite"),
        });
    }
    if let Some(iv) = intervals
        .iter()
        .find(|iv| iv.end > t.len() || iv.start >= iv.end)
    {
        return Err(Error::InvalidSetting {
            name: "intervals",
            value: iv.end as f64,
            reason: format!(
                "interval {}..{} outside the log's {} samples",
                iv.start,
                iv.end,
                t.len()
            ),
        });
    }
    Ok(())
}

/// The bias: the sample-weighted mean of the still poses over their gyroscope-still
/// sample ranges `still`; its sd from the scatter of the pose means (drift between poses
/// included).
fn still_bias(
    gyro: &[Vector3<f64>],
    still: &[Vec<std::ops::Range<usize>>],
) -> (Vector3<f64>, Vector3<f64>) {
    let means: Vec<(Vector3<f64>, usize)> = still
        .iter()
        .map(|parts| {
            let n: usize = parts.iter().map(|r| r.len()).sum();
            let s: Vector3<f64> = parts.iter().flat_map(|r| &gyro[r.clone()]).sum();
            (s / n as f64, n)
        })
        .collect();
    let total: usize = means.iter().map(|m| m.1).sum();
    let bias: Vector3<f64> = means
        .iter()
        .map(|(m, n)| m * *n as f64)
        .sum::<Vector3<f64>>()
        / total as f64;
    let k = means.len() as f64;
    let bias_std = means
        .iter()
        .map(|(m, _)| (m - bias).component_mul(&(m - bias)))
        .sum::<Vector3<f64>>()
        .map(|v| (v / (k - 1.0)).sqrt() / k.sqrt());
    (bias, bias_std)
}

/// Per still interval, the sample ranges in which the gyroscope is still too.
///
/// Why: a turn about the vertical leaves gravity, and so the accelerometer, unchanged, and
/// a hand holding a pose wobbles about it: the accelerometer's detector reports such an
/// interval as still while the gyroscope reads the turn. Averaged into the bias it moved
/// the bias by up to 20x its noise in simulated hand-held sessions, and on the five real
/// MPU-9150 sessions it was 0.03-0.2 deg/s off the published bias (0.00-0.06 with the
/// turns left out). An interval's samples count as still where the rate, less a first
/// bias (the median of the intervals' medians) and averaged over 0.1 s, stays within 5
/// times that average's noise (from the median absolute deviation within the intervals);
/// runs shorter than 0.1 s are dropped, and an interval with no still run keeps all its
/// samples. The moves are unaffected: a turn about gravity does not move the gravity
/// direction they carry.
// A list of one range is meant: the whole interval, not its indices.
#[allow(clippy::single_range_in_vec_init)]
fn gyro_still(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
) -> Vec<Vec<std::ops::Range<usize>>> {
    let median = |v: &mut Vec<f64>| crate::prefilter::median_in_place(v);
    let centres: Vec<Vector3<f64>> = intervals
        .iter()
        .map(|iv| {
            Vector3::from_fn(|a, _| {
                median(&mut gyro[iv.start..iv.end].iter().map(|g| g[a]).collect())
            })
        })
        .collect();
    let b0 = Vector3::from_fn(|a, _| median(&mut centres.iter().map(|c| c[a]).collect()));
    let sigma = Vector3::from_fn(|a, _| {
        let mut dev: Vec<f64> = intervals
            .iter()
            .zip(&centres)
            .flat_map(|(iv, c)| {
                gyro[iv.start..iv.end]
                    .iter()
                    .map(move |g| (g[a] - c[a]).abs())
            })
            .collect();
        1.4826 * median(&mut dev)
    });
    // A log the accelerometer's detector read has a regular period; without one (a
    // caller's own times) the intervals are kept whole.
    let Ok(crate::detect::Period { dt, .. }) = crate::detect::sample_period(t) else {
        return intervals.iter().map(|iv| vec![iv.start..iv.end]).collect();
    };
    let w = ((0.1 / dt).round() as usize).clamp(3, 1000);
    let limit = 5.0 * sigma.norm() / (w as f64).sqrt();
    intervals
        .iter()
        .map(|iv| {
            let whole = vec![iv.start..iv.end];
            let n = iv.end - iv.start;
            // (A NaN or zero noise level: nothing to compare with.)
            if n < w || limit.is_nan() || limit <= 0.0 {
                return whole;
            }
            // Centred moving mean of the rate less b0, by prefix sums.
            let mut prefix = vec![Vector3::zeros(); n + 1];
            for k in 0..n {
                prefix[k + 1] = prefix[k] + (gyro[iv.start + k] - b0);
            }
            let turning = |k: usize| {
                let (lo, hi) = (k.saturating_sub(w / 2), (k + w / 2 + 1).min(n));
                ((prefix[hi] - prefix[lo]) / (hi - lo) as f64).norm() > limit
            };
            let mut runs = Vec::new();
            let mut k = 0;
            while k < n {
                let a = k;
                while k < n && !turning(k) {
                    k += 1;
                }
                if k - a >= w {
                    runs.push(iv.start + a..iv.start + k);
                }
                k += 1;
            }
            if runs.is_empty() { whole } else { runs }
        })
        .collect()
}

/// The moves between consecutive poses, from the last gyroscope-still sample of one pose
/// to the first of the next (`still`, from [`gyro_still`]), with the rates less `bias`;
/// `first` numbers the first move.
///
/// Why the gyroscope-still samples and not the interval's ends: a hand starts and ends a
/// move slowly, and the accelerometer's detector (a 0.25 s variance window against 4x the
/// noise) cannot see a turn below about 5 deg/s at 4 mg of noise, so the accelerometer's
/// interval reaches into the move; the gyroscope's test (0.1 s means within 5 sd) sees
/// about 0.3 deg/s. Integrated from the interval's end, the turn inside the interval was
/// lost: in simulated hand-held sessions (raised-cosine moves) the per-move residual was
/// 1.69x what the noise predicts (median; up to 21x), 1.03x with constant-rate moves; with
/// the gyroscope's ends 1.08x (200 seeds; 0.67-2.36). On the five real MPU-9150 sessions
/// the 5-fold held-out move error fell from 0.18-0.30 to 0.11-0.13 deg. The pose means
/// scatter by about 0.1 deg/s on the real MPU-9150 units, yet a bias drawn linearly
/// between the two poses' means predicted held-out moves worse on all five (5-fold rms
/// 0.32-0.44 deg against 0.30-0.36), and integrating from pose middle to pose middle worse
/// still (0.70 deg in the fit); measured with the former all-samples bias.
fn moves_between(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    still: &[Vec<std::ops::Range<usize>>],
    correct: &impl Fn(&Vector3<f64>) -> Vector3<f64>,
    bias: &Vector3<f64>,
    first: usize,
) -> Vec<Move> {
    // A move with a hole in the log (a `detect::Gap`) cannot be integrated: the turn made
    // while nothing was recorded is unknown. It is left out of the fit.
    let holes = crate::detect::gaps(t);
    let between: Vec<Move> = intervals
        .windows(2)
        .enumerate()
        .filter_map(|(i, w)| {
            let (a, b) = (&w[0], &w[1]);
            let (end_a, start_b) = match (still[i].last(), still[i + 1].first()) {
                (Some(ra), Some(rb)) => (ra.end, rb.start),
                _ => (a.end, b.start),
            };
            let range = (end_a - 1)..=start_b;
            if holes
                .iter()
                .any(|h| (*range.start()..*range.end()).contains(&h.before))
            {
                return None;
            }
            Some(Move {
                from: first + i,
                u0: correct(&a.level.mean).normalize(),
                u1: correct(&b.level.mean).normalize(),
                t: t[range.clone()].to_vec(),
                g: gyro[range].iter().map(|g| g - bias).collect(),
                turn: None,
                intra: false,
            })
        })
        .collect();
    // Within one interval, between its gyroscope-still runs: a turn about the vertical
    // that left gravity in place, a candidate full turn.
    let mut all: Vec<Move> = Vec::with_capacity(between.len());
    let mut between = between.into_iter().peekable();
    for (i, iv) in intervals.iter().enumerate() {
        for w in still[i].windows(2) {
            let range = (w[0].end - 1)..=w[1].start;
            if holes
                .iter()
                .any(|h| (*range.start()..*range.end()).contains(&h.before))
            {
                continue;
            }
            let u = correct(&iv.level.mean).normalize();
            all.push(Move {
                from: first + i,
                u0: u,
                u1: u,
                t: t[range.clone()].to_vec(),
                g: gyro[range].iter().map(|g| g - bias).collect(),
                turn: None,
                intra: true,
            });
        }
        while between.peek().is_some_and(|m| m.from == first + i) {
            all.extend(between.next());
        }
    }
    all
}

/// Each move's residual angle (degrees) under a fit without it: `folds` fits, each
/// leaving out the moves `i` with `i % folds == fold`.
fn held_out_deg(
    moves: &[Move],
    start: &Matrix3<f64>,
    ridge: f64,
    folds: usize,
    init: &Matrix3<f64>,
) -> Result<Vec<f64>, Error> {
    held_out(moves, start, ridge, folds, init, STEP_TOLERANCE).map(|(angles, _)| angles)
}

/// [`held_out_deg`], with each held-out full turn's weighted residual (in the units of
/// a direction component, degrees) as the second list.
fn held_out(
    moves: &[Move],
    start: &Matrix3<f64>,
    ridge: f64,
    folds: usize,
    init: &Matrix3<f64>,
    step_tolerance: f64,
) -> Result<(Vec<f64>, Vec<f64>), Error> {
    // The folds' fits in parallel, read in fold order (the first failing fold's error,
    // and the same lists, for any thread count).
    let fits = crate::par::map((0..folds).collect(), |fold| {
        let train: Vec<&Move> = moves
            .iter()
            .enumerate()
            .filter(|(i, _)| i % folds != fold)
            .map(|(_, m)| m)
            .collect();
        fit_params_to(&train, start, ridge, init, step_tolerance).map(|(p, _)| from_params(&p))
    });
    let mut out = vec![f64::NAN; moves.len()];
    let mut turns = Vec::new();
    for (fold, t_inv) in fits.into_iter().enumerate() {
        let t_inv = t_inv?;
        for (i, m) in moves.iter().enumerate().skip(fold).step_by(folds) {
            let carried = integrate(&t_inv, m).inverse() * m.u0;
            out[i] = angle_deg(&carried, &m.u1);
            if let Some(turn) = &m.turn {
                turns.push(turn_residual(&t_inv, m, turn).norm().to_degrees());
            }
        }
    }
    Ok((out, turns))
}

/// Where the folds of a cross-validation start: the plain fit of all the moves (each
/// fold's minimum is near it), else `start` when that fit fails.
fn plain_start(moves: &[Move], start: &Matrix3<f64>) -> Matrix3<f64> {
    let all: Vec<&Move> = moves.iter().collect();
    fit_params(&all, start, 0.0, start).map_or(*start, |(p, _)| from_params(&p))
}

/// The fit [`calibrate`] makes: the plain fit first, which starts every fold of the
/// ridge's cross-validation and the ridge's own fit; returns the ridge chosen and its fit.
fn fit_chosen_ridge(moves: &[Move], start: &Matrix3<f64>) -> Result<(f64, Fitted), Error> {
    let all: Vec<&Move> = moves.iter().collect();
    let plain = fit_ridge(&all, start, 0.0);
    let init = plain.as_ref().map_or(*start, |f| from_params(&f.p));
    let ridge = choose_ridge(moves, start, &init);
    if ridge == 0.0 {
        return plain.map(|f| (0.0, f));
    }
    Ok((ridge, fit_ridge_from(&all, start, ridge, &init)?))
}

/// Ridge weights [`calibrate`] chooses from by 5-fold cross-validation over the moves
/// (ties to the weaker): 0 (the plain fit) and a prior on the relative
/// departures of `K_g^-1` from the nominal whose sd is about `s / sqrt(ridge)`, `s` the
/// residual per direction component (0.085 deg moves: 0.0010 rad, so ridge 1 is a 1.0 per
/// mille prior, ridge 10 0.3 per mille).
pub const RIDGES: [f64; 6] = [0.0, 0.1, 0.3, 1.0, 3.0, 10.0];

/// The ridge of [`RIDGES`] with the smallest 5-fold cross-validated residual over the
/// moves (moves `i % 5` held out); 0 when there are too few moves to hold any out. Ties
/// go to the weaker ridge.
fn choose_ridge(moves: &[Move], start: &Matrix3<f64>, init: &Matrix3<f64>) -> f64 {
    const FOLDS: usize = 5;
    if moves.len() < MIN_MOVES + moves.len().div_ceil(FOLDS) {
        return 0.0;
    }
    // Held-out full turns count too: the ridge pulls toward the nominal scale that a turn
    // measures directly (on imucal's Ferraris session the moves alone chose a ridge that
    // left the turns 1.6-2.4 deg from 360).
    let score = |ridge: f64| -> Option<f64> {
        let (held, turns) =
            held_out(moves, start, ridge, FOLDS, init, SCORE_STEP_TOLERANCE).ok()?;
        Some(held.iter().chain(&turns).map(|a| a * a).sum())
    };
    // The ridges scored in parallel, then compared in order (the same choice as in turn).
    let scores: Vec<Option<f64>> = crate::par::map(RIDGES.to_vec(), score);
    let mut best = (0.0, f64::INFINITY);
    for (ridge, sq) in RIDGES.into_iter().zip(scores) {
        if let Some(sq) = sq
            && sq < best.1
        {
            best = (ridge, sq);
        }
    }
    best.0
}

/// The sd of each entry of `K = T^-1` from the covariance of `T`'s nine entries
/// (row-major): `dK = -K dT K`, to first order.
fn inverse_std(matrix: &Matrix3<f64>, cov: &DMatrix<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|a, b| {
        let grad = DVector::from_fn(9, |c, _| {
            let mut e = Matrix3::zeros();
            e[(c / 3, c % 3)] = 1.0;
            -(matrix * e * matrix)[(a, b)]
        });
        (grad.transpose() * cov * &grad)[(0, 0)].max(0.0).sqrt()
    })
}

/// A gyroscope whose fitted scale is far from its nominal one (`scale_start` converts to
/// nominal units), or whose moves stay unexplained, does not measure these moves (wrong
/// columns or unit, a placeholder column): refused rather than returned.
fn check_measures_moves(
    matrix: &Matrix3<f64>,
    scale_start: f64,
    rms_deg: f64,
) -> Result<(), Error> {
    let scales: [f64; 3] = core::array::from_fn(|a| matrix[(a, a)] * scale_start);
    let off = scales.iter().map(|s| (s - 1.0).abs()).fold(0.0, f64::max);
    if off > MAX_SCALE_OFF || rms_deg > MAX_RMS_DEG || !off.is_finite() {
        return Err(Error::Solve(SolveError::Implausible {
            reason: format!(
                "the gyroscope does not measure the moves: scale {:.3} {:.3} {:.3} times the nominal, residual {rms_deg:.2} deg rms (at most {:.0} % off the nominal and {MAX_RMS_DEG} deg rms); {}",
                scales[0],
                scales[1],
                scales[2],
                MAX_SCALE_OFF * 100.0,
                implausible_advice(&scales)
            ),
        }));
    }
    Ok(())
}

/// The terms of `K_g` the moves alone determine poorly, each with the turns that would
/// fix it: scale factors whose relative sd exceeds [`WEAK_SCALE_STD`] and cross-axis terms
/// whose sd, relative to their column's scale, exceeds [`WEAK_CROSS_STD`]. `data_std` is
/// the sd from the moves alone (`None`: the moves alone do not determine `K_g`, so every
/// term is weak), `posterior_std` the one stated (with the ridge's prior), `turned` the
/// total turn about each axis (rad).
fn weak_terms(
    matrix: &Matrix3<f64>,
    data_std: Option<&Matrix3<f64>>,
    posterior_std: &Matrix3<f64>,
    turned: &Vector3<f64>,
) -> Vec<String> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    // Relative sd of entry (a, b): against the scale of column b (rate about b).
    let rel = |sd: &Matrix3<f64>, a: usize, b: usize| sd[(a, b)] / matrix[(b, b)].abs();
    let from_moves = |a: usize, b: usize| match data_std {
        Some(sd) => format!("+-{:.1} %", 100.0 * rel(sd, a, b)),
        None => "undetermined".to_string(),
    };
    let prior_note = |a: usize, b: usize| match data_std {
        Some(sd) if sd[(a, b)] <= posterior_std[(a, b)] * 1.0001 => String::new(),
        _ => format!(
            " (+-{:.1} % stated, held by the ridge's prior)",
            100.0 * rel(posterior_std, a, b)
        ),
    };
    let is_weak = |a: usize, b: usize, limit: f64| data_std.is_none_or(|sd| rel(sd, a, b) > limit);
    let scales = (0..3).filter(|&a| is_weak(a, a, WEAK_SCALE_STD)).map(|a| {
        format!(
            "scale {axis}: {} from the moves{}, turned {:.0} deg about {axis} in all; turn about {axis}, with {axis} not vertical, between poses, or make a full turn about {axis} with {axis} vertical, back to the same pose",
            from_moves(a, a),
            prior_note(a, a),
            turned[a].to_degrees(),
            axis = AXES[a],
        )
    });
    let cross = (0..3)
        .flat_map(|a| (0..3).filter(move |&b| b != a).map(move |b| (a, b)))
        .filter(|&(a, b)| is_weak(a, b, WEAK_CROSS_STD))
        .map(|(a, b)| {
            format!(
                "cross-axis {} from {}: {} from the moves{}; turn about {}, with {} not vertical, between poses",
                AXES[a],
                AXES[b],
                from_moves(a, b),
                prior_note(a, b),
                AXES[b],
                AXES[b],
            )
        });
    scales.chain(cross).collect()
}

/// Calibrates the gyroscope from a hand-held log.
///
/// - `t`: sample times, s; `gyro`: raw gyroscope samples (sensor units), one per time;
/// - `intervals`: the still poses (the accelerometer's detection, in log order), each with
///   its level;
/// - `correct`: the accelerometer correction (raw level to specific force, any unit; only
///   its direction is used), e.g. `|a| cal.model.correct(a)`;
/// - `units_per_rad_s`: the gyroscope's nominal scale, the fit's start (1 for rad/s,
///   57.29578 for deg/s, the datasheet's LSB per rad/s for counts).
///
/// # Errors
/// [`Error::InvalidSetting`] for mismatched lengths or a scale that is not finite and > 0;
/// [`SolveError::TooFewPositions`] for fewer than [`MIN_MOVES`] moves; [`SolveError::SolverFailed`]
/// when the fit does not converge or the moves do not determine the parameters (no turns
/// about an axis); [`SolveError::Implausible`] for a fit beyond [`MAX_SCALE_OFF`] or
/// [`MAX_RMS_DEG`] (wrong columns or unit).
pub fn calibrate(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    units_per_rad_s: f64,
) -> Result<GyroCalibration, Error> {
    let (bias, bias_std, moves) = prepare(t, gyro, intervals, correct, units_per_rad_s)?;
    let scale_start = 1.0 / units_per_rad_s;
    let start = Matrix3::identity() / units_per_rad_s;
    let all: Vec<&Move> = moves.iter().collect();
    let before = residuals(&start, &all);
    let (ridge, fitted) = fit_chosen_ridge(&moves, &start)?;
    let Fitted {
        p,
        jacobian: j,
        termination,
        iterations,
        ..
    } = fitted;
    let t_inv = from_params(&p);
    let rows = data_rows(&all);
    // Two components per direction, three per full turn.
    let dof = (2 * moves.len() + rows - 3 * moves.len())
        .saturating_sub(9)
        .max(1);
    // The noise scale from the moves' residuals alone.
    let after = residuals(&t_inv, &all);
    let s2 = after.norm_squared() / dof as f64;
    let (data_info, cov) = covariance(&j.rows(0, rows), &all, &start, ridge, s2)?;
    let matrix = t_inv.try_inverse().ok_or_else(|| {
        Error::Solve(SolveError::SolverFailed {
            solver: "gyroscope",
            reason: "the fitted K_g^-1 is singular".into(),
        })
    })?;
    let matrix_std = inverse_std(&matrix, &cov);
    // Weakness is judged on the moves alone: a ridge bounds every sd by its prior's, so
    // under it a term that no move determines would look determined.
    let data_std = if ridge > 0.0 {
        data_info
            .try_inverse()
            .map(|c| inverse_std(&matrix, &(c * s2)))
    } else {
        Some(matrix_std)
    };
    let (moves_out, turned) = move_residuals(&moves, &t_inv, &before, &after);
    let rms = |v: &dyn Fn(&MoveResidual) -> f64| {
        crate::prefilter::rms(moves_out.iter().map(v)).unwrap_or(f64::NAN)
    };
    let (rms_deg, nominal_rms_deg) = (rms(&|m| m.after_deg), rms(&|m| m.before_deg));
    check_measures_moves(&matrix, scale_start, rms_deg)?;
    let weak = weak_terms(&matrix, data_std.as_ref(), &matrix_std, &turned);
    let decomposition_std = decomposition_std(&p, &cov);
    Ok(GyroCalibration {
        turns: turn_residuals(&moves, &start, &t_inv),
        weak,
        ridge,
        decomposition_std,
        bias,
        bias_std,
        matrix,
        matrix_std,
        moves: moves_out,
        rms_deg,
        nominal_rms_deg,
        turned_deg: turned.map(f64::to_degrees),
        termination,
        iterations,
    })
}

/// The information of the moves' rows `jd` (the Jacobian of their residuals), and the
/// stated covariance of the nine parameters of `K_g^-1` (residual variance `s2`).
///
/// The stated covariance is the posterior's under the ridge's prior, that prior no
/// narrower than RIDGE_SD_FLOOR per relative term. The ridge's own width is s /
/// sqrt(ridge), `s` the residual per direction component: chosen for predicting these
/// moves, it can be far tighter than anything known about the sensor (0.1 % in a
/// low-noise simulation whose moves barely turn about x, where the x scale is 1 %
/// off: stated +-0.13 %, 7.5 sd from the truth). The estimate keeps the ridge.
fn covariance(
    jd: &nalgebra::DMatrixView<f64>,
    all: &[&Move],
    start: &Matrix3<f64>,
    ridge: f64,
    s2: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), Error> {
    let data_info = jd.transpose() * jd;
    let unit2 = start[(0, 0)].powi(2).max(1e-300);
    let prior_info = ridge.min(s2 / RIDGE_SD_FLOOR.powi(2)) / unit2;
    let cov = (&data_info + DMatrix::from_diagonal(&(ridge_mask(all) * prior_info)))
        .try_inverse()
        .ok_or_else(|| {
            Error::Solve(SolveError::SolverFailed {
                solver: "gyroscope",
                reason: "the moves do not determine K_g (turn about every axis between poses)"
                    .into(),
            })
        })?
        * s2;
    Ok((data_info, cov))
}

/// Each move's residual angle (deg) with the nominal scale (`before`) and the fit
/// (`after`: residuals of `t_inv`, three rows per move first), and the turn about each
/// axis summed over the moves, rad.
fn move_residuals(
    moves: &[Move],
    t_inv: &Matrix3<f64>,
    before: &DVector<f64>,
    after: &DVector<f64>,
) -> (Vec<MoveResidual>, Vector3<f64>) {
    let mut turned = Vector3::zeros();
    let out = moves
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let q = integrate(t_inv, m);
            turned += q.scaled_axis().abs();
            let res = |r: &DVector<f64>| {
                let d: Vector3<f64> = r.fixed_rows::<3>(3 * k).into_owned();
                angle_deg(&(m.u1 + d), &m.u1)
            };
            MoveResidual {
                from: m.from,
                angle_deg: q.angle().to_degrees(),
                before_deg: res(before),
                after_deg: res(after),
            }
        })
        .collect();
    (out, turned)
}
