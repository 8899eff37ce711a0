//! Particle-steps per second of the regularized particle filter.
//!
//! ```text
//! cargo run --release --example throughput -- --particles N --steps T --dim D \
//!     [--engine batch|scalar|adapter] [--threads K] [--resampler R] [--kernel K]
//!     [--simd auto|avx2|portable] [--baseline]
//! ```
//! Model: random walk x_k = x_(k-1) + N(0, I), observation z_k = x_k + N(0, I) from a
//! simulated track, resampling at N_eff < N/2, Gaussian kernel by default. Engines:
//! `batch` (the batched [`rpf::batch::BatchRpf`] with the model's batch form), `scalar`
//! (the per-particle [`rpf::Rpf`]) and `adapter` (the batch engine running the
//! per-particle model through [`rpf::batch::PerParticle`]). `--threads` sets the size of
//! rayon's pool (the batch engine then uses threads from any size with more than one
//! chunk); `--baseline` also times the minimal bootstrap filter of the `benches` package,
//! single thread, on the same track. The last line printed is the filter's
//! particle-steps per second.

use std::time::Instant;

use benches::{Bootstrap, track};
use clap::{Parser, ValueEnum};
use nalgebra::SVector;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rpf::batch::{BatchModel, BatchRpf, Noise, Parallel, PerParticle, Simd};
use rpf::{
    Config, Epanechnikov, Gaussian, Kernel, Multinomial, Resampler, Residual, Rpf, Stratified,
    Systematic, model::RandomWalk,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Engine {
    Batch,
    Scalar,
    Adapter,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ResamplerArg {
    Systematic,
    Stratified,
    Multinomial,
    Residual,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SimdArg {
    Auto,
    Avx2,
    Portable,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum KernelArg {
    Gaussian,
    Epanechnikov,
}

#[derive(Debug, Parser)]
#[command(
    name = "throughput",
    version,
    about = "RPF throughput in particle-steps per second"
)]
struct Args {
    /// Number of particles N.
    #[arg(long, default_value_t = 100_000)]
    particles: usize,
    /// Number of filter steps T.
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// State dimension D (1 to 6).
    #[arg(long, default_value_t = 1)]
    dim: usize,
    /// Which filter.
    #[arg(long, value_enum, default_value_t = Engine::Batch)]
    engine: Engine,
    /// Threads of rayon's pool (batch and adapter engines); 1 = single thread.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Resampling scheme.
    #[arg(long, value_enum, default_value_t = ResamplerArg::Systematic)]
    resampler: ResamplerArg,
    /// Regularisation kernel.
    #[arg(long, value_enum, default_value_t = KernelArg::Gaussian)]
    kernel: KernelArg,
    /// Instruction set of the batch engine (auto: the best detected, AVX-512 or AVX2).
    #[arg(long, value_enum, default_value_t = SimdArg::Auto)]
    simd: SimdArg,
    /// Also time the minimal bootstrap baseline (single thread).
    #[arg(long)]
    baseline: bool,
    /// Time only the batch engine's normals (`Noise::fill_normals`, 4096 at a time) at
    /// each level, ns per normal.
    #[arg(long)]
    normals: bool,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// N_eff threshold of the filters, a fraction of N in (0, 1]: 1 resamples every step,
    /// 1e-9 almost never (the step without its resampling). The default is the crate's.
    #[arg(long)]
    threshold: Option<f64>,
}

/// The filters' settings: `N` particles and `--threshold` if given.
fn config(a: &Args) -> Result<Config, rpf::Error> {
    let c = Config::new(a.particles)?;
    match a.threshold {
        Some(t) => c.with_threshold(t),
        None => Ok(c),
    }
}

type Track<const D: usize> = Vec<SVector<f64, D>>;

fn report(name: &str, a: &Args, dt: f64, resamples: usize) {
    let work = a.particles as f64 * a.steps as f64;
    accel_cal::say(format_args!(
        "{name}: N = {}, D = {}, T = {}, {dt:.3} s, {:.2} ns per particle-step, resampled {resamples}/{} steps",
        a.particles,
        a.dim,
        a.steps,
        dt * 1e9 / work,
        a.steps
    ));
}

fn scalar<const D: usize, K: Kernel, S: Resampler>(
    a: &Args,
    zs: &Track<D>,
    kernel: K,
    resampler: S,
) -> Result<f64, Box<dyn std::error::Error>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(a.seed);
    let model = RandomWalk::<D>::new(1.0, 1.0)?;
    let mut f = Rpf::new(model, kernel, resampler, config(a)?, &mut rng)?;
    let t0 = Instant::now();
    let mut resamples = 0;
    for z in zs {
        resamples += usize::from(f.step(z, &mut rng)?.resampled);
    }
    let dt = t0.elapsed().as_secs_f64();
    report("scalar rpf", a, dt, resamples);
    Ok(dt)
}

fn batch<const D: usize, M, K, S>(
    a: &Args,
    zs: &Track<D>,
    model: M,
    kernel: K,
    resampler: S,
) -> Result<f64, Box<dyn std::error::Error>>
where
    M: BatchModel<D, Observation = SVector<f64, D>>,
    K: Kernel + Sync,
    S: Resampler,
{
    let simd = match a.simd {
        SimdArg::Auto => Simd::Auto,
        SimdArg::Avx2 => Simd::Avx2,
        SimdArg::Portable => Simd::Portable,
    };
    let parallel = if a.threads > 1 {
        Parallel::Always
    } else {
        Parallel::Never
    };
    let mut f = BatchRpf::new(model, kernel, resampler, config(a)?, a.seed)?
        .with_parallel(parallel)
        .with_simd(simd);
    let t0 = Instant::now();
    let mut resamples = 0;
    for z in zs {
        resamples += usize::from(f.step(z)?.resampled);
    }
    let dt = t0.elapsed().as_secs_f64();
    let name = format!(
        "{:?} engine, {} thread(s), {}",
        a.engine,
        a.threads,
        simd.resolved()
    )
    .to_lowercase();
    report(&name, a, dt, resamples);
    Ok(dt)
}

/// The resampler named on the command line, chosen at run time. The choice is made once
/// per resampling (the scheme's own loop then runs as it would alone, and the batch
/// engine sees the scheme through `built_in`), so each engine is compiled once per
/// dimension and kernel rather than once per scheme as well: a quarter of the program's
/// build.
#[derive(Debug, Clone, Copy)]
struct Chosen(ResamplerArg);

impl Resampler for Chosen {
    fn resample_with<R, F>(&self, weights: &[f64], total: f64, rng: &mut R, emit: F)
    where
        R: rand::Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        match self.0 {
            ResamplerArg::Systematic => Systematic.resample_with(weights, total, rng, emit),
            ResamplerArg::Stratified => Stratified.resample_with(weights, total, rng, emit),
            ResamplerArg::Multinomial => Multinomial.resample_with(weights, total, rng, emit),
            ResamplerArg::Residual => Residual.resample_with(weights, total, rng, emit),
        }
    }

    fn built_in(&self) -> Option<rpf::BuiltIn> {
        match self.0 {
            ResamplerArg::Systematic => Systematic.built_in(),
            ResamplerArg::Stratified => Stratified.built_in(),
            ResamplerArg::Multinomial => Multinomial.built_in(),
            ResamplerArg::Residual => Residual.built_in(),
        }
    }
}

