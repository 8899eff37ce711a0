//! A gyroscope on a turntable: a rate table or a record player turning at known speeds,
//! the sensor placed on it in many orientations. No accelerometer is needed.
//!
//! **Model.** `G = b_g + K_g w` as in [the module](super) (`G` raw units, `w` rad/s).
//! On a table turning at `W` rad/s the rate's magnitude is `W` whatever the sensor's
//! orientation, so each constant-rate segment gives `|K_g^-1 (G_i - b_g)| = W_i`: the
//! gyroscope's orientation-free fit, the accelerometer's `|f| = 1 g` with the table's speed
//! in place of gravity. `K_g^-1` is lower triangular (nine parameters with the bias): the
//! gyroscope's frame against anything else (the accelerometer, the case) is not in the
//! data, so the fit fixes the gauge as [`OrientationFree`](crate::solver::OrientationFree)
//! does (x along the gyroscope's x axis, y in its x-y plane).
//!
//! **Segments.** The still detector ([`Detector`]) run on the gyroscope finds the stretches
//! where the rate is constant; those whose magnitude is below a fifth of the slowest speed
//! are rest (the bias, when there is any: their `K_g^-1 (G - b_g) = 0` are residuals too),
//! the others are assigned the nearest speed given (within 25 %, else left out and
//! counted). Each residual is weighted by its segment's noise; the covariance is widened
//! by the reduced chi-square (a record player's speed wanders by 0.1-1 %, more than the
//! noise).
//!
//! **Held out.** With two or more speeds, each speed's segments are predicted by a fit to
//! the others: the check a user wants (does it hold at a speed it was not fitted at?).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::{Error, Level, Log, SolveError, detect::Detector, detect::StillInterval};

/// A segment's magnitude below this share of the slowest speed is rest (0.2).
pub const REST_SHARE: f64 = 0.2;

/// Largest relative distance of a segment's nominal rate from a speed for it to be that
/// speed (0.25).
pub const SPEED_TOLERANCE: f64 = 0.25;

/// One constant-rate segment after the fit.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct TurntableSegment {
    /// The detected interval (samples, times, mean raw rate).
    pub interval: StillInterval,
    /// The table's speed it was assigned, rad/s (`0` for rest).
    pub table_rad_s: f64,
    /// `|K_g^-1 (G - b_g)|` of its mean with the fit, rad/s.
    pub fitted_rad_s: f64,
    /// The same with the nominal scale and the rest bias (or none), rad/s.
    pub raw_rad_s: f64,
}

/// Each speed predicted by a fit to the others.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HeldOutSpeed {
    /// The speed held out, rad/s.
    pub table_rad_s: f64,
    /// Rms relative error of its segments' magnitudes under the fit to the other speeds.
    pub rms_rel: f64,
    /// The same with the nominal scale (and the rest bias): the uncalibrated error.
    pub raw_rms_rel: f64,
}

/// A gyroscope calibrated on a turntable.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct TurntableCalibration {
    /// `b_g`, raw units.
    pub bias: Vector3<f64>,
    /// Its standard deviation.
    pub bias_std: Vector3<f64>,
    /// `K_g` (raw units per rad/s), the inverse of a lower-triangular `K_g^-1`: in the
    /// gyroscope's own frame (see the module doc).
    pub matrix: Matrix3<f64>,
    /// Standard deviation of each entry of `matrix`.
    pub matrix_std: Matrix3<f64>,
    /// The segments used, rest first where any.
    pub segments: Vec<TurntableSegment>,
    /// Segments found at no speed given (neither rest nor within [`SPEED_TOLERANCE`]).
    pub unassigned: usize,
    /// Rms relative error of the spinning segments' magnitudes after the fit.
    pub rms_rel: f64,
    /// The same with the nominal scale.
    pub raw_rms_rel: f64,
    /// Reduced chi-square of the fit.
    pub chi2_reduced: f64,
    /// Each speed held out (two or more speeds).
    pub held_out: Vec<HeldOutSpeed>,
    /// What this session cannot determine, each with what to record.
    pub limits: Vec<String>,
}

