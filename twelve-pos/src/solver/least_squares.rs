use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector3, Vector4};

use super::{Solver, reference_residuals};
use crate::{Calibration, Error, Level, SolveError};

/// Largest condition number of the position design `[1, f_p^T]` accepted (cond of the
/// P x 4 matrix, not of its normal equations).
pub const MAX_DESIGN_CONDITION: f64 = 1e6;

/// How [`LeastSquares`] weights the levels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Weighting {
    /// Weight each level by its sample count: exactly ordinary least squares over every
    /// raw sample (the level means and spreads are sufficient statistics), with the noise
    /// variance pooled from within- and between-position scatter. The default.
    #[default]
    Count,
    /// Weight by `1 / std_error^2` per axis (generalised least squares using the
    /// prefilter's uncertainty); the covariance is inflated by the reduced chi-square when
    /// that exceeds 1 (Birge ratio).
    InverseVariance,
}

/// Linear least squares `A_p = b + K f_p` over any set of known positions (at least four
/// with non-coplanar references), solved per axis with a Householder QR.
///
/// Each row of `K` and component of `b` form an independent 4-parameter linear problem
/// with design rows `[1, f_p^T]`. For white noise of standard deviation sigma and `n`
/// samples per position this is the minimum-variance unbiased estimator: its covariance
/// `sigma^2 (X^T X)^-1` (X over all samples) is the Cramer-Rao bound; on the paper's twelve
/// positions that is `sigma / sqrt(12 n)` for the bias and `sigma / sqrt(4 n)` for `K`.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::{Level, solver::{LeastSquares, Solver}};
/// // Three positions in a plane through the origin and one more: fine.
/// let refs = [Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::x()];
/// let lv: Vec<Level> = refs.iter()
///     .map(|f| Level::from_mean(Some(*f), f * 2.0, Vector3::repeat(1e-3), 50)).collect();
/// let cal = LeastSquares::default().solve(&lv)?;
/// assert!((cal.model.matrix()[(0, 0)] - 2.0).abs() < 1e-12);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LeastSquares {
    weighting: Weighting,
}

impl LeastSquares {
    /// Least squares with the given weighting (default [`Weighting::Count`]).
    #[must_use]
    pub fn with_weighting(mut self, weighting: Weighting) -> Self {
        self.weighting = weighting;
        self
    }
}

impl Solver for LeastSquares {
    fn name(&self) -> &'static str {
        "least-squares"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        let refs: Vec<Vector3<f64>> = levels
            .iter()
            .enumerate()
            .map(|(p, l)| {
                l.reference
                    .ok_or(Error::Solve(SolveError::NoReference { position: p + 1 }))
            })
            .collect::<Result<_, _>>()?;
        if levels.len() < 4 {
            return Err(Error::Solve(SolveError::TooFewPositions {
                solver: self.name(),
                needed: 4,
                got: levels.len(),
                advice: "record at least four positions whose reference forces are not on one plane (e.g. the classic six)",
            }));
        }
        let condition = design_condition(&refs);
        if condition.is_nan() || condition > MAX_DESIGN_CONDITION {
            return Err(Error::Solve(SolveError::DegenerateDesign {
                condition,
                reason: "the reference forces lie on one plane (or repeat), so bias and K \
                         are not separable; add positions off that plane, e.g. the opposite \
                         face of each axis"
                    .into(),
            }));
        }
        let p = levels.len();
        let mut bias = Vector3::zeros();
        let mut k = Matrix3::zeros();
        let mut bias_std = Vector3::zeros();
        let mut k_std = Matrix3::zeros();
        let mut chi2 = Vector3::zeros();
        for axis in 0..3 {
            let (theta, std, c) = self.fit_axis(levels, &refs, axis)?;
            chi2[axis] = c;
            bias[axis] = theta[0];
            bias_std[axis] = std[0];
            for j in 0..3 {
                k[(axis, j)] = theta[j + 1];
                k_std[(axis, j)] = std[j + 1];
            }
        }
        let model = super::plausible::fitted_model(bias, k)?;
        let mut cal = Calibration::bare(model, self.name());
        cal.bias_std = Some(bias_std);
        cal.matrix_std = Some(k_std);
        cal.residuals = reference_residuals(&cal.model, levels);
        // Undefined (0/0) for noise-free levels; JSON has no NaN, so leave it out then.
        cal.chi2_reduced = (p > 4 && chi2.iter().all(|c| c.is_finite())).then_some(chi2);
        cal.condition = Some(condition);
        Ok(cal)
    }
}

