//! Noise characterisation of a still sensor: the overlapping Allan deviation per axis
//! and the fitted noise terms (white noise, bias instability, rate random walk), as a
//! [`NoiseModel`] that the calibration uses instead of guessing the noise per position.
//!
//! It lives in this crate (not `accel-model`) because it reads the same logs as the
//! calibration, serialises to JSON with it, needs `statrs` for its confidence intervals,
//! and feeds this crate's still detector and RPF prefilter.
//!
//! **Definitions** (IEEE Std 952, rate data `y` in sensor units at `rate` Hz, `tau0 =
//! 1/rate`, cluster time `tau = m tau0`): the phase is `x = tau0 * cumsum(y - mean(y))`
//! with a leading 0, and
//! ```text
//! sigma^2(tau) = 1 / (2 tau^2 (N - 2m)) * sum_i (x[i+2m] - 2 x[i+m] + x[i])^2
//! ```
//! over the `N` phase points, as NIST SP 1065 eq. (11) and `allantools.oadev` (checked to
//! 1e-9 against it). One pass per cluster time over the phase, which is the cumulative
//! sum: 1e7 samples at 24 octave cluster times take well under a second.
//!
//! **Terms.** `sigma^2(tau) = N^2 / tau + (0.664 B)^2 + K^2 tau / 3`:
//! - `N`, white noise (velocity random walk for an accelerometer), units/sqrt(Hz);
//! - `B`, bias instability: the flat minimum of the deviation (among points with at
//!   least [`MIN_EDF`] degrees of freedom) divided by 0.664 (`sqrt(2 ln 2 / pi)`), with
//!   that point's confidence interval;
//! - `K`, rate random walk, units/sqrt(s).
//!
//! `N` and `K` come from a weighted least-squares fit of that three-term variance to all
//! points (weights from each point's equivalent degrees of freedom), with standard
//! errors from the fit; `B` from the minimum as stated. Each point carries its
//! equivalent degrees of freedom (NIST SP 1065 Table 5, for the noise type that
//! dominates the fit there) and a chi-square confidence interval (68.3 %, one sigma).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::{Error, NoiseError, SolveError};

/// `sqrt(2 ln 2 / pi)`: the flat Allan deviation of flicker noise over its bias
/// instability `B`.
pub const FLICKER_FLOOR: f64 = 0.664;

/// Fewest equivalent degrees of freedom of a point that may be the bias-instability
/// minimum (its 68.3 % interval then spans about +-25 %).
pub const MIN_EDF: f64 = 10.0;

/// Fewest octave cluster times fitted: three per term (white noise, bias instability,
/// random walk), so that no term is set by one or two points. 513 samples or more.
pub const MIN_CLUSTER_TIMES: usize = 9;

/// How far a one-second mean of a still recording may move from the recording's
/// median one-second mean, as a fraction of that mean's norm: 0.1 (6 degrees of tilt
/// for an accelerometer, whose mean is gravity). Thermal drift of a bias stays well
/// below it over hours; a sensor picked up or turned exceeds it at once.
pub const MAX_STILL_MOVE: f64 = 0.1;

/// What is added to that bound, in standard deviations of a one-second mean (from the
/// sample-to-sample noise): 100. It matters when the mean is near zero (a gyroscope's
/// bias), where 10 % of the mean is nothing; a rotation by hand reads thousands.
pub const MAX_STILL_MOVE_SIGMAS: f64 = 100.0;

/// Two-sided confidence of the per-point intervals: one sigma.
pub const CONFIDENCE: f64 = 0.683;

/// One cluster time of the Allan deviation, per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct AllanPoint {
    /// Cluster time, s.
    pub tau_s: f64,
    /// Cluster size in samples, `m`.
    pub cluster: usize,
    /// Overlapping Allan deviation per axis, sensor units.
    pub deviation: [f64; 3],
    /// Lower end of the 68.3 % confidence interval, sensor units.
    pub low: [f64; 3],
    /// Upper end of the 68.3 % confidence interval, sensor units.
    pub high: [f64; 3],
    /// Equivalent degrees of freedom per axis.
    pub edf: [f64; 3],
    /// Number of second differences summed, `N - 2m`.
    pub terms: usize,
}

