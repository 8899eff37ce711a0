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

/// One unit of a production batch: its name, its calibration (or why there is none) and
/// what its calibration violates. It passes when it calibrated and violates nothing.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct UnitVerdict<E> {
    /// The unit's name (a file stem, a serial number).
    pub name: String,
    /// Its calibration, or the error that stopped it.
    pub result: Result<Calibration, E>,
    /// The limits it violates (empty when it failed to calibrate: see `result`).
    pub violations: Vec<Violation>,
}

impl<E> UnitVerdict<E> {
    /// Calibrated and within every limit.
    pub fn passed(&self) -> bool {
        self.result.is_ok() && self.violations.is_empty()
    }
}

/// A judged batch: the nominal scale used and every unit's verdict, in input order.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Batch<E> {
    /// Nominal scale per axis (sensor units per g): given, or the median of the units
    /// that calibrated ([`nominal_scale`]).
    pub nominal: [f64; 3],
    /// The units.
    pub units: Vec<UnitVerdict<E>>,
}

impl<E: std::fmt::Display> Batch<E> {
    /// Units that failed (an error or a violated limit).
    pub fn failed(&self) -> usize {
        self.units.iter().filter(|u| !u.passed()).count()
    }

    /// The summary as CSV text, one row per unit: `unit,status,reason,method`, bias and
    /// scale per axis (sensor units, sensor units per g), the six misalignment terms,
    /// the predicted norm error (mg) and `pass`. `describe` words a violation (the CLI
    /// adds the option that set the limit); numbers are written to round-trip.
    ///
    /// # Errors
    /// [`FileError::Io`](crate::FileError::Io) if the CSV writer fails (it writes to memory).
    #[cfg(feature = "io")]
    pub fn summary_csv_with(
        &self,
        describe: impl Fn(&Violation) -> String,
    ) -> Result<String, crate::Error> {
        let fail = |e: &dyn std::fmt::Display| {
            crate::io::io_error("summary", std::io::Error::other(e.to_string()))
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "unit",
            "status",
            "reason",
            "method",
            "bias_x",
            "bias_y",
            "bias_z",
            "scale_x",
            "scale_y",
            "scale_z",
            "cross_xy",
            "cross_xz",
            "cross_yx",
            "cross_yz",
            "cross_zx",
            "cross_zy",
            "predicted_norm_error_mg",
            "pass",
        ])
        .map_err(|e| fail(&e))?;
        for u in &self.units {
            // Names and messages come from the inputs: a unit named `=HYPERLINK(..)`
            // must read as text in a spreadsheet.
            let mut row: Vec<String> = vec![crate::escape::spreadsheet_safe(&u.name)];
            match &u.result {
                Err(reason) => {
                    row.extend([
                        "error".into(),
                        crate::escape::spreadsheet_safe(&reason.to_string()),
                    ]);
                    row.extend(std::iter::repeat_n(String::new(), 14));
                }
                Ok(cal) => {
                    row.push(if u.passed() { "pass" } else { "fail" }.into());
                    let reasons: Vec<String> = u.violations.iter().map(&describe).collect();
                    row.push(crate::escape::spreadsheet_safe(&reasons.join("; ")));
                    row.push(cal.method.clone());
                    let b = cal.model.bias();
                    let d = cal.model.decompose();
                    row.extend((0..3).map(|i| format!("{:?}", b[i])));
                    row.extend((0..3).map(|i| format!("{:?}", d.scale[i])));
                    for (i, j) in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)] {
                        row.push(format!("{:?}", d.misalignment[(i, j)]));
                    }
                    row.push(cal.quality.as_ref().map_or(String::new(), |q| {
                        format!("{:.4}", q.predicted_norm_error.rms_mg)
                    }));
                }
            }
            row.push(u.passed().to_string());
            w.write_record(&row).map_err(|e| fail(&e))?;
        }
        let bytes = w.into_inner().map_err(|e| fail(&e))?;
        String::from_utf8(bytes).map_err(|e| fail(&e))
    }
}

