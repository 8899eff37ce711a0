//! Poses on the faces of a box as known positions, the rest by their gravity norm: the
//! six-face protocols (imucal's Ferraris session, ArduPilot's and PX4's accelerometer
//! calibration) from a log or a per-pose file without labels, and sessions that mix
//! faces with tilted poses.
//!
//! **Model.** `A = b + K f` as everywhere (sensor units; `f` in g, an upward axis reads
//! +1 g). The fit is over `M = K^-1` and `c = M b`, in which a face's residual
//! `M A - c - f_face` is linear:
//! - every pose gives its norm residual `|M A - c| - 1`, as in
//!   [`OrientationFree`](super::OrientationFree), weighted by the level's noise: no tilt
//!   changes it (the component along a tilted face's axis would be short by `1 - cos`);
//! - a pose on a face gives two more, its components across the face's axis against
//!   zero, which carry the level's noise and the face's placement tilt, a zero-mean error
//!   of [`Faces::with_tilt_sd_deg`] per axis (1 deg by default).
//!
//! So the tilt is carried into the stated uncertainty, the faces fix the frame (the
//! faces' frame: `K`'s off-diagonal terms are the sensor's misalignment against the
//! box), and the tilted poses add what the faces cannot tell. The covariance is
//! `(J^T W J)^-1`, widened by the reduced chi-square when above 1 (Birge ratio), and
//! propagated to `b` and `K`.
//!
//! **Which poses are faces.** A first direction per pose from the poses' own extremes
//! ([`faces::initial_directions`](crate::faces::initial_directions)), then each fit's
//! corrected directions: a pose within [`Faces::with_tolerance_deg`] (5 deg by default)
//! of a face is one. The faces must include each of the three axes (either sign);
//! otherwise they do not fix the frame and [`Faces::solve`] refuses
//! ([`SolveError::DegenerateDesign`]), while [`Auto`] solves orientation-free.

use crate::SolveError;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::{OrientationFree, Solver, reference_residuals};
use crate::{
    Calibration, Error, Level,
    faces::{Face, FaceSummary, initial_directions, nearest},
};

/// Default tolerance within which a pose counts as a face, degrees (5). A box held
/// against a table is within 1-2 deg, a sensor's own misalignment in its case 1-2 deg
/// more; hand-held poses that are not meant as faces were 7.7 deg or more from the
/// nearest face on four of the five real MPU-9150 sessions (the fifth has two poses
/// flat on a table, 0.5 and 0.7 deg off, both along z).
pub const FACE_TOLERANCE_DEG: f64 = 5.0;

/// Default placement tilt of a face, 1 sd per axis, degrees (1).
pub const FACE_TILT_SD_DEG: f64 = 1.0;

/// Poses on a box's faces as known positions, the others by their gravity norm (see the
/// module doc).
///
/// # Example
/// ```
/// use nalgebra::{Matrix3, Vector3};
/// use twelve_pos::{Level, faces::Face, solver::{Faces, Solver}};
/// // A sensor in counts: 2048 per g, offsets of tens of counts, the six faces.
/// let k = Matrix3::new(2048.0, 10.0, -4.0, 0.0, 2040.0, 6.0, 3.0, -8.0, 2100.0);
/// let b = Vector3::new(-6.0, -48.0, -29.0);
/// let levels: Vec<Level> = Face::ALL.iter()
///     .map(|f| Level::from_mean(None, b + k * f.force(), Vector3::repeat(0.2), 1000))
///     .collect();
/// let cal = Faces::default().solve(&levels)?;
/// assert!((cal.model.bias() - b).norm() < 1e-6);
/// assert!((cal.model.matrix() - k).norm() < 1e-6);
/// assert_eq!(cal.faces.as_ref().unwrap().face_count(), 6);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faces {
    tolerance_deg: f64,
    tilt_sd_deg: f64,
}

impl Default for Faces {
    fn default() -> Self {
        Self {
            tolerance_deg: FACE_TOLERANCE_DEG,
            tilt_sd_deg: FACE_TILT_SD_DEG,
        }
    }
}