/// The noise of a still sensor, per axis (x, y, z), in sensor units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct NoiseModel {
    /// Sample rate, Hz.
    pub rate: f64,
    /// Number of samples analysed.
    pub samples: usize,
    /// White noise density `N` (`sigma(tau) = N / sqrt(tau)`), units/sqrt(Hz).
    pub white_noise_density: [f64; 3],
    /// Standard error of `N`.
    pub white_noise_density_se: [f64; 3],
    /// Bias instability `B`: the minimum deviation / 0.664, units.
    pub bias_instability: [f64; 3],
    /// Half-width of the 68.3 % interval of `B` (from the minimum's interval).
    pub bias_instability_se: [f64; 3],
    /// Cluster time of the minimum, s.
    pub bias_instability_tau_s: [f64; 3],
    /// Rate random walk `K` (`sigma(tau) = K sqrt(tau / 3)`), units/sqrt(s); `None` (JSON
    /// `null`) when the fit does not resolve it (fitted as 0, or below twice its standard
    /// error): the recording is too short for the term, and `random_walk_bound` says how
    /// large it can be. Never an exact zero with zero uncertainty.
    pub random_walk: [Option<f64>; 3],
    /// Standard error of `K`, when resolved.
    pub random_walk_se: [Option<f64>; 3],
    /// A one-sided upper bound on an unresolved `K` (units/sqrt(s)): the smallest
    /// `high(tau) sqrt(3 / tau)` over the points with enough degrees of freedom, with
    /// `high` the upper end of each point's 68.3 % interval (a rate random walk alone
    /// cannot exceed a point's interval).
    #[serde(default)]
    pub random_walk_bound: [Option<f64>; 3],
    /// IEEE Std 952 reading of `N`: the slope -1/2 line tangent to the curve from below,
    /// `min sigma(tau) sqrt(tau)` over the points with enough degrees of freedom (what
    /// graphical tools print), units/sqrt(Hz).
    #[serde(default)]
    pub white_noise_tangent: [f64; 3],
    /// IEEE Std 952 reading of `K`: the slope +1/2 line tangent to the curve from below,
    /// `min sigma(tau) sqrt(3 / tau)`, units/sqrt(s). An upper bound on `K` in any case.
    #[serde(default)]
    pub random_walk_tangent: [f64; 3],
    /// The Allan deviation.
    pub points: Vec<AllanPoint>,
}

impl NoiseModel {
    /// The white-noise standard deviation of one sample, `N sqrt(rate)`, units.
    pub fn sample_std(&self) -> Vector3<f64> {
        Vector3::from(self.white_noise_density) * self.rate.sqrt()
    }

    /// The level random walk per sample, `K / sqrt(rate)`, units (the bias drift from
    /// one sample to the next).
    pub fn walk_per_sample(&self) -> Vector3<f64> {
        // An unresolved walk is below what the recording can see: a constant level.
        Vector3::from(self.random_walk.map(|k| k.unwrap_or(0.0))) / self.rate.sqrt()
    }

    /// The white-noise density in ug/sqrt(Hz) once calibrated: `|K^-1| N` per axis with
    /// the calibration's `K` (sensor units per g), the cross-axis terms included.
    pub fn white_noise_ug(&self, model: &accel_model::ErrorModel) -> Vector3<f64> {
        let k_inv: &Matrix3<f64> = model.inverse();
        let n = Vector3::from(self.white_noise_density);
        // Independent axes: the variances add through K^-1.
        Vector3::from_fn(|i, _| {
            (0..3)
                .map(|j| (k_inv[(i, j)] * n[j]).powi(2))
                .sum::<f64>()
                .sqrt()
                * 1e6
        })
    }
}

/// The octave cluster sizes of `allantools` for `n` samples: 1, 2, 4, ... while the
/// overlapping estimate keeps at least two terms.
pub fn octave_clusters(n: usize) -> Vec<usize> {
    let phase = n + 1;
    (0..usize::BITS)
        .map(|k| 1usize << k)
        .take_while(|&m| m < phase && phase.saturating_sub(2 * m) > 1)
        .collect()
}

