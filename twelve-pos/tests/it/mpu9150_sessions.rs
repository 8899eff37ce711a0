//! Real data: five MPU-9150 hand-held sessions (mikoff/imu-calib, MIT licence, in
//! `tests/data/mpu9150-mikoff/`), read verbatim (headerless, no time column, 100 Hz, m/s^2),
//! detected with the whole-log noise rule, calibrated and scored on held-out poses.
//! Golden figures: 22 poses per session (the data set's README), 21 with the first pose
//! cut out, and a held-out error that the default fit keeps within 5 % of the plain
//! 9-parameter fit while stating it honestly.

use statrs::distribution::{ChiSquared, ContinuousCDF};
use twelve_pos::{
    Level,
    detect::Detector,
    io::{self, Log, LogFormat},
    levels,
    prefilter::Mean,
    quality::NormModel,
    solver::{ModelSelection, OrientationFree},
    validate::cross_validate,
};

fn session(k: usize) -> Log {
    let path = format!(
        "{}/tests/data/mpu9150-mikoff/imu{k}.log",
        env!("CARGO_MANIFEST_DIR")
    );
    io::read_log(path, &LogFormat::default().with_rate(100.0).unwrap()).unwrap()
}

/// The log without its first `seconds`.
fn cut(log: &Log, seconds: f64) -> Log {
    let k = log.t.iter().position(|&t| t >= seconds).unwrap();
    Log {
        t: log.t[k..].to_vec(),
        samples: log.samples[k..].to_vec(),
    }
}

fn poses(log: &Log) -> Vec<Level> {
    let found = Detector::default().detect(log).unwrap();
    let series: Vec<&[_]> = found
        .iter()
        .map(|iv| &log.samples[iv.start..iv.end])
        .collect();
    levels(&Mean, &series, None).unwrap()
}

#[test]
fn every_session_read_verbatim_and_every_pose_found_with_or_without_a_still_start() {
    for k in 0..5 {
        let log = session(k);
        assert_eq!(log.samples.len(), [15969, 15931, 15934, 15967, 15968][k]);
        assert_eq!(poses(&log).len(), 22, "imu{k}");
        // The first pose (about 7 s) cut out: the log starts moving.
        assert_eq!(poses(&cut(&log, 7.5)).len(), 21, "imu{k} cut");
    }
}

#[test]
fn held_out_error_matches_the_nine_parameter_fit_and_is_stated_honestly() {
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let scale = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Scale));
    let (mut chosen_ss, mut full_ss, mut n) = (0.0, 0.0, 0.0);
    for k in 0..5 {
        for log in [session(k), cut(&session(k), 7.5)] {
            let lv = poses(&log);
            let chosen = cross_validate(&OrientationFree::default(), &lv, 5).unwrap();
            let nine = cross_validate(&full, &lv, 5).unwrap();
            let m = chosen.held_out.len() as f64;
            chosen_ss += chosen.rms_mg.powi(2) * m;
            full_ss += nine.rms_mg.powi(2) * m;
            n += m;
            // The stated error holds on held-out poses: if it is honest, m z^2 is
            // chi-square with m degrees of freedom (m held-out poses), so z lies in the
            // band of its 0.5 % and 99.5 % quantiles (0.62-1.40 for 21-22 poses; the issue
            // asks 0.7-1.5, measured 0.70-1.18).
            let z = chosen.z_rms.unwrap();
            let chi2 = ChiSquared::new(m).unwrap();
            let band = (chi2.inverse_cdf(0.005) / m).sqrt()..=(chi2.inverse_cdf(0.995) / m).sqrt();
            assert!(band.contains(&z), "imu{k}: rms z {z} outside {band:?}");
            // Each session within 1.10x the better plain fit (the bound per
            // session; measured 0.99-1.01x).
            let six = cross_validate(&scale, &lv, 5).unwrap();
            let best = nine.rms_mg.min(six.rms_mg);
            assert!(
                chosen.rms_mg <= 1.10 * best,
                "imu{k}: {} vs {best} mg",
                chosen.rms_mg
            );
        }
    }
    let (chosen, nine) = ((chosen_ss / n).sqrt(), (full_ss / n).sqrt());
    assert!(
        chosen <= 1.05 * nine,
        "pooled held-out {chosen:.3} mg vs 9-parameter {nine:.3} mg"
    );
}

