//! `accel-cal thermal SWEEP`: each axis's offset change against temperature from a still
//! recording through a temperature sweep ([`twelve_pos::thermal`]), its JSON, the
//! autopilots' parameters and the report; and the correction `apply --thermal` makes.

use twelve_pos::io;
use twelve_pos::nalgebra::Vector3;
use twelve_pos::thermal::{self, AxisFit, Lag, SweepSettings, ThermalCalibration};

use crate::calibrate::{Args, Streams};
use crate::log_args::{GyroArgs, LogArgs};

/// The thermal calibration file (`accel-cal thermal ... --output F`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ThermalFile {
    /// Always `thermal`.
    pub kind: String,
    /// This layout's version (1).
    pub format_version: u32,
    /// The sweep it was fitted from.
    pub source: String,
    /// The temperature column, as the header names it.
    pub temperature_column: String,
    /// The accelerometer columns.
    pub accel_columns: [String; 3],
    /// The accelerometer's unit (given with --units, else `g` or `m/s^2` from the
    /// reading's magnitude, else `sensor units`).
    pub accel_units: String,
    /// The mean |reading| of the sweep (sensor units): a log in other units is refused.
    pub accel_norm: f64,
    /// The gyroscope columns, when fitted.
    pub gyro_columns: Option<[String; 3]>,
    /// The gyroscope's unit (`rad/s`, `deg/s`, `counts`).
    pub gyro_units: Option<String>,
    /// Counts per deg/s of a gyroscope in counts, when given.
    pub gyro_counts_per_dps: Option<f64>,
    /// The fit.
    pub calibration: ThermalCalibration,
}

/// This layout's version.
const FORMAT_VERSION: u32 = 1;

/// A log's samples with their temperatures: what both the fit and the correction read.
pub struct Sweep {
    /// Times, s.
    pub t: Vec<f64>,
    /// Sensed temperatures, degC.
    pub temp_c: Vec<f64>,
    /// The temperature column's name.
    pub temperature_column: String,
    /// Accelerometer readings and their columns.
    pub accel: Vec<Vector3<f64>>,
    /// How the log was read.
    pub layout: io::LogLayout,
    /// Gyroscope readings and their unit, when the log has gyroscope columns.
    pub gyro: Option<crate::log_args::GyroRates>,
    /// The gyroscope columns' names.
    pub gyro_columns: Option<[String; 3]>,
}

/// Reads the log at `path` with its temperature column (`--temperature-column`, else one
/// named like a temperature) and its gyroscope columns when there are.
///
/// # Errors
/// The reader's errors, with the file, line and column.
pub fn read_sweep(
    path: &str,
    layout: &LogArgs,
    gyro: &GyroArgs,
    temperature_column: Option<&str>,
) -> Result<Sweep, Box<dyn std::error::Error>> {
    let fmt = layout.format()?;
    let (log, described) = io::read_log_with_layout(path, &fmt)?;
    let text = io::read_text(path)?;
    let (temp_c, name) = io::read_log_column(&text, path, &fmt, temperature_column)
        .map_err(|e| format!("{e} (name it with --temperature-column)"))?;
    if temp_c.len() != log.t.len() {
        return Err(format!(
            "{path}: {} temperatures for {} samples (a log whose index rows are out of order: sort it first)",
            temp_c.len(),
            log.t.len()
        )
        .into());
    }
    let rates = gyro.read_rates(layout, path, log.t.len())?;
    let gyro_columns = match (&rates, gyro.format(&fmt)?) {
        (Some(_), Some(f)) => io::read_log_with_layout(path, &f)
            .ok()
            .map(|(_, l)| l.columns),
        _ => None,
    };
    Ok(Sweep {
        t: log.t,
        temp_c,
        temperature_column: name,
        accel: log.samples,
        layout: described,
        gyro: rates,
        gyro_columns,
    })
}

