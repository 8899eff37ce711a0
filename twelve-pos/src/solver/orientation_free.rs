use accel_model::ErrorModel;
use faer::{Mat, linalg::solvers::SolveLstsq};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::Solver;
use crate::{Calibration, Error, Level};

type Theta = SVector<f64, 9>;

/// Largest condition number of the Jacobian at the solution that is accepted.
pub const MAX_JACOBIAN_CONDITION: f64 = 1e5;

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
/// **Initial guess** from the data: an axis-aligned ellipsoid fitted by linear least
/// squares (centre = bias, semi-axes = scales), falling back to the mean and RMS radius.
/// **Convergence**: relative cost change < 1e-14 or step < 1e-12 relative, within 200
/// iterations; otherwise [`Error::SolverFailed`]. **Uncertainty**: covariance
/// `s^2 (J^T J)^-1` with `s^2` the residual variance, propagated to `K`.
///
/// # Errors
/// Fewer than 9 poses ([`Error::TooFewPositions`]; record 12 or more), poses too close to
/// each other or on a plane ([`Error::DegenerateDesign`] with the condition number),
/// no convergence ([`Error::SolverFailed`]).
///
/// # References
/// D. Tedaldi, A. Pretto, E. Menegatti, "A robust and easy to implement method for IMU
/// calibration without external equipments", ICRA 2014.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationFree {
    align: bool,
    max_iterations: usize,
}

impl Default for OrientationFree {
    fn default() -> Self {
        Self {
            align: true,
            max_iterations: 200,
        }
    }
}

impl OrientationFree {
    /// Whether to rotate the frame onto known references when every level has one
    /// (default true).
    pub fn with_alignment(mut self, align: bool) -> Self {
        self.align = align;
        self
    }

    /// Iteration limit (default 200).
    pub fn with_max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n.max(1);
        self
    }
}

fn lower(theta: &Theta) -> Matrix3<f64> {
    Matrix3::new(
        theta[3], 0.0, 0.0, theta[4], theta[5], 0.0, theta[6], theta[7], theta[8],
    )
}

/// Residuals |L (A_i - b)| - 1 (g) and their Jacobian (P x 9).
fn residuals(theta: &Theta, a: &[Vector3<f64>], jac: Option<&mut Mat<f64>>) -> Vec<f64> {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let l = lower(theta);
    let mut r = Vec::with_capacity(a.len());
    let mut jac = jac;
    for (i, ai) in a.iter().enumerate() {
        let u = ai - b;
        let v = l * u;
        let n = v.norm();
        r.push(n - 1.0);
        if let Some(j) = jac.as_deref_mut() {
            let g = l.transpose() * v / n; // d n / d u
            for k in 0..3 {
                j[(i, k)] = -g[k];
            }
            // d n / d L_jk = v_j u_k / n for the lower-triangular entries.
            let entries = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];
            for (c, (p, q)) in entries.iter().enumerate() {
                j[(i, 3 + c)] = v[*p] * u[*q] / n;
            }
        }
    }
    r
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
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

/// Largest condition number of the pose geometry accepted (see [`geometry_condition`]).
///
/// Measured: 9 random poses about 28, 12 about 7, 30 about 3.5; the paper's twelve
/// positions placed exactly: infinite, with 0.5 deg placement error about 420 (the fit
/// would feed on the placement noise), with 2 deg about 50; 20 poses within 20 deg of
/// each other about 7e5.
pub const MAX_GEOMETRY_CONDITION: f64 = 100.0;

/// Condition number of the pose directions' quadric design, rows
/// `[x^2, y^2, z^2, xy, xz, yz, x, y, z]` with unit columns: the nine parameters are
/// identifiable only when these rows span nine dimensions. Poses only along the axes
/// (the paper's twelve, the classic six) leave the `xy, xz, yz` columns zero: the
/// cross-axis terms are then invisible to a norm, however many repeats.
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
    gram_condition(&raw)
}

/// Condition number of a matrix `X` from its Gram matrix `X^T X`: sqrt of the eigenvalue
/// ratio; infinite when singular.
fn gram_condition(gram: &SMatrix<f64, 9, 9>) -> f64 {
    let eig = gram.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// [`gram_condition`] after scaling `X` to unit-norm columns.
fn normalised_condition(raw: &SMatrix<f64, 9, 9>) -> f64 {
    let d = SVector::<f64, 9>::from_fn(|k, _| raw[(k, k)].sqrt());
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return f64::INFINITY;
    }
    gram_condition(&SMatrix::<f64, 9, 9>::from_fn(|a, b| {
        raw[(a, b)] / (d[a] * d[b])
    }))
}

/// Directions `L (A_i - b)` normalised, under parameters `theta`.
fn directions(theta: &Theta, a: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let l = lower(theta);
    a.iter().map(|x| (l * (x - b)).normalize()).collect()
}

fn degenerate(p: usize, dirs: &[Vector3<f64>], condition: f64) -> Error {
    let spread = dirs
        .iter()
        .flat_map(|u| dirs.iter().map(move |v| u.angle(v)))
        .fold(0.0, f64::max);
    Error::DegenerateDesign {
        condition,
        reason: format!(
            "the {p} poses (spanning {:.0} degrees) do not determine bias, scale and cross-axis \
             terms from |f| = 1 g alone; record 12 or more poses covering all directions (each axis \
             up and down, and tilts in between, not only axis-aligned faces)",
            spread.to_degrees()
        ),
    }
}

