//! `K_g = S T R`: the gyroscope's scale factors, its triad's non-orthogonality and its
//! rotation from the calibrated accelerometer's frame, with their standard deviations.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::{GyroCalibration, central_jacobian, from_params};

/// `K_g` split as `S T R`: `R` the rotation from the calibrated accelerometer's frame to
/// the gyroscope's orthogonal frame (whose x axis is the gyroscope's x sensing axis and
/// whose x-y plane holds its y axis), `T` unit lower-triangular (the gyroscope triad's
/// non-orthogonality in that frame), `S` the scale factors (sensor units per rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct GyroDecomposition {
    /// Scale factor per axis, sensor units per rad/s.
    pub scale: Vector3<f64>,
    /// Non-orthogonality `T[1][0]`, `T[2][0]`, `T[2][1]` (dimensionless, about the angle
    /// in radians by which the y axis leans towards x, and z towards x and y).
    pub non_orthogonality: Vector3<f64>,
    /// The rotation `R` as a rotation vector (axis times angle), degrees: the misalignment
    /// between the two triads.
    pub rotation_deg: Vector3<f64>,
}

impl GyroCalibration {
    /// The decomposition `K_g = S T R` (see [`GyroDecomposition`]), from the QR
    /// decomposition of `K_g^T`.
    pub fn decompose(&self) -> GyroDecomposition {
        decompose_k(&self.matrix)
    }
}

impl GyroDecomposition {
    /// The decomposition `K_g = S T R` of any `K_g` (sensor units per rad/s), as
    /// [`GyroCalibration::decompose`] does it.
    pub fn of(matrix: &Matrix3<f64>) -> Self {
        decompose_k(matrix)
    }
}

/// The decomposition `K_g = S T R` of `matrix` (see [`GyroDecomposition`]).
pub(super) fn decompose_k(matrix: &Matrix3<f64>) -> GyroDecomposition {
    let qr = matrix.transpose().qr();
    let (mut q, r) = (qr.q(), qr.r());
    // K_g = r^T q^T: l = r^T lower-triangular; make its diagonal positive.
    let mut l = r.transpose();
    for c in 0..3 {
        if l[(c, c)] < 0.0 {
            for row in 0..3 {
                l[(row, c)] = -l[(row, c)];
            }
            for row in 0..3 {
                q[(row, c)] = -q[(row, c)];
            }
        }
    }
    let scale = l.diagonal();
    let t = Matrix3::from_diagonal(&scale.map(|s| 1.0 / s)) * l;
    // A reflection left in q (det -1) is not a rotation: the triads differ in handedness.
    let rot = nalgebra::Rotation3::from_matrix_unchecked(q.transpose());
    GyroDecomposition {
        scale,
        non_orthogonality: Vector3::new(t[(1, 0)], t[(2, 0)], t[(2, 1)]),
        rotation_deg: rot.scaled_axis().map(f64::to_degrees),
    }
}

/// The standard deviation of each term of [`decompose_k`] for `K_g = T^-1`, `T`'s nine
/// entries (row-major, `p`) with covariance `cov`: `J cov J^T` with a central-difference
/// Jacobian.
pub(super) fn decomposition_std(p: &DVector<f64>, cov: &DMatrix<f64>) -> GyroDecomposition {
    let terms = |p: &DVector<f64>| -> DVector<f64> {
        let d = from_params(p)
            .try_inverse()
            .map(|k| decompose_k(&k))
            .unwrap_or(GyroDecomposition {
                scale: Vector3::repeat(f64::NAN),
                non_orthogonality: Vector3::repeat(f64::NAN),
                rotation_deg: Vector3::repeat(f64::NAN),
            });
        DVector::from_iterator(
            9,
            d.scale
                .iter()
                .chain(d.non_orthogonality.iter())
                .chain(d.rotation_deg.iter())
                .copied(),
        )
    };
    let j = central_jacobian(p, terms);
    let var = (&j * cov * j.transpose()).diagonal();
    let sd = |k: usize| Vector3::from_fn(|i, _| var[3 * k + i].max(0.0).sqrt());
    GyroDecomposition {
        scale: sd(0),
        non_orthogonality: sd(1),
        rotation_deg: sd(2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gyro::GyroCalibration;

    /// `S T R` built from known parts comes apart into the same parts.
    #[test]
    fn the_decomposition_recovers_scale_non_orthogonality_and_rotation() {
        let s = Vector3::new(1.01, 0.98, 57.3);
        let t = Matrix3::new(1.0, 0.0, 0.0, 0.004, 1.0, 0.0, -0.003, 0.006, 1.0);
        let axis_angle = Vector3::new(0.3, -0.5, 0.2).map(f64::to_radians);
        let r = nalgebra::Rotation3::from_scaled_axis(axis_angle);
        let k = Matrix3::from_diagonal(&s) * t * r.matrix();
        let cal = GyroCalibration {
            bias: Vector3::zeros(),
            bias_std: Vector3::zeros(),
            matrix: k,
            matrix_std: Matrix3::zeros(),
            moves: Vec::new(),
            rms_deg: 0.0,
            nominal_rms_deg: 0.0,
            turned_deg: Vector3::zeros(),
            weak: Vec::new(),
            ridge: 0.0,
            turns: Vec::new(),
            decomposition_std: decompose_k(&Matrix3::identity()),
            termination: crate::quality::Termination::SmallStep,
            iterations: 1,
        };
        let d = cal.decompose();
        assert!((d.scale - s).norm() < 1e-12, "{:?}", d.scale);
        assert!((d.non_orthogonality - Vector3::new(0.004, -0.003, 0.006)).norm() < 1e-12);
        assert!(
            (d.rotation_deg - Vector3::new(0.3, -0.5, 0.2)).norm() < 1e-9,
            "{:?}",
            d.rotation_deg
        );
    }
}
