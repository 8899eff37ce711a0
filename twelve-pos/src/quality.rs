//! Fit quality of a norm-only (orientation-free) calibration: how good the result is, in
//! numbers a user can act on.
//!
//! - **Parameter standard deviations** from the covariance `(J^T W J + P)^-1`, where `W`
//!   weights each pose by the within-pose scatter of its level and the extra per-pose
//!   error the residuals call for, and `P` is the cross-axis prior's information, if any
//!   ([`NoiseSource`]).
//! - **Predicted norm error over the whole sphere**: the standard deviation of
//!   `|K^-1 (A - b)|` for a sensor at rest in direction `d`, propagated from the parameter
//!   covariance, as its rms and its largest value over 2000 directions (mg).
//! - **Weak parameters**, by name, with the poses that would fix them.
//! - **Model choice** ([`ModelChoice`]): each candidate's evidence (which chooses), its
//!   leave-one-pose-out prediction error of the norm (the honest figure for fits with few
//!   poses: a 9-parameter fit of 10 poses has one degree of freedom) and its predicted
//!   error over the sphere.
//!
//! **Units and frame.** Norm errors and their standard deviations are in **mg** (1e-3 of the
//! specific force magnitude 1 g). Parameters are those of the fitted `K^-1 = L` in the
//! lower-triangular frame of [`OrientationFree`](crate::solver::OrientationFree): bias in
//! sensor units; `scale i = 1 / L_ii` in sensor units per g; `cross-axis i-j = L_ji / L_jj`
//! (dimensionless, to first order the fraction of calibrated axis j's reading that comes
//! from raw axis i). Each parameter also has a "g-equivalent" standard deviation
//! (`std_g`): the error it causes in a 1 g reading, so that all nine can be compared.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// The norm models of an orientation-free fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum NormModel {
    /// Bias + lower-triangular `K^-1` (9 parameters: 3 bias, 3 scale, 3 cross-axis).
    Full,
    /// Bias + diagonal `K^-1` (6 parameters: no cross-axis terms).
    Scale,
}

impl NormModel {
    /// Indices into the parameter vector `[b_x, b_y, b_z, L00, L10, L11, L20, L21, L22]`
    /// that the model fits; the others stay 0.
    pub fn free(self) -> &'static [usize] {
        match self {
            NormModel::Full => &[0, 1, 2, 3, 4, 5, 6, 7, 8],
            NormModel::Scale => &[0, 1, 2, 3, 5, 8],
        }
    }

    /// Number of fitted parameters (9 or 6).
    pub fn parameters(self) -> usize {
        self.free().len()
    }

    /// `"full"` or `"scale"`.
    pub fn name(self) -> &'static str {
        match self {
            NormModel::Full => "full",
            NormModel::Scale => "scale",
        }
    }
}

/// Where the noise scale of the parameter covariance comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum NoiseSource {
    /// The within-pose scatter of the levels (their standard errors), propagated to each
    /// pose's norm, plus the extra per-pose error when the residuals call for one
    /// ([`FitQuality::extra_pose_sd_mg`]): factor 1.
    WithinPose,
    /// The residuals: the levels carry no within-pose scatter (all standard errors zero),
    /// so the covariance is scaled by `chi2 / dof` of the unweighted residuals.
    Residuals,
}

/// One fitted (or fixed) parameter with its standard deviation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ParameterStd {
    /// `"bias x"`, `"scale y"`, `"cross-axis x-y"` ...
    pub name: String,
    /// Estimate (unit in `unit`).
    pub value: f64,
    /// Standard deviation (unit in `unit`); 0 for a parameter the model does not fit.
    pub std: f64,
    /// `"sensor units"`, `"sensor units per g"` or `"1"` (dimensionless).
    pub unit: String,
    /// Standard deviation as the error it causes in a 1 g reading, g.
    pub std_g: f64,
    /// Whether the model fits it (`false`: fixed at 0, e.g. cross-axis in `scale`).
    pub fitted: bool,
}

