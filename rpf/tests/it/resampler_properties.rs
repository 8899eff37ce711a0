//! The resampler contract over random weight vectors, extreme ones included (proptest):
//! N children, every index in range, every child of a positive weight; systematic
//! children are floor or ceil of `N w_i / total`, residual ones at least the floor,
//! stratified ones within one stratum of the expectation on either side.

use proptest::prelude::*;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use regularized_pf::{Multinomial, Resampler, Residual, Stratified, Systematic};

/// A weight: zero, tiny, ordinary or huge (what a likelihood with one sharp peak and
/// many misses gives).
fn weight() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => Just(0.0),
        1 => 1e-300f64..1e-290,
        4 => 0.0f64..1.0,
        1 => 1e100f64..1e200,
    ]
}

/// 1..300 weights, at least one positive.
fn weights() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(weight(), 1..300)
        .prop_filter("a positive weight", |w| w.iter().any(|v| *v > 0.0))
}

fn counts<S: Resampler>(scheme: &S, w: &[f64], seed: u64) -> Vec<usize> {
    let total: f64 = w.iter().sum();
    let mut out = vec![usize::MAX; w.len()];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    scheme.resample(w, total, &mut out, &mut rng);
    let mut c = vec![0; w.len()];
    for &i in &out {
        assert!(i < w.len(), "ancestor {i} of {}", w.len());
        c[i] += 1;
    }
    c
}

fn contract(c: &[usize], w: &[f64]) -> Result<(), TestCaseError> {
    prop_assert_eq!(c.iter().sum::<usize>(), w.len());
    for (i, (&n, &wi)) in c.iter().zip(w).enumerate() {
        prop_assert!(
            n == 0 || wi > 0.0,
            "{} children of particle {} with weight 0",
            n,
            i
        );
    }
    Ok(())
}

/// `N w_i / total` for each particle.
fn expected(w: &[f64]) -> Vec<f64> {
    let total: f64 = w.iter().sum();
    w.iter().map(|v| w.len() as f64 * v / total).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn systematic_children_are_floor_or_ceil(w in weights(), seed in any::<u64>()) {
        let c = counts(&Systematic, &w, seed);
        contract(&c, &w)?;
        for (n, x) in c.iter().zip(expected(&w)) {
            // A hair of rounding either side of an integer expectation.
            let (lo, hi) = ((x - 1e-9).floor().max(0.0), (x + 1e-9).ceil());
            prop_assert!((lo..=hi).contains(&(*n as f64)), "{} children, expected {}", n, x);
        }
    }

    #[test]
    fn stratified_children_are_within_a_stratum(w in weights(), seed in any::<u64>()) {
        let c = counts(&Stratified, &w, seed);
        contract(&c, &w)?;
        for (n, x) in c.iter().zip(expected(&w)) {
            prop_assert!((*n as f64 - x).abs() < 2.0 + 1e-9, "{} children, expected {}", n, x);
        }
    }

    #[test]
    fn residual_children_are_at_least_the_floor(w in weights(), seed in any::<u64>()) {
        let c = counts(&Residual, &w, seed);
        contract(&c, &w)?;
        for (n, x) in c.iter().zip(expected(&w)) {
            prop_assert!(*n as f64 >= (x - 1e-9).floor(), "{} children, expected {}", n, x);
        }
    }

    #[test]
    fn multinomial_children_have_positive_weights(w in weights(), seed in any::<u64>()) {
        let c = counts(&Multinomial, &w, seed);
        contract(&c, &w)?;
    }
}
