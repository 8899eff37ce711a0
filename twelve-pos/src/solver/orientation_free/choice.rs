//! The automatic model choice: leave-one-pose-out scores, evidence, and the candidates.

use super::*;
use crate::SolveError;

impl OrientationFree {
    /// Leave-one-pose-out prediction errors of the norm (mg, per pose) of candidate `c`,
    /// warm-started from the fit to all poses. `Err` says why it cannot be computed.
    pub(super) fn loo_mg(
        &self,
        levels: &[Level],
        c: Candidate,
        all: &Theta,
    ) -> Result<Vec<f64>, String> {
        let p = levels.len();
        let needed = needed_poses(c.model, c.prior) + 1;
        if p < needed {
            return Err(format!("needs {needed} poses to leave one out, got {p}"));
        }
        if p > EXACT_LOO_MAX_POSES {
            return self.loo_mg_linearised(levels, c, all);
        }
        let mut out = Vec::with_capacity(p);
        for i in 0..p {
            let rest: Vec<Level> = levels
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != i)
                .map(|(_, l)| l.clone())
                .collect();
            let (fit, w, _) = fit_model(*all, &rest, c.model, self.limits, c.prior, None)
                .map_err(|e| format!("without pose {}: {e}", i + 1))?;
            if !fit.converged() {
                return Err(format!(
                    "without pose {}: {}",
                    i + 1,
                    not_converged(&fit, w.as_deref())
                ));
            }
            let (n, _) = quality::norm_gradient(&fit.theta, &levels[i].mean);
            if !n.is_finite() {
                return Err(format!("without pose {} the fit is undetermined", i + 1));
            }
            out.push((n - 1.0) * 1e3);
        }
        Ok(out)
    }

    /// [`Self::loo_mg`] without refitting: the leave-one-out residual of pose `i` is
    /// `r_i / (1 - h_i)`, `h_i = w_i^2 J_i H^-1 J_i^T` its leverage in the weighted fit
    /// (`H` the posterior information, prior included). Exact for a linear model; for
    /// this one it differs from the refit by terms of order `1 / P^2`. One fit instead
    /// of `P`: linear time in the pose count (see [`EXACT_LOO_MAX_POSES`]).
    pub(super) fn loo_mg_linearised(
        &self,
        levels: &[Level],
        c: Candidate,
        all: &Theta,
    ) -> Result<Vec<f64>, String> {
        let (fit, w, _) = fit_model(*all, levels, c.model, self.limits, c.prior, None)?;
        if !fit.converged() {
            return Err(not_converged(&fit, w.as_deref()));
        }
        let w = w.unwrap_or_else(|| vec![1.0; levels.len()]);
        let prior = prior_information(&fit.theta, c.prior);
        let (_, cov) = information_with(&fit.jac, &w, c.model.free(), &prior, 1.0);
        let cov = cov.ok_or("the fit to all poses is undetermined")?;
        (0..levels.len())
            .map(|i| {
                let j = Theta::from_fn(|k, _| fit.jac[(i, k)]);
                let h = w[i] * w[i] * (j.transpose() * cov * j)[(0, 0)];
                if h.is_nan() || h >= 1.0 - 1e-9 {
                    return Err(format!("pose {} alone determines a parameter", i + 1));
                }
                Ok(fit.r[i] / (1.0 - h) * 1e3)
            })
            .collect()
    }

    /// The automatic choice's figures for one candidate's fit (or its failure).
    pub(super) fn score(
        &self,
        levels: &[Level],
        c: Candidate,
        fit: &Result<Calibration, Error>,
    ) -> ModelScore {
        let quality = fit.as_ref().map(|cal| cal.quality.as_ref());
        match quality {
            Ok(Some(q)) => {
                let theta = Theta::from_column_slice(&q.theta);
                let loo = self.loo_mg(levels, c, &theta);
                let rms = loo
                    .as_ref()
                    .ok()
                    .and_then(|v| crate::prefilter::rms(v.iter().copied()));
                let pred = q.predicted_norm_error.rms_mg;
                ModelScore {
                    model: c.model,
                    cross_axis_prior_sd: c.prior,
                    log_evidence: candidate_evidence(c, q, levels),
                    loo_rms_mg: rms,
                    predicted_rms_mg: Some(pred),
                    score_mg: rms.map(|l| l.max(pred)),
                    note: loo.as_ref().err().cloned(),
                    loo_per_pose_mg: loo.unwrap_or_default(),
                }
            }
            other => ModelScore {
                model: c.model,
                cross_axis_prior_sd: c.prior,
                log_evidence: None,
                loo_rms_mg: None,
                predicted_rms_mg: None,
                score_mg: None,
                note: Some(match other {
                    Err(e) => e.to_string(),
                    _ => "no fit quality".into(),
                }),
                loo_per_pose_mg: Vec::new(),
            },
        }
    }

    /// [`ModelSelection::Auto`]: every candidate of [`CANDIDATES`] fitted and scored; the
    /// largest evidence wins among the priors and the scale model, or, without
    /// within-pose scatter, the smallest max(leave-one-out rms, predicted rms over the
    /// sphere) among all (see [`ModelSelection::Auto`]).
    /// Every candidate's evidence under one noise model: the extra per-pose error of the
    /// most flexible fit. Each candidate's own estimate would let a model that misfits
    /// hide its misfit in a larger extra error (on 10-13 real MPU-9150 poses the scale
    /// model won that way against cross-axis terms of 0.6 % that every fold measured).
    /// Only candidates with an evidence, and only when their own extra error differs from
    /// the shared one, are refitted.
    pub(super) fn share_extra_error(
        &self,
        levels: &[Level],
        fits: &[Result<Calibration, Error>],
        scores: &mut [ModelScore],
    ) {
        let shared = shared_extra_variance(fits);
        for (k, c) in CANDIDATES.iter().enumerate() {
            let Some(q) = fits[k].as_ref().ok().and_then(|cal| cal.quality.as_ref()) else {
                continue;
            };
            let own = (q.extra_pose_sd_mg * 1e-3).powi(2);
            if scores[k].log_evidence.is_none() || (own - shared).abs() <= 1e-3 * shared.max(own) {
                continue;
            }
            scores[k].log_evidence = self
                .solve_with_extra(levels, c.model, c.prior, Some(shared), false)
                .ok()
                .and_then(|cal| cal.quality)
                .and_then(|q| candidate_evidence(*c, &q, levels));
        }
    }

    /// The chosen candidate's calibration as stated (see [`Self::solve_with_extra`]):
    /// refitted only when it found an extra error, the one case the statement widens.
    pub(super) fn stated(
        &self,
        levels: &[Level],
        cal: Calibration,
        model: NormModel,
        prior: Option<f64>,
    ) -> Calibration {
        match &cal.quality {
            Some(q) if q.extra_pose_sd_mg > 0.0 => self
                .solve_with_extra(levels, model, prior, None, true)
                .unwrap_or(cal),
            _ => cal,
        }
    }

    pub(super) fn solve_auto(&self, levels: &[Level]) -> Result<Calibration, Error> {
        let p = levels.len();
        let min_needed = NormModel::Scale.parameters() + 1;
        if p < min_needed {
            return Err(too_few(NormModel::Scale, min_needed, p));
        }
        let mut fits: Vec<Result<Calibration, Error>> = CANDIDATES
            .iter()
            .map(|c| self.solve_with_prior(levels, c.model, c.prior))
            .collect();
        let full = &fits[0];
        let scale_at = CANDIDATES.len() - 1;
        // Axis-aligned poses only (the full model undetermined and every pose within 10 deg
        // of an axis): refuse rather than answer from the prior or the scale model without
        // being asked, since no pose tells whether cross-axis terms matter. An explicit
        // `Fixed(Scale)` still fits bias and scale factors.
        if let (Err(full_err @ Error::Solve(SolveError::DegenerateDesign { .. })), Ok(cal)) =
            (full, &fits[scale_at])
            && near_axis_only(levels, cal)
        {
            let e = full_err.clone();
            fits.iter_mut().for_each(|f| *f = Err(e.clone()));
        }
        let mut scores: Vec<ModelScore> = CANDIDATES
            .iter()
            .zip(&fits)
            .map(|(c, f)| self.score(levels, *c, f))
            .collect();
        self.share_extra_error(levels, &fits, &mut scores);
        // The evidence chooses the prior's width (the scale model as width 0), the
        // leave-one-out error breaking near-ties; without it (no within-pose weights), the
        // leave-one-out score chooses among all.
        let best = by_evidence(&scores).or_else(|| {
            (0..CANDIDATES.len())
                .filter(|&k| scores[k].score_mg.is_some())
                .min_by(|&x, &y| {
                    scores[x]
                        .score_mg
                        .partial_cmp(&scores[y].score_mg)
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
        });
        let Some(best) = best else {
            // No candidate can be checked: report the simpler model's reason.
            return match fits.pop() {
                Some(Err(e)) => Err(e),
                _ => Err(too_few(NormModel::Scale, min_needed, p)),
            };
        };
        let full_weak = full_model_weak(&fits[0], &fits[scale_at], levels);
        let chosen = CANDIDATES[best];
        let mut cal = self.stated(levels, fits.swap_remove(best)?, chosen.model, chosen.prior);
        let q = cal.quality.as_mut().expect("set by solve_model");
        if chosen != CANDIDATES[0] {
            for wk in full_weak {
                if !q.weak.iter().any(|x| x.name == wk.name) {
                    q.weak.push(wk);
                }
            }
        }
        q.model_choice = Some(ModelChoice {
            chosen: chosen.model,
            chosen_prior_sd: chosen.prior,
            candidates: scores,
        });
        Ok(cal)
    }
}

/// How far (natural log units) below the best log-evidence a candidate still counts as
/// tied with it: a Bayes factor under e, "not worth more than a bare mention" (Kass and
/// Raftery 1995). See [`LOO_SWITCH`] for what a tie allows.
pub const EVIDENCE_TIE: f64 = 1.0;

/// A candidate tied with the best evidence ([`EVIDENCE_TIE`]) replaces it only when its
/// leave-one-pose-out rms is below this fraction of the best's: a third smaller, about
/// 1.5 relative standard errors of an rms over 10 poses (`1 / sqrt(2 P)`).
///
/// Why: with 9-13 poses the evidence often cannot tell the widths apart. On a real fold
/// of imu1 (first 14 poses) the largest evidence picked a 0.2 % prior where the
/// cross-axis terms are 0.6 % (log-evidence -56.8 against -57.3 for 0.5 %; leave-one-out
/// 0.34 against 0.15 mg; held out 2.5 against 1.1 mg). Measured on the first 12, 14 and 16
/// poses of the five MPU-9150 sessions against the better plain fit
/// (`examples/model_choice.rs` has the consumer figure): geometric mean 0.95x -> 0.92x,
/// worst 1.64x -> 1.30x; the whole sessions and the simulated consumer sessions (0.957
/// mg) unchanged. The fraction was set on these data: 0.6-0.7 give the same figures;
/// 0.5 misses the imu1 fold; 0.8 lets leave-one-out noise widen the undetermined x-y
/// term of the consumer sessions (1.03 mg), and 1 (the smallest leave-one-out among the
/// tied) 1.24 mg.
pub const LOO_SWITCH: f64 = 2.0 / 3.0;

/// The candidate the evidence chooses among the prior models and the scale model (the
/// plain full model has no prior and is not a width): the largest log-evidence, unless a
/// tied candidate ([`EVIDENCE_TIE`]) has a leave-one-out rms below [`LOO_SWITCH`] of its
/// own; then the tied candidate with the smallest leave-one-out rms.
///
/// A candidate whose leave-one-out errors cannot be computed (a refit that fails) still
/// competes by its evidence, which is a property of the fit to all poses; it only cannot
/// break a tie, nor be displaced by one. Requiring them once handed a two-plane session
/// to the scale model at a log-evidence of -2265 against -73 for the 1 % prior.
pub(super) fn by_evidence(scores: &[ModelScore]) -> Option<usize> {
    let usable = |k: &usize| scores[*k].log_evidence.is_some();
    let ev = |k: usize| scores[k].log_evidence.unwrap_or(f64::NEG_INFINITY);
    let loo = |k: usize| scores[k].loo_rms_mg.unwrap_or(f64::INFINITY);
    let best = (1..scores.len())
        .filter(usable)
        .max_by(|&x, &y| ev(x).total_cmp(&ev(y)))?;
    let tied = (1..scores.len())
        .filter(usable)
        .filter(|&k| ev(k) >= ev(best) - EVIDENCE_TIE)
        .min_by(|&x, &y| loo(x).total_cmp(&loo(y)))?;
    Some(
        if loo(best).is_finite() && loo(tied) < LOO_SWITCH * loo(best) {
            tied
        } else {
            best
        },
    )
}

/// The plain full model's weak parameters, which tell what to record even when it lost;
/// when it could not be fitted, its cross-axis terms are assessed at the scale solution.
pub(super) fn full_model_weak(
    full: &Result<Calibration, Error>,
    scale: &Result<Calibration, Error>,
    levels: &[Level],
) -> Vec<WeakParameter> {
    match (full, scale) {
        (Ok(full), _) => full
            .quality
            .as_ref()
            .map(|q| q.weak.clone())
            .unwrap_or_default(),
        (Err(_), Ok(scale)) => scale
            .quality
            .as_ref()
            .map(|q| undetermined_cross_terms(&Theta::from_column_slice(&q.theta), levels))
            .unwrap_or_default(),
        (Err(_), Err(_)) => Vec::new(),
    }
}

/// The Laplace approximation of a fit's log marginal likelihood (evidence), up to a
/// constant shared by every candidate: `-(chi2 / s^2 + prior cost) / 2 - P ln(s) -
/// ln det(H) / 2 + ln N(prior)`, with `H` the posterior information of the free
/// parameters (the inverse of the reported covariance), flat priors on bias and scale
/// (shared, so they cancel) and the cross-axis prior's normalisation `-sum ln(sd L_jj)`
/// in the parameters of `L`. The scale model is the limit of a prior of width 0. `None`
/// without within-pose weights or with a singular covariance.
///
/// # References
/// D. J. C. MacKay, "Bayesian interpolation", Neural Computation 4 (1992): the evidence
/// chooses a regulariser's width from the data that were fitted.
pub(super) fn log_evidence(q: &FitQuality) -> Option<f64> {
    let theta = Theta::from_column_slice(&q.theta);
    let free = q.model.free();
    let cov = SMatrix::<f64, 9, 9>::from_fn(|x, y| {
        if x < free.len() && y < free.len() {
            q.covariance[free[x]][free[y]]
        } else if x == y {
            1.0
        } else {
            0.0
        }
    });
    let chol = cov.cholesky()?;
    let log_det_cov: f64 = 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let s2 = q.noise_scale * q.noise_scale;
    let (prior_cost, prior_norm) = q.cross_axis_prior_sd.map_or((0.0, 0.0), |sd| {
        let cost: f64 = prior_rows(&theta, sd).iter().map(|(c, _)| c * c).sum();
        let norm: f64 = CROSS_TERMS
            .iter()
            .map(|&(_, d)| -(sd * theta[d].abs()).ln())
            .sum();
        (cost, norm)
    });
    let z = -0.5 * (q.chi2 / s2 + prior_cost) - 0.5 * q.poses as f64 * s2.ln()
        + 0.5 * log_det_cov
        + prior_norm;
    z.is_finite().then_some(z)
}

/// The evidence's likelihood normalisation for a fit whose poses carry an extra variance
/// `tau^2` (see [`extra_variance`]): `-sum ln(1 + tau^2 / s_i^2) / 2`, relative to the
/// within-pose errors `s_i` that every candidate shares. Without it a model that misfits
/// would hide its misfit in `tau` and look as likely as one that fits.
pub(super) fn extra_norm(q: &FitQuality, levels: &[Level]) -> f64 {
    let tau2 = (q.extra_pose_sd_mg * 1e-3).powi(2);
    if tau2 <= 0.0 {
        return 0.0;
    }
    let theta = Theta::from_column_slice(&q.theta);
    let Some(w) = weights(&pose_sigmas(&theta, levels)) else {
        return 0.0;
    };
    -0.5 * w.iter().map(|w| (1.0 + tau2 * w * w).ln()).sum::<f64>()
}

/// A candidate's log-evidence with its likelihood normalisation ([`extra_norm`]); `None`
/// for the full model without a prior (its flat prior on the cross-axis terms has no
/// normalisation) and without within-pose weights.
pub(super) fn candidate_evidence(c: Candidate, q: &FitQuality, levels: &[Level]) -> Option<f64> {
    (c.model == NormModel::Scale || c.prior.is_some())
        .then(|| log_evidence(q).map(|z| z + extra_norm(q, levels)))
        .flatten()
}

/// The extra per-pose variance (g^2) that every candidate's evidence is computed with:
/// that of the first fit with spare poses in the order plain full model, widest prior to
/// narrowest, scale model (the most flexible fit's residuals hold the least model misfit).
pub(super) fn shared_extra_variance(fits: &[Result<Calibration, Error>]) -> f64 {
    let order = std::iter::once(0).chain((1..CANDIDATES.len() - 1).rev());
    order
        .chain(std::iter::once(CANDIDATES.len() - 1))
        .filter_map(|k| fits.get(k)?.as_ref().ok()?.quality.as_ref())
        .find(|q| q.dof > 0)
        .map_or(0.0, |q| (q.extra_pose_sd_mg * 1e-3).powi(2))
}

/// The least determined fitted parameter whose g-equivalent sd exceeds
/// [`MAX_PARAMETER_STD`] (or is NaN), as a degenerate-design error naming it.
pub(super) fn reject_undetermined(
    table: &[quality::ParameterStd],
    poses: usize,
    dirs: &[Vector3<f64>],
    cond: f64,
) -> Result<(), Error> {
    match table
        .iter()
        .filter(|q| q.fitted)
        .filter(|q| q.std_g.is_nan() || q.std_g > MAX_PARAMETER_STD)
        .max_by(|x, y| x.std_g.total_cmp(&y.std_g))
    {
        Some(bad) => Err(degenerate(
            poses,
            dirs,
            cond,
            &format!(
                "the {} term (standard deviation {:.2e}, limit {MAX_PARAMETER_STD})",
                bad.name, bad.std_g
            ),
        )),
        None => Ok(()),
    }
}

/// A converged, determined fit on its way to a [`Calibration`].
pub(super) struct Solved {
    pub(super) theta: Theta,
    pub(super) cov: Cov,
    pub(super) model: NormModel,
    pub(super) dof: usize,
    /// With a prior, the residuals' degrees of freedom (see [`effective_dof`]).
    pub(super) dof_effective: Option<f64>,
    pub(super) chi2: f64,
    pub(super) noise_source: quality::NoiseSource,
    /// The noise variance scale.
    pub(super) s2: f64,
    pub(super) cond: f64,
    pub(super) prior: Option<f64>,
    /// The extra per-pose variance stated, g^2.
    pub(super) extra: f64,
    /// The fitted one (in the weights), g^2, when the stated one is wider.
    pub(super) fitted_extra: Option<f64>,
    /// How much larger the error per pose may be than stated, at 95 % ([`upper_factor_95`]).
    pub(super) upper_95: Option<f64>,
    /// Unweighted norm residuals, g.
    pub(super) residuals: Vec<f64>,
    pub(super) iterations: usize,
    pub(super) termination: Termination,
}

/// One candidate of [`ModelSelection::Auto`]: a norm model and, for the full model, an
/// optional Gaussian prior on the cross-axis terms (standard deviation, dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Candidate {
    pub(super) model: NormModel,
    pub(super) prior: Option<f64>,
}