/// A weakly determined parameter and what to record to fix it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct WeakParameter {
    /// Parameter name (as in [`ParameterStd::name`]).
    pub name: String,
    /// Its standard deviation, g-equivalent (dimensionless for cross-axis terms); `None`
    /// when the poses do not determine it at all.
    pub std_g: Option<f64>,
    /// The poses that would determine it.
    pub advice: String,
}

/// The predicted standard deviation of the calibrated norm `|K^-1 (A - b)|` over all
/// directions of gravity, mg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct NormErrorPrediction {
    /// Root mean square over the sphere (uniformly spread directions), mg.
    pub rms_mg: f64,
    /// Largest value over the sphere, mg.
    pub max_mg: f64,
    /// Direction (unit vector, calibrated frame) of the largest value.
    pub worst_direction: [f64; 3],
}

/// One candidate of a model choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ModelScore {
    /// The candidate model.
    pub model: NormModel,
    /// The standard deviation of the Gaussian prior on the cross-axis terms
    /// (dimensionless), when the candidate has one (full model only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_axis_prior_sd: Option<f64>,
    /// Log marginal likelihood (Laplace approximation, up to a constant shared by the
    /// candidates; larger is better), when the fit has within-pose weights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_evidence: Option<f64>,
    /// Leave-one-pose-out rms prediction error of the norm, mg; `None` when it could not
    /// be computed (see `note`).
    pub loo_rms_mg: Option<f64>,
    /// Its own predicted rms norm error over the sphere (from its covariance), mg, when it
    /// was fitted.
    pub predicted_rms_mg: Option<f64>,
    /// The score compared: max(`loo_rms_mg`, `predicted_rms_mg`), mg.
    pub score_mg: Option<f64>,
    /// Each pose's norm error predicted by the fit to the other poses, mg (empty when
    /// `loo_rms_mg` is `None`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loo_per_pose_mg: Vec<f64>,
    /// Why a figure is missing (too few poses, a left-out pose leaves it undetermined).
    pub note: Option<String>,
}

/// `"full"`, `"scale"`, or `"full, cross-axis prior 0.5 %"`.
fn model_label(model: NormModel, prior_sd: Option<f64>) -> String {
    match prior_sd {
        Some(sd) => format!("{}, cross-axis prior {} %", model.name(), sd * 100.0),
        None => model.name().to_string(),
    }
}

impl ModelScore {
    /// The candidate's name: the model, and its cross-axis prior when it has one
    /// (`"full, cross-axis prior 0.5 %"`).
    pub fn label(&self) -> String {
        model_label(self.model, self.cross_axis_prior_sd)
    }

    /// Whether this is the candidate that `choice` chose.
    pub fn is_chosen(&self, choice: &ModelChoice) -> bool {
        self.model == choice.chosen && self.cross_axis_prior_sd == choice.chosen_prior_sd
    }
}

impl FitQuality {
    /// The fitted model's name with its cross-axis prior, when it has one (`"full"`,
    /// `"full, cross-axis prior 0.5 %"`).
    pub fn model_label(&self) -> String {
        model_label(self.model, self.cross_axis_prior_sd)
    }
}

impl ModelChoice {
    /// The chosen candidate's name (see [`ModelScore::label`]).
    pub fn label(&self) -> String {
        model_label(self.chosen, self.chosen_prior_sd)
    }
}

/// How the model was chosen: each candidate's leave-one-pose-out and sphere figures (see
/// [`ModelSelection::Auto`](crate::solver::ModelSelection::Auto)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ModelChoice {
    /// The model used.
    pub chosen: NormModel,
    /// Its cross-axis prior's standard deviation, when it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen_prior_sd: Option<f64>,
    /// Every candidate with its figures.
    pub candidates: Vec<ModelScore>,
}

