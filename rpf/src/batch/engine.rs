//! [`BatchRpf`]: the chunked structure-of-arrays filter.

use nalgebra::{SMatrix, SVector};
#[cfg(feature = "parallel")]
use rayon::prelude::*;

use super::{BatchModel, Noise, Weights};
use crate::fastmath::{self, Arith};
use crate::filter::{StepReport, square_root};
use crate::resample::Scheme;
use crate::simd::{self, Level, Simd, Task};
use crate::{Config, Error, Kernel, Resampler};
use rand::RngExt;
use std::sync::Mutex;

/// Particles per chunk: the unit of work, of random streams and of thread scheduling.
/// Fixed (not derived from the thread count) so that results do not depend on threads.
/// 1024 keeps a chunk's coordinate columns, weights and log-likelihoods (8 KiB each) in a
/// 32 KiB L1 cache for D <= 2.
pub const CHUNK: usize = 1024;

/// Below this many particles [`Parallel::Auto`] stays on one thread. Two chunks are the
/// least that can be split, and two threads already pay there (measured with the
/// `throughput` example; docs/results.md, "The batch engine's choices"). A
/// caller that runs many filters side by side (as the prefilter does, one per series)
/// should pass [`Parallel::Never`] and parallelise over the filters instead.
pub const PARALLEL_MIN: usize = 2 * CHUNK;

/// Lane accumulators per sum: enough independent additions to fill the pipelines (one
/// AVX-512 or two AVX2 registers).
const LANES: usize = 8;

/// When the filter uses rayon's threads (the current pool: use
/// `rayon::ThreadPool::install` to pick their number).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Parallel {
    /// Threads from [`PARALLEL_MIN`] particles on (default).
    #[default]
    Auto,
    /// Always one thread.
    Never,
    /// Threads whenever there is more than one chunk.
    Always,
}

/// Per-chunk weight sums, relative to the chunk's scale: `s = sum w`, `s2 = sum w^2`,
/// moments of `x - shift`.
#[derive(Debug, Clone, Copy)]
struct Sums<const D: usize> {
    s: f64,
    s2: f64,
    m1: [f64; D],
    m2: [[f64; D]; D],
}

impl<const D: usize> Sums<D> {
    const ZERO: Self = Self {
        s: 0.0,
        s2: 0.0,
        m1: [0.0; D],
        m2: [[0.0; D]; D],
    };
}

/// What a chunk owns: its random stream, its weight scale and sums, whether its weights
/// are equal. (Its scratch is the thread's: [`Scratch`].)
#[derive(Debug, Clone)]
struct Chunk<const D: usize> {
    /// Number of real particles (CHUNK except in the last chunk).
    len: usize,
    noise: Noise,
    /// The chunk's weights are `w_i exp(log_scale)`.
    log_scale: f64,
    sums: Sums<D>,
    /// `exp(log_scale - max log_scale)`, set by the combination of the sums.
    factor: f64,
    /// The weights are all equal (1 relative to `log_scale = 0`) whatever `w` holds: set
    /// by a resampling instead of writing N ones, which cost a pass over the weights per
    /// resampling (2.4 % of a D = 1 run's time, perf); the next weighing writes them.
    uniform: bool,
}

/// The batched regularized particle filter (see the [module docs](super)).
///
/// Same settings and semantics as [`Rpf`](crate::Rpf): [`Config`] (particles, threshold,
/// bandwidth scale, Liu-West shrinkage, covariance floor), a [`Kernel`], a [`Resampler`].
/// Randomness comes from `seed` only: chunk `c` draws from stream `c` of it, the
/// resampler from one more stream.
#[derive(Debug, Clone)]
pub struct BatchRpf<M, K, S, const D: usize> {
    model: M,
    kernel: K,
    resampler: S,
    config: Config,
    h: f64,
    n: usize,
    parallel: Parallel,
    level: Level,
    /// Chunk-major structure of arrays: chunk c's coordinate r is
    /// `x[(c * D + r) * CHUNK..][..len]`.
    x: Vec<f64>,
    x_next: Vec<f64>,
    /// Linear weights relative to the chunk's scale; 0 in the padding of the last chunk.
    w: Vec<f64>,
    chunks: Vec<Chunk<D>>,
    /// Children of each input chunk (systematic resampling), or all ancestors (the
    /// sequential schemes) in `children[0]`.
    children: Vec<Vec<u32>>,
    /// First output index of each entry of `children`.
    child_start: Vec<usize>,
    /// Flattened global weights for the sequential resamplers.
    flat: Vec<f64>,
    /// Stratified resampling's uniforms, one per stratum (kept to reuse the allocation).
    strata: Vec<f64>,
    master: Noise,
    /// The chunk tasks' scratch, one per thread, kept from step to step.
    scratch: Scratches,
    /// ln of the total weight (state of the log-evidence).
    log_total: f64,
    log_norm: f64,
}

/// The `D` coordinate columns of a chunk's particles, `len` long.
#[inline(always)]
fn columns_mut<const D: usize>(xs: &mut [f64], len: usize) -> [&mut [f64]; D] {
    // A chunk's block always holds D columns of CHUNK values: a missing one is a bug of
    // the engine's layout, not data (an empty column would silently skip a coordinate).
    debug_assert!(xs.len() >= D * CHUNK, "{} values for {D} columns", xs.len());
    let mut it = xs.chunks_exact_mut(CHUNK);
    std::array::from_fn(|_| match it.next() {
        Some(c) => &mut c[..len],
        None => &mut [],
    })
}

#[inline(always)]
fn columns<const D: usize>(xs: &[f64], len: usize) -> [&[f64]; D] {
    debug_assert!(xs.len() >= D * CHUNK, "{} values for {D} columns", xs.len());
    let mut it = xs.chunks_exact(CHUNK);
    std::array::from_fn(|_| match it.next() {
        Some(c) => &c[..len],
        None => &[],
    })
}

