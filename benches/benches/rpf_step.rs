//! Cost of one filter step, in particle-steps per second, against the minimal bootstrap
//! baseline measured in the same run. Model: random walk x_k = x_(k-1) + N(0, I),
//! z_k = x_k + N(0, I), resampling at N_eff < N/2. Engines: the per-particle `Rpf`
//! (`scalar`), the batch engine on one thread (`batch`) and on rayon's global pool
//! (`batch-threads`, the machine's cores), the per-particle model through the batch
//! engine's adapter (`adapter`). `step`: N = 1e3..1e6, D = 1 and 3, Gaussian kernel,
//! systematic resampling; `variants`: every resampler and both kernels at N = 1e5.

use std::{hint::black_box, time::Duration};

use benches::{Bootstrap, track};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::SVector;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rpf::batch::{BatchModel, BatchRpf, Parallel, PerParticle};
use rpf::{
    Config, Epanechnikov, Gaussian, Kernel, Multinomial, Resampler, Residual, Rpf, Stratified,
    Systematic, model::RandomWalk,
};

type Group<'a> = criterion::BenchmarkGroup<'a, criterion::measurement::WallTime>;

const STEPS: usize = 256;

fn rpf_case<const D: usize, K: Kernel, S: Resampler>(
    g: &mut Group<'_>,
    name: &str,
    n: usize,
    kernel: K,
    resampler: S,
) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let zs = track::<D, _>(STEPS, &mut rng);
    let model = RandomWalk::<D>::new(1.0, 1.0).expect("valid");
    let cfg = Config::new(n).expect("n >= 2");
    let mut f = Rpf::new(model, kernel, resampler, cfg, &mut rng).expect("finite prior");
    let mut k = 0;
    g.bench_function(BenchmarkId::new(name, format!("N={n}/D={D}")), |b| {
        b.iter(|| {
            k = (k + 1) % STEPS;
            black_box(f.step(&zs[k], &mut rng).expect("finite"))
        })
    });
}

/// The batch engine with `model` (the batch form, or the adapter), on one thread or on
/// rayon's global pool.
fn batch_case<const D: usize, M, K, S>(
    g: &mut Group<'_>,
    name: &str,
    n: usize,
    model: M,
    kernel: K,
    resampler: S,
    parallel: Parallel,
) where
    M: BatchModel<D, Observation = SVector<f64, D>>,
    K: Kernel + Sync,
    S: Resampler,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let zs = track::<D, _>(STEPS, &mut rng);
    let cfg = Config::new(n).expect("n >= 2");
    let mut f = BatchRpf::new(model, kernel, resampler, cfg, 42)
        .expect("finite prior")
        .with_parallel(parallel);
    let mut k = 0;
    g.bench_function(BenchmarkId::new(name, format!("N={n}/D={D}")), |b| {
        b.iter(|| {
            k = (k + 1) % STEPS;
            black_box(f.step(&zs[k]).expect("finite"))
        })
    });
}

fn walk<const D: usize>() -> RandomWalk<D> {
    RandomWalk::<D>::new(1.0, 1.0).expect("valid")
}

fn baseline_case<const D: usize>(g: &mut Group<'_>, n: usize) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let zs = track::<D, _>(STEPS, &mut rng);
    let mut f = Bootstrap::<D>::new(n, &mut rng);
    let mut k = 0;
    g.bench_function(
        BenchmarkId::new("bootstrap-baseline", format!("N={n}/D={D}")),
        |b| {
            b.iter(|| {
                k = (k + 1) % STEPS;
                black_box(f.step(&zs[k], &mut rng))
            })
        },
    );
}

fn step(c: &mut Criterion) {
    let threads = format!("batch-{}threads", rayon_threads());
    for n in [1_000, 10_000, 100_000, 1_000_000] {
        let mut g = c.benchmark_group("step");
        g.throughput(Throughput::Elements(n as u64));
        g.measurement_time(Duration::from_secs(if n >= 1_000_000 { 4 } else { 2 }))
            .warm_up_time(Duration::from_millis(500))
            .sample_size(10);
        engines::<1>(&mut g, n, &threads);
        engines::<3>(&mut g, n, &threads);
        g.finish();
    }
}

/// Baseline, scalar filter, batch engine on one thread and on the pool, at one size.
fn engines<const D: usize>(g: &mut Group<'_>, n: usize, threads: &str) {
    baseline_case::<D>(g, n);
    rpf_case::<D, _, _>(g, "scalar", n, Gaussian, Systematic);
    for (name, parallel) in [("batch", Parallel::Never), (threads, Parallel::Always)] {
        batch_case(g, name, n, walk::<D>(), Gaussian, Systematic, parallel);
    }
}

/// Threads of rayon's global pool (the batch engine's `Parallel::Always` uses it).
fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn variants(c: &mut Criterion) {
    let n = 100_000;
    let mut g = c.benchmark_group("variants");
    g.throughput(Throughput::Elements(n as u64));
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(10);
    let one = Parallel::Never;
    baseline_case::<1>(&mut g, n);
    batch_case(
        &mut g,
        "batch-gaussian-systematic",
        n,
        walk::<1>(),
        Gaussian,
        Systematic,
        one,
    );
    batch_case(
        &mut g,
        "batch-gaussian-stratified",
        n,
        walk::<1>(),
        Gaussian,
        Stratified,
        one,
    );
    batch_case(
        &mut g,
        "batch-gaussian-multinomial",
        n,
        walk::<1>(),
        Gaussian,
        Multinomial,
        one,
    );
    batch_case(
        &mut g,
        "batch-gaussian-residual",
        n,
        walk::<1>(),
        Gaussian,
        Residual,
        one,
    );
    batch_case(
        &mut g,
        "batch-gaussian-systematic",
        n,
        walk::<3>(),
        Gaussian,
        Systematic,
        one,
    );
    batch_case(
        &mut g,
        "batch-gaussian-residual",
        n,
        walk::<3>(),
        Gaussian,
        Residual,
        one,
    );
    batch_case(
        &mut g,
        "batch-epanechnikov-systematic",
        n,
        walk::<1>(),
        Epanechnikov,
        Systematic,
        one,
    );
    batch_case(
        &mut g,
        "batch-epanechnikov-systematic",
        n,
        walk::<3>(),
        Epanechnikov,
        Systematic,
        one,
    );
    batch_case(
        &mut g,
        "adapter-gaussian-systematic",
        n,
        PerParticle(walk::<1>()),
        Gaussian,
        Systematic,
        one,
    );
    rpf_case::<1, _, _>(
        &mut g,
        "scalar-gaussian-systematic",
        n,
        Gaussian,
        Systematic,
    );
    rpf_case::<1, _, _>(
        &mut g,
        "scalar-epanechnikov-systematic",
        n,
        Epanechnikov,
        Systematic,
    );
    g.finish();
}

criterion_group!(benches, step, variants);
criterion_main!(benches);
