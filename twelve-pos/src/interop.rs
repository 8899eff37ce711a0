//! The calibration in the formats other tools and firmware use, each converted exactly
//! from this crate's model `A = b + K f` (raw output `A` and bias `b` in sensor units,
//! `K` in sensor units per g, specific force `f` in g, correction `f = K^-1 (A - b)`).
//!
//! | format | its model | exact? |
//! |---|---|---|
//! | [`Format::ImuTk`] | imu_tk `CalibratedTriad::save`: `X' = T K (X - B)`, `T` 3x3 (unit diagonal), `K` diagonal, `B` bias; `X'` in the unit of its gravity magnitude | yes: `T K = g K^-1`, `B = b` |
//! | [`Format::ImuTkGyro`] | imu_tk's gyroscope `CalibratedTriad`, the same layout: `w = T K (G - B)`, `w` in rad/s | yes: `T K = K_g^-1`, `B = b_g` (needs a gyroscope: [`export_with_gyro`]) |
//! | [`Format::Imucal`] | imucal Ferraris JSON: `a = R_a^-1 K_a^-1 (u - b_a)`, `a` in `acc_unit` (m/s^2), `K_a` diagonal, `R_a` unit rows | yes: `K_a R_a = K / g`, `b_a = b` |
//! | [`Format::ArduPilot`] | `INS_ACCOFFS_*`, `INS_ACCSCAL_*`: `a = scale * (raw - offset)` per axis, m/s^2 | diagonal only: the off-diagonal part of `g K^-1` is reported as lost |
//! | [`Format::Px4`] | `CAL_ACC0_[XYZ]OFF`, `CAL_ACC0_[XYZ]SCALE`: `a = (raw - off) .* scale`, m/s^2 | diagonal only, as ArduPilot |
//! | [`Format::CHeader`] | `accel_bias[3]`, `accel_k_inv[3][3]` as `double` and `float`: `f = K^-1 (A - b)`; with a gyroscope `gyro_bias`, `gyro_k_inv`: `w = K_g^-1 (G - b_g)` | yes (to `float`'s precision in the `float` arrays) |
//! | [`Format::Rust`] | `const` [`Correction`](accel_model::Correction)s in `f64` and `f32` (`ACCEL`, and `GYRO` with a gyroscope) | yes |
//!
//! `g` is the gravity (m/s^2 per g) of the formats whose output is in m/s^2: the
//! [`Format::default_gravity`] (imucal's Ferraris assumes 9.81; the others standard
//! gravity 9.80665) or the caller's local value. ArduPilot and PX4 take a sensor whose
//! raw output is already in m/s^2 (the autopilot's driver output): a model whose scale
//! factors are not within a factor 2 of `g` is refused rather than written in the wrong
//! unit.
//!
//! Numbers are written in Rust's shortest round-trip form, so a text holds the f64 it
//! was made from; round trips through the exact formats agree to rounding (1e-15
//! relative), and through the diagonal ones exactly on a diagonal model.

use nalgebra::{Matrix3, Vector3};

use crate::{Error, ExportError, FileError, SolveError};
use accel_model::ErrorModel;
use std::path::PathBuf;

/// A foreign calibration format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Format {
    /// imu_tk's `CalibratedTriad` text file.
    ImuTk,
    /// imu_tk's `CalibratedTriad` text file of the gyroscope (imu_tk keeps one file per
    /// triad): `w = T K (G - B)` with `w` in rad/s in the accelerometer's frame. Written by
    /// [`export_with_gyro`] only; read back by [`import_gyro`].
    ImuTkGyro,
    /// imucal's Ferraris calibration JSON (the accelerometer, and the gyroscope when
    /// exported with one: [`export_with_gyro`]; identity otherwise).
    Imucal,
    /// ArduPilot parameters (`NAME,VALUE` lines, Mission Planner's `.param` layout).
    ArduPilot,
    /// PX4 parameters (QGroundControl's tab-separated parameter file).
    Px4,
    /// A C header for firmware.
    CHeader,
    /// A Rust `const` snippet for firmware built on `accel-model`'s `no_std` correction.
    Rust,
}

