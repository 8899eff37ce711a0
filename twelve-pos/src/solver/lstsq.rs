//! Dense linear least squares by Householder QR (nalgebra), for the small tall systems
//! the solvers build: a few columns, one row per position or pose.

use nalgebra::{DMatrix, DVector};

/// A least-squares solution `x` minimising `|a x - y|` (2-norm) and the QR factor `R`
/// (`n x n`, upper triangular, `a = Q R`) whose inverse gives `(a^T a)^-1 = R^-1 R^-T`.
///
/// `None` when `a` has fewer rows than columns, when the sizes disagree, or when `R` has
/// a zero on its diagonal (`a` is rank deficient).
///
/// For example (crate-private, so not a doctest):
/// ```text
/// // A line through (0, 1), (1, 3), (2, 5): intercept 1, slope 2.
/// let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0]);
/// let (x, _) = solve(a, DVector::from_column_slice(&[1.0, 3.0, 5.0])).unwrap();
/// ```
pub(crate) fn solve(a: DMatrix<f64>, y: DVector<f64>) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = a.ncols();
    if a.nrows() < n || a.nrows() != y.len() {
        return None;
    }
    let qr = a.qr();
    // Q^T y by the Householder reflections themselves (no explicit Q).
    let mut qty = y;
    qr.q_tr_mul(&mut qty);
    let r = qr.r();
    let x = r.solve_upper_triangular(&qty.rows(0, n).into_owned())?;
    Some((x, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_line_is_recovered_to_rounding() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0]);
        let (x, r) = solve(a.clone(), DVector::from_column_slice(&[1.0, 3.0, 5.0])).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-14 && (x[1] - 2.0).abs() < 1e-14,
            "{x}"
        );
        // R^T R = A^T A.
        assert!((r.transpose() * &r - a.transpose() * &a).norm() < 1e-12);
    }

    #[test]
    fn the_residual_is_orthogonal_to_the_columns() {
        // An overdetermined, inconsistent system: the normal equations must hold.
        let a = DMatrix::from_fn(7, 3, |i, j| ((i * 3 + j * 5) % 7) as f64 + 0.5 * j as f64);
        let y = DVector::from_fn(7, |i, _| (i as f64).sin());
        let (x, _) = solve(a.clone(), y.clone()).unwrap();
        let normal = a.transpose() * (y - &a * x);
        assert!(normal.norm() < 1e-12, "{normal}");
    }

    #[test]
    fn rank_deficient_and_wide_systems_give_none() {
        // A zero column leaves an exact zero on R's diagonal.
        let zero_column = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]);
        assert!(solve(zero_column, DVector::from_column_slice(&[1.0, 2.0, 3.0])).is_none());
        let wide = DMatrix::from_row_slice(1, 2, &[1.0, 2.0]);
        assert!(solve(wide, DVector::from_column_slice(&[1.0])).is_none());
        let short = DMatrix::from_row_slice(2, 1, &[1.0, 2.0]);
        assert!(solve(short, DVector::from_column_slice(&[1.0])).is_none());
    }
}