/// Where particle `i`'s coordinate 0 is in the chunk-major array (coordinate r: + r CHUNK).
#[inline(always)]
fn slot<const D: usize>(i: usize) -> usize {
    (i / CHUNK) * CHUNK * D + i % CHUNK
}

impl<M, K, S, const D: usize> BatchRpf<M, K, S, D>
where
    M: BatchModel<D>,
    K: Kernel + Sync,
    S: Resampler,
{
    /// Draws `config.particle_count()` particles from the model's prior, equal weights. Every
    /// random number of the filter comes from `seed`: chunk `c` draws from stream `c` of
    /// it, so a seed reproduces a run bit for bit on any number of threads.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for `D = 0` or more than `u32::MAX` particles,
    /// [`Error::Allocation`] when the arrays do not fit in memory,
    /// [`Error::NonFiniteParticle`] when the prior draw is not finite.
    pub fn new(
        model: M,
        kernel: K,
        resampler: S,
        config: Config,
        seed: u64,
    ) -> Result<Self, Error> {
        let n = config.particle_count();
        if D == 0 || n > u32::MAX as usize {
            return Err(Error::InvalidSetting {
                name: if D == 0 { "D" } else { "particles" },
                value: if D == 0 { 0.0 } else { n as f64 },
                reason: "the batch engine needs D >= 1 and at most 2^32 - 1 particles",
            });
        }
        let n_chunks = n.div_ceil(CHUNK);
        let padded = n_chunks * CHUNK;
        // Two particle arrays, weights, ancestors.
        let bytes = padded.saturating_mul(8 * (2 * D + 1) + 4);
        let alloc = |len: usize| -> Result<Vec<f64>, Error> {
            let mut v = Vec::new();
            v.try_reserve_exact(len).map_err(|_| Error::Allocation {
                particles: n,
                bytes,
            })?;
            v.resize(len, 0.0);
            Ok(v)
        };
        let mut x = alloc(padded * D)?;
        let x_next = alloc(padded * D)?;
        let w = alloc(padded)?;
        // The CPU's level, detected once for the engine and handed to every chunk.
        let level = Level::detect(Simd::Auto);
        let chunks: Vec<Chunk<D>> = (0..n_chunks)
            .map(|c| Chunk {
                len: CHUNK.min(n - c * CHUNK),
                noise: Noise::seeded_at(seed, c as u64, level),
                log_scale: 0.0,
                sums: Sums::ZERO,
                factor: 1.0,
                uniform: true,
            })
            .collect();
        let mut f = Self {
            h: config.bandwidth_scale() * kernel.optimal_bandwidth(n, D),
            model,
            kernel,
            resampler,
            config,
            n,
            parallel: Parallel::Auto,
            level,
            x: Vec::new(),
            x_next,
            w,
            chunks,
            children: vec![Vec::new(); n_chunks],
            child_start: vec![0; n_chunks],
            flat: Vec::new(),
            strata: Vec::new(),
            master: Noise::seeded_at(seed, u64::MAX, level),
            scratch: Scratches::default(),
            log_total: (n as f64).ln(),
            log_norm: 0.0,
        };
        let model = &f.model;
        for_each_chunk(
            f.use_threads(),
            &mut f.scratch,
            x.chunks_mut(CHUNK * D).zip(f.chunks.iter_mut()),
            |_, (xs, ch)| simd::run(level, Initial { model, xs, ch }),
        );
        f.x = x;
        if let Some(particle) = f.first_non_finite_particle() {
            return Err(Error::NonFiniteParticle { particle });
        }
        Ok(f)
    }

    /// [`new`](Self::new) seeded from the caller's generator (one `u64` drawn from it),
    /// for code that threads one RNG through a whole run.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    ///
    /// # Example
    /// ```
    /// use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
    /// use regularized_pf::batch::BatchRpf;
    /// use regularized_pf::{Config, Gaussian, Systematic, model::RandomWalk};
    /// let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    /// let model = RandomWalk::<1>::new(1.0, 1.0)?;
    /// let f = BatchRpf::from_rng(model, Gaussian, Systematic, Config::new(100)?, &mut rng)?;
    /// assert_eq!(f.particles().len(), 100);
    /// # Ok::<(), regularized_pf::Error>(())
    /// ```
    pub fn from_rng<R: rand::Rng + ?Sized>(
        model: M,
        kernel: K,
        resampler: S,
        config: Config,
        rng: &mut R,
    ) -> Result<Self, Error> {
        Self::new(model, kernel, resampler, config, rng.next_u64())
    }

    /// Thread policy (default [`Parallel::Auto`]). Results do not depend on it.
    #[must_use]
    pub fn with_parallel(mut self, parallel: Parallel) -> Self {
        self.parallel = parallel;
        self
    }

    /// Instruction set of the hot loops (default [`Simd::Auto`]). The AVX2 and AVX-512
    /// paths give bit-identical results; the portable level rounds without fused
    /// multiply-adds (see [`Noise`](super::Noise)), so
    /// its run is another draw of the same filter. The initial particles (drawn at
    /// construction) use the detected level.
    #[must_use]
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.level = Level::detect(simd);
        let level = self.level;
        for ch in &mut self.chunks {
            ch.noise.set_level(level);
        }
        self
    }

    fn use_threads(&self) -> bool {
        match self.parallel {
            Parallel::Never => false,
            Parallel::Always => self.chunks.len() > 1,
            Parallel::Auto => self.n >= PARALLEL_MIN && threads_available(),
        }
    }

    /// One filter step with observation `z`: [`Rpf::step`](crate::Rpf::step)'s semantics
    /// (report, errors, and the weights reset to equal after an error).
    ///
    /// # Errors
    /// [`Error::NanLikelihood`] (NaN or +inf log-likelihood, or a negative linear one),
    /// [`Error::AllZeroLikelihood`], [`Error::NonFiniteParticle`],
    /// [`Error::ResamplerContract`].
    pub fn step(&mut self, z: &M::Observation) -> Result<StepReport<D>, Error> {
        let shift: [f64; D] = std::array::from_fn(|r| self.x[r * CHUNK]);
        let threads = self.use_threads();
        let level = self.level;
        let model = &self.model;
        for_each_chunk(
            threads,
            &mut self.scratch,
            self.x
                .chunks_mut(CHUNK * D)
                .zip(self.w.chunks_mut(CHUNK))
                .zip(self.chunks.iter_mut()),
            |scratch, ((xs, w), ch)| {
                simd::run(
                    level,
                    Weigh {
                        model,
                        z,
                        xs,
                        w,
                        ll: scratch.f64s(CHUNK),
                        ch,
                        shift: &shift,
                    },
                );
            },
        );
        let (total, lmax) = match self.combine() {
            Ok(t) => t,
            Err(e) => {
                self.reset_weights();
                return Err(e);
            }
        };
        let Sums { s, s2, m1, m2 } = total;
        let d1: [f64; D] = std::array::from_fn(|r| m1[r] / s);
        let mean = SVector::<f64, D>::from_fn(|r, _| shift[r] + d1[r]);
        let covariance = SMatrix::<f64, D, D>::from_fn(|r, c| {
            let (a, b) = if r <= c { (r, c) } else { (c, r) };
            m2[a][b] / s - d1[a] * d1[b]
        });
        if !mean.iter().chain(covariance.iter()).all(|v| v.is_finite()) {
            let particle = self.first_non_finite_particle().unwrap_or(0);
            self.reset_weights();
            return Err(Error::NonFiniteParticle { particle });
        }
        let log_total = s.ln() + lmax;
        let log_evidence = log_total - self.log_total;
        self.log_total = log_total;
        let ess = s * s / s2;
        let resampled =
            self.config.threshold() >= 1.0 || ess < self.config.threshold() * self.n as f64;
        if resampled {
            self.regularised_resample(&mean, &covariance, s)?;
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

    /// Combines the chunk sums in chunk order (bit-identical whatever the threads): the
    /// total sums relative to `exp(lmax)`, and `lmax`. Sets each chunk's factor.
    fn combine(&mut self) -> Result<(Sums<D>, f64), Error> {
        let mut lmax = f64::NEG_INFINITY;
        for (c, ch) in self.chunks.iter().enumerate() {
            if !ch.sums.s.is_finite() {
                let start = c * CHUNK;
                let bad = self.w[start..start + ch.len]
                    .iter()
                    .position(|w| !w.is_finite());
                return Err(Error::NanLikelihood {
                    particle: start + bad.unwrap_or(0),
                });
            }
            if ch.sums.s > 0.0 && ch.log_scale > lmax {
                lmax = ch.log_scale;
            }
        }
        if lmax == f64::NEG_INFINITY {
            return Err(Error::AllZeroLikelihood { particles: self.n });
        }
        let mut total = Sums::<D>::ZERO;
        for ch in &mut self.chunks {
            // A chunk whose weights are all zero carries nothing, whatever its scale: its
            // scale may lie far above `lmax` (which only chunks with weight set), and a
            // factor of exp(500) squared is inf, times its zero sums NaN.
            ch.factor = if ch.sums.s > 0.0 {
                (ch.log_scale - lmax).exp()
            } else {
                0.0
            };
            let f = ch.factor;
            let p = &ch.sums;
            total.s += f * p.s;
            total.s2 += f * f * p.s2;
            for r in 0..D {
                total.m1[r] += f * p.m1[r];
                for c in r..D {
                    total.m2[r][c] += f * p.m2[r][c];
                }
            }
        }
        Ok((total, lmax))
    }

    fn reset_weights(&mut self) {
        for ch in &mut self.chunks {
            ch.log_scale = 0.0;
            ch.factor = 1.0;
            ch.uniform = true;
        }
        self.log_total = (self.n as f64).ln();
    }

    fn first_non_finite_particle(&self) -> Option<usize> {
        (0..self.n).find(|&i| (0..D).any(|r| !self.x[slot::<D>(i) + r * CHUNK].is_finite()))
    }

    /// Resample by the weights (total `s` relative to the largest chunk scale), copy and
    /// jitter by `h D_k` (with Liu-West shrinkage if configured).
    fn regularised_resample(
        &mut self,
        mean: &SVector<f64, D>,
        covariance: &SMatrix<f64, D, D>,
        s: f64,
    ) -> Result<(), Error> {
        let h = self.h;
        let dk = if h > 0.0 {
            square_root(covariance, self.config.covariance_floor()) * h
        } else {
            SMatrix::zeros()
        };
        let a = if self.config.shrinkage() && h > 0.0 {
            (1.0 - h * h * self.kernel.variance(D)).max(0.0).sqrt()
        } else {
            1.0
        };
        let threads = self.use_threads();
        self.draw_children(s, threads)?;
        let jitter = Jitter {
            dk: std::array::from_fn(|r| std::array::from_fn(|c| dk[(r, c)])),
            mean: std::array::from_fn(|r| mean[r]),
            a,
            on: h > 0.0,
        };
        let Self {
            x,
            x_next,
            chunks,
            children,
            child_start,
            kernel,
            level,
            scratch,
            ..
        } = self;
        let (x, children, child_start, kernel, level) =
            (&*x, &*children, &*child_start, &*kernel, *level);
        for_each_chunk(
            threads,
            scratch,
            x_next
                .chunks_mut(CHUNK * D)
                .zip(chunks.iter_mut())
                .enumerate(),
            |scratch, (c, (out, ch))| {
                let (eps, slots) = scratch.f64s_and_usizes(D * CHUNK, CHUNK);
                simd::run(
                    level,
                    Gather {
                        eps,
                        slots,
                        first: c * CHUNK,
                        out,
                        ch,
                        x,
                        children,
                        starts: child_start,
                        kernel,
                        jitter: &jitter,
                    },
                )
            },
        );
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.reset_weights();
        Ok(())
    }

    /// Each particle's number of children, for total weight `s`: the built-in comb
    /// (systematic) or strata chunk by chunk on `threads`, another scheme's ancestors in
    /// one sequential pass. On an error the weights are reset.
    fn draw_children(&mut self, s: f64, threads: bool) -> Result<(), Error> {
        let scheme = self.resampler.built_in().map(|b| b.0);
        if scheme == Some(Scheme::Systematic) {
            let comb = Comb {
                inv_step: self.n as f64 / s,
                u: self.master.random(),
            };
            self.parallel_children(&comb, threads);
        } else if scheme == Some(Scheme::Stratified) {
            let mut u = std::mem::take(&mut self.strata);
            u.resize(self.n, 0.0);
            self.master.fill_uniforms(&mut u);
            let strata = Strata {
                inv_step: self.n as f64 / s,
                u: &u,
            };
            self.parallel_children(&strata, threads);
            self.strata = u;
        } else if let Err(e) = self.sequential_ancestors(s) {
            self.reset_weights();
            return Err(e);
        }
        Ok(())
    }

    /// Systematic or stratified resampling chunk by chunk: the points below each chunk's
    /// cumulative weight give its first child, then each chunk writes its particles'
    /// children independently.
    fn parallel_children<P: Points>(&mut self, points: &P, threads: bool) {
        let n = self.n;
        let mut p = 0.0;
        for (c, ch) in self.chunks.iter().enumerate() {
            self.child_start[c] = points.below_clamped(p, 0.0, n as f64) as usize;
            p += ch.factor * ch.sums.s;
        }
        self.child_start[0] = 0;
        let starts = &self.child_start;
        let n_chunks = self.chunks.len();
        let mut cum0 = Vec::with_capacity(n_chunks);
        let mut p = 0.0;
        for ch in &self.chunks {
            cum0.push(p);
            p += ch.factor * ch.sums.s;
        }
        let (w, chunks) = (&self.w, &mut self.chunks);
        let level = self.level;
        let items = self.children.iter_mut().zip(chunks.iter_mut()).enumerate();
        for_each_chunk(
            threads,
            &mut self.scratch,
            items,
            |scratch, (c, (out, ch))| {
                let (local, ends) = scratch.both(CHUNK, CHUNK);
                let task = Children {
                    local,
                    ends,
                    // Whole chunks (the last one's padding weighs 0): a fixed length lets
                    // the first pass index its rows without bounds checks.
                    w: &w.as_chunks::<CHUNK>().0[c],
                    m: ch.len,
                    factor: ch.factor,
                    cum0: cum0[c],
                    first: (c * CHUNK) as u32,
                    lo: starts[c],
                    hi: if c + 1 < n_chunks { starts[c + 1] } else { n },
                    points,
                    out,
                };
                simd::run(level, task);
            },
        );
    }

    /// Any other resampler: the flattened weights, its ancestors in `children[0]`.
    fn sequential_ancestors(&mut self, s: f64) -> Result<(), Error> {
        let n = self.n;
        self.flat.clear();
        for (c, ch) in self.chunks.iter().enumerate() {
            let start = c * CHUNK;
            let f = ch.factor;
            self.flat
                .extend(self.w[start..start + ch.len].iter().map(|w| w * f));
        }
        self.child_start.iter_mut().for_each(|v| *v = n);
        self.child_start[0] = 0;
        for v in &mut self.children {
            v.clear();
        }
        let out = &mut self.children[0];
        let mut bad_ancestor = None;
        let mut emitted = 0;
        self.resampler
            .resample_with(&self.flat, s, &mut self.master, |i, _| {
                emitted += 1;
                if i >= n {
                    bad_ancestor = bad_ancestor.or(Some(i));
                } else if out.len() < n {
                    out.push(i as u32);
                }
            });
        if emitted != n || bad_ancestor.is_some() {
            return Err(Error::ResamplerContract {
                emitted,
                particles: n,
                bad_ancestor,
            });
        }
        Ok(())
    }

    /// The particles (state units), in order (allocates).
    pub fn particles(&self) -> Vec<SVector<f64, D>> {
        (0..self.n).map(|i| self.particle_unchecked(i)).collect()
    }

    /// Particle `i`, or `None` past the end.
    pub fn particle(&self, i: usize) -> Option<SVector<f64, D>> {
        (i < self.n).then(|| self.particle_unchecked(i))
    }

    fn particle_unchecked(&self, i: usize) -> SVector<f64, D> {
        let k = slot::<D>(i);
        SVector::from_fn(|r, _| self.x[k + r * CHUNK])
    }

    /// Normalised weights, summing to 1, in particle order (allocates).
    pub fn weights(&self) -> Vec<f64> {
        let lmax = self
            .chunks
            .iter()
            .map(|c| c.log_scale)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut out = Vec::with_capacity(self.n);
        for (c, ch) in self.chunks.iter().enumerate() {
            let f = (ch.log_scale - lmax).exp();
            if ch.uniform {
                out.extend(std::iter::repeat_n(f, ch.len));
            } else {
                out.extend(self.w[c * CHUNK..c * CHUNK + ch.len].iter().map(|w| w * f));
            }
        }
        let total: f64 = out.iter().sum();
        out.iter_mut().for_each(|w| *w /= total);
        out
    }

    /// Total log-evidence `ln p(z_1:k)` so far, as [`Rpf::log_evidence`](crate::Rpf::log_evidence).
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

/// Scratch of the chunk tasks (log-likelihoods, kernel draws, children ends), one per
/// thread and reused from chunk to chunk, so that it stays in L1. (N-long arrays of them
/// streamed through L2 and L3 every step; an array on the stack per call was zeroed per
/// call, 15 % of the instructions of a D = 1 run.) Its contents are never read before
/// a task writes them.
#[derive(Default)]
struct Scratch {
    f64s: Vec<f64>,
    u32s: Vec<u32>,
    usizes: Vec<usize>,
}

impl Scratch {
    fn f64s(&mut self, len: usize) -> &mut [f64] {
        if self.f64s.len() < len {
            self.f64s.resize(len, 0.0);
        }
        &mut self.f64s[..len]
    }

    fn u32s(&mut self, len: usize) -> &mut [u32] {
        if self.u32s.len() < len {
            self.u32s.resize(len, 0);
        }
        &mut self.u32s[..len]
    }

    /// [`f64s`](Self::f64s) and `nu` indices at once.
    fn f64s_and_usizes(&mut self, nf: usize, nu: usize) -> (&mut [f64], &mut [usize]) {
        self.f64s(nf);
        if self.usizes.len() < nu {
            self.usizes.resize(nu, 0);
        }
        (&mut self.f64s[..nf], &mut self.usizes[..nu])
    }

    /// [`f64s`](Self::f64s) and [`u32s`](Self::u32s) at once.
    fn both(&mut self, nf: usize, nu: usize) -> (&mut [f64], &mut [u32]) {
        self.f64s(nf);
        self.u32s(nu);
        (&mut self.f64s[..nf], &mut self.u32s[..nu])
    }
}

/// One [`Scratch`] per thread of the pool (slot `rayon::current_thread_index()`), kept
/// by the engine from step to step: a fresh one per step (rayon's `for_each_init`) would
/// be allocated and zeroed every step, which costs most at small N. A thread takes its
/// slot's lock
/// once per chunk, uncontended.
#[derive(Default)]
struct Scratches(Vec<Mutex<Scratch>>);

impl Clone for Scratches {
    /// Scratch holds nothing between tasks: a clone starts empty.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for Scratches {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Scratches({})", self.0.len())
    }
}

impl Scratches {
    /// At least `n` slots.
    fn ensure(&mut self, n: usize) {
        if self.0.len() < n {
            self.0.resize_with(n, Default::default);
        }
    }

    /// Runs `f` with the calling thread's slot (a fresh scratch for a thread outside the
    /// pool the slots were made for).
    #[cfg(feature = "parallel")]
    fn with<R>(&self, f: impl FnOnce(&mut Scratch) -> R) -> R {
        match rayon::current_thread_index().and_then(|i| self.0.get(i)) {
            // A task that panicked holding the lock left only scratch behind.
            Some(slot) => f(&mut slot.lock().unwrap_or_else(|e| e.into_inner())),
            None => f(&mut Scratch::default()),
        }
    }
}

/// Runs `f` on every item with its thread's [`Scratch`], on rayon's threads when
/// `threads`. Items are independent chunks, so the result is the same either way.
fn for_each_chunk<I, F>(threads: bool, scratch: &mut Scratches, items: I, f: F)
where
    I: Iterator + Send,
    I::Item: Send,
    F: Fn(&mut Scratch, I::Item) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if threads {
        scratch.ensure(rayon::current_num_threads());
        let scratch = &*scratch;
        // A few pointers per chunk, collected so that rayon can split them evenly.
        let items: Vec<I::Item> = items.collect();
        items
            .into_par_iter()
            .for_each(|item| scratch.with(|s| f(s, item)));
        return;
    }
    #[cfg(not(feature = "parallel"))]
    let _ = threads;
    scratch.ensure(1);
    let own = scratch.0[0].get_mut().unwrap_or_else(|e| e.into_inner());
    items.for_each(|item| f(own, item));
}