impl Format {
    /// Every format, in the order of the docs.
    pub const ALL: [Format; 7] = [
        Format::ImuTk,
        Format::ImuTkGyro,
        Format::Imucal,
        Format::ArduPilot,
        Format::Px4,
        Format::CHeader,
        Format::Rust,
    ];

    /// The name on the command line: `imu-tk`, `imu-tk-gyro`, `imucal`, `ardupilot`,
    /// `px4`, `c-header`, `rust`.
    pub fn name(self) -> &'static str {
        match self {
            Format::ImuTk => "imu-tk",
            Format::ImuTkGyro => "imu-tk-gyro",
            Format::Imucal => "imucal",
            Format::ArduPilot => "ardupilot",
            Format::Px4 => "px4",
            Format::CHeader => "c-header",
            Format::Rust => "rust",
        }
    }

    /// The format of a command-line name.
    ///
    /// # Errors
    /// [`ExportError::InvalidFormat`] naming the formats there are.
    pub fn from_name(name: &str) -> Result<Self, Error> {
        Self::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                Error::Export(ExportError::InvalidFormat {
                    name: name.to_string(),
                    known: Self::ALL.map(Format::name).join(", "),
                })
            })
    }

    /// Gravity (m/s^2 per g) the format's output unit assumes unless told: 9.81 for
    /// imucal (its Ferraris default `expected_g`), standard gravity otherwise.
    pub fn default_gravity(self) -> f64 {
        match self {
            Format::Imucal => 9.81,
            _ => accel_model::STANDARD_GRAVITY,
        }
    }

    /// Whether [`import`] reads the format (the firmware snippets are write-only; the
    /// gyroscope file is read by [`import_gyro`]).
    pub fn imports(self) -> bool {
        !matches!(self, Format::CHeader | Format::Rust | Format::ImuTkGyro)
    }
}

/// What a format could not hold.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Lost {
    /// What was dropped, in words.
    pub what: String,
    /// Its largest effect on a 1 g reading, in g.
    pub max_g: f64,
}

/// An exported calibration: the file's text and what the format could not hold.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Exported {
    /// The file's contents.
    pub text: String,
    /// The part of the model the format does not hold (diagonal-only formats and a
    /// model with cross-axis terms); `None` when the conversion is exact.
    pub lost: Option<Lost>,
}

/// Writes `model` in `format`; `gravity` (m/s^2 per g) is the output unit of the formats
/// in m/s^2 (see [`Format::default_gravity`]); `units` names the raw unit in the comments.
///
/// # Errors
/// [`Error::InvalidSetting`] for a non-finite or non-positive gravity;
/// [`ExportError::UnitMismatch`] for ArduPilot or PX4 when the model's raw output is not in
/// m/s^2.
///
/// # Example
/// ```
/// use twelve_pos::interop::{Format, export, import};
/// use accel_model::ErrorModel;
/// use nalgebra::{Matrix3, Vector3};
/// let m = ErrorModel::new(Vector3::new(0.01, -0.02, 0.03), Matrix3::new(
///     1.01, 0.002, 0.0, -0.001, 0.99, 0.003, 0.0, 0.001, 1.02))?;
/// let out = export(&m, Format::ImuTk, 9.80665, "g")?;
/// assert!(out.lost.is_none());
/// let back = import(&out.text, "imu_tk.calib", Format::ImuTk, 9.80665)?;
/// assert!((back.matrix() - m.matrix()).abs().max() < 1e-14);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn export(
    model: &ErrorModel,
    format: Format,
    gravity: f64,
    units: &str,
) -> Result<Exported, Error> {
    export_with_gyro(model, None, format, gravity, units)
}

/// A gyroscope calibration to export beside the accelerometer: `G = bias + matrix w`, `w`
/// in rad/s in the calibrated accelerometer's frame (see [`crate::gyro`]); `bias` in the
/// gyroscope's raw units, `matrix` in raw units per rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroPart {
    /// `b_g`, raw units.
    pub bias: Vector3<f64>,
    /// `K_g`, raw units per rad/s.
    pub matrix: Matrix3<f64>,
}