/// `J^T J` of the P x 9 Jacobian.
fn gram(j: &Mat<f64>) -> SMatrix<f64, 9, 9> {
    SMatrix::<f64, 9, 9>::from_fn(|a, b| (0..j.nrows()).map(|i| j[(i, a)] * j[(i, b)]).sum())
}

impl Solver for OrientationFree {
    fn name(&self) -> &'static str {
        "orientation-free"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        let p = levels.len();
        if p < 9 {
            return Err(Error::TooFewPositions {
                solver: self.name(),
                needed: 9,
                got: p,
                advice: "record 12 or more still poses spread over all directions (faces, edges and corners of a box)",
            });
        }
        let a: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
        let mut theta = initial_guess(&a);
        let dirs = directions(&theta, &a);
        let geometry = geometry_condition(&dirs);
        if geometry.is_nan() || geometry > MAX_GEOMETRY_CONDITION {
            return Err(degenerate(p, &dirs, geometry));
        }
        let mut jac = Mat::<f64>::zeros(p, 9);
        let mut r = residuals(&theta, &a, Some(&mut jac));
        let mut c = cost(&r);
        let mut lambda: f64 = 1e-3;
        let mut converged = false;
        let mut iterations = 0;
        while iterations < self.max_iterations {
            iterations += 1;
            // Augmented least squares [J; sqrt(lambda) D] delta = [-r; 0], D = column norms
            // (Marquardt scaling), solved by QR rather than the normal equations.
            let scale: Vec<f64> = (0..9)
                .map(|k| {
                    (0..p)
                        .map(|i| jac[(i, k)].powi(2))
                        .sum::<f64>()
                        .sqrt()
                        .max(1e-300)
                })
                .collect();
            let aug = Mat::<f64>::from_fn(p + 9, 9, |i, k| {
                if i < p {
                    jac[(i, k)]
                } else if i - p == k {
                    lambda.sqrt() * scale[k]
                } else {
                    0.0
                }
            });
            let rhs = Mat::<f64>::from_fn(p + 9, 1, |i, _| if i < p { -r[i] } else { 0.0 });
            let delta = aug.qr().solve_lstsq(&rhs);
            let step = Theta::from_fn(|k, _| delta[(k, 0)]);
            if !step.iter().all(|v| v.is_finite()) {
                break;
            }
            let trial = theta + step;
            let rt = residuals(&trial, &a, None);
            let ct = cost(&rt);
            if ct < c {
                let small_step = step.norm() <= 1e-12 * (theta.norm() + 1e-12);
                let small_gain = (c - ct) <= 1e-14 * c.max(1e-300);
                theta = trial;
                r = residuals(&theta, &a, Some(&mut jac));
                c = ct;
                lambda = (lambda / 3.0).max(1e-12);
                if small_step || small_gain || c == 0.0 {
                    converged = true;
                    break;
                }
            } else {
                lambda *= 4.0;
                if lambda > 1e12 {
                    // No descent direction left: at a minimum to machine precision.
                    converged = step.norm() <= 1e-8 * (theta.norm() + 1e-12);
                    break;
                }
            }
        }
        let jtj = gram(&jac);
        let cond = normalised_condition(&jtj);
        if cond.is_nan() || cond > MAX_JACOBIAN_CONDITION {
            return Err(degenerate(p, &directions(&theta, &a), cond));
        }
        if !converged {
            return Err(Error::SolverFailed {
                solver: self.name(),
                reason: format!(
                    "Levenberg-Marquardt did not converge in {iterations} iterations (cost {c:.3e}); check that the levels are still poses of one sensor"
                ),
            });
        }
        // Positive diagonal of L: flipping the sign of a row leaves every norm unchanged.
        let mut l = lower(&theta);
        for row in 0..3 {
            if l[(row, row)] < 0.0 {
                l.set_row(row, &(-l.row(row)));
            }
        }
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
            solver: self.name(),
            reason: "fitted K^-1 is singular".into(),
        })?;
        let k = l_inv * rotation.transpose();
        let model = ErrorModel::new(bias, k)?;
        // Covariance of theta: s^2 (J^T J)^-1, s^2 = RSS / (P - 9) (NaN-free for P = 9: s = 0).
        let dof = (p - 9).max(1) as f64;
        let s2 = c / dof;
        let cov = jtj.try_inverse().unwrap_or_else(SMatrix::zeros) * s2;
        // dK = -K dL K' where K' = L^-1 (then rotated): entries of K by linear propagation.
        // The Procrustes rotation is taken as exact (its uncertainty is not propagated).
        let entries = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];
        let mut k_std = Matrix3::zeros();
        for (i, j) in (0..3).flat_map(|i| (0..3).map(move |j| (i, j))) {
            // Gradient of K_ij with respect to the six L entries.
            let grad: SVector<f64, 6> = SVector::from_fn(|c, _| {
                let (pr, qc) = entries[c];
                let mut e = Matrix3::zeros();
                e[(pr, qc)] = 1.0;
                -(l_inv * e * l_inv * rotation.transpose())[(i, j)]
            });
            let sub = cov.fixed_view::<6, 6>(3, 3);
            k_std[(i, j)] = (grad.transpose() * sub * grad)[(0, 0)].max(0.0).sqrt();
        }
        let mut cal = Calibration::bare(model, self.name());
        cal.bias_std = Some(Vector3::from_fn(|i, _| cov[(i, i)].max(0.0).sqrt()));
        cal.matrix_std = Some(k_std);
        cal.residuals = r.iter().map(|&e| Vector3::new(e, 0.0, 0.0)).collect();
        cal.condition = Some(cond);
        cal.iterations = Some(iterations);
        Ok(cal)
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