/// Overlapping Allan deviation of one rate series (sensor units) at the given cluster
/// sizes: `(tau_s, deviation, terms)` per size.
///
/// # Errors
/// [`Error::InvalidSetting`] for a rate that is not finite and > 0, fewer samples than
/// two clusters of the largest size, or a cluster size of 0; [`SolveError::NonFinite`] for a
/// non-finite sample (position 1, the sample's 1-based index).
pub fn overlapping_allan(
    y: &[f64],
    rate: f64,
    clusters: &[usize],
) -> Result<Vec<(f64, f64, usize)>, Error> {
    let rate = crate::setting::positive("rate", rate)?;
    if let Some(k) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::Solve(SolveError::NonFinite {
            position: 1,
            sample: k + 1,
            axis: 'x',
        }));
    }
    let phase = phase(y, rate);
    clusters
        .iter()
        .map(|&m| {
            if m == 0 || phase.len() < 2 * m + 2 {
                return Err(Error::InvalidSetting {
                    name: "cluster size",
                    value: m as f64,
                    reason: format!(
                        "needs at least two clusters and two terms: 2 m + 1 <= {} samples",
                        y.len()
                    ),
                });
            }
            let terms = phase.len() - 2 * m;
            let s: f64 = (0..terms)
                .map(|i| {
                    let d = phase[i + 2 * m] - 2.0 * phase[i + m] + phase[i];
                    d * d
                })
                .sum();
            let tau = m as f64 / rate;
            Ok((tau, (s / (2.0 * terms as f64)).sqrt() / tau, terms))
        })
        .collect()
}

/// `x = tau0 * cumsum(y - mean)` with a leading 0, as `allantools.frequency2phase`.
fn phase(y: &[f64], rate: f64) -> Vec<f64> {
    let mean = y.iter().sum::<f64>() / y.len().max(1) as f64;
    let dt = 1.0 / rate;
    let mut x = Vec::with_capacity(y.len() + 1);
    x.push(0.0);
    let mut acc = 0.0;
    for v in y {
        acc += v - mean;
        x.push(acc * dt);
    }
    x
}

/// Equivalent degrees of freedom of an overlapping Allan variance (NIST SP 1065, Table
/// 5) for `n` phase points, cluster `m` and the power-law exponent `alpha` of the
/// frequency noise (0 white, -1 flicker, -2 random walk).
pub fn edf(n: usize, m: usize, alpha: i32) -> f64 {
    let (n, m) = (n as f64, m as f64);
    match alpha {
        0 => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * (4.0 * m * m)
                / (4.0 * m * m + 5.0)
        }
        -1 if m < 2.0 => 2.0 * (n - 2.0) / (2.3 * n - 4.9),
        -1 => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        _ => {
            (n - 2.0) / (m * (n - 3.0).powi(2))
                * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
    }
    .max(1.0)
}

/// The 68.3 % chi-square interval of a deviation with `edf` degrees of freedom.
fn interval(dev: f64, edf: f64) -> (f64, f64) {
    let Ok(chi) = ChiSquared::new(edf) else {
        return (0.0, f64::INFINITY);
    };
    let tail = (1.0 - CONFIDENCE) / 2.0;
    let lo = dev * (edf / chi.inverse_cdf(1.0 - tail)).sqrt();
    let hi = dev * (edf / chi.inverse_cdf(tail)).sqrt();
    (lo, hi)
}

/// Characterises the noise of a still recording: samples in sensor units at `rate` Hz;
/// `clusters` the cluster sizes (default [`octave_clusters`]).
///
/// # Errors
/// As [`overlapping_allan`]; [`NoiseError::NotANoiseRecording`] for fewer than
/// [`MIN_CLUSTER_TIMES`] cluster times (too short a recording to fit three terms), an
/// axis that reads the same in every sample; [`NoiseError::NotStill`] for a sensor that moved
/// ([`check_still`]).
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use rand_distr::{Distribution, StandardNormal};
/// let mut rng = StdRng::seed_from_u64(1);
/// // White noise of 2 mg per sample at 100 Hz: N = 0.2 mg/sqrt(Hz).
/// let s: Vec<Vector3<f64>> = (0..100_000)
///     .map(|_| Vector3::from_fn(|_, _| {
///         let e: f64 = StandardNormal.sample(&mut rng);
///         0.002 * e
///     }))
///     .collect();
/// let noise = twelve_pos::noise::characterise(&s, 100.0, None)?;
/// assert!((noise.white_noise_density[0] / 2e-4 - 1.0).abs() < 0.05);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn characterise(
    samples: &[Vector3<f64>],
    rate: f64,
    clusters: Option<&[usize]>,
) -> Result<NoiseModel, Error> {
    characterise_with(samples, rate, clusters, true)
}