/// Why an iterative fit stopped: recorded in the calibration (JSON `termination`).
///
/// # Example
/// ```
/// use twelve_pos::quality::Termination;
/// assert!(Termination::SmallCostChange.converged());
/// assert!(!Termination::IterationLimit.converged());
/// assert_eq!(serde_json::to_string(&Termination::SmallStep).unwrap(), "\"small-step\"");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Termination {
    /// The step fell below the step tolerance, relative to the parameters.
    SmallStep,
    /// The cost fell by less than the cost tolerance (relative), or by less than a gain
    /// that is statistically nothing (1e-9 in chi-square units for a weighted fit).
    SmallCostChange,
    /// The residuals are exactly zero.
    ZeroCost,
    /// No step lowered the cost (the damping reached its limit) while the last step was
    /// at rounding level: a minimum to machine precision.
    AtPrecision,
    /// No step lowered the cost, away from a minimum: not converged.
    Stalled,
    /// A step was not finite: not converged.
    NonFiniteStep,
    /// The iteration limit was reached: not converged.
    IterationLimit,
}

impl Termination {
    /// Whether the fit converged (the first four reasons).
    pub fn converged(self) -> bool {
        matches!(
            self,
            Self::SmallStep | Self::SmallCostChange | Self::ZeroCost | Self::AtPrecision
        )
    }

    /// The reason in words, as in the JSON (`small-cost-change`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::SmallStep => "small-step",
            Self::SmallCostChange => "small-cost-change",
            Self::ZeroCost => "zero-cost",
            Self::AtPrecision => "at-precision",
            Self::Stalled => "stalled",
            Self::NonFiniteStep => "non-finite-step",
            Self::IterationLimit => "iteration-limit",
        }
    }
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Everything known about how good an orientation-free calibration is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct FitQuality {
    /// The fitted model.
    pub model: NormModel,
    /// Number of poses.
    pub poses: usize,
    /// Degrees of freedom of the residuals (poses - fitted parameters; with a cross-axis
    /// prior, poses - 6, the prior standing in for three poses).
    pub dof: usize,
    /// With a cross-axis prior, the degrees of freedom the residuals actually have: the
    /// poses less the trace of the hat matrix (a wide prior leaves the cross-axis terms to
    /// the poses, so about `poses - 9`; a narrow one about `poses - 6`). The chi-square
    /// is about this, not [`Self::dof`], when the poses scatter as stated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof_effective: Option<f64>,
    /// Weighted residual sum of squares, with the fit's weights (the extra per-pose
    /// error included: about `dof` whenever there is one).
    pub chi2: f64,
    /// Where the covariance's noise scale comes from.
    pub noise_source: NoiseSource,
    /// Factor applied to the within-pose standard deviations (1 or sqrt(chi2 / dof)).
    pub noise_scale: f64,
    /// Condition number of the column-normalised weighted Jacobian at the solution.
    pub jacobian_condition: f64,
    /// The nine parameters with standard deviations.
    pub parameters: Vec<ParameterStd>,
    /// Predicted norm error over the sphere.
    pub predicted_norm_error: NormErrorPrediction,
    /// Weakly determined parameters (of the full model, also when `scale` was chosen).
    pub weak: Vec<WeakParameter>,
    /// The model choice, when the model was chosen automatically.
    pub model_choice: Option<ModelChoice>,
    /// The standard deviation of the Gaussian prior on the three cross-axis terms
    /// (dimensionless; 0.01 is 1 % cross-axis sensitivity), when the fit used one: the
    /// parameters, their covariance and the predicted norm error are then the posterior's,
    /// so a cross-axis term that no pose determines is uncertain by the prior's width, not
    /// by zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_axis_prior_sd: Option<f64>,
    /// The error each pose carries beyond its within-pose scatter, mg (standard deviation
    /// of the norm): placement, settling, temperature, model misfit, estimated from the
    /// residuals (`sum r_i^2 / (s_i^2 + e^2) = dof`, Paule-Mandel) and included in the
    /// covariance and every stated error; 0 when the residuals are within the within-pose
    /// scatter. With few spare poses the stated figure is wider than the fitted one (see
    /// [`Self::extra_pose_sd_fitted_mg`]).
    #[serde(default)]
    pub extra_pose_sd_mg: f64,
    /// The extra per-pose error the fit estimated and weighted the poses with, mg, when the
    /// stated one ([`Self::extra_pose_sd_mg`]) is wider: the estimate from `dof` spare
    /// poses is stated as the root of `sum r_i^2 / (s_i^2 + e^2) = max(dof - 2, 1)`, so
    /// that a new pose's error, which then has a Student-t spread, is within the stated
    /// one on average (orientation-free solver).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extra_pose_sd_fitted_mg: Option<f64>,
    /// How much larger than stated the error per pose may be, at 95 % confidence
    /// (dimensionless, at least 1): the largest extra per-pose error the residuals allow
    /// (their chi-square at its 5 % quantile) over the stated one, as the rms over the
    /// poses of the ratio of the per-pose errors. The stated error rests on the fit's
    /// spare poses: 1.03-1.45 on the MPU-9150 sessions (13 of them), 1.6-1.9 with 3-5,
    /// where a session's stated error can be several times too small by chance (in
    /// `sensors_unlike_ours.rs` the truth is beyond the bound in 6 and 7 of 100
    /// sessions, as a 95 % bound should be). `None` without within-pose
    /// scatter or spare poses (orientation-free solver).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stated_error_upper_factor_95: Option<f64>,
    /// Fitted parameters `[b_x, b_y, b_z, L00, L10, L11, L20, L21, L22]` in the
    /// lower-triangular frame (bias in sensor units, `L` in g per sensor unit).
    pub theta: [f64; 9],
    /// Their covariance, row-major (zero rows and columns for fixed parameters).
    pub covariance: [[f64; 9]; 9],
    /// Rotation from the lower-triangular frame to the frame of the returned model
    /// (identity unless aligned to references).
    pub rotation: [[f64; 3]; 3],
}