/// [`export`] with the gyroscope when there is one. imucal's file holds it exactly
/// (`w = R_g^-1 K_g^-1 (G - b_g)` in deg/s, so `K_g R_g = K_g,ours * pi / 180` with unit
/// rows in `R_g`, `K_ga` zero), and [`Format::ImuTkGyro`] is the gyroscope alone
/// (`T K = K_g^-1`, `B = b_g`, rad/s); the C header and the Rust snippet add `gyro_bias`,
/// `gyro_k_inv` and `gyro_correct()` / `GYRO` (`w = K_g^-1 (G - b_g)`, rad/s); the other
/// formats hold the accelerometer only, and
/// say that the gyroscope was left out in [`Exported::lost`].
///
/// # Errors
/// As [`export`]; [`ExportError::NothingToExport`] for [`Format::ImuTkGyro`] without a
/// gyroscope.
///
/// # Example
/// ```
/// use twelve_pos::interop::{Format, GyroPart, export_with_gyro, import_gyro};
/// use accel_model::ErrorModel;
/// use nalgebra::{Matrix3, Vector3};
/// let accel = ErrorModel::identity();
/// let gyro = GyroPart { bias: Vector3::new(0.01, 0.0, -0.02), matrix: Matrix3::identity() * 1.01 };
/// let out = export_with_gyro(&accel, Some(&gyro), Format::ImuTkGyro, 9.80665, "g")?;
/// let back = import_gyro(&out.text, "imu_tk_gyro.calib")?;
/// assert!((back.matrix - gyro.matrix).abs().max() < 1e-14);
/// assert!(export_with_gyro(&accel, None, Format::ImuTkGyro, 9.80665, "g").is_err());
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn export_with_gyro(
    model: &ErrorModel,
    gyro: Option<&GyroPart>,
    format: Format,
    gravity: f64,
    units: &str,
) -> Result<Exported, Error> {
    crate::plausible::check_gravity(gravity)?;
    let mut out = export_text(model, gyro, format, gravity, units)?;
    let holds_gyro = matches!(format, Format::Imucal | Format::ImuTkGyro)
        || (matches!(format, Format::CHeader | Format::Rust) && gyro_inverse(gyro).is_some());
    if gyro.is_some() && !holds_gyro {
        let what = format!(
            "the gyroscope calibration ({} files hold the accelerometer only; imucal, c-header and rust hold both, imu-tk-gyro the gyroscope)",
            format.name()
        );
        match out.lost.as_mut() {
            Some(lost) => lost.what = format!("{}; also {what}", lost.what),
            None => out.lost = Some(Lost { what, max_g: 0.0 }),
        }
    }
    Ok(out)
}

/// The gyroscope as the firmware formats correct it: `b_g` and `K_g^-1` (none for a
/// singular `K_g`, which `gyro::calibrate` never returns).
fn gyro_inverse(gyro: Option<&GyroPart>) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    gyro.and_then(|g| Some((g.bias, g.matrix.try_inverse()?)))
}

/// The file of `format`: the accelerometer, with the gyroscope where the format has a
/// place for it (imucal, C header, Rust), or the gyroscope alone (imu-tk-gyro).
fn export_text(
    model: &ErrorModel,
    gyro: Option<&GyroPart>,
    format: Format,
    gravity: f64,
    units: &str,
) -> Result<Exported, Error> {
    let g = crate::setting::positive("gravity", gravity)?;
    let b = model.bias();
    let k_inv = model.inverse();
    Ok(match format {
        Format::ImuTk => Exported {
            text: imu_tk_text(&(k_inv * g), b),
            lost: None,
        },
        Format::ImuTkGyro => {
            let (b_g, k_g_inv) = gyro_inverse(gyro).ok_or_else(|| Error::Export(ExportError::NothingToExport {
                format: format.name().to_string(),
                reason: if gyro.is_none() {
                    "the calibration has no gyroscope (a hand-held log with gyroscope columns calibrates one)"
                } else {
                    "the gyroscope's K_g is singular"
                }
                .into(),
            }))?;
            Exported {
                text: imu_tk_text(&k_g_inv, &b_g),
                lost: None,
            }
        }
        Format::Imucal => Exported {
            text: imucal_json(model.matrix(), b, g, units, gyro),
            lost: None,
        },
        Format::ArduPilot | Format::Px4 => diagonal(model, format, g)?,
        Format::CHeader => Exported {
            text: c_header(b, k_inv, &crate::escape::comment(units), gyro_inverse(gyro)),
            lost: None,
        },
        Format::Rust => Exported {
            text: rust_snippet(b, k_inv, &crate::escape::comment(units), gyro_inverse(gyro)),
            lost: None,
        },
    })
}

