use accel_model::ErrorModel;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::{Error, quality::FitQuality};

/// The result of a solver: the error model plus what a user needs to trust it.
///
/// Units: `bias_std` and `residuals` in sensor units, `matrix_std` in sensor units per g.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Calibration {
    /// The estimated `A = b + K f`.
    pub model: ErrorModel,
    /// The solver's name (`"paper"`, `"least-squares"`, `"ferraris"`, ...).
    pub method: String,
    /// Standard deviation of each bias component, when the method provides one.
    pub bias_std: Option<Vector3<f64>>,
    /// Standard deviation of each entry of `K`, when the method provides one.
    pub matrix_std: Option<Matrix3<f64>>,
    /// Per level with a reference: measured mean minus the model's prediction
    /// `b + K f_ref`, sensor units. Empty for orientation-free fits (see `norm_residuals`).
    pub residuals: Vec<Vector3<f64>>,
    /// Per pose of an orientation-free fit: `|K^-1 (A - b)| - 1`, **g**. Empty otherwise.
    pub norm_residuals: Vec<f64>,
    /// Intermediate estimates (the paper's two groups), empty when not applicable.
    pub groups: Vec<GroupEstimate>,
    /// Reduced chi-square of the fit per axis (residual scatter over stated uncertainty),
    /// when defined. Values far above 1 mean the model or the references do not fit the
    /// data (placement error, drift).
    pub chi2_reduced: Option<Vector3<f64>>,
    /// Condition number of the design (geometry of the positions), when computed.
    pub condition: Option<f64>,
    /// Iterations of an iterative solver.
    pub iterations: Option<usize>,
    /// Fit quality of an orientation-free fit: parameter table, predicted norm error
    /// over the sphere, weak parameters, model choice.
    pub quality: Option<FitQuality>,
}

impl Calibration {
    /// A calibration with only a model and a method name; the rest empty.
    pub fn bare(model: ErrorModel, method: impl Into<String>) -> Self {
        Self {
            model,
            method: method.into(),
            bias_std: None,
            matrix_std: None,
            residuals: Vec::new(),
            norm_residuals: Vec::new(),
            groups: Vec::new(),
            chi2_reduced: None,
            condition: None,
            iterations: None,
            quality: None,
        }
    }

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
            quality: self.quality.clone(),
            extra: serde_json::Map::new(),
        }
    }
}

/// An intermediate estimate, e.g. one of the paper's two groups of six (Eqs. 5-7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct GroupEstimate {
    /// Which group (`"group 1"`, `"group 2"`).
    pub name: String,
    /// Bias, sensor units.
    pub bias: [f64; 3],
    /// `K`, row-major, sensor units per g.
    pub matrix: [[f64; 3]; 3],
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
    /// Fit quality of an orientation-free fit (see [`FitQuality`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<FitQuality>,
    /// Anything else a program adds (units, prefilter, detected intervals ...).
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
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
    /// [`Error::Implausible`] for a bias beyond [`crate::io::MAX_ABS_READING`] or a
    /// matrix whose largest entry is outside `1e-6..=MAX_ABS_READING`.
    pub fn model(&self) -> Result<ErrorModel, Error> {
        let m = self.matrix;
        // What no sensor's calibration holds is refused before it corrects anything: a
        // bias beyond any reading (1e308 would turn every output into -1e308), or a K
        // whose scale is outside 1e-6..1e10 sensor units per g (a corrupted file).
        let max = crate::io::MAX_ABS_READING;
        if let Some(b) = self.bias.iter().find(|b| b.abs() > max) {
            return Err(Error::Implausible {
                reason: format!(
                    "bias {b:e} is beyond +-{max:e}, outside any sensor's range (a corrupted file?)"
                ),
            });
        }
        let peak = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        if peak.is_finite() && !(1e-6..=max).contains(&peak) {
            return Err(Error::Implausible {
                reason: format!(
                    "matrix K's largest entry is {peak:e} sensor units per g, outside 1e-6..{max:e} (a corrupted file?)"
                ),
            });
        }
        Ok(ErrorModel::new(
            Vector3::from(self.bias),
            Matrix3::from_fn(|i, j| m[i][j]),
        )?)
    }
}

pub(crate) fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl Calibration {
    /// The calibration as report lines: method, bias and `K` with their standard
    /// deviations (in `units`, `K` in `units` per g), scale factors, chi-square, the fit
    /// quality ([`FitQuality`](crate::quality::FitQuality)'s `Display`) and the largest
    /// residuals; with `truth`, each bias beside its true value and the largest `K` error.
    /// What `calibrate` prints; `Display` is `text("sensor units", None)`.
    pub fn text(&self, units: &str, truth: Option<&ErrorModel>) -> String {
        let mut o = String::new();
        w!(o, "method: {}", self.method);
        let b = self.model.bias();
        let bs = self.bias_std;
        w!(o, "bias b ({units}):");
        for i in 0..3 {
            let std = bs.map_or(String::new(), |s| format!(" +- {:.2e}", s[i]));
            let t = truth.map_or(String::new(), |t| {
                format!(
                    "   truth {:+.6}  error {:+.2e}",
                    t.bias()[i],
                    b[i] - t.bias()[i]
                )
            });
            w!(o, "  {}: {:+.6}{std}{t}", ['x', 'y', 'z'][i], b[i]);
        }
        w!(o, "matrix K ({units} per g), row i = axis i:");
        for i in 0..3 {
            let row: Vec<String> = (0..3)
                .map(|j| {
                    let std = self
                        .matrix_std
                        .map_or(String::new(), |s| format!(" +- {:.1e}", s[(i, j)]));
                    format!("{:+.6}{std}", self.model.matrix()[(i, j)])
                })
                .collect();
            w!(o, "  [{}]", row.join(", "));
        }
        if let Some(t) = truth {
            let err = (self.model.matrix() - t.matrix()).abs().max();
            w!(o, "  largest |K - K_true| = {err:.2e} {units} per g");
        }
        let d = self.model.decompose();
        w!(
            o,
            "scale factors ({units} per g): {:.6} {:.6} {:.6}",
            d.scale.x,
            d.scale.y,
            d.scale.z
        );
        if let Some(c) = self.chi2_reduced {
            w!(
                o,
                "reduced chi-square per axis: {:.2} {:.2} {:.2}",
                c.x,
                c.y,
                c.z
            );
        }
        if let Some(q) = &self.quality {
            o.push_str(&q.to_string());
        }
        if !self.norm_residuals.is_empty() {
            let worst = self
                .norm_residuals
                .iter()
                .map(|r| r.abs())
                .fold(0.0, f64::max);
            w!(
                o,
                "largest norm residual: {:.3} mg ({} poses, {} degrees of freedom: with few poses this says little; see the leave-one-out figures)",
                worst * 1e3,
                self.norm_residuals.len(),
                self.quality.as_ref().map_or(0, |q| q.dof)
            );
        }
        if !self.residuals.is_empty() {
            let worst = self
                .residuals
                .iter()
                .map(|r| r.abs().max())
                .fold(0.0, f64::max);
            w!(o, "largest residual: {worst:.3e} {units}");
        }
        o
    }
}

impl std::fmt::Display for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text("sensor units", None))
    }
}
