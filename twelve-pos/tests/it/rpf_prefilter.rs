//! The RPF prefilter: accuracy against the noise, robustness to shocks, stated
//! uncertainty, determinism across thread counts, bad settings.

use accel_model::{ErrorModel, sim::SensorSim};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use twelve_pos::SolveError;
use twelve_pos::{
    Error, levels,
    prefilter::{KernelKind, Likelihood, Mean, Prefilter, ResamplerKind, RpfPrefilter},
};

const SIGMA: f64 = 0.01;
const N: usize = 1000;

fn sessions(shock_rate: f64, count: usize, seed: u64) -> Vec<Vec<Vector3<f64>>> {
    let sim = SensorSim::new(ErrorModel::identity())
        .with_noise(Vector3::repeat(SIGMA))
        .with_shocks(shock_rate, 20.0, 60.0);
    let forces = vec![Vector3::new(0.3, -0.2, 0.93); count];
    sim.static_session(&forces, N, &mut StdRng::seed_from_u64(seed))
        .unwrap()
        .samples
}

/// RMS level error over all axes and series, in units of sigma / sqrt(N).
fn rms_error(pf: &dyn Prefilter, data: &[Vec<Vector3<f64>>]) -> f64 {
    let truth = Vector3::new(0.3, -0.2, 0.93);
    let lv = levels(pf, data, None).unwrap();
    let sq: f64 = lv.iter().map(|l| (l.mean - truth).norm_squared()).sum();
    (sq / (3 * lv.len()) as f64).sqrt() / (SIGMA / (N as f64).sqrt())
}

/// White noise: the RPF's level error is at the noise limit (the mean's), its stated
/// standard error is sigma / sqrt(N) (bounds below). 12 series x 3 axes = 36 draws: the
/// RMS of 36 unit normals is sqrt(chi2_36 / 36), so the band is that distribution's
/// central 99.9 % (about [0.63, 1.40]; the former [0.7, 1.3] was left 1.03 % of the
/// time), the RPF's allowed 5 % more for its Monte-Carlo noise.
#[test]
fn white_noise_at_the_noise_limit() {
    let data = sessions(0.0, 12, 1);
    let rpf = RpfPrefilter::default()
        .with_particles(500)
        .unwrap()
        .with_likelihood(Likelihood::Gaussian)
        .unwrap();
    let e_rpf = rms_error(&rpf, &data);
    let e_mean = rms_error(&Mean, &data);
    let chi2 = ChiSquared::new(36.0).unwrap();
    let band = |p: f64| (chi2.inverse_cdf(p) / 36.0).sqrt();
    let (lo, hi) = (band(0.0005), band(0.9995));
    assert!(
        (lo..hi).contains(&e_mean),
        "mean {e_mean} outside [{lo}, {hi}]"
    );
    assert!((lo..1.05 * hi).contains(&e_rpf), "rpf {e_rpf}");
    // The stated standard error is the cloud's spread, a Monte-Carlo estimate: over 16
    // sessions like this one (seeds 1-8, before and after the engine's normals changed)
    // its ratio to sigma / sqrt(N) has mean 0.993-0.998 and sd 0.060-0.065 per axis, so
    // the mean of these 36 is within 0.95-1.05 (4.5 of its sd), their rms deviation
    // from 1 below 0.11 (measured 0.045-0.085 per session) and each within 0.7-1.3 (4.6
    // sd: any of 36 outside it about once in 7000 sessions; the former 0.85-1.15, 2.3
    // sd, failed on most of those sessions).
    let lv = levels(&rpf, &data, None).unwrap();
    let ratios: Vec<f64> = lv
        .iter()
        .flat_map(|l| (0..3).map(move |i| l.std_error[i] / (SIGMA / (N as f64).sqrt())))
        .collect();
    let mean = ratios.iter().sum::<f64>() / 36.0;
    let rms = (ratios.iter().map(|r| (r - 1.0).powi(2)).sum::<f64>() / 36.0).sqrt();
    assert!(
        (0.95..1.05).contains(&mean),
        "stated std error ratio {mean} on average"
    );
    assert!(
        rms < 0.11,
        "stated std error ratios scatter {rms}: {ratios:?}"
    );
    assert!(
        ratios.iter().all(|r| (0.7..1.3).contains(r)),
        "stated std error ratios {ratios:?}"
    );
    for l in &lv {
        for i in 0..3 {
            // The robust noise scale (MAD of first differences, 37 % efficient: relative
            // sd about 1.2 / sqrt(N) = 3.8 % here) is within 4 sd of sigma.
            assert!(
                (l.spread[i] / SIGMA - 1.0).abs() < 0.15,
                "spread {}",
                l.spread[i]
            );
        }
    }
}

/// With 3 % of samples hit by 20-60 sigma spikes the mean is biased by about
/// 0.03 x 40 sigma x (random sign) per series, ~ 4 x its noise at N = 1000; the Student-t
/// RPF stays near the noise limit.
#[test]
fn student_t_rejects_shocks() {
    let data = sessions(0.03, 12, 2);
    let rpf = RpfPrefilter::default().with_particles(500).unwrap();
    let e_rpf = rms_error(&rpf, &data);
    let e_mean = rms_error(&Mean, &data);
    assert!(e_rpf < 1.5, "rpf {e_rpf}");
    assert!(e_mean > 2.0 * e_rpf, "mean {e_mean} vs rpf {e_rpf}");
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let data = sessions(0.01, 4, 3);
    let rpf = RpfPrefilter::default()
        .with_particles(200)
        .unwrap()
        .with_kernel(KernelKind::Epanechnikov)
        .with_resampler(ResamplerKind::Residual)
        .with_seed(9);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| levels(&rpf, &data, None).unwrap())
    };
    assert_eq!(run(1), run(2));
    // A different seed gives different (but equally good) numbers.
    let other = levels(&rpf.clone().with_seed(10), &data, None).unwrap();
    assert_ne!(other, run(1));
}

