//! The `apply` program's logic (see `examples/apply.rs`), in the library so that its
//! behaviour on bad input is tested.

use std::fmt::Write;

use accel_model::{STANDARD_GRAVITY, local_gravity};
use attitude::Attitude;
use clap::{Parser, ValueEnum};
use twelve_pos::io;

/// What `--outside-range` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutsideArg {
    /// Correct at the nearest end of the swept range.
    Hold,
    /// Refuse the input.
    Refuse,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Unit {
    /// Specific force in g.
    G,
    /// Specific force in m/s^2.
    Mps2,
}

/// Correct raw samples with a calibration (and a thermal calibration).
///
/// Correct raw accelerometer samples with a calibration JSON from `accel-cal`: the output
/// is the specific force f = K^-1 (A - b) in g (an upward axis reads +1 g) or m/s^2,
/// with roll and pitch in degrees. When the calibration has a gyroscope (`accel-cal log`
/// with gyroscope columns) and the log has gyroscope columns, their angular rate
/// w = K_g^-1 (G - b_g) is added as wx,wy,wz in rad/s, in the calibrated accelerometer's
/// frame.
#[derive(Debug, Parser)]
#[command(
    name = "apply",
    version,
    allow_negative_numbers = true,
    after_help = "Example: accel-cal apply --calibration imu0.json --input imu0.log --rate 100 --output f.csv"
)]
pub struct Args {
    /// Calibration JSON (without it, --thermal alone).
    ///
    /// Calibration JSON (at least "bias" and "matrix"). Without it, --thermal alone.
    #[arg(long, required_unless_present = "thermal")]
    pub calibration: Option<String>,
    /// Thermal calibration JSON from `accel-cal thermal`.
    ///
    /// Thermal calibration JSON (`accel-cal thermal`): the offset change at each
    /// sample's temperature is removed first (accelerometer, and the gyroscope when both
    /// have one). Without --calibration the output is the input's own columns, in its
    /// order and names, with the corrected readings in place.
    #[arg(long, value_name = "JSON")]
    pub thermal: Option<String>,
    /// The input's temperature column [default: the sweep's].
    ///
    /// The input's temperature column (degC) [default: the one the thermal calibration
    /// was fitted with].
    #[arg(long, value_name = "NAME", requires = "thermal")]
    pub temperature_column: Option<String>,
    /// Correct even when the result is far from 1 g.
    ///
    /// Correct even when the input's corrected readings are far from 1 g (a centrifuge, a
    /// free fall): without it a median |f| outside 0.5..2 g is refused as a unit mismatch.
    #[arg(long)]
    pub skip_scale_check: bool,
    /// Outside the sweep's temperatures: hold the end's correction, or refuse.
    ///
    /// A temperature outside the sweep's range: hold the correction at the range's end
    /// (PX4 and ArduPilot do; counted on stderr) or refuse.
    #[arg(long, value_enum, default_value = "hold", requires = "thermal")]
    pub outside_range: OutsideArg,
    /// Samples: static `position,ax,ay,az`, or a log.
    ///
    /// Samples: static `position,ax,ay,az`, or a log in any layout `accel-cal log` reads
    /// (`t,ax,ay,az`, metadata lines, extra columns, `;` or whitespace separators).
    #[arg(long)]
    pub input: String,
    /// Output unit.
    #[arg(long, value_enum, default_value = "g")]
    pub unit: Unit,
    /// Latitude for local gravity, deg [default: standard gravity].
    ///
    /// Latitude for local gravity, degrees in -90..=90 (north positive); default standard
    /// gravity 9.80665 m/s^2.
    #[arg(long, value_parser = crate::numbers::finite, allow_hyphen_values = true)]
    pub latitude_deg: Option<f64>,
    /// Ellipsoidal height for local gravity (m).
    #[arg(long, default_value_t = 0.0, value_parser = crate::numbers::height_m, allow_hyphen_values = true)]
    pub height_m: f64,
    /// Output CSV (default: standard output).
    #[arg(long)]
    pub output: Option<String>,
    /// How a log input is laid out.
    #[command(flatten)]
    pub layout: crate::log_args::LogArgs,
    /// The log's gyroscope columns, corrected with the calibration's gyroscope.
    #[command(flatten)]
    pub gyro: crate::log_args::GyroArgs,
}

