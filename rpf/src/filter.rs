#![forbid(unsafe_code)]

use nalgebra::{SMatrix, SVector};
use rand::Rng;

use crate::{Error, Kernel, Model, Resampler};

/// Filter settings. Build with [`Config::new`] and the `with_*` methods.
///
/// # Example
/// ```
/// let cfg = regularized_pf::Config::new(2000)?.with_threshold(0.3)?.with_shrinkage(true);
/// assert_eq!(cfg.particle_count(), 2000);
/// assert!(regularized_pf::Config::new(0).is_err());
/// assert!(regularized_pf::Config::new(10)?.with_threshold(1.5).is_err());
/// # Ok::<(), regularized_pf::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    particles: usize,
    threshold: f64,
    bandwidth_scale: f64,
    shrinkage: bool,
    covariance_floor: f64,
}

impl Config {
    /// `particles` particles (at least 2), threshold 0.5, bandwidth scale 1, no shrinkage,
    /// covariance floor 0.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for fewer than 2 particles.
    pub fn new(particles: usize) -> Result<Self, Error> {
        if particles < 2 {
            return Err(Error::InvalidSetting {
                name: "particles",
                value: particles as f64,
                reason: "a particle filter needs at least 2 particles",
            });
        }
        Ok(Self {
            particles,
            threshold: 0.5,
            bandwidth_scale: 1.0,
            shrinkage: false,
            covariance_floor: 0.0,
        })
    }

    /// Resample when `N_eff < threshold * N`; `threshold` in (0, 1] (default 0.5). 1 means
    /// resample at every step.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] outside (0, 1].
    pub fn with_threshold(mut self, threshold: f64) -> Result<Self, Error> {
        if !(threshold > 0.0 && threshold <= 1.0) {
            return Err(Error::InvalidSetting {
                name: "threshold",
                value: threshold,
                reason: "the N_eff threshold is a fraction of N in (0, 1]",
            });
        }
        self.threshold = threshold;
        Ok(self)
    }

    /// Multiplies the optimal bandwidth `h_opt` (default 1). 0 turns regularisation off
    /// (a plain bootstrap filter); `h_opt` is optimal only for Gaussian posteriors, and
    /// Musso et al. advise a smaller factor for multimodal ones.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a negative or non-finite scale.
    pub fn with_bandwidth_scale(mut self, scale: f64) -> Result<Self, Error> {
        self.bandwidth_scale = non_negative("bandwidth_scale", scale)?;
        Ok(self)
    }

    /// Liu-West shrinkage (default off): resampled particles are pulled toward the mean,
    /// `x* = m + a (x - m) + h D eps` with `a = sqrt(1 - h^2 var_K)`, so that the jitter
    /// does not inflate the covariance (plain jitter multiplies it by `1 + h^2 var_K`).
    #[must_use]
    pub fn with_shrinkage(mut self, on: bool) -> Self {
        self.shrinkage = on;
        self
    }

    /// Variance (state units squared) added to the diagonal of `S_k` before its Cholesky
    /// factorisation (default 0). Whatever the floor, a singular `S_k` (e.g. all
    /// particles equal) is handled by a diagonal term starting at `1e-12 * trace / D` and
    /// grown tenfold until the factorisation succeeds.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a negative or non-finite floor.
    pub fn with_covariance_floor(mut self, floor: f64) -> Result<Self, Error> {
        self.covariance_floor = non_negative("covariance_floor", floor)?;
        Ok(self)
    }

    /// Number of particles N.
    pub fn particle_count(&self) -> usize {
        self.particles
    }

    /// Number of particles N: the former name of [`particle_count`](Self::particle_count),
    /// which leaves `particles()` to mean the filters' particle states.
    #[deprecated(since = "0.1.0", note = "use `particle_count`")]
    pub fn particles(&self) -> usize {
        self.particle_count()
    }

    /// N_eff threshold as a fraction of N.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Factor on the optimal bandwidth.
    pub fn bandwidth_scale(&self) -> f64 {
        self.bandwidth_scale
    }

    /// Whether Liu-West shrinkage is on.
    pub fn shrinkage(&self) -> bool {
        self.shrinkage
    }

    /// Variance added to the covariance's diagonal before its factorisation.
    pub fn covariance_floor(&self) -> f64 {
        self.covariance_floor
    }
}

