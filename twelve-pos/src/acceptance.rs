//! Production acceptance: a unit's calibration checked against limits, as a factory line
//! does before it flashes the result. The checks are on the calibration alone (bias and
//! scale in g through `K`'s diagonal, the predicted norm error of orientation-free fits),
//! so the same limits serve any solver and any sensor unit.

use crate::Calibration;

/// Acceptance limits; `None` is not checked.
///
/// # Example
/// ```
/// use twelve_pos::{Calibration, acceptance::{Limits, Violation}};
/// use twelve_pos::accel_model::ErrorModel;
/// use twelve_pos::nalgebra::{Matrix3, Vector3};
/// // 16384 counts per g, a bias of 0.15 g on x.
/// let model = ErrorModel::new(Vector3::new(0.15 * 16384.0, 0.0, 0.0), Matrix3::identity() * 16384.0)?;
/// let cal = Calibration::bare(model, "imported");
/// let limits = Limits { max_bias_g: Some(0.1), ..Limits::default() };
/// let v = limits.violations(&cal, &[16384.0; 3]);
/// assert!(matches!(v[..], [Violation::Bias { axis: 0, .. }]));
/// assert_eq!(v[0].to_string(), "bias x 0.1500 g over the limit 0.1 g");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Limits {
    /// Largest `|b_i| / K_ii`, g.
    pub max_bias_g: Option<f64>,
    /// Largest `|K_ii / nominal_i - 1|` (dimensionless).
    pub max_scale_error: Option<f64>,
    /// Largest predicted rms norm error over the sphere, mg (orientation-free fits).
    pub max_norm_error_mg: Option<f64>,
}

/// One limit a unit exceeds. `axis` is 0, 1, 2 for x, y, z.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Violation {
    /// `|b_i| / K_ii` (g) over `max` (g).
    Bias {
        /// Axis.
        axis: usize,
        /// The bias in g.
        bias_g: f64,
        /// The limit, g.
        max: f64,
    },
    /// `K_ii / nominal_i - 1` over `max` in magnitude.
    Scale {
        /// Axis.
        axis: usize,
        /// The relative scale error.
        error: f64,
        /// The nominal scale, sensor units per g.
        nominal: f64,
        /// The limit.
        max: f64,
    },
    /// The predicted rms norm error (mg) over `max` (mg).
    NormError {
        /// The predicted error, mg.
        mg: f64,
        /// The limit, mg.
        max: f64,
    },
    /// A norm-error limit was set but the method predicts none (known-position solvers).
    NormErrorUnavailable {
        /// The solver's name.
        method: String,
    },
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Violation::Bias { axis, bias_g, max } => {
                write!(
                    f,
                    "bias {} {bias_g:.4} g over the limit {max} g",
                    AXES[*axis]
                )
            }
            Violation::Scale {
                axis,
                error,
                nominal,
                max,
            } => write!(
                f,
                "scale {} {error:+.4} off nominal {} over the limit {max}",
                AXES[*axis],
                crate::numbers::significant(*nominal, 7)
            ),
            Violation::NormError { mg, max } => {
                write!(f, "predicted norm error {mg:.3} mg over the limit {max} mg")
            }
            Violation::NormErrorUnavailable { method } => write!(
                f,
                "the norm-error limit cannot be checked: method {method} predicts no norm error (use logs, orientation-free)"
            ),
        }
    }
}

impl Limits {
    /// The limits `cal` exceeds, empty when it passes; `nominal` is the nominal scale per
    /// axis in the calibration's sensor units per g (see [`nominal_scale`]).
    pub fn violations(&self, cal: &Calibration, nominal: &[f64; 3]) -> Vec<Violation> {
        let k = cal.model.matrix();
        let b = cal.model.bias();
        let mut out = Vec::new();
        if let Some(max) = self.max_bias_g {
            for axis in 0..3 {
                let bias_g = b[axis].abs() / k[(axis, axis)].abs();
                if bias_g > max {
                    out.push(Violation::Bias { axis, bias_g, max });
                }
            }
        }
        if let Some(max) = self.max_scale_error {
            for axis in 0..3 {
                let error = k[(axis, axis)] / nominal[axis] - 1.0;
                if error.abs() > max {
                    out.push(Violation::Scale {
                        axis,
                        error,
                        nominal: nominal[axis],
                        max,
                    });
                }
            }
        }
        if let Some(max) = self.max_norm_error_mg {
            match cal.quality.as_ref().map(|q| q.predicted_norm_error.rms_mg) {
                Some(mg) if mg > max => out.push(Violation::NormError { mg, max }),
                Some(_) => {}
                None => out.push(Violation::NormErrorUnavailable {
                    method: cal.method.to_string(),
                }),
            }
        }
        out
    }
}

/// The nominal scale per axis of a batch of one part type: the median of `K_ii` over the
/// calibrations (NaN for none).
pub fn nominal_scale<'a>(cals: impl IntoIterator<Item = &'a Calibration>) -> [f64; 3] {
    let ks: Vec<[f64; 3]> = cals
        .into_iter()
        .map(|c| {
            let k = c.model.matrix();
            [k[(0, 0)], k[(1, 1)], k[(2, 2)]]
        })
        .collect();
    std::array::from_fn(|i| {
        let mut v: Vec<f64> = ks.iter().map(|k| k[i]).collect();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    })
}
