//! The gyroscope of the five real MPU-9150 sessions (`twelve-pos/tests/data/mpu9150-mikoff/`,
//! MIT) calibrated from the same hand-held logs as the accelerometer
//! ([`twelve_pos::gyro::calibrate`]), beside the values the data set's paper publishes
//! (ICINS 2020, its table copied in the data's README). Bias in deg/s, scale as
//! `K_g,ii - 1` per mille (the published, given in percent, times 10), residual angles of
//! the gravity direction carried over each move, degrees; then every published term beside
//! ours mapped into the paper's convention ([`accel_cal::published`]).
//!
//! ```text
//! cargo run --release --example gyro_sessions
//! ```

use accel_cal::published;
use twelve_pos::{
    detect::Detector,
    gyro,
    io::{self, LogFormat},
    levels,
    prefilter::Mean,
    solver::{OrientationFree, Solver},
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = "twelve-pos/tests/data/mpu9150-mikoff";
    println!(
        "{:5} {:>5}  {:>22}  {:>22}  {:>24}  {:>20}  {:>12}",
        "unit",
        "moves",
        "bias deg/s",
        "published",
        "K_g,ii - 1 (per mille)",
        "published x10",
        "rms deg b/a"
    );
    let (mut scale_diff, mut angle_diff, mut z2) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..5 {
        let path = format!("{dir}/imu{k}.log");
        let fmt = LogFormat::default().with_rate(100.0)?;
        let log = io::read_log(&path, &fmt)?;
        let rates = io::read_log(&path, &fmt.clone().with_columns(["4", "5", "6"]))?;
        let found = Detector::default().detect(&log)?;
        let series: Vec<&[_]> = found
            .iter()
            .map(|iv| &log.samples[iv.start..iv.end])
            .collect();
        let lv = levels(&Mean, &series, None)?;
        let cal = OrientationFree::default().solve(&lv)?;
        let correct = |a: &nalgebra::Vector3<f64>| cal.model.correct(a);
        let g = gyro::calibrate(&log.t, &rates.samples, &found, correct, 1.0)?;
        let held = gyro::cross_validate(&log.t, &rates.samples, &found, correct, 1.0, 5)?;
        let held_rms = held.rms_deg;
        let deg = g.bias.map(f64::to_degrees);
        let scale = g.matrix.diagonal().map(|v| (v - 1.0) * 1e3);
        let scale_sd = g.matrix_std.diagonal().map(|v| v * 1e3);
        let before = g.nominal_rms_deg;
        let p = published::PUBLISHED_GYRO_BIAS[k];
        // Published in percent: per mille for this table.
        let s = published::PUBLISHED[k].gyro_scale_pct.map(|v| v * 10.0);
        println!(
            "imu{k}  {:>5}  {:+.3} {:+.3} {:+.3}  {:+.3} {:+.3} {:+.3}  {:+5.1} {:+5.1} {:+5.1} (sd {:.1} {:.1} {:.1})  {:+.2} {:+.2} {:+.2}  {:.2} / {:.2}",
            g.moves.len(),
            deg.x,
            deg.y,
            deg.z,
            p[0],
            p[1],
            p[2],
            scale.x,
            scale.y,
            scale.z,
            scale_sd.x,
            scale_sd.y,
            scale_sd.z,
            s[0],
            s[1],
            s[2],
            before,
            g.rms_deg
        );
        println!("       held-out (5-fold over moves) rms {held_rms:.3} deg");
        let later = later_moves(&log.t, &rates.samples, &found, &lv)?;
        println!(
            "       last 40 % of poses held out (accelerometer and gyroscope fitted on the first {} poses): calibrated {:.3} deg, bias only {:.3} deg rms over {} moves",
            later.trained_poses,
            later.calibrated_rms_deg,
            later.bias_only_rms_deg,
            later.calibrated_deg.len()
        );
        print_details(&g, &log.t, &rates.samples, &found, &cal)?;
        let ours = published::terms(cal.model.matrix(), &g.matrix);
        print_published(&ours, &published::PUBLISHED[k]);
        for (i, ((o, sd), t)) in published::gyro_terms_with_sd(&ours, &g.matrix_std)
            .into_iter()
            .zip(published::PUBLISHED[k].gyro())
            .enumerate()
        {
            if i < 3 {
                scale_diff.push(o - t);
            } else {
                angle_diff.push(o - t);
            }
            z2.push(((o - t) / sd).powi(2));
        }
    }
    let mean = scale_diff.iter().sum::<f64>() / scale_diff.len() as f64;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    println!(
        "gyroscope against the published, {} terms: rms of (ours - published) / our sd {:.2}; scales ours - published: mean {mean:+.3} %, rms {:.3} %; angles rms {:.3} deg",
        z2.len(),
        (z2.iter().sum::<f64>() / z2.len() as f64).sqrt(),
        rms(&scale_diff),
        rms(&angle_diff)
    );
    Ok(())
}

