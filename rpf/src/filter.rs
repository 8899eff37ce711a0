use nalgebra::{SMatrix, SVector};
use rand::Rng;

use crate::{Error, Kernel, Model, Resampler};

/// Filter settings. Build with [`Config::new`] and the `with_*` methods.
///
/// # Example
/// ```
/// let cfg = rpf::Config::new(2000)?.with_threshold(0.3)?.with_shrinkage(true);
/// assert_eq!(cfg.particles(), 2000);
/// assert!(rpf::Config::new(0).is_err());
/// assert!(rpf::Config::new(10)?.with_threshold(1.5).is_err());
/// # Ok::<(), rpf::Error>(())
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
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(Error::InvalidSetting {
                name: "bandwidth_scale",
                value: scale,
                reason: "must be finite and >= 0",
            });
        }
        self.bandwidth_scale = scale;
        Ok(self)
    }

    /// Liu-West shrinkage (default off): resampled particles are pulled toward the mean,
    /// `x* = m + a (x - m) + h D eps` with `a = sqrt(1 - h^2 var_K)`, so that the jitter
    /// does not inflate the covariance (plain jitter multiplies it by `1 + h^2 var_K`).
    pub fn with_shrinkage(mut self, on: bool) -> Self {
        self.shrinkage = on;
        self
    }

    /// Variance (state units squared) added to the diagonal of `S_k` before its Cholesky
    /// factorisation (default 0). With 0, a singular `S_k` (e.g. all particles equal) is
    /// handled by clipping its eigenvalues at `1e-12 * trace / D`.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a negative or non-finite floor.
    pub fn with_covariance_floor(mut self, floor: f64) -> Result<Self, Error> {
        if !(floor >= 0.0 && floor.is_finite()) {
            return Err(Error::InvalidSetting {
                name: "covariance_floor",
                value: floor,
                reason: "must be finite and >= 0",
            });
        }
        self.covariance_floor = floor;
        Ok(self)
    }

    /// Number of particles.
    pub fn particles(&self) -> usize {
        self.particles
    }

    /// N_eff threshold as a fraction of N.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }
}

/// What one [`Rpf::step`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// Unnormalised log weights; `log_norm = ln sum exp(log_w)`.
    log_w: Vec<f64>,
    log_norm: f64,
    // Scratch buffers, reused every step so that the hot loop never allocates.
    x_next: Vec<SVector<f64, D>>,
    log_w_next: Vec<f64>,
    w: Vec<f64>,
    ancestors: Vec<usize>,
}

