//! Prefilters turn one position's raw samples into a [`Level`]: the output level with its
//! standard error (paper Section 4: the RPF denoises each position before the solve).
//!
//! All quantities are in sensor units, per axis.

mod rpf;

pub use self::rpf::{AxisFit, DEFAULT_NU, KernelKind, Likelihood, ResamplerKind, RpfPrefilter};

use nalgebra::{Matrix3, Vector3};

use crate::{Error, Level, SolveError};

/// Reduces one series of static samples to a level.
///
/// `key` identifies the series (the 0-based position index when called through
/// [`levels`](crate::levels)); a randomised prefilter derives its per-series seed from it so
/// that results do not depend on thread count or order. The built-in prefilters reject
/// empty or non-finite input with [`SolveError::EmptyPosition`] / [`SolveError::NonFinite`] (position
/// `key + 1`).
pub trait Prefilter: Sync {
    /// Short name for reports (`"mean"`, `"median"`, `"rpf"`).
    fn name(&self) -> &'static str;

    /// Estimates the level of `samples` (sensor units). The returned level's `reference`
    /// is `None`; the caller attaches it.
    ///
    /// # Errors
    /// Implementation-specific (for example a particle filter's degeneracy).
    fn estimate(&self, key: u64, samples: &[Vector3<f64>]) -> Result<Level, Error>;
}

/// The sample mean: the minimum-variance unbiased level for white Gaussian noise.
///
/// Standard error `s / sqrt(n)` with `s` the sample standard deviation (0 for one sample),
/// widened by [`serial_factor`] when the samples are serially correlated (a trembling
/// hand, a sensor's low-pass filter).
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::prefilter::{Mean, Prefilter};
/// let lv = Mean.estimate(0, &[Vector3::repeat(1.0), Vector3::repeat(3.0)])?;
/// assert_eq!(lv.mean, Vector3::repeat(2.0));
/// assert!((lv.std_error.x - 1.0).abs() < 1e-12);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mean;

/// A borrowed prefilter is one (so a `&dyn Prefilter` can be handed to what takes
/// `impl Prefilter`, such as [`LogCalibration`](crate::session::LogCalibration)).
impl<P: Prefilter + ?Sized> Prefilter for &P {
    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn estimate(&self, key: u64, samples: &[Vector3<f64>]) -> Result<Level, Error> {
        (**self).estimate(key, samples)
    }
}

impl Prefilter for Mean {
    fn name(&self) -> &'static str {
        "mean"
    }

    fn estimate(&self, key: u64, samples: &[Vector3<f64>]) -> Result<Level, Error> {
        validate_samples(key as usize, samples)?;
        let mut acc = LevelAccumulator::default();
        samples.iter().for_each(|a| acc.push(a));
        Ok(acc.level())
    }
}

/// A lag-1 autocorrelation below `SERIAL_CUT_SIGMA / sqrt(n)` is taken as white noise:
/// under white noise the estimate is about normal with sd `1 / sqrt(n)`, so 3 sigma leaves
/// a white axis alone in all but 0.13 % of cases, and what it can miss costs at most
/// `sqrt((1 + 3/sqrt(n)) / (1 - 3/sqrt(n)))` (1.14x at 500 samples).
pub const SERIAL_CUT_SIGMA: f64 = 3.0;

/// The largest lag-1 autocorrelation used (a factor of at most `sqrt(39)`, 6.2x): beyond
/// it the pose is a drift, not noise, and the detector's drift test is the judge.
pub const MAX_LAG1: f64 = 0.95;