/// Calibrates a gyroscope from a log on a turntable turning at `speeds_rad_s` (one or
/// more, rad/s), `gyro` raw samples at times `t` (s), nominal scale `units_per_rad_s`.
///
/// # Errors
/// [`Error::InvalidSetting`] for no speed or one not finite and > 0, mismatched lengths;
/// the detector's errors; [`SolveError::TooFewPositions`] for fewer than 9 spinning segments
/// (orientations); [`SolveError::SolverFailed`] when the fit does not converge or the
/// orientations do not determine `K_g`.
pub fn calibrate_turntable(
    t: &[f64],
    gyro: &[Vector3<f64>],
    speeds_rad_s: &[f64],
    units_per_rad_s: f64,
) -> Result<TurntableCalibration, Error> {
    crate::setting::positive("units_per_rad_s", units_per_rad_s)?;
    if speeds_rad_s.is_empty() {
        return Err(Error::InvalidSetting {
            name: "speeds_rad_s",
            value: 0.0,
            reason: "give the table's speed (one or more)".into(),
        });
    }
    for &w in speeds_rad_s {
        crate::setting::positive("speeds_rad_s", w)?;
    }
    let (segments, unassigned, b0) = assign_segments(t, gyro, speeds_rad_s, units_per_rad_s)?;
    let start = start_params(units_per_rad_s, b0);
    let (p, chi2, info) = fit(&segments, &start)?;
    let (m, b) = unpack(&p);
    let matrix = m.try_inverse().ok_or_else(|| {
        Error::Solve(SolveError::SolverFailed {
            solver: "turntable",
            reason: "the fitted K_g^-1 is singular".into(),
        })
    })?;
    let cov = info
        .try_inverse()
        .ok_or_else(|| Error::Solve(SolveError::SolverFailed {
            solver: "turntable",
            reason: "the orientations do not determine K_g: place the sensor in more varied orientations (each axis up, down and tilted)".into(),
        }))?
        * chi2.max(1.0);
    let (bias_std, matrix_std) = propagate(&p, &cov);
    let start_m = Matrix3::identity() / units_per_rad_s;
    let b_raw = b0.unwrap_or_default();
    let out: Vec<TurntableSegment> = segments
        .iter()
        .map(|(iv, w)| TurntableSegment {
            interval: iv.clone(),
            table_rad_s: *w,
            fitted_rad_s: (m * (iv.level.mean - b)).norm(),
            raw_rad_s: (start_m * (iv.level.mean - b_raw)).norm(),
        })
        .collect();
    let rel = |f: &dyn Fn(&TurntableSegment) -> f64| {
        crate::prefilter::rms(
            out.iter()
                .filter(|s| s.table_rad_s > 0.0)
                .map(|s| f(s) / s.table_rad_s - 1.0),
        )
        .unwrap_or(f64::NAN)
    };
    let (rms_rel, raw_rms_rel) = (rel(&|s| s.fitted_rad_s), rel(&|s| s.raw_rad_s));
    let held_out = held_out_speeds(&segments, speeds_rad_s, &start, &start_m, b_raw);
    let limits = stated_limits(speeds_rad_s, &segments);
    Ok(TurntableCalibration {
        bias: b,
        bias_std,
        matrix,
        matrix_std,
        segments: out,
        unassigned,
        rms_rel,
        raw_rms_rel,
        chi2_reduced: chi2,
        held_out,
        limits,
    })
}

