//! Unit tests of the orientation-free solver's internals.

use super::*;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};

/// A pose's error through the norm is its reading's error times the gradient with
/// respect to the reading, not the 9-parameter gradient (whose matrix entries made
/// the along-direction error sqrt 2 too large at the identity: wandering poses got
/// 1.35x their error, held-out z 0.72 instead of 0.89 on simulated sessions).
#[test]
fn a_pose_error_along_its_direction_goes_through_the_reading_gradient() {
    let mut theta = Theta::zeros();
    (theta[3], theta[5], theta[8]) = (1.0, 1.0, 1.0);
    let s = 1e-4;
    let mut lv = Level::from_mean(None, Vector3::new(1.0, 0.0, 0.0), Vector3::repeat(s), 500);
    lv.along_std_error = Some(0.5 * s);
    let sigma = pose_sigmas(&theta, &[lv.clone()])[0];
    assert!((sigma / (0.5 * s) - 1.0).abs() < 1e-12, "{sigma:e}");
    // Without the along-direction error, the per-axis errors propagate: |g| s = s.
    lv.along_std_error = None;
    let sigma = pose_sigmas(&theta, &[lv])[0];
    assert!((sigma / s - 1.0).abs() < 1e-12, "{sigma:e}");
}

/// Scores of the candidates (plain full model first, which has no evidence) with
/// the given log-evidences and leave-one-out rms values (mg).
fn scores(ev_loo: &[(f64, f64)]) -> Vec<ModelScore> {
    let one = |ev: Option<f64>, loo: f64| ModelScore {
        model: NormModel::Full,
        cross_axis_prior_sd: None,
        log_evidence: ev,
        loo_rms_mg: Some(loo),
        predicted_rms_mg: Some(0.1),
        score_mg: Some(loo.max(0.1)),
        loo_per_pose_mg: Vec::new(),
        note: None,
    };
    std::iter::once(one(None, 0.01))
        .chain(ev_loo.iter().map(|&(e, l)| one(Some(e), l)))
        .collect()
}

#[test]
fn a_tied_evidence_defers_only_to_a_much_smaller_leave_one_out_error() {
    // The imu1 fold of the constant's docs: the best evidence (index 1) has 2.2x the
    // leave-one-out error of a candidate 0.5 nats below it.
    assert_eq!(
        by_evidence(&scores(&[(-56.8, 0.342), (-57.3, 0.153)])),
        Some(2)
    );
    // Smaller, but not by a third: the evidence keeps its choice.
    assert_eq!(
        by_evidence(&scores(&[(-56.8, 0.342), (-57.3, 0.25)])),
        Some(1)
    );
    // Much smaller, but outside the tie: the evidence keeps its choice.
    assert_eq!(
        by_evidence(&scores(&[(-56.8, 0.342), (-57.9, 0.05)])),
        Some(1)
    );
    // Among several tied ones the smallest leave-one-out wins; the plain full model
    // (index 0, no evidence) is never chosen by the evidence.
    let s = scores(&[(-56.8, 0.3), (-57.0, 0.12), (-57.5, 0.1), (-60.0, 0.01)]);
    assert_eq!(by_evidence(&s), Some(3));
    assert_eq!(by_evidence(&scores(&[])), None);
}

#[test]
fn a_candidate_without_leave_one_out_errors_still_competes_by_its_evidence() {
    let without = |mut s: Vec<ModelScore>, k: usize| {
        s[k].loo_rms_mg = None;
        s[k].score_mg = None;
        s
    };
    // The two-plane session: the priors' refits failed, the scale model's did not.
    let s = without(scores(&[(-73.2, 0.5), (-2265.1, 5.9)]), 1);
    assert_eq!(by_evidence(&s), Some(1));
    // Nor does a tied candidate displace it on leave-one-out errors it cannot have.
    let s = without(scores(&[(-56.8, 0.342), (-57.3, 0.153)]), 1);
    assert_eq!(by_evidence(&s), Some(1));
    // A tied candidate without them cannot take the best's place.
    let s = without(scores(&[(-56.8, 0.342), (-57.3, 0.153)]), 2);
    assert_eq!(by_evidence(&s), Some(1));
}

/// `p` hand-held poses of a sensor with 1 % cross-axis terms, 0.3 mg standard error
/// per axis and 1 mg placement scatter on the norm (so the extra error is active).
fn session(p: usize, seed: u64) -> Vec<Level> {
    let mut rng = StdRng::seed_from_u64(seed);
    let k = Matrix3::new(1.02, 0.01, -0.012, 0.0, 0.98, 0.008, 0.0, 0.0, 1.01);
    let b = Vector3::new(0.02, -0.01, 0.03);
    let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
    (0..p)
        .map(|_| {
            let f = Vector3::new(n(), n(), n()).normalize() * (1.0 + 1e-3 * n());
            let e = Vector3::new(n(), n(), n()) * 3e-4;
            let se = Vector3::repeat(3e-4);
            Level::from_mean(None, b + k * f + e, se, 200)
        })
        .collect()
}

/// The linearised leave-one-out errors agree with refitting: per pose within 5 % of
/// the pose's error (plus 0.02 mg), and in rms within 2 %, for every candidate, at
/// the pose count where the solver switches (100) and above it. (On 16 poses they
/// differ by up to 10 %: why short sessions refit.)
#[test]
fn linearised_leave_one_out_matches_refits() {
    let solver = OrientationFree::default();
    for (p, seed) in [(EXACT_LOO_MAX_POSES, 1), (150, 2)] {
        let levels = session(p, seed);
        for c in CANDIDATES {
            let Ok(cal) = solver.solve_with_prior(&levels, c.model, c.prior) else {
                continue;
            };
            let theta = Theta::from_column_slice(&cal.quality.as_ref().unwrap().theta);
            let exact = solver.loo_mg(&levels, c, &theta).unwrap();
            let lin = solver.loo_mg_linearised(&levels, c, &theta).unwrap();
            for (i, (e, l)) in exact.iter().zip(&lin).enumerate() {
                assert!(
                    (e - l).abs() <= 0.05 * e.abs() + 0.02,
                    "{p} poses, {c:?}, pose {i}: refit {e} mg, linearised {l} mg"
                );
            }
            let rms = |v: &[f64]| crate::prefilter::rms(v.iter().copied()).unwrap();
            let (re, rl) = (rms(&exact), rms(&lin));
            assert!(
                (rl / re - 1.0).abs() < 0.02,
                "{p} poses, {c:?}: rms {re} vs {rl}"
            );
        }
    }
}