impl Faces {
    /// The angle within which a pose counts as a face, degrees (default
    /// [`FACE_TOLERANCE_DEG`]).
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless finite and in (0, 45).
    pub fn with_tolerance_deg(mut self, deg: f64) -> Result<Self, Error> {
        let deg = crate::setting::positive("face_tolerance_deg", deg)?;
        if deg >= 45.0 {
            return Err(Error::InvalidSetting {
                name: "face_tolerance_deg",
                value: deg,
                reason: "must be below 45 deg (half the angle between two faces)".into(),
            });
        }
        self.tolerance_deg = deg;
        Ok(self)
    }

    /// The placement tilt of each face (1 sd per axis across it), degrees (default
    /// [`FACE_TILT_SD_DEG`]): the weight of the faces' across-axis residuals and the
    /// stated uncertainty they carry.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless finite and > 0.
    pub fn with_tilt_sd_deg(mut self, deg: f64) -> Result<Self, Error> {
        self.tilt_sd_deg = crate::setting::positive("face_tilt_sd_deg", deg)?;
        Ok(self)
    }

    /// The faces' fit when the poses' faces fix the frame (each axis on a face, either
    /// sign), `Ok(None)` when they do not.
    ///
    /// # Errors
    /// [`SolveError::NonFinite`]-like setting errors for levels that are not finite, and the
    /// fit's (a design the poses do not determine, a singular `K`).
    pub fn try_solve(&self, levels: &[Level]) -> Result<Option<Calibration>, Error> {
        let means: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
        if let Some(k) = means.iter().position(|m| !m.iter().all(|v| v.is_finite())) {
            return Err(Error::InvalidSetting {
                name: "level",
                value: k as f64 + 1.0,
                reason: format!("level {} is not finite", k + 1),
            });
        }
        let Some(dirs) = initial_directions(&means) else {
            return Ok(None);
        };
        let mut assigned = assign(&dirs, self.tolerance_deg);
        // Each fit's corrected directions re-assign the faces (the first directions
        // carry the scale differences and the sensor's misalignment); stop when the
        // assignment holds.
        for _ in 0..4 {
            if !fixes_frame(&assigned) {
                return Ok(None);
            }
            let fit = self.fit(levels, &assigned)?;
            let corrected: Vec<Vector3<f64>> = means.iter().map(|a| fit.m * a - fit.c).collect();
            let again = assign(&corrected, self.tolerance_deg);
            if again == assigned {
                return self.finish(levels, &assigned, &fit, &corrected).map(Some);
            }
            assigned = again;
        }
        Ok(None)
    }

