//! `accel-cal turntable FILE --rpm RPM[,RPM...]`: the gyroscope of a log recorded on
//! a turntable ([`twelve_pos::gyro::turntable`]); the accelerometer columns are not
//! needed.

use twelve_pos::{gyro, io};

use crate::calibrate::{Args, Streams};

/// Calibrates the gyroscope of the turntable log at `path`, prints the result and writes
/// `--output` (JSON: the fit, its segments and the speeds held out).
///
/// # Errors
/// No gyroscope columns, an unreadable log, counts without their sensitivity, and the
/// fit's errors.
pub fn run(
    args: &Args,
    path: &str,
    rpm: &[f64],
    streams: &Streams,
) -> Result<(), Box<dyn std::error::Error>> {
    let base = args.layout.format()?;
    let format = args
        .gyro
        .format(&base)?
        .ok_or("turntable calibrates the gyroscope: drop --no-gyro")?;
    let (log, layout) = io::read_log_with_layout(path, &format)?;
    let unit = crate::log_args::gyro_unit(args.gyro.gyro_unit, Some(&layout)).unwrap_or_default();
    let per_rad_s = match (unit.per_rad_s(), args.gyro.gyro_counts_per_dps) {
        (Some(s), _) => s,
        (None, Some(c)) => c.to_degrees(),
        (None, None) => {
            return Err("--gyro-unit counts on a turntable needs the sensitivity: give --gyro-counts-per-dps X (the datasheet's, e.g. 16.4 at +-2000 deg/s)".into());
        }
    };
    let speeds: Vec<f64> = rpm
        .iter()
        .map(|r| r * std::f64::consts::TAU / 60.0)
        .collect();
    let cal = gyro::calibrate_turntable(&log.t, &log.samples, &speeds, per_rad_s)
        .map_err(|e| format!("{path}: {e}"))?;
    streams.say(&format!(
        "{path}: {} samples; read: {layout}; turntable at {} rpm",
        log.t.len(),
        rpm.iter()
            .map(|r| format!("{r}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let rest = cal.segments.iter().filter(|s| s.table_rad_s == 0.0).count();
    streams.say(&format!(
        "  {} spinning segments, {rest} at rest{}",
        cal.segments.len() - rest,
        if cal.unassigned > 0 {
            format!(", {} at no speed given (left out)", cal.unassigned)
        } else {
            String::new()
        }
    ));
    streams.say(&format!(
        "gyroscope on the turntable (G = b_g + K_g w, G in {}, w in rad/s in the gyroscope's own frame):",
        unit.name()
    ));
    say_fit(&cal, streams);
    if let Some(out) = &args.out.output {
        let json = record(&cal, rpm, unit.name());
        let text = serde_json::to_string_pretty(&json)? + "\n";
        if out == "-" {
            streams.say(&text);
        } else {
            io::write_file(out, text)?;
            streams.say(&format!("wrote {out}"));
        }
    }
    Ok(())
}

/// The fit as printed: bias, `K_g`, the rate against the table, the speeds held out
/// and what the session cannot tell.
fn say_fit(cal: &gyro::TurntableCalibration, streams: &Streams) {
    let b = &cal.bias;
    let s = &cal.bias_std;
    streams.say(&format!(
        "  bias b_g: {:+.6} {:+.6} {:+.6} +- {:.1e} {:.1e} {:.1e}",
        b.x, b.y, b.z, s.x, s.y, s.z
    ));
    for r in 0..3 {
        streams.say(&format!(
            "    [{:+.6} +- {:.1e}, {:+.6} +- {:.1e}, {:+.6} +- {:.1e}]",
            cal.matrix[(r, 0)],
            cal.matrix_std[(r, 0)],
            cal.matrix[(r, 1)],
            cal.matrix_std[(r, 1)],
            cal.matrix[(r, 2)],
            cal.matrix_std[(r, 2)]
        ));
    }
    streams.say(&format!(
        "  rate magnitude against the table: {:.3} % rms fitted, {:.3} % with the nominal scale; reduced chi-square {:.2}",
        cal.rms_rel * 100.0,
        cal.raw_rms_rel * 100.0,
        cal.chi2_reduced
    ));
    for h in &cal.held_out {
        streams.say(&format!(
            "  {:.2} rpm held out (fitted at the other speeds): {:.3} % rms, {:.3} % uncalibrated",
            h.table_rad_s * 60.0 / std::f64::consts::TAU,
            h.rms_rel * 100.0,
            h.raw_rms_rel * 100.0
        ));
    }
    for l in &cal.limits {
        streams.say(&format!("  note: {l}"));
    }
}

/// The JSON record of a turntable fit (`units`: the readings' unit).
fn record(cal: &gyro::TurntableCalibration, rpm: &[f64], units: &str) -> serde_json::Value {
    serde_json::json!({
        "kind": "turntable",
        "model": "G = bias + matrix w; w in rad/s in the gyroscope's own frame (lower-triangular matrix^-1); correction w = matrix^-1 (G - bias)",
        "units": units,
        "speeds_rpm": rpm,
        "bias": cal.bias.as_slice(),
        "bias_std": cal.bias_std.as_slice(),
        "matrix": rows(&cal.matrix),
        "matrix_std": rows(&cal.matrix_std),
        "rms_rel": cal.rms_rel,
        "raw_rms_rel": cal.raw_rms_rel,
        "chi2_reduced": cal.chi2_reduced,
        "held_out": cal.held_out.iter().map(|h| serde_json::json!({
            "rpm": h.table_rad_s * 60.0 / std::f64::consts::TAU,
            "rms_rel": h.rms_rel,
            "raw_rms_rel": h.raw_rms_rel,
        })).collect::<Vec<_>>(),
        "segments": cal.segments.iter().map(|s| serde_json::json!({
            "t_start": s.interval.t_start,
            "t_end": s.interval.t_end,
            "table_rad_s": s.table_rad_s,
            "fitted_rad_s": s.fitted_rad_s,
        })).collect::<Vec<_>>(),
        "limits": cal.limits,
    })
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)]))
}
