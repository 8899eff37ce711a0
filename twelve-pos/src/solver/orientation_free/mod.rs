//! The orientation-free (norm-only) solver, by concern: [`model`] (parameters,
//! residuals, geometry), [`fit`] (Levenberg-Marquardt), [`uncertainty`] (weights, extra
//! error, covariance), [`solve`] (one model to a calibration) and [`choice`] (the
//! automatic model choice).

use accel_model::ErrorModel;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::Solver;
use crate::quality::{
    self, Cov, FitQuality, ModelChoice, ModelScore, NoiseSource, NormModel, Termination, Theta,
    WeakParameter, lower,
};
use crate::{Calibration, Error, Level};

mod choice;
mod fit;
mod model;
mod solve;
#[cfg(test)]
mod tests;
mod uncertainty;

use choice::*;
pub use choice::{EVIDENCE_TIE, LOO_SWITCH};
use fit::*;
pub use model::geometry_condition;
use model::*;
use uncertainty::*;

/// Largest condition number of the column-normalised weighted Jacobian at the solution
/// that is accepted: beyond it the normal equations are not solvable to working precision
/// (double precision leaves about 16 - 2 log10(1e6) = 4 digits there). Exactly axis-aligned
/// poses give an infinite condition.
pub const MAX_JACOBIAN_CONDITION: f64 = 1e6;

/// Largest g-equivalent standard deviation of a fitted parameter that is accepted (0.05:
/// an error of 5 % of 1 g in a reading). Beyond it the parameter is not determined by the
/// poses but by their noise: typical MEMS cross-axis terms are below 2 %, so such an
/// estimate carries no information. Measured with the full model (the largest deviation
/// of a fit): the paper's twelve positions placed exactly, 2 mg noise, 2000 samples each:
/// 0.8-1.6 (5 sessions); 20 poses within 20 deg: 0.5-10, or a singular Jacobian; the
/// consumer sessions of `tests/consumer_sessions.rs`: x-y term 3.5e-3 to 3.6e-2 (median
/// 1.0e-2) in 196 of 200, above the limit (5.2e-2 to 0.25) in 4, every other parameter
/// below 3e-3.
pub const MAX_PARAMETER_STD: f64 = 0.05;

/// Which norm model(s) an [`OrientationFree`] fit uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ModelSelection {
    /// The full model with a Gaussian prior on its three cross-axis terms, the prior's
    /// width chosen by the evidence (the marginal likelihood, Laplace approximation) among
    /// 0.2, 0.5, 1, 2 and 5 %, with the scale model as width 0 (default; a candidate whose
    /// evidence is within [`EVIDENCE_TIE`] of the best and whose leave-one-pose-out error
    /// is a third smaller, [`LOO_SWITCH`], takes its place). The posterior
    /// covariance carries the prior, so a term no pose determines is uncertain by the
    /// prior's width. Every candidate, the prior-free full model too, is also scored by
    /// its leave-one-pose-out and predicted rms norm errors (reported in
    /// [`ModelChoice`](crate::quality::ModelChoice); they choose only when the levels carry
    /// no within-pose scatter, which the evidence needs). Every candidate's evidence is
    /// computed with one extra per-pose error, that of the most flexible fit (the plain
    /// full model, else the widest prior), so that a model cannot hide its misfit in a
    /// larger extra error of its own; the chosen candidate is then reported with its own.
    /// A prior model needs the scale model's poses only (the prior stands in for three).
    /// Measured: on the simulated consumer sessions (no pose between x and y) 0.96 mg over
    /// the sphere, against 1.60 mg for the former larger-of-the-two-scores rule and 3.56 mg
    /// for the plain full model; on the five real 22-pose MPU-9150 sessions within 1 % of
    /// the plain full model, and on their first 12-16 poses 0.92x the better plain fit in
    /// geometric mean, 1.30x at worst (README, section 4b). Needs one pose more than the
    /// scale model has parameters.
    #[default]
    Auto,
    /// Fit this model.
    Fixed(NormModel),
}

