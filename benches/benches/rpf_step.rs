//! Cost of one filter step, in particle-steps per second, against the minimal bootstrap
//! baseline measured in the same run. Model: random walk x_k = x_(k-1) + N(0, I),
//! z_k = x_k + N(0, I), systematic resampling at N_eff < N/2, single thread.

use std::{hint::black_box, time::Duration};

use benches::{Bootstrap, track};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rpf::{
    Config, Epanechnikov, Gaussian, Kernel, Multinomial, Resampler, Residual, Rpf, Stratified,
    Systematic, model::RandomWalk,
};

const STEPS: usize = 256;

fn rpf_case<const D: usize, K: Kernel, S: Resampler>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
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

fn baseline_case<const D: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    n: usize,
) {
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
    for n in [100, 1_000, 10_000, 100_000] {
        let mut g = c.benchmark_group("step");
        g.throughput(Throughput::Elements(n as u64));
        g.measurement_time(Duration::from_secs(2))
            .warm_up_time(Duration::from_millis(500))
            .sample_size(20);
        baseline_case::<1>(&mut g, n);
        rpf_case::<1, _, _>(&mut g, "rpf-gaussian-systematic", n, Gaussian, Systematic);
        baseline_case::<3>(&mut g, n);
        rpf_case::<3, _, _>(&mut g, "rpf-gaussian-systematic", n, Gaussian, Systematic);
        g.finish();
    }
}

fn variants(c: &mut Criterion) {
    let n = 10_000;
    let mut g = c.benchmark_group("variants");
    g.throughput(Throughput::Elements(n as u64));
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20);
    rpf_case::<1, _, _>(&mut g, "gaussian-multinomial", n, Gaussian, Multinomial);
    rpf_case::<1, _, _>(&mut g, "gaussian-stratified", n, Gaussian, Stratified);
    rpf_case::<1, _, _>(&mut g, "gaussian-systematic", n, Gaussian, Systematic);
    rpf_case::<1, _, _>(&mut g, "gaussian-residual", n, Gaussian, Residual);
    rpf_case::<1, _, _>(
        &mut g,
        "epanechnikov-systematic",
        n,
        Epanechnikov,
        Systematic,
    );
    rpf_case::<3, _, _>(&mut g, "gaussian-systematic", n, Gaussian, Systematic);
    rpf_case::<3, _, _>(
        &mut g,
        "epanechnikov-systematic",
        n,
        Epanechnikov,
        Systematic,
    );
    g.finish();
}

criterion_group!(benches, step, variants);
criterion_main!(benches);
