//! `accel-cal log` with gyroscope columns: the gyroscope calibrated from the same log
//! after the accelerometer ([`twelve_pos::gyro`]), printed and put in the JSON as `gyro`.

use nalgebra::Vector3;
use twelve_pos::{Calibration, detect::StillInterval, gyro};

use crate::calibrate::{Args, Streams};

/// The gyroscope's unit: its nominal scale, sensor units per rad/s (the fit's start).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum GyroUnit {
    /// rad/s.
    #[default]
    #[value(name = "rad/s")]
    RadS,
    /// deg/s.
    #[value(name = "deg/s")]
    DegS,
    /// Raw counts: the sensitivity from --gyro-counts-per-dps, else from the moves
    /// (snapped to the usual full-scale steps, 131 / 65.5 / 32.8 / 16.4 per deg/s ...).
    Counts,
}

impl GyroUnit {
    /// Raw units per rad/s (1 for rad/s, 180/pi for deg/s); `None` for counts, whose
    /// sensitivity is the sensor's.
    pub fn per_rad_s(self) -> Option<f64> {
        match self {
            GyroUnit::RadS => Some(1.0),
            GyroUnit::DegS => Some(180.0 / std::f64::consts::PI),
            GyroUnit::Counts => None,
        }
    }

    /// The unit's name, as the JSON records it (`"rad/s"`, `"deg/s"`, `"counts"`).
    pub fn name(self) -> &'static str {
        match self {
            GyroUnit::RadS => "rad/s",
            GyroUnit::DegS => "deg/s",
            GyroUnit::Counts => "counts",
        }
    }
}

/// Counts per deg/s to rad/s.
const PER_DPS: f64 = 180.0 / std::f64::consts::PI;

/// Calibrates the gyroscope of the log at `path` when it has gyroscope columns; prints
/// the result and returns the file's `gyro` record.
///
/// # Errors
/// None of its own: gyroscope columns that cannot be read (or whose sample count differs
/// from the accelerometer's) and a gyroscope fit that fails are reported as warnings and
/// leave the accelerometer's calibration standing (`None`).
pub fn calibrate(
    args: &Args,
    path: &str,
    t: &[f64],
    intervals: &[StillInterval],
    cal: &Calibration,
    streams: &Streams,
) -> Result<Option<gyro::GyroRecord>, Box<dyn std::error::Error>> {
    // Gyroscope columns that cannot be read (a bad cell, a wrong column) do not cost the
    // accelerometer's calibration: said, and the gyroscope left out.
    let (rates, unit) = match args.gyro.read_rates(&args.layout, path, t.len()) {
        Ok(Some(read)) => read,
        Ok(None) => return Ok(None),
        Err(e) => {
            streams.warn(&format!(
                "warning: {e}; gyroscope not calibrated, the accelerometer's calibration stands"
            ));
            return Ok(None);
        }
    };
    Ok(from_rates(
        path,
        t,
        (
            &rates,
            unit.unwrap_or_default(),
            args.gyro.gyro_counts_per_dps,
        ),
        intervals,
        cal,
        streams,
    ))
}

/// The raw units per rad/s to calibrate with: the unit's, the sensitivity given for
/// counts, or the one the moves show (printed); `None`, with a warning, when the moves
/// cannot give one.
fn nominal_scale(
    path: &str,
    t: &[f64],
    (rates, unit, given): (&[Vector3<f64>], GyroUnit, Option<f64>),
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
    streams: &Streams,
) -> Option<f64> {
    if let Some(s) = unit.per_rad_s() {
        return Some(s);
    }
    if let Some(c) = given {
        return Some(c * PER_DPS);
    }
    match gyro::sensitivity(t, rates, intervals, correct) {
        Ok(s) => {
            streams.say(&format!(
                "gyroscope sensitivity: {:.3} counts per deg/s from the moves{}",
                s.fitted_counts_per_dps,
                match (s.step_counts_per_dps, s.full_scale_dps()) {
                    (Some(step), Some(fs)) => format!(
                        "; calibrated from the +-{fs:.0} deg/s range's {step} (--gyro-counts-per-dps to give another)"
                    ),
                    _ => format!(
                        "; no usual full-scale step within {:.0} %, so that value is the start (--gyro-counts-per-dps to give the datasheet's)",
                        gyro::SNAP_TOLERANCE * 100.0
                    ),
                }
            ));
            Some(s.counts_per_rad_s())
        }
        Err(e) => {
            streams.warn(&format!(
                "warning: {path}: gyroscope not calibrated: its sensitivity in counts: {e} (--gyro-counts-per-dps X gives it)"
            ));
            None
        }
    }
}

/// When a gyroscope declared in rad/s or deg/s fails, whether its moves fit counts: the
/// advice to add to the failure.
fn unit_hint(
    t: &[f64],
    (rates, unit): (&[Vector3<f64>], GyroUnit),
    intervals: &[StillInterval],
    correct: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) -> String {
    let Some(declared) = unit.per_rad_s() else {
        return String::new();
    };
    match gyro::sensitivity(t, rates, intervals, correct) {
        Ok(s) if (s.counts_per_rad_s() / declared - 1.0).abs() > gyro::MAX_SCALE_OFF => format!(
            "; the moves fit {:.2} raw units per deg/s ({:.3}x the declared {}): {}",
            s.fitted_counts_per_dps,
            s.counts_per_rad_s() / declared,
            unit.name(),
            match (s.step_counts_per_dps, s.full_scale_dps()) {
                (Some(step), Some(fs)) => format!(
                    "raw counts of a +-{fs:.0} deg/s range ({step} per deg/s)? Give --gyro-unit counts"
                ),
                _ => "check the unit (--gyro-unit) and the time base".into(),
            }
        ),
        _ => String::new(),
    }
}

