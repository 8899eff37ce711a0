//! The calibration JSON file ([`CalibrationFile`]) and its provenance record.

use accel_model::ErrorModel;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{
    Calibration, Error, GroupEstimate, SolveError, calibration::rows, quality::FitQuality,
};

impl Calibration {
    /// The JSON file form of this calibration (see [`CalibrationFile`]).
    pub fn to_file(&self) -> CalibrationFile {
        CalibrationFile {
            format_version: CalibrationFile::FORMAT_VERSION,
            convention: CalibrationFile::CONVENTION.into(),
            method: self.method.clone(),
            bias: (*self.model.bias()).into(),
            matrix: self.model.matrix_rows(),
            bias_std: self.bias_std.map(Into::into),
            matrix_std: self.matrix_std.as_ref().map(rows),
            residuals: self.residuals.iter().map(|&r| r.into()).collect(),
            norm_residuals_mg: self.norm_residuals.iter().map(|r| r * 1e3).collect(),
            groups: self.groups.clone(),
            chi2_reduced: self.chi2_reduced.map(Into::into),
            condition: self.condition,
            iterations: self.iterations,
            termination: self.termination,
            quality: self.quality.clone(),
            faces: self.faces.clone(),
            provenance: Provenance::default(),
            extra: serde_json::Map::new(),
        }
    }
}

/// The calibration JSON file: `bias` and row-major `matrix` of `A = b + K f`, plus
/// uncertainty and diagnostics. Only `bias` and `matrix` are required when reading.
///
/// # Example
/// ```
/// use twelve_pos::CalibrationFile;
/// let file: CalibrationFile = serde_json::from_str(
///     r#"{"bias": [0.1, 0.2, 0.3], "matrix": [[1,0,0],[0,1,0],[0,0,1]]}"#)?;
/// let model = file.model()?;
/// assert_eq!(model.bias().y, 0.2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct CalibrationFile {
    /// File format version ([`Self::FORMAT_VERSION`]).
    #[serde(default = "CalibrationFile::default_version")]
    pub format_version: u32,
    /// The model convention in words.
    #[serde(default)]
    pub convention: String,
    /// The solver that produced it.
    #[serde(default)]
    pub method: String,
    /// Bias `b`, sensor units.
    pub bias: [f64; 3],
    /// `K`, row-major (`matrix[i][j]`: output of axis i per g of specific force along j).
    pub matrix: [[f64; 3]; 3],
    /// Standard deviation of `bias`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_std: Option<[f64; 3]>,
    /// Standard deviation of `matrix`, row-major.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matrix_std: Option<[[f64; 3]; 3]>,
    /// Per-level residuals against known references, sensor units (see
    /// [`Calibration::residuals`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub residuals: Vec<[f64; 3]>,
    /// Per-pose norm residuals `|K^-1 (A - b)| - 1` of an orientation-free fit, **mg**.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub norm_residuals_mg: Vec<f64>,
    /// Intermediate estimates.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<GroupEstimate>,
    /// Reduced chi-square per axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chi2_reduced: Option<[f64; 3]>,
    /// Design condition number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition: Option<f64>,
    /// Solver iterations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Why the iterative solver stopped (see [`Termination`](crate::quality::Termination)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub termination: Option<crate::quality::Termination>,
    /// Fit quality of an orientation-free fit (see [`FitQuality`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<FitQuality>,
    /// The faces of a faces fit (see [`Calibration::faces`]): per pose its face or
    /// `null` (solved by its gravity norm), the angle off the nearest face, the
    /// tolerance and tilt assumed, and what the faces cannot tell.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faces: Option<crate::faces::FaceSummary>,
    /// How the calibration was made: what the programs of this workspace record
    /// (units, prefilter, still intervals, the gyroscope ...), each key at the top level
    /// of the file.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// Any other top-level key (what another program added), kept as read.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// How a calibration was made, as the programs of this workspace record it in the
/// calibration file (every field optional; each is a top-level key of the file, absent
/// when `None`).
///
/// # Example
/// ```
/// use twelve_pos::CalibrationFile;
/// let file: CalibrationFile = serde_json::from_str(r#"{"bias": [0, 0, 0],
///     "matrix": [[1,0,0],[0,1,0],[0,0,1]], "units": "m/s^2", "prefilter": "mean",
///     "intervals": [{"mean": [0, 0, 1], "samples": 200, "t_end": 3.0, "t_start": 1.0}],
///     "note": "kept"}"#)?;
/// assert_eq!(file.provenance.units.as_deref(), Some("m/s^2"));
/// assert_eq!(file.provenance.intervals.as_ref().map(Vec::len), Some(1));
/// assert_eq!(file.extra["note"], "kept");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Provenance {
    /// `accel-cal log --cross-validate`: per solver (`"chosen"`, `"full"`, `"scale"`), its
    /// cross-validation or why it was not scored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_validation: Option<std::collections::BTreeMap<String, CrossValidated>>,
    /// Set when the result failed the plausibility check and was written anyway
    /// (`--force`): the check's message.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forced: Option<String>,
    /// The gyroscope calibrated from the same log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro: Option<crate::gyro::GyroRecord>,
    /// `convert`: the format and file the calibration was imported from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported_from: Option<String>,
    /// A log or live session: each still interval used, in order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<Vec<IntervalRecord>>,
    /// Static samples: the name of the position table used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions: Option<String>,
    /// The prefilter's name (`"mean"`, `"median"`, `"rpf"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prefilter: Option<String>,
    /// A live session: why it stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<String>,
    /// A batch: the unit's name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// The raw output's units (`"m/s^2"`, `"sensor units"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
}

