//! The batch engine: the exact (Kalman) posterior, unbiased resampling across chunks,
//! bit-identical results across thread counts, the vectorised normals, bad input.

use nalgebra::SVector;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::{Distribution, StandardNormal};
use regularized_pf::batch::{BatchModel, BatchRpf, Noise, Parallel, PerParticle, Simd, Weights};
use regularized_pf::{
    Config, Epanechnikov, Error, Gaussian, Kernel, Multinomial, Resampler, Residual, Stratified,
    Systematic, model::RandomWalk,
};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

use crate::common;
use common::{V1, kalman, ks, track};

/// Mean over steps 10..60 of |mean - m_KF| / sqrt(P_KF) and |var / P_KF - 1|.
fn errors_against_kalman<M, K>(model: M, kernel: K, n: usize, simd: Simd, seed: u64) -> (f64, f64)
where
    M: BatchModel<1, Observation = V1>,
    K: Kernel + Sync,
{
    let zs = track(60, 99);
    let kf = kalman(&zs);
    let cfg = Config::new(n).unwrap().with_shrinkage(true);
    let mut f = BatchRpf::new(model, kernel, Systematic, cfg, seed)
        .unwrap()
        .with_simd(simd);
    let (mut em, mut ev) = (0.0, 0.0);
    for (k, (z, &(m, p))) in zs.iter().zip(&kf).enumerate() {
        let r = f.step(z).unwrap();
        if k >= 10 {
            em += (r.mean[0] - m).abs() / p.sqrt();
            ev += (r.covariance[(0, 0)] / p - 1.0).abs();
        }
    }
    (em / 50.0, ev / 50.0)
}

/// The bounds of `tests/filter.rs` (1.6 sqrt(2/N) on the mean, 1.6 sqrt(4/N) on the
/// variance: twice the expected Monte-Carlo error with ESS >= N/2), for the batch model,
/// the per-particle adapter, both kernels and both SIMD levels.
#[test]
fn converges_to_the_kalman_filter() {
    let rw = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    for n in [1_000usize, 10_000, 100_000] {
        let tol_m = 1.6 * (2.0 / n as f64).sqrt();
        let tol_v = 1.6 * (4.0 / n as f64).sqrt();
        let cases = [
            (
                "batch",
                errors_against_kalman(rw, Gaussian, n, Simd::Auto, 7),
            ),
            (
                "portable",
                errors_against_kalman(rw, Gaussian, n, Simd::Portable, 8),
            ),
            (
                "adapter",
                errors_against_kalman(PerParticle(rw), Gaussian, n, Simd::Auto, 9),
            ),
            (
                "epanechnikov",
                errors_against_kalman(rw, Epanechnikov, n, Simd::Auto, 10),
            ),
            (
                "user kernel",
                errors_against_kalman(rw, UniformKernel, n, Simd::Auto, 11),
            ),
        ];
        for (name, (em, ev)) in cases {
            assert!(
                em < tol_m,
                "{name}, N = {n}: mean error {em} (tolerance {tol_m})"
            );
            assert!(
                ev < tol_v,
                "{name}, N = {n}: variance error {ev} (tolerance {tol_v})"
            );
        }
    }
}

/// Uniform prior on (0, 1), weights x^3, no propagation: the offspring of each particle
/// are visible as copies when the bandwidth is 0.
#[derive(Clone, Copy)]
struct Cubed;
impl BatchModel<1> for Cubed {
    type Observation = ();
    fn initial(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
        noise.fill_uniforms(x);
    }
    fn propagate(&self, _x: [&mut [f64]; 1], _noise: &mut Noise) {}
    fn weigh(&self, [x]: [&[f64]; 1], _z: &(), out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = 3.0 * v.ln();
        }
    }
}

/// The same weights as plain likelihoods.
#[derive(Clone, Copy)]
struct CubedLinear;
impl BatchModel<1> for CubedLinear {
    type Observation = ();
    const WEIGHTS: Weights = Weights::Linear;
    fn initial(&self, x: [&mut [f64]; 1], noise: &mut Noise) {
        Cubed.initial(x, noise);
    }
    fn propagate(&self, _x: [&mut [f64]; 1], _noise: &mut Noise) {}
    fn weigh(&self, [x]: [&[f64]; 1], _z: &(), out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = v * v * v;
        }
    }
}