pub(crate) type Theta = SVector<f64, 9>;
pub(crate) type Cov = SMatrix<f64, 9, 9>;

/// `L` from the parameter vector.
pub(crate) fn lower(theta: &Theta) -> Matrix3<f64> {
    Matrix3::new(
        theta[3], 0.0, 0.0, theta[4], theta[5], 0.0, theta[6], theta[7], theta[8],
    )
}

/// The lower-triangular entries of `L` in parameter order (index 3..9 of theta).
pub(crate) const L_ENTRIES: [(usize, usize); 6] = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];

/// Gradient of the calibrated norm `|L (A - b)|` with respect to theta, for a reading
/// `a`: `d n / d b = -L^T v / n`, `d n / d L_pq = v_p u_q / n` with `u = a - b`, `v = L u`.
pub(crate) fn norm_gradient(theta: &Theta, a: &Vector3<f64>) -> (f64, Theta) {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let l = lower(theta);
    let u = a - b;
    let v = l * u;
    let n = v.norm();
    let gb = -(l.transpose() * v) / n;
    let mut g = Theta::zeros();
    for k in 0..3 {
        g[k] = gb[k];
    }
    for (c, (p, q)) in L_ENTRIES.iter().enumerate() {
        g[3 + c] = v[*p] * u[*q] / n;
    }
    (n, g)
}