/// The accelerometer's unit: the one given, else `g` or `m/s^2` when the mean reading's
/// norm is near 1 or near 9.8, else `sensor units`.
fn accel_units(given: Option<&str>, norm: f64) -> String {
    if let Some(u) = given {
        return u.to_string();
    }
    if (0.8..1.2).contains(&norm) {
        "g".into()
    } else if (7.8..11.8).contains(&norm) {
        "m/s^2".into()
    } else {
        "sensor units".into()
    }
}

/// m/s^2 per unit for the names of g and m/s^2; `None` for anything else.
fn to_mps2(units: &str, gravity: f64) -> Option<f64> {
    let key: String = units
        .to_ascii_lowercase()
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect();
    match key.as_str() {
        "g" => Some(gravity),
        "m/s^2" | "m/s2" | "mps2" | "m/s/s" | "ms^-2" | "ms-2" => Some(1.0),
        _ => None,
    }
}

/// The mean |a| of the readings.
fn mean_norm(a: &[Vector3<f64>]) -> f64 {
    (a.iter().sum::<Vector3<f64>>() / a.len().max(1) as f64).norm()
}

/// What one axis's fit says, on one line.
fn describe(letter: &str, f: &AxisFit) -> String {
    let order = [
        "no change",
        "linear",
        "quadratic",
        "cubic",
        "quartic",
        "quintic",
    ]
    .get(f.coefficients.len())
    .copied()
    .unwrap_or("polynomial");
    let model = match f.lag {
        None => order.to_string(),
        Some(Lag::Rate { tau_s, coefficient }) => {
            format!("{order} + rate {coefficient:+.2e}/(degC/s) over {tau_s:.0} s")
        }
        Some(Lag::Delay { tau_s }) => format!("{order} of T lagged {tau_s:.0} s"),
        Some(l) => format!("{order} + a lag of {:.0} s", l.tau_s()),
    };
    format!(
        "  {letter}: {model:<40} held-out rms {:.2e} (PX4 cubic {:.2e}, none {:.2e}); hysteresis {}; sd {:.1e}",
        f.held_out_rms,
        f.held_out_rms_cubic,
        f.held_out_rms_none,
        f.hysteresis
            .map_or_else(|| "-".to_string(), |h| format!("{h:.2e}")),
        f.correction_sd
    )
}

/// Fits the sweep at `path`, prints what it found and writes `--output`, `--export`
/// (px4, ardupilot, c-header) and `--report`.
///
/// # Errors
/// Unreadable logs, refused sweeps, exports the units cannot give.
pub fn fit(args: &Args, path: &str, streams: &Streams) -> Result<(), Box<dyn std::error::Error>> {
    let targets = targets(args, path)?;
    let sweep = read_sweep(
        path,
        &args.layout,
        &args.gyro,
        args.sweep.temperature_column.as_deref(),
    )?;
    let unit = sweep.gyro.as_ref().map(|(_, u)| u.unwrap_or_default());
    let per_rad_s = match unit {
        Some(u) => u
            .per_rad_s()
            .or(args.gyro.gyro_counts_per_dps.map(f64::to_degrees)),
        None => None,
    };
    if unit.is_some() && per_rad_s.is_none() {
        streams.warn("warning: a gyroscope in counts without --gyro-counts-per-dps: the turn check is off and no PX4 or ArduPilot gyroscope parameters are written");
    }
    let gyro = sweep
        .gyro
        .as_ref()
        .map(|(g, _)| (g.as_slice(), per_rad_s.unwrap_or(f64::INFINITY)));
    let mut settings = SweepSettings::default();
    if let Some(c) = args.sweep.reference_temp_c {
        settings = settings.with_reference_c(c)?;
    }
    let cal = thermal::fit_sweep(&sweep.t, &sweep.temp_c, &sweep.accel, gyro, settings)
        .map_err(|e| format!("{path}: {e}"))?;
    let norm = mean_norm(&sweep.accel);
    let file = ThermalFile {
        kind: "thermal".into(),
        format_version: FORMAT_VERSION,
        source: path.to_string(),
        temperature_column: sweep.temperature_column.clone(),
        accel_columns: sweep.layout.columns.clone(),
        accel_units: accel_units(args.solve.units.as_deref(), norm),
        accel_norm: norm,
        gyro_columns: sweep.gyro_columns.clone(),
        gyro_units: unit.map(|u| u.name().to_string()),
        gyro_counts_per_dps: args.gyro.gyro_counts_per_dps,
        calibration: cal,
    };
    report_lines(&file, &sweep, streams);
    write(args, &file, &sweep, &targets, streams)
}