/// Whether more than one thread can run chunks (always false without `parallel`).
fn threads_available() -> bool {
    #[cfg(feature = "parallel")]
    return rayon::current_num_threads() > 1;
    #[cfg(not(feature = "parallel"))]
    false
}

/// Draws one chunk's particles from the prior.
struct Initial<'a, M, const D: usize> {
    model: &'a M,
    xs: &'a mut [f64],
    ch: &'a mut Chunk<D>,
}

impl<M: BatchModel<D>, const D: usize> Task for Initial<'_, M, D> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let n = self.ch.len;
        self.model
            .initial(columns_mut::<D>(self.xs, n), &mut self.ch.noise);
    }
}

/// Propagates and weighs one chunk, leaves its sums in `ch.sums`.
struct Weigh<'a, M: BatchModel<D>, const D: usize> {
    model: &'a M,
    z: &'a M::Observation,
    xs: &'a mut [f64],
    w: &'a mut [f64],
    ll: &'a mut [f64],
    ch: &'a mut Chunk<D>,
    shift: &'a [f64; D],
}

impl<M: BatchModel<D>, const D: usize> Task for Weigh<'_, M, D> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let Self {
            model,
            z,
            xs,
            w,
            ll,
            ch,
            shift,
        } = self;
        weigh_chunk::<A, M, D>(model, z, xs, w, ll, ch, shift);
    }
}

