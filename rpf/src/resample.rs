//! Resampling schemes: draw `N` ancestor indices with probabilities proportional to the
//! weights. All four are unbiased (expected offspring count of particle i is `N w_i`);
//! they differ in variance: multinomial > residual > stratified >= systematic (usually).
//!
//! # References
//! R. Douc, O. Cappé, E. Moulines, "Comparison of resampling schemes for particle
//! filtering", ISPA 2005.

#![forbid(unsafe_code)]

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Exp1};

/// A resampling scheme.
///
/// The one required method streams the ancestors to a callback so that the filter can
/// copy and jitter each resampled particle in the same loop as the walk over the weights
/// (measured: a separate ancestor array and gather loop cost 10 % of the whole step at
/// N = 1e5); [`resample`](Resampler::resample) collects them into a slice.
pub trait Resampler {
    /// Calls `emit(ancestor, rng)` exactly `weights.len()` times.
    ///
    /// `weights` are non-negative, not necessarily normalised; `total` is their sum and
    /// must be positive and finite (the filter guarantees it; other values give
    /// meaningless but in-range ancestors, never a panic). `emit` receives the RNG back so
    /// that it can draw (the kernel jitter) between ancestors.
    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R);

    /// Which of this crate's schemes the resampler is, for the batch engine's parallel
    /// fast path (systematic and stratified resampling split into chunks); `None` (the
    /// default) for any other scheme, which the engine calls through
    /// [`resample_with`](Resampler::resample_with). A [`BuiltIn`] cannot be made outside
    /// this crate, so a user's resampler is never silently replaced by the engine's own
    /// scheme; one that wraps a built-in scheme may pass on that scheme's answer.
    fn built_in(&self) -> Option<BuiltIn> {
        None
    }

    /// Fills `out` (as long as `weights`) with ancestor indices.
    ///
    /// # Example
    /// ```
    /// use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
    /// use regularized_pf::{Resampler, Systematic};
    /// let mut out = vec![0; 4];
    /// let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    /// Systematic.resample(&[0.0, 3.0, 1.0, 0.0], 4.0, &mut out, &mut rng);
    /// assert_eq!(out.iter().filter(|&&i| i == 1).count(), 3);
    /// assert_eq!(out.iter().filter(|&&i| i == 2).count(), 1);
    /// ```
    fn resample<R: Rng + ?Sized>(
        &self,
        weights: &[f64],
        total: f64,
        out: &mut [usize],
        rng: &mut R,
    ) {
        let mut slots = out.iter_mut();
        self.resample_with(weights, total, rng, |i, _| {
            if let Some(slot) = slots.next() {
                *slot = i;
            }
        });
    }
}

/// Proof that a resampler is one of this crate's schemes (see [`Resampler::built_in`]):
/// its field is private, so only this crate's resamplers return one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuiltIn(pub(crate) Scheme);

/// The schemes with a parallel path in the batch engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// One uniform shared by all strata.
    Systematic,
    /// One uniform per stratum.
    Stratified,
}

/// Walks the cumulative weights with `count` increasing points in [0, total), the k-th
/// given by `point(k, rng)`, emitting the index whose interval holds each point. Points
/// are drawn lazily, so stratified resampling needs no buffer.
#[inline]
fn walk<R: Rng + ?Sized>(
    weights: &[f64],
    count: usize,
    rng: &mut R,
    mut point: impl FnMut(usize, &mut R) -> f64,
    mut emit: impl FnMut(usize, &mut R),
) {
    // No weights, no ancestors (and no underflow of `len - 1`).
    let Some(last) = weights.len().checked_sub(1) else {
        return;
    };
    let mut i = 0;
    let mut cum = weights[0];
    for k in 0..count {
        let u = point(k, rng);
        // Rounding can leave the final cumulative sum a hair below `total`: clamp.
        while u >= cum && i < last {
            i += 1;
            cum += weights[i];
        }
        emit(i, rng);
    }
}

/// Independent draws (multinomial offspring counts). O(N) via sorted uniforms from
/// exponential spacings.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Multinomial;

impl Resampler for Multinomial {
    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        multinomial_with(weights, total, weights.len(), rng, emit);
    }
}

/// Emits `m` multinomial draws in increasing order (sorted uniforms from exponential
/// spacings).
fn multinomial_with<R, F>(weights: &[f64], total: f64, m: usize, rng: &mut R, emit: F)
where
    R: Rng + ?Sized,
    F: FnMut(usize, &mut R),
{
    if m == 0 {
        return;
    }
    // Cumulative exponential spacings E_1 + ... + E_k, divided by the sum of m + 1 of
    // them, are m sorted uniforms. (This buffer of m floats is the one allocation of a
    // resampling; systematic and stratified need none.)
    let mut cum: Vec<f64> = Vec::with_capacity(m + 1);
    let mut acc = 0.0;
    for _ in 0..=m {
        let e: f64 = Exp1.sample(rng);
        acc += e;
        cum.push(acc);
    }
    let scale = total / acc;
    walk(weights, m, rng, |k, _| cum[k] * scale, emit);
}

/// One uniform per stratum `[i/N, (i+1)/N)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stratified;

impl Resampler for Stratified {
    fn built_in(&self) -> Option<BuiltIn> {
        Some(BuiltIn(Scheme::Stratified))
    }

    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        let n = weights.len();
        let step = total / n as f64;
        walk(
            weights,
            n,
            rng,
            |k, rng| (k as f64 + rng.random::<f64>()) * step,
            emit,
        );
    }
}

/// One uniform shared by all strata: points `(i + U) / N`. The cheapest scheme.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Systematic;

impl Resampler for Systematic {
    #[inline]
    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        let n = weights.len();
        let step = total / n as f64;
        let u: f64 = rng.random();
        walk(weights, n, rng, |k, _| (k as f64 + u) * step, emit);
    }

    fn built_in(&self) -> Option<BuiltIn> {
        Some(BuiltIn(Scheme::Systematic))
    }
}

/// `floor(N w_i)` copies of each particle, the remainder drawn multinomially from the
/// residual weights (allocates the N residual weights per resampling).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Residual;

impl Resampler for Residual {
    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, mut emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        let n = weights.len();
        if n == 0 {
            return;
        }
        let scale = n as f64 / total;
        let mut residual = Vec::with_capacity(n);
        let mut filled = 0;
        for (i, &w) in weights.iter().enumerate() {
            let expected = w * scale;
            let copies = expected.floor();
            // Rounding can push the sum of floors past n by one: never overrun.
            let k = (copies as usize).min(n - filled);
            for _ in 0..k {
                emit(i, rng);
            }
            filled += k;
            residual.push(expected - copies);
        }
        let rest = n - filled;
        let rtotal: f64 = residual.iter().sum();
        if rest > 0 && rtotal > 0.0 {
            multinomial_with(&residual, rtotal, rest, rng, emit);
        } else {
            // Every residual is ~0 after rounding: give the slots to the heaviest particle.
            let heaviest = (0..n)
                .max_by(|&a, &b| weights[a].total_cmp(&weights[b]))
                .unwrap_or(0);
            for _ in 0..rest {
                emit(heaviest, rng);
            }
        }
    }
}
