use crate::SolveError;
use nalgebra::Vector3;

use crate::{
    Error, PositionTable,
    prefilter::{Prefilter, validate_samples},
};

/// One static position reduced to a level: what solvers see.
///
/// All vectors are per axis (x, y, z) in **sensor units**. Serialises with serde (vectors
/// as `[x, y, z]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct Level {
    /// Ideal specific force in g (sensor frame) if the position is known, `None` for a
    /// hand-placed pose or a detected still interval.
    pub reference: Option<Vector3<f64>>,
    /// Estimated output level `A`.
    pub mean: Vector3<f64>,
    /// Standard error of `mean`.
    pub std_error: Vector3<f64>,
    /// The prefilter's estimate of the per-sample noise standard deviation.
    pub spread: Vector3<f64>,
    /// Number of raw samples behind the level.
    pub count: usize,
    /// Standard error of the level along its own direction (`mean / |mean|`), sensor
    /// units, widened for the serial correlation of the samples projected on it: what the
    /// level's size is uncertain by. Where the samples scatter across that direction more
    /// than along it (a hand whose grip turns the sensor by tenths of a degree leaves the
    /// norm alone), it is smaller than the per-axis errors propagated onto the norm, which
    /// treat the axes as independent. `None` when the prefilter does not give it (the
    /// per-axis errors then stand in); [`Mean`](crate::prefilter::Mean) does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub along_std_error: Option<f64>,
}

impl Level {
    /// The level of two pieces of one pose (`self` then `other`, same sensor units): the
    /// count-weighted mean, its standard error from the pieces' own (each piece's serial
    /// correlation kept), and the per-sample spread pooled with the pieces' difference.
    /// The reference is `self`'s.
    #[must_use]
    pub fn pooled(&self, other: &Level) -> Level {
        let (na, nb) = (self.count as f64, other.count as f64);
        let n = na + nb;
        if n == 0.0 {
            return self.clone();
        }
        let mean = (self.mean * na + other.mean * nb) / n;
        let std_error = (self.std_error.component_mul(&self.std_error) * (na * na)
            + other.std_error.component_mul(&other.std_error) * (nb * nb))
            .map(|v| v.sqrt() / n);
        let d = self.mean - other.mean;
        let spread = ((self.spread.component_mul(&self.spread) * (na - 1.0).max(0.0)
            + other.spread.component_mul(&other.spread) * (nb - 1.0).max(0.0)
            + d.component_mul(&d) * (na * nb / n))
            / (n - 1.0).max(1.0))
        .map(f64::sqrt);
        // Both pieces lie along one direction (they are one pose), so their errors along it
        // pool as the per-axis ones do.
        let along_std_error = match (self.along_std_error, other.along_std_error) {
            (Some(a), Some(b)) => Some(((a * na).powi(2) + (b * nb).powi(2)).sqrt() / n),
            _ => None,
        };
        Level {
            reference: self.reference,
            mean,
            std_error,
            spread,
            count: self.count + other.count,
            along_std_error,
        }
    }

    /// Standard deviation of the level's calibrated norm, for the norm's gradient `grad`
    /// with respect to the reading (per sensor unit): the error along the level's own
    /// direction where the prefilter gives it, else the per-axis errors propagated as
    /// independent, whichever is smaller. The two agree where the samples scatter alike
    /// in every direction; a hand's wander scatters them across the direction, which the
    /// norm does not see and the per-axis errors do (16 simulated poses held with 0.3 deg
    /// rms of wander: held-out z 0.11-0.20 with the per-axis errors). The one rule for the
    /// orientation-free fit's weights and cross-validation's held-out poses.
    pub(crate) fn norm_std_error(&self, grad: &Vector3<f64>) -> f64 {
        let per_axis = grad.component_mul(&self.std_error).norm();
        self.along_std_error
            .map_or(per_axis, |along| (grad.norm() * along).min(per_axis))
    }

    /// A level with a known reference, from a mean and its standard error, for callers
    /// who have their own averages. `spread` is set to `std_error * sqrt(count)`.
    pub fn from_mean(
        reference: Option<Vector3<f64>>,
        mean: Vector3<f64>,
        std_error: Vector3<f64>,
        count: usize,
    ) -> Self {
        Self {
            reference,
            mean,
            std_error,
            spread: std_error * (count as f64).sqrt(),
            count,
            along_std_error: None,
        }
    }
}