/// Above this many poses the automatic choice's leave-one-out errors are the linearised
/// ones (one fit per candidate, see `loo_mg_linearised`) instead of one refit per pose
/// left out: refitting costs time in the square of the pose count (`accel-cal log` took
/// 3.1, 11.1 and 42.2 s on 500, 1000 and 2000 poses on this machine; 0.10, 0.19 and
/// 0.37 s linearised). At 100 poses the two agree to a few per cent
/// (tested in `solvers.rs`), and the choice is made by the evidence whenever poses have
/// within-pose scatter, so only the reported figure changes.
pub const EXACT_LOO_MAX_POSES: usize = 100;

/// The candidates of [`ModelSelection::Auto`], in the order scored: the plain full model
/// first, the scale model last, between them the full model with a cross-axis prior of
/// 0.2 % to 5 % (datasheets state +-1-2 % cross-axis sensitivity; the five MPU-9150 units
/// measure about 0.5 %): the evidence chooses the width.
pub(super) const CANDIDATES: [Candidate; 7] = [
    Candidate {
        model: NormModel::Full,
        prior: None,
    },
    Candidate {
        model: NormModel::Full,
        prior: Some(0.002),
    },
    Candidate {
        model: NormModel::Full,
        prior: Some(0.005),
    },
    Candidate {
        model: NormModel::Full,
        prior: Some(0.01),
    },
    Candidate {
        model: NormModel::Full,
        prior: Some(0.02),
    },
    Candidate {
        model: NormModel::Full,
        prior: Some(0.05),
    },
    Candidate {
        model: NormModel::Scale,
        prior: None,
    },
];