/// Reads a calibration written in `format` (by [`export`] or by the other tool);
/// `source` names it in errors, `gravity` as for [`export`].
///
/// # Errors
/// [`FileError::Csv`] (line and column) for malformed text, [`FileError::Json`] for malformed
/// imucal JSON, [`ExportError::InvalidFormat`] for the write-only formats, and the model's
/// errors (singular matrix).
pub fn import(text: &str, source: &str, format: Format, gravity: f64) -> Result<ErrorModel, Error> {
    let model = import_any(text, source, format, gravity)?;
    // What no working sensor's calibration holds (a negative scale, swapped axes) is
    // refused as it enters, naming the file.
    crate::plausible::check_matrix("K", model.matrix()).map_err(|e| {
        Error::Solve(SolveError::Implausible {
            reason: format!("{source} ({}): {e}", format.name()),
        })
    })?;
    Ok(model)
}

fn import_any(text: &str, source: &str, format: Format, gravity: f64) -> Result<ErrorModel, Error> {
    crate::plausible::check_gravity(gravity)?;
    let g = gravity;
    let text = text.trim_start_matches('\u{feff}');
    match format {
        Format::ImuTk => {
            let v = numbers(text, source, 21)?;
            let t = Matrix3::from_row_slice(&v[0..9]);
            let k = Matrix3::from_row_slice(&v[9..18]);
            let b = Vector3::new(v[18], v[19], v[20]);
            // X' = T K (X - B) in units of g: K_ours = g (T K)^-1.
            let tk_inv = (t * k)
                .try_inverse()
                .ok_or_else(|| singular(source, "T K"))?;
            Ok(ErrorModel::new(b, tk_inv * g)?)
        }
        Format::Imucal => import_imucal(text, source, g),
        Format::ArduPilot | Format::Px4 => import_diagonal(text, source, format, g),
        Format::CHeader | Format::Rust | Format::ImuTkGyro => {
            Err(Error::Export(ExportError::InvalidFormat {
                name: format.name().to_string(),
                known: Format::ALL
                    .into_iter()
                    .filter(|f| f.imports())
                    .map(Format::name)
                    .collect::<Vec<_>>()
                    .join(", "),
            }))
        }
    }
}

/// Reads imu_tk's gyroscope `CalibratedTriad` file ([`Format::ImuTkGyro`]): `w = T K (G -
/// B)` with `w` in rad/s, as `G = b_g + K_g w` (`K_g = (T K)^-1`, `b_g = B`).
///
/// # Errors
/// [`FileError::Csv`] (line and column) for malformed text; a singular `T K`.
pub fn import_gyro(text: &str, source: &str) -> Result<GyroPart, Error> {
    let v = numbers(text.trim_start_matches('\u{feff}'), source, 21)?;
    let t = Matrix3::from_row_slice(&v[0..9]);
    let k = Matrix3::from_row_slice(&v[9..18]);
    let matrix = (t * k)
        .try_inverse()
        .ok_or_else(|| singular(source, "T K"))?;
    crate::plausible::check_matrix("K_g", &matrix).map_err(|e| {
        Error::Solve(SolveError::Implausible {
            reason: format!("{source} (imu-tk-gyro): {e}"),
        })
    })?;
    Ok(GyroPart {
        bias: Vector3::new(v[18], v[19], v[20]),
        matrix,
    })
}

fn singular(source: &str, what: &str) -> Error {
    Error::Solve(SolveError::SolverFailed {
        solver: "import",
        reason: format!("{source}: the file's {what} is singular"),
    })
}

/// Rows of a matrix, space separated (Eigen's `operator<<` layout).
fn matrix_rows(m: &Matrix3<f64>) -> String {
    (0..3)
        .map(|i| format!("{:?} {:?} {:?}\n", m[(i, 0)], m[(i, 1)], m[(i, 2)]))
        .collect()
}

