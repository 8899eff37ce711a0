//! The filter against the exact (Kalman) posterior, reproducibility, and bad input.

use nalgebra::SVector;
use rand::{Rng, RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use rand_distr::{Distribution, StandardNormal};
use regularized_pf::{
    Config, Epanechnikov, Error, Gaussian, Model, Rpf, Stratified, Systematic, model::RandomWalk,
};

use crate::common;
use common::{V1, kalman, track};

/// Mean over steps of |mean - m_KF| / sqrt(P_KF) and of |var / P_KF - 1|.
fn errors_against_kalman(n: usize, shrinkage: bool, seed: u64) -> (f64, f64) {
    let zs = track(60, 99);
    let kf = kalman(&zs);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let cfg = Config::new(n).unwrap().with_shrinkage(shrinkage);
    let mut f = Rpf::new(model, Gaussian, Systematic, cfg, &mut rng).unwrap();
    let (mut em, mut ev) = (0.0, 0.0);
    // Skip the first 10 steps (transient of the prior), compare the remaining 50.
    for (k, (z, &(m, p))) in zs.iter().zip(&kf).enumerate() {
        let r = f.step(z, &mut rng).unwrap();
        if k >= 10 {
            em += (r.mean[0] - m).abs() / p.sqrt();
            ev += (r.covariance[(0, 0)] / p - 1.0).abs();
        }
    }
    (em / 50.0, ev / 50.0)
}

/// Convergence to the Kalman posterior. Tolerances per N: the Monte-Carlo standard error
/// of a weighted mean with ESS >= N/2 is sqrt(2 P / N), of a variance sqrt(4 / N)
/// relative; the mean absolute value of a normal error is 0.8 of its standard error, and
/// the bounds are twice that expectation, 1.6 sqrt(2/N) and 1.6 sqrt(4/N) (N = 1e3: 0.072,
/// 0.10; N = 1e5: 0.0072, 0.010; measured at this seed 0.038, 0.040 and 0.0027, 0.0037).
/// Regularisation bias is removed by the shrinkage.
#[test]
fn converges_to_the_kalman_filter() {
    let mut previous = (f64::INFINITY, f64::INFINITY);
    for n in [1_000usize, 10_000, 100_000] {
        let (em, ev) = errors_against_kalman(n, true, 7);
        let tol_m = 1.6 * (2.0 / n as f64).sqrt();
        let tol_v = 1.6 * (4.0 / n as f64).sqrt();
        assert!(em < tol_m, "N = {n}: mean error {em} (tolerance {tol_m})");
        assert!(
            ev < tol_v,
            "N = {n}: variance error {ev} (tolerance {tol_v})"
        );
        assert!(
            em < previous.0 && ev < previous.1,
            "errors must shrink with N"
        );
        previous = (em, ev);
    }
}

/// A static state with a flat likelihood, resampled at every step: only the kernel
/// changes the particle cloud.
struct Static;
impl Model<1> for Static {
    type Observation = ();
    fn initial<R: Rng + ?Sized>(&self, rng: &mut R) -> V1 {
        V1::new(StandardNormal.sample(rng))
    }
    fn propagate<R: Rng + ?Sized>(&self, _x: &mut V1, _rng: &mut R) {}
    fn log_likelihood(&self, _x: &V1, _z: &()) -> f64 {
        0.0
    }
}

/// Plain jitter multiplies the variance by 1 + h^2 per resampling (here h = 0.27 at
/// N = 1000, so (1 + h^2)^20 = 3.9 after 20 resamplings); Liu-West shrinkage keeps it at
/// one. The bounds leave room for the resampling noise of the variance, about
/// sqrt(2/N) = 4.5 % per step, so +-30 % after 20 steps.
#[test]
fn shrinkage_preserves_the_variance_plain_jitter_inflates_it() {
    for shrink in [false, true] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let cfg = Config::new(1000)
            .unwrap()
            .with_threshold(1.0)
            .unwrap()
            .with_shrinkage(shrink);
        let mut f = Rpf::new(Static, Gaussian, Systematic, cfg, &mut rng).unwrap();
        let h2 = f.bandwidth().powi(2);
        let mut var = 0.0;
        for _ in 0..21 {
            let r = f.step(&(), &mut rng).unwrap();
            assert!(r.resampled);
            var = r.covariance[(0, 0)];
        }
        let want = if shrink { 1.0 } else { (1.0 + h2).powi(20) };
        assert!(
            (var / want - 1.0).abs() < 0.3,
            "shrinkage {shrink}: variance {var}, expected {want}"
        );
    }
}