/// (value, copies) of every particle after one resampling step of `n` particles.
fn offspring<M: BatchModel<1, Observation = ()> + Clone + Send, S: Resampler + Send>(
    model: M,
    s: S,
    n: usize,
    seed: u64,
    threads: usize,
) -> Vec<(f64, usize)> {
    let cfg = Config::new(n)
        .unwrap()
        .with_threshold(1.0)
        .unwrap()
        .with_bandwidth_scale(0.0)
        .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut f = BatchRpf::new(model, Gaussian, s, cfg, seed)
            .unwrap()
            .with_parallel(Parallel::Always);
        let before: Vec<f64> = f.particles().iter().map(|p| p[0]).collect();
        assert!(f.step(&()).unwrap().resampled);
        let mut after: Vec<f64> = f.particles().iter().map(|p| p[0]).collect();
        after.sort_by(f64::total_cmp);
        before
            .iter()
            .map(|&v| {
                let lo = after.partition_point(|&a| a < v);
                let hi = after.partition_point(|&a| a <= v);
                (v, hi - lo)
            })
            .collect()
    })
}

/// Systematic resampling run chunk by chunk (3.4 chunks of 1024): every particle has
/// floor(N w) or ceil(N w) children, also across chunk boundaries, on 1 and 2 threads.
#[test]
fn systematic_children_are_floor_or_ceil_of_n_w_across_chunks() {
    let n = 3500;
    for threads in [1, 2] {
        for (seed, linear) in [(1, false), (2, true), (3, false)] {
            let kids = if linear {
                offspring(CubedLinear, Systematic, n, seed, threads)
            } else {
                offspring(Cubed, Systematic, n, seed, threads)
            };
            let total: f64 = kids.iter().map(|(v, _)| v.powi(3)).sum();
            assert_eq!(kids.iter().map(|k| k.1).sum::<usize>(), n);
            for (v, c) in kids {
                let e = n as f64 * v.powi(3) / total;
                assert!(
                    (c as f64 - e).abs() < 1.0 + 1e-9,
                    "value {v}: {c} children, expected {e}"
                );
            }
        }
    }
}

/// Uniform prior on (0, 1), weights x^k: for large k a few particles hold almost all the
/// weight and the rest span hundreds of orders of magnitude.
#[derive(Clone, Copy)]
struct Power(f64);
impl BatchModel<1> for Power {
    type Observation = ();
    fn initial(&self, x: [&mut [f64]; 1], noise: &mut Noise) {
        Cubed.initial(x, noise);
    }
    fn propagate(&self, _x: [&mut [f64]; 1], _noise: &mut Noise) {}
    fn weigh(&self, [x]: [&[f64]; 1], _z: &(), out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = self.0 * v.ln();
        }
    }
}

/// The chunked systematic scheme (its first pass sums each chunk's weights in 8 rows of
/// 128, each row offset by the rows before it) on extreme weights and sizes that end
/// mid-row and mid-chunk: every particle still has floor(N w) or ceil(N w) children and
/// the counts add up to N, on 1 and 2 threads.
#[test]
fn systematic_children_are_floor_or_ceil_under_extreme_weights() {
    for (n, k, seed) in [
        (2500, 30.0, 7),
        (2500, 300.0, 8),
        (1037, 3000.0, 9),
        (130, 1.0, 10),
    ] {
        for threads in [1, 2] {
            let kids = offspring(Power(k), Systematic, n, seed, threads);
            assert_eq!(kids.iter().map(|k| k.1).sum::<usize>(), n);
            let lmax = kids
                .iter()
                .map(|(v, _)| k * v.ln())
                .fold(f64::MIN, f64::max);
            let total: f64 = kids.iter().map(|(v, _)| (k * v.ln() - lmax).exp()).sum();
            for (v, c) in kids {
                let e = n as f64 * (k * v.ln() - lmax).exp() / total;
                assert!(
                    (c as f64 - e).abs() < 1.0 + 1e-9,
                    "n {n}, k {k}: value {v}: {c} children, expected {e}"
                );
            }
        }
    }
}