/// Reduces each position's raw samples to a [`Level`] with `prefilter`, positions in
/// parallel (rayon). `samples` may be owned series (`Vec<Vec<_>>`) or borrowed slices of
/// a log (`&[&log.samples[a..b]]`), so no copy is needed. With a table, `samples[p]` must belong to table position `p` and the
/// levels carry its reference force.
///
/// **Quantised, noise-free positions.** When a position's samples take at most two
/// distinct values on an axis, the noise does not dither the quantiser well: the mean is
/// only known to a fraction of the quantisation step `q`, whatever the number of
/// samples. That axis' spread and standard error are then floored at the rms rounding
/// error of a mean under the session's noise (the spread becomes `std_error *
/// sqrt(count)`, as in [`Level::from_mean`]): `q / sqrt(12)` (a uniform error over one
/// step) when no position's readings scatter, 0.21 q at noise 0.1 q and 0.06 q at 0.26
/// q, the noise estimated from all positions' scatter. So a position whose samples are
/// all identical does not become a near-zero standard deviation and an absurd
/// chi-square, and a flickering one is not stated 5x too uncertain. `q` is the gap between the two values,
/// else the smallest gap between distinct values within any position of the session,
/// else the last decimal digit the values carry (1 for integer counts).
///
/// # Errors
/// [`SolveError::MissingPosition`] when `samples` has fewer positions than the table,
/// [`SolveError::ExtraPositions`] when it has more, [`SolveError::EmptyPosition`], [`SolveError::NonFinite`] (1-based position and sample), and the
/// prefilter's own errors.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::{levels, prefilter::Mean};
/// let samples = vec![vec![Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 1.2)]];
/// let lv = levels(&Mean, &samples, None)?;
/// assert!((lv[0].mean.z - 1.1).abs() < 1e-12);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn levels<P: Prefilter + ?Sized, S: AsRef<[Vector3<f64>]> + Sync>(
    prefilter: &P,
    samples: &[S],
    table: Option<&PositionTable>,
) -> Result<Vec<Level>, Error> {
    levels_with_progress(prefilter, samples, table, &|_, _| {})
}

