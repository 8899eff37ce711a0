use accel_model::ErrorModel;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::quality::FitQuality;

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
    /// Why the iterative solver stopped.
    pub termination: Option<crate::quality::Termination>,
    /// Fit quality of an orientation-free fit: parameter table, predicted norm error
    /// over the sphere, weak parameters, model choice.
    pub quality: Option<FitQuality>,
    /// The faces of a [`Faces`](crate::solver::Faces) fit: which poses were solved as
    /// known faces and which by their gravity norm, and what the faces cannot tell.
    pub faces: Option<crate::faces::FaceSummary>,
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
            termination: None,
            quality: None,
            faces: None,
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
        self.write_model(&mut o, units, truth);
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
        if let Some(f) = &self.faces {
            o.push_str(&f.to_string());
        }
        self.write_largest_residuals(&mut o, units);
        o
    }

    /// The bias and `K` with their standard deviations (and the truth's, when given).
    fn write_model(&self, o: &mut String, units: &str, truth: Option<&ErrorModel>) {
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
    }

    /// The largest norm residual (orientation-free) and the largest residual (known
    /// positions).
    fn write_largest_residuals(&self, o: &mut String, units: &str) {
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
                self.quality
                    .as_ref()
                    .map(|q| q.dof)
                    .or(self.faces.as_ref().map(|f| f.dof))
                    .unwrap_or(0)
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
    }
}

impl std::fmt::Display for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text("sensor units", None))
    }
}