/// imu_tk's `CalibratedTriad::save` layout: T, blank, K, blank, B (one per line), blank.
/// Its `load` reads 21 numbers in that order, so no comments are written.
fn imu_tk_text(tk: &Matrix3<f64>, b: &Vector3<f64>) -> String {
    // T K = g K^-1 with K diagonal and T unit-diagonal: K_j = (T K)_jj, T = (T K) K^-1.
    let k = Matrix3::from_diagonal(&tk.diagonal());
    let t = Matrix3::from_fn(|i, j| tk[(i, j)] / tk[(j, j)]);
    format!(
        "{}\n{}\n{:?}\n{:?}\n{:?}\n\n",
        matrix_rows(&t),
        matrix_rows(&k),
        b.x,
        b.y,
        b.z
    )
}

/// Whitespace-separated numbers, exactly `n` of them.
fn numbers(text: &str, source: &str, n: usize) -> Result<Vec<f64>, Error> {
    let mut out = Vec::with_capacity(n);
    for (k, line) in text.lines().enumerate() {
        for (c, cell) in line.split_whitespace().enumerate() {
            let v: f64 = cell.parse().map_err(|_| {
                Error::from(FileError::Csv {
                    path: PathBuf::from(source),
                    line: k as u64 + 1,
                    column: c + 1,
                    message: format!("expected a number, found '{cell}'"),
                })
            })?;
            if !v.is_finite() || out.len() == n {
                return Err(Error::from(FileError::Csv {
                    path: PathBuf::from(source),
                    line: k as u64 + 1,
                    column: c + 1,
                    message: if v.is_finite() {
                        format!("more than the {n} numbers of the format")
                    } else {
                        format!("'{cell}' is not finite")
                    },
                }));
            }
            out.push(v);
        }
    }
    if out.len() < n {
        return Err(Error::from(FileError::Csv {
            path: PathBuf::from(source),
            line: text.lines().count() as u64,
            column: 0,
            message: format!("{} numbers, the format has {n}", out.len()),
        }));
    }
    Ok(out)
}

/// imucal's `FerrarisCalibrationInfo` JSON: the accelerometer, and the gyroscope when
/// given (identity otherwise).
fn imucal_json(
    k: &Matrix3<f64>,
    b: &Vector3<f64>,
    g: f64,
    units: &str,
    gyro: Option<&GyroPart>,
) -> String {
    // M = K_x R_x with K_x diagonal (the row norms) and R_x's rows of unit length.
    let split = |m: &Matrix3<f64>| {
        let norms = Vector3::from_fn(|i, _| m.row(i).norm());
        let r = Matrix3::from_fn(|i, j| m[(i, j)] / norms[i]);
        (Matrix3::from_diagonal(&norms), r)
    };
    let rows = |m: &Matrix3<f64>| {
        (0..3)
            .map(|i| vec![m[(i, 0)], m[(i, 1)], m[(i, 2)]])
            .collect::<Vec<_>>()
    };
    // Accelerometer: K / g = K_a R_a. Gyroscope: imucal's output is deg/s, so
    // K_g R_g = K_g,ours (per rad/s) * pi / 180.
    let (k_a, r_a) = split(&(k / g));
    let (k_g, r_g, b_g, note) = match gyro {
        Some(gp) => {
            let (kg, rg) = split(&(gp.matrix * (std::f64::consts::PI / 180.0)));
            (kg, rg, gp.bias, "gyroscope from the same log")
        }
        None => (
            Matrix3::identity(),
            Matrix3::identity(),
            Vector3::zeros(),
            "accelerometer only (gyroscope fields identity)",
        ),
    };
    let value = serde_json::json!({
        "acc_unit": "m/s^2",
        "gyr_unit": "deg/s",
        "from_acc_unit": units,
        "from_gyr_unit": "a.u.",
        "comment": format!("mems-accel-cal export, g = {g} m/s^2; {note}"),
        "K_a": rows(&k_a),
        "R_a": rows(&r_a),
        "b_a": [b.x, b.y, b.z],
        "K_g": rows(&k_g),
        "R_g": rows(&r_g),
        "K_ga": rows(&Matrix3::zeros()),
        "b_g": [b_g.x, b_g.y, b_g.z],
        "cal_type": "Ferraris",
        "_format_version": "2.0",
    });
    serde_json::to_string_pretty(&value).unwrap_or_default() + "\n"
}

