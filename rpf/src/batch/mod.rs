//! The batched, vectorised engine: [`BatchRpf`] over a [`BatchModel`].
//!
//! The same filter as [`Rpf`](crate::Rpf) (propagate, weigh, `N_eff`, regularised
//! resampling with the kernel scaled by `h_opt D_k`, optional Liu-West shrinkage), laid
//! out for the machine:
//! - **structure of arrays**: particles are stored coordinate by coordinate in fixed
//!   chunks of [`CHUNK`] particles (one coordinate column of a chunk is 8 KiB, so a chunk
//!   stays in L1 through a step); only the particles (twice), the weights and the
//!   ancestors are N long: log-likelihoods, kernel draws and the children's ends live in
//!   one scratch buffer per thread, reused chunk after chunk;
//! - **block random numbers**: each chunk owns a [`Noise`], eight xoshiro256++ streams with
//!   a branch-free single-precision Box-Muller;
//! - **branch-free arithmetic**: the polynomial [`fastmath`](crate::fastmath) `exp`; one
//!   maximum log-likelihood per chunk instead of a running-maximum branch per particle;
//!   weight sums and first and second moments in lane accumulators;
//! - **branch-free systematic and stratified resampling** run chunk by chunk, then the
//!   copy and jitter as a separate gather pass;
//! - **explicit SIMD**: the hot loops run compiled for AVX-512 or AVX2 + FMA when the CPU
//!   has them (runtime detection), else portable ([`Simd`]);
//! - **threads**: chunks are mapped onto rayon's threads from [`PARALLEL_MIN`] particles
//!   ([`Parallel`]; default feature `parallel`, without which every mode runs on the
//!   calling thread). Every chunk draws from its own stream and the chunk sums are combined
//!   in chunk order, so **a seed gives bit-identical states and weights whatever the
//!   number of threads** (and whatever the SIMD level).
//!
//! Kernels, resamplers, the threshold and shrinkage stay pluggable: the Gaussian and
//! Epanechnikov kernels draw in bulk ([`Kernel::fill_batch`](crate::Kernel::fill_batch)),
//! a user's kernel is drawn one particle at a time through the same trait; the systematic
//! and stratified resamplers run chunk by chunk in parallel
//! ([`Resampler::built_in`](crate::Resampler::built_in), which only this crate's schemes
//! answer), the other schemes (and a user's) run sequentially through
//! [`Resampler::resample_with`](crate::Resampler::resample_with) on the flattened weights.
//!
//! A per-particle [`Model`] runs on the engine through [`PerParticle`].
//!
//! # Example: a batch model
//! ```
//! use regularized_pf::batch::{BatchModel, BatchRpf, Noise};
//! use regularized_pf::{Config, Gaussian, Systematic};
//!
//! /// x_k = x_(k-1) + N(0, 0.1^2), z_k = x_k + N(0, 1): a slowly moving level.
//! struct Level;
//! impl BatchModel<1> for Level {
//!     type Observation = f64;
//!     fn initial(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
//!         noise.fill_normals(x); // prior N(0, 1)
//!     }
//!     #[inline] // compiled into the engine's AVX-512 / AVX2 code
//!     fn propagate(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
//!         noise.add_scaled_normals(x, 0.1);
//!     }
//!     #[inline]
//!     fn weigh(&self, [x]: [&[f64]; 1], z: &f64, out: &mut [f64]) {
//!         for (o, &xi) in out.iter_mut().zip(x) {
//!             *o = -0.5 * (z - xi) * (z - xi); // ln p(z | x) up to a constant
//!         }
//!     }
//! }
//!
//! let mut f = BatchRpf::new(Level, Gaussian, Systematic, Config::new(4000)?, 42)?;
//! for _ in 0..50 {
//!     f.step(&1.0)?;
//! }
//! let r = f.step(&1.0)?;
//! assert!((r.mean[0] - 1.0).abs() < 0.3);
//! # Ok::<(), regularized_pf::Error>(())
//! ```

#![forbid(unsafe_code)]

mod engine;
mod noise;

use nalgebra::SVector;

