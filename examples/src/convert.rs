//! The `convert` program's logic and the `--export FORMAT=PATH` option shared with
//! `calibrate`: this workspace's calibration JSON to and from the formats of
//! [`twelve_pos::interop`].

use clap::Parser;
use twelve_pos::{
    CalibrationFile,
    interop::{self, Format},
    io,
};

/// `FORMAT=PATH` as given on the command line; `json` is this workspace's JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// `None` for this workspace's JSON.
    pub format: Option<Format>,
    /// Output or input path (`-` for standard output when writing).
    pub path: String,
}

/// Parses `FORMAT=PATH` (`imu-tk=imu.calib`, `json=result.json`).
///
/// # Errors
/// A message naming the formats when FORMAT is unknown or `=PATH` is missing.
pub fn parse_target(spec: &str) -> Result<Target, String> {
    let (name, path) = spec
        .split_once('=')
        .ok_or_else(|| format!("'{spec}': expected FORMAT=PATH, e.g. ardupilot=accel.param"))?;
    if path.is_empty() {
        return Err(format!("'{spec}': the path after '=' is empty"));
    }
    let format = if name.eq_ignore_ascii_case("json") {
        None
    } else {
        Some(Format::from_name(name).map_err(|e| format!("{e}, json"))?)
    };
    Ok(Target {
        format,
        path: path.to_string(),
    })
}

/// One output made in memory: where it goes, its text, and the warning for what its
/// format could not hold.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The path (`-` for standard output).
    pub path: String,
    /// The file's text.
    pub text: String,
    /// What the format lost, as a warning line.
    pub warning: Option<String>,
}

/// `file`'s model in `target`'s format, in memory. `gravity` overrides the format's
/// default (m/s^2 per g).
///
/// # Errors
/// Conversion errors, naming the path.
pub fn render_target(
    file: &CalibrationFile,
    target: &Target,
    gravity: Option<f64>,
) -> Result<Rendered, Box<dyn std::error::Error>> {
    let Some(format) = target.format else {
        let mut text = Vec::new();
        io::write_calibration(&mut text, &target.path, file)?;
        return Ok(Rendered {
            path: target.path.clone(),
            text: String::from_utf8(text)?,
            warning: None,
        });
    };
    let model = file.model()?;
    let units = file.provenance.units.as_deref().unwrap_or("sensor units");
    let g = gravity.unwrap_or(format.default_gravity());
    // The gyroscope of `accel-cal log` with gyroscope columns, when the file has one.
    let gyro = match &file.provenance.gyro {
        Some(r) => Some(r.part().map_err(|e| format!("gyro: {e}"))?),
        None => None,
    };
    let out = interop::export_with_gyro(&model, gyro.as_ref(), format, g, units)
        .map_err(|e| format!("{}={}: {e}", format.name(), target.path))?;
    Ok(Rendered {
        path: target.path.clone(),
        text: out.text,
        warning: out
            .lost
            .map(|l| format!("warning: {} ({}): {}", target.path, format.name(), l.what)),
    })
}

/// Writes outputs made in memory, in order (`-` to standard output), calling `wrote`
/// after each. All of them were made before the first is written, so a format that
/// cannot hold the calibration leaves nothing written; a write that fails anyway says
/// which files were written and which were not.
///
/// # Errors
/// The failing write, with the files written before it and those left unwritten.
pub fn write_rendered(
    all: &[Rendered],
    mut wrote: impl FnMut(&Rendered),
) -> Result<(), Box<dyn std::error::Error>> {
    for (k, r) in all.iter().enumerate() {
        let result: Result<(), Box<dyn std::error::Error>> = if r.path == "-" {
            use std::io::Write as _;
            std::io::stdout()
                .write_all(r.text.as_bytes())
                .map_err(|e| format!("standard output: {e}").into())
        } else {
            twelve_pos::io::write_file(&r.path, &r.text).map_err(Into::into)
        };
        if let Err(e) = result {
            let done: Vec<&str> = all[..k].iter().map(|r| r.path.as_str()).collect();
            // The failing file is not written either: every write is atomic.
            let left: Vec<&str> = all[k..].iter().map(|r| r.path.as_str()).collect();
            return Err(format!(
                "{e} (written: {}; not written: {})",
                if done.is_empty() {
                    "none".into()
                } else {
                    done.join(", ")
                },
                left.join(", ")
            )
            .into());
        }
        wrote(r);
    }
    Ok(())
}

