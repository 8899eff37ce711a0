//! The `apply` program's logic (see `examples/apply.rs`), in the library so that its
//! behaviour on bad input is tested.

use std::fmt::Write;

use accel_model::{STANDARD_GRAVITY, local_gravity};
use attitude::Attitude;
use clap::{Parser, ValueEnum};
use twelve_pos::io;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Unit {
    /// Specific force in g.
    G,
    /// Specific force in m/s^2.
    Mps2,
}

/// Correct raw accelerometer samples with a calibration JSON from `calibrate`: the output
/// is the specific force f = K^-1 (A - b) in g (an upward axis reads +1 g) or m/s^2,
/// with roll and pitch in degrees. When the calibration has a gyroscope (`calibrate --log`
/// with gyroscope columns) and the log has gyroscope columns, their angular rate
/// w = K_g^-1 (G - b_g) is added as wx,wy,wz in rad/s, in the calibrated accelerometer's
/// frame.
#[derive(Debug, Parser)]
#[command(name = "apply", version, allow_negative_numbers = true)]
pub struct Args {
    /// Calibration JSON (at least "bias" and "matrix").
    #[arg(long)]
    pub calibration: String,
    /// Samples: static `position,ax,ay,az`, or a log in any layout `calibrate --log` reads
    /// (`t,ax,ay,az`, metadata lines, extra columns, `;` or whitespace separators).
    #[arg(long)]
    pub input: String,
    /// Output unit.
    #[arg(long, value_enum, default_value = "g")]
    pub unit: Unit,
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
    if let Some(out) = &a.output {
        crate::outputs::check(&[("--output", out)], &[&a.input, &a.calibration], &[])?;
    }
    let file = io::read_calibration_json(&a.calibration)?;
    let model = file
        .model()
        .map_err(|e| format!("{}: {e}", a.calibration))?;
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
    let (first, keys, samples) = read_samples(&a.input, &a.layout)?;
    let rates = rates(a, &file, first == "t", samples.len())?;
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
    is_log: bool,
    n: usize,
) -> Result<Option<Rates>, Box<dyn std::error::Error>> {
    let named = a.gyro.gyro_columns.is_some();
    let Some(record) = &file.provenance.gyro else {
        if named {
            return Err(format!("--gyro-columns: {} has no gyroscope calibration (calibrate --log with gyroscope columns makes one)", a.calibration).into());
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
    let part = record
        .part()
        .map_err(|e| format!("{}: gyro: {e}", a.calibration))?;
    let Some(inverse) = part.matrix.try_inverse() else {
        return Err(format!("{}: gyro: K_g is singular", a.calibration).into());
    };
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
            "{source}, but the gyroscope of {} was calibrated in {}; its matrix converts that unit{hint}",
            a.calibration, record.units
        )
        .into());
    }
    Ok(Some((inverse, part.bias, g)))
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
