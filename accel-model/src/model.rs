use nalgebra::{Matrix3, Vector3};

use crate::Error;

/// Largest 2-norm condition number of `K` that [`ErrorModel::new`] accepts.
///
/// A real accelerometer's `K` is close to a scaled identity (condition near 1); 1e8 leaves
/// eight digits of a double for the corrected reading.
pub const MAX_CONDITION: f64 = 1e8;

/// The accelerometer error model `A = b + K f` (paper Eq. 4).
///
/// - `f`: specific force in g, sensor frame (an upward axis reads +1 g),
/// - `A`: raw output in sensor units,
/// - `b` ([`bias`](Self::bias)): output at zero specific force, sensor units,
/// - `K` ([`matrix`](Self::matrix)): sensor units per g, row `i` maps `f` to axis `i`.
///
/// The inverse of `K` is computed once at construction, so [`correct`](Self::correct)
/// is a multiply-add.
///
/// # Example
/// ```
/// use accel_model::ErrorModel;
/// use nalgebra::{Matrix3, Vector3};
/// // A 16-bit sensor: 32768 counts at 0 g, 16384 counts per g.
/// let model = ErrorModel::new(Vector3::repeat(32768.0), Matrix3::identity() * 16384.0)?;
/// let raw = model.measure(&Vector3::new(0.0, 0.0, 1.0));
/// assert_eq!(raw, Vector3::new(32768.0, 32768.0, 49152.0));
/// # Ok::<(), accel_model::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "RawModel", into = "RawModel")
)]
pub struct ErrorModel {
    bias: Vector3<f64>,
    matrix: Matrix3<f64>,
    inverse: Matrix3<f64>,
}

/// Serialised form: row-major `matrix` as in the calibration JSON files.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct RawModel {
    bias: [f64; 3],
    matrix: [[f64; 3]; 3],
}

#[cfg(feature = "serde")]
impl TryFrom<RawModel> for ErrorModel {
    type Error = Error;
    fn try_from(raw: RawModel) -> Result<Self, Error> {
        let m = raw.matrix;
        ErrorModel::new(Vector3::from(raw.bias), Matrix3::from_fn(|i, j| m[i][j]))
    }
}

#[cfg(feature = "serde")]
impl From<ErrorModel> for RawModel {
    fn from(model: ErrorModel) -> Self {
        RawModel {
            bias: model.bias.into(),
            matrix: model.matrix_rows(),
        }
    }
}

/// `K` split into scale factors and misalignment: `K = diag(scale) (I + misalignment)`.
///
/// `scale` is in sensor units per g; `misalignment` is dimensionless with a zero diagonal,
/// entry `(i, j)` the sensitivity of axis `i` to force along `j` relative to axis `i`'s own
/// scale (for small errors, the misalignment angle in radians).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Decomposition {
    /// Scale factor per axis, sensor units per g (the diagonal of `K`).
    pub scale: Vector3<f64>,
    /// Cross-axis terms, dimensionless, zero diagonal.
    pub misalignment: Matrix3<f64>,
}

impl ErrorModel {
    /// Builds a model from bias `b` (sensor units) and matrix `K` (sensor units per g).
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN/inf entries, [`Error::SingularMatrix`] when the
    /// condition number of `K` exceeds [`MAX_CONDITION`].
    pub fn new(bias: Vector3<f64>, matrix: Matrix3<f64>) -> Result<Self, Error> {
        if !bias.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { what: "bias" });
        }
        if !matrix.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { what: "matrix" });
        }
        let condition = condition_number(&matrix);
        if condition.is_nan() || condition > MAX_CONDITION {
            return Err(Error::SingularMatrix {
                condition,
                limit: MAX_CONDITION,
            });
        }
        let inverse = matrix.try_inverse().ok_or(Error::SingularMatrix {
            condition: f64::INFINITY,
            limit: MAX_CONDITION,
        })?;
        Ok(Self {
            bias,
            matrix,
            inverse,
        })
    }

    /// The ideal sensor: zero bias, `K = I` (outputs in g).
    pub fn identity() -> Self {
        Self {
            bias: Vector3::zeros(),
            matrix: Matrix3::identity(),
            inverse: Matrix3::identity(),
        }
    }

    /// Builds a model from bias, scale factors and misalignment (see [`Decomposition`]).
    ///
    /// # Errors
    /// As [`ErrorModel::new`].
    ///
    /// # Example
    /// ```
    /// use accel_model::{Decomposition, ErrorModel};
    /// use nalgebra::{Matrix3, Vector3};
    /// let parts = Decomposition {
    ///     scale: Vector3::new(1.01, 0.99, 1.02),
    ///     misalignment: Matrix3::new(0.0, 0.002, -0.001, 0.0005, 0.0, 0.003, 0.001, -0.002, 0.0),
    /// };
    /// let model = ErrorModel::from_parts(Vector3::zeros(), &parts)?;
    /// let back = model.decompose();
    /// assert!((back.scale - parts.scale).norm() < 1e-15);
    /// assert!((back.misalignment - parts.misalignment).norm() < 1e-15);
    /// # Ok::<(), accel_model::Error>(())
    /// ```
    pub fn from_parts(bias: Vector3<f64>, parts: &Decomposition) -> Result<Self, Error> {
        let mut unit = parts.misalignment;
        unit.fill_diagonal(1.0);
        Self::new(bias, Matrix3::from_diagonal(&parts.scale) * unit)
    }

    /// Bias `b`, sensor units.
    pub fn bias(&self) -> &Vector3<f64> {
        &self.bias
    }

    /// Matrix `K`, sensor units per g.
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.matrix
    }

    /// `K` as row-major nested arrays (the JSON file layout).
    pub fn matrix_rows(&self) -> [[f64; 3]; 3] {
        core::array::from_fn(|i| core::array::from_fn(|j| self.matrix[(i, j)]))
    }

    /// `K^-1`, g per sensor unit (cached).
    pub fn inverse(&self) -> &Matrix3<f64> {
        &self.inverse
    }

    /// 2-norm condition number of `K`.
    pub fn condition(&self) -> f64 {
        condition_number(&self.matrix)
    }

    /// Raw output `A = b + K f` for specific force `f` in g.
    pub fn measure(&self, f: &Vector3<f64>) -> Vector3<f64> {
        self.bias + self.matrix * f
    }

    /// Specific force `f = K^-1 (A - b)` in g from raw output `A` (sensor units).
    pub fn correct(&self, a: &Vector3<f64>) -> Vector3<f64> {
        self.inverse * (a - self.bias)
    }

    /// The correction as plain `f64` arrays (see [`Correction`](crate::Correction)).
    pub fn correction(&self) -> crate::Correction<f64> {
        crate::Correction::new(
            (*self.bias()).into(),
            core::array::from_fn(|i| core::array::from_fn(|j| self.inverse[(i, j)])),
        )
    }

    /// The correction in `f32` for firmware without a double-precision unit: `K^-1` and
    /// `b` rounded to `f32` (relative error about 6e-8 per entry).
    pub fn correction_f32(&self) -> crate::Correction<f32> {
        let c = self.correction();
        crate::Correction::new(
            c.bias().map(|v| v as f32),
            c.k_inv().map(|row| row.map(|v| v as f32)),
        )
    }

    /// Splits `K` into scale factors and misalignment.
    pub fn decompose(&self) -> Decomposition {
        let scale = self.matrix.diagonal();
        let misalignment = Matrix3::from_fn(|i, j| {
            if i == j {
                0.0
            } else {
                self.matrix[(i, j)] / scale[i]
            }
        });
        Decomposition {
            scale,
            misalignment,
        }
    }
}