#[inline(always)]
fn weigh_chunk<A: Arith, M: BatchModel<D>, const D: usize>(
    model: &M,
    z: &M::Observation,
    xs: &mut [f64],
    w: &mut [f64],
    ll: &mut [f64],
    ch: &mut Chunk<D>,
    shift: &[f64; D],
) {
    let n = ch.len;
    let (w, ll) = (&mut w[..n], &mut ll[..n]);
    model.propagate(columns_mut::<D>(xs, n), &mut ch.noise);
    let x = columns::<D>(xs, n);
    model.weigh(x, z, ll);
    let uniform = std::mem::replace(&mut ch.uniform, false);
    match M::WEIGHTS {
        Weights::Log => {
            let mut m = [f64::NEG_INFINITY; LANES];
            let mut it = ll.chunks_exact(LANES);
            for c in &mut it {
                for l in 0..LANES {
                    m[l] = if c[l] > m[l] { c[l] } else { m[l] };
                }
            }
            for &v in it.remainder() {
                m[0] = if v > m[0] { v } else { m[0] };
            }
            let mut mc = m
                .iter()
                .fold(f64::NEG_INFINITY, |a, &b| if b > a { b } else { a });
            // Every particle impossible (or NaN): weights become 0 (or NaN, reported).
            if mc == f64::NEG_INFINITY {
                mc = 0.0;
            }
            ch.log_scale += mc;
            // The vector levels take the weights' shorter exp; the portable level keeps
            // the full one, so that its pinned results stay those of earlier releases.
            if A::VECTOR {
                reweigh(uniform, w, ll, |l| fastmath::exp_weight::<A>(l - mc));
            } else {
                reweigh(uniform, w, ll, |l| fastmath::exp_a::<A>(l - mc));
            }
        }
        // A negative likelihood is out of contract: NaN, reported by the step.
        Weights::Linear => reweigh(uniform, w, ll, |l| if l >= 0.0 { l } else { f64::NAN }),
    }
    let mut sums = moments(w, x, shift);
    // Keep the stored weights well inside f64's range (a chunk's scale absorbs the rest).
    if sums.s > 0.0 && (sums.s < 1e-100 || sums.s > 1e100) && sums.s.is_finite() {
        // Divided by s, not multiplied by 1 / s: below about 5.6e-309 (a subnormal total)
        // the reciprocal overflows, and 0 * inf is NaN; every w / s is at most 1. Then
        // summed again rather than scaled: the squares' scale 1 / s^2 overflows below
        // s = 1e-154. Rare (a chunk this far out of range), so the extra pass is free.
        let s = sums.s;
        w.iter_mut().for_each(|v| *v /= s);
        ch.log_scale += s.ln();
        sums = moments(w, x, shift);
    }
    ch.sums = sums;
}

