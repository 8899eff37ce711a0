//! The norm model's parameters: residuals and their Jacobian, the prior's rows, the
//! starting guess, the geometry's conditioning, and the sign and frame fixes.

use super::*;
use crate::SolveError;

/// Residuals |L (A_i - b)| - 1 (g) and their Jacobian (P x 9).
pub(super) fn residuals(
    theta: &Theta,
    a: &[Vector3<f64>],
    jac: Option<&mut DMatrix<f64>>,
) -> Vec<f64> {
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

pub(super) fn weighted_cost(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(v, w)| (v * w).powi(2)).sum()
}

/// The cross-axis terms as `(numerator, denominator)` indices into theta:
/// `x-y = L10 / L11`, `x-z = L20 / L22`, `y-z = L21 / L22` (see [`crate::quality`]).
pub(super) const CROSS_TERMS: [(usize, usize); 3] = [(4, 5), (6, 8), (7, 8)];

/// The prior's pseudo-residuals `c_k / sd` and their gradients in theta, for a Gaussian
/// prior of standard deviation `sd` on each cross-axis term.
pub(super) fn prior_rows(theta: &Theta, sd: f64) -> [(f64, Theta); 3] {
    CROSS_TERMS.map(|(n, d)| {
        let mut g = Theta::zeros();
        g[n] = 1.0 / (theta[d] * sd);
        g[d] = -theta[n] / (theta[d] * theta[d] * sd);
        (theta[n] / (theta[d] * sd), g)
    })
}

/// The prior's information `sum g g^T` (zero without a prior).
pub(super) fn prior_information(theta: &Theta, prior: Option<f64>) -> Cov {
    prior.map_or(Cov::zeros(), |sd| {
        prior_rows(theta, sd)
            .iter()
            .map(|(_, g)| g * g.transpose())
            .sum()
    })
}

/// The weighted pose cost plus the prior's.
pub(super) fn total_cost(r: &[f64], w: &[f64], theta: &Theta, prior: Option<f64>) -> f64 {
    let p: f64 = prior.map_or(0.0, |sd| {
        prior_rows(theta, sd).iter().map(|(c, _)| c * c).sum()
    });
    weighted_cost(r, w) + p
}

/// Initial guess: axis-aligned ellipsoid `sum_k c_k x_k^2 + d_k x_k = 1` by least squares
/// on coordinates centred and scaled by the data (so raw counts with offsets work).
pub(super) fn initial_guess(a: &[Vector3<f64>]) -> Theta {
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
    let m = DMatrix::from_fn(p, 6, |i, c| {
        if c < 3 {
            y[i][c] * y[i][c]
        } else {
            y[i][c - 3]
        }
    });
    let Some((sol, _)) = crate::solver::lstsq::solve(m, DVector::repeat(p, 1.0)) else {
        return fallback;
    };
    let c = Vector3::new(sol[0], sol[1], sol[2]);
    let d = Vector3::new(sol[3], sol[4], sol[5]);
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
    crate::solver::gram_condition(&raw)
}

/// Condition number of `X` from `X^T X` after scaling `X` to unit-norm columns; infinite
/// when singular.
pub(super) fn normalised_condition(raw: &SMatrix<f64, 9, 9>) -> f64 {
    let d = SVector::<f64, 9>::from_fn(|k, _| raw[(k, k)].sqrt());
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return f64::INFINITY;
    }
    crate::solver::gram_condition(&SMatrix::<f64, 9, 9>::from_fn(|a, b| {
        raw[(a, b)] / (d[a] * d[b])
    }))
}

/// The weighted information `J^T W J` of the free parameters: its column-normalised
/// condition number and its inverse embedded in 9 x 9 (zero rows and columns for fixed
/// parameters), `None` when singular.
pub(super) fn information(jac: &DMatrix<f64>, w: &[f64], free: &[usize]) -> (f64, Option<Cov>) {
    information_with(jac, w, free, &Cov::zeros(), 1.0)
}

/// [`information`] of the posterior: `J^T W J / s2 + prior` (the prior's information is
/// not scaled by the noise scale `s2`: it is knowledge, not data).
pub(super) fn information_with(
    jac: &DMatrix<f64>,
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
pub(super) fn directions(theta: &Theta, a: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let b = Vector3::new(theta[0], theta[1], theta[2]);
    let l = lower(theta);
    a.iter().map(|x| (l * (x - b)).normalize()).collect()
}

pub(super) fn degenerate(p: usize, dirs: &[Vector3<f64>], condition: f64, what: &str) -> Error {
    let spread = dirs
        .iter()
        .flat_map(|u| dirs.iter().map(move |v| u.angle(v)))
        .fold(0.0, f64::max);
    Error::Solve(SolveError::DegenerateDesign {
        condition,
        reason: format!(
            "the {p} poses (spanning {:.0} degrees) do not determine {what} from |f| = 1 g alone; \
             record 12 or more poses covering all directions (each axis up and down, and tilts \
             in between, not only axis-aligned faces)",
            spread.to_degrees()
        ),
    })
}

/// Makes the diagonal of L positive: flipping the sign of a row leaves every norm
/// unchanged, so the parameters (and their covariance) are sign-fixed the same way and
/// the quality refers to them.
pub(super) fn fix_signs(theta: &mut Theta, cov: &mut Cov) {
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
pub(super) fn matrix_std(l_inv: &Matrix3<f64>, rotation: &Matrix3<f64>, cov: &Cov) -> Matrix3<f64> {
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

/// Rotation R minimising sum |R f_i - ref_i|^2 (Kabsch): R = V diag(1, 1, det) U^T from
/// the SVD of sum f_i ref_i^T = U S V^T.
pub(super) fn procrustes(f: &[Vector3<f64>], levels: &[Level]) -> Matrix3<f64> {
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