/// `value` when finite and >= 0, else [`Error::InvalidSetting`] naming the setting.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, Error> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(Error::InvalidSetting {
            name,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// What one [`Rpf::step`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct StepReport<const D: usize> {
    /// Weighted posterior mean after the update (before any resampling).
    pub mean: SVector<f64, D>,
    /// Weighted posterior covariance after the update (before any resampling).
    pub covariance: SMatrix<f64, D, D>,
    /// Effective sample size `1 / sum w^2` after the update, in [1, N].
    pub ess: f64,
    /// Whether the particles were resampled and jittered in this step.
    pub resampled: bool,
    /// `ln p(z_k | z_(1:k-1))` estimate (up to the model's likelihood constant).
    pub log_evidence: f64,
}

/// The regularized particle filter over a [`Model`] with `D`-dimensional state.
#[derive(Debug, Clone)]
pub struct Rpf<M, K, S, const D: usize> {
    model: M,
    kernel: K,
    resampler: S,
    config: Config,
    /// h = bandwidth_scale * h_opt(N, D), fixed for the filter's life.
    h: f64,
    x: Vec<SVector<f64, D>>,
    /// Linear weights, relative: particle i's normalised weight is `w[i] / w_sum`.
    w: Vec<f64>,
    w_sum: f64,
    /// Running log-evidence `ln p(z_1:k)`, see [`Rpf::log_evidence`].
    log_norm: f64,
    /// (index, previous max) each time the running maximum grew during a step.
    segments: Vec<(usize, f64)>,
    /// Scratch for resampling, reused: with systematic or stratified resampling a step
    /// allocates nothing.
    x_next: Vec<SVector<f64, D>>,
}