/// Corrects the input described by `a`; the CSV goes to `--output` or to `stdout`.
///
/// # Errors
/// Every failure, as one error naming the file (and line and column where there is one).
pub fn run(a: &Args, stdout: &mut dyn std::io::Write) -> Result<(), Box<dyn std::error::Error>> {
    let inputs: Vec<&str> = [
        Some(a.input.as_str()),
        a.calibration.as_deref(),
        a.thermal.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    if let Some(out) = &a.output {
        crate::outputs::check(&[("--output", out)], &inputs, &[])?;
    }
    let thermal = match &a.thermal {
        Some(path) => Some(thermal_corrected(a, path)?),
        None => None,
    };
    let Some(calibration) = &a.calibration else {
        let Some(t) = thermal else {
            return Err("give --calibration, --thermal or both".into());
        };
        return emit(a, stdout, rewritten(a, &t)?);
    };
    let file = io::read_calibration_json(calibration)?;
    let model = file.model().map_err(|e| format!("{calibration}: {e}"))?;
    let g = match a.latitude_deg {
        Some(lat) if !(-90.0..=90.0).contains(&lat) => {
            return Err(
                format!("--latitude-deg {lat}: a latitude is within -90..=90 degrees").into(),
            );
        }
        Some(lat) => local_gravity(lat.to_radians(), a.height_m)?,
        None => STANDARD_GRAVITY,
    };
    let scale = match a.unit {
        Unit::G => 1.0,
        Unit::Mps2 => g,
    };
    let (first, keys, samples, rates) = match thermal {
        Some(t) => {
            let keys = t.sweep.t.iter().map(|v| v.to_string()).collect();
            let rates = thermal_rates(a, &file, calibration, t.gyro)?;
            ("t", keys, t.accel, rates)
        }
        None => {
            let (first, keys, samples) = read_samples(&a.input, &a.layout)?;
            let rates = rates(a, &file, calibration, first == "t", samples.len())?;
            (first, keys, samples, rates)
        }
    };
    if !a.skip_scale_check {
        check_scale(&model, &samples, &a.input, calibration, &file)?;
    }
    let gyro_header = if rates.is_some() { ",wx,wy,wz" } else { "" };
    let mut out = format!("{first},fx,fy,fz,roll_deg,pitch_deg{gyro_header}\n");
    for (i, (k, a_raw)) in keys.iter().zip(&samples).enumerate() {
        let f = model.correct(a_raw);
        let att = Attitude::from_specific_force(&f);
        let v = f * scale;
        write!(
            out,
            "{k},{:.6},{:.6},{:.6},{:.4},{:.4}",
            v.x,
            v.y,
            v.z,
            att.roll.to_degrees(),
            att.pitch.to_degrees()
        )?;
        if let Some((inverse, bias, g)) = &rates {
            let w = inverse * (g[i] - bias);
            write!(out, ",{:.7},{:.7},{:.7}", w.x, w.y, w.z)?;
        }
        out.push('\n');
    }
    emit(a, stdout, out)
}

/// Refuses a log whose corrected readings are not near 1 g: the calibration was made in
/// other units (counts against g: |f| = 16,384 g) or for another sensor. The median |f|
/// of up to 20,000 samples spread over the input must be within 0.5..2 g (a hand-held
/// or a vehicle's log reads about 1 g most of the time).
fn check_scale(
    model: &accel_model::ErrorModel,
    samples: &[nalgebra::Vector3<f64>],
    input: &str,
    calibration: &str,
    file: &twelve_pos::CalibrationFile,
) -> Result<(), Box<dyn std::error::Error>> {
    let step = samples.len().div_ceil(20_000).max(1);
    let mut norms: Vec<f64> = samples
        .iter()
        .step_by(step)
        .map(|s| model.correct(s).norm())
        .filter(|v| v.is_finite())
        .collect();
    if norms.is_empty() {
        return Ok(());
    }
    norms.sort_by(f64::total_cmp);
    let median = norms[norms.len() / 2];
    if !(0.5..=2.0).contains(&median) {
        let units = file
            .provenance
            .units
            .as_deref()
            .map_or(String::new(), |u| format!(" (its raw unit: {u})"));
        return Err(format!(
            "{input}: corrected with {calibration}{units}, the samples read {median:.4} g in the median, where a sensor at rest reads 1 g: the log and the calibration are in different units or from different sensors (--skip-scale-check to correct anyway)"
        )
        .into());
    }
    Ok(())
}

/// Writes the output to `--output` or `stdout`.
fn emit(
    a: &Args,
    stdout: &mut dyn std::io::Write,
    out: String,
) -> Result<(), Box<dyn std::error::Error>> {
    match &a.output {
        Some(path) => twelve_pos::io::write_file(path, out)?,
        None => {
            // A closed pipe (`apply ... | head`) is the reader's choice, not an error.
            if let Err(e) = stdout.write_all(out.as_bytes())
                && e.kind() != std::io::ErrorKind::BrokenPipe
            {
                return Err(e.into());
            }
        }
    }
    Ok(())
}

/// The input log with the thermal correction applied.
struct Thermal {
    sweep: crate::thermal_cli::Sweep,
    accel: Vec<nalgebra::Vector3<f64>>,
    /// The corrected gyroscope, when both the calibration and the log have one.
    gyro: Option<Vec<nalgebra::Vector3<f64>>>,
}

/// Reads the input with its temperature column and removes the offset change the
/// thermal calibration at `path` gives.
fn thermal_corrected(a: &Args, path: &str) -> Result<Thermal, Box<dyn std::error::Error>> {
    use twelve_pos::thermal::{OutsideRange, Sensor};
    let tf = crate::thermal_cli::read_file(path)?;
    let column = a
        .temperature_column
        .as_deref()
        .unwrap_or(tf.temperature_column.as_str());
    let sweep = crate::thermal_cli::read_sweep(&a.input, &a.layout, &a.gyro, Some(column))?;
    // Units: the input's gravity against the sweep's (a log in counts corrected with a
    // calibration in g would be silently wrong).
    let norm = (sweep.accel.iter().sum::<nalgebra::Vector3<f64>>()
        / sweep.accel.len().max(1) as f64)
        .norm();
    let ratio = norm / tf.accel_norm;
    if !(0.8..=1.25).contains(&ratio) {
        return Err(format!(
            "{}: the accelerometer reads |a| = {norm:.4} on average, the sweep of {path} {:.4} ({}): not the same units or sensor",
            a.input, tf.accel_norm, tf.accel_units
        )
        .into());
    }
    let outside = match a.outside_range {
        OutsideArg::Hold => OutsideRange::Clamp,
        OutsideArg::Refuse => OutsideRange::Refuse,
    };
    let cal = &tf.calibration;
    let mut accel = sweep.accel.clone();
    let seen = cal
        .correct_series(
            Sensor::Accelerometer,
            &sweep.t,
            &sweep.temp_c,
            &mut accel,
            outside,
        )
        .map_err(|e| {
            format!(
                "{}: {e} (--outside-range hold corrects it at the range's end)",
                a.input
            )
        })?;
    if seen.count > 0 {
        eprintln!(
            "warning: {}: {} samples ({:.1} %) at {:.2}..{:.2} degC are outside the sweep's {:.2}..{:.2} degC: corrected at the range's end, not extrapolated",
            a.input,
            seen.count,
            100.0 * seen.count as f64 / sweep.t.len() as f64,
            seen.lowest_c,
            seen.highest_c,
            cal.t_min_c,
            cal.t_max_c
        );
    }
    let gyro = match (&sweep.gyro, &cal.gyro) {
        (Some((g, unit)), Some(_)) => {
            let unit = unit.unwrap_or_default().name();
            if tf.gyro_units.as_deref().is_some_and(|u| u != unit) {
                return Err(format!(
                    "{}: the gyroscope is in {unit}, the thermal calibration's in {} (give --gyro-unit)",
                    a.input,
                    tf.gyro_units.as_deref().unwrap_or("?")
                )
                .into());
            }
            let mut g = g.clone();
            cal.correct_series(
                Sensor::Gyroscope,
                &sweep.t,
                &sweep.temp_c,
                &mut g,
                OutsideRange::Clamp,
            )?;
            Some(g)
        }
        _ => None,
    };
    Ok(Thermal { sweep, accel, gyro })
}

/// The input's own text with the corrected readings in place.
fn rewritten(a: &Args, t: &Thermal) -> Result<String, Box<dyn std::error::Error>> {
    let fmt = a.layout.format()?;
    let text = io::read_text(&a.input)?;
    let mut out = io::rewrite_log(&text, &a.input, &fmt, &t.accel)?;
    if let (Some(g), Some(gf)) = (&t.gyro, a.gyro.format(&fmt)?) {
        out = io::rewrite_log(&out, &a.input, &gf, g)?;
    }
    Ok(out)
}

/// The corrected gyroscope with the calibration's `K_g`, when both have one.
fn thermal_rates(
    a: &Args,
    file: &twelve_pos::CalibrationFile,
    calibration: &str,
    gyro: Option<Vec<nalgebra::Vector3<f64>>>,
) -> Result<Option<Rates>, Box<dyn std::error::Error>> {
    let (Some(record), Some(g)) = (&file.provenance.gyro, gyro) else {
        if a.gyro.gyro_columns.is_some() && file.provenance.gyro.is_none() {
            return Err(
                format!("--gyro-columns: {calibration} has no gyroscope calibration").into(),
            );
        }
        return Ok(None);
    };
    let (inverse, bias) = gyro_correction(record, calibration)?;
    Ok(Some((inverse, bias, g)))
}

/// The log's angular rates to correct: `K_g^-1`, `b_g` and the raw gyroscope samples, when
/// the calibration has a gyroscope and the log gyroscope columns; `None` otherwise.
///
/// # Errors
/// `--gyro-columns` named for static samples or for a calibration without a gyroscope, a
/// `--gyro-unit` other than the calibration's, a gyroscope record that cannot correct, and
/// the column errors of [`GyroArgs::read_rates`](crate::log_args::GyroArgs::read_rates).
fn rates(
    a: &Args,
    file: &twelve_pos::CalibrationFile,
    calibration: &str,
    is_log: bool,
    n: usize,
) -> Result<Option<Rates>, Box<dyn std::error::Error>> {
    let named = a.gyro.gyro_columns.is_some();
    let Some(record) = &file.provenance.gyro else {
        if named {
            return Err(format!("--gyro-columns: {calibration} has no gyroscope calibration (accel-cal log with gyroscope columns makes one)").into());
        }
        return Ok(None);
    };
    if !is_log {
        if named {
            return Err(format!(
                "--gyro-columns: {} holds static samples, not a log with gyroscope columns",
                a.input
            )
            .into());
        }
        return Ok(None);
    }
    let (inverse, bias) = gyro_correction(record, calibration)?;
    let Some((g, unit)) = a.gyro.read_rates(&a.layout, &a.input, n)? else {
        return Ok(None);
    };
    // The unit given, or the one the columns' names carry, must be the calibration's.
    if let Some(u) = unit
        && u.name() != record.units
    {
        let (source, hint) = match a.gyro.gyro_unit {
            Some(_) => (format!("--gyro-unit {}", u.name()), String::new()),
            None => (
                format!(
                    "{}: the gyroscope columns are named in {}",
                    a.input,
                    u.name()
                ),
                format!(" (--gyro-unit {} if the names are wrong)", record.units),
            ),
        };
        return Err(format!(
            "{source}, but the gyroscope of {calibration} was calibrated in {}; its matrix converts that unit{hint}",
            record.units
        )
        .into());
    }
    Ok(Some((inverse, bias, g)))
}

/// `K_g^-1` and `b_g` of the calibration's gyroscope record.
fn gyro_correction(
    record: &twelve_pos::gyro::GyroRecord,
    calibration: &str,
) -> Result<(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>), String> {
    let part = record
        .part()
        .map_err(|e| format!("{calibration}: gyro: {e}"))?;
    let inverse = part
        .matrix
        .try_inverse()
        .ok_or_else(|| format!("{calibration}: gyro: K_g is singular"))?;
    Ok((inverse, part.bias))
}

/// `K_g^-1`, `b_g` and the raw gyroscope samples.
type Rates = (
    nalgebra::Matrix3<f64>,
    nalgebra::Vector3<f64>,
    Vec<nalgebra::Vector3<f64>>,
);

/// The input's first column name, the key per sample and the samples: static files keep
/// their position numbers, logs their times (s).
type Samples = (&'static str, Vec<String>, Vec<nalgebra::Vector3<f64>>);

fn read_samples(
    path: &str,
    layout: &crate::log_args::LogArgs,
) -> Result<Samples, Box<dyn std::error::Error>> {
    if std::path::Path::new(path).is_dir() {
        return Err(format!("{path}: is a directory, expected a CSV file").into());
    }
    let text = io::read_text(path)?;
    let is_static = io::is_static_samples(&text);
    if !is_static {
        let log = io::parse_log(text.as_bytes(), path, &layout.format()?)?;
        let keys = log.t.iter().map(|t| t.to_string()).collect();
        return Ok(("t", keys, log.samples));
    }
    let mut keys = Vec::new();
    let mut all = Vec::new();
    for (p, s) in io::parse_static_by_number(text.as_bytes(), path)? {
        keys.extend(std::iter::repeat_n(p.to_string(), s.len()));
        all.extend(s);
    }
    Ok(("position", keys, all))
}