/// Reads a calibration from `source` in its format.
///
/// # Errors
/// Reader and conversion errors, naming the path (and line and column where there is one).
pub fn read_target(
    source: &Target,
    gravity: Option<f64>,
) -> Result<CalibrationFile, Box<dyn std::error::Error>> {
    let Some(format) = source.format else {
        let file = io::read_calibration_json(&source.path)?;
        // Checked here, where the file is known, rather than when it is written out.
        file.model().map_err(|e| format!("{}: {e}", source.path))?;
        return Ok(file);
    };
    // Another tool's file, a JSON or a short text: read whole, however long its lines.
    let text = io::read_json_text(&source.path)?;
    let g = gravity.unwrap_or(format.default_gravity());
    let model = interop::import(&text, &source.path, format, g)?;
    let mut file = twelve_pos::Calibration::bare(model, "imported").to_file();
    file.model().map_err(|e| format!("{}: {e}", source.path))?;
    file.provenance.imported_from = Some(format!("{} {}", format.name(), source.path));
    Ok(file)
}

/// Convert a calibration to or from other tools' formats.
///
/// Convert a calibration between this workspace's JSON and other tools' formats:
/// imu-tk (imu_tk CalibratedTriad text), imu-tk-gyro (the gyroscope's, write only), imucal
/// (Ferraris JSON), ardupilot (INS_ACC* parameters), px4 (CAL_ACC0_* parameters), c-header
/// and rust (firmware, write only).
/// What a diagonal-only format cannot hold is stated on stderr, never dropped silently.
#[derive(Debug, Parser)]
#[command(
    name = "convert",
    version,
    allow_negative_numbers = true,
    after_help = "Example: accel-cal convert --from imucal=cal.json --to px4=cal.params"
)]
pub struct Args {
    /// Input as FORMAT=PATH (json, imu-tk, imucal, ardupilot, px4).
    #[arg(long)]
    pub from: String,
    /// Output as FORMAT=PATH (repeatable; PATH `-` is standard output).
    ///
    /// Output as FORMAT=PATH (json, imu-tk, imucal, ardupilot, px4, c-header, rust);
    /// repeatable; PATH `-` is standard output.
    #[arg(long, required = true)]
    pub to: Vec<String>,
    /// Gravity of the formats, m/s^2 per g [default: 9.80665; imucal 9.81].
    ///
    /// Gravity of the formats in m/s^2 (m/s^2 per g) [default: 9.81 for imucal, 9.80665
    /// otherwise].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub gravity: Option<f64>,
}

/// Runs the conversion; warnings for lost terms go to `warn`.
///
/// # Errors
/// The first failure, naming the file.
pub fn run(a: &Args, warn: &mut dyn std::io::Write) -> Result<(), Box<dyn std::error::Error>> {
    let from = parse_target(&a.from)?;
    let targets: Vec<Target> =
        a.to.iter()
            .map(|t| parse_target(t))
            .collect::<Result<_, _>>()?;
    // Before anything is written: no output on the input or on another output; `-` is
    // standard output (once).
    let outs: Vec<(&str, &str)> = targets.iter().map(|t| ("--to", t.path.as_str())).collect();
    if targets.iter().filter(|t| t.path == "-").count() > 1 {
        return Err("--to: standard output (-) given twice; one output can go there".into());
    }
    crate::outputs::check(&outs, &[from.path.as_str()], &["--to"])?;
    let file = read_target(&from, a.gravity)?;
    // Every target made before any is written: one that cannot be leaves none.
    let all: Vec<Rendered> = targets
        .iter()
        .map(|t| render_target(&file, t, a.gravity))
        .collect::<Result<_, _>>()?;
    let mut warnings = Vec::new();
    write_rendered(&all, |r| warnings.extend(r.warning.clone()))?;
    for w in warnings {
        writeln!(warn, "{w}")?;
    }
    Ok(())
}
