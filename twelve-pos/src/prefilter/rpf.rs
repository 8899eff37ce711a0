//! The paper's prefilter: a regularized particle filter on a static-level model, per
//! position and axis.

use nalgebra::Vector3;
use rand::{SeedableRng, seq::SliceRandom};
use rpf::batch::{BatchModel, BatchRpf, Noise, Parallel, Weights};
use rpf::{
    Config, Epanechnikov, Gaussian, Kernel, Multinomial, Resampler, Residual, Stratified,
    Systematic,
};
use std::marker::PhantomData;

/// Default Student-t degrees of freedom of the prefilter's likelihood: 30. A core that is
/// Gaussian to within a few per cent (so on clean or merely non-Gaussian real poses the
/// level is the efficient mean's) with polynomial tails that still reject gross shocks (a
/// 20-60 sigma spike gets weight 0.07-0.01). Measured (`twelve-pos/tests/it/rpf_prefilter.rs`
/// and `examples/real_sessions.rs`): clean white noise, error / mean's 1.00-1.01 at 1e2-1e4
/// samples (nu = 4: 1.06-1.12); 3 % shocks of 20-60 sigma, 4.0-4.5x better than the mean
/// (nu = 4: 3.9-4.3x); the five real MPU-9150 sessions, held-out error / the mean's
/// 1.00-1.15 (nu = 4: 0.96-1.25), whose poses hold 3-5 sigma samples that a nu = 4
/// likelihood discounts although they are part of the level.
pub const DEFAULT_NU: f64 = 30.0;

/// Mixed into a series' seed for the order in which its samples are filtered (a stream
/// of its own, so the filter's own draws are those of the time-ordered run).
const ORDER_SEED: u64 = 0x6f72_6465_7273_6565;

use super::Prefilter;
use crate::{Error, Level, SolveError};

/// Observation density of the static-level model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Likelihood {
    /// Gaussian noise: the filter's level converges to the sample mean.
    Gaussian,
    /// Student-t noise with `nu` degrees of freedom: heavy tails, so shocks of 20-60 sigma
    /// barely move the level (the posterior is an M-estimate).
    StudentT {
        /// Degrees of freedom (> 0); 4 is a common robust choice.
        nu: f64,
    },
}

/// Which regularisation kernel (see [`rpf::kernel`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum KernelKind {
    /// [`rpf::Gaussian`].
    #[default]
    Gaussian,
    /// [`rpf::Epanechnikov`].
    Epanechnikov,
}

/// Which resampling scheme (see [`rpf::resample`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ResamplerKind {
    /// [`rpf::Systematic`].
    #[default]
    Systematic,
    /// [`rpf::Stratified`].
    Stratified,
    /// [`rpf::Multinomial`].
    Multinomial,
    /// [`rpf::Residual`].
    Residual,
}

/// RPF prefilter (paper Section 4, Figure 3): each axis of each position is filtered with
/// the static-level model
///
/// ```text
/// level_k = level_(k-1) + N(0, (q sigma)^2),   sample_k = level_k + noise,
/// noise ~ N(0, sigma^2) or sigma * t_nu
/// ```
///
/// with `sigma` the noise scale estimated robustly from the data (1.4826 x the median
/// absolute first difference / sqrt 2, insensitive to the level and to isolated spikes)
/// and `q` a process-noise fraction, **0 by default: a static level is a constant**. The
/// level is the posterior mean after the last sample and its standard error the
/// posterior standard deviation.
///
/// Why `q = 0`: with a random walk of `q sigma` per sample the posterior forgets data
/// older than about `1/q` samples while it keeps stating a standard deviation that shrinks
/// only to `sigma sqrt(q)`; with 1e6 samples and the former default `q = 1e-4` the
/// reduced chi-square of the levels was 11-35. With `q = 0` the filter is the Bayesian
/// posterior of a constant: the regularisation jitter (Liu-West shrinkage, always on)
/// scales with the posterior spread, which itself shrinks as `1/sqrt(k)`, so bandwidth and
/// artificial noise shrink with the effective sample count, and resampling happens only
/// about `log2(k)` times. Measured in the README (section 3): errors and stated standard
/// deviations match the mean's from 1e2 to 1e6 samples. A drifting level can still be
/// tracked with [`with_process_noise`](Self::with_process_noise) or a noise model's
/// random walk ([`with_noise_model`](Self::with_noise_model)).
///
/// Positions and axes are filtered in parallel (rayon); each series' RNG is seeded from
/// `(seed, position, axis)`, so results do not depend on the number of threads.
///
/// What to expect (measured, see the README): on white Gaussian noise no prefilter beats
/// the sample mean, which is already efficient; the Gaussian-likelihood RPF matches it
/// with extra Monte-Carlo noise. With shocks, the Student-t likelihood rejects them.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::prefilter::{Prefilter, RpfPrefilter};
/// let samples: Vec<Vector3<f64>> = (0..400)
///     .map(|i| Vector3::new(1.0, 2.0, 3.0) + Vector3::repeat(((i * 37 % 11) as f64 - 5.0) * 1e-3))
///     .collect();
/// let lv = RpfPrefilter::default().with_particles(200)?.estimate(0, &samples)?;
/// assert!((lv.mean - Vector3::new(1.0, 2.0, 3.0)).abs().max() < 1e-3);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RpfPrefilter {
    /// Particle count and N_eff threshold; shrinkage always on (a static level must not
    /// have its posterior variance inflated by the jitter).
    config: Config,
    kernel: KernelKind,
    resampler: ResamplerKind,
    likelihood: Likelihood,
    process_noise: f64,
    /// Known noise per axis (sample standard deviation, level random walk per sample),
    /// from a [`NoiseModel`](crate::noise::NoiseModel), instead of the per-series guess.
    known_noise: Option<(Vector3<f64>, Vector3<f64>)>,
    seed: u64,
}