/// The `--export` targets of a thermal fit, and every output checked before any work.
fn targets(args: &Args, path: &str) -> Result<Vec<(String, String)>, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for spec in &args.out.export {
        let (name, file) = spec
            .split_once('=')
            .filter(|(_, f)| !f.is_empty())
            .ok_or_else(|| {
                format!("--export '{spec}': expected FORMAT=PATH, e.g. px4=thermal.params")
            })?;
        let name = name.to_ascii_lowercase();
        if !["px4", "ardupilot", "c-header"].contains(&name.as_str()) {
            return Err(format!(
                "--export {name}: a thermal calibration exports px4, ardupilot or c-header"
            )
            .into());
        }
        out.push((name, file.to_string()));
    }
    let mut outs: Vec<(&str, &str)> = out.iter().map(|(_, f)| ("--export", f.as_str())).collect();
    if let Some(o) = &args.out.output {
        outs.push(("--output", o));
    }
    if let Some(r) = &args.report {
        outs.push(("--report", r));
    }
    crate::outputs::check(&outs, &[path], &["--output"])?;
    Ok(out)
}

/// The sweep and each axis's fit, on the report stream.
fn report_lines(file: &ThermalFile, sweep: &Sweep, streams: &Streams) {
    let cal = &file.calibration;
    streams.say(&format!(
        "{}: {} samples; read: {}; temperature: {}",
        file.source,
        sweep.t.len(),
        sweep.layout,
        file.temperature_column
    ));
    let legs: Vec<String> = cal
        .legs
        .iter()
        .map(|l| {
            format!(
                "{} {:.1}->{:.1}",
                if l.heating { "heating" } else { "cooling" },
                l.from_c,
                l.to_c
            )
        })
        .collect();
    streams.say(&format!(
        "  swept {:.2}..{:.2} degC, reference {:.2} degC; {} legs: {}",
        cal.t_min_c,
        cal.t_max_c,
        cal.reference_c,
        cal.legs.len(),
        legs.join(", ")
    ));
    let sensors = [
        (
            "accelerometer",
            Some(&cal.accel),
            Some(file.accel_units.as_str()),
        ),
        ("gyroscope", cal.gyro.as_ref(), file.gyro_units.as_deref()),
    ];
    for (name, fits, units) in sensors {
        let Some(fits) = fits else { continue };
        streams.say(&format!(
            "{name} ({}): change from the reading at the reference; held-out over ten-minute chunks",
            units.unwrap_or("sensor units")
        ));
        for (f, letter) in fits.iter().zip(["x", "y", "z"]) {
            streams.say(&describe(letter, f));
        }
    }
    if cal
        .accel
        .iter()
        .chain(cal.gyro.iter().flatten())
        .any(|f| f.lag.is_some())
    {
        streams.say("  the PX4, ArduPilot and C exports hold each axis's polynomial without lag (the firmware has none); apply --thermal uses the lag");
    }
}

