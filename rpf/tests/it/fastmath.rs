//! The polynomial `exp`, `ln` and `sin_cos_turns` against the standard library, over
//! their whole input ranges (both the separately rounded and the fused forms).

use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use regularized_pf::fastmath::{exp, exp_fma, ln, ln_fma, sin_cos_turns, sin_cos_turns_fma};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// 2e6 uniform points over the normal-result range plus the range's ends and integers:
/// relative error below 1e-15 (the bound the issue asks for; measured about 4e-16).
#[test]
fn exp_is_within_1e_15_relative_over_its_normal_range() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let (lo, hi) = (-708.0, 709.7);
    let mut xs: Vec<f64> = (0..2_000_000)
        .map(|_| lo + (hi - lo) * rng.random::<f64>())
        .collect();
    xs.extend((-708..=709).map(f64::from));
    xs.extend([
        lo,
        hi,
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        0.5 * std::f64::consts::LN_2,
    ]);
    for f in [exp, exp_fma] {
        let worst = xs.iter().map(|&x| rel(f(x), x.exp())).fold(0.0, f64::max);
        assert!(worst < 1e-15, "worst relative error {worst}");
    }
}

#[test]
fn exp_special_values() {
    for f in [exp, exp_fma] {
        assert_eq!(f(f64::NEG_INFINITY), 0.0);
        assert_eq!(f(-746.0), 0.0);
        assert_eq!(f(-1e308), 0.0);
        assert_eq!(f(710.0), f64::INFINITY);
        assert_eq!(f(f64::INFINITY), f64::INFINITY);
        assert!(f(f64::NAN).is_nan());
        // Subnormal results: absolutely accurate.
        let x = -740.0;
        assert!((f(x) - x.exp()).abs() < 1e-320);
    }
}

/// Random bit patterns of every positive finite double (subnormals included), plus points
/// next to 1 where ln is small: relative error below 1e-15.
#[test]
fn ln_is_within_1e_15_relative_for_every_positive_finite_input() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut xs: Vec<f64> = (0..2_000_000)
        .map(|_| f64::from_bits(rng.random::<u64>() & 0x7fff_ffff_ffff_ffff))
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    xs.extend((1..2000).map(|k| 1.0 + k as f64 * 1e-6));
    xs.extend((1..2000).map(|k| 1.0 - k as f64 * 1e-6));
    xs.extend([
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        2.0,
        0.5,
        std::f64::consts::SQRT_2,
    ]);
    for f in [ln, ln_fma] {
        let worst = xs
            .iter()
            .filter(|&&x| x != 1.0)
            .map(|&x| rel(f(x), x.ln()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-15, "worst relative error {worst}");
        assert_eq!(f(1.0), 0.0);
        assert_eq!(f(0.0), f64::NEG_INFINITY);
        assert_eq!(f(f64::INFINITY), f64::INFINITY);
        assert!(f(-1.0).is_nan() && f(f64::NAN).is_nan());
    }
}

#[test]
fn sin_cos_turns_is_within_1e_15_absolute() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let ts: Vec<f64> = (0..1_000_000)
        .map(|_| rng.random::<f64>())
        .chain([0.0, 0.25, 0.5, 0.75, 1.0])
        .collect();
    for f in [sin_cos_turns, sin_cos_turns_fma] {
        for &t in &ts {
            let a = std::f64::consts::TAU * t;
            let (s, c) = f(t);
            assert!(
                (s - a.sin()).abs() < 1e-15 && (c - a.cos()).abs() < 1e-15,
                "t = {t}"
            );
        }
    }
}