/// Stratified resampling, also run chunk by chunk: one point per stratum of width
/// W / N, so a particle's interval of N w strata holds within 2 of N w points (and the
/// counts add up to N), on 1 and 2 threads.
#[test]
fn stratified_children_are_within_two_of_n_w_across_chunks() {
    let n = 3500;
    for threads in [1, 2] {
        for seed in [4, 5] {
            let kids = offspring(Cubed, Stratified, n, seed, threads);
            let total: f64 = kids.iter().map(|(v, _)| v.powi(3)).sum();
            assert_eq!(kids.iter().map(|k| k.1).sum::<usize>(), n);
            for (v, c) in kids {
                let e = n as f64 * v.powi(3) / total;
                assert!(
                    (c as f64 - e).abs() < 2.0,
                    "value {v}: {c} children, expected {e}"
                );
            }
        }
    }
}

/// Chi-square of children per value bin over 200 resamplings against N W_bin / W: every
/// scheme (the sequential ones through the flattened weights) is unbiased. Multinomial
/// has the largest variance, so chi-square(K - 1)'s 0.999 quantile is conservative for
/// the others; a biased scheme gives thousands.
#[test]
fn every_resampler_is_unbiased_on_the_engine() {
    fn chi2<S: Resampler + Copy + Send>(s: S) -> (f64, f64) {
        let (n, bins, reps) = (2500, 20, 200);
        let (mut obs, mut exp) = (vec![0.0; bins], vec![0.0; bins]);
        for rep in 0..reps {
            let kids = offspring(Cubed, s, n, 100 + rep, 1);
            let total: f64 = kids.iter().map(|(v, _)| v.powi(3)).sum();
            for (v, c) in kids {
                let b = ((v * bins as f64) as usize).min(bins - 1);
                obs[b] += c as f64;
                exp[b] += n as f64 * v.powi(3) / total;
            }
        }
        let stat: f64 = obs.iter().zip(&exp).map(|(o, e)| (o - e).powi(2) / e).sum();
        (
            stat,
            ChiSquared::new(bins as f64 - 1.0)
                .unwrap()
                .inverse_cdf(0.999),
        )
    }
    for (name, (stat, crit)) in [
        ("systematic", chi2(Systematic)),
        ("stratified", chi2(Stratified)),
        ("multinomial", chi2(Multinomial)),
        ("residual", chi2(Residual)),
    ] {
        assert!(stat < crit, "{name}: chi-square {stat} (critical {crit})");
    }
}

/// (particles, weights, per-step mean, ess, resampled) of 30 steps of a 2-D random walk.
type Run = (
    Vec<SVector<f64, 2>>,
    Vec<f64>,
    Vec<(SVector<f64, 2>, f64, bool)>,
);

fn run_2d<S: Resampler + Send, K: Kernel + Sync + Send>(
    s: S,
    k: K,
    threads: usize,
    parallel: Parallel,
    simd: Simd,
) -> Run {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let model = RandomWalk::<2>::new(0.5, 1.0).unwrap();
        let cfg = Config::new(5000).unwrap().with_shrinkage(true);
        let mut f = BatchRpf::new(model, k, s, cfg, 11)
            .unwrap()
            .with_parallel(parallel)
            .with_simd(simd);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut reports = Vec::new();
        for _ in 0..30 {
            let z = SVector::<f64, 2>::from_fn(|_, _| StandardNormal.sample(&mut rng));
            let r = f.step(&z).unwrap();
            reports.push((r.mean, r.ess, r.resampled));
        }
        (f.particles(), f.weights(), reports)
    })
}