/// Each term of ours in the paper's convention beside the published one.
fn print_published(ours: &published::Terms, theirs: &published::Terms) {
    let rows = [
        ("acc scale, %", ours.acc_scale_pct, theirs.acc_scale_pct),
        ("acc m_yz m_xy m_xz, deg", ours.acc_m_deg, theirs.acc_m_deg),
        ("gyro scale, %", ours.gyro_scale_pct, theirs.gyro_scale_pct),
        (
            "gyro m_yz m_xy m_xz, deg",
            ours.gyro_m_deg,
            theirs.gyro_m_deg,
        ),
        ("acc-gyro eps, deg", ours.eps_deg, theirs.eps_deg),
    ];
    for (name, o, t) in rows {
        let text: Vec<String> = (0..3)
            .map(|i| format!("{:+.3} ({:+.3})", o[i], t[i]))
            .collect();
        println!("       {name:<25} ours (published): {}", text.join("  "));
    }
}

/// The log cut at a still pose: the accelerometer and the gyroscope calibrated on the
/// first 60 % of the poses, the later moves predicted.
fn later_moves(
    t: &[f64],
    rates: &[nalgebra::Vector3<f64>],
    found: &[twelve_pos::detect::StillInterval],
    lv: &[twelve_pos::Level],
) -> Result<gyro::LaterMoves, Box<dyn std::error::Error>> {
    const HELD_OUT: f64 = 0.4;
    let trained = ((1.0 - HELD_OUT) * found.len() as f64).ceil() as usize;
    let early = OrientationFree::default().solve(&lv[..trained])?;
    let correct = |a: &nalgebra::Vector3<f64>| early.model.correct(a);
    Ok(gyro::hold_out_last(
        t, rates, found, correct, 1.0, HELD_OUT,
    )?)
}

/// The accelerometer's contribution to `K_g`'s sd, the triad rotation, the bias sd, the turns and `K_g` with its sds.
fn print_details(
    g: &gyro::GyroCalibration,
    t: &[f64],
    rates: &[nalgebra::Vector3<f64>],
    found: &[twelve_pos::detect::StillInterval],
    cal: &twelve_pos::Calibration,
) -> Result<(), Box<dyn std::error::Error>> {
    let deg_sd = g.bias_std.map(f64::to_degrees);
    if let Some(extra) = gyro::accel_contribution(t, rates, found, cal, 1.0, g)? {
        println!(
            "       from the accelerometer's uncertainty: diagonal sd +{:.2} +{:.2} +{:.2} per mille (in quadrature with the fit's {:.2} {:.2} {:.2})",
            extra[(0, 0)] * 1e3,
            extra[(1, 1)] * 1e3,
            extra[(2, 2)] * 1e3,
            g.matrix_std[(0, 0)] * 1e3,
            g.matrix_std[(1, 1)] * 1e3,
            g.matrix_std[(2, 2)] * 1e3
        );
    }
    let d = g.decompose();
    println!(
        "       triad rotation {:+.3} {:+.3} {:+.3} deg (our K_g = S T R)",
        d.rotation_deg.x, d.rotation_deg.y, d.rotation_deg.z
    );
    println!(
        "       bias sd {:.4} {:.4} {:.4} deg/s; turned {:.0} {:.0} {:.0} deg about x y z; K_g:",
        deg_sd.x, deg_sd.y, deg_sd.z, g.turned_deg.x, g.turned_deg.y, g.turned_deg.z
    );
    for r in 0..3 {
        println!(
            "         [{:+.5} {:+.5} {:+.5}] +- [{:.5} {:.5} {:.5}]",
            g.matrix[(r, 0)],
            g.matrix[(r, 1)],
            g.matrix[(r, 2)],
            g.matrix_std[(r, 0)],
            g.matrix_std[(r, 1)],
            g.matrix_std[(r, 2)]
        );
    }
    Ok(())
}
