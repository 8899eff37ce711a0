//! The weights, the extra per-pose error, the noise scale and the parameter covariance
//! of a fit.

use super::*;
use crate::SolveError;

/// Standard deviation (g) of each pose's norm from its level's standard errors
/// ([`Level::norm_std_error`]).
pub(super) fn pose_sigmas(theta: &Theta, levels: &[Level]) -> Vec<f64> {
    levels
        .iter()
        .map(|lv| {
            // The gradient with respect to theta: its first three entries, d|f|/db, are
            // minus the gradient with respect to the reading (the rest are the matrix
            // entries', which no reading error moves).
            let (_, g) = quality::norm_gradient(theta, &lv.mean);
            lv.norm_std_error(&Vector3::new(g[0], g[1], g[2]))
        })
        .collect()
}

/// Weights `1 / sigma_i`, with sigma floored at 1e-3 of the median (one pose with an
/// all-identical level must not take the whole fit); `None` when no level carries a
/// within-pose scatter (all standard errors zero).
pub(super) fn weights(sigmas: &[f64]) -> Option<Vec<f64>> {
    let mut ok: Vec<f64> = sigmas
        .iter()
        .copied()
        .filter(|s| s.is_finite() && *s > 0.0)
        .collect();
    if ok.is_empty() {
        return None;
    }
    let floor = 1e-3 * crate::prefilter::median_in_place(&mut ok);
    Some(
        sigmas
            .iter()
            .map(|&s| 1.0 / if s.is_finite() { s.max(floor) } else { floor })
            .collect(),
    )
}

/// The residuals' degrees of freedom: the poses less the parameters they determine.
/// Without a prior, `poses - parameters`. With one, the poses less the trace of the hat
/// matrix (the sum of the poses' leverages, `w_i^2 J_i H^-1 J_i^T` with `H` the posterior
/// information): a wide prior leaves the cross-axis terms to the poses, which then spend
/// three degrees of freedom on them; a narrow one spends almost none.
///
/// Why not `poses - 6` for every width: the extra per-pose error solves
/// `sum r^2 / (s^2 + tau^2) = dof` (see [`extra_variance`]), and a 2 or 5 % prior's
/// residuals have about `poses - 9` degrees of freedom, so `poses - 6` made `tau^2` too
/// small by a factor `(P - 9) / (P - 6)`: 0.4 for an 11-pose training fold (measured:
/// 0.46 of the truth with a 5 % prior on 12 poses, 0.92 now; `sensors_unlike_ours.rs`).
/// On simulated 14-16-pose sessions whose poses scatter 0.3-0.5 mg per axis beyond their
/// noise, the held-out error over the stated error went from 1.23-2.41 to 0.93-1.83
/// (1e-4 g sensor noise, 1 mg tremor) and from 1.35-4.35 to 0.91-2.85 (1 mg noise,
/// quantised), five sessions each; with 2-3 spare poses per training fold the extra
/// error stays hard to estimate (README, section 4b).
pub(super) fn effective_dof(fit: &Fit, w: &[f64], model: NormModel, prior: Option<f64>) -> f64 {
    let p = fit.r.len();
    let plain = p.saturating_sub(needed_poses(model, prior)) as f64;
    let Some(sd) = prior else {
        return plain;
    };
    let info = prior_information(&fit.theta, Some(sd));
    let (_, Some(cov)) = information_with(&fit.jac, w, model.free(), &info, 1.0) else {
        return plain;
    };
    let leverage: f64 = (0..p)
        .map(|i| {
            let j = Theta::from_fn(|k, _| fit.jac[(i, k)]);
            w[i] * w[i] * (j.transpose() * cov * j)[(0, 0)]
        })
        .sum();
    if leverage.is_finite() {
        (p as f64 - leverage).max(0.0)
    } else {
        plain
    }
}

