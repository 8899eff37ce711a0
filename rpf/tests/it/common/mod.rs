//! Helpers shared by the filter tests: the 1-D random walk, its Kalman filter, and the
//! Kolmogorov-Smirnov statistic. (Each test file uses a subset.)
#![allow(dead_code)]

use nalgebra::SVector;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::{Distribution, StandardNormal};

pub type V1 = SVector<f64, 1>;

/// Observations of the 1-D random walk x_k = x_(k-1) + N(0, 1), z_k = x_k + N(0, 1).
pub fn track(steps: usize, seed: u64) -> Vec<V1> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = 0.0;
    (0..steps)
        .map(|_| {
            let (w, v): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            x += w;
            V1::new(x + v)
        })
        .collect()
}

/// Kalman filter for the same model, prior N(0, 1): (mean, variance) per step.
pub fn kalman(zs: &[V1]) -> Vec<(f64, f64)> {
    let (mut m, mut p) = (0.0, 1.0);
    zs.iter()
        .map(|z| {
            let pp = p + 1.0;
            let k = pp / (pp + 1.0);
            m += k * (z[0] - m);
            p = (1.0 - k) * pp;
            (m, p)
        })
        .collect()
}

/// Kolmogorov-Smirnov statistic of `xs` against `cdf`.
pub fn ks(mut xs: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}
