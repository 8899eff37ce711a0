//! One filter trait for both engines, so that a user switches between the reference
//! filter ([`Rpf`]) and the batch engine ([`BatchRpf`](crate::batch::BatchRpf)) by changing
//! the line that builds it.

#![forbid(unsafe_code)]

use std::borrow::Cow;

use nalgebra::SVector;
use rand::{Rng, SeedableRng, rngs::Xoshiro256PlusPlus};

use crate::{
    Error, Kernel, Model, Resampler, Rpf, StepReport,
    batch::{BatchModel, BatchRpf},
};

/// What every particle filter of this crate does. States are `D`-vectors in the model's
/// units; weights are normalised (they sum to 1).
///
/// # Example
/// ```
/// use regularized_pf::{Config, Gaussian, ParticleFilter, Rpf, Systematic, batch::BatchRpf, model::RandomWalk};
/// use regularized_pf::nalgebra::SVector;
/// fn track<F: ParticleFilter<1, Observation = SVector<f64, 1>>>(f: &mut F) -> f64 {
///     for z in [0.1, 0.3, 0.2] {
///         f.step(&SVector::from([z])).unwrap();
///     }
///     f.estimate()[0]
/// }
/// let model = RandomWalk::<1>::new(1.0, 0.5)?;
/// let cfg = Config::new(2000)?;
/// // The same code on either engine: only the constructor differs.
/// let a = track(&mut Rpf::seed_from_u64(model.clone(), Gaussian, Systematic, cfg.clone(), 1)?);
/// let b = track(&mut BatchRpf::seed_from_u64(model, Gaussian, Systematic, cfg, 1)?);
/// assert!((a - b).abs() < 0.1);
/// # Ok::<(), regularized_pf::Error>(())
/// ```
pub trait ParticleFilter<const D: usize> {
    /// The observation type.
    type Observation: ?Sized;

    /// One step: propagate, weight by the observation `z`, resample when the effective
    /// sample size falls below the threshold.
    ///
    /// # Errors
    /// The engine's: a likelihood that is NaN or zero for every particle, a non-finite
    /// particle, a resampler that breaks its contract. A failed step adds nothing to the
    /// log-evidence.
    fn step(&mut self, z: &Self::Observation) -> Result<StepReport<D>, Error>;

    /// The particles (state units): borrowed from an engine that stores them as vectors
    /// ([`Rpf`]), gathered from one that stores them coordinate by coordinate
    /// ([`BatchRpf`]). `.into_owned()` gives a `Vec`.
    fn particles(&self) -> Cow<'_, [SVector<f64, D>]>;

    /// Normalised weights, summing to 1.
    fn weights(&self) -> Vec<f64>;

    /// The weighted mean of the particles (state units).
    fn estimate(&self) -> SVector<f64, D> {
        self.particles()
            .iter()
            .zip(self.weights())
            .map(|(x, w)| x * w)
            .sum()
    }

    /// Total log-evidence `ln p(z_1:k)` of the steps so far.
    fn log_evidence(&self) -> f64;

    /// Kernel bandwidth `h` (dimensionless, times the covariance's square root).
    fn bandwidth(&self) -> f64;
}

/// An [`Rpf`] with its own random number generator, so that it steps without one being
/// passed (what [`ParticleFilter`] needs): made by [`Rpf::seed_from_u64`] or
/// [`Rpf::from_rng`]. The filter and the generator stay reachable.
#[derive(Debug, Clone)]
pub struct OwnedRng<F, R> {
    /// The filter.
    pub filter: F,
    /// Its generator.
    pub rng: R,
}

impl<M, K, S, const D: usize> Rpf<M, K, S, D>
where
    M: Model<D>,
    K: Kernel,
    S: Resampler,
{
    /// A filter with its own generator (`Xoshiro256PlusPlus` seeded with `seed`), as
    /// rand's `SeedableRng::seed_from_u64`; see [`Rpf::new`] for the rest.
    ///
    /// # Errors
    /// As [`Rpf::new`].
    pub fn seed_from_u64(
        model: M,
        kernel: K,
        resampler: S,
        config: crate::Config,
        seed: u64,
    ) -> Result<OwnedRng<Self, Xoshiro256PlusPlus>, Error> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let filter = Self::new(model, kernel, resampler, config, &mut rng)?;
        Ok(OwnedRng { filter, rng })
    }

    /// A filter whose own generator is seeded from `rng`, as rand's
    /// `SeedableRng::from_rng`.
    ///
    /// # Errors
    /// As [`Rpf::new`].
    pub fn from_rng<R: Rng + ?Sized>(
        model: M,
        kernel: K,
        resampler: S,
        config: crate::Config,
        rng: &mut R,
    ) -> Result<OwnedRng<Self, Xoshiro256PlusPlus>, Error> {
        Self::seed_from_u64(model, kernel, resampler, config, rng.next_u64())
    }
}

impl<M, K, S, R, const D: usize> ParticleFilter<D> for OwnedRng<Rpf<M, K, S, D>, R>
where
    M: Model<D>,
    K: Kernel,
    S: Resampler,
    R: Rng,
{
    type Observation = M::Observation;

    fn step(&mut self, z: &M::Observation) -> Result<StepReport<D>, Error> {
        self.filter.step(z, &mut self.rng)
    }

    fn particles(&self) -> Cow<'_, [SVector<f64, D>]> {
        Cow::Borrowed(self.filter.particles())
    }

    fn weights(&self) -> Vec<f64> {
        self.filter.weights()
    }

    fn log_evidence(&self) -> f64 {
        self.filter.log_evidence()
    }

    fn bandwidth(&self) -> f64 {
        self.filter.bandwidth()
    }
}

impl<M, K, S, const D: usize> BatchRpf<M, K, S, D>
where
    M: BatchModel<D> + Sync,
    K: Kernel + Sync,
    S: Resampler,
{
    /// [`BatchRpf::new`] under rand's name: every random number comes from `seed`.
    ///
    /// # Errors
    /// As [`BatchRpf::new`].
    pub fn seed_from_u64(
        model: M,
        kernel: K,
        resampler: S,
        config: crate::Config,
        seed: u64,
    ) -> Result<Self, Error> {
        Self::new(model, kernel, resampler, config, seed)
    }
}

impl<M, K, S, const D: usize> ParticleFilter<D> for BatchRpf<M, K, S, D>
where
    M: BatchModel<D> + Sync,
    K: Kernel + Sync,
    S: Resampler,
{
    type Observation = M::Observation;

    fn step(&mut self, z: &M::Observation) -> Result<StepReport<D>, Error> {
        BatchRpf::step(self, z)
    }

    fn particles(&self) -> Cow<'_, [SVector<f64, D>]> {
        Cow::Owned(BatchRpf::particles(self))
    }

    fn weights(&self) -> Vec<f64> {
        BatchRpf::weights(self)
    }

    fn log_evidence(&self) -> f64 {
        BatchRpf::log_evidence(self)
    }

    fn bandwidth(&self) -> f64 {
        BatchRpf::bandwidth(self)
    }
}