fn import_imucal(text: &str, source: &str, g: f64) -> Result<ErrorModel, Error> {
    #[derive(serde::Deserialize)]
    struct Ferraris {
        acc_unit: String,
        #[serde(rename = "K_a")]
        k_a: [[f64; 3]; 3],
        #[serde(rename = "R_a")]
        r_a: [[f64; 3]; 3],
        #[serde(rename = "b_a")]
        b_a: [f64; 3],
    }
    let f: Ferraris = crate::io::parse_json(text, source)?;
    let unit = match f.acc_unit.as_str() {
        "m/s^2" | "m/s2" | "m s^-2" => g,
        "g" => 1.0,
        other => {
            return Err(Error::Export(ExportError::UnitMismatch {
                what: format!("{source}: acc_unit '{other}'"),
                expected: "m/s^2 or g".into(),
            }));
        }
    };
    let m = |a: &[[f64; 3]; 3]| Matrix3::from_fn(|i, j| a[i][j]);
    // a = R^-1 K_a^-1 (u - b) in acc_unit, f = a / unit, so K = unit K_a R.
    Ok(ErrorModel::new(
        Vector3::from(f.b_a),
        m(&f.k_a) * m(&f.r_a) * unit,
    )?)
}

/// The parameter names of the diagonal formats: offsets then scales, x, y, z.
fn diagonal_names(format: Format) -> [&'static str; 6] {
    match format {
        Format::ArduPilot => [
            "INS_ACCOFFS_X",
            "INS_ACCOFFS_Y",
            "INS_ACCOFFS_Z",
            "INS_ACCSCAL_X",
            "INS_ACCSCAL_Y",
            "INS_ACCSCAL_Z",
        ],
        _ => [
            "CAL_ACC0_XOFF",
            "CAL_ACC0_YOFF",
            "CAL_ACC0_ZOFF",
            "CAL_ACC0_XSCALE",
            "CAL_ACC0_YSCALE",
            "CAL_ACC0_ZSCALE",
        ],
    }
}