/// Same seed, one thread or two (5 chunks), the parallel and the sequential resamplers:
/// bit-identical states, weights and reports; and the same between the AVX-512 and AVX2
/// levels (on a CPU with both; elsewhere both resolve to the same level, and the test
/// says so).
#[test]
fn results_are_bit_identical_across_thread_counts() {
    let (auto, avx2) = (Simd::Auto.resolved(), Simd::Avx2.resolved());
    if auto == avx2 {
        eprintln!("levels compared: {auto} with itself (this CPU has no second vector level)");
    } else {
        assert_eq!((auto, avx2), ("avx512", "avx2"), "unexpected resolution");
        eprintln!("levels compared: {auto} with {avx2}");
    }
    fn check<S: Resampler + Copy + Send, K: Kernel + Sync + Copy + Send>(s: S, k: K) {
        let one = run_2d(s, k, 1, Parallel::Never, Simd::Auto);
        let two = run_2d(s, k, 2, Parallel::Always, Simd::Auto);
        let one_forced = run_2d(s, k, 1, Parallel::Always, Simd::Auto);
        let avx2 = run_2d(s, k, 2, Parallel::Always, Simd::Avx2);
        let bits = |r: &Run| -> Vec<u64> {
            r.0.iter()
                .flat_map(|p| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                .chain(r.1.iter().map(|w| w.to_bits()))
                .chain(
                    r.2.iter()
                        .flat_map(|(m, e, _)| [m[0].to_bits(), m[1].to_bits(), e.to_bits()]),
                )
                .collect()
        };
        assert_eq!(bits(&one), bits(&two));
        assert_eq!(bits(&one), bits(&one_forced));
        assert_eq!(bits(&one), bits(&avx2));
        assert!(one.2.iter().any(|r| r.2), "no resampling happened");
    }
    check(Systematic, Gaussian);
    check(Stratified, Gaussian);
    check(Residual, Epanechnikov);
}

/// KS statistic of `xs` against `cdf`.
/// 1e6 normals drawn in pieces of awkward lengths (the spare-normal bookkeeping), at the
/// detected and the portable level: KS at alpha = 0.001 (critical 1.949 / sqrt(n)), mean and variance
/// within 5 standard errors, and the lag-1 correlation within 5 / sqrt(n).
#[test]
fn vectorised_normals_are_standard_normal() {
    let normal = Normal::new(0.0, 1.0).unwrap();
    for simd in [Simd::Auto, Simd::Portable] {
        let mut noise = Noise::from_seed_and_stream(3, 1).with_simd(simd);
        let mut xs = Vec::with_capacity(1_000_000);
        let mut piece = 1;
        while xs.len() < 1_000_000 {
            let mut buf = vec![0.0; piece.min(1_000_000 - xs.len())];
            noise.fill_normals(&mut buf);
            xs.extend_from_slice(&buf);
            piece = piece * 7 % 1031 + 1;
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / n;
        assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "variance {var}");
        assert!(lag1.abs() < 5.0 / n.sqrt(), "lag-1 correlation {lag1}");
        // Box-Muller's pairs are 8 apart in a block (lanes l and l + 8), radius and angle
        // from two bit fields of one draw: the two normals of a pair, and their squares
        // (which share the radius), are uncorrelated if those fields are independent.
        let pairs = xs
            .chunks_exact(16)
            .flat_map(|g| (0..8).map(move |l| (g[l], g[l + 8])));
        let (mut c1, mut c2, mut m) = (0.0, 0.0, 0.0);
        for (a, b) in pairs {
            c1 += a * b;
            c2 += (a * a - 1.0) * (b * b - 1.0) / 2.0;
            m += 1.0;
        }
        let (c1, c2) = (c1 / m, c2 / m);
        assert!(c1.abs() < 5.0 / m.sqrt(), "{simd:?}: pair correlation {c1}");
        assert!(
            c2.abs() < 5.0 / m.sqrt(),
            "{simd:?}: pair correlation of squares {c2}"
        );
        let d = ks(xs, |x| normal.cdf(x));
        assert!(d < 1.949 / n.sqrt(), "KS {d}");
    }
    // add_scaled_normals draws the same stream as fill_normals.
    let (mut a, mut b) = (
        Noise::from_seed_and_stream(4, 0),
        Noise::from_seed_and_stream(4, 0),
    );
    let mut x = vec![1.0; 777];
    let mut z = vec![0.0; 777];
    a.add_scaled_normals(&mut x, 2.0);
    b.fill_normals(&mut z);
    assert!(x.iter().zip(&z).all(|(x, z)| *x == 1.0 + 2.0 * z));
}

#[test]
fn uniforms_are_uniform_and_streams_differ() {
    let mut noise = Noise::from_seed_and_stream(5, 0);
    let mut u = vec![0.0; 200_000];
    noise.fill_uniforms(&mut u);
    assert!(u.iter().all(|&v| (0.0..1.0).contains(&v)));
    let n = u.len() as f64;
    let d = ks(u.clone(), |x| x.clamp(0.0, 1.0));
    assert!(d < 1.949 / n.sqrt(), "KS {d}");
    let mut other = vec![0.0; 200_000];
    Noise::from_seed_and_stream(5, 1).fill_uniforms(&mut other);
    let corr = u
        .iter()
        .zip(&other)
        .map(|(a, b)| (a - 0.5) * (b - 0.5))
        .sum::<f64>()
        / n
        * 12.0;
    assert!(
        corr.abs() < 5.0 / n.sqrt(),
        "correlation of streams 0 and 1: {corr}"
    );
}

/// Tail frequencies over 1e8 draws at the detected and the portable level:
/// P(|z| > 3.654) = 2.58e-4, P(|z| > 4) = 6.334e-5 and P(|z| > 5) = 5.733e-7 (25800,
/// 6334 and 57.3 expected), within 4 Poisson standard deviations. (Box-Muller's
/// radius comes from 31 bits, u1 = (k + 1/2) 2^-31: |z| > 5 is u1 < 3.7e-6, about 8000
/// values of k, so the tail is not coarse there.) 1e8 block normals take
/// 0.2 s in release and 2-3 s in the test profile, so it runs in CI.
#[test]
fn normal_tails_over_1e8_draws() {
    for simd in [Simd::Auto, Simd::Portable] {
        tails(Noise::from_seed_and_stream(6, 0).with_simd(simd));
    }
}

fn tails(mut noise: Noise) {
    let mut buf = vec![0.0; 1 << 16];
    let (mut over_r, mut over4, mut over5, mut drawn) = (0u64, 0u64, 0u64, 0u64);
    while drawn < 100_000_000 {
        noise.fill_normals(&mut buf);
        over_r += buf
            .iter()
            .filter(|z| z.abs() > 3.654_152_885_361_009)
            .count() as u64;
        over4 += buf.iter().filter(|z| z.abs() > 4.0).count() as u64;
        over5 += buf.iter().filter(|z| z.abs() > 5.0).count() as u64;
        drawn += buf.len() as u64;
    }
    let n = drawn as f64;
    let p_r = 2.0 * Normal::new(0.0, 1.0).unwrap().sf(3.654_152_885_361_009);
    for (count, p) in [(over_r, p_r), (over4, 6.334_248e-5), (over5, 5.733_031e-7)] {
        let e = n * p;
        assert!(
            (count as f64 - e).abs() < 4.0 * e.sqrt(),
            "{count} beyond, expected {e}"
        );
    }
}

/// A model whose weigh writes a given value, and whose propagation can poison a particle.
#[derive(Clone, Copy)]
struct Fixed {
    ll: f64,
    poison: bool,
}
impl BatchModel<1> for Fixed {
    type Observation = ();
    fn initial(&self, [x]: [&mut [f64]; 1], noise: &mut Noise) {
        noise.fill_normals(x);
    }
    fn propagate(&self, [x]: [&mut [f64]; 1], _noise: &mut Noise) {
        if self.poison && x.len() > 7 {
            x[7] = f64::NAN;
        }
    }
    fn weigh(&self, [_x]: [&[f64]; 1], _z: &(), out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = self.ll);
        if self.ll == 1.0 && out.len() > 3 {
            out[3] = f64::NAN;
        }
    }
}