/// `w_i = f(l_i)` when the weights were `uniform`, else `w_i *= f(l_i)`: two plain loops
/// (the choice outside them) that LLVM vectorises. (The weights' sums inside the same
/// loop, in LANES accumulators, stopped it vectorising `exp`: 137.6 instead of 86.6
/// instructions per D = 1 particle-step; the chunk is L1-resident, so the second pass
/// costs little.)
#[inline(always)]
fn reweigh(uniform: bool, w: &mut [f64], ll: &[f64], f: impl Fn(f64) -> f64) {
    if uniform {
        w.iter_mut().zip(ll).for_each(|(wi, &li)| *wi = f(li));
    } else {
        w.iter_mut().zip(ll).for_each(|(wi, &li)| *wi *= f(li));
    }
}

/// Weight sums and moments of `x - shift`: one pass per sum, each a plain loop with
/// LANES independent accumulators over the L1-resident columns. (One fused pass over all
/// the sums keeps 2 + D + D (D + 1) / 2 lane arrays alive, which LLVM spills; the
/// separate passes are faster, docs/results.md, "The batch engine's choices".)
#[inline(always)]
fn moments<const D: usize>(w: &[f64], x: [&[f64]; D], shift: &[f64; D]) -> Sums<D> {
    let mut out = Sums::<D>::ZERO;
    let (s, s2) = sum_and_squares(w);
    out.s = s;
    out.s2 = s2;
    for r in 0..D {
        out.m1[r] = weighted_sum(w, x[r], shift[r], None);
        for c in r..D {
            out.m2[r][c] = weighted_sum(w, x[r], shift[r], Some((x[c], shift[c])));
        }
    }
    out
}