impl Default for RpfPrefilter {
    /// 1000 particles, Gaussian kernel, systematic resampling at N_eff < N/2, Student-t
    /// likelihood with nu = 30 ([`DEFAULT_NU`]), no process noise (a constant level),
    /// samples filtered in a seeded random order, seed 0.
    fn default() -> Self {
        Self {
            config: Config::new(1000)
                .expect("1000 particles are valid")
                .with_shrinkage(true),
            kernel: KernelKind::Gaussian,
            resampler: ResamplerKind::Systematic,
            likelihood: Likelihood::StudentT { nu: DEFAULT_NU },
            process_noise: 0.0,
            known_noise: None,
            seed: 0,
        }
    }
}

impl RpfPrefilter {
    /// Number of particles (at least 2).
    ///
    /// # Errors
    /// [`Error::Filter`] for fewer than 2.
    pub fn with_particles(mut self, n: usize) -> Result<Self, Error> {
        self.config = Config::new(n)?
            .with_threshold(self.config.threshold())?
            .with_shrinkage(true);
        Ok(self)
    }

    /// Number of particles N per filter.
    pub fn particle_count(&self) -> usize {
        self.config.particle_count()
    }

    /// Number of particles N: the former name of [`particle_count`](Self::particle_count).
    #[deprecated(since = "0.1.0", note = "use `particle_count`")]
    pub fn particles(&self) -> usize {
        self.particle_count()
    }

    /// How long [`levels`](crate::levels) with this prefilter would take on `samples`
    /// (one series per position) on this machine, over rayon's worker threads, measured by
    /// filtering a probe of the first non-empty series (its first 50 and 250 samples of
    /// x, at most 20000 particles) and scaling by samples, particles and threads. A
    /// long job can then be refused or announced before it starts. The per-sample cost is
    /// the difference of the two probes over their 200 extra samples: the first samples
    /// of a series resample far more often than the rest, so timing them alone
    /// overestimated a long run by 1.5x. A measurement, so it varies from call to call
    /// (on this project's machine: 36 s estimated for 12 x 1e6 samples that took 42 s,
    /// see the README).
    ///
    /// # Errors
    /// The filter's, as [`filter_series`](Self::filter_series).
    ///
    /// # Example
    /// ```
    /// use nalgebra::Vector3;
    /// use twelve_pos::prefilter::RpfPrefilter;
    /// let series = vec![vec![Vector3::new(0.0, 0.0, 1.0); 500]; 12];
    /// let d = RpfPrefilter::default().estimate_duration(&series)?;
    /// assert!(d.as_secs_f64() > 0.0);
    /// # Ok::<(), twelve_pos::Error>(())
    /// ```
    pub fn estimate_duration<S: AsRef<[Vector3<f64>]>>(
        &self,
        samples: &[S],
    ) -> Result<std::time::Duration, Error> {
        use std::time::{Duration, Instant};
        let particles = self.particle_count();
        let probe_particles = particles.min(20_000);
        let Some(first) = samples.iter().map(AsRef::as_ref).find(|s| !s.is_empty()) else {
            return Ok(Duration::ZERO);
        };
        // One axis on this thread; the full run filters three axes per position and keeps
        // every worker thread busy with them.
        let long: Vec<f64> = first.iter().take(250).map(|a| a.x).collect();
        let short = &long[..long.len().min(50)];
        let probe = self.clone().with_particles(probe_particles)?;
        let time = |z: &[f64]| -> Result<f64, Error> {
            let t0 = Instant::now();
            probe.filter_series(0, 0, z)?;
            Ok(t0.elapsed().as_secs_f64())
        };
        let t_short = time(short)?;
        let per_sample = if long.len() > short.len() {
            let t_long = time(&long)?;
            // Timer noise can make the difference tiny or negative: not below a tenth of
            // the short run's average.
            ((t_long - t_short) / (long.len() - short.len()) as f64)
                .max(0.1 * t_short / short.len() as f64)
        } else {
            t_short / short.len() as f64
        };
        let threads = crate::par::threads() as f64;
        let total: usize = samples.iter().map(|s| s.as_ref().len()).sum();
        let scale = (particles as f64 / probe_particles as f64) * total as f64;
        Ok(Duration::from_secs_f64(
            (3.0 * per_sample * scale / threads).min(1e12),
        ))
    }