/// [`characterise`], with the stillness check ([`check_still`]) optional: for a user who
/// knows the recording is still although its mean moves (a gyroscope whose bias drifts
/// with temperature by more than [`MAX_STILL_MOVE_SIGMAS`] one-second deviations).
///
/// # Errors
/// As [`characterise`], without the stillness refusal when `require_still` is false.
pub fn characterise_with(
    samples: &[Vector3<f64>],
    rate: f64,
    clusters: Option<&[usize]>,
    require_still: bool,
) -> Result<NoiseModel, Error> {
    let rate = crate::setting::positive("rate", rate)?;
    let clusters = clusters.map_or_else(|| octave_clusters(samples.len()), <[usize]>::to_vec);
    check_recording(samples, &clusters)?;
    if require_still {
        check_still(samples, rate)?;
    }
    let axes: Vec<AxisNoise> = crate::par::map(vec![0, 1, 2], |axis| {
        let y: Vec<f64> = samples.iter().map(|a| a[axis]).collect();
        let points = overlapping_allan(&y, rate, &clusters)?;
        Ok(fit_axis(&points, &clusters, samples.len() + 1))
    })
    .into_iter()
    .collect::<Result<_, Error>>()?;
    let per = |f: &dyn Fn(&AxisNoise) -> f64| [f(&axes[0]), f(&axes[1]), f(&axes[2])];
    let points = (0..axes[0].points.len())
        .map(|k| {
            let p = |i: usize| &axes[i].points[k];
            AllanPoint {
                tau_s: p(0).tau,
                cluster: clusters[k],
                deviation: [p(0).dev, p(1).dev, p(2).dev],
                low: [p(0).low, p(1).low, p(2).low],
                high: [p(0).high, p(1).high, p(2).high],
                edf: [p(0).edf, p(1).edf, p(2).edf],
                terms: p(0).terms,
            }
        })
        .collect();
    Ok(NoiseModel {
        rate,
        samples: samples.len(),
        white_noise_density: per(&|a| a.n),
        white_noise_density_se: per(&|a| a.n_se),
        bias_instability: per(&|a| a.b),
        bias_instability_se: per(&|a| a.b_se),
        bias_instability_tau_s: per(&|a| a.b_tau),
        random_walk: std::array::from_fn(|i| axes[i].k_resolved().then_some(axes[i].k)),
        random_walk_se: std::array::from_fn(|i| axes[i].k_resolved().then_some(axes[i].k_se)),
        random_walk_bound: std::array::from_fn(|i| {
            (!axes[i].k_resolved()).then(|| axes[i].tangent(|p| p.high, |t| (3.0 / t).sqrt()))
        }),
        white_noise_tangent: per(&|a| a.tangent(|p| p.dev, f64::sqrt)),
        random_walk_tangent: per(&|a| a.tangent(|p| p.dev, |t| (3.0 / t).sqrt())),
        points,
    })
}

/// Every sample finite, enough cluster times for three terms, and no constant axis.
fn check_recording(samples: &[Vector3<f64>], clusters: &[usize]) -> Result<(), Error> {
    if let Some((k, axis)) = samples
        .iter()
        .enumerate()
        .find_map(|(k, a)| (0..3).find(|&i| !a[i].is_finite()).map(|i| (k, i)))
    {
        return Err(Error::Solve(SolveError::NonFinite {
            position: 1,
            sample: k + 1,
            axis: ['x', 'y', 'z'][axis],
        }));
    }
    if clusters.len() < MIN_CLUSTER_TIMES {
        return Err(Error::Noise(NoiseError::NotANoiseRecording {
            reason: format!(
                "{} samples give {} cluster times; fitting white noise, bias instability and random walk needs {MIN_CLUSTER_TIMES} (three per term), at least 513 samples; record the sensor still for longer (a useful bias instability needs hours)",
                samples.len(),
                clusters.len()
            ),
        }));
    }
    if let Some(axis) = (0..3).find(|&k| samples.iter().all(|a| a[k] == samples[0][k])) {
        return Err(Error::Noise(NoiseError::NotANoiseRecording {
            reason: format!(
                "axis {} reads {} in every sample: a stuck or saturated axis, or a quantisation step coarser than the noise; there is no noise to analyse",
                ['x', 'y', 'z'][axis],
                samples[0][axis]
            ),
        }));
    }
    Ok(())
}