impl LeastSquares {
    /// One axis' row `(b_i, K_i1, K_i2, K_i3)` by weighted least squares over the
    /// positions: the estimate, its standard deviations and the reduced chi-square of
    /// the between-position misfit (NaN with four positions).
    fn fit_axis(
        &self,
        levels: &[Level],
        refs: &[Vector3<f64>],
        axis: usize,
    ) -> Result<(Vector4<f64>, Vector4<f64>, f64), Error> {
        let p = levels.len();
        let row = |f: &Vector3<f64>, c: usize| if c == 0 { 1.0 } else { f[c - 1] };
        let w: Vec<f64> = levels
            .iter()
            .map(|l| match self.weighting {
                Weighting::Count => l.count as f64,
                Weighting::InverseVariance => l.std_error[axis].powi(-2),
            })
            .collect();
        if let Some(bad) = w.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(Error::InvalidSetting {
                name: "level weight",
                value: w[bad],
                reason: format!(
                    "level {} has a zero count or zero standard error on axis {axis}",
                    bad + 1
                ),
            });
        }
        let x = DMatrix::from_fn(p, 4, |r, c| w[r].sqrt() * row(&refs[r], c));
        let y = DVector::from_fn(p, |r, _| w[r].sqrt() * levels[r].mean[axis]);
        let rank_deficient = || {
            Error::Solve(SolveError::DegenerateDesign {
                condition: f64::INFINITY,
                reason: "weighted design is rank deficient".into(),
            })
        };
        let (sol, r) = super::lstsq::solve(x, y).ok_or_else(rank_deficient)?;
        let theta = Vector4::from_fn(|i, _| sol[i]);
        let r = Matrix4::from_fn(|i, j| r[(i, j)]);
        let r_inv = r.try_inverse().ok_or_else(rank_deficient)?;
        let cov_unit = r_inv * r_inv.transpose();
        // Weighted residual sum of squares between positions.
        let between: f64 = (0..p)
            .map(|q| {
                let fit = theta.dot(&Vector4::from_fn(|c, _| row(&refs[q], c)));
                w[q] * (levels[q].mean[axis] - fit).powi(2)
            })
            .sum();
        let (chi2, scale) = match self.weighting {
            Weighting::Count => {
                // Residual variance of OLS over all samples: within-position scatter
                // plus the between-position misfit, over N - 4 degrees of freedom.
                let n: f64 = levels.iter().map(|l| l.count as f64).sum();
                let within: f64 = levels
                    .iter()
                    .map(|l| (l.count.saturating_sub(1)) as f64 * l.spread[axis].powi(2))
                    .sum();
                let chi2 = if p > 4 {
                    // Between-position misfit against what the within scatter predicts.
                    let s2 = within / (n - p as f64).max(1.0);
                    between / ((p - 4) as f64 * s2)
                } else {
                    f64::NAN
                };
                let scale = if n > 4.0 {
                    (within + between) / (n - 4.0)
                } else {
                    0.0
                };
                (chi2, scale)
            }
            Weighting::InverseVariance => {
                let chi2 = if p > 4 {
                    between / (p - 4) as f64
                } else {
                    f64::NAN
                };
                (chi2, if chi2 > 1.0 { chi2 } else { 1.0 })
            }
        };
        let std = Vector4::from_fn(|i, _| (scale * cov_unit[(i, i)]).sqrt());
        Ok((theta, std, chi2))
    }
}

/// Condition number of the unweighted design `[1, f_p^T]` (sqrt of its normal matrix's).
pub(crate) fn design_condition(refs: &[Vector3<f64>]) -> f64 {
    let info: Matrix4<f64> = refs
        .iter()
        .map(|f| {
            let x = Vector4::new(1.0, f.x, f.y, f.z);
            x * x.transpose()
        })
        .sum();
    super::gram_condition(&info)
}