    /// Regularisation kernel (default Gaussian).
    #[must_use]
    pub fn with_kernel(mut self, kernel: KernelKind) -> Self {
        self.kernel = kernel;
        self
    }

    /// Resampling scheme (default systematic).
    #[must_use]
    pub fn with_resampler(mut self, resampler: ResamplerKind) -> Self {
        self.resampler = resampler;
        self
    }

    /// Observation density (default Student-t, nu = [`DEFAULT_NU`]).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a non-positive or non-finite nu.
    pub fn with_likelihood(mut self, likelihood: Likelihood) -> Result<Self, Error> {
        if let Likelihood::StudentT { nu } = likelihood {
            crate::setting::above("nu", nu, 0.0, false, "Student-t degrees of freedom")?;
        }
        self.likelihood = likelihood;
        Ok(self)
    }

    /// Process noise per sample as a fraction of the noise scale (default 0: a constant
    /// level). A value `q > 0` tracks a level drifting by `q sigma` per sample, with a
    /// memory of about `1/q` samples.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a negative or non-finite value.
    pub fn with_process_noise(mut self, fraction: f64) -> Result<Self, Error> {
        self.process_noise = crate::setting::non_negative("process_noise", fraction, "")?;
        Ok(self)
    }

    /// N_eff threshold as a fraction of N, in (0, 1] (default 0.5).
    ///
    /// # Errors
    /// [`Error::Filter`] outside (0, 1].
    pub fn with_threshold(mut self, threshold: f64) -> Result<Self, Error> {
        self.config = self.config.with_threshold(threshold)?;
        Ok(self)
    }

    /// The noise from a [`NoiseModel`](crate::noise::NoiseModel) of the same sensor: the
    /// likelihood scale is its white-noise sample deviation `N sqrt(rate)` and the level
    /// random walk its `K / sqrt(rate)` per sample, instead of a scale guessed from each
    /// series and the fixed process-noise fraction.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for a sample deviation that is not finite and > 0, or a
    /// walk that is negative or not finite.
    pub fn with_noise_model(mut self, noise: &crate::noise::NoiseModel) -> Result<Self, Error> {
        let std = noise.sample_std();
        let walk = noise.walk_per_sample();
        for k in 0..3 {
            crate::setting::positive("white noise sample deviation", std[k])?;
            crate::setting::non_negative("level random walk per sample", walk[k], "")?;
        }
        self.known_noise = Some((std, walk));
        Ok(self)
    }

