//! Prefilter and solver cost on a paper-sized session (12 positions x 2000 samples).

use std::hint::black_box;

use accel_model::{ErrorModel, sim::SensorSim};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    PositionTable, levels,
    prefilter::{Mean, Median, RpfPrefilter},
    solver::{Ferraris, LeastSquares, Paper, Solver},
};

fn bench(c: &mut Criterion) {
    let table = PositionTable::paper_twelve();
    let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.002));
    let rec = sim
        .static_session(table.forces(), 2000, &mut StdRng::seed_from_u64(1))
        .expect("valid simulator");
    let mut g = c.benchmark_group("prefilter_12x2000");
    g.throughput(Throughput::Elements(12 * 2000));
    g.bench_function("mean", |b| {
        b.iter(|| levels(&Mean, black_box(&rec.samples), Some(&table)))
    });
    g.bench_function("median", |b| {
        b.iter(|| levels(&Median, black_box(&rec.samples), Some(&table)))
    });
    g.finish();
    // The paper-sized RPF job: 12 positions x 3 axes x 2000 samples, N = 1000, all cores.
    let mut g = c.benchmark_group("prefilter_rpf_12x2000");
    g.throughput(Throughput::Elements(12 * 3 * 2000 * 1000));
    g.sample_size(10);
    let rpf = RpfPrefilter::default();
    g.bench_function("student-t-1000-particles", |b| {
        b.iter(|| levels(&rpf, black_box(&rec.samples), Some(&table)))
    });
    g.finish();
    let lv = levels(&Mean, &rec.samples, Some(&table)).expect("valid samples");
    let mut g = c.benchmark_group("solve_12_levels");
    let solvers: [&dyn Solver; 3] = [&Paper::default(), &LeastSquares::default(), &Ferraris];
    for s in solvers {
        g.bench_function(s.name(), |b| b.iter(|| s.solve(black_box(&lv))));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