/// Per axis, the factor by which serial correlation widens the standard error of a pose's
/// level, `sqrt((1 + r) / (1 - r))` with `r` the lag-1 autocorrelation of the samples: the
/// long-run variance of a first-order autoregressive process over its variance.
///
/// Why: a pose's samples are not independent when a hand trembles or the sensor filters
/// (tremor low-passed at 10 Hz and sampled at 100 Hz has `r` about 0.5: the plain `s /
/// sqrt(n)` is then 1.7x too small, and a fit weighted by it states errors that held-out
/// poses exceed). The first-order model is exact for a one-pole low-pass, conservative for
/// an oscillating tremor (which averages out faster) and blind to a drift slower than the
/// pose (the detector's drift test). `r` at or below `SERIAL_CUT_SIGMA / sqrt(n)` counts as
/// 0 (white noise is left alone), and so does a negative `r` (anti-correlated samples are
/// not trusted to narrow the error); it is capped at [`MAX_LAG1`].
///
/// Measured: on `make_log --style tremor` (1e-4 g noise, 2 mg tremor, `r` about 0.52) the
/// factor is 1.7-1.8, and the held-out z of `accel-cal log ... --cross-validate` went from
/// 1.18, 1.96, 2.32 to 0.81, 1.12, 1.64 (seeds 1-3); on the five MPU-9150 sessions (median
/// `r` 0.03) most axes keep factor 1 and the held-out error is unchanged to 2 %.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::prefilter::serial_factor;
/// // Alternating samples are anti-correlated: no widening.
/// let alt: Vec<_> = (0..100).map(|k| Vector3::repeat((k % 2) as f64)).collect();
/// assert_eq!(serial_factor(&alt), Vector3::repeat(1.0));
/// // A slow ramp up and down is strongly correlated: widened.
/// let slow: Vec<_> = (0..100).map(|k| Vector3::repeat((k as f64 / 10.0).sin())).collect();
/// assert!(serial_factor(&slow).x > 2.0);
/// ```
pub fn serial_factor(samples: &[Vector3<f64>]) -> Vector3<f64> {
    let mut acc = LevelAccumulator::default();
    samples.iter().for_each(|a| acc.push(a));
    acc.serial_factor()
}