/// Segments to fit: each rest segment (speed 0) and each spinning one assigned to the
/// speed (rad/s) its nominal rate is within [`SPEED_TOLERANCE`] of; the number left
/// unassigned and the rest bias (raw units).
///
/// # Errors
/// The detector's; too few spinning segments (fewer than 9, or unassigned ones).
#[allow(clippy::type_complexity)]
fn assign_segments(
    t: &[f64],
    gyro: &[Vector3<f64>],
    speeds_rad_s: &[f64],
    units_per_rad_s: f64,
) -> Result<(Vec<(StillInterval, f64)>, usize, Option<Vector3<f64>>), Error> {
    let log = Log {
        t: t.to_vec(),
        samples: gyro.to_vec(),
    };
    let found = Detector::default().detect(&log)?;
    let slowest = speeds_rad_s.iter().copied().fold(f64::INFINITY, f64::min);
    let nominal = |iv: &StillInterval| iv.level.mean.norm() / units_per_rad_s;
    let (rest, spinning): (Vec<StillInterval>, Vec<StillInterval>) = found
        .into_iter()
        .partition(|iv| nominal(iv) < REST_SHARE * slowest);
    let b0 = rest_bias(&rest);
    let mut segments: Vec<(StillInterval, f64)> = rest.into_iter().map(|iv| (iv, 0.0)).collect();
    let mut unassigned = 0;
    for iv in spinning {
        let raw = (iv.level.mean - b0.unwrap_or_default()).norm() / units_per_rad_s;
        match speeds_rad_s
            .iter()
            .copied()
            .min_by(|a, b| (raw / a - 1.0).abs().total_cmp(&(raw / b - 1.0).abs()))
            .filter(|w| (raw / w - 1.0).abs() <= SPEED_TOLERANCE)
        {
            Some(w) => segments.push((iv, w)),
            None => unassigned += 1,
        }
    }
    let spins = segments.iter().filter(|(_, w)| *w > 0.0).count();
    if spins < 9 && unassigned > 0 {
        return Err(Error::Solve(SolveError::Implausible {
            reason: format!(
                "{unassigned} constant-rate segments turn at none of the speeds given (within {:.0} %), {spins} at one: check the speeds (rpm) and the gyroscope's unit",
                SPEED_TOLERANCE * 100.0
            ),
        }));
    }
    if spins < 9 {
        return Err(Error::Solve(SolveError::TooFewPositions {
            solver: "turntable",
            needed: 9,
            got: spins,
            advice: "place the sensor on the turning table in 9 or more orientations (better 15+, each axis up and down and tilted between), holding each for a second or more",
        }));
    }
    Ok((segments, unassigned, b0))
}

/// What the session cannot tell, in words.
fn stated_limits(speeds_rad_s: &[f64], segments: &[(StillInterval, f64)]) -> Vec<String> {
    let mut limits = vec![
    "a turntable gives the gyroscope's scale factors and non-orthogonality, not its frame: the rotation from the accelerometer (or the case) to the gyroscope is not in the data; calibrate it from a hand-held log with both if needed".to_string(),
];
    if speeds_rad_s.len() < 2 {
        limits.push("one speed: a scale error that grows with rate (nonlinearity) cannot be seen; record a second speed to check the fit held out".into());
    }
    if segments.iter().all(|(_, w)| *w > 0.0) {
        limits.push("no rest segment: the bias is fitted from the spinning orientations alone; hold the sensor still for a few seconds, off the table or with it stopped, for a direct bias".into());
    }
    limits
}

/// The sample-weighted mean of the rest segments, `None` without any.
fn rest_bias(rest: &[StillInterval]) -> Option<Vector3<f64>> {
    let n: usize = rest.iter().map(|iv| iv.level.count).sum();
    (n > 0).then(|| {
        rest.iter()
            .map(|iv| iv.level.mean * iv.level.count as f64)
            .sum::<Vector3<f64>>()
            / n as f64
    })
}

/// `p = (b, L)`: the bias and the six lower-triangular entries of `K_g^-1` (row-major:
/// `l00, l10, l11, l20, l21, l22`).
fn start_params(units_per_rad_s: f64, b0: Option<Vector3<f64>>) -> DVector<f64> {
    let b = b0.unwrap_or_default();
    let s = 1.0 / units_per_rad_s;
    DVector::from_vec(vec![b.x, b.y, b.z, s, 0.0, s, 0.0, 0.0, s])
}

fn unpack(p: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let m = Matrix3::new(p[3], 0.0, 0.0, p[4], p[5], 0.0, p[6], p[7], p[8]);
    (m, Vector3::new(p[0], p[1], p[2]))
}

/// Weighted residuals: per spinning segment `(|M (G - b)| - W) / sd`, per rest segment
/// the three components of `M (G - b)` over their sds; `sd` the segment mean's noise
/// through `M`, floored at 1e-12 rad/s.
fn residuals(p: &DVector<f64>, segments: &[(StillInterval, f64)]) -> DVector<f64> {
    let (m, b) = unpack(p);
    let mut r = Vec::with_capacity(segments.len() * 3);
    for (iv, w) in segments {
        let v = m * (iv.level.mean - b);
        let se = iv.level.std_error;
        if *w > 0.0 {
            let u = v.normalize();
            let sd = (m.transpose() * u).component_mul(&se).norm().max(1e-12);
            r.push((v.norm() - w) / sd);
        } else {
            for i in 0..3 {
                let sd = m.row(i).transpose().component_mul(&se).norm().max(1e-12);
                r.push(v[i] / sd);
            }
        }
    }
    DVector::from_vec(r)
}

