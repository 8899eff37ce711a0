//! The Levenberg-Marquardt fit of one norm model, and the weighted fit that wraps it.

use super::*;

/// A weighted fit: the last accepted iterate and why it stopped.
pub(super) struct Fit {
    pub(super) theta: Theta,
    /// Unweighted norm residuals, g.
    pub(super) r: Vec<f64>,
    /// Unweighted Jacobian, P x 9.
    pub(super) jac: DMatrix<f64>,
    pub(super) iterations: usize,
    pub(super) termination: Termination,
}

impl Fit {
    /// Whether the convergence test was met (otherwise the last accepted iterate).
    pub(super) fn converged(&self) -> bool {
        self.termination.converged()
    }
}

/// When a Levenberg-Marquardt fit stops: at most `max_iterations` iterations; converged
/// when a step is below `step` relative to the parameters or the cost falls by less
/// than `cost` relative (see [`OrientationFree::with_tolerances`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Limits {
    pub(super) max_iterations: usize,
    pub(super) step: f64,
    pub(super) cost: f64,
}

/// One Levenberg-Marquardt step for the free parameters at `theta` (weights `w`, the
/// prior's pseudo-observations when given, damping `lambda`).
pub(super) fn lm_step(
    theta: &Theta,
    jac: &DMatrix<f64>,
    r: &[f64],
    w: &[f64],
    free: &[usize],
    prior: Option<f64>,
    lambda: f64,
) -> Theta {
    let (p, m) = (r.len(), free.len());
    // The prior adds three pseudo-observations of the cross-axis terms.
    let q = if prior.is_some() { 3 } else { 0 };
    // Augmented least squares [W J; sqrt(lambda) D] delta = [-W r; 0], D = column norms
    // (Marquardt scaling), solved by QR rather than the normal equations.
    let rows = prior.map(|sd| prior_rows(theta, sd));
    let prior_at = |i: usize| rows.as_ref().map(|r| &r[i - p]);
    let scale: Vec<f64> = free
        .iter()
        .map(|&k| {
            let data: f64 = (0..p).map(|i| (w[i] * jac[(i, k)]).powi(2)).sum();
            let known: f64 = rows.iter().flatten().map(|(_, g)| g[k] * g[k]).sum();
            (data + known).sqrt().max(1e-300)
        })
        .collect();
    let aug = DMatrix::from_fn(p + q + m, m, |i, k| {
        if i < p {
            w[i] * jac[(i, free[k])]
        } else if i < p + q {
            prior_at(i).map_or(0.0, |(_, g)| g[free[k]])
        } else if i - p - q == k {
            lambda.sqrt() * scale[k]
        } else {
            0.0
        }
    });
    let rhs = DVector::from_fn(p + q + m, |i, _| {
        if i < p {
            -w[i] * r[i]
        } else if i < p + q {
            prior_at(i).map_or(0.0, |(c, _)| -c)
        } else {
            0.0
        }
    });
    // A rank-deficient system gives a non-finite step, which ends the fit.
    let Some((delta, _)) = crate::solver::lstsq::solve(aug, rhs) else {
        return Theta::repeat(f64::NAN);
    };
    let mut step = Theta::zeros();
    for (k, &idx) in free.iter().enumerate() {
        step[idx] = delta[k];
    }
    step
}