    /// Weighted Gauss-Newton with Levenberg damping over `(M, c)`, from the faces-only
    /// linear solution (or the first directions' scale when the faces alone do not
    /// determine it).
    fn fit(&self, levels: &[Level], faces: &[Option<Face>]) -> Result<Fit, Error> {
        let tilt = self.tilt_sd_deg.to_radians();
        let mut p = start(levels, faces);
        let mut lambda = 1e-6;
        let (mut r, mut j) = residuals(&p, levels, faces, tilt);
        let mut cost = r.norm_squared();
        for _ in 0..100 {
            let jtj = j.transpose() * &j;
            let g = j.transpose() * &r;
            let mut improved = false;
            for _ in 0..30 {
                let mut a = jtj.clone();
                for d in 0..12 {
                    a[(d, d)] += lambda * jtj[(d, d)].max(1e-300);
                }
                let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                    lambda *= 10.0;
                    continue;
                };
                let trial = &p + &step;
                let (r_t, j_t) = residuals(&trial, levels, faces, tilt);
                let c_t = r_t.norm_squared();
                if c_t.is_finite() && c_t <= cost {
                    let small =
                        (cost - c_t) <= 1e-14 * cost.max(1e-300) || step.norm() <= 1e-13 * p.norm();
                    p = trial;
                    r = r_t;
                    j = j_t;
                    cost = c_t;
                    lambda = (lambda / 10.0).max(1e-15);
                    improved = !small;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        let (m, c) = unpack(&p);
        if !cost.is_finite() || m.try_inverse().is_none() {
            return Err(Error::Solve(SolveError::SolverFailed {
                solver: "faces",
                reason: "the fit over the faces did not reach a finite, invertible K".into(),
            }));
        }
        Ok(Fit {
            p,
            m,
            c,
            cost,
            jac: j,
            rows: r.len(),
        })
    }

    /// The calibration of a converged fit: `b`, `K`, their sds, the residuals and the
    /// faces' summary.
    fn finish(
        &self,
        levels: &[Level],
        faces: &[Option<Face>],
        fit: &Fit,
        corrected: &[Vector3<f64>],
    ) -> Result<Calibration, Error> {
        let info = fit.jac.transpose() * &fit.jac;
        let dof = fit.rows.saturating_sub(12);
        let chi2 = if dof > 0 {
            fit.cost / dof as f64
        } else {
            f64::NAN
        };
        let cov_p = info.clone().try_inverse().ok_or_else(|| {
            Error::Solve(SolveError::DegenerateDesign {
                condition: f64::INFINITY,
                reason: "the faces and poses do not determine bias and K".into(),
            })
        })? * if chi2 > 1.0 { chi2 } else { 1.0 };
        let k = fit.m.try_inverse().ok_or_else(|| {
            Error::Solve(SolveError::SolverFailed {
                solver: "faces",
                reason: "K^-1 is singular".into(),
            })
        })?;
        let bias = k * fit.c;
        let (bias_std, matrix_std) = propagate(&fit.p, &cov_p);
        let model = super::plausible::fitted_model(bias, k)?;
        let mut cal = Calibration::bare(model, "faces");
        // The faces' references on their levels, for the residuals against them.
        let referenced: Vec<Level> = levels
            .iter()
            .zip(faces)
            .map(|(l, f)| Level {
                reference: f.map(Face::force),
                ..l.clone()
            })
            .collect();
        cal.residuals = reference_residuals(&cal.model, &referenced);
        cal.norm_residuals = corrected.iter().map(|v| v.norm() - 1.0).collect();
        cal.bias_std = Some(bias_std);
        cal.matrix_std = Some(matrix_std);
        cal.chi2_reduced = chi2.is_finite().then_some(Vector3::repeat(chi2));
        let eig = info.symmetric_eigenvalues();
        cal.condition = Some(if eig.min() > 0.0 {
            (eig.max() / eig.min()).sqrt()
        } else {
            f64::INFINITY
        });
        let summary = FaceSummary {
            per_pose: faces.to_vec(),
            off_face_deg: corrected
                .iter()
                .map(|v| nearest(v).map_or(f64::NAN, |(_, d)| d))
                .collect(),
            tolerance_deg: self.tolerance_deg,
            tilt_sd_deg: self.tilt_sd_deg,
            dof,
            limits: limits(faces, dof),
        };
        cal.method = summary.method().into();
        cal.faces = Some(summary);
        Ok(cal)
    }
}

impl Solver for Faces {
    fn name(&self) -> &'static str {
        "faces"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        self.try_solve(levels)?.ok_or_else(|| Error::Solve(SolveError::DegenerateDesign {
            condition: f64::INFINITY,
            reason: format!(
                "the poses do not lie on faces of all three axes (within {:.1} deg): record each axis up and down, or solve orientation-free",
                self.tolerance_deg
            ),
        }))
    }
}

/// A converged fit over `p = (M row-major, c)`.
struct Fit {
    p: DVector<f64>,
    m: Matrix3<f64>,
    c: Vector3<f64>,
    cost: f64,
    jac: DMatrix<f64>,
    rows: usize,
}

fn unpack(p: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        Matrix3::from_row_slice(&p.as_slice()[..9]),
        Vector3::new(p[9], p[10], p[11]),
    )
}

/// Each direction's face when within `tolerance_deg` of it.
fn assign(dirs: &[Vector3<f64>], tolerance_deg: f64) -> Vec<Option<Face>> {
    dirs.iter()
        .map(|d| nearest(d).and_then(|(f, deg)| (deg <= tolerance_deg).then_some(f)))
        .collect()
}

/// Whether faces of all three axes are among `faces`.
fn fixes_frame(faces: &[Option<Face>]) -> bool {
    (0..3).all(|a| faces.iter().flatten().any(|f| f.axis() == a))
}

/// The level's noise along its corrected direction, g (the prefilter's standard error
/// along the level, through `M`).
fn along_sd(level: &Level, m: &Matrix3<f64>, c: &Vector3<f64>) -> f64 {
    let v = m * level.mean - c;
    let u = v.normalize();
    let sd = level.norm_std_error(&(m.transpose() * u));
    // A noise-free level (simulated, or one count of quantisation) must not weigh
    // infinitely: floor at 1e-9 g.
    if sd.is_finite() { sd.max(1e-9) } else { 1e-9 }
}

