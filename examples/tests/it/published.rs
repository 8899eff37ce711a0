//! Golden results from real data: the five MPU-9150 sessions calibrated here and mapped
//! into the convention of the data set's paper ([`accel_cal::published`]) against the
//! parameters that paper publishes, computed by an independent implementation.

use accel_cal::published::{PUBLISHED, terms};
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
/// upper-triangular one. The gyroscope, fitted by a different method on the same moves:
/// scale factors within 0.2 % rms (measured 0.146 %, 15 terms) and its angles
/// (non-orthogonality and the triad rotation) within 0.2 deg rms (measured 0.142 deg,
/// 30 terms): an rms of 15 terms scatters by about 1 / sqrt(2 * 15) = 18 % of itself, so
/// 0.2 is the measured figure plus two of those (and about three for the 30 angles). Before the mapping the scales looked 3-10x apart (the published read as
/// per mille); before the moves were integrated between the gyroscope's still ends,
/// 0.197 % rms, ours 0.116 % lower on average.
#[test]
fn the_calibration_matches_the_published_one_in_its_convention() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../twelve-pos/tests/data/mpu9150-mikoff"
    );
    let (mut scale2, mut angle2) = (Vec::new(), Vec::new());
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
        for (i, (o, t)) in ours.gyro().into_iter().zip(theirs.gyro()).enumerate() {
            let d2 = (o - t).powi(2);
            if i < 3 {
                scale2.push(d2)
            } else {
                angle2.push(d2)
            }
        }
    }
    let rms = |v: &[f64]| (v.iter().sum::<f64>() / v.len() as f64).sqrt();
    let (scale, angle) = (rms(&scale2), rms(&angle2));
    assert!(
        scale <= 0.2,
        "gyroscope scales: {scale:.3} % rms from the published"
    );
    assert!(
        angle <= 0.2,
        "gyroscope angles: {angle:.3} deg rms from the published"
    );
}