    /// Master seed (default 0).
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Filters one axis of one series: the posterior mean after every sample (the
    /// "filtered" curve of the paper's Figure 3), plus the final level. `key` and `axis`
    /// pick the RNG stream.
    ///
    /// # Errors
    /// [`SolveError::EmptyPosition`] for no samples, [`Error::Filter`] from the filter.
    pub fn filter_series(&self, key: u64, axis: usize, samples: &[f64]) -> Result<AxisFit, Error> {
        self.run(key, axis, samples, true)
    }

    fn run(&self, key: u64, axis: usize, z: &[f64], keep_series: bool) -> Result<AxisFit, Error> {
        if z.is_empty() {
            return Err(Error::Solve(SolveError::EmptyPosition {
                position: key as usize + 1,
            }));
        }
        let (sigma, q) = match self.known_noise {
            Some((std, walk)) => (std[axis], walk[axis]),
            None => {
                let sigma = noise_scale(z);
                (sigma, self.process_noise * sigma)
            }
        };
        // Under a constant level (q = 0) the samples are exchangeable: the exact posterior
        // does not depend on their order, but a particle filter does. Its cloud narrows as
        // 1/sqrt(k) and cannot follow a level that settles or drifts after the hand lets
        // go (measured: pose 1 of imu2.log, a 9 mg settle over 7 s, y level 8.8 standard
        // errors from the mean, stated error 0.21x the mean's). Filtered in a seeded
        // random order, a trend is just more scatter and the filter stays on the
        // posterior of all samples. The curve of `filter_series` (the paper's Figure 3)
        // and a random-walk level (q > 0) keep the time order.
        let shuffled: Vec<f64>;
        let z = if q == 0.0 && !keep_series {
            let mut v = z.to_vec();
            let mut rng =
                rand::rngs::StdRng::seed_from_u64(series_seed(self.seed, key, axis) ^ ORDER_SEED);
            v.shuffle(&mut rng);
            shuffled = v;
            &shuffled[..]
        } else {
            z
        };
        let start = median(&z[..z.len().min(25)]);
        if sigma == 0.0 {
            // Constant data: nothing to filter.
            return Ok(AxisFit {
                level: start,
                std_error: 0.0,
                spread: 0.0,
                series: keep_series.then(|| vec![start; z.len()]),
            });
        }
        let job = Job {
            level: StaticLevel::new(start, sigma, q, self.likelihood),
            config: self.config,
            z,
            keep_series,
            seed: series_seed(self.seed, key, axis),
        };
        let (level, std_error, series) = job.with_likelihood(self.kernel, self.resampler)?;
        Ok(AxisFit {
            level,
            std_error,
            spread: sigma,
            series,
        })
    }
}

/// One axis filtered: level, its standard error, the noise scale, and optionally the
/// filtered series (sensor units).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct AxisFit {
    /// Posterior mean after the last sample.
    pub level: f64,
    /// Posterior standard deviation after the last sample.
    pub std_error: f64,
    /// Robust noise scale used by the likelihood.
    pub spread: f64,
    /// Posterior mean after each sample, when asked for.
    pub series: Option<Vec<f64>>,
}

/// One series to filter; the likelihood, kernel and resampler are chosen at run time and
/// monomorphised here (three steps, so the 24 combinations are not written out).
struct Job<'a> {
    level: StaticLevel,
    config: Config,
    z: &'a [f64],
    keep_series: bool,
    seed: u64,
}

type Fit = (f64, f64, Option<Vec<f64>>);

impl Job<'_> {
    fn with_likelihood(self, kernel: KernelKind, resampler: ResamplerKind) -> Result<Fit, Error> {
        let level = self.level;
        match level.likelihood {
            Likelihood::Gaussian => {
                self.with_kernel(LevelModel::<GaussianNoise>::new(level), kernel, resampler)
            }
            // nu = 4: the density itself is a square root and a division.
            Likelihood::StudentT { nu: 4.0 } => {
                self.with_kernel(LevelModel::<StudentT4Noise>::new(level), kernel, resampler)
            }
            // nu = 30 (the default): the density by repeated squaring, in linear weights.
            Likelihood::StudentT { nu: DEFAULT_NU } => {
                self.with_kernel(LevelModel::<StudentT30Noise>::new(level), kernel, resampler)
            }
            Likelihood::StudentT { .. } => {
                self.with_kernel(LevelModel::<StudentNoise>::new(level), kernel, resampler)
            }
        }
    }

    fn with_kernel<M: BatchModel<1, Observation = f64>>(
        self,
        model: M,
        kernel: KernelKind,
        resampler: ResamplerKind,
    ) -> Result<Fit, Error> {
        match kernel {
            KernelKind::Gaussian => self.with_resampler(model, Gaussian, resampler),
            KernelKind::Epanechnikov => self.with_resampler(model, Epanechnikov, resampler),
        }
    }

    fn with_resampler<M: BatchModel<1, Observation = f64>, K: Kernel + Sync>(
        self,
        model: M,
        kernel: K,
        resampler: ResamplerKind,
    ) -> Result<Fit, Error> {
        match resampler {
            ResamplerKind::Systematic => self.run(model, kernel, Systematic),
            ResamplerKind::Stratified => self.run(model, kernel, Stratified),
            ResamplerKind::Multinomial => self.run(model, kernel, Multinomial),
            ResamplerKind::Residual => self.run(model, kernel, Residual),
        }
    }

    /// Level (posterior mean after the last sample), its std, and the filtered series.
    /// One thread per series: the prefilter runs series in parallel instead.
    fn run<M: BatchModel<1, Observation = f64>, K: Kernel + Sync, S: Resampler>(
        self,
        model: M,
        kernel: K,
        resampler: S,
    ) -> Result<Fit, Error> {
        let mut f = BatchRpf::new(model, kernel, resampler, self.config, self.seed)?
            .with_parallel(Parallel::Never);
        let mut series = self.keep_series.then(|| Vec::with_capacity(self.z.len()));
        let mut last = None;
        for v in self.z {
            let r = f.step(v)?;
            if let Some(s) = series.as_mut() {
                s.push(r.mean[0]);
            }
            last = Some(r);
        }
        // The caller checked that z is non-empty.
        let r = last.ok_or(Error::Solve(SolveError::EmptyPosition { position: 0 }))?;
        Ok((r.mean[0], r.covariance[(0, 0)].max(0.0).sqrt(), series))
    }
}

