use accel_model::ErrorModel;
use faer::{Mat, linalg::solvers::SolveLstsq};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::Solver;
use crate::quality::{
    self, Cov, FitQuality, ModelChoice, ModelScore, NoiseSource, NormModel, Theta, WeakParameter,
    lower,
};
use crate::{Calibration, Error, Level};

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
/// iterations; otherwise [`Error::SolverFailed`].
///
/// # Errors
/// Fewer poses than the model needs ([`Error::TooFewPositions`]; record 12 or more), poses
/// that do not determine the parameters ([`Error::DegenerateDesign`] with the condition
/// number and the undetermined parameter), no convergence ([`Error::SolverFailed`]).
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
    max_iterations: usize,
    selection: ModelSelection,
    prior: Option<f64>,
}

impl Default for OrientationFree {
    fn default() -> Self {
        Self {
            align: true,
            max_iterations: 200,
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

    /// Iteration limit (default 200).
    #[must_use]
    pub fn with_max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n.max(1);
        self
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

/// Residuals |L (A_i - b)| - 1 (g) and their Jacobian (P x 9).
fn residuals(theta: &Theta, a: &[Vector3<f64>], jac: Option<&mut Mat<f64>>) -> Vec<f64> {
    let mut r = Vec::with_capacity(a.len());
    let mut jac = jac;
    for (i, ai) in a.iter().enumerate() {
        let (n, g) = quality::norm_gradient(theta, ai);
        r.push(n - 1.0);
        if let Some(j) = jac.as_deref_mut() {
            for k in 0..9 {
                j[(i, k)] = g[k];
            }
        }
    }
    r
}

fn weighted_cost(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(v, w)| (v * w).powi(2)).sum()
}

/// The cross-axis terms as `(numerator, denominator)` indices into theta:
/// `x-y = L10 / L11`, `x-z = L20 / L22`, `y-z = L21 / L22` (see [`crate::quality`]).
const CROSS_TERMS: [(usize, usize); 3] = [(4, 5), (6, 8), (7, 8)];

/// The prior's pseudo-residuals `c_k / sd` and their gradients in theta, for a Gaussian
/// prior of standard deviation `sd` on each cross-axis term.
fn prior_rows(theta: &Theta, sd: f64) -> [(f64, Theta); 3] {
    CROSS_TERMS.map(|(n, d)| {
        let mut g = Theta::zeros();
        g[n] = 1.0 / (theta[d] * sd);
        g[d] = -theta[n] / (theta[d] * theta[d] * sd);
        (theta[n] / (theta[d] * sd), g)
    })
}

/// The prior's information `sum g g^T` (zero without a prior).
fn prior_information(theta: &Theta, prior: Option<f64>) -> Cov {
    prior.map_or(Cov::zeros(), |sd| {
        prior_rows(theta, sd)
            .iter()
            .map(|(_, g)| g * g.transpose())
            .sum()
    })
}

/// The weighted pose cost plus the prior's.
fn total_cost(r: &[f64], w: &[f64], theta: &Theta, prior: Option<f64>) -> f64 {
    let p: f64 = prior.map_or(0.0, |sd| {
        prior_rows(theta, sd).iter().map(|(c, _)| c * c).sum()
    });
    weighted_cost(r, w) + p
}

/// Initial guess: axis-aligned ellipsoid `sum_k c_k x_k^2 + d_k x_k = 1` by least squares
/// on coordinates centred and scaled by the data (so raw counts with offsets work).
fn initial_guess(a: &[Vector3<f64>]) -> Theta {
    let p = a.len();
    let mean = a.iter().sum::<Vector3<f64>>() / p as f64;
    let rms = (a.iter().map(|x| (x - mean).norm_squared()).sum::<f64>() / p as f64)
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let fallback = {
        let s = 1.0 / rms;
        Theta::from_column_slice(&[mean.x, mean.y, mean.z, s, 0.0, s, 0.0, 0.0, s])
    };
    let y: Vec<Vector3<f64>> = a.iter().map(|x| (x - mean) / rms).collect();
    let m = Mat::<f64>::from_fn(p, 6, |i, c| {
        if c < 3 {
            y[i][c] * y[i][c]
        } else {
            y[i][c - 3]
        }
    });
    let ones = Mat::<f64>::from_fn(p, 1, |_, _| 1.0);
    let sol = m.qr().solve_lstsq(&ones);
    let c = Vector3::new(sol[(0, 0)], sol[(1, 0)], sol[(2, 0)]);
    let d = Vector3::new(sol[(3, 0)], sol[(4, 0)], sol[(5, 0)]);
    if !c.iter().all(|v| *v > 0.0 && v.is_finite()) || !d.iter().all(|v| v.is_finite()) {
        return fallback;
    }
    // c (y - y0)^2 = 1 + sum d^2/(4c): centre y0 = -d / 2c, semi-axis^2 = rhs / c.
    let y0 = -d.component_div(&(c * 2.0));
    let rhs = 1.0 + d.component_mul(&d).component_div(&(c * 4.0)).sum();
    if rhs.is_nan() || rhs <= 0.0 {
        return fallback;
    }
    let centre = mean + y0 * rms;
    let semi = c.map(|ck| (rhs / ck).sqrt() * rms);
    Theta::from_column_slice(&[
        centre.x,
        centre.y,
        centre.z,
        1.0 / semi.x,
        0.0,
        1.0 / semi.y,
        0.0,
        0.0,
        1.0 / semi.z,
    ])
}

/// Condition number of the pose directions' quadric design, rows
/// `[x^2, y^2, z^2, xy, xz, yz, x, y, z]`: the nine parameters are identifiable only when
/// these rows span nine dimensions. Poses only along the axes (the paper's twelve, the
/// classic six) leave the `xy, xz, yz` columns zero: the cross-axis terms are then
/// invisible to a norm, however many repeats. A diagnostic: the solver decides by the
/// parameters' standard deviations (measured: 9 random poses about 28, 12 about 7, 30
/// about 3.5).
pub fn geometry_condition(dirs: &[Vector3<f64>]) -> f64 {
    let row = |d: &Vector3<f64>| {
        SVector::<f64, 9>::from_column_slice(&[
            d.x * d.x,
            d.y * d.y,
            d.z * d.z,
            d.x * d.y,
            d.x * d.z,
            d.y * d.z,
            d.x,
            d.y,
            d.z,
        ])
    };
    let raw: SMatrix<f64, 9, 9> = dirs
        .iter()
        .map(|d| {
            let r = row(d);
            r * r.transpose()
        })
        .sum();
    // No column scaling here: the rows are dimensionless, and scaling would blow a
    // near-zero cross-term column (axis-aligned poses plus noise) up to full size.
    super::gram_condition(&raw)
}

/// Condition number of `X` from `X^T X` after scaling `X` to unit-norm columns; infinite
/// when singular.
fn normalised_condition(raw: &SMatrix<f64, 9, 9>) -> f64 {
    let d = SVector::<f64, 9>::from_fn(|k, _| raw[(k, k)].sqrt());
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return f64::INFINITY;
    }
    super::gram_condition(&SMatrix::<f64, 9, 9>::from_fn(|a, b| {
        raw[(a, b)] / (d[a] * d[b])
    }))
}

/// The weighted information `J^T W J` of the free parameters: its column-normalised
/// condition number and its inverse embedded in 9 x 9 (zero rows and columns for fixed
/// parameters), `None` when singular.
fn information(jac: &Mat<f64>, w: &[f64], free: &[usize]) -> (f64, Option<Cov>) {
    information_with(jac, w, free, &Cov::zeros(), 1.0)
}

/// [`information`] of the posterior: `J^T W J / s2 + prior` (the prior's information is
/// not scaled by the noise scale `s2`: it is knowledge, not data).
fn information_with(
    jac: &Mat<f64>,
    w: &[f64],
    free: &[usize],
    prior: &Cov,
    s2: f64,
) -> (f64, Option<Cov>) {
    // Padded with the identity so that one 9 x 9 type serves both models.
    let jtj = SMatrix::<f64, 9, 9>::from_fn(|x, y| {
        if x < free.len() && y < free.len() {
            (0..jac.nrows())
                .map(|i| w[i] * w[i] * jac[(i, free[x])] * jac[(i, free[y])])
                .sum::<f64>()
                / s2
                + prior[(free[x], free[y])]
        } else if x == y {
            1.0
        } else {
            0.0
        }
    });
    let cond = normalised_condition(&jtj);
    let inv = jtj.try_inverse().map(|inv| {
        let mut cov = Cov::zeros();
        for (x, &i) in free.iter().enumerate() {
            for (y, &j) in free.iter().enumerate() {
                cov[(i, j)] = inv[(x, y)];
            }
        }
        cov
    });
    (cond, inv)
}

/// Directions `L (A_i - b)` normalised, under parameters `theta`.
fn directions(theta: &Theta, a: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let l = lower(theta);
    a.iter().map(|x| (l * (x - b)).normalize()).collect()
}

fn degenerate(p: usize, dirs: &[Vector3<f64>], condition: f64, what: &str) -> Error {
    let spread = dirs
        .iter()
        .flat_map(|u| dirs.iter().map(move |v| u.angle(v)))
        .fold(0.0, f64::max);
    Error::DegenerateDesign {
        condition,
        reason: format!(
            "the {p} poses (spanning {:.0} degrees) do not determine {what} from |f| = 1 g alone; \
             record 12 or more poses covering all directions (each axis up and down, and tilts \
             in between, not only axis-aligned faces)",
            spread.to_degrees()
        ),
    }
}

/// A converged weighted fit.
struct Fit {
    theta: Theta,
    /// Unweighted norm residuals, g.
    r: Vec<f64>,
    /// Unweighted Jacobian, P x 9.
    jac: Mat<f64>,
    iterations: usize,
    /// Whether the convergence test was met (otherwise the last accepted iterate).
    converged: bool,
}

/// Levenberg-Marquardt on the free parameters, minimising `sum (w_i r_i)^2`. Converged
/// when the cost changes by less than 1e-14 relative or `abs_gain` absolute (for a
/// weighted cost, in chi-square units: a change of 1e-9 is statistically nothing, and an
/// exactly determined fit stalls at rounding level), or the step is below 1e-12 relative.
/// One Levenberg-Marquardt step for the free parameters at `theta` (weights `w`, the
/// prior's pseudo-observations when given, damping `lambda`).
fn lm_step(
    theta: &Theta,
    jac: &Mat<f64>,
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
    let aug = Mat::<f64>::from_fn(p + q + m, m, |i, k| {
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
    let rhs = Mat::<f64>::from_fn(p + q + m, 1, |i, _| {
        if i < p {
            -w[i] * r[i]
        } else if i < p + q {
            prior_at(i).map_or(0.0, |(c, _)| -c)
        } else {
            0.0
        }
    });
    let delta = aug.qr().solve_lstsq(&rhs);
    let mut step = Theta::zeros();
    for (k, &idx) in free.iter().enumerate() {
        step[idx] = delta[(k, 0)];
    }
    step
}

fn lm(
    theta0: Theta,
    a: &[Vector3<f64>],
    w: &[f64],
    free: &[usize],
    max_iterations: usize,
    abs_gain: f64,
    prior: Option<f64>,
) -> Result<Fit, String> {
    let p = a.len();
    let mut theta = theta0;
    let mut jac = Mat::<f64>::zeros(p, 9);
    let mut r = residuals(&theta, a, Some(&mut jac));
    let mut c = total_cost(&r, w, &theta, prior);
    if !c.is_finite() {
        return Err("the initial guess gives non-finite residuals".into());
    }
    let mut lambda: f64 = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let step = lm_step(&theta, &jac, &r, w, free, prior, lambda);
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        let trial = theta + step;
        let rt = residuals(&trial, a, None);
        let ct = total_cost(&rt, w, &trial, prior);
        if ct < c {
            let small_step = step.norm() <= 1e-12 * (theta.norm() + 1e-12);
            let small_gain = (c - ct) <= (1e-14 * c).max(abs_gain);
            theta = trial;
            r = residuals(&theta, a, Some(&mut jac));
            c = ct;
            lambda = (lambda / 3.0).max(1e-12);
            if small_step || small_gain || c == 0.0 {
                return Ok(Fit {
                    theta,
                    r,
                    jac,
                    iterations,
                    converged: true,
                });
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 {
                // No descent direction left: at a minimum to machine precision.
                let converged = step.norm() <= 1e-8 * (theta.norm() + 1e-12) || c <= abs_gain;
                return Ok(Fit {
                    theta,
                    r,
                    jac,
                    iterations,
                    converged,
                });
            }
        }
    }
    Ok(Fit {
        theta,
        r,
        jac,
        iterations,
        converged: false,
    })
}

fn not_converged(fit: &Fit, w: Option<&[f64]>) -> String {
    let unit = vec![1.0; fit.r.len()];
    let c = weighted_cost(&fit.r, w.unwrap_or(&unit));
    format!(
        "Levenberg-Marquardt did not converge in {} iterations (cost {c:.3e}); check that the levels are still poses of one sensor",
        fit.iterations
    )
}

/// Standard deviation (g) of each pose's norm from its level's standard errors
/// ([`Level::norm_std_error`]).
fn pose_sigmas(theta: &Theta, levels: &[Level]) -> Vec<f64> {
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
fn weights(sigmas: &[f64]) -> Option<Vec<f64>> {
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

/// Fits `model` to the level means: unweighted from the data's initial guess, then
/// weighted by the within-pose scatter. Returns the fit (converged or not: the caller
/// checks the design first, since a degenerate design is the usual reason for
/// non-convergence) and the weights (`None`: no within-pose scatter, unit weights).
/// `fixed_extra`: the extra per-pose variance (g^2) to use instead of estimating it from
/// the residuals (see [`with_extra_error`]); the automatic choice compares candidates
/// under one shared noise model this way.
fn fit_model(
    start: Theta,
    levels: &[Level],
    model: NormModel,
    max_iterations: usize,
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
        max_iterations,
        1e-20 * a.len() as f64,
        None,
    )?;
    let Some(w) = weights(&pose_sigmas(&first.theta, levels)) else {
        return Ok((first, None, 0.0));
    };
    if !first.converged {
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
    let fit = lm(
        first.theta,
        &a,
        &w,
        model.free(),
        max_iterations,
        1e-9,
        prior,
    )?;
    if fixed_extra.is_some() {
        return Ok((fit, Some(w), tau2));
    }
    let dof = |fit: &Fit, w: &[f64]| effective_dof(fit, w, model, prior);
    with_extra_error(fit, w, dof, |theta, w| {
        lm(theta, &a, w, model.free(), max_iterations, 1e-9, prior)
    })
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
fn effective_dof(fit: &Fit, w: &[f64], model: NormModel, prior: Option<f64>) -> f64 {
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
fn with_extra_error(
    mut fit: Fit,
    w: Vec<f64>,
    dof: impl Fn(&Fit, &[f64]) -> f64,
    refit: impl Fn(Theta, &[f64]) -> Result<Fit, String>,
) -> Result<(Fit, Option<Vec<f64>>, f64), String> {
    let nu = dof(&fit, &w);
    let q90 = ChiSquared::new(nu)
        .map(|d| d.inverse_cdf(0.9))
        .unwrap_or(f64::INFINITY);
    if nu <= 0.0 || !fit.converged || weighted_cost(&fit.r, &w) <= q90 {
        return Ok((fit, Some(w), 0.0));
    }
    let within: Vec<f64> = w.iter().map(|w| 1.0 / w).collect();
    let (mut weights, mut extra) = (w, 0.0);
    for _ in 0..3 {
        let tau2 = extra_variance(&fit.r, &within, dof(&fit, &weights));
        if !fit.converged || tau2 <= 0.0 {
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
fn extra_variance(r: &[f64], sigmas: &[f64], dof: f64) -> f64 {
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
fn stated_extra_variance(fit: &Fit, weights: &[f64], extra: f64, nu: f64) -> f64 {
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
fn within_pose(weights: &[f64], extra: f64) -> Vec<f64> {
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
fn upper_factor_95(fit: &Fit, weights: &[f64], fitted: f64, stated: f64, nu: f64) -> Option<f64> {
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
fn needed_poses(model: NormModel, prior: Option<f64>) -> usize {
    match (model, prior) {
        (NormModel::Full, Some(_)) => NormModel::Scale.parameters(),
        _ => model.parameters(),
    }
}

fn too_few(model: NormModel, needed: usize, got: usize) -> Error {
    Error::TooFewPositions {
        solver: match model {
            NormModel::Full => "orientation-free (full model)",
            NormModel::Scale => "orientation-free (scale model)",
        },
        needed,
        got,
        advice: "record 12 or more still poses spread over all directions (faces, edges and corners of a box)",
    }
}

/// The noise scale of a fit with `dof` spare poses and weighted cost `chi2`: with weights,
/// factor 1 (the weights already hold the extra per-pose error that an excess of the
/// residuals calls for, see [`with_extra_error`]); without weights (no within-pose
/// scatter) the residuals.
fn noise_scale(
    weighted: bool,
    chi2: f64,
    dof: usize,
    n_par: usize,
) -> Result<(NoiseSource, f64), Error> {
    Ok(match (weighted, dof) {
        (false, 0) => {
            return Err(Error::TooFewPositions {
                solver: "orientation-free",
                needed: n_par + 1,
                got: n_par,
                advice: "the levels carry no within-pose scatter (zero standard errors), so \
                         the noise can only come from spare poses; record more poses",
            });
        }
        (false, _) => (NoiseSource::Residuals, chi2 / dof as f64),
        (true, _) => (NoiseSource::WithinPose, 1.0),
    })
}

/// Makes the diagonal of L positive: flipping the sign of a row leaves every norm
/// unchanged, so the parameters (and their covariance) are sign-fixed the same way and
/// the quality refers to them.
fn fix_signs(theta: &mut Theta, cov: &mut Cov) {
    let rows_of = [[3usize, 0, 0], [4, 5, 0], [6, 7, 8]];
    for row in 0..3 {
        if theta[rows_of[row][row]] < 0.0 {
            for &k in &rows_of[row][..=row] {
                theta[k] = -theta[k];
                for m in 0..9 {
                    cov[(k, m)] = -cov[(k, m)];
                    cov[(m, k)] = -cov[(m, k)];
                }
            }
        }
    }
}

/// Standard deviations of the entries of `K = L^-1 R^T` by linear propagation,
/// `dK = -L^-1 dL L^-1 R^T`; the Procrustes rotation is taken as exact (its uncertainty
/// is not propagated).
fn matrix_std(l_inv: &Matrix3<f64>, rotation: &Matrix3<f64>, cov: &Cov) -> Matrix3<f64> {
    let mut k_std = Matrix3::zeros();
    for (i, j) in (0..3).flat_map(|i| (0..3).map(move |j| (i, j))) {
        let grad: SVector<f64, 6> = SVector::from_fn(|c, _| {
            let (pr, qc) = quality::L_ENTRIES[c];
            let mut e = Matrix3::zeros();
            e[(pr, qc)] = 1.0;
            -(l_inv * e * l_inv * rotation.transpose())[(i, j)]
        });
        let sub = cov.fixed_view::<6, 6>(3, 3);
        k_std[(i, j)] = (grad.transpose() * sub * grad)[(0, 0)].max(0.0).sqrt();
    }
    k_std
}

impl OrientationFree {
    /// One model fitted with an optional Gaussian prior (standard deviation, dimensionless)
    /// on the cross-axis terms (full model only), checked and turned into a calibration.
    fn solve_with_prior(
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
    fn solve_with_extra(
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
        let (fit, w, extra) = fit_model(
            initial_guess(&a),
            levels,
            model,
            self.max_iterations,
            prior,
            fixed_extra,
        )
        .map_err(|reason| Error::SolverFailed {
            solver: "orientation-free",
            reason,
        })?;
        let theta = fit.theta;
        let unit = vec![1.0; p];
        let wv = w.as_deref().unwrap_or(&unit);
        // Without within-pose weights the prior was not applied (its scale is chi-square).
        let prior = prior.filter(|_| w.is_some());
        let dof = p.saturating_sub(needed_poses(model, prior));
        // Directions for messages (the spread of the poses under the fitted parameters).
        let dirs0 = directions(&theta, &a);
        // The stated extra variance replaces the fitted one in the weights the covariance
        // is computed with: w = 1 / sqrt(s^2 + extra) becomes 1 / sqrt(s^2 + stated).
        let nu = effective_dof(&fit, wv, model, prior);
        let fitted_extra = extra;
        let stated_extra =
            (state && w.is_some()).then(|| stated_extra_variance(&fit, wv, extra, nu));
        let (extra, stated_w) = match stated_extra {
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
            .then(|| upper_factor_95(&fit, wv, fitted_extra, extra, nu))
            .flatten();
        let fitted_extra = stated_w.is_some().then_some(fitted_extra);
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
        // An undetermined parameter first: it is also the usual reason for non-convergence.
        reject_undetermined(
            &quality::parameter_table(&theta, &cov, model),
            p,
            &dirs0,
            cond,
        )?;
        if !fit.converged {
            return Err(Error::SolverFailed {
                solver: "orientation-free",
                reason: not_converged(&fit, w.as_deref()),
            });
        }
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
            },
        )
    }

    /// The calibration of a solved fit: signs fixed, `K` from the lower-triangular
    /// `K^-1` (aligned to the references when asked and all poses have one), its sds and
    /// the fit quality.
    fn calibration(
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
        let l_inv = l.try_inverse().ok_or(Error::SolverFailed {
            solver: "orientation-free",
            reason: "fitted K^-1 is singular".into(),
        })?;
        let k = l_inv * rotation.transpose();
        let model_fit = ErrorModel::new(bias, k)?;
        let k_std = matrix_std(&l_inv, &rotation, &cov);
        let mut cal = Calibration::bare(model_fit, self.name());
        cal.bias_std = Some(Vector3::from_fn(|i, _| cov[(i, i)].max(0.0).sqrt()));
        cal.matrix_std = Some(k_std);
        cal.norm_residuals = solved.residuals;
        cal.condition = Some(solved.cond);
        cal.iterations = Some(solved.iterations);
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

    /// Leave-one-pose-out prediction errors of the norm (mg, per pose) of candidate `c`,
    /// warm-started from the fit to all poses. `Err` says why it cannot be computed.
    fn loo_mg(&self, levels: &[Level], c: Candidate, all: &Theta) -> Result<Vec<f64>, String> {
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
            let (fit, w, _) = fit_model(*all, &rest, c.model, self.max_iterations, c.prior, None)
                .map_err(|e| format!("without pose {}: {e}", i + 1))?;
            if !fit.converged {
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
    fn loo_mg_linearised(
        &self,
        levels: &[Level],
        c: Candidate,
        all: &Theta,
    ) -> Result<Vec<f64>, String> {
        let (fit, w, _) = fit_model(*all, levels, c.model, self.max_iterations, c.prior, None)?;
        if !fit.converged {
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
    fn score(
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
    fn share_extra_error(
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
    fn stated(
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

    fn solve_auto(&self, levels: &[Level]) -> Result<Calibration, Error> {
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
        if let (Err(full_err @ Error::DegenerateDesign { .. }), Ok(cal)) = (full, &fits[scale_at])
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
fn by_evidence(scores: &[ModelScore]) -> Option<usize> {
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
fn full_model_weak(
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
fn log_evidence(q: &FitQuality) -> Option<f64> {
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
fn extra_norm(q: &FitQuality, levels: &[Level]) -> f64 {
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
fn candidate_evidence(c: Candidate, q: &FitQuality, levels: &[Level]) -> Option<f64> {
    (c.model == NormModel::Scale || c.prior.is_some())
        .then(|| log_evidence(q).map(|z| z + extra_norm(q, levels)))
        .flatten()
}

/// The extra per-pose variance (g^2) that every candidate's evidence is computed with:
/// that of the first fit with spare poses in the order plain full model, widest prior to
/// narrowest, scale model (the most flexible fit's residuals hold the least model misfit).
fn shared_extra_variance(fits: &[Result<Calibration, Error>]) -> f64 {
    let order = std::iter::once(0).chain((1..CANDIDATES.len() - 1).rev());
    order
        .chain(std::iter::once(CANDIDATES.len() - 1))
        .filter_map(|k| fits.get(k)?.as_ref().ok()?.quality.as_ref())
        .find(|q| q.dof > 0)
        .map_or(0.0, |q| (q.extra_pose_sd_mg * 1e-3).powi(2))
}

/// The least determined fitted parameter whose g-equivalent sd exceeds
/// [`MAX_PARAMETER_STD`] (or is NaN), as a degenerate-design error naming it.
fn reject_undetermined(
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
struct Solved {
    theta: Theta,
    cov: Cov,
    model: NormModel,
    dof: usize,
    /// With a prior, the residuals' degrees of freedom (see [`effective_dof`]).
    dof_effective: Option<f64>,
    chi2: f64,
    noise_source: quality::NoiseSource,
    /// The noise variance scale.
    s2: f64,
    cond: f64,
    prior: Option<f64>,
    /// The extra per-pose variance stated, g^2.
    extra: f64,
    /// The fitted one (in the weights), g^2, when the stated one is wider.
    fitted_extra: Option<f64>,
    /// How much larger the error per pose may be than stated, at 95 % ([`upper_factor_95`]).
    upper_95: Option<f64>,
    /// Unweighted norm residuals, g.
    residuals: Vec<f64>,
    iterations: usize,
}

/// One candidate of [`ModelSelection::Auto`]: a norm model and, for the full model, an
/// optional Gaussian prior on the cross-axis terms (standard deviation, dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    model: NormModel,
    prior: Option<f64>,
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
const CANDIDATES: [Candidate; 7] = [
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
fn near_axis_only(levels: &[Level], cal: &Calibration) -> bool {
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
fn undetermined_cross_terms(theta: &Theta, levels: &[Level]) -> Vec<WeakParameter> {
    let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
    let mut jac = Mat::<f64>::zeros(a.len(), 9);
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

/// Rotation R minimising sum |R f_i - ref_i|^2 (Kabsch): R = V diag(1, 1, det) U^T from
/// the SVD of sum f_i ref_i^T = U S V^T.
fn procrustes(f: &[Vector3<f64>], levels: &[Level]) -> Matrix3<f64> {
    let h: Matrix3<f64> = f
        .iter()
        .zip(levels)
        .filter_map(|(fi, l)| l.reference.map(|r| fi * r.transpose()))
        .sum();
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Matrix3::identity();
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose()
}

/// The parameter covariance of a fit and what it rests on.
struct Covariance {
    /// Condition number of the information matrix.
    cond: f64,
    /// Covariance of the parameters (noise-scaled, with the prior).
    cov: Cov,
    /// Weighted cost `sum (w_i r_i)^2`.
    chi2: f64,
    noise_source: NoiseSource,
    /// The noise scale.
    s2: f64,
}

/// The covariance of `fit` (weights `wv`; `weighted` when they are within-pose weights),
/// refused as degenerate when the information is singular or too ill-conditioned
/// (`dirs` the poses' directions, for the message).
fn covariance(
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, StandardNormal};

    /// A pose's error through the norm is its reading's error times the gradient with
    /// respect to the reading, not the 9-parameter gradient (whose matrix entries made
    /// the along-direction error sqrt 2 too large at the identity: wandering poses got
    /// 1.35x their error, held-out z 0.72 instead of 0.89 on simulated sessions).
    #[test]
    fn a_pose_error_along_its_direction_goes_through_the_reading_gradient() {
        let mut theta = Theta::zeros();
        (theta[3], theta[5], theta[8]) = (1.0, 1.0, 1.0);
        let s = 1e-4;
        let mut lv = Level::from_mean(None, Vector3::new(1.0, 0.0, 0.0), Vector3::repeat(s), 500);
        lv.along_std_error = Some(0.5 * s);
        let sigma = pose_sigmas(&theta, &[lv.clone()])[0];
        assert!((sigma / (0.5 * s) - 1.0).abs() < 1e-12, "{sigma:e}");
        // Without the along-direction error, the per-axis errors propagate: |g| s = s.
        lv.along_std_error = None;
        let sigma = pose_sigmas(&theta, &[lv])[0];
        assert!((sigma / s - 1.0).abs() < 1e-12, "{sigma:e}");
    }

    /// Scores of the candidates (plain full model first, which has no evidence) with
    /// the given log-evidences and leave-one-out rms values (mg).
    fn scores(ev_loo: &[(f64, f64)]) -> Vec<ModelScore> {
        let one = |ev: Option<f64>, loo: f64| ModelScore {
            model: NormModel::Full,
            cross_axis_prior_sd: None,
            log_evidence: ev,
            loo_rms_mg: Some(loo),
            predicted_rms_mg: Some(0.1),
            score_mg: Some(loo.max(0.1)),
            loo_per_pose_mg: Vec::new(),
            note: None,
        };
        std::iter::once(one(None, 0.01))
            .chain(ev_loo.iter().map(|&(e, l)| one(Some(e), l)))
            .collect()
    }

    #[test]
    fn a_tied_evidence_defers_only_to_a_much_smaller_leave_one_out_error() {
        // The imu1 fold of the constant's docs: the best evidence (index 1) has 2.2x the
        // leave-one-out error of a candidate 0.5 nats below it.
        assert_eq!(
            by_evidence(&scores(&[(-56.8, 0.342), (-57.3, 0.153)])),
            Some(2)
        );
        // Smaller, but not by a third: the evidence keeps its choice.
        assert_eq!(
            by_evidence(&scores(&[(-56.8, 0.342), (-57.3, 0.25)])),
            Some(1)
        );
        // Much smaller, but outside the tie: the evidence keeps its choice.
        assert_eq!(
            by_evidence(&scores(&[(-56.8, 0.342), (-57.9, 0.05)])),
            Some(1)
        );
        // Among several tied ones the smallest leave-one-out wins; the plain full model
        // (index 0, no evidence) is never chosen by the evidence.
        let s = scores(&[(-56.8, 0.3), (-57.0, 0.12), (-57.5, 0.1), (-60.0, 0.01)]);
        assert_eq!(by_evidence(&s), Some(3));
        assert_eq!(by_evidence(&scores(&[])), None);
    }

    #[test]
    fn a_candidate_without_leave_one_out_errors_still_competes_by_its_evidence() {
        let without = |mut s: Vec<ModelScore>, k: usize| {
            s[k].loo_rms_mg = None;
            s[k].score_mg = None;
            s
        };
        // The two-plane session: the priors' refits failed, the scale model's did not.
        let s = without(scores(&[(-73.2, 0.5), (-2265.1, 5.9)]), 1);
        assert_eq!(by_evidence(&s), Some(1));
        // Nor does a tied candidate displace it on leave-one-out errors it cannot have.
        let s = without(scores(&[(-56.8, 0.342), (-57.3, 0.153)]), 1);
        assert_eq!(by_evidence(&s), Some(1));
        // A tied candidate without them cannot take the best's place.
        let s = without(scores(&[(-56.8, 0.342), (-57.3, 0.153)]), 2);
        assert_eq!(by_evidence(&s), Some(1));
    }

    /// `p` hand-held poses of a sensor with 1 % cross-axis terms, 0.3 mg standard error
    /// per axis and 1 mg placement scatter on the norm (so the extra error is active).
    fn session(p: usize, seed: u64) -> Vec<Level> {
        let mut rng = StdRng::seed_from_u64(seed);
        let k = Matrix3::new(1.02, 0.01, -0.012, 0.0, 0.98, 0.008, 0.0, 0.0, 1.01);
        let b = Vector3::new(0.02, -0.01, 0.03);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        (0..p)
            .map(|_| {
                let f = Vector3::new(n(), n(), n()).normalize() * (1.0 + 1e-3 * n());
                let e = Vector3::new(n(), n(), n()) * 3e-4;
                let se = Vector3::repeat(3e-4);
                Level::from_mean(None, b + k * f + e, se, 200)
            })
            .collect()
    }

    /// The linearised leave-one-out errors agree with refitting: per pose within 5 % of
    /// the pose's error (plus 0.02 mg), and in rms within 2 %, for every candidate, at
    /// the pose count where the solver switches (100) and above it. (On 16 poses they
    /// differ by up to 10 %: why short sessions refit.)
    #[test]
    fn linearised_leave_one_out_matches_refits() {
        let solver = OrientationFree::default();
        for (p, seed) in [(EXACT_LOO_MAX_POSES, 1), (150, 2)] {
            let levels = session(p, seed);
            for c in CANDIDATES {
                let Ok(cal) = solver.solve_with_prior(&levels, c.model, c.prior) else {
                    continue;
                };
                let theta = Theta::from_column_slice(&cal.quality.as_ref().unwrap().theta);
                let exact = solver.loo_mg(&levels, c, &theta).unwrap();
                let lin = solver.loo_mg_linearised(&levels, c, &theta).unwrap();
                for (i, (e, l)) in exact.iter().zip(&lin).enumerate() {
                    assert!(
                        (e - l).abs() <= 0.05 * e.abs() + 0.02,
                        "{p} poses, {c:?}, pose {i}: refit {e} mg, linearised {l} mg"
                    );
                }
                let rms = |v: &[f64]| crate::prefilter::rms(v.iter().copied()).unwrap();
                let (re, rl) = (rms(&exact), rms(&lin));
                assert!(
                    (rl / re - 1.0).abs() < 0.02,
                    "{p} poses, {c:?}: rms {re} vs {rl}"
                );
            }
        }
    }
}