/// Levenberg-Marquardt on the free parameters, minimising `sum (w_i r_i)^2`. Converged
/// when the cost changes by less than `limits.cost` relative or `abs_gain` absolute (for
/// a weighted cost, in chi-square units: a change of 1e-9 is statistically nothing, and
/// an exactly determined fit stalls at rounding level), or the step is below
/// `limits.step` relative.
pub(super) fn lm(
    theta0: Theta,
    a: &[Vector3<f64>],
    w: &[f64],
    free: &[usize],
    limits: Limits,
    abs_gain: f64,
    prior: Option<f64>,
) -> Result<Fit, String> {
    let p = a.len();
    let mut theta = theta0;
    let mut jac = DMatrix::<f64>::zeros(p, 9);
    let mut r = residuals(&theta, a, Some(&mut jac));
    let mut c = total_cost(&r, w, &theta, prior);
    if !c.is_finite() {
        return Err("the initial guess gives non-finite residuals".into());
    }
    let mut lambda: f64 = 1e-3;
    let mut iterations = 0;
    let fit = |theta, r, jac, iterations, termination| Fit {
        theta,
        r,
        jac,
        iterations,
        termination,
    };
    while iterations < limits.max_iterations {
        iterations += 1;
        let step = lm_step(&theta, &jac, &r, w, free, prior, lambda);
        if !step.iter().all(|v| v.is_finite()) {
            return Ok(fit(theta, r, jac, iterations, Termination::NonFiniteStep));
        }
        let trial = theta + step;
        let rt = residuals(&trial, a, None);
        let ct = total_cost(&rt, w, &trial, prior);
        if ct < c {
            let small_step = step.norm() <= limits.step * (theta.norm() + 1e-12);
            let small_gain = (c - ct) <= (limits.cost * c).max(abs_gain);
            theta = trial;
            r = residuals(&theta, a, Some(&mut jac));
            c = ct;
            lambda = (lambda / 3.0).max(1e-12);
            // The order of the tests fixes which reason is recorded when several hold.
            let reason = if small_step {
                Some(Termination::SmallStep)
            } else if small_gain {
                Some(Termination::SmallCostChange)
            } else if c == 0.0 {
                Some(Termination::ZeroCost)
            } else {
                None
            };
            if let Some(reason) = reason {
                return Ok(fit(theta, r, jac, iterations, reason));
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 {
                // No descent direction left: at a minimum to machine precision when the
                // last step was at rounding level.
                let at_minimum = step.norm() <= 1e-8 * (theta.norm() + 1e-12) || c <= abs_gain;
                let reason = if at_minimum {
                    Termination::AtPrecision
                } else {
                    Termination::Stalled
                };
                return Ok(fit(theta, r, jac, iterations, reason));
            }
        }
    }
    Ok(fit(theta, r, jac, iterations, Termination::IterationLimit))
}

pub(super) fn not_converged(fit: &Fit, w: Option<&[f64]>) -> String {
    let unit = vec![1.0; fit.r.len()];
    let c = weighted_cost(&fit.r, w.unwrap_or(&unit));
    format!(
        "Levenberg-Marquardt did not converge in {} iterations ({}, cost {c:.3e}); check that the levels are still poses of one sensor",
        fit.iterations, fit.termination
    )
}

/// Fits `model` to the level means: unweighted from the data's initial guess, then
/// weighted by the within-pose scatter. Returns the fit (converged or not: the caller
/// checks the design first, since a degenerate design is the usual reason for
/// non-convergence) and the weights (`None`: no within-pose scatter, unit weights).
/// `fixed_extra`: the extra per-pose variance (g^2) to use instead of estimating it from
/// the residuals (see [`with_extra_error`]); the automatic choice compares candidates
/// under one shared noise model this way.
pub(super) fn fit_model(
    start: Theta,
    levels: &[Level],
    model: NormModel,
    limits: Limits,
    prior: Option<f64>,
    fixed_extra: Option<f64>,
) -> Result<(Fit, Option<Vec<f64>>, f64), String> {
    let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
    let ones = vec![1.0; a.len()];
    // The unweighted start has no prior, so with a prior it fits the scale model (the
    // cross-axis terms stay where `start` has them) and the prior brings them in below.
    // A prior-free full start would wander along any cross-axis term the poses do not
    // determine (two-plane sessions: x-y; measured: leave-one-out refits that did not
    // converge in 200 iterations, which took every prior out of the automatic choice),
    // and with fewer poses than the full model has parameters it is undetermined.
    let start_model = if a.len() < model.parameters() || prior.is_some() {
        NormModel::Scale
    } else {
        model
    };
    // Unweighted residuals are in g: 1e-10 g per pose is below anything physical.
    let first = lm(
        start,
        &a,
        &ones,
        start_model.free(),
        limits,
        1e-20 * a.len() as f64,
        None,
    )?;
    let Some(w) = weights(&pose_sigmas(&first.theta, levels)) else {
        return Ok((first, None, 0.0));
    };
    if !first.converged() {
        return Ok((first, Some(w), 0.0));
    }
    // A fixed extra variance joins the weights once; otherwise it is estimated below.
    let tau2 = fixed_extra.map_or(0.0, |t| t.max(0.0));
    let w: Vec<f64> = if tau2 > 0.0 {
        w.iter()
            .map(|w| 1.0 / (1.0 / (w * w) + tau2).sqrt())
            .collect()
    } else {
        w
    };
    // The prior is in units of the weighted cost (chi-square), so it joins here; the
    // unweighted start (residuals in g) is the prior-free fit.
    let fit = lm(first.theta, &a, &w, model.free(), limits, 1e-9, prior)?;
    if fixed_extra.is_some() {
        return Ok((fit, Some(w), tau2));
    }
    let dof = |fit: &Fit, w: &[f64]| effective_dof(fit, w, model, prior);
    with_extra_error(fit, w, dof, |theta, w| {
        lm(theta, &a, w, model.free(), limits, 1e-9, prior)
    })
}