impl Prefilter for RpfPrefilter {
    fn name(&self) -> &'static str {
        "rpf"
    }

    fn estimate(&self, key: u64, samples: &[Vector3<f64>]) -> Result<Level, Error> {
        super::validate_samples(key as usize, samples)?;
        let fits: Vec<AxisFit> = crate::par::map(vec![0, 1, 2], |axis| {
            let z: Vec<f64> = samples.iter().map(|a| a[axis]).collect();
            self.run(key, axis, &z, false)
        })
        .into_iter()
        .collect::<Result<_, _>>()?;
        // The filter's posterior assumes independent samples, as the mean's s / sqrt(n)
        // does: widened the same way for serially correlated ones.
        let serial = super::serial_factor(samples);
        Ok(Level {
            reference: None,
            mean: Vector3::from_fn(|i, _| fits[i].level),
            std_error: Vector3::from_fn(|i, _| fits[i].std_error * serial[i]),
            spread: Vector3::from_fn(|i, _| fits[i].spread),
            count: samples.len(),
            along_std_error: None,
        })
    }
}

/// The static-level state-space model (state: the level, sensor units).
#[derive(Debug, Clone, Copy)]
struct StaticLevel {
    start: f64,
    sigma: f64,
    q: f64,
    likelihood: Likelihood,
    inv_sigma2: f64,
    half_nu_plus_one: f64,
    inv_nu_sigma2: f64,
}

impl StaticLevel {
    fn new(start: f64, sigma: f64, q: f64, likelihood: Likelihood) -> Self {
        let nu = match likelihood {
            Likelihood::StudentT { nu } => nu,
            Likelihood::Gaussian => 1.0,
        };
        Self {
            start,
            sigma,
            q,
            likelihood,
            inv_sigma2: 1.0 / (sigma * sigma),
            half_nu_plus_one: 0.5 * (nu + 1.0),
            inv_nu_sigma2: 1.0 / (nu * sigma * sigma),
        }
    }
}

impl StaticLevel {
    /// Prior: the median of the first samples, spread by one noise sigma.
    #[inline(always)]
    fn initial(&self, x: &mut [f64], noise: &mut Noise) {
        noise.fill_normals(x);
        x.iter_mut().for_each(|v| *v = self.start + self.sigma * *v);
    }

    /// The level's random walk (none by default: a static level is a constant).
    #[inline(always)]
    fn propagate(&self, x: &mut [f64], noise: &mut Noise) {
        if self.q > 0.0 {
            noise.add_scaled_normals(x, self.q);
        }
    }
}

/// The static level with a noise likelihood `N`: one batch model for the three
/// likelihoods, which differ only in what `weigh` writes.
struct LevelModel<N>(StaticLevel, PhantomData<fn() -> N>);

impl<N> LevelModel<N> {
    fn new(level: StaticLevel) -> Self {
        Self(level, PhantomData)
    }
}

/// What a noise likelihood writes for the residuals `z - x` of a block of particles.
trait LevelNoise {
    const WEIGHTS: Weights;
    fn weigh(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64]);
}

