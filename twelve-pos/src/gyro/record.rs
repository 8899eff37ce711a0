//! The gyroscope as a calibration file holds it ([`GyroRecord`]).

use nalgebra::Matrix3;
#[cfg(feature = "io")]
use nalgebra::Vector3;

use super::GyroCalibration;
#[cfg(feature = "io")]
use crate::{Error, SolveError};

/// Convention text of [`GyroRecord::model`].
pub const RECORD_MODEL: &str = "G = bias + matrix w; w in rad/s in the calibrated accelerometer frame; correction w = matrix^-1 (G - bias)";

/// Convention text of [`DecompositionRecord::convention`].
pub const RECORD_DECOMPOSITION: &str = "K_g = S T R: S scale (units per rad/s), T unit lower-triangular non-orthogonality, R rotation from the accelerometer frame (rotation vector, deg)";

/// The gyroscope as a calibration file holds it: the `gyro` object of
/// [`Provenance`](crate::Provenance), written by `accel-cal log` and read back by
/// `apply` and `convert`. `G = bias + matrix w` ([`RECORD_MODEL`]): `bias` in the
/// gyroscope's raw units (`units`), `matrix` row-major in raw units per rad/s, `w` in
/// rad/s in the calibrated accelerometer's frame. Only `bias` and `matrix` are required
/// when reading.
///
/// # Example
/// ```
/// use twelve_pos::gyro::GyroRecord;
/// let rec: GyroRecord = serde_json::from_str(
///     r#"{"bias": [0.01, 0, 0], "matrix": [[1,0,0],[0,1,0],[0,0,1]], "units": "rad/s"}"#)?;
/// let part = rec.part()?;
/// let w = part.matrix.try_inverse().unwrap() * (nalgebra::Vector3::new(0.51, 0.0, 0.0) - part.bias);
/// assert!((w.x - 0.5).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct GyroRecord {
    /// `b_g`, raw units.
    pub bias: [f64; 3],
    /// Standard deviation of `bias`.
    #[serde(default)]
    pub bias_std: [f64; 3],
    /// `K_g = S T R` ([`GyroDecomposition`](super::GyroDecomposition)).
    #[serde(default)]
    pub decomposition: Option<DecompositionRecord>,
    /// Root mean square of the moves' residuals under 5-fold cross-validation over the
    /// moves, degrees, when scored.
    #[serde(default)]
    pub held_out_rms_deg: Option<f64>,
    /// [`GyroCalibration::iterations`] (absent in files written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// `K_g`, row-major, raw units per rad/s.
    pub matrix: [[f64; 3]; 3],
    /// Standard deviation of `matrix` (the fit's and the accelerometer's, in quadrature).
    #[serde(default)]
    pub matrix_std: [[f64; 3]; 3],
    /// The part of `matrix_std` that the accelerometer calibration's uncertainty adds
    /// ([`accel_contribution`](super::accel_contribution)), when computed.
    #[serde(default)]
    pub matrix_std_from_accel: Option<[[f64; 3]; 3]>,
    /// The model in words ([`RECORD_MODEL`]).
    #[serde(default)]
    pub model: String,
    /// Each move's residual before and after the fit.
    #[serde(default)]
    pub moves: Vec<MoveRecord>,
    /// [`GyroCalibration::nominal_rms_deg`], degrees.
    #[serde(default)]
    pub nominal_rms_deg: f64,
    /// [`GyroCalibration::ridge`].
    #[serde(default)]
    pub ridge: f64,
    /// [`GyroCalibration::rms_deg`], degrees.
    #[serde(default)]
    pub rms_deg: f64,
    /// [`GyroCalibration::termination`]: why the fit stopped (absent in files written
    /// before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub termination: Option<crate::quality::Termination>,
    /// [`GyroCalibration::turned_deg`], degrees.
    #[serde(default)]
    pub turned_deg: [f64; 3],
    /// [`GyroCalibration::turns`]: the full turns whose known angle held a scale.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub turns: Vec<TurnRecord>,
    /// The gyroscope's raw unit (`"rad/s"`, `"deg/s"`).
    #[serde(default)]
    pub units: String,
    /// [`GyroCalibration::weak`].
    #[serde(default)]
    pub weak: Vec<String>,
}

/// [`GyroDecomposition`](super::GyroDecomposition) in a file, with the standard deviation of each term
/// ([`GyroCalibration::decomposition_std`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct DecompositionRecord {
    /// The decomposition in words ([`RECORD_DECOMPOSITION`]).
    pub convention: String,
    /// [`GyroDecomposition::non_orthogonality`](super::GyroDecomposition::non_orthogonality).
    pub non_orthogonality: [f64; 3],
    /// Its standard deviation.
    #[serde(default)]
    pub non_orthogonality_std: [f64; 3],
    /// [`GyroDecomposition::rotation_deg`](super::GyroDecomposition::rotation_deg), degrees.
    pub rotation_deg: [f64; 3],
    /// Its standard deviation, degrees.
    #[serde(default)]
    pub rotation_deg_std: [f64; 3],
    /// [`GyroDecomposition::scale`](super::GyroDecomposition::scale), raw units per rad/s.
    pub scale: [f64; 3],
    /// Its standard deviation.
    #[serde(default)]
    pub scale_std: [f64; 3],
}

