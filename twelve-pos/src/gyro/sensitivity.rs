//! The sensitivity of a gyroscope logged in raw counts, from the moves themselves.
//!
//! A log in counts (16.4 per deg/s on a +-2000 deg/s MPU-6050 or BMI160) needs a nominal
//! scale for the fit to start from and for its checks. The moves carry it: the gravity
//! directions before and after each move say how far the sensor turned. The fit of
//! `K_g^-1` is started from each usual full-scale step ([`COUNTS_PER_DPS_STEPS`]); the
//! one that explains the moves best gives the mean scale, snapped to the step when within
//! [`SNAP_TOLERANCE`] of it (a datasheet's sensitivity tolerance is 1-3 %).

use nalgebra::{Matrix3, Vector3};

use super::{MIN_MOVES, Move, checked_still, fit_params, from_params, prepare_moves};
use crate::{Error, SolveError, detect::StillInterval};

/// Counts per deg/s of the usual full-scale ranges of 16-bit MEMS gyroscopes: +-125,
/// +-250, +-500, +-1000, +-2000 and +-4000 deg/s (MPU-6050/9250, ICM-20948, ICM-42688,
/// BMI160/270, LSM6DS).
pub const COUNTS_PER_DPS_STEPS: [f64; 6] = [262.4, 131.0, 65.5, 32.8, 16.4, 8.2];

/// Largest relative distance of the fitted sensitivity from a step for it to be taken as
/// that step (0.06).
pub const SNAP_TOLERANCE: f64 = 0.06;

/// A raw-count gyroscope's sensitivity.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Sensitivity {
    /// The mean of the three fitted scale factors, counts per deg/s.
    pub fitted_counts_per_dps: f64,
    /// The full-scale step it was snapped to, counts per deg/s (`None`: none within
    /// [`SNAP_TOLERANCE`]).
    pub step_counts_per_dps: Option<f64>,
}

impl Sensitivity {
    /// The nominal scale to calibrate with: the step, else the fitted value, counts per
    /// deg/s.
    pub fn counts_per_dps(&self) -> f64 {
        self.step_counts_per_dps
            .unwrap_or(self.fitted_counts_per_dps)
    }

    /// The same per rad/s (what [`calibrate`](super::calibrate) takes).
    pub fn counts_per_rad_s(&self) -> f64 {
        self.counts_per_dps() * 180.0 / std::f64::consts::PI
    }

    /// The usual full scale of the step, deg/s (32768 counts over the step's sensitivity,
    /// rounded to the range's name).
    pub fn full_scale_dps(&self) -> Option<f64> {
        let step = self.step_counts_per_dps?;
        Some((32768.0 / step / 125.0).round() * 125.0)
    }
}

/// The sensitivity of the gyroscope samples `gyro` (any unit; counts expected) from the
/// moves between the still poses `intervals`; inputs as [`calibrate`](super::calibrate).
///
/// # Errors
/// As [`calibrate`](super::calibrate), and [`SolveError::SolverFailed`] when no start
/// explains the moves.
///
/// # Example
/// ```no_run
/// # fn f(t: &[f64], g: &[nalgebra::Vector3<f64>], iv: &[twelve_pos::detect::StillInterval]) -> Result<(), twelve_pos::Error> {
/// let s = twelve_pos::gyro::sensitivity(t, g, iv, |a| *a)?;
/// println!("{:.1} counts per deg/s", s.counts_per_dps());
/// # Ok(()) }
/// ```
pub fn sensitivity(
    t: &[f64],
    gyro: &[Vector3<f64>],
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) -> Result<Sensitivity, Error> {
    // Turns cannot be weighed before the scale is known: the moves alone, or with too
    // few for the fit, the turns taken as one revolution each.
    let still = checked_still(t, gyro, intervals, 1.0)?;
    let (_, _, mut moves) = prepare_moves(t, gyro, intervals, &still, correct, 1.0, false)?;
    let fitted = if moves.iter().filter(|m| !m.intra).count() >= MIN_MOVES {
        // A turn within a pose is not a move between poses.
        moves.retain(|m| !m.intra);
        from_fits(&moves)
    } else {
        from_turns(&moves)
    };
    let Some(fitted) = fitted else {
        return Err(Error::Solve(SolveError::SolverFailed {
            solver: "gyroscope",
            reason: format!(
                "no full-scale step explains the moves ({} moves{}): check the gyroscope columns, or give the sensitivity",
                moves.len(),
                if moves.len() < MIN_MOVES {
                    ", none of them a full turn about the vertical"
                } else {
                    ""
                }
            ),
        }));
    };
    let step = COUNTS_PER_DPS_STEPS
        .iter()
        .copied()
        .find(|s| (fitted / s - 1.0).abs() <= SNAP_TOLERANCE);
    Ok(Sensitivity {
        fitted_counts_per_dps: fitted,
        step_counts_per_dps: step,
    })
}

/// The mean fitted scale, counts per deg/s, of the best of the fits started from each
/// step.
fn from_fits(moves: &[Move]) -> Option<f64> {
    let per_rad = 180.0 / std::f64::consts::PI;
    let all: Vec<&Move> = moves.iter().collect();
    // The fits in parallel; the best chosen in order (ties to the first, as in turn).
    let fits: Vec<Option<(f64, f64)>> = crate::par::map(COUNTS_PER_DPS_STEPS.to_vec(), |step| {
        let start = Matrix3::identity() / (step * per_rad);
        let (p, cost) = fit_params(&all, &start, 0.0, &start).ok()?;
        let k = from_params(&p).try_inverse()?;
        let scale = (0..3).map(|a| k[(a, a)].abs()).sum::<f64>() / 3.0 / per_rad;
        (cost.is_finite() && scale.is_finite() && scale > 0.0).then_some((cost, scale))
    });
    fits.into_iter()
        .flatten()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, scale)| scale)
}

/// The median over the moves that turn about the vertical and come back to the same pose
/// (most of the rates' path along it, [`TURN_SHARE`]) of the raw angle over one
/// revolution, counts per deg/s.
fn from_turns(moves: &[Move]) -> Option<f64> {
    let mut per_turn: Vec<f64> = moves
        .iter()
        .filter(|m| super::angle_deg(&m.u0, &m.u1) <= super::turns::SAME_POSE_DEG)
        .filter_map(|m| {
            let (mut total, mut path) = (Vector3::zeros(), 0.0);
            for k in 1..m.t.len() {
                let step = (m.g[k - 1] + m.g[k]) * 0.5 * (m.t[k] - m.t[k - 1]);
                total += step;
                path += step.norm();
            }
            let along = total.dot(&m.u0).abs();
            (path > 0.0 && along / path >= TURN_SHARE).then_some(along / 360.0)
        })
        .collect();
    (!per_turn.is_empty()).then(|| crate::prefilter::median_in_place(&mut per_turn))
}

/// Share of a move's integrated rate path that must lie along the vertical for it to be
/// taken as a turn about it when the scale is not known (0.8).
pub const TURN_SHARE: f64 = 0.8;