/// A weighted fit re-weighted with the extra per-pose variance (see [`extra_variance`])
/// when its residuals exceed the within-pose scatter beyond chance: their chi-square above
/// its 90 % quantile (with 1-4 spare poses the estimate would otherwise inflate the stated
/// errors of a third of the sessions whose scatter explains them; measured on the
/// consumer sessions, predicted / measured norm error 1.18 with this test, 1.29 without,
/// 1.08 with no extra error at all). Three passes settle the variance. `refit` fits from
/// a start with given weights. Returns the fit, its weights and the variance (g^2).
pub(super) fn with_extra_error(
    mut fit: Fit,
    w: Vec<f64>,
    dof: impl Fn(&Fit, &[f64]) -> f64,
    refit: impl Fn(Theta, &[f64]) -> Result<Fit, String>,
) -> Result<(Fit, Option<Vec<f64>>, f64), String> {
    let nu = dof(&fit, &w);
    let q90 = ChiSquared::new(nu)
        .map(|d| d.inverse_cdf(0.9))
        .unwrap_or(f64::INFINITY);
    if nu <= 0.0 || !fit.converged() || weighted_cost(&fit.r, &w) <= q90 {
        return Ok((fit, Some(w), 0.0));
    }
    let within: Vec<f64> = w.iter().map(|w| 1.0 / w).collect();
    let (mut weights, mut extra) = (w, 0.0);
    for _ in 0..3 {
        let tau2 = extra_variance(&fit.r, &within, dof(&fit, &weights));
        if !fit.converged() || tau2 <= 0.0 {
            break;
        }
        let next: Vec<f64> = within.iter().map(|s| 1.0 / (s * s + tau2).sqrt()).collect();
        fit = refit(fit.theta, &next)?;
        (weights, extra) = (next, tau2);
    }
    Ok((fit, Some(weights), extra))
}

