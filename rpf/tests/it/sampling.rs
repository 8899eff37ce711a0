//! Statistical tests of the random draws at fixed seeds: resamplers are unbiased
//! (chi-square on offspring counts), kernel draws follow their densities (KS) with the
//! stated variances, and the bandwidth constants match Musso et al.

use nalgebra::SVector;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use regularized_pf::{
    Epanechnikov, Gaussian, Kernel, Multinomial, Resampler, Residual, Stratified, Systematic,
};
use statrs::distribution::{Beta, ChiSquared, ContinuousCDF, Normal};

use crate::common;
use common::ks;

/// Chi-square of total offspring counts over `reps` resamplings against N w_i per
/// resampling. For multinomial resampling the statistic is chi-square(K - 1); the other
/// schemes have smaller offspring variance, so the same critical value is conservative.
/// A biased scheme (e.g. an off-by-one in the walk) gives a statistic in the thousands.
fn offspring_chi2<S: Resampler>(s: &S, seed: u64) -> (f64, f64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let k = 25;
    let mut weights: Vec<f64> = (0..k).map(|_| rng.random::<f64>().powi(3)).collect();
    weights[3] = 0.0;
    let total: f64 = weights.iter().sum();
    let reps = 4000;
    let mut counts = vec![0usize; k];
    let mut out = vec![0; k];
    for _ in 0..reps {
        s.resample(&weights, total, &mut out, &mut rng);
        for &i in &out {
            counts[i] += 1;
        }
    }
    assert_eq!(counts[3], 0, "a zero-weight particle was resampled");
    let mut chi2 = 0.0;
    let mut df = 0.0;
    for i in 0..k {
        let expected = reps as f64 * k as f64 * weights[i] / total;
        if expected > 0.0 {
            chi2 += (counts[i] as f64 - expected).powi(2) / expected;
            df += 1.0;
        }
    }
    let critical = ChiSquared::new(df - 1.0).unwrap().inverse_cdf(0.999);
    (chi2, critical)
}

#[test]
fn resamplers_are_unbiased() {
    for (name, (chi2, crit)) in [
        ("multinomial", offspring_chi2(&Multinomial, 1)),
        ("stratified", offspring_chi2(&Stratified, 2)),
        ("systematic", offspring_chi2(&Systematic, 3)),
        ("residual", offspring_chi2(&Residual, 4)),
    ] {
        assert!(chi2 < crit, "{name}: chi2 {chi2} >= {crit}");
    }
}

#[test]
fn deterministic_parts_of_the_schemes() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let w = [1.0, 0.0, 2.0, 1.0];
    let mut out = vec![0; 4];
    // Residual: N w = (1, 0, 2, 1) is integral, so the result is exact.
    Residual.resample(&w, 4.0, &mut out, &mut rng);
    assert_eq!(out, vec![0, 2, 2, 3]);
    // Systematic and stratified never deviate from N w_i by 1 or more.
    // Systematic: with integral N w_i every stratum holds exactly one point.
    for _ in 0..100 {
        Systematic.resample(&w, 4.0, &mut out, &mut rng);
        assert_eq!(out, vec![0, 2, 2, 3]);
    }
    // Stratified: each count within 1 of N w_i.
    for _ in 0..100 {
        Stratified.resample(&w, 4.0, &mut out, &mut rng);
        for (i, &wi) in w.iter().enumerate() {
            let c = out.iter().filter(|&&j| j == i).count() as f64;
            assert!((c - wi).abs() <= 1.0 + 1e-12);
        }
    }
}

/// KS critical value at alpha = 0.001 for n draws (asymptotic, 1.949 / sqrt(n)).
fn ks_critical(n: usize) -> f64 {
    1.949 / (n as f64).sqrt()
}

fn draws<const D: usize, K: Kernel>(k: &K, n: usize, seed: u64) -> Vec<SVector<f64, D>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n).map(|_| k.sample::<D, _>(&mut rng)).collect()
}

fn check_variance(xs: &[f64], want: f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Standard error of a sample variance is at most sqrt(2) var / sqrt(n) for these
    // light-tailed kernels; allow 5 of them.
    assert!(
        (var - want).abs() < 5.0 * want * (2.0 / n).sqrt(),
        "variance {var}, want {want}"
    );
    assert!(mean.abs() < 5.0 * (want / n).sqrt(), "mean {mean}");
}