/// [`levels`], calling `progress(done, total)` each time a position's level is ready (from
/// the worker threads, in completion order), so that a program can show progress of a
/// long prefilter (the RPF at 1e6 particles takes minutes).
///
/// # Errors
/// As [`levels`].
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use std::sync::atomic::{AtomicUsize, Ordering};
/// use twelve_pos::{levels_with_progress, prefilter::Mean};
/// let samples = vec![vec![Vector3::z(); 10]; 3];
/// let calls = AtomicUsize::new(0);
/// levels_with_progress(&Mean, &samples, None, &|_, total| {
///     assert_eq!(total, 3);
///     calls.fetch_add(1, Ordering::Relaxed);
/// })?;
/// assert_eq!(calls.into_inner(), 3);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn levels_with_progress<P: Prefilter + ?Sized, S: AsRef<[Vector3<f64>]> + Sync>(
    prefilter: &P,
    samples: &[S],
    table: Option<&PositionTable>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Level>, Error> {
    if let Some(t) = table {
        if samples.len() > t.len() {
            return Err(Error::Solve(SolveError::ExtraPositions {
                given: samples.len(),
                expected: t.len(),
            }));
        }
        if samples.len() < t.len() {
            return Err(Error::Solve(SolveError::MissingPosition {
                position: samples.len() + 1,
                expected: t.len(),
            }));
        }
    }
    for (p, s) in samples.iter().enumerate() {
        validate_samples(p, s.as_ref())?;
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut out: Vec<Level> = crate::par::map(samples.iter().enumerate().collect(), |(p, s)| {
        let mut level = prefilter.estimate(p as u64, s.as_ref())?;
        level.reference = table.map(|t| t.forces()[p]);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(k, samples.len());
        Ok(level)
    })
    .into_iter()
    .collect::<Result<_, Error>>()?;
    floor_quantised(samples, &mut out);
    Ok(out)
}

/// The two distinct values of an axis in a series, or one, or `None` for three or more.
fn few_values(series: &[Vector3<f64>], axis: usize) -> Option<(f64, Option<f64>)> {
    let first = series.first()?[axis];
    let mut second = None;
    for a in series {
        let v = a[axis];
        if v == first {
            continue;
        }
        match second {
            None => second = Some(v),
            Some(s) if s == v => {}
            Some(_) => return None,
        }
    }
    Some((first, second))
}

/// Applies the quantisation floor described on [`levels`].
fn floor_quantised<S: AsRef<[Vector3<f64>]>>(samples: &[S], levels: &mut [Level]) {
    // Each position's sample variances, for the noise estimate: computed once, for the
    // first axis that needs them.
    let variances = std::cell::OnceCell::new();
    // The floor of each level on each axis, for its error along its direction below.
    let mut floors = vec![Vector3::<f64>::zeros(); levels.len()];
    for axis in 0..3 {
        let few: Vec<Option<(f64, Option<f64>)>> = samples
            .iter()
            .map(|series| few_values(series.as_ref(), axis))
            .collect();
        // An axis where no position reads two values or fewer is dithered by its noise
        // (above about 0.4 q, where a mean's rounding error is under 0.01 q): no floor.
        if few.iter().all(Option::is_none) {
            continue;
        }
        let step = session_step(samples, axis);
        let variances = variances.get_or_init(|| {
            samples
                .iter()
                .map(AsRef::as_ref)
                .filter(|s| s.len() >= 2)
                .map(|s| crate::prefilter::mean_and_std(s).1.map(|sd| sd * sd))
                .collect::<Vec<_>>()
        });
        let sigma = dither_sd(variances, axis, step);
        // Up to 2000 terms each: computed once for the session's step, which most
        // positions share.
        let at_step = rounding_error_rms(step, sigma);
        for ((few, level), floors) in few.iter().zip(levels.iter_mut()).zip(&mut floors) {
            // Every position of the axis: one that reads three values under this noise
            // has the same rounding error in its mean (its scatter does not show it).
            let q = match few {
                Some((first, Some(second))) => (second - first).abs(),
                _ => step,
            };
            // The error does not average down: the standard error is the floor itself, and
            // the spread the per-sample figure that gives it (as in `Level::from_mean`),
            // so that count-weighted solvers see the same uncertainty.
            let floor = if q == step {
                at_step
            } else {
                rounding_error_rms(q, sigma)
            };
            floors[axis] = floor;
            if level.std_error[axis] < floor {
                level.std_error[axis] = floor;
                level.spread[axis] = floor * (level.count as f64).sqrt();
            }
        }
    }
    // The error along the level's direction (from the scatter, which does not show the
    // rounding either) is floored alike: at the axes' floors projected on the direction,
    // the axes rounding independently. Without it the fit, which takes the smaller of
    // that error and the per-axis ones, stepped round the floor (simulated 3.9 mg steps
    // with 1 mg noise, 20 poses, five seeds: held-out z 0.77-1.12, and 0.88-1.15 with it).
    for (level, f) in levels.iter_mut().zip(&floors) {
        let size = level.mean.norm();
        if *f != Vector3::zeros() && size > 0.0 && size.is_finite() {
            let along_floor = (level.mean / size).component_mul(f).norm();
            level.along_std_error = level.along_std_error.map(|a| a.max(along_floor));
        }
    }
}

/// The rms error (over where the true value lies within a step) of the mean of many
/// samples rounded to step `q` after Gaussian noise of standard deviation `sigma` (same
/// unit): `q / sqrt(12)` without noise, falling fast once the noise dithers the
/// quantiser. The mean's bias at true value `x` is the Fourier series `sum_k (-1)^(k+1)
/// q / (pi k) exp(-2 pi^2 k^2 sigma^2 / q^2) sin(2 pi k x / q)`, so its mean square over
/// `x` is `q^2 sum_k exp(-4 pi^2 k^2 sigma^2 / q^2) / (2 pi^2 k^2)`.
///
/// # References
/// B. Widrow, I. Kollar, "Quantization Noise" (Cambridge, 2008), ch. 4-5.
fn rounding_error_rms(q: f64, sigma: f64) -> f64 {
    let r = sigma / q;
    if !(r.is_finite() && r > 1e-4) {
        return q / 12f64.sqrt();
    }
    let a = 4.0 * std::f64::consts::PI.powi(2) * r * r;
    let mut sum = 0.0;
    for k in 1..=2000u32 {
        let k2 = f64::from(k * k);
        let term = (-a * k2).exp() / k2;
        sum += term;
        if term < 1e-15 * sum {
            break;
        }
    }
    q * (sum / (2.0 * std::f64::consts::PI.powi(2))).sqrt()
}

/// The noise standard deviation before rounding to step `q` on one axis of a session:
/// the root of `sigma^2 + q^2 / 12 - rounding_error_rms(q, sigma)^2 = mean s_p^2`, with
/// `s_p^2` each position's sample variance (`variances`, positions of 2 samples or more). Over positions whose true values fall
/// anywhere within a step, the rounding error is uniform and independent of the noise
/// (so the readings' variance about the truth is `sigma^2 + q^2 / 12`, Sheppard), and a
/// position's variance about its own mean lacks its mean's bias. All positions count,
/// not only those with two values: those are the ones whose truth lies near a step's
/// edge, and on them alone sigma came out 1.4x too large at `sigma = q / 4` (simulated).
/// Measured on 12 simulated positions: sigma within 0.03-0.04 q at 0.1-0.26 q.
fn dither_sd(variances: &[Vector3<f64>], axis: usize, q: f64) -> f64 {
    if variances.is_empty() || !(q.is_finite() && q > 0.0) {
        return 0.0;
    }
    let target = variances.iter().map(|v| v[axis]).sum::<f64>() / variances.len() as f64;
    if !(target.is_finite() && target > 0.0) {
        return 0.0;
    }
    let g = |sigma: f64| sigma * sigma + q * q / 12.0 - rounding_error_rms(q, sigma).powi(2);
    let (mut lo, mut hi) = (0.0, target.sqrt() + q);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The quantisation step of an axis over a session: the smallest gap between distinct
/// values within one position, else the last decimal digit the values carry.
fn session_step<S: AsRef<[Vector3<f64>]>>(samples: &[S], axis: usize) -> f64 {
    let mut best = f64::INFINITY;
    let mut buf = Vec::new();
    for series in samples {
        buf.clear();
        buf.extend(series.as_ref().iter().map(|a| a[axis]));
        buf.sort_by(f64::total_cmp);
        for w in buf.windows(2) {
            let gap = w[1] - w[0];
            if gap > 0.0 {
                best = best.min(gap);
            }
        }
    }
    if best.is_finite() {
        return best;
    }
    decimal_step(samples.iter().flat_map(|s| s.as_ref()).map(|a| a[axis]))
}

/// The coarsest power of ten (at most 1) of which every value is a multiple, to a
/// relative 1e-9: 1 for integer counts, 1e-6 for values written with six decimals.
fn decimal_step(values: impl Iterator<Item = f64> + Clone) -> f64 {
    (0..=15)
        .map(|k| 10f64.powi(-k))
        .find(|&q| {
            values.clone().all(|v| {
                let m = v / q;
                (m - m.round()).abs() <= 1e-9 * m.abs().max(1.0)
            })
        })
        .unwrap_or(f64::EPSILON)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prefilter::Mean;

    /// A pose read as one value per axis (noise-free, quantised at 1 count) has a zero
    /// scatter in every direction; its error along its direction is floored like the
    /// per-axis ones, at the axes' floors (q / sqrt(12) each, no noise to dither them)
    /// projected on the direction, so that the fit's smaller-of-the-two rule does not
    /// step round the floor.
    #[test]
    fn a_quantised_level_is_floored_along_its_direction_too() {
        let pose = vec![Vector3::new(3.0, 4.0, 0.0); 200];
        let lv = levels(&Mean, &[pose], None).unwrap().remove(0);
        let floor = 1.0 / 12f64.sqrt();
        assert!((lv.std_error.x - floor).abs() < 1e-12, "{:?}", lv.std_error);
        let along = lv.along_std_error.expect("the mean gives it");
        // u = (0.6, 0.8, 0): |u o floors| = floor.
        assert!((along - floor).abs() < 1e-12, "along {along}");
    }
}