/// `count` directions spread uniformly over the sphere (Fibonacci lattice).
pub fn sphere_directions(count: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            Vector3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

impl FitQuality {
    fn theta(&self) -> Theta {
        Theta::from_column_slice(&self.theta)
    }

    fn cov(&self) -> Cov {
        Cov::from_fn(|i, j| self.covariance[i][j])
    }

    /// Predicted standard deviation (g) of the calibrated norm when gravity is along the
    /// unit vector `direction`, given in the frame of the returned model.
    ///
    /// # Example
    /// ```
    /// # use accel_model::{ErrorModel, sim::random_rotations};
    /// # use nalgebra::Vector3;
    /// # use rand::{SeedableRng, rngs::StdRng};
    /// # use twelve_pos::{Level, solver::{OrientationFree, Solver}};
    /// # let mut rng = StdRng::seed_from_u64(4);
    /// let levels: Vec<Level> = random_rotations(20, &mut rng).iter()
    ///     .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 400))
    ///     .collect();
    /// let cal = OrientationFree::default().solve(&levels)?;
    /// let q = cal.quality.as_ref().unwrap();
    /// let sd = q.norm_error_std(&Vector3::z());
    /// assert!(sd > 0.0 && sd < 1e-3); // below 1 mg with 0.1 mg per pose
    /// # Ok::<(), twelve_pos::Error>(())
    /// ```
    pub fn norm_error_std(&self, direction: &Vector3<f64>) -> f64 {
        let r = Matrix3::from_fn(|i, j| self.rotation[i][j]);
        norm_std(&self.theta(), &self.cov(), &(r.transpose() * direction))
    }
}

/// Standard deviation of the norm at direction `d` (lower-triangular frame), given
/// `L^-1`.
fn norm_std_with(theta: &Theta, l_inv: &Matrix3<f64>, cov: &Cov, d: &Vector3<f64>) -> f64 {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let (_, g) = norm_gradient(theta, &(b + l_inv * d.normalize()));
    (g.transpose() * cov * g)[(0, 0)].max(0.0).sqrt()
}

/// [`norm_std_with`] computing `L^-1`; infinite when `L` is singular.
pub(crate) fn norm_std(theta: &Theta, cov: &Cov, d: &Vector3<f64>) -> f64 {
    lower(theta)
        .try_inverse()
        .map_or(f64::INFINITY, |l_inv| norm_std_with(theta, &l_inv, cov, d))
}

/// Predicted norm error over 2000 directions of the sphere.
pub(crate) fn predict_norm_error(theta: &Theta, cov: &Cov) -> NormErrorPrediction {
    let dirs = sphere_directions(2000);
    let Some(l_inv) = lower(theta).try_inverse() else {
        // Not reached for a fitted model (its K exists); kept finite for the JSON file.
        return NormErrorPrediction {
            rms_mg: f64::MAX,
            max_mg: f64::MAX,
            worst_direction: [0.0, 0.0, 1.0],
        };
    };
    let mut sum = 0.0;
    let mut worst = (0.0, Vector3::z());
    for d in &dirs {
        let s = norm_std_with(theta, &l_inv, cov, d);
        sum += s * s;
        if s > worst.0 {
            worst = (s, *d);
        }
    }
    NormErrorPrediction {
        rms_mg: (sum / dirs.len() as f64).sqrt() * 1e3,
        max_mg: worst.0 * 1e3,
        worst_direction: worst.1.into(),
    }
}

const AXES: [char; 3] = ['x', 'y', 'z'];

/// The parameter table: bias, scale and cross-axis terms with standard deviations.
pub(crate) fn parameter_table(theta: &Theta, cov: &Cov, model: NormModel) -> Vec<ParameterStd> {
    let l = lower(theta);
    let free = model.free();
    let sd = |k: usize| cov[(k, k)].max(0.0).sqrt();
    // Linear propagation g^T C g for a function of theta with gradient g.
    let prop = |g: &Theta| (g.transpose() * cov * g)[(0, 0)].max(0.0).sqrt();
    let mut out = Vec::with_capacity(9);
    for i in 0..3 {
        let col = l.column(i).norm();
        out.push(ParameterStd {
            name: format!("bias {}", AXES[i]),
            value: theta[i],
            std: sd(i),
            unit: "sensor units".into(),
            std_g: sd(i) * col,
            fitted: true,
        });
    }
    let diag = [3, 5, 8];
    for i in 0..3 {
        let lii = theta[diag[i]];
        let s = sd(diag[i]);
        out.push(ParameterStd {
            name: format!("scale {}", AXES[i]),
            value: 1.0 / lii,
            std: s / (lii * lii),
            unit: "sensor units per g".into(),
            std_g: s / lii.abs(),
            fitted: true,
        });
    }
    // cross-axis i-j = L_ji / L_jj: (index of L_ji, index of L_jj).
    let cross = [((0, 1), 4, 5), ((0, 2), 6, 8), ((1, 2), 7, 8)];
    for ((i, j), k_off, k_diag) in cross {
        let mut g = Theta::zeros();
        g[k_off] = 1.0 / theta[k_diag];
        g[k_diag] = -theta[k_off] / (theta[k_diag] * theta[k_diag]);
        let s = prop(&g);
        out.push(ParameterStd {
            name: format!("cross-axis {}-{}", AXES[i], AXES[j]),
            value: theta[k_off] / theta[k_diag],
            std: s,
            unit: "1".into(),
            std_g: s,
            fitted: free.contains(&k_off),
        });
    }
    out
}

/// A fitted parameter is weak when its g-equivalent standard deviation exceeds this
/// multiple of the median over the fitted parameters (and [`WEAK_FLOOR_G`]).
///
/// On a well-spread design the nine g-equivalent deviations lie within a factor of about
/// 1.5 of their median (measured on the 30-random-pose log of `tests/hand_placed.rs`:
/// 0.64-1.46x); on the consumer sessions of `tests/consumer_sessions.rs` the x-y term
/// stands out by 10-100x.
pub const WEAK_FACTOR: f64 = 3.0;

/// Below this g-equivalent standard deviation (0.1 mg) no parameter is called weak,
/// whatever the ratio.
pub const WEAK_FLOOR_G: f64 = 1e-4;

/// The weakly determined fitted parameters, with what to record.
pub(crate) fn weak_parameters(table: &[ParameterStd]) -> Vec<WeakParameter> {
    let mut fitted: Vec<f64> = table.iter().filter(|p| p.fitted).map(|p| p.std_g).collect();
    if fitted.is_empty() {
        return Vec::new();
    }
    let median = crate::prefilter::median_in_place(&mut fitted);
    table
        .iter()
        .filter(|p| p.fitted && p.std_g > WEAK_FACTOR * median && p.std_g > WEAK_FLOOR_G)
        .map(|p| WeakParameter {
            name: p.name.clone(),
            std_g: Some(p.std_g),
            advice: advice_for(&p.name),
        })
        .collect()
}

/// What to record to determine parameter `name`.
pub(crate) fn advice_for(name: &str) -> String {
    let axes: Vec<char> = name.chars().filter(|c| AXES.contains(c)).collect();
    if name.starts_with("cross-axis") && axes.len() >= 2 {
        let (i, j) = (axes[axes.len() - 2], axes[axes.len() - 1]);
        format!(
            "add poses tilted between +{i} and +{j} (and -{i}/+{j}): {i} and {j} both about 45 deg \
             from vertical, e.g. the board resting on an edge"
        )
    } else if let Some(&i) = axes.last() {
        format!("add poses with the {i} axis pointing up and down")
    } else {
        "add poses in more directions".into()
    }
}

pub(crate) fn cov_rows(c: &Cov) -> [[f64; 9]; 9] {
    std::array::from_fn(|i| std::array::from_fn(|j| c[(i, j)]))
}

impl FitQuality {
    /// The parameter table, one line per parameter with its unit and effect at 1 g.
    fn write_parameters(&self, o: &mut String) {
        w!(o, "parameters (lower-triangular frame):");
        for p in &self.parameters {
            if p.fitted {
                w!(
                    o,
                    "  {:15} {:+.6e} +- {:.2e} {:20} ({:.3} mg at 1 g)",
                    p.name,
                    p.value,
                    p.std,
                    p.unit,
                    p.std_g * 1e3
                );
            } else {
                w!(
                    o,
                    "  {:15} not fitted (model {})",
                    p.name,
                    self.model.name()
                );
            }
        }
    }
}

/// The automatic model choice: the chosen candidate, then every candidate's scores.
fn write_model_choice(choice: &ModelChoice, o: &mut String) {
    w!(
        o,
        "model choice (auto, by the evidence): {}",
        choice.label()
    );
    for c in &choice.candidates {
        let f = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3} mg"));
        let e = c
            .log_evidence
            .map_or(String::new(), |e| format!(", log-evidence {e:.1}"));
        w!(
            o,
            "  {:5}: leave-one-pose-out rms {}, predicted rms {}, score {}{e}{}",
            c.label(),
            f(c.loo_rms_mg),
            f(c.predicted_rms_mg),
            f(c.score_mg),
            c.note.as_ref().map_or(String::new(), |n| format!(" ({n})"))
        );
    }
    if choice.chosen == NormModel::Scale {
        w!(
            o,
            "  note: the scale model's predicted figure leaves out the cross-axis terms it does not fit; its leave-one-out figure includes them at the recorded poses"
        );
    }
}