/// Weighted residuals and their Jacobian (rows x 12) at `p`.
fn residuals(
    p: &DVector<f64>,
    levels: &[Level],
    faces: &[Option<Face>],
    tilt: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let (m, c) = unpack(p);
    let rows: usize = faces.iter().map(|f| if f.is_some() { 3 } else { 1 }).sum();
    let mut r = DVector::zeros(rows);
    let mut j = DMatrix::zeros(rows, 12);
    let mut row = 0;
    for (l, f) in levels.iter().zip(faces) {
        let a = l.mean;
        let v = m * a - c;
        let s_along = along_sd(l, &m, &c);
        // Every pose: its norm residual, which no tilt changes. On a face it is coupled
        // to the cross-axis terms the tilt blurs (`u . dv`, tilt times their error, both
        // of the tilt's order): in simulated six-face sessions at 1 deg, weighting it by
        // the noise alone left the scale factors 6.5 stated sds off; the coupling's size,
        // `sqrt(2) tilt^2` (3e-4 g at 1 deg), is added to a face's.
        let n = v.norm();
        let u = v / n;
        let w = if f.is_some() {
            1.0 / (s_along * s_along + 2.0 * tilt.powi(4)).sqrt()
        } else {
            1.0 / s_along
        };
        r[row] = w * (n - 1.0);
        for i in 0..3 {
            for col in 0..3 {
                j[(row, 3 * i + col)] = w * u[i] * a[col];
            }
            j[(row, 9 + i)] = -w * u[i];
        }
        row += 1;
        // A face's two components across its axis, against zero, with the tilt.
        if let Some(face) = f {
            let w = 1.0 / (s_along * s_along + tilt * tilt).sqrt();
            for i in (0..3).filter(|&i| i != face.axis()) {
                r[row] = w * v[i];
                for col in 0..3 {
                    j[(row, 3 * i + col)] = w * a[col];
                }
                j[(row, 9 + i)] = -w;
                row += 1;
            }
        }
    }
    (r, j)
}

/// The start: per axis, the faces-only linear least squares of `M A - c = f` when the
/// faces determine it (four or more faces, not on one plane), else the scale and
/// centre of the poses' extremes.
fn start(levels: &[Level], faces: &[Option<Face>]) -> DVector<f64> {
    let face_levels: Vec<(Vector3<f64>, Vector3<f64>)> = levels
        .iter()
        .zip(faces)
        .filter_map(|(l, f)| f.map(|f| (l.mean, f.force())))
        .collect();
    let mut p = DVector::zeros(12);
    if face_levels.len() >= 4 {
        // Rows [A^T, -1] per face, right-hand side f_i: M's row i and c_i.
        let x = DMatrix::from_fn(face_levels.len(), 4, |r, col| {
            if col < 3 { face_levels[r].0[col] } else { -1.0 }
        });
        let svd = x.clone().svd(true, true);
        if svd.singular_values.min() > 1e-12 * svd.singular_values.max() {
            for i in 0..3 {
                let y = DVector::from_fn(face_levels.len(), |r, _| face_levels[r].1[i]);
                if let Ok(sol) = svd.solve(&y, 1e-15) {
                    for col in 0..3 {
                        p[3 * i + col] = sol[col];
                    }
                    p[9 + i] = sol[3];
                }
            }
            return p;
        }
    }
    let means: Vec<Vector3<f64>> = levels.iter().map(|l| l.mean).collect();
    let (lo, hi) = means.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), m| (lo.inf(m), hi.sup(m)),
    );
    for i in 0..3 {
        let s = 2.0 / (hi[i] - lo[i]);
        p[3 * i + i] = s;
        p[9 + i] = s * (hi[i] + lo[i]) / 2.0;
    }
    p
}

