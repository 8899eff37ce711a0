//! Golden results from real data: the five MPU-9150 sessions calibrated here and mapped
//! into the convention of the data set's paper ([`examples::published`]) against the
//! parameters that paper publishes, computed by an independent implementation.

use examples::published::{PUBLISHED, gyro_terms_with_sd, terms};
use twelve_pos::{
    detect::Detector,
    gyro,
    io::{self, LogFormat},
    levels,
    prefilter::Mean,
    solver::{OrientationFree, Solver},
};

/// The accelerometer agrees with the published fit term by term: scale errors within
/// 0.025 % (measured at most 0.012 %; our stated sd is about 0.012 %) and non-orthogonality
/// within 0.025 deg (measured at most 0.011 deg; sd about 0.012 deg), once the scales are
/// read as percent of 9.81 m/s^2 and our lower-triangular frame is rotated into their
/// upper-triangular one. The gyroscope agrees within its larger errors: the rms of (ours -
/// published) over our stated sd is 1.72 over the 45 terms (two fits of the same moves by
/// different methods; the published sds are not given). Before the mapping the
/// scales looked 3-10x apart (the published read as per mille).
#[test]
fn the_calibration_matches_the_published_one_in_its_convention() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../twelve-pos/tests/data/mpu9150-mikoff"
    );
    let mut z2 = Vec::new();
    for (k, theirs) in PUBLISHED.iter().enumerate() {
        let path = format!("{dir}/imu{k}.log");
        let fmt = LogFormat::default().with_rate(100.0).unwrap();
        let log = io::read_log(&path, &fmt).unwrap();
        let rates = io::read_log(&path, &fmt.clone().with_columns(["4", "5", "6"])).unwrap();
        let found = Detector::default().detect(&log).unwrap();
        let series: Vec<&[_]> = found
            .iter()
            .map(|iv| &log.samples[iv.start..iv.end])
            .collect();
        let cal = OrientationFree::default()
            .solve(&levels(&Mean, &series, None).unwrap())
            .unwrap();
        let g = gyro::calibrate(
            &log.t,
            &rates.samples,
            &found,
            |a| cal.model.correct(a),
            1.0,
        )
        .unwrap();
        let ours = terms(cal.model.matrix(), &g.matrix);
        for i in 0..3 {
            let ds = ours.acc_scale_pct[i] - theirs.acc_scale_pct[i];
            let dm = ours.acc_m_deg[i] - theirs.acc_m_deg[i];
            assert!(ds.abs() <= 0.025, "imu{k} acc scale {i}: {ds:+.4} %");
            assert!(dm.abs() <= 0.025, "imu{k} acc m {i}: {dm:+.4} deg");
        }
        let published_gyro = theirs
            .gyro_scale_pct
            .iter()
            .chain(&theirs.gyro_m_deg)
            .chain(&theirs.eps_deg);
        for ((o, sd), t) in gyro_terms_with_sd(&ours, &g.matrix_std)
            .into_iter()
            .zip(published_gyro)
        {
            z2.push(((o - t) / sd).powi(2));
        }
    }
    let rms_z = (z2.iter().sum::<f64>() / z2.len() as f64).sqrt();
    assert!(
        rms_z <= 2.5,
        "gyroscope: rms z {rms_z:.2} over {} terms",
        z2.len()
    );
}
