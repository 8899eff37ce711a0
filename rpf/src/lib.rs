//! A generic regularized particle filter (RPF).
//!
//! The filter of Musso, Oudjane & Le Gland (2001) as the paper (Zhu et al. 2017, Table 1)
//! uses it: propagate particles through the model, weight by the likelihood, and when the
//! effective sample size falls below a threshold, resample from a *kernel density* fitted
//! to the weighted particles instead of from the discrete set, so that resampled particles
//! stay diverse:
//!
//! 1. `x_k^i ~ p(x_k | x_(k-1)^i)`, `w_k^i ∝ w_(k-1)^i p(z_k | x_k^i)`: linear weights,
//!    each multiplied by `exp(log p - m)` with `m` the running maximum log-likelihood of
//!    the step (a streaming log-sum-exp in one pass), so that no likelihood underflows;
//! 2. `N_eff = (sum w^i)^2 / sum (w^i)^2`;
//! 3. if `N_eff < N_thr`: weighted covariance `S_k` (before resampling), `D_k D_k^T = S_k`
//!    (Cholesky; when `S_k` is singular, a diagonal load growing from `1e-12 tr S_k / D`
//!    until it factors), resample, jitter `x^i* = x^i + h_opt D_k eps^i` with `eps ~`
//!    the kernel, reset the weights.
//!
//! Pluggable parts: a [`Model`], a [`Kernel`] ([`Gaussian`], [`Epanechnikov`]), a
//! [`Resampler`] ([`Multinomial`], [`Stratified`], [`Systematic`], [`Residual`]) and a
//! [`Config`] (particle count, threshold as a fraction of N, bandwidth scale,
//! variance-preserving Liu-West shrinkage).
//!
//! **Two engines, one filter.** [`Rpf`] steps a per-particle [`Model`] with the caller's
//! RNG: the simplest to write and to reason about. [`batch::BatchRpf`] is the fast path: a
//! [`batch::BatchModel`] works on blocks of particles stored coordinate by coordinate,
//! random numbers come in blocks from per-chunk generators seeded from one `u64`, the hot
//! loops run vectorised (AVX-512 or AVX2 detected at run time, a portable fallback
//! otherwise) and large filters use rayon's threads (default feature `parallel`; without
//! it everything runs on the calling thread) with results bit-identical for any thread
//! count. It runs well under a bare bootstrap loop's time per particle-step, and under
//! [`Rpf`]'s (the README has the tables and the command that measures them). A
//! per-particle model runs on the batch engine through [`batch::PerParticle`].
//!
//! **Generic letters.** `D` is the state dimension; states are `SVector<f64, D>` so that
//! the hot loop compiles to scalar code for small `D`. `R` is the caller's random number
//! generator: the library never creates one, and a fixed seed reproduces a run bit for bit.
//!
//! # Example
//! ```
//! use nalgebra::SVector;
//! use rand::{Rng, SeedableRng, rngs::Xoshiro256PlusPlus};
//! use rand_distr::{Distribution, StandardNormal};
//! use regularized_pf::{Config, Gaussian, Model, Rpf, Systematic};
//!
//! /// x_k = x_(k-1) + N(0, 1), z_k = x_k + N(0, 1).
//! struct RandomWalk;
//! impl Model<1> for RandomWalk {
//!     type Observation = f64;
//!     fn initial<R: Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, 1> {
//!         let v: f64 = StandardNormal.sample(rng);
//!         SVector::from([v])
//!     }
//!     fn propagate<R: Rng + ?Sized>(&self, x: &mut SVector<f64, 1>, rng: &mut R) {
//!         let w: f64 = StandardNormal.sample(rng);
//!         x[0] += w;
//!     }
//!     fn log_likelihood(&self, x: &SVector<f64, 1>, z: &f64) -> f64 {
//!         -0.5 * (z - x[0]).powi(2)
//!     }
//! }
//!
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
//! let mut filter = Rpf::new(RandomWalk, Gaussian, Systematic, Config::new(1000)?, &mut rng)?;
//! let report = filter.step(&0.7, &mut rng)?;
//! assert!(report.ess > 0.0 && report.ess <= 1000.0);
//! # Ok::<(), regularized_pf::Error>(())
//! ```
//!
//! # References
//! - C. Musso, N. Oudjane, F. Le Gland, "Improving regularised particle filters", in
//!   *Sequential Monte Carlo Methods in Practice*, Springer 2001, pp. 247-271.
//! - J. Liu, M. West, "Combined parameter and state estimation in simulation-based
//!   filtering", same volume, pp. 197-223 (variance-preserving shrinkage).
// `unsafe` is denied everywhere but in `simd` (calls into functions compiled for the
// AVX2 / AVX-512 features detected at run time); every other module forbids it.
#![cfg_attr(docsrs, feature(doc_cfg))]
#![deny(unsafe_code)]
#![deny(missing_docs)]
#![warn(missing_debug_implementations)]

pub mod batch;
mod error;
pub mod fastmath;
mod filter;
pub mod kernel;
pub mod model;
mod particle_filter;
pub mod resample;
#[allow(unsafe_code)]
mod simd;

pub use error::Error;
pub use filter::{Config, Rpf, StepReport};
pub use kernel::{Epanechnikov, Gaussian, Kernel};
pub use model::Model;
pub use particle_filter::{OwnedRng, ParticleFilter};
pub use resample::{BuiltIn, Multinomial, Resampler, Residual, Stratified, Systematic};

// The crates whose types appear in this crate's signatures, so that users need no
// version match by hand: `regularized_pf::nalgebra::SVector`, `regularized_pf::rand::Rng`.
pub use nalgebra;
pub use rand;

/// The crate README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