/// Writes the JSON, the exports and the report.
fn write(
    args: &Args,
    file: &ThermalFile,
    sweep: &Sweep,
    targets: &[(String, String)],
    streams: &Streams,
) -> Result<(), Box<dyn std::error::Error>> {
    let cal = &file.calibration;
    let gravity = args.out.gravity.unwrap_or(accel_model::STANDARD_GRAVITY);
    // Build every output first: one that cannot be made leaves none written.
    let mut texts: Vec<(String, String)> = Vec::new();
    for (name, path) in targets {
        let text = match name.as_str() {
            "c-header" => thermal::firmware::c_header(
                cal,
                &file.accel_units,
                file.gyro_units.as_deref().unwrap_or(""),
            ),
            _ => {
                let units = firmware_units(file, gravity, name)?;
                if name == "px4" {
                    thermal::firmware::px4(cal, &units)
                } else {
                    thermal::firmware::ardupilot(cal, &units)?
                }
            }
        };
        texts.push((path.clone(), text));
    }
    if let Some(r) = &args.report {
        texts.push((r.clone(), report_svg(file, sweep)?));
    }
    let json = serde_json::to_string_pretty(file)? + "\n";
    match args.out.output.as_deref() {
        Some("-") => streams.write_text(&json)?,
        Some(path) => io::write_file(path, &json)?,
        None => {}
    }
    for (path, text) in texts {
        io::write_file(&path, text)?;
        streams.say(&format!("wrote {path}"));
    }
    Ok(())
}

/// The unit conversions an autopilot export needs, or why they cannot be given.
fn firmware_units(
    file: &ThermalFile,
    gravity: f64,
    format: &str,
) -> Result<thermal::firmware::Units, thermal::ThermalError> {
    let name: &'static str = if format == "px4" { "px4" } else { "ardupilot" };
    let accel_to_mps2 =
        to_mps2(&file.accel_units, gravity).ok_or_else(|| thermal::ThermalError::Units {
            format: name,
            sensor: "accelerometer",
            units: file.accel_units.clone(),
            needed: "m/s^2 (or g, converted)",
            advice: ": give --units g or --units m/s^2 if that is what the columns hold",
        })?;
    let gyro_to_rad_s = match file.gyro_units.as_deref() {
        Some("rad/s") => Some(1.0),
        Some("deg/s") => Some(std::f64::consts::PI / 180.0),
        Some(_) => file
            .gyro_counts_per_dps
            .map(|c| std::f64::consts::PI / 180.0 / c),
        None => None,
    };
    Ok(thermal::firmware::Units {
        accel_to_mps2,
        gyro_to_rad_s,
    })
}

/// The report's SVG.
fn report_svg(file: &ThermalFile, sweep: &Sweep) -> Result<String, Box<dyn std::error::Error>> {
    use thermal::plot::{Panel, render_svg};
    let mut panels = vec![Panel {
        name: "accelerometer",
        units: &file.accel_units,
        readings: &sweep.accel,
        fits: &file.calibration.accel,
    }];
    if let (Some((g, _)), Some(fits)) = (&sweep.gyro, &file.calibration.gyro) {
        panels.push(Panel {
            name: "gyroscope",
            units: file.gyro_units.as_deref().unwrap_or("rad/s"),
            readings: g,
            fits,
        });
    }
    Ok(render_svg(
        &file.calibration,
        &sweep.t,
        &sweep.temp_c,
        &panels,
        crate::title_name(&file.source),
    )?)
}

/// Reads a thermal calibration file.
///
/// # Errors
/// An unreadable file, one that is not a thermal calibration, or a newer layout.
pub fn read_file(path: &str) -> Result<ThermalFile, Box<dyn std::error::Error>> {
    let text = io::read_json_text(path)?;
    let file: ThermalFile = serde_json::from_str(&text).map_err(|e| {
        format!("{path}: not a thermal calibration (accel-cal thermal writes one): {e}")
    })?;
    if file.kind != "thermal" {
        return Err(format!("{path}: kind '{}', expected 'thermal'", file.kind).into());
    }
    if file.format_version > FORMAT_VERSION {
        return Err(format!(
            "{path}: format_version {} is newer than this program reads ({FORMAT_VERSION})",
            file.format_version
        )
        .into());
    }
    Ok(file)
}