impl<M, K, S, const D: usize> Rpf<M, K, S, D>
where
    M: Model<D>,
    K: Kernel,
    S: Resampler,
{
    /// Draws `config.particle_count()` particles from the model's prior, equal weights.
    ///
    /// # Errors
    /// [`Error::NonFiniteParticle`] when the prior draw is not finite, [`Error::Allocation`]
    /// when the particle arrays do not fit in memory.
    pub fn new<R: Rng + ?Sized>(
        model: M,
        kernel: K,
        resampler: S,
        config: Config,
        rng: &mut R,
    ) -> Result<Self, Error> {
        let n = config.particles;
        // Three arrays (particles, their resampled copy, weights), reserved fallibly: an
        // impossible particle count is an error, not an abort.
        let bytes = n.saturating_mul(2 * size_of::<SVector<f64, D>>() + size_of::<f64>());
        let too_big = |_| Error::Allocation {
            particles: n,
            bytes,
        };
        let mut x = Vec::new();
        x.try_reserve_exact(n).map_err(too_big)?;
        let mut x_next = Vec::new();
        x_next.try_reserve_exact(n).map_err(too_big)?;
        let mut w = Vec::new();
        w.try_reserve_exact(n).map_err(too_big)?;
        for i in 0..n {
            let p = model.initial(rng);
            if !p.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFiniteParticle { particle: i });
            }
            x.push(p);
        }
        let h = config.bandwidth_scale * kernel.optimal_bandwidth(n, D);
        x_next.extend_from_slice(&x);
        w.resize(n, 1.0);
        Ok(Self {
            model,
            kernel,
            resampler,
            config,
            h,
            x_next,
            x,
            w,
            w_sum: n as f64,
            log_norm: 0.0,
            segments: Vec::with_capacity(64),
        })
    }

    /// The error of a step whose weights sum to zero, NaN or infinity (`m`: the largest
    /// log-likelihood seen); the weights are reset to equal.
    fn weight_failure(&mut self, m: f64) -> Error {
        let n = self.x.len();
        let particle = (0..n).find(|&i| !self.w[i].is_finite());
        self.reset_weights();
        match particle {
            Some(particle) => Error::NanLikelihood { particle },
            None if m == f64::INFINITY => Error::NanLikelihood { particle: 0 },
            None => Error::AllZeroLikelihood { particles: n },
        }
    }

    /// The error of a step whose model propagated a particle to NaN or infinity; the
    /// weights are reset to equal.
    fn particle_failure(&mut self) -> Error {
        let particle = (0..self.x.len())
            .find(|&i| !self.x[i].iter().all(|v| v.is_finite()))
            .unwrap_or(0);
        self.reset_weights();
        Error::NonFiniteParticle { particle }
    }

    /// Brings the weights written under an earlier running maximum to the final one `m`:
    /// the stretch before segment `(end, m_old)` was written under `m_old`.
    fn rescale_segments(&mut self, m: f64) {
        let mut start = 0;
        for &(end, m_old) in &self.segments {
            let factor = (m_old - m).exp();
            self.w[start..end].iter_mut().for_each(|w| *w *= factor);
            start = end;
        }
    }

    /// One filter step with observation `z` (paper Table 1, steps 1-6).
    ///
    /// # Errors
    /// [`Error::NanLikelihood`] (NaN or +inf log-likelihood), [`Error::AllZeroLikelihood`],
    /// [`Error::ResamplerContract`] (a user's [`Resampler`] emitted other than N in-range
    /// ancestors; the particles are then left as propagated). On error the particles have been propagated but the observation is dropped: the
    /// weights are reset to equal, so the filter stays usable (its state holds no NaN).
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        z: &M::Observation,
        rng: &mut R,
    ) -> Result<StepReport<D>, Error> {
        let n = self.x.len();
        // One pass over two arrays (particles, linear weights), as lean as a bare bootstrap
        // filter: propagate in place, multiply each weight by exp(ll - m) with m the running
        // maximum log-likelihood (a streaming log-sum-exp), and accumulate the weight sums
        // and moments. When m grows (about ln N times per step) the accumulators are
        // rescaled and the segment of weights written under the old m is recorded, to be
        // rescaled after the loop. Two passes (max, then exp) over log weights, or log
        // weights with an online max (resampling then needs a second exp pass), were
        // both slower (docs/results.md, "The batch engine's choices").
        // Moments are taken about a fixed shift point (the first particle before
        // propagation) so that a large offset (a level of 32768 counts) loses no precision.
        let c = self.x[0];
        // f64::MIN rather than -inf: exp(-inf - MIN) = 0 where exp(-inf - -inf) = NaN.
        let mut m = f64::MIN;
        let (mut s, mut s2) = (0.0, 0.0);
        let mut m1 = SVector::<f64, D>::zeros();
        let mut m2 = SMatrix::<f64, D, D>::zeros();
        self.segments.clear();
        for i in 0..n {
            let xi = &mut self.x[i];
            self.model.propagate(xi, rng);
            let ll = self.model.log_likelihood(xi, z);
            if ll > m {
                let scale = (m - ll).exp();
                s *= scale;
                s2 *= scale * scale;
                m1 *= scale;
                m2 *= scale;
                self.segments.push((i, m));
                m = ll;
            }
            // NaN and +inf propagate into s (inf - inf = NaN); checked once after the loop.
            let wi = self.w[i] * (ll - m).exp();
            self.w[i] = wi;
            s += wi;
            s2 += wi * wi;
            let d = *xi - c;
            let wd = d * wi;
            m1 += wd;
            m2 += wd * d.transpose();
        }
        if !(s > 0.0 && s < f64::INFINITY) {
            return Err(self.weight_failure(m));
        }
        self.rescale_segments(m);
        let d1 = m1 / s;
        let mean = c + d1;
        if !mean.iter().chain(m2.iter()).all(|v| v.is_finite()) {
            return Err(self.particle_failure());
        }
        let mut covariance = m2 / s - d1 * d1.transpose();
        covariance = (covariance + covariance.transpose()) * 0.5;
        let log_evidence = m + s.ln() - self.w_sum.ln();
        self.w_sum = s;
        let ess = s * s / s2;
        // Threshold 1 means "every step", also when all weights are equal (ESS = N).
        let resampled = self.config.threshold >= 1.0 || ess < self.config.threshold * n as f64;
        if resampled {
            self.regularised_resample(&mean, &covariance, rng)?;
        } else if s < 1e-200 {
            // Keep the weights well inside the range of f64.
            self.w.iter_mut().for_each(|w| *w /= s);
            self.w_sum = 1.0;
        }
        // Only a step that succeeded adds to the evidence (a resampler that broke its
        // contract fails the step).
        self.log_norm += log_evidence;
        Ok(StepReport {
            mean,
            covariance,
            ess,
            resampled,
            log_evidence,
        })
    }

    fn reset_weights(&mut self) {
        self.w.iter_mut().for_each(|w| *w = 1.0);
        self.w_sum = self.w.len() as f64;
    }

    /// Resample by `self.w` (sum `self.w_sum`) and jitter with the kernel scaled by
    /// `h D_k`, in one loop (the resampler streams ancestors). A resampler that breaks
    /// its contract (N ancestors, each < N) leaves the particles as they were.
    fn regularised_resample<R: Rng + ?Sized>(
        &mut self,
        mean: &SVector<f64, D>,
        covariance: &SMatrix<f64, D, D>,
        rng: &mut R,
    ) -> Result<(), Error> {
        let h = self.h;
        let dk = if h > 0.0 {
            square_root(covariance, self.config.covariance_floor) * h
        } else {
            SMatrix::zeros()
        };
        let a = if self.config.shrinkage && h > 0.0 {
            (1.0 - h * h * self.kernel.variance(D)).max(0.0).sqrt()
        } else {
            1.0
        };
        let Self {
            x,
            x_next,
            w,
            w_sum,
            kernel,
            resampler,
            ..
        } = self;
        let n = x.len();
        // The contract is checked in the loop (two predictable branches) so that a user's
        // resampler cannot index out of bounds or leave stale particles.
        let mut j = 0;
        let mut bad_ancestor = None;
        if h > 0.0 {
            resampler.resample_with(w, *w_sum, rng, |i, rng| {
                if j >= n || i >= n {
                    bad_ancestor = bad_ancestor.or((i >= n).then_some(i));
                    j += 1;
                    return;
                }
                let parent = x[i];
                let base = if a < 1.0 {
                    mean + (parent - mean) * a
                } else {
                    parent
                };
                x_next[j] = base + dk * kernel.sample::<D, R>(rng);
                j += 1;
            });
        } else {
            resampler.resample_with(w, *w_sum, rng, |i, _| {
                if j >= n || i >= n {
                    bad_ancestor = bad_ancestor.or((i >= n).then_some(i));
                    j += 1;
                    return;
                }
                x_next[j] = x[i];
                j += 1;
            });
        }
        self.reset_weights();
        if j != n || bad_ancestor.is_some() {
            return Err(Error::ResamplerContract {
                emitted: j,
                particles: n,
                bad_ancestor,
            });
        }
        std::mem::swap(&mut self.x, &mut self.x_next);
        Ok(())
    }

    /// The particles (state units).
    pub fn particles(&self) -> &[SVector<f64, D>] {
        &self.x
    }

    /// Normalised weights, summing to 1 (allocates).
    pub fn weights(&self) -> Vec<f64> {
        self.w.iter().map(|w| w / self.w_sum).collect()
    }

    /// Total log-evidence `ln p(z_1:k)` of the observations so far (sum of the steps'
    /// increments, up to the model's likelihood constant): compares models or tunes
    /// parameters by marginal likelihood. Failed steps add nothing.
    pub fn log_evidence(&self) -> f64 {
        self.log_norm
    }

    /// The regularisation bandwidth in use, `bandwidth_scale * h_opt(N, D)`.
    pub fn bandwidth(&self) -> f64 {
        self.h
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The settings.
    pub fn config(&self) -> &Config {
        &self.config
    }
}