#[test]
fn gaussian_kernel_draws_are_standard_normal() {
    let n = 20_000;
    let normal = Normal::new(0.0, 1.0).unwrap();
    let x3 = draws::<3, _>(&Gaussian, n, 10);
    for c in 0..3 {
        let xs: Vec<f64> = x3.iter().map(|v| v[c]).collect();
        check_variance(&xs, Gaussian.variance(3));
        let d = ks(xs, |x| normal.cdf(x));
        assert!(d < ks_critical(n), "coordinate {c}: KS {d}");
    }
}

/// In n dimensions the Epanechnikov kernel's |x|^2 is Beta(n/2, 2), and one coordinate
/// has density ∝ (1 - x^2)^((n+1)/2), i.e. (x + 1)/2 ~ Beta((n+3)/2, (n+3)/2).
fn check_epanechnikov<const D: usize>(seed: u64) {
    let n = 20_000;
    let xs = draws::<D, _>(&Epanechnikov, n, seed);
    assert!(xs.iter().all(|v| v.norm() <= 1.0));
    let radial = Beta::new(D as f64 / 2.0, 2.0).unwrap();
    let d = ks(xs.iter().map(|v| v.norm_squared()).collect(), |r| {
        radial.cdf(r)
    });
    assert!(d < ks_critical(n), "D = {D}: radial KS {d}");
    let a = (D as f64 + 3.0) / 2.0;
    let marginal = Beta::new(a, a).unwrap();
    let first: Vec<f64> = xs.iter().map(|v| v[0]).collect();
    check_variance(&first, Epanechnikov.variance(D));
    let d = ks(first, |x| marginal.cdf((x + 1.0) / 2.0));
    assert!(d < ks_critical(n), "D = {D}: marginal KS {d}");
}

#[test]
fn epanechnikov_kernel_draws_follow_the_density() {
    check_epanechnikov::<1>(20);
    check_epanechnikov::<2>(21);
    check_epanechnikov::<3>(22);
}

#[test]
fn bandwidth_constants() {
    // Gaussian: (4 / (n + 2))^(1/(n+4)).
    assert!((Gaussian.bandwidth_constant(1) - (4.0f64 / 3.0).powf(0.2)).abs() < 1e-15);
    assert!((Gaussian.bandwidth_constant(3) - (0.8f64).powf(1.0 / 7.0)).abs() < 1e-15);
    // Epanechnikov, n = 1: c_1 = 2, A = (8 / 2 * 5 * 2 sqrt(pi))^(1/5) = (40 sqrt(pi))^(1/5).
    let a1 = (40.0 * std::f64::consts::PI.sqrt()).powf(0.2);
    assert!((Epanechnikov.bandwidth_constant(1) - a1).abs() < 1e-12);
    // n = 2: c_2 = pi, A = (8 / pi * 6 * 4 pi)^(1/6) = 192^(1/6).
    assert!((Epanechnikov.bandwidth_constant(2) - 192f64.powf(1.0 / 6.0)).abs() < 1e-12);
    assert!(
        (regularized_pf::kernel::unit_ball_volume(3) - 4.0 / 3.0 * std::f64::consts::PI).abs()
            < 1e-12
    );
    let h = Gaussian.optimal_bandwidth(10_000, 1);
    assert!((h - (4.0f64 / 3.0).powf(0.2) * 10_000f64.powf(-0.2)).abs() < 1e-15);
}

#[test]
fn empty_and_degenerate_weights_never_panic() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let mut none: Vec<usize> = vec![];
    Systematic.resample(&[], 0.0, &mut none, &mut rng);
    Residual.resample(&[], 0.0, &mut none, &mut rng);
    Multinomial.resample(&[], 0.0, &mut none, &mut rng);
    Stratified.resample(&[], 0.0, &mut none, &mut rng);
    // A wrong total (caller error) gives in-range indices, not a panic.
    let mut out = vec![0; 3];
    Systematic.resample(&[1.0, 1.0, 1.0], 100.0, &mut out, &mut rng);
    Residual.resample(&[1.0, 1.0, 1.0], f64::NAN, &mut out, &mut rng);
    assert!(out.iter().all(|&i| i < 3));
}