/// ArduPilot or PX4: `a = scale * (raw - offset)` per axis (m/s^2), for a raw output in
/// m/s^2. Offsets are `b`; scales the diagonal of `g K^-1`; its off-diagonal part is lost.
fn diagonal(model: &ErrorModel, format: Format, g: f64) -> Result<Exported, Error> {
    let k = model.matrix();
    if let Some(i) = (0..3).find(|&i| !(0.5 * g..=2.0 * g).contains(&k[(i, i)].abs())) {
        return Err(Error::Export(ExportError::UnitMismatch {
            what: format!(
                "K[{i}][{i}] = {:.6} sensor units per g (raw output not in m/s^2?)",
                k[(i, i)]
            ),
            expected: format!(
                "{} parameters are for a sensor already in m/s^2 (K diagonal near {g})",
                format.name()
            ),
        }));
    }
    let m = model.inverse() * g;
    let b = model.bias();
    let off = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .filter(|(i, j)| i != j)
        .map(|(i, j)| m[(i, j)].abs())
        .fold(0.0, f64::max);
    // On a 1 g reading the dropped terms move an axis by at most the sum of its row's
    // off-diagonal entries (g/g units: dimensionless).
    let max_g = (0..3)
        .map(|i| {
            (0..3)
                .filter(|&j| j != i)
                .map(|j| m[(i, j)].abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let lost = (off > 0.0).then(|| Lost {
        what: format!(
            "cross-axis terms of g K^-1 (largest |entry| {off:.3e}, up to {:.3} mg on a 1 g reading): {}'s model is offsets and per-axis scales only",
            max_g * 1e3,
            format.name()
        ),
        max_g,
    });
    let names = diagonal_names(format);
    let values = [b.x, b.y, b.z, m[(0, 0)], m[(1, 1)], m[(2, 2)]];
    let mut text = String::new();
    let lost_line = lost
        .as_ref()
        .map_or("exact (the model is diagonal)".to_string(), |l| {
            format!("LOST: {}", l.what)
        });
    match format {
        Format::ArduPilot => {
            text.push_str(&format!(
                "# ArduPilot accelerometer calibration from mems-accel-cal (raw output in m/s^2, g = {g})\n\
                 # ArduPilot applies, per axis: accel = (raw - INS_ACCOFFS) * INS_ACCSCAL\n# {lost_line}\n"
            ));
            for (n, v) in names.iter().zip(values) {
                text.push_str(&format!("{n},{v:?}\n"));
            }
        }
        _ => {
            text.push_str(&format!(
                "# PX4 accelerometer calibration from mems-accel-cal (raw output in m/s^2, g = {g})\n\
                 # PX4 applies: accel = (raw - CAL_ACC0_xOFF) .* CAL_ACC0_xSCALE; set CAL_ACC0_ID to the sensor's device id\n\
                 # {lost_line}\n# Vehicle-Id\tComponent-Id\tName\tValue\tType\n"
            ));
            for (n, v) in names.iter().zip(values) {
                text.push_str(&format!("1\t1\t{n}\t{v:?}\t9\n"));
            }
        }
    }
    Ok(Exported { text, lost })
}

fn import_diagonal(text: &str, source: &str, format: Format, g: f64) -> Result<ErrorModel, Error> {
    let names = diagonal_names(format);
    let mut values = [None; 6];
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|c| !c.is_empty())
            .collect();
        // `NAME,VALUE` (ArduPilot) or `vehicle component NAME VALUE type` (QGC).
        let Some(pos) = cells.iter().position(|c| names.contains(c)) else {
            continue;
        };
        let at = |column: usize, message: String| {
            Error::from(FileError::Csv {
                path: PathBuf::from(source),
                line: k as u64 + 1,
                column,
                message,
            })
        };
        let cell = cells
            .get(pos + 1)
            .ok_or_else(|| at(pos + 2, format!("{} has no value", cells[pos])))?;
        let v: f64 = cell
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| at(pos + 2, format!("expected a finite number, found '{cell}'")))?;
        let idx = names.iter().position(|n| *n == cells[pos]).unwrap_or(0);
        values[idx] = Some(v);
    }
    let mut v = [0.0; 6];
    for (i, slot) in values.iter().enumerate() {
        v[i] = slot.ok_or_else(|| {
            Error::from(FileError::Csv {
                path: PathBuf::from(source),
                line: text.lines().count() as u64,
                column: 0,
                message: format!("no {} parameter", names[i]),
            })
        })?;
    }
    if let Some(i) = (3..6).find(|&i| v[i] == 0.0) {
        return Err(singular(source, names[i]));
    }
    // a = s (raw - o) in m/s^2 = g f, so K = diag(g / s).
    Ok(ErrorModel::new(
        Vector3::new(v[0], v[1], v[2]),
        Matrix3::from_diagonal(&Vector3::new(g / v[3], g / v[4], g / v[5])),
    )?)
}

/// A C initialiser of a vector, each number with `suffix` (`""` or `"f"`).
fn c_vector(v: &Vector3<f64>, suffix: &str) -> String {
    format!(
        "{{{:?}{suffix}, {:?}{suffix}, {:?}{suffix}}}",
        v.x, v.y, v.z
    )
}

/// A C initialiser of a 3x3 matrix, row by row.
fn c_matrix(m: &Matrix3<f64>, suffix: &str) -> String {
    let rows: Vec<String> = (0..3)
        .map(|i| format!("    {}", c_vector(&m.row(i).transpose(), suffix)))
        .collect();
    format!("{{\n{}\n}}", rows.join(",\n"))
}

/// `{name}_bias`, `{name}_k_inv` (double and float) and `{name}_correct()`, for a triad
/// corrected as `out = K^-1 (raw - b)`.
fn c_triad(name: &str, b: &Vector3<f64>, k_inv: &Matrix3<f64>) -> String {
    format!(
        "static const double {name}_bias[3] = {};\n\
         static const double {name}_k_inv[3][3] = {};\n\n\
         static const float {name}_bias_f[3] = {};\n\
         static const float {name}_k_inv_f[3][3] = {};\n\n\
         static inline void {name}_correct(const double raw[3], double out[3]) {{\n    \
         for (int i = 0; i < 3; ++i) {{\n        \
         out[i] = 0.0;\n        \
         for (int j = 0; j < 3; ++j) out[i] += {name}_k_inv[i][j] * (raw[j] - {name}_bias[j]);\n    \
         }}\n}}\n\n",
        c_vector(b, ""),
        c_matrix(k_inv, ""),
        c_vector(b, "f"),
        c_matrix(k_inv, "f"),
    )
}