/// Checks that a recording is still: every one-second mean (or an eighth of the
/// recording, if shorter) within `MAX_STILL_MOVE |m| + MAX_STILL_MOVE_SIGMAS s` of
/// the median one-second mean `m`, on each axis, with `s` the standard deviation of a
/// one-second mean from the sample-to-sample differences. [`characterise`] calls it: a
/// sensor that moved gives an Allan deviation of the motion (a white noise fitted as 0,
/// a "bias instability" of degrees).
///
/// # Errors
/// [`NoiseError::NotStill`] naming the time and the size of the first move.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// let still: Vec<Vector3<f64>> = (0..2000)
///     .map(|k| Vector3::new(0.0, 1e-3 * ((k * 7919) % 13) as f64, 1.0))
///     .collect();
/// assert!(twelve_pos::noise::check_still(&still, 100.0).is_ok());
/// let mut turned = still.clone();
/// turned[1500..].iter_mut().for_each(|a| *a = Vector3::new(0.0, 1.0, 0.0));
/// assert!(twelve_pos::noise::check_still(&turned, 100.0).is_err());
/// ```
pub fn check_still(samples: &[Vector3<f64>], rate: f64) -> Result<(), Error> {
    let window = (rate.round() as usize).clamp(1, (samples.len() / 8).max(1));
    let means: Vec<Vector3<f64>> = samples
        .chunks_exact(window)
        .map(|c| c.iter().sum::<Vector3<f64>>() / window as f64)
        .collect();
    if means.len() < 3 {
        return Ok(());
    }
    let median = Vector3::from_fn(|k, _| {
        let mut v: Vec<f64> = means.iter().map(|m| m[k]).collect();
        crate::prefilter::median_in_place(&mut v)
    });
    for k in 0..3 {
        // Robust sample sd from first differences (MAD), the rms when quantisation makes
        // most differences zero.
        let mut d: Vec<f64> = samples
            .windows(2)
            .map(|w| (w[1][k] - w[0][k]).abs())
            .collect();
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
        let mad = crate::prefilter::median_in_place(&mut d) / 0.6745;
        let sd = if mad > 0.0 { mad } else { rms } / std::f64::consts::SQRT_2;
        let limit =
            MAX_STILL_MOVE * median.norm() + MAX_STILL_MOVE_SIGMAS * sd / (window as f64).sqrt();
        if let Some((w, m)) = means
            .iter()
            .enumerate()
            .find(|(_, m)| (m[k] - median[k]).abs() > limit)
        {
            return Err(Error::Noise(NoiseError::NotStill {
                reason: format!(
                    "the sensor moved: axis {} averages {:.6e} over {:.2}-{:.2} s, {:.3e} from the recording's median {:.6e} (more than {:.3e}); an Allan analysis needs the sensor untouched from start to end (cut the recording to its still part)",
                    ['x', 'y', 'z'][k],
                    m[k],
                    (w * window) as f64 / rate,
                    ((w + 1) * window) as f64 / rate,
                    (m[k] - median[k]).abs(),
                    median[k],
                    limit
                ),
            }));
        }
    }
    Ok(())
}

/// Reads a noise model JSON (as the `allan` program writes it, from [`characterise`]).
///
/// # Errors
/// [`FileError::Io`](crate::FileError::Io); [`FileError::Json`](crate::FileError::Json) naming the line, column and field; [`Error::InvalidSetting`]
/// for a rate or white-noise density that is not finite and > 0, or a bias instability or
/// random walk that is negative or not finite (naming the file and the field).
#[cfg(feature = "io")]
pub fn read_noise_model(path: impl AsRef<std::path::Path>) -> Result<NoiseModel, Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let model: NoiseModel = crate::io::parse_json(&crate::io::read_json_text(path)?, &name)?;
    // Each refusal names the file and the field, as the JSON reader's do.
    let positive = |field: &str, v: f64| -> Result<(), Error> {
        if v.is_finite() && v > 0.0 {
            return Ok(());
        }
        Err(Error::InvalidSetting {
            name: "noise model term",
            value: v,
            reason: format!("{name}: {field} must be finite and > 0"),
        })
    };
    positive("rate", model.rate)?;
    for v in model.white_noise_density {
        positive("white_noise_density", v)?;
    }
    // A noise term is a magnitude: a negative or non-finite one is a corrupted file
    // (a negative random walk would shrink every stated uncertainty).
    let terms = [
        ("bias_instability", model.bias_instability.map(Some)),
        ("random_walk", model.random_walk),
        ("random_walk_bound", model.random_walk_bound),
    ];
    for (field, values) in terms {
        if let Some(v) = values
            .into_iter()
            .flatten()
            .find(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(Error::InvalidSetting {
                name: "noise model term",
                value: v,
                reason: format!("{name}: {field} is a magnitude, finite and >= 0"),
            });
        }
    }
    Ok(model)
}

