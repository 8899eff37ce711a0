//! Honest value of the prefilters: parameter errors of `mean`, `median` and `rpf`
//! (Gaussian and Student-t likelihoods) on (a) white noise and (b) noise with shocks,
//! each followed by least squares on the paper's twelve positions; and the wall time of
//! the RPF prefilter on a calibration-sized session.
//!
//! ```text
//! cargo run --release --example prefilter_compare -- [--sessions 10] [--shock-rate 0.03]
//! ```
//! Errors are RMS over sessions and parameters, in units of the Cramér-Rao bound of the
//! white-noise design (sd(b) = sigma / sqrt(12 n), sd(K) = sigma / sqrt(4 n)).

use std::time::Instant;

use accel_cal::{PAPER_NOISE_MPS2, paper_like_sensor};
use accel_model::sim::SensorSim;
use clap::Parser;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    PositionTable, levels,
    prefilter::{Likelihood, Mean, Median, Prefilter, RpfPrefilter},
    solver::{LeastSquares, Solver},
};

/// Prefilters compared on simulated positions: mean, median and RPF, white noise and shocks.
#[derive(Debug, Parser)]
#[command(name = "prefilter_compare", version)]
struct Args {
    /// Simulated sessions per case.
    #[arg(long, default_value_t = 10)]
    sessions: usize,
    /// Fraction of samples hit by a 20-60 sigma spike in case (b).
    #[arg(long, default_value_t = 0.03)]
    shock_rate: f64,
    /// Samples per position.
    #[arg(long, default_value_t = 2000)]
    samples: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let table = PositionTable::paper_twelve();
    let truth = paper_like_sensor();
    let sigma = PAPER_NOISE_MPS2;
    let n = a.samples as f64;
    let (crb_b, crb_k) = (sigma / (12.0 * n).sqrt(), sigma / (4.0 * n).sqrt());
    let rpf_t = RpfPrefilter::default();
    let rpf_g = RpfPrefilter::default().with_likelihood(Likelihood::Gaussian)?;
    let prefilters: [(&str, &dyn Prefilter); 4] = [
        ("mean", &Mean),
        ("median", &Median),
        ("rpf gaussian", &rpf_g),
        ("rpf student-t (default)", &rpf_t),
    ];

    // Wall time of the default RPF prefilter on one session (all cores).
    let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(sigma));
    let rec = sim.static_session(
        table.forces(),
        a.samples,
        &mut StdRng::seed_from_u64(a.seed),
    )?;
    let t0 = Instant::now();
    levels(&rpf_t, &rec.samples, Some(&table))?;
    println!(
        "rpf prefilter, 12 positions x 3 axes x {} samples, N = 1000, {} threads: {:.3} s",
        a.samples,
        rayon::current_num_threads(),
        t0.elapsed().as_secs_f64()
    );

    println!("\n| noise | prefilter | bias error / CRB | K error / CRB |");
    println!("|---|---|---:|---:|");
    for (case, rate) in [("white", 0.0), ("shocks", a.shock_rate)] {
        let sim = SensorSim::new(truth.clone())
            .with_noise(Vector3::repeat(sigma))
            .with_shocks(rate, 20.0, 60.0);
        let mut sq = vec![(0.0, 0.0); prefilters.len()];
        let mut rng = StdRng::seed_from_u64(a.seed + 1);
        for _ in 0..a.sessions {
            let rec = sim.static_session(table.forces(), a.samples, &mut rng)?;
            for (k, (_, pf)) in prefilters.iter().enumerate() {
                let cal =
                    LeastSquares::default().solve(&levels(*pf, &rec.samples, Some(&table))?)?;
                sq[k].0 += (cal.model.bias() - truth.bias()).norm_squared() / 3.0;
                sq[k].1 += (cal.model.matrix() - truth.matrix()).norm_squared() / 9.0;
            }
        }
        for (k, (name, _)) in prefilters.iter().enumerate() {
            let rb = (sq[k].0 / a.sessions as f64).sqrt() / crb_b;
            let rk = (sq[k].1 / a.sessions as f64).sqrt() / crb_k;
            let label = if rate > 0.0 {
                format!("{case} ({:.0} %, 20-60 sigma)", rate * 100.0)
            } else {
                case.to_string()
            };
            println!("| {label} | {name} | {rb:.2} | {rk:.2} |");
        }
    }
    Ok(())
}