#[test]
fn bad_input_is_a_typed_error_and_the_filter_survives() {
    let cfg = Config::new(3000).unwrap();
    let mk =
        |ll, poison| BatchRpf::new(Fixed { ll, poison }, Gaussian, Systematic, cfg, 1).unwrap();
    // NaN at particle 3 of chunk 0.
    assert_eq!(
        mk(1.0, false).step(&()).unwrap_err(),
        Error::NanLikelihood { particle: 3 }
    );
    assert!(matches!(
        mk(f64::INFINITY, false).step(&()),
        Err(Error::NanLikelihood { .. })
    ));
    assert_eq!(
        mk(f64::NEG_INFINITY, false).step(&()).unwrap_err(),
        Error::AllZeroLikelihood { particles: 3000 }
    );
    let mut f = mk(0.0, true);
    assert!(matches!(f.step(&()), Err(Error::NonFiniteParticle { .. })));
    // Weights were reset: still normalised and finite.
    let w = f.weights();
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12 && w.iter().all(|w| w.is_finite()));
    // Equal finite log-likelihoods: ESS = N, no resampling at threshold 0.5.
    let r = mk(-3.0, false).step(&()).unwrap();
    assert!((r.ess - 3000.0).abs() < 1e-6 && !r.resampled);
    assert!(f.particle(3000).is_none() && f.particle(2999).is_some());
}