/// `sum w` and `sum w^2`, LANES accumulators each, in two loops: in one loop LLVM's SLP
/// vectoriser paired `s[l]` with `s2[l]` in 2-wide registers (perf: 17 % of a D = 1 run
/// in those two lines at AVX-512); apart, each is a plain vector sum (87.4 -> 83.2
/// instructions per D = 1 particle-step).
#[inline(always)]
fn sum_and_squares(w: &[f64]) -> (f64, f64) {
    let mut s = [0.0; LANES];
    let mut s2 = [0.0; LANES];
    let full = w.len() - w.len() % LANES;
    let (wh, wt) = w.split_at(full);
    for c in wh.chunks_exact(LANES) {
        for l in 0..LANES {
            s[l] += c[l];
        }
    }
    for c in wh.chunks_exact(LANES) {
        for l in 0..LANES {
            s2[l] += c[l] * c[l];
        }
    }
    for &v in wt {
        s[0] += v;
        s2[0] += v * v;
    }
    (s.iter().sum(), s2.iter().sum())
}

/// `sum_i w_i (a_i - sa)` or, with `b`, `sum_i w_i (a_i - sa) (b_i - sb)`, in LANES
/// accumulators.
#[inline(always)]
fn weighted_sum(w: &[f64], a: &[f64], sa: f64, b: Option<(&[f64], f64)>) -> f64 {
    let mut acc = [0.0; LANES];
    let full = w.len() - w.len() % LANES;
    let (wh, wt) = w.split_at(full);
    let (ah, at) = a[..w.len()].split_at(full);
    match b {
        None => {
            for (wc, ac) in wh.chunks_exact(LANES).zip(ah.chunks_exact(LANES)) {
                for l in 0..LANES {
                    acc[l] += wc[l] * (ac[l] - sa);
                }
            }
            for (wi, ai) in wt.iter().zip(at) {
                acc[0] += wi * (ai - sa);
            }
        }
        Some((b, sb)) => {
            let (bh, bt) = b[..w.len()].split_at(full);
            for ((wc, ac), bc) in wh
                .chunks_exact(LANES)
                .zip(ah.chunks_exact(LANES))
                .zip(bh.chunks_exact(LANES))
            {
                for l in 0..LANES {
                    acc[l] += wc[l] * (ac[l] - sa) * (bc[l] - sb);
                }
            }
            for ((wi, ai), bi) in wt.iter().zip(at).zip(bt) {
                acc[0] += wi * (ai - sa) * (bi - sb);
            }
        }
    }
    acc.iter().sum()
}