/// Runs a production batch: `calibrate` on every unit (in parallel, rayon, one unit per
/// task; a unit's error fails that unit, never the batch), then every calibration judged
/// against `limits` with the nominal scale given or, when `None`, the median over the
/// units that calibrated (units of one batch are one part type). Verdicts keep the input
/// order.
///
/// # Example
/// ```
/// use twelve_pos::{Calibration, acceptance::{Limits, run_batch}};
/// use twelve_pos::accel_model::ErrorModel;
/// use twelve_pos::nalgebra::{Matrix3, Vector3};
/// // Three "units": biases of 0.01, 0.2 and 0.02 g on x, 16384 counts per g.
/// let units = [("a", 0.01), ("b", 0.2), ("c", 0.02)].map(|(n, b)| (n.to_string(), b));
/// let limits = Limits { max_bias_g: Some(0.1), ..Limits::default() };
/// let batch = run_batch(units, |_name, bias_g: f64| {
///     let model = ErrorModel::new(Vector3::new(bias_g * 16384.0, 0.0, 0.0), Matrix3::identity() * 16384.0)?;
///     Ok::<_, twelve_pos::Error>(Calibration::bare(model, "unit test"))
/// }, &limits, None);
/// assert_eq!(batch.failed(), 1);
/// assert!(!batch.units[1].passed());
/// println!("{}", batch.summary_csv_with(|v| v.to_string())?);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn run_batch<T, E, F>(
    units: impl IntoIterator<Item = (String, T)>,
    calibrate: F,
    limits: &Limits,
    nominal: Option<[f64; 3]>,
) -> Batch<E>
where
    T: Send,
    E: Send,
    F: Fn(&str, T) -> Result<Calibration, E> + Sync,
{
    let units: Vec<(String, T)> = units.into_iter().collect();
    let done: Vec<(String, Result<Calibration, E>)> = crate::par::map(units, |(name, unit)| {
        let result = calibrate(&name, unit);
        (name, result)
    });
    judge(done, limits, nominal)
}

/// Judges units already calibrated (see [`run_batch`]).
pub fn judge<E>(
    units: impl IntoIterator<Item = (String, Result<Calibration, E>)>,
    limits: &Limits,
    nominal: Option<[f64; 3]>,
) -> Batch<E> {
    let units: Vec<(String, Result<Calibration, E>)> = units.into_iter().collect();
    let nominal =
        nominal.unwrap_or_else(|| nominal_scale(units.iter().filter_map(|(_, r)| r.as_ref().ok())));
    let units = units
        .into_iter()
        .map(|(name, result)| UnitVerdict {
            violations: result
                .as_ref()
                .map_or_else(|_| Vec::new(), |cal| limits.violations(cal, &nominal)),
            name,
            result,
        })
        .collect();
    Batch { nominal, units }
}

#[cfg(test)]
mod batch_tests {
    use super::*;
    use accel_model::ErrorModel;
    use nalgebra::{Matrix3, Vector3};

    /// 40 units in parallel: verdicts in input order, a unit's error kept as its reason
    /// (the batch goes on), the nominal the median of the calibrated units, and the
    /// summary one row per unit with the verdict in `pass`.
    #[test]
    fn a_batch_keeps_order_errors_and_the_median_nominal() {
        let units = (0..40).map(|k| (format!("unit-{k:02}"), k));
        let limits = Limits {
            max_scale_error: Some(0.0105),
            ..Limits::default()
        };
        let batch = run_batch(
            units,
            |_, k: usize| {
                if k % 10 == 3 {
                    return Err(format!("unit {k}: empty file"));
                }
                // Scale 16384 (1 + (k - 20) / 1000): units 0..9 are more than 1 % low.
                let s = 16384.0 * (1.0 + (k as f64 - 20.0) / 1000.0);
                let model = ErrorModel::new(Vector3::zeros(), Matrix3::identity() * s)
                    .map_err(|e| e.to_string())?;
                Ok(Calibration::bare(model, "test"))
            },
            &limits,
            None,
        );
        let names: Vec<&str> = batch.units.iter().map(|u| u.name.as_str()).collect();
        let expected: Vec<String> = (0..40).map(|k| format!("unit-{k:02}")).collect();
        assert_eq!(names, expected);
        // The median (element 18 of 36, sorted) of the calibrated scales (k without 3,
        // 13, 23, 33): k = 20, 16384.
        assert!(
            (batch.nominal[0] / 16384.0 - 1.0).abs() < 1e-12,
            "{:?}",
            batch.nominal
        );
        for (k, u) in batch.units.iter().enumerate() {
            let off = (k as f64 - 20.0) / 1000.0;
            let expect_pass = k % 10 != 3 && off.abs() <= 0.0105;
            assert_eq!(u.passed(), expect_pass, "unit {k}: {:?}", u.violations);
        }
        #[cfg(feature = "io")]
        {
            let csv = batch.summary_csv_with(|v| v.to_string()).unwrap();
            assert_eq!(csv.lines().count(), 41);
            assert!(
                csv.lines()
                    .nth(4)
                    .unwrap()
                    .starts_with("unit-03,error,unit 3: empty file")
            );
            assert_eq!(
                batch.failed(),
                batch.units.iter().filter(|u| !u.passed()).count()
            );
        }
    }
}