/// The kernel named on the command line, chosen at run time for the batch engines. They
/// draw a chunk of particles per [`Kernel::fill_batch`] call, so the choice costs a
/// branch per chunk, and each batch engine is compiled once per dimension rather than
/// once per kernel as well. The scalar engine, which draws one particle at a time, keeps
/// each kernel's own type (see [`run`]).
#[derive(Debug, Clone, Copy)]
struct ChosenKernel(KernelArg);

impl Kernel for ChosenKernel {
    fn sample<const D: usize, R: rand::Rng + ?Sized>(&self, rng: &mut R) -> SVector<f64, D> {
        match self.0 {
            KernelArg::Gaussian => Gaussian.sample(rng),
            KernelArg::Epanechnikov => Epanechnikov.sample(rng),
        }
    }

    fn bandwidth_constant(&self, n: usize) -> f64 {
        match self.0 {
            KernelArg::Gaussian => Gaussian.bandwidth_constant(n),
            KernelArg::Epanechnikov => Epanechnikov.bandwidth_constant(n),
        }
    }

    fn variance(&self, n: usize) -> f64 {
        match self.0 {
            KernelArg::Gaussian => Gaussian.variance(n),
            KernelArg::Epanechnikov => Epanechnikov.variance(n),
        }
    }

    fn fill_batch<const D: usize>(&self, eps: [&mut [f64]; D], noise: &mut Noise) {
        match self.0 {
            KernelArg::Gaussian => Gaussian.fill_batch(eps, noise),
            KernelArg::Epanechnikov => Epanechnikov.fill_batch(eps, noise),
        }
    }
}