fn c_header(
    b: &Vector3<f64>,
    k_inv: &Matrix3<f64>,
    units: &str,
    gyro: Option<(Vector3<f64>, Matrix3<f64>)>,
) -> String {
    let gyro_note = if gyro.is_some() {
        "\n * The gyroscope: G = b_g + K_g w, G raw output, w the angular rate in rad/s in the\n \
         * calibrated accelerometer's frame; correct with\n \
         *     w[i] = sum_j gyro_k_inv[i][j] * (G[j] - gyro_bias[j])   (rad/s)"
    } else {
        ""
    };
    let gyro_part = gyro.map_or(String::new(), |(b_g, k_g_inv)| {
        c_triad("gyro", &b_g, &k_g_inv)
    });
    format!(
        "/* Accelerometer calibration from mems-accel-cal.\n \
         * Model A = b + K f: A raw output ({units}), b bias ({units}), f specific force in g\n \
         * in the sensor frame (an upward axis reads +1 g). Correct with\n \
         *     f[i] = sum_j accel_k_inv[i][j] * (A[j] - accel_bias[j])   (g)\n \
         * accel_k_inv in g per {units}.{gyro_note}\n \
         * The float arrays are the double ones rounded. */\n\
         #ifndef ACCEL_CALIBRATION_H\n#define ACCEL_CALIBRATION_H\n\n\
         {}{gyro_part}#endif /* ACCEL_CALIBRATION_H */\n",
        c_triad("accel", b, k_inv),
    )
}

fn rust_snippet(
    b: &Vector3<f64>,
    k_inv: &Matrix3<f64>,
    units: &str,
    gyro: Option<(Vector3<f64>, Matrix3<f64>)>,
) -> String {
    let arrays = |b: &Vector3<f64>, k_inv: &Matrix3<f64>, ty: &str| {
        let cast = |v: f64| {
            if ty == "f32" {
                format!("{:?}", v as f32)
            } else {
                format!("{v:?}")
            }
        };
        let rows: Vec<String> = (0..3)
            .map(|i| {
                format!(
                    "[{}, {}, {}]",
                    cast(k_inv[(i, 0)]),
                    cast(k_inv[(i, 1)]),
                    cast(k_inv[(i, 2)])
                )
            })
            .collect();
        format!(
            "[{}, {}, {}],\n    [{}],",
            cast(b.x),
            cast(b.y),
            cast(b.z),
            rows.join(", ")
        )
    };
    let consts = |name: &str, b: &Vector3<f64>, k_inv: &Matrix3<f64>| {
        format!(
            "pub const {name}: accel_model::Correction<f64> = accel_model::Correction::new(\n    {}\n);\n\
             pub const {name}_F32: accel_model::Correction<f32> = accel_model::Correction::new(\n    {}\n);\n",
            arrays(b, k_inv, "f64"),
            arrays(b, k_inv, "f32"),
        )
    };
    let gyro_part = gyro.map_or(String::new(), |(b_g, k_g_inv)| {
        format!(
            "// The gyroscope: G = b_g + K_g w, w in rad/s in the calibrated accelerometer's\n\
             // frame; `GYRO.correct(G)` returns w = K_g^-1 (G - b_g).\n{}",
            consts("GYRO", &b_g, &k_g_inv)
        )
    });
    format!(
        "// Accelerometer calibration from mems-accel-cal. Model A = b + K f: A raw output\n\
         // ({units}), f specific force in g (an upward axis reads +1 g); `correct` returns\n\
         // f = K^-1 (A - b). Needs `accel-model` (works with `default-features = false`, no_std).\n{}{gyro_part}",
        consts("ACCEL", b, k_inv),
    )
}

impl std::fmt::Display for Format {
    /// The command-line name ([`Format::name`]).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = Error;

    /// [`Format::from_name`]: `"imu-tk".parse::<Format>()`.
    fn from_str(s: &str) -> Result<Self, Error> {
        Self::from_name(s)
    }
}