/// The sds of `b = M^-1 c` and `K = M^-1` from the covariance of `p`, by central
/// differences of the map (first order).
fn propagate(p: &DVector<f64>, cov: &DMatrix<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let map = |q: &DVector<f64>| -> DVector<f64> {
        let (m, c) = unpack(q);
        let k = m.try_inverse().unwrap_or(Matrix3::repeat(f64::NAN));
        let b = k * c;
        DVector::from_iterator(12, b.iter().copied().chain(k.transpose().iter().copied()))
    };
    let h = 1e-7;
    let cols: Vec<DVector<f64>> = (0..12)
        .map(|i| {
            let step = h * p[i].abs().max(p.amax() * 1e-3);
            let (mut hi, mut lo) = (p.clone(), p.clone());
            hi[i] += step;
            lo[i] -= step;
            (map(&hi) - map(&lo)) / (2.0 * step)
        })
        .collect();
    let jac = DMatrix::from_columns(&cols);
    let var = (&jac * cov * jac.transpose()).diagonal();
    let sd = |k: usize| var[k].max(0.0).sqrt();
    (
        Vector3::new(sd(0), sd(1), sd(2)),
        Matrix3::from_fn(|i, j| sd(3 + 3 * i + j)),
    )
}

/// What these faces cannot determine, with what to record.
fn limits(faces: &[Option<Face>], dof: usize) -> Vec<String> {
    let mut out = Vec::new();
    let missing: Vec<&str> = Face::ALL
        .iter()
        .filter(|f| !faces.contains(&Some(**f)))
        .map(|f| f.name())
        .collect();
    let free = faces.iter().filter(|f| f.is_none()).count();
    if !missing.is_empty() {
        out.push(format!(
            "no pose on the face{} {}: bias and scale of {} rest on the model's linearity and the other poses; record {}",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(" "),
            if missing.len() == 1 { "that axis" } else { "those axes" },
            if missing.len() == 1 { "that face" } else { "those faces" },
        ));
    }
    if free == 0 {
        out.push(
            "faces alone cannot tell the sensor's misalignment from a face's tilt or the box's own squareness: the cross-axis terms are against the faces' frame, uncertain by the tilt stated; add poses off the faces (tilted about 45 deg, e.g. on an edge) to check them by the gravity norm"
                .into(),
        );
    }
    if dof <= 6 {
        out.push(format!(
            "{dof} degrees of freedom left for the residual check: a wrong face or a pose that moved can hide; repeat each face, or add tilted poses, for a firmer check"
        ));
    }
    out
}

/// The solver of a session whose orientations are unknown, what `accel-cal log` uses by
/// default; the choice is the calibration's `method`:
/// - every pose on a face, the faces covering all three axes (the six-face protocols):
///   [`Faces`] (`"faces"`);
/// - faces and tilted poses: [`OrientationFree`] (`"orientation-free"`) where the gravity
///   norm determines the model, so that the hand-held sessions keep its fit quality and
///   predicted norm error and take no placement prior; [`Faces`] with the tilted poses by
///   their norm (`"faces+orientation-free"`) where it does not (too few poses, or a
///   degenerate set); [`Faces`] itself always uses both;
/// - otherwise [`OrientationFree`].
///
/// # Example
/// ```
/// use accel_model::sim::random_rotations;
/// use nalgebra::Vector3;
/// use rand::{SeedableRng, rngs::StdRng};
/// use twelve_pos::{Level, solver::{Auto, Solver}};
/// // 15 poses in random orientations: no faces, solved orientation-free.
/// let levels: Vec<Level> = random_rotations(15, &mut StdRng::seed_from_u64(1)).iter()
///     .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
///     .collect();
/// assert_eq!(Auto::default().solve(&levels)?.method, "orientation-free");
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Auto {
    faces: Faces,
    free: OrientationFree,
}

impl Auto {
    /// The faces' settings (default [`Faces::default`]).
    #[must_use]
    pub fn with_faces(mut self, faces: Faces) -> Self {
        self.faces = faces;
        self
    }

    /// The orientation-free solver used when the poses are not on faces (default
    /// [`OrientationFree::default`]).
    #[must_use]
    pub fn with_orientation_free(mut self, free: OrientationFree) -> Self {
        self.free = free;
        self
    }
}

impl Solver for Auto {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn solve(&self, levels: &[Level]) -> Result<Calibration, Error> {
        match self.faces.try_solve(levels)? {
            Some(cal) if cal.method == "faces" => Ok(cal),
            // Faces and tilted poses: the gravity norm alone where it determines the
            // model (its fit quality, predicted norm error and model choice, which the
            // faces' fit has not, and no tilt prior), both where it does not.
            Some(cal) => self.free.solve(levels).or(Ok(cal)),
            None => self.free.solve(levels),
        }
    }
}
