//! One norm model fitted and turned into a checked calibration.

use super::*;
use crate::SolveError;

impl OrientationFree {
    /// One model fitted with an optional Gaussian prior (standard deviation, dimensionless)
    /// on the cross-axis terms (full model only), checked and turned into a calibration.
    pub(super) fn solve_with_prior(
        &self,
        levels: &[Level],
        model: NormModel,
        prior: Option<f64>,
    ) -> Result<Calibration, Error> {
        self.solve_with_extra(levels, model, prior, None, false)
    }

    /// [`Self::solve_with_prior`] with the extra per-pose variance (g^2) fixed instead of
    /// estimated (`fixed_extra`, `None`: estimated); with `state`, the extra error is
    /// stated for the spare poses it was fitted from ([`stated_extra_variance`]) in the
    /// covariance and the error stated for a new pose, not in the fit, whose weights and
    /// chi-square keep the fitted one. The automatic choice scores its candidates
    /// unstated (their evidence is the fit's) and states the one it chose.
    pub(super) fn solve_with_extra(
        &self,
        levels: &[Level],
        model: NormModel,
        prior: Option<f64>,
        fixed_extra: Option<f64>,
        state: bool,
    ) -> Result<Calibration, Error> {
        let prior = prior.filter(|_| model == NormModel::Full);
        let p = levels.len();
        let needed = needed_poses(model, prior);
        if p < needed {
            return Err(too_few(model, needed, p));
        }
        let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
        let (fit, w, extra) = self.fit(levels, &a, model, prior, fixed_extra)?;
        let theta = fit.theta;
        let unit = vec![1.0; p];
        let wv = w.as_deref().unwrap_or(&unit);
        // Without within-pose weights the prior was not applied (its scale is chi-square).
        let prior = prior.filter(|_| w.is_some());
        let dof = p.saturating_sub(needed_poses(model, prior));
        // Directions for messages (the spread of the poses under the fitted parameters).
        let dirs0 = directions(&theta, &a);
        // The extra error stated for a new pose (wider than the fitted one, when the
        // spare poses are few) goes into the covariance's weights.
        let nu = effective_dof(&fit, wv, model, prior);
        let Stated {
            extra,
            weights: stated_w,
            fitted_extra,
            upper_95,
        } = stated(&fit, w.as_deref(), extra, nu, state);
        let Covariance {
            cond,
            cov,
            mut chi2,
            noise_source,
            s2,
        } = covariance(
            &fit,
            stated_w.as_deref().unwrap_or(wv),
            w.is_some(),
            model,
            prior,
            dof,
            &dirs0,
        )?;
        if stated_w.is_some() {
            chi2 = weighted_cost(&fit.r, wv);
        }
        let dof_effective = prior.map(|_| nu);
        usable(&fit, w.as_deref(), &cov, model, &dirs0, cond)?;
        self.calibration(
            levels,
            &a,
            Solved {
                theta,
                cov,
                model,
                dof,
                dof_effective,
                chi2,
                noise_source,
                s2,
                cond,
                prior,
                extra,
                fitted_extra,
                upper_95,
                residuals: fit.r,
                iterations: fit.iterations,
                termination: fit.termination,
            },
        )
    }

    /// [`fit_model`] from the data's initial guess, its failure a solver error.
    fn fit(
        &self,
        levels: &[Level],
        a: &[Vector3<f64>],
        model: NormModel,
        prior: Option<f64>,
        fixed_extra: Option<f64>,
    ) -> Result<(Fit, Option<Vec<f64>>, f64), Error> {
        fit_model(
            initial_guess(a),
            levels,
            model,
            self.limits,
            prior,
            fixed_extra,
        )
        .map_err(|reason| {
            Error::Solve(SolveError::SolverFailed {
                solver: "orientation-free",
                reason,
            })
        })
    }

    /// The calibration of a solved fit: signs fixed, `K` from the lower-triangular
    /// `K^-1` (aligned to the references when asked and all poses have one), its sds and
    /// the fit quality.
    pub(super) fn calibration(
        &self,
        levels: &[Level],
        a: &[Vector3<f64>],
        solved: Solved,
    ) -> Result<Calibration, Error> {
        let Solved {
            mut theta,
            mut cov,
            model,
            ..
        } = solved;
        fix_signs(&mut theta, &mut cov);
        let table = quality::parameter_table(&theta, &cov, model);
        let l = lower(&theta);
        let bias = Vector3::new(theta[0], theta[1], theta[2]);
        let mut rotation = Matrix3::identity();
        if self.align && levels.iter().all(|lv| lv.reference.is_some()) {
            rotation = procrustes(
                &a.iter().map(|x| l * (x - bias)).collect::<Vec<_>>(),
                levels,
            );
        }
        // f_aligned = R L (A - b), so K = (R L)^-1 = L^-1 R^T.
        let l_inv = l
            .try_inverse()
            .ok_or(Error::Solve(SolveError::SolverFailed {
                solver: "orientation-free",
                reason: "fitted K^-1 is singular".into(),
            }))?;
        let k = l_inv * rotation.transpose();
        let model_fit = ErrorModel::new(bias, k)?;
        let k_std = matrix_std(&l_inv, &rotation, &cov);
        let mut cal = Calibration::bare(model_fit, self.name());
        cal.bias_std = Some(Vector3::from_fn(|i, _| cov[(i, i)].max(0.0).sqrt()));
        cal.matrix_std = Some(k_std);
        cal.norm_residuals = solved.residuals;
        cal.condition = Some(solved.cond);
        cal.iterations = Some(solved.iterations);
        cal.termination = Some(solved.termination);
        cal.quality = Some(FitQuality {
            model,
            poses: levels.len(),
            dof: solved.dof,
            dof_effective: solved.dof_effective,
            chi2: solved.chi2,
            noise_source: solved.noise_source,
            noise_scale: solved.s2.sqrt(),
            jacobian_condition: solved.cond,
            weak: quality::weak_parameters(&table),
            parameters: table,
            predicted_norm_error: quality::predict_norm_error(&theta, &cov),
            model_choice: None,
            cross_axis_prior_sd: solved.prior,
            extra_pose_sd_mg: solved.extra.sqrt() * 1e3,
            extra_pose_sd_fitted_mg: solved.fitted_extra.map(|v| v.sqrt() * 1e3),
            stated_error_upper_factor_95: solved.upper_95,
            theta: theta.into(),
            covariance: quality::cov_rows(&cov),
            rotation: crate::calibration::rows(&rotation),
        });
        Ok(cal)
    }
}

/// A fit that can be stated: every parameter determined (checked first, since an
/// undetermined one is also the usual reason for non-convergence), and converged.
fn usable(
    fit: &Fit,
    w: Option<&[f64]>,
    cov: &Cov,
    model: NormModel,
    dirs: &[Vector3<f64>],
    cond: f64,
) -> Result<(), Error> {
    reject_undetermined(
        &quality::parameter_table(&fit.theta, cov, model),
        fit.r.len(),
        dirs,
        cond,
    )?;
    if !fit.converged() {
        return Err(Error::Solve(SolveError::SolverFailed {
            solver: "orientation-free",
            reason: not_converged(fit, w),
        }));
    }
    Ok(())
}
