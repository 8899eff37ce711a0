//! Particle-steps per second of the regularized particle filter, single thread.
//!
//! ```text
//! cargo run --release --example throughput -- --particles N --steps T --dim D [--baseline]
//! ```
//! Model: random walk x_k = x_(k-1) + N(0, I), observation z_k = x_k + N(0, I) from a
//! simulated track, systematic resampling at N_eff < N/2, Gaussian kernel. `--baseline`
//! also times the minimal bootstrap filter of the `benches` package on the same track.
//! The last line printed is the RPF's particle-steps per second.

use std::time::Instant;

use benches::{Bootstrap, track};
use clap::Parser;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rpf::{Config, Gaussian, Rpf, Systematic, model::RandomWalk};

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
    /// Also time the minimal bootstrap baseline.
    #[arg(long)]
    baseline: bool,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn run<const D: usize>(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(a.seed);
    let zs = track::<D, _>(a.steps, &mut rng);
    let n = a.particles;
    let work = (n * a.steps) as f64;
    if a.baseline {
        let mut b = Bootstrap::<D>::new(n, &mut rng);
        let t0 = Instant::now();
        let resamples = zs.iter().filter(|z| b.step(z, &mut rng)).count();
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "baseline bootstrap: {:.3e} particle-steps/s ({dt:.3} s, resampled {resamples}/{} steps)",
            work / dt,
            a.steps
        );
    }
    let model = RandomWalk::<D>::new(1.0, 1.0)?;
    let mut f = Rpf::new(model, Gaussian, Systematic, Config::new(n)?, &mut rng)?;
    let t0 = Instant::now();
    let mut resamples = 0;
    for z in &zs {
        resamples += usize::from(f.step(z, &mut rng)?.resampled);
    }
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "rpf: N = {n}, D = {D}, T = {}, {dt:.3} s, resampled {resamples}/{} steps",
        a.steps, a.steps
    );
    println!("{:.3e} particle-steps/s", work / dt);
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    match a.dim {
        1 => run::<1>(&a),
        2 => run::<2>(&a),
        3 => run::<3>(&a),
        4 => run::<4>(&a),
        5 => run::<5>(&a),
        6 => run::<6>(&a),
        d => Err(format!("--dim {d}: supported dimensions are 1 to 6").into()),
    }
}