/// Short sessions, where a 6-or-9 choice is hardest: the first 12, 14 and 16 poses of
/// each log (5-fold training sets of 9-13 poses). Against the better of the plain fits,
/// chosen after the fact for each session, the automatic choice is on average (geometric
/// mean) no worse, and never more than 1.5x as bad. Measured: geometric mean 0.93, worst
/// 1.44 (imu3, 12 poses; 1.29 before the fit's along-direction pose errors were fixed,
/// a near-tie of its 9-10-pose folds tipped the other way); before the extra error counted a prior's degrees of
/// freedom (`effective_dof`), 0.92 and 1.30 (imu3); before a tied evidence could defer to a much smaller
/// leave-one-out error (`LOO_SWITCH`), 0.95 and 1.64 (imu1, 14 poses); before prior
/// candidates were allowed on 7-8 poses and the candidates' evidence shared one noise
/// model, 1.12 and 6.09 (imu2, 12 poses).
#[test]
fn short_sessions_are_calibrated_about_as_well_as_the_better_plain_fit() {
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let scale = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Scale));
    let mut ratios = Vec::new();
    for k in 0..5 {
        let all = poses(&session(k));
        for n in [12, 14, 16] {
            let lv = &all[..n];
            let rms = |s: &OrientationFree| cross_validate(s, lv, 5).unwrap().rms_mg;
            let best = rms(&full).min(rms(&scale));
            ratios.push((k, n, rms(&OrientationFree::default()) / best));
        }
    }
    let geo = (ratios.iter().map(|r| r.2.ln()).sum::<f64>() / ratios.len() as f64).exp();
    assert!(geo <= 1.0, "geometric mean {geo:.3}: {ratios:.2?}");
    for (k, n, r) in &ratios {
        assert!(
            *r <= 1.5,
            "imu{k}, first {n} poses: {r:.2}x the better plain fit"
        );
    }
}

/// Issue 20: on each real session cut at a still pose (accelerometer and gyroscope fitted
/// on the first 60 % of the poses, the gyroscope's ridge toward the nominal chosen on
/// those poses too), the calibrated gyroscope predicts the later moves' end attitudes at
/// least as well as the bias alone on every session (measured 0.086 / 0.087 / 0.069 /
/// 0.075 / 0.096 deg against 0.29 / 0.30 / 0.39 / 0.19 / 0.34), and better over all 40
/// held-out moves (0.083 against 0.31 deg). Before the moves ran between the gyroscope's
/// still ends, 0.21 / 0.16 / 0.15 / 0.11 / 0.17 deg; before the ridge imu3 left 0.18 deg
/// against 0.13.
#[test]
fn the_calibrated_gyroscope_predicts_later_moves_better_than_its_bias_alone() {
    use twelve_pos::{gyro, solver::Solver};
    let (mut calibrated, mut bias_only, mut n) = (0.0, 0.0, 0.0);
    for k in 0..5 {
        let log = session(k);
        let path = format!(
            "{}/tests/data/mpu9150-mikoff/imu{k}.log",
            env!("CARGO_MANIFEST_DIR")
        );
        let rates = io::read_log(
            path,
            &LogFormat::default()
                .with_rate(100.0)
                .unwrap()
                .with_columns(["4", "5", "6"]),
        )
        .unwrap();
        let found = Detector::default().detect(&log).unwrap();
        let lv = poses(&log);
        let trained = (0.6 * found.len() as f64).ceil() as usize;
        let early = OrientationFree::default().solve(&lv[..trained]).unwrap();
        let later = gyro::hold_out_last(
            &log.t,
            &rates.samples,
            &found,
            |a| early.model.correct(a),
            1.0,
            0.4,
        )
        .unwrap();
        assert_eq!(later.calibrated_deg.len(), found.len() - trained);
        assert!(
            later.calibrated_rms_deg <= later.bias_only_rms_deg,
            "imu{k}: {} vs bias only {} deg",
            later.calibrated_rms_deg,
            later.bias_only_rms_deg
        );
        calibrated += later.calibrated_deg.iter().map(|v| v * v).sum::<f64>();
        bias_only += later.bias_only_deg.iter().map(|v| v * v).sum::<f64>();
        n += later.calibrated_deg.len() as f64;
    }
    let (calibrated, bias_only) = ((calibrated / n).sqrt(), (bias_only / n).sqrt());
    assert!(
        calibrated < bias_only,
        "pooled: {calibrated} vs bias only {bias_only} deg"
    );
}