/// One still interval in a calibration file: its times (s, the log's clock), sample
/// count and mean raw output (sensor units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct IntervalRecord {
    /// Mean raw output of the interval, sensor units.
    pub mean: [f64; 3],
    /// Samples in the interval.
    pub samples: usize,
    /// End time, s.
    pub t_end: f64,
    /// Start time, s.
    pub t_start: f64,
}

impl IntervalRecord {
    /// The record of interval `iv` and the level it gave.
    pub fn new(iv: &crate::detect::StillInterval, level: &crate::Level) -> Self {
        Self {
            mean: level.mean.into(),
            samples: iv.end - iv.start,
            t_end: iv.t_end,
            t_start: iv.t_start,
        }
    }
}

/// One solver's entry of [`Provenance::cross_validation`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
#[non_exhaustive]
pub enum CrossValidated {
    /// Scored.
    Scored(crate::validate::CrossValidation),
    /// Not scored, and why.
    Failed {
        /// The error's message.
        error: String,
    },
}

impl CalibrationFile {
    /// Current file format version.
    pub const FORMAT_VERSION: u32 = 1;
    /// The convention written into every file.
    pub const CONVENTION: &'static str = "A = b + K f; A raw output (sensor units), f specific force in g \
         (an upward axis reads +1 g), K row-major in sensor units per g; correct with f = K^-1 (A - b)";

    fn default_version() -> u32 {
        Self::FORMAT_VERSION
    }

    /// The error model in the file.
    ///
    /// # Errors
    /// [`Error::Model`] when `matrix` is singular or an entry is not finite;
    /// [`SolveError::Implausible`] for a bias beyond [`crate::MAX_ABS_READING`] or a
    /// matrix whose largest entry is outside `1e-6..=MAX_ABS_READING`.
    pub fn model(&self) -> Result<ErrorModel, Error> {
        let m = self.matrix;
        // What no sensor's calibration holds is refused before it corrects anything: a
        // bias beyond any reading (1e308 would turn every output into -1e308), or a K
        // whose scale is outside 1e-6..1e10 sensor units per g (a corrupted file).
        let max = crate::MAX_ABS_READING;
        if let Some(b) = self.bias.iter().find(|b| b.abs() > max) {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "bias {b:e} is beyond +-{max:e}, outside any sensor's range (a corrupted file?)"
                ),
            }));
        }
        let peak = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        if peak.is_finite() && !(1e-6..=max).contains(&peak) {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "matrix K's largest entry is {peak:e} sensor units per g, outside 1e-6..{max:e} (a corrupted file?)"
                ),
            }));
        }
        if self.format_version > Self::FORMAT_VERSION {
            return Err(Error::Solve(SolveError::Implausible {
                reason: format!(
                    "format_version {} is newer than this program reads ({}): update it",
                    self.format_version,
                    Self::FORMAT_VERSION
                ),
            }));
        }
        let k = Matrix3::from_fn(|i, j| m[i][j]);
        crate::plausible::check_matrix("matrix K", &k)?;
        Ok(ErrorModel::new(Vector3::from(self.bias), k)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every provenance field and an unknown key survive a write and a read, each once.
    #[test]
    fn provenance_round_trips_beside_unknown_keys() {
        let model = ErrorModel::new(Vector3::new(0.1, 0.2, 0.3), Matrix3::identity() * 9.8)
            .expect("valid model");
        let mut file = Calibration::bare(model, "orientation-free").to_file();
        let gyro: crate::gyro::GyroRecord = serde_json::from_str(
            r#"{"bias": [0.01, -0.02, 0.0], "matrix": [[1.01,0,0],[0,0.99,0],[0,0,1]],
                "units": "rad/s", "moves": [{"angle_deg": 90.0, "fitted_deg": 0.2,
                "from_pose": 1, "nominal_deg": 1.5}]}"#,
        )
        .expect("gyro record");
        let failed = CrossValidated::Failed {
            error: "too few poses".into(),
        };
        file.provenance = Provenance {
            cross_validation: Some([("scale".to_string(), failed)].into()),
            forced: Some("implausible calibration: ...".into()),
            gyro: Some(gyro),
            imported_from: Some("imucal c.json".into()),
            intervals: Some(vec![IntervalRecord {
                mean: [0.0, 0.0, 9.8],
                samples: 300,
                t_end: 4.0,
                t_start: 1.0,
            }]),
            positions: None,
            prefilter: Some("mean".into()),
            stop: Some("end of input".into()),
            unit: Some("unit-007".into()),
            units: Some("m/s^2".into()),
        };
        file.extra.insert("station".into(), "line 3".into());
        let text = serde_json::to_string(&file).expect("serialises");
        assert_eq!(text.matches("\"units\"").count(), 2, "{text}"); // file's and gyro's
        assert_eq!(text.matches("\"station\"").count(), 1, "{text}");
        let back: CalibrationFile = serde_json::from_str(&text).expect("reads back");
        assert_eq!(back, file);
        assert!(!back.extra.contains_key("units"), "typed keys leave extra");
    }
}