impl<M, K, S, const D: usize> Rpf<M, K, S, D>
where
    M: Model<D>,
    K: Kernel,
    S: Resampler,
{
    /// Draws `config.particles()` particles from the model's prior, equal weights.
    ///
    /// # Errors
    /// [`Error::NonFiniteParticle`] when the prior draw is not finite.
    pub fn new<R: Rng + ?Sized>(model: M, kernel: K, resampler: S, config: Config, rng: &mut R) -> Result<Self, Error> {
        let n = config.particles;
        let mut x = Vec::with_capacity(n);
        for i in 0..n {
            let p = model.initial(rng);
            if !p.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFiniteParticle { particle: i });
            }
            x.push(p);
        }
        let h = config.bandwidth_scale * kernel.optimal_bandwidth(n, D);
        Ok(Self {
            model,
            kernel,
            resampler,
            config,
            h,
            x_next: x.clone(),
            x,
            log_w: vec![0.0; n],
            log_norm: (n as f64).ln(),
            log_w_next: vec![0.0; n],
            w: vec![0.0; n],
            ancestors: Vec::with_capacity(n),
        })
    }

    /// One filter step with observation `z` (paper Table 1, steps 1-6).
    ///
    /// # Errors
    /// [`Error::NanLikelihood`] (NaN or +inf log-likelihood), [`Error::AllZeroLikelihood`].
    /// On error the filter is unchanged.
    pub fn step<R: Rng + ?Sized>(&mut self, z: &M::Observation, rng: &mut R) -> Result<StepReport<D>, Error> {
        let n = self.x.len();
        // Pass 1: propagate into the scratch buffer, new log weights, running maximum.
        let mut max = f64::NEG_INFINITY;
        let mut bad = false;
        for i in 0..n {
            let mut xi = self.x[i];
            self.model.propagate(&mut xi, rng);
            let lw = self.log_w[i] + self.model.log_likelihood(&xi, z);
            // NaN and +inf both fail `lw < inf`; one branch-free flag instead of a search.
            bad |= !(lw < f64::INFINITY);
            max = max.max(lw);
            self.x_next[i] = xi;
            self.log_w_next[i] = lw;
        }
        if bad {
            let particle = self.log_w_next.iter().position(|v| !(*v < f64::INFINITY)).unwrap_or(0);
            return Err(Error::NanLikelihood { particle });
        }
        if max == f64::NEG_INFINITY {
            return Err(Error::AllZeroLikelihood { particles: n });
        }
        // Pass 2: weights, their sums, and moments about a shift point (the first particle)
        // so that a large offset (a level of 32768 counts) loses no precision.
        let c = self.x_next[0];
        let (mut s, mut s2) = (0.0, 0.0);
        let mut m1 = SVector::<f64, D>::zeros();
        let mut m2 = SMatrix::<f64, D, D>::zeros();
        for i in 0..n {
            let wi = (self.log_w_next[i] - max).exp();
            self.w[i] = wi;
            s += wi;
            s2 += wi * wi;
            let d = self.x_next[i] - c;
            m1 += d * wi;
            m2 += (d * wi) * d.transpose();
        }
        let d1 = m1 / s;
        let mean = c + d1;
        let mut covariance = m2 / s - d1 * d1.transpose();
        covariance = (covariance + covariance.transpose()) * 0.5;
        let total = max + s.ln();
        let log_evidence = total - self.log_norm;
        let ess = s * s / s2;
        std::mem::swap(&mut self.x, &mut self.x_next);
        std::mem::swap(&mut self.log_w, &mut self.log_w_next);
        self.log_norm = total;
        if self.log_norm.abs() > 600.0 {
            // Keep the log weights near 0 so their differences stay exact.
            let shift = self.log_norm;
            self.log_w.iter_mut().for_each(|v| *v -= shift);
            self.log_norm = 0.0;
        }
        let resampled = ess < self.config.threshold * n as f64;
        if resampled {
            self.regularised_resample(&mean, &covariance, s, rng);
        }
        Ok(StepReport {
            mean,
            covariance,
            ess,
            resampled,
            log_evidence,
        })
    }

    /// Resample by `self.w` (sum `total`) and jitter with the kernel scaled by `h D`.
    fn regularised_resample<R: Rng + ?Sized>(
        &mut self,
        mean: &SVector<f64, D>,
        covariance: &SMatrix<f64, D, D>,
        total: f64,
        rng: &mut R,
    ) {
        let n = self.x.len();
        self.resampler.resample(&self.w, total, &mut self.ancestors, rng);
        let h = self.h;
        if h > 0.0 {
            let dk = square_root(covariance, self.config.covariance_floor) * h;
            let var_k = self.kernel.variance(D);
            let a = if self.config.shrinkage {
                (1.0 - h * h * var_k).max(0.0).sqrt()
            } else {
                1.0
            };
            for j in 0..n {
                let parent = self.x[self.ancestors[j]];
                let base = if a < 1.0 { mean + (parent - mean) * a } else { parent };
                self.x_next[j] = base + dk * self.kernel.sample::<D, R>(rng);
            }
        } else {
            for j in 0..n {
                self.x_next[j] = self.x[self.ancestors[j]];
            }
        }
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.log_w.iter_mut().for_each(|v| *v = 0.0);
        self.log_norm = (n as f64).ln();
    }

    /// The particles (state units).
    pub fn particles(&self) -> &[SVector<f64, D>] {
        &self.x
    }

    /// Normalised weights, summing to 1 (allocates).
    pub fn weights(&self) -> Vec<f64> {
        self.log_w.iter().map(|lw| (lw - self.log_norm).exp()).collect()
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
fn square_root<const D: usize>(s: &SMatrix<f64, D, D>, floor: f64) -> SMatrix<f64, D, D> {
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
    // Only reachable for a non-finite S, which pass 2 cannot produce from finite weights.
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