#[test]
fn filtered_series_and_degenerate_data() {
    let rpf = RpfPrefilter::default().with_particles(100).unwrap();
    let z: Vec<f64> = (0..300)
        .map(|i| 5.0 + if i % 2 == 0 { 0.01 } else { -0.01 })
        .collect();
    let fit = rpf.filter_series(0, 0, &z).unwrap();
    let series = fit.series.unwrap();
    assert_eq!(series.len(), 300);
    assert!((series[299] - 5.0).abs() < 0.005);
    // Constant data (e.g. a saturated or heavily quantised axis): exact, zero error.
    let fit = rpf.filter_series(0, 0, &[7.0; 50]).unwrap();
    assert_eq!((fit.level, fit.std_error), (7.0, 0.0));
    assert!(matches!(
        rpf.filter_series(0, 0, &[]),
        Err(Error::Solve(SolveError::EmptyPosition { .. }))
    ));
}

#[test]
fn bad_settings_are_errors() {
    assert!(RpfPrefilter::default().with_particles(1).is_err());
    assert!(RpfPrefilter::default().with_threshold(0.0).is_err());
    assert!(
        RpfPrefilter::default()
            .with_likelihood(Likelihood::StudentT { nu: -1.0 })
            .is_err()
    );
    assert!(
        RpfPrefilter::default()
            .with_process_noise(f64::NAN)
            .is_err()
    );
}

/// The default prefilter (Student-t, N = 1000, constant level) at 1e2, 1e3 and 1e4
/// samples per series: as accurate as the mean on white noise (RMS error ratio below 1.2;
/// measured 1.04-1.05 at 1e2-1e6 by `examples/prefilter_lengths`), honest about it
/// (reduced chi-square of the level errors against the stated standard errors in
/// [0.5, 2]: over 3 K series its sampling sd is sqrt(2 / 3K) < 0.1), and with 3 % shocks
/// of 20-60 sigma at least 3x better than the mean (measured 4.0-4.5x since the samples are
/// filtered in a random order and nu = 30; 5.5-7.4x before, with nu = 4 in time order).
#[test]
fn as_good_as_the_mean_at_every_length_and_honest_about_it() {
    let truth = Vector3::new(0.3, -0.2, 0.93);
    let rpf = RpfPrefilter::default();
    for (len, count) in [(100, 100), (1000, 60), (10_000, 12)] {
        let data = |shock_rate: f64, seed: u64| {
            let sim = SensorSim::new(ErrorModel::identity())
                .with_noise(Vector3::repeat(SIGMA))
                .with_shocks(shock_rate, 20.0, 60.0);
            let forces = vec![truth; count];
            sim.static_session(&forces, len, &mut StdRng::seed_from_u64(seed))
                .unwrap()
                .samples
        };
        let rms = |lv: &[twelve_pos::Level]| {
            let sq: f64 = lv.iter().map(|l| (l.mean - truth).norm_squared()).sum();
            (sq / (3 * lv.len()) as f64).sqrt()
        };
        let clean = data(0.0, len as u64);
        let lv_rpf = levels(&rpf, &clean, None).unwrap();
        let lv_mean = levels(&Mean, &clean, None).unwrap();
        let ratio = rms(&lv_rpf) / rms(&lv_mean);
        assert!(ratio < 1.2, "{len} samples: rpf / mean error {ratio}");
        let chi2 = lv_rpf
            .iter()
            .flat_map(|l| (0..3).map(move |i| ((l.mean[i] - truth[i]) / l.std_error[i]).powi(2)))
            .sum::<f64>()
            / (3 * count) as f64;
        assert!(
            (0.5..2.0).contains(&chi2),
            "{len} samples: chi-square {chi2}"
        );
        let shocked = data(0.03, len as u64 + 1);
        let gain = rms(&levels(&Mean, &shocked, None).unwrap())
            / rms(&levels(&rpf, &shocked, None).unwrap());
        assert!(gain > 3.0, "{len} samples, shocks: mean / rpf error {gain}");
    }
}

/// A reading 1e12 sigma from the level (a corrupted cell within the readers' range): the
/// default nu = 30 density in linear weights would underflow to 0 for every particle at
/// once and fail the step; capped, the spike is ignored and the level is the rest's.
#[test]
fn a_gross_spike_neither_fails_nor_moves_the_level() {
    use twelve_pos::prefilter::Prefilter;
    let mut samples = sessions(0.0, 1, 11).remove(0);
    let spike = samples.len() / 2;
    samples[spike] = Vector3::repeat(1e9);
    let lv = RpfPrefilter::default().estimate(0, &samples).unwrap();
    let clean: Vec<Vector3<f64>> = samples
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != spike)
        .map(|(_, a)| *a)
        .collect();
    let mean = Mean.estimate(0, &clean).unwrap();
    for i in 0..3 {
        let z = (lv.mean[i] - mean.mean[i]) / mean.std_error[i];
        assert!(
            z.abs() < 3.0,
            "axis {i}: {z} standard errors from the clean mean"
        );
    }
}