/// A user's kernel with only the required methods (drawn one particle at a time through
/// `Kernel::fill_batch`'s default): uniform on [-sqrt 3, sqrt 3] per coordinate, variance 1.
#[derive(Clone, Copy)]
struct UniformKernel;

impl Kernel for UniformKernel {
    fn sample<const D: usize, R: rand::Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D> {
        SVector::from_fn(|_, _| 3f64.sqrt() * (2.0 * rng.random::<f64>() - 1.0))
    }
    fn bandwidth_constant(&self, n: usize) -> f64 {
        (4.0 / (n as f64 + 2.0)).powf(1.0 / (n as f64 + 4.0))
    }
    fn variance(&self, _n: usize) -> f64 {
        1.0
    }
}

/// A user's resampler that emits `count` ancestors, all equal to `index`.
struct Broken {
    count: usize,
    index: usize,
}

impl Resampler for Broken {
    fn resample_with<R, F>(&self, _w: &[f64], _total: f64, rng: &mut R, mut emit: F)
    where
        R: rand::Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        for _ in 0..self.count {
            emit(self.index, rng);
        }
    }
}

/// On the batch engine too, a resampler emitting too many, too few or out-of-range
/// ancestors is a typed error, and the particles stay as propagated (finite, N of them)
/// with equal weights.
#[test]
fn a_resampler_breaking_its_contract_is_a_typed_error_on_the_engine() {
    let n = 3000; // three chunks
    for (count, index, bad) in [(n + 1, 0, None), (n - 1, 0, None), (n, n + 5, Some(n + 5))] {
        let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
        let cfg = Config::new(n).unwrap().with_threshold(1.0).unwrap();
        let mut f = BatchRpf::new(model, Gaussian, Broken { count, index }, cfg, 4).unwrap();
        let evidence = f.log_evidence();
        let err = f.step(&V1::new(0.3)).unwrap_err();
        // A failed step adds nothing to the evidence.
        assert_eq!(f.log_evidence(), evidence);
        assert_eq!(
            err,
            Error::ResamplerContract {
                emitted: count,
                particles: n,
                bad_ancestor: bad
            }
        );
        assert_eq!(f.particles().len(), n);
        assert!(f.particles().iter().all(|p| p[0].is_finite()));
        assert!(
            f.weights()
                .iter()
                .all(|&w| (w - 1.0 / n as f64).abs() < 1e-15)
        );
    }
}