/// [`calibrate`] on rates already read in `unit` (`rates[k]` at time `t[k]`;
/// `intervals` index both): `None`, with a warning, when the gyroscope fit fails.
pub fn from_rates(
    path: &str,
    t: &[f64],
    (rates, unit, given): (&[Vector3<f64>], GyroUnit, Option<f64>),
    intervals: &[StillInterval],
    cal: &Calibration,
    streams: &Streams,
) -> Option<gyro::GyroRecord> {
    let correct = |a: &Vector3<f64>| cal.model.correct(a);
    let scale = nominal_scale(path, t, (rates, unit, given), intervals, correct, streams)?;
    let fitted = gyro::calibrate(t, rates, intervals, correct, scale).map(|g| {
        let held = gyro::cross_validate(t, rates, intervals, correct, scale, 5)
            .ok()
            .map(|h| h.rms_deg);
        (g, held)
    });
    let (g, held) = match fitted {
        Ok(x) => x,
        Err(e) => {
            let hint = match e {
                twelve_pos::Error::Solve(
                    twelve_pos::SolveError::Implausible { .. }
                    | twelve_pos::SolveError::SolverFailed { .. },
                ) => unit_hint(t, (rates, unit), intervals, correct),
                _ => String::new(),
            };
            streams.warn(&format!(
                "warning: {path}: gyroscope not calibrated: {e}{hint} (--no-gyro skips the gyroscope columns)"
            ));
            return None;
        }
    };
    // The accelerometer's own uncertainty, added in quadrature (on the real MPU-9150
    // sessions 0.04-0.09 per mille against the fit's 0.55-0.80: small, but carried).
    let from_accel = gyro::accel_contribution(t, rates, intervals, cal, scale, &g)
        .ok()
        .flatten();
    let mut g = g;
    if let Some(a) = &from_accel {
        g.matrix_std = g.matrix_std.zip_map(a, |f, a| f.hypot(a));
    }
    print(&g, held, unit, streams);
    Some(gyro::GyroRecord::new(
        &g,
        unit.name(),
        held,
        from_accel.as_ref(),
    ))
}

/// The gyroscope's part of the printed result: bias, `K_g`, the moves' residuals, the
/// decomposition, and a warning per weak scale factor.
fn print(g: &gyro::GyroCalibration, held: Option<f64>, unit: GyroUnit, streams: &Streams) {
    let before = g.nominal_rms_deg;
    streams.say(&format!(
        "gyroscope ({} moves; G = b_g + K_g w, G in {}, w in rad/s in the calibrated accelerometer frame):",
        g.moves.len(),
        unit.name()
    ));
    streams.say(&format!(
        "  bias b_g: {:+.6} {:+.6} {:+.6} +- {:.1e} {:.1e} {:.1e} {} (the Earth's rate is {:.1e} rad/s)",
        g.bias.x,
        g.bias.y,
        g.bias.z,
        g.bias_std.x,
        g.bias_std.y,
        g.bias_std.z,
        unit.name(),
        gyro::EARTH_RATE
    ));
    streams.say(&format!(
        "  matrix K_g ({} per rad/s), row i = axis i:",
        unit.name()
    ));
    for r in 0..3 {
        streams.say(&format!(
            "    [{:+.6} +- {:.1e}, {:+.6} +- {:.1e}, {:+.6} +- {:.1e}]",
            g.matrix[(r, 0)],
            g.matrix_std[(r, 0)],
            g.matrix[(r, 1)],
            g.matrix_std[(r, 1)],
            g.matrix[(r, 2)],
            g.matrix_std[(r, 2)]
        ));
    }
    streams.say(&format!(
        "  ridge toward the nominal K_g: {} (chosen by 5-fold cross-validation over the moves from {:?}; 0 is the plain fit)",
        g.ridge,
        gyro::RIDGES
    ));
    streams.say(&format!(
        "  gravity carried over each move: rms {before:.3} deg with the nominal scale, {:.3} deg fitted{}",
        g.rms_deg,
        held.map_or(String::new(), |h| format!(", {h:.3} deg held out (5 folds of moves)"))
    ));
    for t in &g.turns {
        streams.say(&format!(
            "  full turn about {} from pose {}: {:+.2} deg with the nominal scale, {:+.2} deg fitted, taken as {:+.0} +- {:.1} deg",
            ["x", "y", "z"][t.axis.min(2)],
            t.from + 1,
            t.nominal_deg,
            t.fitted_deg,
            t.known_deg,
            t.sd_deg
        ));
    }
    let (d, e) = (g.decompose(), &g.decomposition_std);
    let terms = |v: &Vector3<f64>, s: &Vector3<f64>, digits: usize| -> String {
        format!(
            "{:+.digits$} {:+.digits$} {:+.digits$} (sd {:.1e} {:.1e} {:.1e})",
            v.x, v.y, v.z, s.x, s.y, s.z
        )
    };
    streams.say(&format!(
        "  K_g = S T R: scale {} {} per rad/s, non-orthogonality {}, rotation from the accelerometer frame {} deg",
        terms(&d.scale, &e.scale, 6),
        unit.name(),
        terms(&d.non_orthogonality, &e.non_orthogonality, 5),
        terms(&d.rotation_deg, &e.rotation_deg, 3)
    ));
    for w in &g.weak {
        streams.warn(&format!("warning: gyroscope {w}"));
    }
}