impl<N: LevelNoise> BatchModel<1> for LevelModel<N> {
    type Observation = f64;
    const WEIGHTS: Weights = N::WEIGHTS;
    fn initial(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
        self.0.initial(x, noise);
    }
    #[inline(always)]
    fn propagate(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
        self.0.propagate(x, noise);
    }
    #[inline(always)]
    fn weigh(&self, [x]: [&[f64]; 1], z: &f64, out: &mut [f64]) {
        N::weigh(&self.0, x, *z, out);
    }
}

/// Gaussian noise: log-likelihood `-r^2 / 2 sigma^2`.
struct GaussianNoise;
/// Student-t noise, any nu: log-likelihood `-(nu + 1)/2 ln(1 + r^2 / nu sigma^2)` through
/// the vectorisable polynomial `ln`.
struct StudentNoise;
/// Student-t noise with nu = 30: the likelihood itself, `(1 + r^2 / 30 sigma^2)^-15.5`.
struct StudentT30Noise;
/// Student-t noise with nu = 4: the likelihood itself, `(1 + r^2 / 4 sigma^2)^-2.5`.
struct StudentT4Noise;

impl LevelNoise for GaussianNoise {
    const WEIGHTS: Weights = Weights::Log;
    #[inline(always)]
    fn weigh(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64]) {
        let c = -0.5 * level.inv_sigma2;
        for (o, &v) in out.iter_mut().zip(x) {
            let r = z - v;
            *o = c * r * r;
        }
    }
}

impl LevelNoise for StudentNoise {
    const WEIGHTS: Weights = Weights::Log;
    #[inline(always)]
    fn weigh(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64]) {
        // Constant terms dropped: they cancel in the weights.
        let c = -level.half_nu_plus_one;
        weigh_t(level, x, z, out, |b| c * rpf::fastmath::ln(b));
    }
}

impl LevelNoise for StudentT30Noise {
    const WEIGHTS: Weights = Weights::Linear;
    #[inline(always)]
    fn weigh(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64]) {
        // b^-15.5 = 1 / (b^8 b^4 b^2 b sqrt(b)). Capped at b = 1e12 (a reading 5e6 sigma
        // from the particle), where the density is 1e-186: the engine multiplies it into
        // stored weights that it keeps above 1e-100 per chunk, so the product stays a
        // normal double (uncapped, a 1e11 sigma spike gave 0 for every particle and
        // `AllZeroLikelihood`). At the cap the density is flat, which is what a Student-t
        // does with so gross an outlier anyway (two particles' weights tend to a ratio
        // of 1).
        weigh_t(level, x, z, out, |b| {
            let b = b.min(1e12);
            let b2 = b * b;
            let b4 = b2 * b2;
            let b8 = b4 * b4;
            1.0 / (b8 * b4 * b2 * b * b.sqrt())
        });
    }
}

impl LevelNoise for StudentT4Noise {
    const WEIGHTS: Weights = Weights::Linear;
    #[inline(always)]
    fn weigh(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64]) {
        weigh_t(level, x, z, out, |b| 1.0 / (b * b * b.sqrt()));
    }
}

/// The Student-t weights' shared loop: `out_i = density(1 + (z - x_i)^2 / (nu sigma^2))`,
/// inlined into each density so that the loop stays one vectorised pass.
#[inline(always)]
fn weigh_t(level: &StaticLevel, x: &[f64], z: f64, out: &mut [f64], density: impl Fn(f64) -> f64) {
    let a = level.inv_nu_sigma2;
    for (o, &v) in out.iter_mut().zip(x) {
        let r = z - v;
        *o = density(1.0 + r * r * a);
    }
}

/// Robust noise scale: 1.4826 MAD of first differences / sqrt(2); falls back to the
/// standard deviation of the differences for heavily quantised data (MAD = 0).
fn noise_scale(z: &[f64]) -> f64 {
    if z.len() < 2 {
        return 0.0;
    }
    let diffs: Vec<f64> = z.windows(2).map(|w| w[1] - w[0]).collect();
    let (_, mad_sigma) = super::median_and_mad_sigma(&mut diffs.clone());
    if mad_sigma > 0.0 {
        return mad_sigma / std::f64::consts::SQRT_2;
    }
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    (diffs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / diffs.len() as f64).sqrt()
        / std::f64::consts::SQRT_2
}

fn median(v: &[f64]) -> f64 {
    super::median_in_place(&mut v.to_vec())
}

/// SplitMix64 of (seed, key, axis): independent, thread-count-free streams per series.
fn series_seed(seed: u64, key: u64, axis: usize) -> u64 {
    let mut z = seed
        ^ key.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (axis as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
