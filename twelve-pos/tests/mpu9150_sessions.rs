//! Real data: five MPU-9150 hand-held sessions (mikoff/imu-calib, MIT licence, in
//! `tests/data/mpu9150-mikoff/`), read verbatim (headerless, no time column, 100 Hz, m/s^2),
//! detected with the whole-log noise rule, calibrated and scored on held-out poses.
//! Golden figures: 22 poses per session (the data set's README), 21 with the first pose
//! cut out, and a held-out error that the default fit keeps within 5 % of the plain
//! 9-parameter fit while stating it honestly.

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
            // The stated error holds on held-out poses: the band for real sessions.
            let z = chosen.z_rms.unwrap();
            assert!((0.7..=1.5).contains(&z), "imu{k}: rms z {z}");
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