/// A user's resampler is what the engine runs: the parallel fast path is only for this
/// crate's schemes (`Resampler::built_in` needs a `BuiltIn`, which only this crate can
/// make). Before, a user's type that answered `is_stratified() == true` was silently
/// replaced by the engine's stratified scheme. Here every child descends from particle 7,
/// so with the kernel off (bandwidth scale 0) all particles equal its propagated value.
#[test]
fn the_engine_runs_a_users_resampler_not_its_own() {
    let n = 2500;
    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let cfg = Config::new(n)
        .unwrap()
        .with_threshold(1.0)
        .unwrap()
        .with_bandwidth_scale(0.0)
        .unwrap();
    let mut f = BatchRpf::new(model, Gaussian, Broken { count: n, index: 7 }, cfg, 9).unwrap();
    f.step(&V1::new(0.3)).unwrap();
    let p = f.particles();
    assert!(
        p.iter().all(|x| x == &p[0]),
        "not all children of one particle"
    );
    assert!(regularized_pf::Systematic.built_in().is_some());
    assert!(Broken { count: 1, index: 0 }.built_in().is_none());
}

/// Both engines through one trait: the same generic code tracks the random walk on either,
/// and each estimate stays within 4 Monte Carlo standard errors of the Kalman filter's
/// (posterior sd / sqrt(N_eff), N_eff at least N / 4 here).
#[test]
fn both_engines_run_through_one_filter_trait() {
    use regularized_pf::{ParticleFilter, Rpf};
    fn run<F: ParticleFilter<1, Observation = V1>>(f: &mut F, zs: &[V1]) -> Vec<f64> {
        zs.iter()
            .map(|z| {
                f.step(z).unwrap();
                let w: f64 = f.weights().iter().sum();
                assert!((w - 1.0).abs() < 1e-9, "weights sum to {w}");
                f.estimate()[0]
            })
            .collect()
    }
    let zs = track(50, 21);
    let exact = kalman(&zs);
    let n = 4000;
    let model = || RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let cfg = || Config::new(n).unwrap();
    let reference = run(
        &mut Rpf::seed_from_u64(model(), Gaussian, Systematic, cfg(), 5).unwrap(),
        &zs,
    );
    let batch = run(
        &mut BatchRpf::seed_from_u64(model(), Gaussian, Systematic, cfg(), 5).unwrap(),
        &zs,
    );
    for (k, ((a, b), (m, p))) in reference.iter().zip(&batch).zip(&exact).enumerate() {
        let se = (p / (n as f64 / 4.0)).sqrt();
        assert!(
            (a - m).abs() < 4.0 * se + 0.02,
            "reference, step {k}: {a} vs {m}"
        );
        assert!(
            (b - m).abs() < 4.0 * se + 0.02,
            "batch, step {k}: {b} vs {m}"
        );
    }
}

/// A model that drives a chunk's total weight subnormal: step 1 leaves particle 0 with
/// weight 1 and the others e^-710 (subnormal), step 2 takes particle 0 to 0 and keeps
/// particle 1. The chunk's total is then 4.5e-309, whose reciprocal overflows.
#[derive(Clone, Copy)]
struct Subnormal;
impl BatchModel<1> for Subnormal {
    type Observation = u32;
    fn initial(&self, [x]: [&mut [f64]; 1], _noise: &mut Noise) {
        x.iter_mut().enumerate().for_each(|(k, v)| *v = k as f64);
    }
    fn propagate(&self, _x: [&mut [f64]; 1], _noise: &mut Noise) {}
    fn weigh(&self, [x]: [&[f64]; 1], step: &u32, out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = match (step, v as u32) {
                (1, 0) | (2, 1) => 0.0,
                (1, _) => -710.0,
                _ => -1000.0,
            };
        }
    }
}

/// Weights that underflow to a subnormal chunk total are rescaled, not turned into NaN
/// (before: "log-likelihood is NaN" on step 2, the 0 * inf of a reciprocal that
/// overflowed).
#[test]
fn a_subnormal_chunk_total_is_rescaled_not_nan() {
    let cfg = Config::new(3000).unwrap().with_threshold(1e-9).unwrap();
    for simd in [Simd::Auto, Simd::Portable] {
        let mut f = BatchRpf::new(Subnormal, Gaussian, Systematic, cfg, 1)
            .unwrap()
            .with_simd(simd);
        f.step(&1).unwrap();
        let r = f.step(&2).unwrap();
        // Particle 1 of each of the three chunks carries the weight.
        assert!((r.ess - 3.0).abs() < 1e-9, "{simd:?}: ESS {}", r.ess);
        assert!(f.log_evidence().is_finite());
        let w = f.weights();
        assert!(w.iter().all(|v| v.is_finite()));
        assert!((w[1] + w[1025] + w[2049] - 1.0).abs() < 1e-12);
    }
}