fn run(seed: u64) -> Vec<(f64, f64, f64, bool, f64)> {
    let zs = track(30, 3);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let mut f = Rpf::new(
        model,
        Epanechnikov,
        Stratified,
        Config::new(500).unwrap(),
        &mut rng,
    )
    .unwrap();
    zs.iter()
        .map(|z| {
            let r = f.step(z, &mut rng).unwrap();
            (
                r.mean[0],
                r.covariance[(0, 0)],
                r.ess,
                r.resampled,
                r.log_evidence,
            )
        })
        .collect()
}

#[test]
fn fixed_seed_is_bit_identical() {
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

/// Value stability: these numbers change only if the algorithm or a dependency's random
/// stream changes. A deliberate change updates them in the same commit (last: stratified
/// resampling now draws its uniforms interleaved with the jitter instead of up front).
#[test]
fn value_stability() {
    let r = run(11);
    let last = r.last().unwrap();
    // Relative 1e-12 rather than bit equality: libm's exp may differ in the last ulp
    // between platforms; a changed random stream moves these by far more.
    assert!(
        (last.0 / 0.3003146752716519 - 1.0).abs() < 1e-12,
        "mean {}",
        last.0
    );
    assert!(
        (last.2 / 295.5449898323266 - 1.0).abs() < 1e-12,
        "ess {}",
        last.2
    );
}

/// A model with bounded support: |z - x| > 1 is impossible.
struct Box1;
impl Model<1> for Box1 {
    type Observation = f64;
    fn initial<R: Rng + ?Sized>(&self, rng: &mut R) -> V1 {
        V1::new(rng.random::<f64>())
    }
    fn propagate<R: Rng + ?Sized>(&self, _x: &mut V1, _rng: &mut R) {}
    fn log_likelihood(&self, x: &V1, z: &f64) -> f64 {
        if (z - x[0]).abs() <= 1.0 {
            0.0
        } else {
            f64::NEG_INFINITY
        }
    }
}

#[test]
fn bad_observations_are_typed_errors_and_the_filter_survives() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut f = Rpf::new(
        Box1,
        Gaussian,
        Systematic,
        Config::new(100).unwrap(),
        &mut rng,
    )
    .unwrap();
    assert_eq!(
        f.step(&100.0, &mut rng),
        Err(Error::AllZeroLikelihood { particles: 100 })
    );
    // Still usable: weights reset to equal, a valid observation works.
    let w = f.weights();
    assert!(w.iter().all(|&v| (v - 0.01).abs() < 1e-15));
    let r = f.step(&0.5, &mut rng).unwrap();
    assert!(r.mean[0].is_finite());

    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let mut g = Rpf::new(
        model,
        Gaussian,
        Systematic,
        Config::new(50).unwrap(),
        &mut rng,
    )
    .unwrap();
    assert!(matches!(
        g.step(&V1::new(f64::NAN), &mut rng),
        Err(Error::NanLikelihood { .. })
    ));
    assert!(g.step(&V1::new(0.1), &mut rng).is_ok());
}

#[test]
fn impossible_settings_are_rejected() {
    assert!(matches!(
        Config::new(0),
        Err(Error::InvalidSetting {
            name: "particles",
            ..
        })
    ));
    assert!(Config::new(1).is_err());
    for t in [0.0, -0.1, 1.0001, f64::NAN] {
        assert!(Config::new(10).unwrap().with_threshold(t).is_err(), "{t}");
    }
    assert!(Config::new(10).unwrap().with_threshold(1.0).is_ok());
    assert!(Config::new(10).unwrap().with_bandwidth_scale(-1.0).is_err());
    assert!(
        Config::new(10)
            .unwrap()
            .with_covariance_floor(f64::INFINITY)
            .is_err()
    );
    assert!(RandomWalk::<1>::new(1.0, 0.0).is_err());
    assert!(RandomWalk::<1>::new(f64::NAN, 1.0).is_err());
}

