//! A low-noise sensor in a trembling hand (`make_log --style tremor`: 1e-4 g noise, 2 mg of
//! tremor low-passed at 10 Hz with a wandering amplitude, 16 poses, the log starting with
//! a move): is the error the calibration states for a held-out pose honest?

use twelve_pos::{
    detect::Detector,
    io::{self, LogFormat, TimeUnit},
    levels,
    prefilter::Mean,
    solver::OrientationFree,
    validate::cross_validate,
};

/// Over 12 seeds (5-fold cross-validation over poses of each session, 14 held-out poses
/// each) the rms of held-out error over stated error is within 0.8-1.25 (measured 0.984;
/// per session 0.49-1.64). The band: an honest statement gives the rms of 168 unit normals,
/// sd about 1 / sqrt(2 * 168) = 0.055, widened for the heavier tails of errors whose
/// extra per-pose term each fold estimates from 3 spare degrees of freedom. One session's
/// z alone scatters too much to test (seed 3 alone: 1.64).
#[test]
fn the_stated_error_is_honest_over_tremor_sessions() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("tremor");
    std::fs::create_dir_all(&dir).unwrap();
    let format = LogFormat::default()
        .with_time_column("time_ms")
        .with_time_unit(TimeUnit::Milliseconds);
    let mut z2 = Vec::new();
    for seed in 1..=12 {
        let path = dir.join(format!("tremor{seed}.csv"));
        let path = path.to_str().unwrap();
        accel_cal::write_tremor_log(path, seed).unwrap();
        let log = io::read_log(path, &format).unwrap();
        let found = Detector::default().detect(&log).unwrap();
        let series: Vec<&[_]> = found
            .iter()
            .map(|iv| &log.samples[iv.start..iv.end])
            .collect();
        let lv = levels(&Mean, &series, None).unwrap();
        let cv = cross_validate(&OrientationFree::default(), &lv, 5).unwrap();
        z2.push(cv.z_rms.unwrap().powi(2));
    }
    let pooled = (z2.iter().sum::<f64>() / z2.len() as f64).sqrt();
    println!(
        "pooled z {pooled:.3} (per seed {:.2?})",
        z2.iter().map(|v| v.sqrt()).collect::<Vec<_>>()
    );
    assert!(
        (0.8..=1.25).contains(&pooled),
        "pooled z {pooled:.3}: {:?}",
        z2.iter().map(|z| z.sqrt()).collect::<Vec<_>>()
    );
}