/// The lag-1 autocorrelation from the variance `c0` and lag-1 autocovariance `c1` (0 for
/// a constant series).
fn lag1_ratio(c0: f64, c1: f64) -> f64 {
    if c0 > 0.0 {
        (c1 / c0).clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

/// [`serial_factor`]'s rule for one series of `count` samples with lag-1
/// autocorrelation `r`: `sqrt((1 + r) / (1 - r))`, with `r` at or below
/// `SERIAL_CUT_SIGMA / sqrt(count)` taken as 0 and capped at [`MAX_LAG1`].
fn widening(r: f64, count: usize) -> f64 {
    let cut = SERIAL_CUT_SIGMA / (count.max(1) as f64).sqrt();
    let r = if r > cut { r.min(MAX_LAG1) } else { 0.0 };
    ((1.0 + r) / (1.0 - r)).sqrt()
}

/// Per-axis mean and sample standard deviation in one pass of sums about the first
/// sample (so that a large raw offset such as 32768 counts loses no precision), exactly
/// what [`LevelAccumulator`] computes sample by sample: the same level whether the samples
/// are all at hand or streamed in (the live session).
pub(crate) fn mean_and_std(samples: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let mut acc = LevelAccumulator::default();
    samples.iter().for_each(|a| acc.push(a));
    acc.mean_and_std()
}

/// Streaming sums of one series for the [`Mean`] level: first sample `c`, `sum (a - c)`,
/// `sum (a - c)^2` per axis, count. Memory is constant; [`Mean`] uses the same sums, so
/// a streamed level equals the batch one to the last digit.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::prefilter::{LevelAccumulator, Mean, Prefilter};
/// let s = [Vector3::new(1.0, 2.0, 3.0), Vector3::new(1.5, 2.0, 2.0), Vector3::new(0.5, 2.5, 3.0)];
/// let mut acc = LevelAccumulator::default();
/// s.iter().for_each(|a| acc.push(a));
/// assert_eq!(acc.level(), Mean.estimate(0, &s)?);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LevelAccumulator {
    first: Option<Vector3<f64>>,
    prev: Vector3<f64>,
    sum: Vector3<f64>,
    sum_sq: Vector3<f64>,
    sum_lag: Vector3<f64>,
    /// `sum (a - c)(a - c)^T` and `sum (a_t - c)(a_(t-1) - c)^T`: the scatter and lag-1
    /// covariance in every direction, for the error along the level's own.
    sum_outer: Matrix3<f64>,
    sum_lag_outer: Matrix3<f64>,
    count: usize,
}

impl LevelAccumulator {
    /// Adds one sample (sensor units).
    pub fn push(&mut self, a: &Vector3<f64>) {
        let c = *self.first.get_or_insert(*a);
        let d = a - c;
        if self.count > 0 {
            self.sum_lag += d.component_mul(&self.prev);
            self.sum_lag_outer += d * self.prev.transpose();
        }
        self.prev = d;
        self.sum += d;
        self.sum_sq += d.component_mul(&d);
        self.sum_outer += d * d.transpose();
        self.count += 1;
    }

    /// The standard error along the mean's direction `u`: the samples projected on `u`
    /// have variance `u^T C0 u` and lag-1 autocovariance `u^T C1 u` (from the outer-product
    /// sums), widened by [`serial_factor`]'s rule. `None` below 3 samples or at a zero mean.
    fn along_std_error(&self, mean: &Vector3<f64>) -> Option<f64> {
        if self.count < 3 {
            return None;
        }
        let size = mean.norm();
        if !(size.is_finite() && size > 0.0) {
            return None;
        }
        let u = mean / size;
        let n = self.count as f64;
        let m = self.sum / n;
        let quad = |c: &Matrix3<f64>| (u.transpose() * c * u)[(0, 0)];
        let mu = m.dot(&u);
        // As `lag1` and `mean_and_std` do per axis, on the samples projected on `u`.
        let c0 = (quad(&self.sum_outer) / n - mu * mu).max(0.0);
        let c1 = quad(&self.sum_lag_outer) / (n - 1.0) - mu * mu;
        let se = (c0 / (n - 1.0)).sqrt() * widening(lag1_ratio(c0, c1), self.count);
        se.is_finite().then_some(se)
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }

    fn mean_and_std(&self) -> (Vector3<f64>, Vector3<f64>) {
        let Some(c) = self.first else {
            return (Vector3::repeat(f64::NAN), Vector3::zeros());
        };
        let n = self.count as f64;
        let mean = c + self.sum / n;
        if self.count < 2 {
            return (mean, Vector3::zeros());
        }
        let ss = self.sum_sq - self.sum.component_mul(&self.sum) / n;
        (mean, (ss / (n - 1.0)).map(|v| v.max(0.0).sqrt()))
    }

    /// Per axis, the lag-1 autocorrelation of the samples (0 below 3 samples or for a
    /// constant axis).
    pub fn lag1(&self) -> Vector3<f64> {
        if self.count < 3 {
            return Vector3::zeros();
        }
        let n = self.count as f64;
        let m = self.sum / n;
        let c0 = (self.sum_sq / n - m.component_mul(&m)).map(|v| v.max(0.0));
        let c1 = self.sum_lag / (n - 1.0) - m.component_mul(&m);
        Vector3::from_fn(|i, _| lag1_ratio(c0[i], c1[i]))
    }

    /// Per axis, the factor by which serial correlation widens the standard error of the
    /// mean (see [`serial_factor`]).
    pub fn serial_factor(&self) -> Vector3<f64> {
        self.lag1().map(|r| widening(r, self.count))
    }

    /// The level as [`Mean`] gives it (no reference).
    pub fn level(&self) -> Level {
        let (mean, spread) = self.mean_and_std();
        Level {
            reference: None,
            mean,
            std_error: (spread / (self.count.max(1) as f64).sqrt())
                .component_mul(&self.serial_factor()),
            spread,
            count: self.count,
            along_std_error: self.along_std_error(&mean),
        }
    }
}

/// The per-axis sample median: robust to shocks and outliers.
///
/// Noise scale from the median absolute deviation, `spread = 1.4826 MAD` (consistent for
/// Gaussian noise); standard error `sqrt(pi/2) spread / sqrt(n)`, the median's asymptotic
/// standard error under Gaussian noise (efficiency 2/pi against the mean), widened by
/// [`serial_factor`] for serially correlated samples.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Median;

impl Prefilter for Median {
    fn name(&self) -> &'static str {
        "median"
    }

    fn estimate(&self, key: u64, samples: &[Vector3<f64>]) -> Result<Level, Error> {
        validate_samples(key as usize, samples)?;
        let n = samples.len();
        let mut mean = Vector3::zeros();
        let mut spread = Vector3::zeros();
        let mut buf: Vec<f64> = Vec::with_capacity(n);
        for axis in 0..3 {
            buf.clear();
            buf.extend(samples.iter().map(|a| a[axis]));
            (mean[axis], spread[axis]) = median_and_mad_sigma(&mut buf);
        }
        Ok(Level {
            reference: None,
            mean,
            std_error: (spread * (std::f64::consts::FRAC_PI_2 / n as f64).sqrt())
                .component_mul(&serial_factor(samples)),
            spread,
            count: n,
            along_std_error: None,
        })
    }
}

/// Median and `1.4826 MAD` (the MAD scaled to a Gaussian sigma) of a non-empty slice of
/// finite values; reuses the slice as scratch.
pub(crate) fn median_and_mad_sigma(v: &mut [f64]) -> (f64, f64) {
    let med = median_in_place(v);
    v.iter_mut().for_each(|x| *x = (*x - med).abs());
    (med, 1.482_602_218_505_602 * median_in_place(v))
}