impl std::fmt::Display for FitQuality {
    /// Report lines: model, noise scale and its source, extra per-pose error, the
    /// parameter table with units, the predicted norm error and the model choice.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut o = String::new();

        let source = match self.noise_source {
            NoiseSource::WithinPose if self.extra_pose_sd_mg > 0.0 => {
                "within-pose scatter and the extra error per pose below"
            }
            NoiseSource::WithinPose => "within-pose scatter (residuals consistent with it)",
            NoiseSource::Residuals => "residuals (larger than the within-pose scatter allows)",
        };
        let dof = match self.dof_effective {
            Some(e) => format!("{} dof, {e:.1} effective with the prior", self.dof),
            None => format!("{} dof", self.dof),
        };
        w!(
            o,
            "model {} ({} poses, {dof}, chi-square {:.2}); noise scale from the {source}, factor {:.2}",
            self.model_label(),
            self.poses,
            self.chi2,
            self.noise_scale
        );
        match self.extra_pose_sd_fitted_mg {
            Some(fitted) if self.extra_pose_sd_mg > 0.0 => w!(
                o,
                "extra error per pose {:.3} mg beyond its within-pose scatter (settling, temperature, the hand, model misfit), in every stated error; fitted {fitted:.3} mg (in the weights), widened for a fit with {:.1} degrees of freedom",
                self.extra_pose_sd_mg,
                self.dof_effective.unwrap_or(self.dof as f64)
            ),
            _ if self.extra_pose_sd_mg > 0.0 => w!(
                o,
                "extra error per pose {:.3} mg beyond its within-pose scatter (settling, temperature, the hand, model misfit), in the weights and every stated error",
                self.extra_pose_sd_mg
            ),
            _ => {}
        }
        self.write_parameters(&mut o);
        let e = &self.predicted_norm_error;
        w!(
            o,
            "predicted norm error over the sphere (1 sigma, from the parameter covariance): rms {:.3} mg, largest {:.3} mg towards ({:+.2}, {:+.2}, {:+.2})",
            e.rms_mg,
            e.max_mg,
            e.worst_direction[0],
            e.worst_direction[1],
            e.worst_direction[2]
        );
        if let Some(k) = self.stated_error_upper_factor_95 {
            w!(
                o,
                "the stated errors rest on {:.1} spare poses: at 95 % confidence the error per pose is at most {k:.2}x the stated{}",
                self.dof_effective.unwrap_or(self.dof as f64),
                if k > 1.5 {
                    " (record more poses for a firmer figure)"
                } else {
                    ""
                }
            );
        }
        if let Some(choice) = &self.model_choice {
            write_model_choice(choice, &mut o);
        }
        f.write_str(&o)
    }
}

impl std::fmt::Display for NormModel {
    /// `full` or `scale` ([`NormModel::name`]).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for NormModel {
    type Err = crate::Error;

    /// `full` or `scale`, any case.
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        [NormModel::Full, NormModel::Scale]
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                crate::Error::Export(crate::ExportError::InvalidFormat {
                    name: s.to_string(),
                    known: "full, scale".into(),
                })
            })
    }
}
