//! Shared pieces of the Criterion benches (`cargo bench -p benches`).
//!
//! [`Bootstrap`] is the baseline the regularized filter is measured against: a minimal
//! bootstrap particle filter written inline for the random walk
//! `x_k = x_(k-1) + N(0, I)`, `z_k = x_k + N(0, I)` — propagate, weight, exp, systematic
//! resampling at `N_eff < N/2`; no regularisation, no estimate, no error checks.
#![forbid(unsafe_code)]

use nalgebra::SVector;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// The minimal bootstrap filter (baseline).
#[derive(Debug, Clone)]
pub struct Bootstrap<const D: usize> {
    x: Vec<SVector<f64, D>>,
    next: Vec<SVector<f64, D>>,
    w: Vec<f64>,
}

impl<const D: usize> Bootstrap<D> {
    /// `n` particles from N(0, I), equal weights.
    pub fn new<R: Rng + ?Sized>(n: usize, rng: &mut R) -> Self {
        let x: Vec<SVector<f64, D>> = (0..n).map(|_| gauss(rng)).collect();
        Self {
            next: x.clone(),
            x,
            w: vec![1.0; n],
        }
    }

    /// One step with observation `z`; returns whether it resampled.
    pub fn step<R: Rng + ?Sized>(&mut self, z: &SVector<f64, D>, rng: &mut R) -> bool {
        let n = self.x.len();
        let (mut s, mut s2) = (0.0, 0.0);
        for i in 0..n {
            self.x[i] += gauss::<D, R>(rng);
            let wi = self.w[i] * (-0.5 * (z - self.x[i]).norm_squared()).exp();
            self.w[i] = wi;
            s += wi;
            s2 += wi * wi;
        }
        let resampled = s * s < 0.5 * n as f64 * s2;
        if resampled {
            let step = s / n as f64;
            let u: f64 = rng.random();
            let (mut j, mut cum) = (0, self.w[0]);
            for k in 0..n {
                let p = (k as f64 + u) * step;
                while p >= cum && j < n - 1 {
                    j += 1;
                    cum += self.w[j];
                }
                self.next[k] = self.x[j];
            }
            std::mem::swap(&mut self.x, &mut self.next);
            self.w.iter_mut().for_each(|w| *w = 1.0);
        } else {
            // Keep weights in range (the RPF rescales by its running maximum instead).
            let inv = n as f64 / s;
            self.w.iter_mut().for_each(|w| *w *= inv);
        }
        resampled
    }
}

fn gauss<const D: usize, R: Rng + ?Sized>(rng: &mut R) -> SVector<f64, D> {
    SVector::from_fn(|_, _| StandardNormal.sample(rng))
}

/// A simulated track of the random walk: observations `z_1..z_T`.
pub fn track<const D: usize, R: Rng + ?Sized>(steps: usize, rng: &mut R) -> Vec<SVector<f64, D>> {
    let mut x = gauss::<D, R>(rng);
    (0..steps)
        .map(|_| {
            x += gauss::<D, R>(rng);
            x + gauss::<D, R>(rng)
        })
        .collect()
}
