//! The six faces of a box: the positions of the six-face protocols (imucal's Ferraris
//! session, ArduPilot's and PX4's accelerometer calibration: each axis up, then down),
//! and the rule that finds them among poses of unknown orientation.
//!
//! **Convention.** A face is named by the sensor axis that points up on it, and its
//! reference is the ideal **specific force** in g: on [`Face::XUp`] an ideal sensor
//! reads `(+1, 0, 0)` g (an upward axis reads +1 g). The names other tools give the same
//! face are in [`Face::imucal`] (`x_p` is x up, `x_a` x down), [`Face::ardupilot`] and
//! [`Face::px4`]; the last two hold for a sensor mounted in the vehicle's
//! forward-right-down body frame (x forward, z down), so that "level" is z down.
//!
//! **Finding faces** ([`nearest`], [`initial_directions`]): a pose is on a face when its
//! corrected direction lies within a tolerance of a body axis. Before any calibration
//! the direction comes from a centre and a half-range per axis taken from the poses
//! themselves (the midpoint and half-difference of each axis' extreme levels: exactly
//! Ferraris' bias and scale on a six-face session, close enough on any session whose
//! extremes are faces), so raw counts with a large offset need no conversion.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One face of a box, named by the sensor axis that points up on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Face {
    /// x up: reads `(+1, 0, 0)` g.
    #[serde(rename = "+x")]
    XUp,
    /// x down: reads `(-1, 0, 0)` g.
    #[serde(rename = "-x")]
    XDown,
    /// y up: reads `(0, +1, 0)` g.
    #[serde(rename = "+y")]
    YUp,
    /// y down: reads `(0, -1, 0)` g.
    #[serde(rename = "-y")]
    YDown,
    /// z up: reads `(0, 0, +1)` g.
    #[serde(rename = "+z")]
    ZUp,
    /// z down: reads `(0, 0, -1)` g.
    #[serde(rename = "-z")]
    ZDown,
}

impl Face {
    /// The six faces, in the order +x, -x, +y, -y, +z, -z (the classic six table's).
    pub const ALL: [Face; 6] = [
        Face::XUp,
        Face::XDown,
        Face::YUp,
        Face::YDown,
        Face::ZUp,
        Face::ZDown,
    ];

    /// The face whose axis `axis` (0, 1, 2 for x, y, z) points up (`up`) or down; `None`
    /// for an axis beyond 2.
    pub fn of_axis(axis: usize, up: bool) -> Option<Face> {
        let k = 2 * axis + usize::from(!up);
        Self::ALL.get(k).copied()
    }

    /// The sensor axis this face is about (0, 1, 2 for x, y, z).
    pub fn axis(self) -> usize {
        (self as usize) / 2
    }

    /// Whether the axis points up (+1 g) on this face.
    pub fn is_up(self) -> bool {
        (self as usize).is_multiple_of(2)
    }

    /// The ideal specific force on this face, g: `+1` on the axis that points up.
    ///
    /// # Example
    /// ```
    /// use twelve_pos::faces::Face;
    /// assert_eq!(Face::ZDown.force(), nalgebra::Vector3::new(0.0, 0.0, -1.0));
    /// ```
    pub fn force(self) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        f[self.axis()] = if self.is_up() { 1.0 } else { -1.0 };
        f
    }

    /// `"+x"` ... `"-z"`.
    pub fn name(self) -> &'static str {
        ["+x", "-x", "+y", "-y", "+z", "-z"][self as usize]
    }

    /// imucal's part name: `x_p` (x up, "positive") ... `z_a` (z down, "antiparallel").
    pub fn imucal(self) -> &'static str {
        ["x_p", "x_a", "y_p", "y_a", "z_p", "z_a"][self as usize]
    }

    /// The face named by imucal's part name (`x_p` ... `z_a`), `None` for any other text.
    pub fn from_imucal(part: &str) -> Option<Face> {
        Self::ALL.into_iter().find(|f| f.imucal() == part)
    }

    /// ArduPilot's name of this position of the vehicle, for a sensor in its
    /// forward-right-down frame: level is z down, on its back z up, nose down x down,
    /// on its left side y (right) up.
    pub fn ardupilot(self) -> &'static str {
        [
            "nose up",
            "nose down",
            "on its left side",
            "on its right side",
            "on its back",
            "level",
        ][self as usize]
    }

    /// PX4's name of this orientation (`detect_orientation`), for a sensor in the
    /// vehicle's forward-right-down frame.
    pub fn px4(self) -> &'static str {
        [
            "tail down",
            "nose down",
            "left",
            "right",
            "upside down",
            "rightside up",
        ][self as usize]
    }
}