#[derive(Debug, Clone)]
struct PointFit {
    tau: f64,
    dev: f64,
    low: f64,
    high: f64,
    edf: f64,
    terms: usize,
}

impl AxisNoise {
    /// Whether `K` is resolved: fitted above 0 and above twice its standard error.
    fn k_resolved(&self) -> bool {
        self.k > 0.0 && self.k > 2.0 * self.k_se
    }

    /// `min over points of value(p) * scale(tau)`: a line of the given slope tangent to
    /// the curve (or its upper interval) from below.
    /// Points with fewer than [`MIN_EDF`] degrees of freedom are left out when any other
    /// remains: the last cluster times scatter by a factor of 2 and would set the line.
    fn tangent(&self, value: impl Fn(&PointFit) -> f64, scale: impl Fn(f64) -> f64) -> f64 {
        let any_trusted = self.points.iter().any(|p| p.edf >= MIN_EDF);
        self.points
            .iter()
            .filter(|p| !any_trusted || p.edf >= MIN_EDF)
            .map(|p| value(p) * scale(p.tau))
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min)
    }
}

#[derive(Debug, Clone)]
struct AxisNoise {
    n: f64,
    n_se: f64,
    b: f64,
    b_se: f64,
    b_tau: f64,
    k: f64,
    k_se: f64,
    points: Vec<PointFit>,
}

/// The three-term fit of one axis: EDF first for white noise everywhere, then for the
/// term that dominates the first fit at each cluster time.
/// The weighted fit of `N^2 / tau + B' + c tau` to the Allan variances, iterated four
/// times: returns the coefficients, their covariance and each point's dominant noise
/// (the `alpha` of its degrees of freedom: 0 white, -1 flicker, -2 random walk).
fn iterate_fit(
    points: &[(f64, f64, usize)],
    clusters: &[usize],
    phase_len: usize,
) -> ([f64; 3], Matrix3<f64>, Vec<i32>) {
    let mut alphas: Vec<i32> = vec![0; points.len()];
    let mut coef = [0.0; 3];
    let mut cov = Matrix3::zeros();
    // Weights from the observed variances first, then from the fitted model: weighting by
    // the observed value favours points that scattered low (a low point gets a large
    // weight), which biases K low where only a few long cluster times see it.
    let mut reference: Vec<f64> = points.iter().map(|p| p.1 * p.1).collect();
    for _ in 0..4 {
        let edfs: Vec<f64> = clusters
            .iter()
            .zip(&alphas)
            .map(|(&m, &a)| edf(phase_len, m, a))
            .collect();
        (coef, cov) = weighted_fit(points, &edfs, &reference);
        reference = points
            .iter()
            .zip(&reference)
            .map(|(&(tau, _, _), &old)| {
                let m = coef[0] / tau + coef[1] + coef[2] * tau;
                if m > 0.0 { m } else { old }
            })
            .collect();
        alphas = points
            .iter()
            .map(|&(tau, _, _)| {
                let terms = [coef[0] / tau, coef[1], coef[2] * tau];
                match (0..3).max_by(|&i, &j| terms[i].total_cmp(&terms[j])) {
                    Some(1) => -1,
                    Some(2) => -2,
                    _ => 0,
                }
            })
            .collect();
    }
    (coef, cov, alphas)
}

/// The flat minimum among points with at least MIN_EDF degrees of freedom: the last
/// cluster times have two or three, and their scatter would otherwise pick a low
/// outlier as the "minimum".
fn flat_minimum(fits: &[PointFit]) -> PointFit {
    let trusted: Vec<&PointFit> = fits.iter().filter(|p| p.edf >= MIN_EDF).collect();
    let pool: Vec<&PointFit> = if trusted.is_empty() {
        fits.iter().collect()
    } else {
        trusted
    };
    pool.into_iter()
        .min_by(|p, q| p.dev.total_cmp(&q.dev))
        .cloned()
        .unwrap_or(PointFit {
            tau: f64::NAN,
            dev: 0.0,
            low: 0.0,
            high: 0.0,
            edf: 1.0,
            terms: 0,
        })
}