impl Default for ErrorModel {
    fn default() -> Self {
        Self::identity()
    }
}

/// 2-norm condition number; infinite for a singular or non-finite matrix.
pub(crate) fn condition_number(m: &Matrix3<f64>) -> f64 {
    // Scaled by the largest entry first: the condition number does not depend on scale,
    // and 1e300 I would otherwise overflow the SVD into "inf".
    let peak = m.amax();
    if !(peak > 0.0 && peak.is_finite()) {
        return f64::INFINITY;
    }
    let sv = (m / peak).singular_values();
    let max = sv.max();
    let min = sv.min();
    if min > 0.0 && max.is_finite() {
        max / min
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn arb_model() -> impl Strategy<Value = ErrorModel> {
        (
            prop::array::uniform3(-1e4..1e4f64),
            prop::array::uniform3(0.2..5e4f64),
            prop::array::uniform6(-0.05..0.05f64),
        )
            .prop_map(|(b, s, m)| {
                let mis = Matrix3::new(0.0, m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0);
                let parts = Decomposition {
                    scale: Vector3::from(s),
                    misalignment: mis,
                };
                ErrorModel::from_parts(Vector3::from(b), &parts).expect("well conditioned")
            })
    }

    proptest! {
        #[test]
        fn correct_inverts_measure(model in arb_model(), f in prop::array::uniform3(-4.0..4.0f64)) {
            let f = Vector3::from(f);
            let back = model.correct(&model.measure(&f));
            // Relative to the scale of the numbers involved: |b| / min scale.
            let scale = 1.0 + model.bias().norm() / model.decompose().scale.min();
            prop_assert!((back - f).norm() <= 1e-9 * scale, "{back} vs {f}");
        }

        #[test]
        fn array_correction_matches_the_model(model in arb_model(), f in prop::array::uniform3(-4.0..4.0f64)) {
            let a = model.measure(&Vector3::from(f));
            let want = model.correct(&a);
            let got = model.correction().correct(a.into());
            // Same arithmetic, other grouping: rounding only.
            let scale = 1.0 + (a - model.bias()).norm() * model.inverse().norm();
            prop_assert!((Vector3::from(got) - want).norm() <= 1e-14 * scale);
            // f32: every input and entry rounded to 24 bits (relative 6e-8); A - b cancels
            // up to |A| / |A - b|, so the bound carries |A| and |b|.
            let got32 = model.correction_f32().correct(a.map(|v| v as f32).into());
            let got32 = Vector3::new(f64::from(got32[0]), f64::from(got32[1]), f64::from(got32[2]));
            let bound = 8.0 * f64::from(f32::EPSILON)
                * (a.norm() + model.bias().norm())
                * model.inverse().norm();
            prop_assert!((got32 - want).norm() <= bound, "{got32} vs {want} (bound {bound})");
        }

        #[test]
        fn decomposition_round_trip(model in arb_model()) {
            let again = ErrorModel::from_parts(*model.bias(), &model.decompose()).unwrap();
            prop_assert!((again.matrix() - model.matrix()).norm() <= 1e-12 * model.matrix().norm());
        }
    }

    #[test]
    fn rejects_singular_and_nan() {
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            ErrorModel::new(Vector3::zeros(), singular),
            Err(Error::SingularMatrix { .. })
        ));
        let ill = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1e-9));
        assert!(matches!(
            ErrorModel::new(Vector3::zeros(), ill),
            Err(Error::SingularMatrix { condition, .. }) if condition > 1e8
        ));
        assert_eq!(
            ErrorModel::new(Vector3::new(f64::NAN, 0.0, 0.0), Matrix3::identity()),
            Err(Error::NonFinite { what: "bias" })
        );
        assert_eq!(
            ErrorModel::new(Vector3::zeros(), Matrix3::identity() * f64::INFINITY),
            Err(Error::NonFinite { what: "matrix" })
        );
    }
}