/// A lower-triangular `D` with `D D^T = S + floor I` for a symmetric positive
/// semi-definite `S`. When the Cholesky factorisation fails (singular `S`: all particles
/// equal, or collinear), a diagonal floor starting at `1e-12 * trace / D` is grown tenfold
/// until it succeeds. (Eigenvalue clipping would need `DimSub` bounds on `D` that leak into
/// every user's signature; the floor changes `S` by as little.)
pub(crate) fn square_root<const D: usize>(
    s: &SMatrix<f64, D, D>,
    floor: f64,
) -> SMatrix<f64, D, D> {
    let id = SMatrix::<f64, D, D>::identity();
    if let Some(ch) = (s + id * floor).cholesky() {
        return ch.l();
    }
    let mut extra = (1e-12 * s.trace().abs() / D as f64).max(floor).max(1e-300);
    for _ in 0..400 {
        if let Some(ch) = (s + id * extra).cholesky() {
            return ch.l();
        }
        extra *= 10.0;
    }
    // Only reachable for a non-finite S, which `step` rejects before resampling.
    SMatrix::zeros()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_root_of_singular_matrices() {
        let zero = SMatrix::<f64, 2, 2>::zeros();
        let d = square_root(&zero, 0.0);
        assert!(d.iter().all(|v| v.is_finite()));
        let rank1 = SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0);
        let d = square_root(&rank1, 0.0);
        assert!((d * d.transpose() - rank1).norm() < 1e-9);
        let spd = SMatrix::<f64, 2, 2>::new(2.0, 0.5, 0.5, 1.0);
        let d = square_root(&spd, 0.0);
        assert!((d * d.transpose() - spd).norm() < 1e-12);
    }
}