/// Orientation-free calibration for hand-placed poses (Levenberg-Marquardt on the
/// gravity norm): find `b` and `K` such that every still pose satisfies
/// `|K^-1 (A_i - b)| = 1 g`, without knowing the orientations.
///
/// **Frame.** Norms cannot see a rotation of the calibrated frame, so `K^-1` is fitted as
/// a lower-triangular `L` with positive diagonal (9 parameters: bias + 6): the calibrated
/// x axis is the sensor's x sensing direction, y lies in the plane of the x and y sensing
/// directions, z completes a right-handed orthogonal frame. When every level has a known
/// reference (a static CSV with a position table), the frame is then rotated onto the
/// references by Procrustes (Kabsch, SVD), so that `K` is comparable with the other solvers;
/// switch off with [`with_alignment(false)`](Self::with_alignment).
///
/// **Models** ([`ModelSelection`]): `full` (bias + lower-triangular `L`, 9 parameters,
/// optionally with a cross-axis prior: [`with_cross_axis_prior`](Self::with_cross_axis_prior)),
/// `scale` (bias + diagonal `L`, 6), or `auto` (default): the full model with a prior
/// whose width the evidence chooses (see [`ModelSelection::Auto`]).
///
/// **Weights.** Each pose's norm residual is weighted by its standard deviation: the
/// level's standard error propagated through the norm, and, when the residuals exceed
/// that scatter beyond chance (their chi-square above its 90 % quantile), an extra error
/// per pose estimated from them (placement, settling, temperature, model misfit; see
/// [`FitQuality::extra_pose_sd_mg`](crate::quality::FitQuality)). The fit runs unweighted
/// first, then weighted from there. **Uncertainty**: covariance `(J^T W J + P)^-1` (`P`
/// the prior's information), propagated to `K`, to the norm over the sphere, and to the
/// named parameters of [`FitQuality`](crate::quality::FitQuality); without within-pose
/// scatter (all standard errors zero) the residuals set the scale instead
/// ([`NoiseSource::Residuals`](crate::quality::NoiseSource)).
///
/// **Refusals.** Uncertainty decides, not a fixed geometry cap: a fit is refused only when
/// its Jacobian is singular to working precision ([`MAX_JACOBIAN_CONDITION`]) or a fitted
/// parameter's standard deviation exceeds [`MAX_PARAMETER_STD`]. Weakly determined
/// parameters below that are reported in [`FitQuality::weak`](crate::quality::FitQuality)
/// with the poses that would fix them.
///
/// **Initial guess** from the data: an axis-aligned ellipsoid fitted by linear least
/// squares (centre = bias, semi-axes = scales), falling back to the mean and RMS radius.
/// **Convergence**: relative cost change < 1e-14 or step < 1e-12 relative, within 200
/// iterations; otherwise [`SolveError::SolverFailed`](crate::SolveError::SolverFailed).
///
/// # Errors
/// Fewer poses than the model needs ([`SolveError::TooFewPositions`](crate::SolveError::TooFewPositions); record 12 or more), poses
/// that do not determine the parameters ([`SolveError::DegenerateDesign`](crate::SolveError::DegenerateDesign) with the condition
/// number and the undetermined parameter), no convergence ([`SolveError::SolverFailed`](crate::SolveError::SolverFailed)).
///
/// # Example
/// ```
/// use accel_model::sim::random_rotations;
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use twelve_pos::{Level, solver::{OrientationFree, Solver}};
/// // 15 poses of an ideal sensor (output in g), 0.1 mg standard error per level.
/// let levels: Vec<Level> = random_rotations(15, &mut StdRng::seed_from_u64(1)).iter()
///     .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
///     .collect();
/// let cal = OrientationFree::default().solve(&levels)?;
/// assert!(cal.model.bias().norm() < 1e-9);
/// let q = cal.quality.unwrap();
/// println!("predicted norm error {:.3} mg rms, model {}", q.predicted_norm_error.rms_mg, q.model.name());
/// # Ok::<(), twelve_pos::Error>(())
/// ```
///
/// # References
/// D. Tedaldi, A. Pretto, E. Menegatti, "A robust and easy to implement method for IMU
/// calibration without external equipments", ICRA 2014.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationFree {
    align: bool,
    limits: Limits,
    selection: ModelSelection,
    prior: Option<f64>,
}