/// Levenberg-Marquardt from `start`, central-difference Jacobian; returns the parameters,
/// the reduced chi-square and `J^T J` there.
fn fit(
    segments: &[(StillInterval, f64)],
    start: &DVector<f64>,
) -> Result<(DVector<f64>, f64, DMatrix<f64>), Error> {
    let jac = |p: &DVector<f64>| {
        let cols: Vec<DVector<f64>> = (0..p.len())
            .map(|c| {
                let h = 1e-7 * p[c].abs().max(p.rows(3, 6).amax() * 1e-3);
                let (mut hi, mut lo) = (p.clone(), p.clone());
                hi[c] += h;
                lo[c] -= h;
                (residuals(&hi, segments) - residuals(&lo, segments)) / (2.0 * h)
            })
            .collect();
        DMatrix::from_columns(&cols)
    };
    let mut p = start.clone();
    let mut r = residuals(&p, segments);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let j = jac(&p);
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for d in 0..p.len() {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial = &p + &step;
            let r_t = residuals(&trial, segments);
            let c_t = r_t.norm_squared();
            if c_t.is_finite() && c_t <= cost {
                let small = cost - c_t <= 1e-14 * cost.max(1e-300);
                p = trial;
                r = r_t;
                cost = c_t;
                lambda = (lambda / 10.0).max(1e-15);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    if !cost.is_finite() {
        return Err(Error::Solve(SolveError::SolverFailed {
            solver: "turntable",
            reason: "the fit did not reach a finite cost".into(),
        }));
    }
    let dof = r.len().saturating_sub(p.len()).max(1);
    let j = jac(&p);
    Ok((p, cost / dof as f64, j.transpose() * j))
}

/// The sds of `b` and of `K_g = M^-1` from the covariance of `p` (first order).
fn propagate(p: &DVector<f64>, cov: &DMatrix<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let bias_std = Vector3::from_fn(|i, _| cov[(i, i)].max(0.0).sqrt());
    let k_of = |q: &DVector<f64>| {
        unpack(q)
            .0
            .try_inverse()
            .unwrap_or(Matrix3::repeat(f64::NAN))
    };
    let k = k_of(p);
    let cols: Vec<DVector<f64>> = (0..p.len())
        .map(|c| {
            if c < 3 {
                return DVector::zeros(9);
            }
            let h = 1e-7 * p.rows(3, 6).amax();
            let mut hi = p.clone();
            hi[c] += h;
            let d = (k_of(&hi) - k) / h;
            DVector::from_row_slice(d.transpose().as_slice())
        })
        .collect();
    let jac = DMatrix::from_columns(&cols);
    let var = (&jac * cov * jac.transpose()).diagonal();
    (
        bias_std,
        Matrix3::from_fn(|i, j| var[3 * i + j].max(0.0).sqrt()),
    )
}

/// Each speed predicted by a fit to the others' segments (and the rest).
fn held_out_speeds(
    segments: &[(StillInterval, f64)],
    speeds: &[f64],
    start: &DVector<f64>,
    start_m: &Matrix3<f64>,
    b_raw: Vector3<f64>,
) -> Vec<HeldOutSpeed> {
    if speeds.len() < 2 {
        return Vec::new();
    }
    speeds
        .iter()
        .filter_map(|&w| {
            let train: Vec<(StillInterval, f64)> =
                segments.iter().filter(|(_, s)| *s != w).cloned().collect();
            let test: Vec<&Level> = segments
                .iter()
                .filter(|(_, s)| *s == w)
                .map(|(iv, _)| &iv.level)
                .collect();
            if test.is_empty() || train.iter().filter(|(_, s)| *s > 0.0).count() < 9 {
                return None;
            }
            let (p, _, _) = fit(&train, start).ok()?;
            let (m, b) = unpack(&p);
            let rms = |f: &dyn Fn(&Level) -> f64| {
                crate::prefilter::rms(test.iter().map(|l| f(l) / w - 1.0)).unwrap_or(f64::NAN)
            };
            Some(HeldOutSpeed {
                table_rad_s: w,
                rms_rel: rms(&|l| (m * (l.mean - b)).norm()),
                raw_rms_rel: rms(&|l| (start_m * (l.mean - b_raw)).norm()),
            })
        })
        .collect()
}