pub use self::engine::{BatchRpf, CHUNK, PARALLEL_MIN, Parallel};
pub use self::noise::Noise;
use crate::Model;
pub use crate::simd::Simd;

/// What [`BatchModel::weigh`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Weights {
    /// `ln p(z | x)` up to a constant (`-inf` for impossible), the general form.
    Log,
    /// `p(z | x)` itself, finite and >= 0 (up to a constant factor), for a model whose
    /// density is cheaper than its logarithm (a Student-t with nu = 4 is
    /// `(1 + r^2 / 4 s^2)^-2.5`: a square root and a division, no `ln` and `exp`).
    Linear,
}

/// A state-space model evaluated on blocks of particles (the batch engine's fast path).
///
/// State coordinate `r` of a block of particles is the slice `x[r]`; all `D` slices
/// have the block's length. Random numbers come from the chunk's [`Noise`], which fills
/// whole slices with normals or uniforms (and is a [`rand::Rng`] for anything else).
///
/// Mark `propagate` and `weigh` `#[inline]` (or `#[inline(always)]`): the engine runs
/// them inside functions compiled for AVX2 or AVX-512, and only code inlined there is
/// vectorised for those. ([`Noise`]'s normals are made at the detected level either way.)
pub trait BatchModel<const D: usize>: Sync {
    /// The observation type `z_k`.
    type Observation: Sync + ?Sized;

    /// What [`weigh`](Self::weigh) writes (default [`Weights::Log`]).
    const WEIGHTS: Weights = Weights::Log;

    /// Fills the block with draws from the prior `p(x_0)`.
    fn initial(&self, x: [&mut [f64]; D], noise: &mut Noise);

    /// Replaces each particle of the block by a draw from `p(x_k | x_(k-1))`.
    fn propagate(&self, x: [&mut [f64]; D], noise: &mut Noise);

    /// Writes each particle's `ln p(z | x)` (or `p(z | x)`, see [`Self::WEIGHTS`]) into
    /// `out`, as long as the block. NaN or `+inf` make the step an error.
    fn weigh(&self, x: [&[f64]; D], z: &Self::Observation, out: &mut [f64]);
}

/// Runs a per-particle [`Model`] on the batch engine: each particle is gathered into an
/// `SVector`, propagated with the chunk's [`Noise`] as its RNG and written back. As fast
/// as [`Rpf`](crate::Rpf) or faster (the weights, resampling and jitter are batched, and
/// it runs on threads); a [`BatchModel`] is faster still.
///
/// # Example
/// ```
/// use regularized_pf::batch::{BatchRpf, PerParticle};
/// use regularized_pf::{Config, Gaussian, Stratified, model::RandomWalk};
/// let model = PerParticle(RandomWalk::<2>::new(1.0, 1.0)?);
/// let mut f = BatchRpf::new(model, Gaussian, Stratified, Config::new(500)?, 1)?;
/// let r = f.step(&nalgebra::SVector::<f64, 2>::new(0.5, -0.5))?;
/// assert!(r.ess > 0.0 && r.ess <= 500.0);
/// # Ok::<(), regularized_pf::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerParticle<M>(pub M);

impl<M, const D: usize> BatchModel<D> for PerParticle<M>
where
    M: Model<D> + Sync,
    M::Observation: Sync,
{
    type Observation = M::Observation;

    fn initial(&self, x: [&mut [f64]; D], noise: &mut Noise) {
        for i in 0..x[0].len() {
            let v = self.0.initial(noise);
            for r in 0..D {
                x[r][i] = v[r];
            }
        }
    }

    fn propagate(&self, x: [&mut [f64]; D], noise: &mut Noise) {
        for i in 0..x[0].len() {
            let mut v = SVector::<f64, D>::from_fn(|r, _| x[r][i]);
            self.0.propagate(&mut v, noise);
            for r in 0..D {
                x[r][i] = v[r];
            }
        }
    }

    fn weigh(&self, x: [&[f64]; D], z: &M::Observation, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let v = SVector::<f64, D>::from_fn(|r, _| x[r][i]);
            *o = self.0.log_likelihood(&v, z);
        }
    }
}