fn fit_axis(points: &[(f64, f64, usize)], clusters: &[usize], phase_len: usize) -> AxisNoise {
    let (coef, cov, alphas) = iterate_fit(points, clusters, phase_len);
    let fits: Vec<PointFit> = points
        .iter()
        .zip(clusters)
        .zip(&alphas)
        .map(|((&(tau, dev, terms), &m), &a)| {
            let e = edf(phase_len, m, a);
            let (low, high) = interval(dev, e);
            PointFit {
                tau,
                dev,
                low,
                high,
                edf: e,
                terms,
            }
        })
        .collect();
    let min = flat_minimum(&fits);
    // sigma(a) for a = N^2 gives sigma(N) = sigma(a) / (2 N); K^2 = 3 c likewise.
    let n = coef[0].max(0.0).sqrt();
    let k = (3.0 * coef[2]).max(0.0).sqrt();
    // For a term fitted as 0 (dropped), the square root of its variance's root.
    let se_root = |root: f64, var: f64| {
        if root > 0.0 {
            var.max(0.0).sqrt() / (2.0 * root)
        } else {
            var.max(0.0).sqrt().sqrt()
        }
    };
    AxisNoise {
        n,
        n_se: se_root(n, cov[(0, 0)]),
        b: min.dev / FLICKER_FLOOR,
        b_se: (min.high - min.low) / 2.0 / FLICKER_FLOOR,
        b_tau: min.tau,
        k,
        k_se: se_root(k, 9.0 * cov[(2, 2)]),
        points: fits,
    }
}

/// Weighted least squares of `sigma^2 = a / tau + b + c tau` with weights
/// `edf / (2 v^2)` (the variance of a variance estimate whose expectation is `v`, the
/// `reference` variance per point), terms kept non-negative by dropping a negative one
/// and refitting. Returns `(a, b, c)` and their covariance, scaled by the reduced
/// chi-square when above 1.
fn weighted_fit(
    points: &[(f64, f64, usize)],
    edfs: &[f64],
    reference: &[f64],
) -> ([f64; 3], Matrix3<f64>) {
    let mut active = [true; 3];
    loop {
        let basis = |tau: f64| Vector3::new(1.0 / tau, 1.0, tau);
        let mut info = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for ((&(tau, dev, _), &e), &r) in points.iter().zip(edfs).zip(reference) {
            let v = dev * dev;
            if v <= 0.0 || r <= 0.0 {
                continue;
            }
            let w = e / (2.0 * r * r);
            let x =
                basis(tau).component_mul(&Vector3::from_fn(|i, _| f64::from(u8::from(active[i]))));
            info += x * x.transpose() * w;
            rhs += x * (w * v);
        }
        // Inactive terms: unit diagonal so the system stays solvable, value 0.
        for i in 0..3 {
            if !active[i] {
                info[(i, i)] = 1.0;
                rhs[i] = 0.0;
            }
        }
        let Some(inv) = info.try_inverse() else {
            return ([0.0; 3], Matrix3::zeros());
        };
        let coef = inv * rhs;
        if let Some(i) = (0..3).find(|&i| active[i] && coef[i] < 0.0) {
            active[i] = false;
            if active.iter().any(|a| *a) {
                continue;
            }
        }
        let dof = points
            .len()
            .saturating_sub(active.iter().filter(|a| **a).count());
        let chi2: f64 = points
            .iter()
            .zip(edfs)
            .zip(reference)
            .map(|((&(tau, dev, _), &e), &r)| {
                let v = dev * dev;
                let m = basis(tau).dot(&coef);
                if v > 0.0 && r > 0.0 {
                    e / (2.0 * r * r) * (v - m).powi(2)
                } else {
                    0.0
                }
            })
            .sum();
        let scale = if dof > 0 {
            (chi2 / dof as f64).max(1.0)
        } else {
            1.0
        };
        let mut cov = inv * scale;
        for i in 0..3 {
            if !active[i] {
                cov[(i, i)] = 0.0;
            }
        }
        return ([coef[0], coef[1], coef[2]], cov);
    }
}