/// Median of a non-empty slice of finite values (reorders it).
/// Root mean square of `values`; `None` when there are none.
pub(crate) fn rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (s, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (n > 0).then(|| (s / n as f64).sqrt())
}

pub(crate) fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    let mid = n / 2;
    let (lower, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let m = *m;
    if n % 2 == 1 {
        m
    } else {
        // The other middle value is the largest of the lower half.
        let lo = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + m)
    }
}

/// Checks one position's samples: non-empty and finite. `p` is 0-based. Here, beside
/// the prefilters that need it, so that `level` (which uses the prefilters) and the
/// prefilters do not depend on each other.
pub(crate) fn validate_samples(p: usize, samples: &[Vector3<f64>]) -> Result<(), Error> {
    if samples.is_empty() {
        return Err(Error::Solve(SolveError::EmptyPosition { position: p + 1 }));
    }
    for (i, a) in samples.iter().enumerate() {
        if let Some(axis) = (0..3).find(|&k| !a[k].is_finite()) {
            return Err(Error::Solve(SolveError::NonFinite {
                position: p + 1,
                sample: i + 1,
                axis: ['x', 'y', 'z'][axis],
            }));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use accel_model::{ErrorModel, sim::SensorSim};
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn median_of_small_sets() {
        assert_eq!(median_in_place(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median_in_place(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median_in_place(&mut [5.0]), 5.0);
    }

    #[test]
    fn stated_standard_errors_match_scatter() {
        // Over many repeats the scatter of each estimator must match its stated std error
        // (within the 3-sigma sampling error of a variance from 400 repeats: +-21 %).
        let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.01));
        let mut rng = StdRng::seed_from_u64(11);
        let reps = 400;
        for pf in [&Mean as &dyn Prefilter, &Median] {
            let mut sq = 0.0;
            let mut stated = 0.0;
            for _ in 0..reps {
                let rec = sim.static_session(&[Vector3::z()], 501, &mut rng).unwrap();
                let lv = pf.estimate(0, &rec.samples[0]).unwrap();
                sq += lv.mean.x.powi(2);
                stated += lv.std_error.x.powi(2);
            }
            let ratio = sq / stated;
            assert!((ratio - 1.0).abs() < 0.21, "{}: ratio {ratio}", pf.name());
        }
    }

    /// First-order autoregressive samples, `x_k = r x_{k-1} + e_k`, unit innovations.
    fn ar1(r: f64, n: usize, rng: &mut StdRng) -> Vec<Vector3<f64>> {
        use rand_distr::{Distribution, StandardNormal};
        let mut x = Vector3::zeros();
        (0..n)
            .map(|_| {
                let e = Vector3::from_fn(|_, _| StandardNormal.sample(&mut *rng));
                x = x * r + e;
                x
            })
            .collect()
    }

    #[test]
    fn serially_correlated_samples_get_an_honest_standard_error() {
        // 400 series of 500 AR(1) samples, r = 0.5 (tremor low-passed at 10 Hz, sampled
        // at 100 Hz): the scatter of the means over their stated standard errors must be
        // 1 within the 3-sigma sampling error of a variance from 1200 axes (+-12 %); the
        // plain s / sqrt(n) would give 3.
        let mut rng = StdRng::seed_from_u64(5);
        let (mut sq, mut stated) = (0.0, 0.0);
        for _ in 0..400 {
            let lv = Mean.estimate(0, &ar1(0.5, 500, &mut rng)).unwrap();
            sq += lv.mean.norm_squared();
            stated += lv.std_error.norm_squared();
        }
        let ratio = sq / stated;
        assert!((ratio - 1.0).abs() < 0.12, "ratio {ratio}");
        // White samples keep the plain error: the 3-sigma cut passes all but about
        // 0.13 % of axes (expected 1.6 of 1200; more than 8 is p < 1e-4).
        let widened = (0..400)
            .map(|_| serial_factor(&ar1(0.0, 500, &mut rng)))
            .map(|f| f.iter().filter(|&&v| v > 1.0).count())
            .sum::<usize>();
        assert!(widened <= 8, "{widened} of 1200 white axes widened");
    }

    #[test]
    fn median_ignores_spikes_mean_does_not() {
        let mut s = vec![Vector3::repeat(1.0); 99];
        s.push(Vector3::repeat(1000.0));
        assert_eq!(Median.estimate(0, &s).unwrap().mean, Vector3::repeat(1.0));
        assert!(Mean.estimate(0, &s).unwrap().mean.x > 10.0);
    }
}