/// Children of one input chunk under systematic resampling: output indices `lo..hi`
/// belong to this chunk's particles; particle k's children are the points below its
/// cumulative weight not taken by earlier particles. Written branch-free: every particle
/// writes its index into four slots from its first child on (a later particle with
/// children overwrites those it did not own), and only a particle with more than four
/// children takes the loop.
struct Children<'a, P> {
    /// The chunk's weights, padding included.
    w: &'a [f64; CHUNK],
    /// The chunk's real particles.
    m: usize,
    factor: f64,
    cum0: f64,
    first: u32,
    lo: usize,
    hi: usize,
    points: &'a P,
    out: &'a mut Vec<u32>,
    /// Scratch for the rows' running sums, CHUNK long.
    local: &'a mut [f64],
    /// Scratch for the end of each particle's children, CHUNK long.
    ends: &'a mut [u32],
}

/// A sorted set of N resampling points on [0, total): how many lie below a cumulative
/// weight.
trait Points: Sync {
    /// Number of points below `p`, clamped to `[lo, hi]` (whole numbers below 2^32).
    /// Monotone in `p`; NaN gives `lo`. In floating point, branch-free, so that the
    /// children's first pass vectorises (AVX2 has no conversion between 64-bit integers
    /// and floats).
    fn below_clamped(&self, p: f64, lo: f64, hi: f64) -> u32;
}

const TWO52: f64 = 4_503_599_627_370_496.0;

/// `x` rounded to the nearest whole number, for `0 <= x < 2^51`.
#[inline(always)]
fn nearest(x: f64) -> f64 {
    (x + TWO52) - TWO52
}

/// The whole number `x` (`0 <= x < 2^32`) as an integer, read from the bits of `x + 2^52`.
#[inline(always)]
fn whole_to_u32(x: f64) -> u32 {
    ((x + TWO52).to_bits() - TWO52.to_bits()) as u32
}

/// Systematic points `(j + u) / inv_step`, j in 0..N.
struct Comb {
    inv_step: f64,
    u: f64,
}

impl Points for Comb {
    /// `ceil(p inv_step - u)`, clamped.
    #[inline(always)]
    fn below_clamped(&self, p: f64, lo: f64, hi: f64) -> u32 {
        let t = p * self.inv_step - self.u;
        let t = if t > lo { t } else { lo };
        let t = if t < hi { t } else { hi };
        let r = nearest(t);
        whole_to_u32(if t > r { r + 1.0 } else { r })
    }
}

/// Stratified points `(j + u_j) / inv_step`, j in 0..n, one uniform per stratum.
struct Strata<'a> {
    inv_step: f64,
    u: &'a [f64],
}

impl Points for Strata<'_> {
    /// With `t = p inv_step` and `j = floor t`: every point of the strata below `j` lies
    /// below `p`, the one of stratum `j` if `u_j < t - j`, none above.
    #[inline(always)]
    fn below_clamped(&self, p: f64, lo: f64, hi: f64) -> u32 {
        let n = self.u.len() as f64;
        let t = p * self.inv_step;
        let t = if t > 0.0 { t } else { 0.0 };
        let t = if t < n { t } else { n };
        let r = nearest(t);
        let j = if r > t { r - 1.0 } else { r };
        // Stratum j exists for j < n; at t = n all n points are below.
        let idx = whole_to_u32(if j < n - 1.0 { j } else { n - 1.0 }) as usize;
        let uj = self.u.get(idx).copied().unwrap_or(1.0);
        let count = if j < n && uj < t - j { j + 1.0 } else { j };
        let count = if count > lo { count } else { lo };
        whole_to_u32(if count < hi { count } else { hi })
    }
}

impl<P: Points> Task for Children<'_, P> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let Self {
            w,
            m,
            factor,
            cum0,
            first,
            lo,
            hi,
            points,
            out,
            local,
            ends,
        } = self;
        children_of_chunk(w, m, factor, cum0, first, lo, hi, points, out, local, ends);
    }
}

/// Rows of the children's first pass: row `l` is the chunk's particles
/// `l COLS..(l + 1) COLS`, and the vector lanes run over the rows.
const ROWS: usize = LANES;
const COLS: usize = CHUNK / ROWS;