/// The extra per-pose variance `tau^2` (g^2) that makes the residuals consistent with
/// their stated errors: the root of `sum r_i^2 / (s_i^2 + tau^2) = dof` (the Paule-Mandel
/// estimator of meta-analysis), 0 when the residuals are within the within-pose scatter
/// already (`sum r_i^2 / s_i^2 <= dof`) or there are no spare poses. Unlike scaling every
/// error by `sqrt(chi2 / dof)`, it adds the same error to long and short poses: a hand's
/// placement does not average out with a longer hold.
///
/// # References
/// R. C. Paule, J. Mandel, "Consensus values and weighting factors", J. Res. NBS 87
/// (1982).
pub(super) fn extra_variance(r: &[f64], sigmas: &[f64], dof: f64) -> f64 {
    // NaN counts as none.
    if dof.is_nan() || dof <= 0.0 {
        return 0.0;
    }
    let excess = |t2: f64| -> f64 {
        r.iter()
            .zip(sigmas)
            .map(|(r, s)| r * r / (s * s + t2))
            .sum::<f64>()
            - dof
    };
    let at_zero = excess(0.0);
    if at_zero.is_nan() || at_zero <= 0.0 {
        return 0.0;
    }
    // At t2 = sum r^2 / dof the sum is below dof: the root lies in between.
    let (mut lo, mut hi) = (0.0, r.iter().map(|r| r * r).sum::<f64>() / dof);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The extra per-pose variance (g^2) a fit states for a new pose: the root of
/// `sum r_i^2 / (s_i^2 + tau^2) = max(dof - 2, 1)` (the fit's own estimate solves it for
/// `dof`, see [`extra_variance`]). With few spare poses the fit's own estimate is often
/// far below the truth by chance, and a new pose's error over the stated one then has a
/// Student-t spread: for residuals that the extra error dominates, `E[tau^2 / tau_hat^2]
/// = dof / (dof - 2)`, so stating `sum r^2 / (dof - 2)` (the posterior mean of `tau^2`
/// under a scale-invariant prior) makes the held-out errors' rms ratio to the stated
/// ones 1.
///
/// Measured (`scripts/score_unlike.sh`, five sessions each): 16 poses of a 1e-4 g sensor
/// with 1 mg tremor and 0.5 mg offsets per pose, held-out z 0.93-1.83 -> 0.67-1.30; 14
/// poses of a 1 mg sensor quantised at 0.24 mg with 0.3 mg offsets, 0.91-2.85 ->
/// 0.60-2.52 (a fold whose chi-square came out at its degrees of freedom by chance finds
/// no extra error, and states none). The estimates, and so the held-out errors, are
/// unchanged: only the statement widens.
pub(super) fn stated_extra_variance(fit: &Fit, weights: &[f64], extra: f64, nu: f64) -> f64 {
    // Only where the fit found an extra error: where its residuals are within chance of
    // the within-pose scatter, a bound from them would widen sessions whose scatter
    // explains them (measured: held-out z 0.53-0.67 on three of the 15 short MPU-9150
    // sessions, against 0.67-0.83 with the fit's own estimate).
    if extra <= 0.0 || nu.is_nan() || nu <= 0.0 {
        return extra;
    }
    let within = within_pose(weights, extra);
    // At 3 or fewer degrees of freedom `dof / (dof - 2)` grows without bound; one degree
    // of freedom is the least the statement solves for (at most `dof` times the fit's
    // own variance).
    extra_variance(&fit.r, &within, (nu - 2.0).max(nu.min(1.0))).max(extra)
}

/// The within-pose errors `s_i` (g) behind a fit's weights `1 / sqrt(s_i^2 + extra)`.
pub(super) fn within_pose(weights: &[f64], extra: f64) -> Vec<f64> {
    weights
        .iter()
        .map(|w| (1.0 / (w * w) - extra).max(0.0).sqrt())
        .collect()
}

/// How much larger than stated the error per pose may be, at 95 %: the largest extra
/// per-pose variance the residuals allow, `t95`, the root of `sum r_i^2 / (s_i^2 + t^2)
/// = chi2_nu(5 %)` (0 when the residuals are below that quantile with none), over the
/// stated one, as the rms over the poses of `sqrt((s_i^2 + t95) / (s_i^2 + stated))`
/// (at least 1). With `nu` spare poses the residuals are all a fit knows of what its
/// poses' scatter misses, so the stated error is itself uncertain. Measured: 1.03-1.45x
/// on the MPU-9150 sessions (13 spare), 1.62-1.90x on simulated 14-pose sessions (5),
/// median 1.69x with about 3 (`sensors_unlike_ours.rs`); `sqrt(1 / chi2_2(5 %))` = 3.1x
/// where the extra error dominates with 2. `None` without weights or spare poses.
pub(super) fn upper_factor_95(
    fit: &Fit,
    weights: &[f64],
    fitted: f64,
    stated: f64,
    nu: f64,
) -> Option<f64> {
    let q05 = ChiSquared::new(nu).ok()?.inverse_cdf(0.05);
    if !(q05 > 0.0 && q05.is_finite()) {
        return None;
    }
    let within = within_pose(weights, fitted);
    let t95 = extra_variance(&fit.r, &within, q05);
    let ratios = within.iter().map(|s| {
        let s2 = s * s;
        ((s2 + t95) / (s2 + stated)).sqrt()
    });
    crate::prefilter::rms(ratios).map(|f| f.max(1.0))
}

/// The poses a fit needs: its parameters, less the three cross-axis terms when a prior
/// determines them (the prior's pseudo-observations stand in for three poses; the
/// degrees of freedom are `poses - needed_poses`).
pub(super) fn needed_poses(model: NormModel, prior: Option<f64>) -> usize {
    match (model, prior) {
        (NormModel::Full, Some(_)) => NormModel::Scale.parameters(),
        _ => model.parameters(),
    }
}

pub(super) fn too_few(model: NormModel, needed: usize, got: usize) -> Error {
    Error::Solve(SolveError::TooFewPositions {
        solver: match model {
            NormModel::Full => "orientation-free (full model)",
            NormModel::Scale => "orientation-free (scale model)",
        },
        needed,
        got,
        advice: "record 12 or more still poses spread over all directions (faces, edges and corners of a box)",
    })
}

/// The noise scale of a fit with `dof` spare poses and weighted cost `chi2`: with weights,
/// factor 1 (the weights already hold the extra per-pose error that an excess of the
/// residuals calls for, see [`with_extra_error`]); without weights (no within-pose
/// scatter) the residuals.
pub(super) fn noise_scale(
    weighted: bool,
    chi2: f64,
    dof: usize,
    n_par: usize,
) -> Result<(NoiseSource, f64), Error> {
    Ok(match (weighted, dof) {
        (false, 0) => {
            return Err(Error::Solve(SolveError::TooFewPositions {
                solver: "orientation-free",
                needed: n_par + 1,
                got: n_par,
                advice: "the levels carry no within-pose scatter (zero standard errors), so \
                         the noise can only come from spare poses; record more poses",
            }));
        }
        (false, _) => (NoiseSource::Residuals, chi2 / dof as f64),
        (true, _) => (NoiseSource::WithinPose, 1.0),
    })
}

/// The parameter covariance of a fit and what it rests on.
pub(super) struct Covariance {
    /// Condition number of the information matrix.
    pub(super) cond: f64,
    /// Covariance of the parameters (noise-scaled, with the prior).
    pub(super) cov: Cov,
    /// Weighted cost `sum (w_i r_i)^2`.
    pub(super) chi2: f64,
    pub(super) noise_source: NoiseSource,
    /// The noise scale.
    pub(super) s2: f64,
}

/// The covariance of `fit` (weights `wv`; `weighted` when they are within-pose weights),
/// refused as degenerate when the information is singular or too ill-conditioned
/// (`dirs` the poses' directions, for the message).
pub(super) fn covariance(
    fit: &Fit,
    wv: &[f64],
    weighted: bool,
    model: NormModel,
    prior: Option<f64>,
    dof: usize,
    dirs: &[Vector3<f64>],
) -> Result<Covariance, Error> {
    let known = prior_information(&fit.theta, prior);
    let (cond, inv) = information_with(&fit.jac, wv, model.free(), &known, 1.0);
    let inv = match inv {
        Some(inv) if cond <= MAX_JACOBIAN_CONDITION => inv,
        _ => {
            let what = "bias, scale and cross-axis terms";
            return Err(degenerate(dirs.len(), dirs, cond, what));
        }
    };
    let chi2 = weighted_cost(&fit.r, wv);
    let (noise_source, s2) = noise_scale(weighted, chi2, dof, model.parameters())?;
    let cov = match prior {
        None => inv * s2,
        Some(_) => information_with(&fit.jac, wv, model.free(), &known, s2)
            .1
            .unwrap_or(inv * s2),
    };
    Ok(Covariance {
        cond,
        cov,
        chi2,
        noise_source,
        s2,
    })
}

/// The extra per-pose error a fit states, and what follows from it ([`stated`]).
pub(super) struct Stated {
    /// The extra per-pose variance stated, g^2.
    pub(super) extra: f64,
    /// The weights with the stated variance in place of the fitted one, when it is wider.
    pub(super) weights: Option<Vec<f64>>,
    /// The fitted extra variance (g^2), when the stated one replaced it.
    pub(super) fitted_extra: Option<f64>,
    /// How much larger the error per pose may be than stated, at 95 % ([`upper_factor_95`]).
    pub(super) upper_95: Option<f64>,
}

/// With `state` and within-pose weights `w`, the extra variance stated for the spare
/// poses it was fitted from ([`stated_extra_variance`]) replaces the fitted `extra`
/// (g^2) in the weights the covariance is computed with: `w = 1 / sqrt(s^2 + extra)`
/// becomes `1 / sqrt(s^2 + stated)`. `nu`: the fit's effective degrees of freedom.
pub(super) fn stated(fit: &Fit, w: Option<&[f64]>, extra: f64, nu: f64, state: bool) -> Stated {
    let unit = vec![1.0; fit.r.len()];
    let wv = w.unwrap_or(&unit);
    let fitted_extra = extra;
    let stated_extra = (state && w.is_some()).then(|| stated_extra_variance(fit, wv, extra, nu));
    let (extra, weights) = match stated_extra {
        Some(t) if t > extra * (1.0 + 1e-3) => {
            let sw: Vec<f64> = wv
                .iter()
                .map(|w| 1.0 / (1.0 / (w * w) - extra + t).sqrt())
                .collect();
            (t, Some(sw))
        }
        _ => (extra, None),
    };
    let upper_95 = w
        .is_some()
        .then(|| upper_factor_95(fit, wv, fitted_extra, extra, nu))
        .flatten();
    Stated {
        fitted_extra: weights.is_some().then_some(fitted_extra),
        extra,
        weights,
        upper_95,
    }
}