/// A prior whose draw is NaN.
struct NanPrior;
impl Model<1> for NanPrior {
    type Observation = f64;
    fn initial<R: Rng + ?Sized>(&self, _rng: &mut R) -> V1 {
        V1::new(f64::NAN)
    }
    fn propagate<R: Rng + ?Sized>(&self, _x: &mut V1, _rng: &mut R) {}
    fn log_likelihood(&self, _x: &V1, _z: &f64) -> f64 {
        0.0
    }
}

/// Every particle equal and no process noise: S_k = 0 must not break the Cholesky step.
struct Frozen;
impl Model<2> for Frozen {
    type Observation = ();
    fn initial<R: Rng + ?Sized>(&self, _rng: &mut R) -> SVector<f64, 2> {
        SVector::from([3.0, -1.0])
    }
    fn propagate<R: Rng + ?Sized>(&self, _x: &mut SVector<f64, 2>, _rng: &mut R) {}
    fn log_likelihood(&self, _x: &SVector<f64, 2>, _z: &()) -> f64 {
        -1.0
    }
}

#[test]
fn degenerate_states_are_defined() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    assert!(matches!(
        Rpf::new(
            NanPrior,
            Gaussian,
            Systematic,
            Config::new(10).unwrap(),
            &mut rng
        ),
        Err(Error::NonFiniteParticle { particle: 0 })
    ));
    let cfg = Config::new(64).unwrap().with_threshold(1.0).unwrap();
    let mut f = Rpf::new(Frozen, Gaussian, Systematic, cfg, &mut rng).unwrap();
    for _ in 0..5 {
        let r = f.step(&(), &mut rng).unwrap();
        assert!(r.resampled);
        assert!(r.mean.iter().all(|v| v.is_finite()));
        assert!((r.log_evidence + 1.0).abs() < 1e-12);
    }
    // The total is the sum of the increments: 5 steps of ln(e^-1).
    assert!((f.log_evidence() + 5.0).abs() < 1e-12);
    assert!(
        f.particles()
            .iter()
            .all(|p| (p - SVector::from([3.0, -1.0])).norm() < 1e-3)
    );
}

/// A user's resampler that emits `count` ancestors, all equal to `index`.
struct Broken {
    count: usize,
    index: usize,
}

impl regularized_pf::Resampler for Broken {
    fn resample_with<R, F>(&self, _w: &[f64], _total: f64, rng: &mut R, mut emit: F)
    where
        R: Rng + ?Sized,
        F: FnMut(usize, &mut R),
    {
        for _ in 0..self.count {
            emit(self.index, rng);
        }
    }
}

#[test]
fn a_resampler_breaking_its_contract_is_a_typed_error() {
    // Before the check, 101 ancestors indexed past the particle array (a panic) and 99
    // left the last particle stale without a word.
    let n = 100;
    for (count, index, bad) in [(n + 1, 0, None), (n - 1, 0, None), (n, n + 5, Some(n + 5))] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
        let cfg = Config::new(n).unwrap().with_threshold(1.0).unwrap();
        let mut f = Rpf::new(model, Gaussian, Broken { count, index }, cfg, &mut rng).unwrap();
        let before = f.particles().to_vec();
        let evidence = f.log_evidence();
        let err = f.step(&V1::new(0.3), &mut rng).unwrap_err();
        // A failed step adds nothing to the evidence (before: its increment was added
        // ahead of the resampling that failed).
        assert_eq!(f.log_evidence(), evidence);
        assert_eq!(
            err,
            Error::ResamplerContract {
                emitted: count,
                particles: n,
                bad_ancestor: bad
            }
        );
        // Particles as propagated (not a mix of resampled and stale), all finite.
        assert_eq!(f.particles().len(), n);
        assert!(f.particles().iter().all(|p| p[0].is_finite()));
        assert_ne!(f.particles(), &before[..]);
    }
}

#[test]
fn an_impossible_particle_count_is_an_error_not_an_abort() {
    // Before: `Vec::with_capacity` panicked with "capacity overflow".
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let model = RandomWalk::<1>::new(1.0, 1.0).unwrap();
    let cfg = Config::new(usize::MAX / 2).unwrap();
    let e = Rpf::new(model, Gaussian, Systematic, cfg, &mut rng).unwrap_err();
    assert!(matches!(e, Error::Allocation { .. }), "{e}");
}