impl std::fmt::Display for Face {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The face nearest to a direction (any length, not zero) and the angle between them,
/// degrees; `None` for a zero or non-finite direction.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::faces::{Face, nearest};
/// let (face, deg) = nearest(&Vector3::new(0.02, -0.01, -0.98)).unwrap();
/// assert_eq!(face, Face::ZDown);
/// assert!(deg < 1.5);
/// ```
pub fn nearest(direction: &Vector3<f64>) -> Option<(Face, f64)> {
    let n = direction.norm();
    if !(n.is_finite() && n > 0.0) {
        return None;
    }
    let u = direction / n;
    let axis = u.iamax();
    let face = Face::of_axis(axis, u[axis] > 0.0)?;
    Some((face, u[axis].abs().clamp(-1.0, 1.0).acos().to_degrees()))
}

/// The poses' directions before any calibration: each level mean less a centre per
/// axis, over that axis' half-range (see the module doc). The centre is the midpoint of
/// the axis' extreme means when both extremes are faces (its range at least
/// [`ONE_SIDED_RATIO`] of the widest axis'); otherwise (one face of that axis missing) the
/// median of the means, which sits at the level of the poses across the axis, and the
/// half-range is the larger distance from it. `None` when an axis does not change across
/// the poses (a half-range of zero).
pub fn initial_directions(means: &[Vector3<f64>]) -> Option<Vec<Vector3<f64>>> {
    let (lo, hi) = means.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), m| (lo.inf(m), hi.sup(m)),
    );
    let range = hi - lo;
    let widest = range.max();
    let mut centre = (lo + hi) / 2.0;
    let mut half = range / 2.0;
    for i in 0..3 {
        if range[i] < ONE_SIDED_RATIO * widest {
            let mut v: Vec<f64> = means.iter().map(|m| m[i]).collect();
            v.sort_by(f64::total_cmp);
            let median = v[v.len() / 2];
            centre[i] = median;
            half[i] = (hi[i] - median).max(median - lo[i]);
        }
    }
    if !half.iter().all(|h| h.is_finite() && *h > 0.0) {
        return None;
    }
    Some(
        means
            .iter()
            .map(|m| (m - centre).component_div(&half))
            .collect(),
    )
}

/// An axis whose range of means is below this share of the widest axis' (0.75) has a
/// face on one side only: a full axis spans 2 g, a one-sided one about 1 g.
pub const ONE_SIDED_RATIO: f64 = 0.75;

/// What the faces of a session were taken as, per pose, and what they cannot tell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct FaceSummary {
    /// Per pose (in the levels' order): the face it was solved on as a known position,
    /// or `None` for a pose off the faces (solved by its gravity norm only).
    pub per_pose: Vec<Option<Face>>,
    /// Per pose: the angle between its corrected direction and its nearest face, degrees.
    pub off_face_deg: Vec<f64>,
    /// The tolerance within which a pose counts as a face, degrees.
    pub tolerance_deg: f64,
    /// The placement tilt per face assumed in the stated uncertainty (1 sd), degrees.
    pub tilt_sd_deg: f64,
    /// Degrees of freedom of the fit: residual rows (3 per face pose, 1 per other pose)
    /// less the 12 parameters.
    pub dof: usize,
    /// What these poses do not determine, each with what to record to determine it.
    pub limits: Vec<String>,
}

impl FaceSummary {
    /// The poses on faces.
    pub fn face_count(&self) -> usize {
        self.per_pose.iter().flatten().count()
    }

    /// The distinct faces among them, in [`Face::ALL`]'s order.
    pub fn distinct(&self) -> Vec<Face> {
        Face::ALL
            .into_iter()
            .filter(|f| self.per_pose.contains(&Some(*f)))
            .collect()
    }

    /// `"faces"` when every pose is on a face, `"faces+orientation-free"` when some are
    /// not: the choice a calibration records as its method.
    pub fn method(&self) -> &'static str {
        if self.face_count() == self.per_pose.len() {
            "faces"
        } else {
            "faces+orientation-free"
        }
    }
}

impl std::fmt::Display for FaceSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.per_pose.len();
        let faces: Vec<&str> = self.distinct().iter().map(|f| f.name()).collect();
        writeln!(
            f,
            "faces: {} of {n} poses on the faces {} (within {:.1} deg; each face's tilt taken as {:.1} deg sd in the stated errors){}",
            self.face_count(),
            faces.join(" "),
            self.tolerance_deg,
            self.tilt_sd_deg,
            if self.face_count() < n {
                format!(
                    "; the other {} by their gravity norm",
                    n - self.face_count()
                )
            } else {
                String::new()
            }
        )?;
        for l in &self.limits {
            writeln!(f, "  note: {l}")?;
        }
        Ok(())
    }
}
