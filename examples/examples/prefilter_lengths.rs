//! The RPF prefilter on one static level, 1e2 to 1e6 samples: is it as good as the mean,
//! and does its stated standard deviation tell the truth?
//!
//! ```text
//! cargo run --release --example prefilter_lengths -- [--lengths 100,1000,10000,100000,1000000]
//!     [--budget 3e7] [--shock-rate 0.03]
//! ```
//! Per length L: K series (K = budget / L, 20 to 400) of a level with white Gaussian noise
//! (sigma = 0.01), filtered by the default prefilter (Student-t, nu = 4, N = 1000, constant
//! level) and averaged by the mean. Printed: RMS level error of each in units of
//! sigma / sqrt(L), their ratio, the reduced chi-square mean((error / stated sd)^2) of the
//! filter and of the mean (with its exact sd sigma / sqrt(L): the spread of the data's own
//! chi-square over K series is sqrt(2 / K)), and with
//! `--shock-rate` of the samples hit by 20-60 sigma spikes the RMS error ratio mean / rpf.
//! Series run in parallel on rayon's threads, each from its own seed.

use clap::Parser;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use twelve_pos::prefilter::RpfPrefilter;

#[derive(Debug, Parser)]
#[command(name = "prefilter_lengths", version)]
struct Args {
    /// Samples per series.
    #[arg(long, value_delimiter = ',', default_values_t = [100usize, 1000, 10_000, 100_000, 1_000_000])]
    lengths: Vec<usize>,
    /// Samples per length in total (sets the number of series).
    #[arg(long, default_value_t = 3e7)]
    budget: f64,
    /// Fraction of samples hit by a 20-60 sigma spike in the shock case.
    #[arg(long, default_value_t = 0.03)]
    shock_rate: f64,
}

const SIGMA: f64 = 0.01;
const LEVEL: f64 = 0.3;

/// One series: white noise, and the same with shocks.
fn series(len: usize, shock_rate: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let clean: Vec<f64> = (0..len)
        .map(|_| LEVEL + SIGMA * Distribution::<f64>::sample(&StandardNormal, &mut rng))
        .collect();
    let shocked = clean
        .iter()
        .map(|&v| {
            if rng.random::<f64>() < shock_rate {
                let size = 20.0 + 40.0 * rng.random::<f64>();
                let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
                v + sign * size * SIGMA
            } else {
                v
            }
        })
        .collect();
    (clean, shocked)
}

fn mean(z: &[f64]) -> f64 {
    z.iter().sum::<f64>() / z.len() as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let pf = RpfPrefilter::default();
    println!(
        "| samples | series | rpf error | mean error | rpf / mean | rpf chi2 | mean chi2 | mean / rpf, {:.0} % shocks | s |",
        a.shock_rate * 100.0
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for &len in &a.lengths {
        let k = ((a.budget / len as f64) as usize).clamp(20, 400);
        let t0 = std::time::Instant::now();
        let rows: Vec<[f64; 5]> = (0..k)
            .into_par_iter()
            .map(|s| -> Result<[f64; 5], twelve_pos::Error> {
                // Each (length, series) its own seed, so that lengths are independent.
                let seed = (len as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ s as u64;
                let (clean, shocked) = series(len, a.shock_rate, seed);
                let fit = pf.clone().with_seed(s as u64).filter_series(0, 0, &clean)?;
                let shock_fit = pf
                    .clone()
                    .with_seed(s as u64)
                    .filter_series(0, 0, &shocked)?;
                Ok([
                    fit.level - LEVEL,
                    mean(&clean) - LEVEL,
                    ((fit.level - LEVEL) / fit.std_error).powi(2),
                    shock_fit.level - LEVEL,
                    mean(&shocked) - LEVEL,
                ])
            })
            .collect::<Result<_, _>>()?;
        let dt = t0.elapsed().as_secs_f64();
        let unit = SIGMA / (len as f64).sqrt();
        let rms = |i: usize| (rows.iter().map(|r| r[i] * r[i]).sum::<f64>() / k as f64).sqrt();
        let chi2 = rows.iter().map(|r| r[2]).sum::<f64>() / k as f64;
        println!(
            "| {len} | {k} | {:.3} | {:.3} | {:.3} | {chi2:.2} | {:.2} | {:.1} | {dt:.1} |",
            rms(0) / unit,
            rms(1) / unit,
            rms(0) / rms(1),
            (rms(1) / unit).powi(2),
            rms(4) / rms(3)
        );
    }
    Ok(())
}