impl Default for OrientationFree {
    fn default() -> Self {
        Self {
            align: true,
            limits: Limits {
                max_iterations: 200,
                step: 1e-12,
                cost: 1e-14,
            },
            selection: ModelSelection::Auto,
            prior: None,
        }
    }
}

impl OrientationFree {
    /// Whether to rotate the frame onto known references when every level has one
    /// (default true).
    #[must_use]
    pub fn with_alignment(mut self, align: bool) -> Self {
        self.align = align;
        self
    }

    /// Iteration limit of each Levenberg-Marquardt fit (default 200). A fit that
    /// reaches it records [`Termination::IterationLimit`] and is refused.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] for 0.
    ///
    /// # Example
    /// ```
    /// use twelve_pos::solver::OrientationFree;
    /// assert!(OrientationFree::default().with_max_iterations(50).is_ok());
    /// assert!(OrientationFree::default().with_max_iterations(0).is_err());
    /// ```
    pub fn with_max_iterations(mut self, n: usize) -> Result<Self, Error> {
        if n == 0 {
            return Err(Error::InvalidSetting {
                name: "max_iterations",
                value: 0.0,
                reason: "a fit needs at least one iteration".into(),
            });
        }
        self.limits.max_iterations = n;
        Ok(self)
    }

    /// Convergence tolerances of each Levenberg-Marquardt fit: a step below `step`
    /// relative to the parameters, or a cost that falls by less than `cost` relative
    /// (defaults 1e-12 and 1e-14; a weighted fit also stops when the cost falls by less
    /// than 1e-9 in chi-square units, which is statistically nothing). Which test
    /// stopped a fit is in [`Calibration::termination`].
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless each is finite, > 0 and < 1.
    ///
    /// # Example
    /// ```
    /// use twelve_pos::solver::OrientationFree;
    /// assert!(OrientationFree::default().with_tolerances(1e-10, 1e-12).is_ok());
    /// assert!(OrientationFree::default().with_tolerances(0.0, 1e-12).is_err());
    /// ```
    pub fn with_tolerances(mut self, step: f64, cost: f64) -> Result<Self, Error> {
        for (name, v) in [("step_tolerance", step), ("cost_tolerance", cost)] {
            crate::setting::positive(name, v)?;
            if v >= 1.0 {
                return Err(Error::InvalidSetting {
                    name,
                    value: v,
                    reason: "a relative tolerance is below 1".into(),
                });
            }
        }
        self.limits.step = step;
        self.limits.cost = cost;
        Ok(self)
    }

    /// Model selection (default [`ModelSelection::Auto`]).
    #[must_use]
    pub fn with_model(mut self, selection: ModelSelection) -> Self {
        self.selection = selection;
        self
    }

    /// A Gaussian prior of standard deviation `sd` (dimensionless: 0.01 is 1 %) on the
    /// three cross-axis terms of a fixed full model ([`ModelSelection::Fixed`] with
    /// [`NormModel::Full`]; ignored otherwise: `Auto` chooses its own width). Default none.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless finite and > 0.
    pub fn with_cross_axis_prior(mut self, sd: f64) -> Result<Self, Error> {
        self.prior = Some(crate::setting::positive("cross_axis_prior_sd", sd)?);
        Ok(self)
    }
}

impl Solver for OrientationFree {
    fn name(&self) -> &'static str {
        "orientation-free"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        match self.selection {
            ModelSelection::Auto => self.solve_auto(levels),
            ModelSelection::Fixed(model) => {
                self.solve_with_extra(levels, model, self.prior, None, true)
            }
        }
    }
}