/// Where particle `k` of a chunk sits in the first pass's row-interleaved scratch.
#[inline(always)]
fn interleaved(k: usize) -> usize {
    (k % COLS) * ROWS + k / COLS
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn children_of_chunk<P: Points>(
    w: &[f64; CHUNK],
    m: usize,
    factor: f64,
    cum0: f64,
    first: u32,
    lo: usize,
    hi: usize,
    points: &P,
    out: &mut Vec<u32>,
    local: &mut [f64],
    ends: &mut [u32],
) {
    let count = hi - lo;
    // Fixed lengths, so that the passes index them without bounds checks.
    let (local, ends) = (&mut local[..CHUNK], &mut ends.as_chunks_mut::<CHUNK>().0[0]);
    // Pass 1, vectorised over rows: the end of each particle's children, the number of
    // points below its cumulative weight. Each lane keeps its row's running sum (one add
    // per ROWS particles on the carried path, no shuffles), then the cumulative weight
    // is the row's offset plus it. The offset of row l + 1 is exactly that of row l plus
    // its last running sum, and fl(o + x) grows with x, so the ends are monotone within
    // and across rows. (A log-step scan within 8 lanes compiled to scalar code or to
    // 2-wide shuffles.) Stored row-interleaved, as the lanes produce them.
    let mut run = [0.0; ROWS];
    for i in 0..COLS {
        for l in 0..ROWS {
            run[l] += w[l * COLS + i] * factor;
            local[i * ROWS + l] = run[l];
        }
    }
    let mut off = [0.0; ROWS];
    let mut acc = cum0;
    for l in 0..ROWS {
        off[l] = acc;
        acc += run[l];
    }
    let (lo_f, hi_f) = (lo as f64, hi as f64);
    for (lc, ec) in local.chunks_exact(ROWS).zip(ends.chunks_exact_mut(ROWS)) {
        for l in 0..ROWS {
            ec[l] = points.below_clamped(off[l] + lc[l], lo_f, hi_f);
        }
    }
    if m > 0 {
        ends[interleaved(m - 1)] = hi as u32; // the chunk's points all belong to it
    }
    // Pass 2: every particle writes its index into four slots from its first child on (a
    // later particle with children overwrites those it did not own); only a particle
    // with more than four children takes the loop.
    // Every slot below `count` is written below, so `out` is only grown, never cleared
    // (clearing and refilling it with zeros was a memset per chunk and step).
    if out.len() < count + 4 {
        out.resize(count + 4, 0);
    }
    // Row by row, so that particle k's end is read at a stride of ROWS instead of
    // computing its interleaved place (a division and a remainder per particle). `o`
    // is the output offset of the next child, `j - lo`.
    let mut o = 0;
    for l in 0..ROWS {
        let start = l * COLS;
        let row = COLS.min(m.saturating_sub(start));
        for (i, idx) in (0..row).zip(first + start as u32..) {
            let e = ends[i * ROWS + l] as usize - lo;
            out[o..o + 4].copy_from_slice(&[idx; 4]);
            if e > o + 4 {
                out[o + 4..e].iter_mut().for_each(|v| *v = idx);
            }
            o = e;
        }
    }
    out.truncate(count);
}

/// The jitter of the resampled particles: `x* = m + a (x - m) + dk eps`.
struct Jitter<const D: usize> {
    dk: [[f64; D]; D],
    mean: [f64; D],
    a: f64,
    on: bool,
}

/// Fills output chunk `out` (first output index `first`) from the ancestors in
/// `children` (entry e covers outputs from `starts[e]`), then jitters it.
struct Gather<'a, K, const D: usize> {
    first: usize,
    out: &'a mut [f64],
    ch: &'a mut Chunk<D>,
    x: &'a [f64],
    children: &'a [Vec<u32>],
    starts: &'a [usize],
    kernel: &'a K,
    jitter: &'a Jitter<D>,
    /// Scratch for the kernel draws, D columns of CHUNK.
    eps: &'a mut [f64],
    /// Scratch for the ancestors' places in `x`, CHUNK long.
    slots: &'a mut [usize],
}

impl<K: Kernel, const D: usize> Task for Gather<'_, K, D> {
    type Output = ();
    #[inline(always)]
    fn call<A: Arith>(self) {
        let Self {
            first,
            out,
            ch,
            x,
            children,
            starts,
            kernel,
            jitter,
            eps,
            slots,
        } = self;
        gather_chunk(
            first, out, ch, x, children, starts, kernel, jitter, eps, slots,
        );
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gather_chunk<K: Kernel, const D: usize>(
    first: usize,
    out: &mut [f64],
    ch: &mut Chunk<D>,
    x: &[f64],
    children: &[Vec<u32>],
    starts: &[usize],
    kernel: &K,
    jitter: &Jitter<D>,
    eps: &mut [f64],
    slots: &mut [usize],
) {
    let n = ch.len;
    // The ancestors of outputs first..first + n are runs of the entries that cover them
    // (a few per chunk): gathered from there directly, without copying them first.
    let mut cols = columns_mut::<D>(out, n);
    let mut e = starts.partition_point(|&s| s <= first).saturating_sub(1);
    let mut pos = 0;
    while pos < n && e < children.len() {
        let off = first + pos - starts[e];
        let len = children[e].len();
        if off < len {
            let take = (len - off).min(n - pos);
            let src = &children[e][off..off + take];
            if D == 1 {
                // One coordinate: the place is the index itself, no pass needed.
                for (o, &i) in cols[0][pos..pos + take].iter_mut().zip(src) {
                    *o = x[i as usize];
                }
            } else {
                // Each ancestor's place once (a vector pass), not once per coordinate.
                let slots = &mut slots[..take];
                for (s, &i) in slots.iter_mut().zip(src) {
                    *s = slot::<D>(i as usize);
                }
                for (r, col) in cols.iter_mut().enumerate() {
                    for (o, &s) in col[pos..pos + take].iter_mut().zip(&*slots) {
                        *o = x[s + r * CHUNK];
                    }
                }
            }
            pos += take;
        }
        e += 1;
    }
    // The children lists cover every output of a valid resampling; a short list is a
    // bug of the engine (release builds leave the uncovered outputs as they were).
    debug_assert_eq!(pos, n, "ancestors for {n} outputs");
    if !jitter.on {
        return;
    }
    kernel.fill_batch(columns_mut::<D>(eps, n), &mut ch.noise);
    let eps = columns::<D>(eps, n);
    for r in 0..D {
        let (m, a) = (jitter.mean[r], jitter.a);
        let col = &mut cols[r];
        if a < 1.0 {
            col.iter_mut().for_each(|v| *v = m + a * (*v - m));
        }
        for c in 0..=r {
            let g = jitter.dk[r][c];
            for (v, &e) in col.iter_mut().zip(eps[c]) {
                *v += g * e;
            }
        }
    }
}