/// Whether every pose of a fit lies within 10 deg of an axis.
pub(super) fn near_axis_only(levels: &[Level], cal: &Calibration) -> bool {
    let Some(q) = &cal.quality else {
        return false;
    };
    let theta = Theta::from_column_slice(&q.theta);
    let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
    directions(&theta, &a)
        .iter()
        .all(|d| d.abs().max() > 10f64.to_radians().cos())
}

/// Cross-axis terms of the full model, linearised at `theta` (a scale-model solution,
/// cross terms 0) with the within-pose weights: those above [`MAX_PARAMETER_STD`] or
/// flagged weak, with what to record. All three when the information is singular.
pub(super) fn undetermined_cross_terms(theta: &Theta, levels: &[Level]) -> Vec<WeakParameter> {
    let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
    let mut jac = DMatrix::<f64>::zeros(a.len(), 9);
    residuals(theta, &a, Some(&mut jac));
    let w = weights(&pose_sigmas(theta, levels)).unwrap_or_else(|| vec![1.0; a.len()]);
    let (_, inv) = information(&jac, &w, NormModel::Full.free());
    let table = inv.map(|cov| quality::parameter_table(theta, &cov, NormModel::Full));
    let weak = table
        .as_deref()
        .map(quality::weak_parameters)
        .unwrap_or_default();
    ["x-y", "x-z", "y-z"]
        .iter()
        .map(|pair| format!("cross-axis {pair}"))
        .filter_map(|name| {
            let std = table
                .as_ref()
                .and_then(|t| t.iter().find(|p| p.name == name))
                .map(|p| p.std_g);
            let flagged = weak.iter().any(|w| w.name == name);
            match std {
                Some(s) if s <= MAX_PARAMETER_STD && !flagged => None,
                _ => Some(WeakParameter {
                    advice: quality::advice_for(&name),
                    std_g: std.filter(|s| s.is_finite()),
                    name,
                }),
            }
        })
        .collect()
}
