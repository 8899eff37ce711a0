//! Resampling schemes: draw `N` ancestor indices with probabilities proportional to the
//! weights. All four are unbiased (expected offspring count of particle i is `N w_i`);
//! they differ in variance: multinomial > residual > stratified >= systematic (usually).
//!
//! # References
//! R. Douc, O. Cappé, E. Moulines, "Comparison of resampling schemes for particle
//! filtering", ISPA 2005.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Exp1};

/// A resampling scheme.
pub trait Resampler {
    /// Clears `out` and fills it with `weights.len()` ancestor indices.
    ///
    /// `weights` are non-negative, not necessarily normalised; `total` is their sum and
    /// must be positive and finite (the filter guarantees it).
    ///
    /// # Example
    /// ```
    /// use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
    /// use rpf::{Resampler, Systematic};
    /// let mut out = Vec::new();
    /// let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    /// Systematic.resample(&[0.0, 3.0, 1.0, 0.0], 4.0, &mut out, &mut rng);
    /// assert_eq!(out.iter().filter(|&&i| i == 1).count(), 3);
    /// assert_eq!(out.iter().filter(|&&i| i == 2).count(), 1);
    /// ```
    fn resample<R: Rng + ?Sized>(&self, weights: &[f64], total: f64, out: &mut Vec<usize>, rng: &mut R);
}

/// Walks the cumulative weights with increasing `points` in [0, total), pushing the index
/// whose interval holds each point.
#[inline]
fn walk(weights: &[f64], points: impl Iterator<Item = f64>, out: &mut Vec<usize>) {
    let last = weights.len() - 1;
    let mut i = 0;
    let mut cum = weights[0];
    for u in points {
        // Rounding can leave the final cumulative sum a hair below `total`: clamp.
        while u >= cum && i < last {
            i += 1;
            cum += weights[i];
        }
        out.push(i);
    }
}

/// Independent draws (multinomial offspring counts). O(N) via sorted uniforms from
/// exponential spacings.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Multinomial;

impl Resampler for Multinomial {
    fn resample<R: Rng + ?Sized>(&self, weights: &[f64], total: f64, out: &mut Vec<usize>, rng: &mut R) {
        out.clear();
        let n = weights.len();
        multinomial_into(weights, total, n, out, rng);
    }
}

/// Pushes `m` multinomial draws onto `out` (sorted uniforms via exponential spacings).
fn multinomial_into<R: Rng + ?Sized>(weights: &[f64], total: f64, m: usize, out: &mut Vec<usize>, rng: &mut R) {
    if m == 0 {
        return;
    }
    let spacings: Vec<f64> = (0..=m).map(|_| Exp1.sample(rng)).collect();
    let sum: f64 = spacings.iter().sum();
    let scale = total / sum;
    let mut acc = 0.0;
    walk(
        weights,
        spacings[..m].iter().map(|e| {
            acc += e;
            acc * scale
        }),
        out,
    );
}

/// One uniform per stratum `[i/N, (i+1)/N)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stratified;

impl Resampler for Stratified {
    fn resample<R: Rng + ?Sized>(&self, weights: &[f64], total: f64, out: &mut Vec<usize>, rng: &mut R) {
        out.clear();
        let n = weights.len();
        let step = total / n as f64;
        let mut pts = Vec::with_capacity(n);
        pts.extend((0..n).map(|i| (i as f64 + rng.random::<f64>()) * step));
        walk(weights, pts.into_iter(), out);
    }
}

/// One uniform shared by all strata: points `(i + U) / N`. The cheapest scheme.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Systematic;

impl Resampler for Systematic {
    #[inline]
    fn resample<R: Rng + ?Sized>(&self, weights: &[f64], total: f64, out: &mut Vec<usize>, rng: &mut R) {
        out.clear();
        let n = weights.len();
        let step = total / n as f64;
        let u: f64 = rng.random();
        walk(weights, (0..n).map(|i| (i as f64 + u) * step), out);
    }
}

/// `floor(N w_i)` copies of each particle, the remainder drawn multinomially from the
/// residual weights.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Residual;

impl Resampler for Residual {
    fn resample<R: Rng + ?Sized>(&self, weights: &[f64], total: f64, out: &mut Vec<usize>, rng: &mut R) {
        out.clear();
        let n = weights.len();
        let scale = n as f64 / total;
        let mut residual = Vec::with_capacity(n);
        for (i, &w) in weights.iter().enumerate() {
            let expected = w * scale;
            let copies = expected.floor();
            out.extend(std::iter::repeat_n(i, copies as usize));
            residual.push(expected - copies);
        }
        out.truncate(n);
        let rest = n - out.len();
        let rtotal: f64 = residual.iter().sum();
        if rest > 0 && rtotal > 0.0 {
            multinomial_into(&residual, rtotal, rest, out, rng);
        }
        // Rounding can leave a slot unfilled when every residual is ~0.
        while out.len() < n {
            out.push(out.last().copied().unwrap_or(0));
        }
    }
}