/// One [`TurnResidual`](super::TurnResidual) in a file (poses 1-based).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct TurnRecord {
    /// The vertical body axis (`"x"`, `"y"`, `"z"`): the scale the turn holds.
    pub axis: String,
    /// [`TurnResidual::across_deg`](super::TurnResidual::across_deg), degrees.
    #[serde(default)]
    pub across_deg: f64,
    /// The turn's angle with the fitted `K_g`, degrees.
    pub fitted_deg: f64,
    /// The pose the turn starts from, 1-based.
    pub from_pose: usize,
    /// The whole revolutions it was taken as, degrees (signed, about the up direction).
    pub known_deg: f64,
    /// Its angle with the nominal scale, degrees.
    pub nominal_deg: f64,
    /// The sd given to its known angle, degrees.
    pub sd_deg: f64,
}

/// One [`MoveResidual`](super::MoveResidual) in a file (poses 1-based).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct MoveRecord {
    /// Rotation angle of the move, degrees.
    pub angle_deg: f64,
    /// Residual after the fit, degrees.
    pub fitted_deg: f64,
    /// The pose the move starts from, 1-based.
    pub from_pose: usize,
    /// Residual before the fit (nominal scale), degrees.
    pub nominal_deg: f64,
}

impl GyroRecord {
    /// The record of `g`: `units` the gyroscope's raw unit, `held_out_rms_deg` from
    /// [`cross_validate`](super::cross_validate), `from_accel` from [`accel_contribution`](super::accel_contribution) (already in
    /// `g.matrix_std` when the caller added it).
    pub fn new(
        g: &GyroCalibration,
        units: &str,
        held_out_rms_deg: Option<f64>,
        from_accel: Option<&Matrix3<f64>>,
    ) -> Self {
        let (d, e) = (g.decompose(), &g.decomposition_std);
        Self {
            bias: g.bias.into(),
            bias_std: g.bias_std.into(),
            decomposition: Some(DecompositionRecord {
                convention: RECORD_DECOMPOSITION.into(),
                non_orthogonality: d.non_orthogonality.into(),
                non_orthogonality_std: e.non_orthogonality.into(),
                rotation_deg: d.rotation_deg.into(),
                rotation_deg_std: e.rotation_deg.into(),
                scale: d.scale.into(),
                scale_std: e.scale.into(),
            }),
            held_out_rms_deg,
            iterations: Some(g.iterations),
            matrix: crate::calibration::rows(&g.matrix),
            matrix_std: crate::calibration::rows(&g.matrix_std),
            matrix_std_from_accel: from_accel.map(crate::calibration::rows),
            model: RECORD_MODEL.into(),
            moves: g
                .moves
                .iter()
                .map(|m| MoveRecord {
                    angle_deg: m.angle_deg,
                    fitted_deg: m.after_deg,
                    from_pose: m.from + 1,
                    nominal_deg: m.before_deg,
                })
                .collect(),
            nominal_rms_deg: g.nominal_rms_deg,
            ridge: g.ridge,
            rms_deg: g.rms_deg,
            termination: Some(g.termination),
            turned_deg: g.turned_deg.into(),
            turns: g
                .turns
                .iter()
                .map(|t| TurnRecord {
                    axis: ["x", "y", "z"][t.axis.min(2)].into(),
                    across_deg: t.across_deg,
                    fitted_deg: t.fitted_deg,
                    from_pose: t.from + 1,
                    known_deg: t.known_deg,
                    nominal_deg: t.nominal_deg,
                    sd_deg: t.sd_deg,
                })
                .collect(),
            units: units.into(),
            weak: g.weak.clone(),
        }
    }

    /// The bias and `K_g` of the record, checked: every entry finite and `K_g`
    /// invertible, so `w = K_g^-1 (G - b_g)` can correct samples.
    ///
    /// # Errors
    /// [`SolveError::Implausible`] for a non-finite entry or a singular `K_g`.
    #[cfg(feature = "io")]
    pub fn part(&self) -> Result<crate::interop::GyroPart, Error> {
        let bias = Vector3::from(self.bias);
        let matrix = Matrix3::from_fn(|i, j| self.matrix[i][j]);
        if !(bias.iter().chain(matrix.iter()).all(|v| v.is_finite())) {
            return Err(Error::Solve(SolveError::Implausible {
                reason: "the gyroscope's bias or matrix has an entry that is not finite".into(),
            }));
        }
        let peak = matrix.abs().max();
        if matrix.determinant().abs() <= (peak * 1e-9).powi(3) {
            return Err(Error::Solve(SolveError::Implausible {
                reason: "the gyroscope's matrix K_g is singular: it cannot correct rates".into(),
            }));
        }
        crate::plausible::check_matrix("the gyroscope's matrix K_g", &matrix)?;
        Ok(crate::interop::GyroPart { bias, matrix })
    }
}