/// An error instead of an abort when `count` items of `each` bytes cannot be allocated
/// (the observations and the baseline's arrays are plain `Vec`s, which abort).
fn fits(what: &str, count: usize, each: usize) -> Result<(), String> {
    let bytes = count.checked_mul(each).ok_or(usize::MAX);
    let ok = bytes.is_ok_and(|b| Vec::<u8>::new().try_reserve_exact(b).is_ok());
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{what}: {count} x {each} bytes do not fit in memory"
        ))
    }
}

fn run<const D: usize>(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(a.seed);
    fits("--steps", a.steps, 8 * D)?;
    let zs = track::<D, _>(a.steps, &mut rng);
    let work = a.particles as f64 * a.steps as f64;
    if a.baseline {
        // Its two particle arrays and weights.
        fits("--particles (baseline)", a.particles, 8 * (2 * D + 1))?;
        let mut b = Bootstrap::<D>::new(a.particles, &mut rng);
        let t0 = Instant::now();
        let resamples = zs.iter().filter(|z| b.step(z, &mut rng)).count();
        let dt = t0.elapsed().as_secs_f64();
        report("baseline bootstrap", a, dt, resamples);
    }
    let model = RandomWalk::<D>::new(1.0, 1.0)?;
    let (kernel, resampler) = (ChosenKernel(a.kernel), Chosen(a.resampler));
    let dt = match (a.engine, a.kernel) {
        (Engine::Scalar, KernelArg::Gaussian) => scalar(a, &zs, Gaussian, resampler)?,
        (Engine::Scalar, KernelArg::Epanechnikov) => scalar(a, &zs, Epanechnikov, resampler)?,
        (Engine::Batch, _) => batch(a, &zs, model, kernel, resampler)?,
        (Engine::Adapter, _) => batch(a, &zs, PerParticle(model), kernel, resampler)?,
    };
    accel_cal::say(format_args!("{:.3e} particle-steps/s", work / dt));
    Ok(())
}

/// ns per normal of `Noise::fill_normals` at each level (best of 5 runs of 2e7 normals).
fn normals() {
    for (name, simd) in [
        ("best level", Simd::Auto),
        ("AVX2", Simd::Avx2),
        ("portable", Simd::Portable),
    ] {
        let mut noise = rpf::batch::Noise::from_seed_and_stream(1, 0).with_simd(simd);
        let mut z = vec![0.0; 4096];
        let reps = 5000;
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t0 = Instant::now();
            for _ in 0..reps {
                noise.fill_normals(&mut z);
                std::hint::black_box(&z);
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        accel_cal::say(format_args!(
            "normals, {name} ({}): {:.2} ns per normal",
            simd.resolved(),
            best * 1e9 / (reps * z.len()) as f64
        ));
    }
}

fn main() -> std::process::ExitCode {
    accel_cal::exit_code(throughput(&Args::parse()))
}

fn throughput(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    if a.normals {
        normals();
        return Ok(());
    }
    if a.threads == 0 {
        return Err("--threads must be at least 1".into());
    }
    if a.steps == 0 {
        return Err("--steps must be at least 1 (a rate over no steps is not a number)".into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    // Errors cross the pool's boundary as text (a boxed error is not Send).
    let result = pool.install(|| {
        match a.dim {
            1 => run::<1>(a),
            2 => run::<2>(a),
            3 => run::<3>(a),
            4 => run::<4>(a),
            5 => run::<5>(a),
            6 => run::<6>(a),
            d => Err(format!("--dim {d}: supported dimensions are 1 to 6").into()),
        }
        .map_err(|e| e.to_string())
    });
    Ok(result?)
}