/// A model under which the short last chunk (10 particles of 1034) has zero weight and
/// the full chunk log-likelihood -400: the zero chunk's scale (0) lies 400 above the
/// other's.
#[derive(Clone, Copy)]
struct DeadChunk;
impl BatchModel<1> for DeadChunk {
    type Observation = ();
    fn initial(&self, [x]: [&mut [f64]; 1], _noise: &mut Noise) {
        let len = x.len() as f64;
        x.iter_mut().for_each(|v| *v = len);
    }
    fn propagate(&self, _x: [&mut [f64]; 1], _noise: &mut Noise) {}
    fn weigh(&self, [x]: [&[f64]; 1], _z: &(), out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = if v == 10.0 { f64::NEG_INFINITY } else { -400.0 };
        }
    }
}

/// A chunk whose weights are all zero adds nothing to the sums (before: its factor
/// exp(400), squared, was inf, and inf x 0 made the ESS NaN; after ~1100 totally
/// degenerate steps a random walk failed with a wrong "particle 0 is not finite").
#[test]
fn a_chunk_with_no_weight_adds_nothing() {
    for simd in [Simd::Auto, Simd::Portable] {
        let mut f = BatchRpf::new(
            DeadChunk,
            Gaussian,
            Systematic,
            Config::new(1034).unwrap(),
            1,
        )
        .unwrap()
        .with_simd(simd);
        let r = f.step(&()).unwrap();
        assert!((r.ess - 1024.0).abs() < 1e-9, "{simd:?}: ESS {}", r.ess);
        assert!((r.log_evidence - (-400.0 + (1024.0f64 / 1034.0).ln())).abs() < 1e-9);
    }
}

/// Equal weights are kept as a flag per chunk, not written (a resampling used to write N
/// ones): `weights()` must read them as equal at construction and right after a
/// resampling, and the next step must start from them (its weights proportional to its
/// likelihoods alone, here the Gaussian log-likelihood of `RandomWalk`).
#[test]
fn weights_are_equal_after_construction_and_resampling_and_the_next_step_starts_from_them() {
    let n = 3000;
    let model = RandomWalk::<1>::new(0.5, 1.0).unwrap();
    let cfg = Config::new(n).unwrap().with_threshold(1.0).unwrap();
    let mut f = BatchRpf::new(model, Gaussian, Systematic, cfg, 5).unwrap();
    let equal = |w: &[f64]| w.iter().all(|&w| (w * n as f64 - 1.0).abs() < 1e-12);
    assert!(equal(&f.weights()));
    let r = f.step(&V1::new(0.4)).unwrap();
    assert!(r.resampled && equal(&f.weights()));
    // A step that does not resample: the weights are exp(-(z - x)^2 / 2r), normalised.
    let cfg = Config::new(n).unwrap().with_threshold(1e-9).unwrap();
    let mut g = BatchRpf::new(model, Gaussian, Systematic, cfg, 5).unwrap();
    g.step(&V1::new(0.4)).unwrap();
    // Force a resampling through the reset that an error makes (NaN observation).
    assert!(g.step(&V1::new(f64::NAN)).is_err());
    assert!(equal(&g.weights()));
    let z = 0.7;
    let r = g.step(&V1::new(z)).unwrap();
    assert!(!r.resampled);
    let lik: Vec<f64> = g
        .particles()
        .iter()
        .map(|p| (-(z - p[0]).powi(2) / 2.0).exp())
        .collect();
    let total: f64 = lik.iter().sum();
    for (w, l) in g.weights().iter().zip(&lik) {
        assert!((w - l / total).abs() < 1e-12 * (1.0 + l / total));
    }
}
